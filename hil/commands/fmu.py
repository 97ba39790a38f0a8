"""``hil fmu build [--out PATH]``: compile the reference plant (``fmu/lf_plant``, C) into an FMI 2.0 co-simulation FMU.

The FMU holds ``modelDescription.xml`` (the template with its guid filled in), the
sources (so that ``fmpy compile`` can build it for another platform) and the binary for
this platform, compiled with gcc; fmpy's validation must pass. ``docs/fmu.md``.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from hil.commands import SUMMARIES
from hil.errors import HilError
from hil.output_paths import FMU_HEAD, check_output

SOURCE_DIR = Path(__file__).resolve().parents[2] / "fmu" / "lf_plant"
MODEL_IDENTIFIER = "lf_plant"
DEFAULT_OUT = Path("out") / "lf_plant.fmu"
# IEEE doubles as written, in the Python plant's order of operations: no fused multiply-adds,
# no libm calls merged (sin + cos → sincos)
CFLAGS = ("-shared", "-fPIC", "-O2", "-std=c99", "-ffp-contract=off", "-fno-builtin")
_CAUSALITY = {"parameter": "p", "input": "i", "output": "o", "local": "l"}


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("fmu", help=SUMMARIES["fmu"], description="Plant FMUs (docs/fmu.md).")
    actions = parser.add_subparsers(dest="fmu_command", metavar="ACTION", parser_class=type(parser))
    build = actions.add_parser("build", help="build the reference plant FMU", description=__doc__)
    build.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="PATH",
                       help=f"where to write the .fmu (default: {DEFAULT_OUT})")
    build.set_defaults(func=run_build)
    parser.set_defaults(func=lambda args: parser.print_help() or 2)


def run_build(args: argparse.Namespace) -> int:
    print(f"wrote {build_fmu(args.out)} (fmpy validation passed)")
    return 0


def build_fmu(out: Path) -> Path:
    """Compile ``fmu/lf_plant`` into the FMU ``out``; :class:`HilError` if gcc or fmpy's validation fails."""
    from hil.extras import require

    fmpy: Any = require("fmpy", "fmu", "hil fmu build")  # ~0.2 s: not at import (every command is, for the parser)
    from fmpy.validation import validate_fmu

    out = Path(out)
    if out.suffix != ".fmu":
        raise HilError(f"--out: '{out}' is not an .fmu file name")
    check_output("--out", out, FMU_HEAD)
    if not (SOURCE_DIR / "modelDescription.xml").is_file():
        raise HilError(f"the reference FMU's sources are not in {SOURCE_DIR}: run `hil fmu build` from a checkout")
    gcc = shutil.which("gcc")
    if gcc is None:
        raise HilError("gcc not found: `hil fmu build` compiles the plant with gcc (e.g. apt-get install gcc)")
    sources = sorted(SOURCE_DIR.glob("*.[ch]"))
    template = (SOURCE_DIR / "modelDescription.xml").read_text(encoding="utf-8")
    digest = hashlib.sha256(template.encode() + b"".join(p.read_bytes() for p in sources)).hexdigest()
    guid = "{" + str(uuid.UUID(digest[:32])) + "}"  # the same sources give the same guid
    description = template.replace("{guid}", guid)
    with tempfile.TemporaryDirectory() as tmp:
        stage = Path(tmp)
        src = stage / "sources"
        src.mkdir()
        for path in sources:
            shutil.copy(path, src / path.name)
        header, table = variable_tables(description, guid)
        (src / "lf_plant_vars.h").write_text(header, encoding="utf-8")
        (src / "lf_plant_vars.c").write_text(table, encoding="utf-8")
        (stage / "modelDescription.xml").write_text(description, encoding="utf-8")
        binary = stage / "binaries" / fmpy.platform / (MODEL_IDENTIFIER + fmpy.sharedLibraryExtension)
        binary.parent.mkdir(parents=True)
        c_files = sorted(str(p) for p in src.glob("*.c"))
        cmd = [gcc, *CFLAGS, "-I", str(Path(fmpy.__file__).parent / "c-code"), "-I", str(src), *c_files,
               "-o", str(binary), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            lines = done.stderr.strip().splitlines() or ["(no output)"]
            first = next((line for line in lines if " error: " in line), lines[0])
            raise HilError(f"gcc failed to build {MODEL_IDENTIFIER}: {first.replace(str(src) + '/', '')}")
        partial = out.with_name(f".{out.name}.partial")  # renamed into place whole: no half FMU at `out`
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            _zip(stage, partial)
            os.replace(partial, out)
        except OSError as err:
            partial.unlink(missing_ok=True)
            raise HilError(f"--out: cannot write '{out}': {err.strerror or err}") from None
    problems = validate_fmu(str(out))
    if problems:
        raise HilError(f"{out}: fmpy validation failed: {problems[0]}")
    return out


def variable_tables(description: str, guid: str) -> tuple[str, str]:
    """``lf_plant_vars.h`` and ``.c`` from a model description: value references, causalities, start values."""
    reals: list[tuple[str | None, int, str, str]] = []
    booleans: list[tuple[str | None, int, str, str]] = []
    for var in ET.fromstring(description).iter("ScalarVariable"):
        kind = var[0].tag
        entry = (var.get("name"), int(var.attrib["valueReference"]), _CAUSALITY[var.get("causality", "local")],
                 var[0].get("start", "false" if kind == "Boolean" else "0.0"))
        (reals if kind == "Real" else booleans).append(entry)
    for table in (reals, booleans):
        if [vr for _, vr, _, _ in table] != list(range(len(table))):
            raise HilError("modelDescription.xml: value references of a type must be 0, 1, 2, ... in order")
    ident = {name: (name or "").replace(".", "_") for name, _, _, _ in reals + booleans}
    header = "\n".join([
        "/* Generated by `hil fmu build` from modelDescription.xml: do not edit. */",
        "#ifndef LF_PLANT_VARS_H", "#define LF_PLANT_VARS_H", "",
        f'#define LF_PLANT_GUID "{guid}"', f"#define N_REAL {len(reals)}", f"#define N_BOOLEAN {len(booleans)}", "",
        "enum {", *(f"    R_{ident[n]} = {vr}," for n, vr, _, _ in reals), "};",
        "enum {", *(f"    B_{ident[n]} = {vr}," for n, vr, _, _ in booleans), "};", "",
        "extern const double REAL_START[N_REAL];",
        "extern const char REAL_CAUSALITY[N_REAL + 1]; /* p parameter, i input, o output, l local */",
        "extern const char *const REAL_NAME[N_REAL];",
        "extern const int BOOLEAN_START[N_BOOLEAN];",
        "extern const char BOOLEAN_CAUSALITY[N_BOOLEAN + 1];", "", "#endif", ""])
    source = "\n".join([
        "/* Generated by `hil fmu build` from modelDescription.xml: do not edit. */",
        '#include "lf_plant_vars.h"', "",
        "const double REAL_START[N_REAL] = {", *(f"    {start}," for _, _, _, start in reals), "};",
        f'const char REAL_CAUSALITY[N_REAL + 1] = "{"".join(c for _, _, c, _ in reals)}";',
        "const char *const REAL_NAME[N_REAL] = {", *(f'    "{n}",' for n, _, _, _ in reals), "};",
        "const int BOOLEAN_START[N_BOOLEAN] = {",
        *(f"    {1 if start == 'true' else 0}," for _, _, _, start in booleans), "};",
        f'const char BOOLEAN_CAUSALITY[N_BOOLEAN + 1] = "{"".join(c for _, _, c, _ in booleans)}";', ""])
    return header, source


def _zip(stage: Path, out: Path) -> None:
    """Zip the staged FMU, files in a fixed order with a fixed date (the same build gives the same bytes)."""
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(p for p in stage.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(stage).as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, path.read_bytes())

"""``hil firmware build [--out DIR]``: build the C board firmware — the controller port for the
host (shared library, ``lf_board`` on a pty/stdio), the STM32F405 ELF for QEMU (docs/qemu.md) and
the SIL library with its child-process board (docs/sil.md)."""

from __future__ import annotations

import argparse
import fcntl
import shutil
import subprocess
from pathlib import Path

from hil.commands import SUMMARIES
from hil.errors import HilError

BOARD_DIR = Path(__file__).resolve().parents[2] / "board"
DEFAULT_OUT = BOARD_DIR / "build"
BUILD_TIMEOUT_S = 300
PARTS = {"host": ("gcc",), "qemu": ("arm-none-eabi-gcc",), "sil": ("gcc",), "all": ("gcc", "arm-none-eabi-gcc")}
OUTPUTS = {"host": ("host/liblf_controller.so", "host/lf_board"), "qemu": ("qemu/lf_board.elf", "qemu/lf_echo.elf"),
           "sil": ("sil/liblf_controller_sil.so", "sil/lf_sil_board")}


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("firmware", help=SUMMARIES["firmware"],
                                   description="Build the C board firmware.")
    actions = parser.add_subparsers(dest="firmware_command", metavar="ACTION", parser_class=type(parser))
    build_parser = actions.add_parser("build", help="build the host library/program and the QEMU ELF",
                                      description=__doc__)
    build_parser.add_argument("--out", type=Path, metavar="DIR", help=f"output folder (default: {DEFAULT_OUT})")
    build_parser.add_argument("--only", choices=("host", "qemu", "sil"),
                              help="build one part only (sil: the SIL library and lf_sil_board, docs/sil.md)")
    build_parser.add_argument("--silent-after", type=int, metavar="N",
                              help="fault build: the board stops answering after N sensor frames")
    build_parser.set_defaults(func=run_build)
    parser.set_defaults(func=lambda args: parser.print_help() or 2)


def run_build(args: argparse.Namespace) -> int:
    if args.silent_after is not None and args.silent_after < 0:
        raise HilError(f"--silent-after: {args.silent_after} is negative")
    defines = {"LF_FAULT_SILENT_AFTER": args.silent_after} if args.silent_after is not None else {}
    for path in build(args.out or DEFAULT_OUT, args.only or "all", defines):
        print(f"built {path}")
    return 0


def build(out: Path, part: str = "all", defines: dict | None = None) -> list[Path]:
    """``make -C board BUILD=out part`` (incremental; serialised by a lock file in ``out``);
    the built files. ``defines``: ``-D`` flags, e.g. ``{"LF_FAULT_SILENT_AFTER": 500}``."""
    if not (BOARD_DIR / "Makefile").is_file():
        raise HilError(f"firmware build: no board sources at {BOARD_DIR} (install the rig from its source tree)")
    missing = [tool for tool in ("make", *PARTS[part]) if shutil.which(tool) is None]
    if missing:
        raise HilError(f"firmware build: {', '.join(missing)} not found (apt-get install make gcc "
                       f"gcc-arm-none-eabi libnewlib-arm-none-eabi)")
    out = Path(out).resolve()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise HilError(f"--out: cannot create '{out}': {err.strerror or err}") from None
    flags = " ".join(f"-D{name}={value}" for name, value in (defines or {}).items())
    cmd = ["make", "-s", "-C", str(BOARD_DIR), f"BUILD={out}", f"CFLAGS_EXTRA={flags}", part]
    with open(out / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise HilError(f"firmware build: make did not finish within {BUILD_TIMEOUT_S} s") from None
    if done.returncode != 0:
        lines = (done.stderr or done.stdout).strip().splitlines()
        error = next((line for line in lines if "error" in line), lines[-1] if lines else "")
        raise HilError(f"firmware build failed: {error.strip()}")
    return [out / name for key in (tuple(OUTPUTS) if part == "all" else (part,)) for name in OUTPUTS[key]]

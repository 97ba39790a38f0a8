"""Hostile scenario files (issue 16, items 2 and 3): every one is a one-line problem and exit 2.

YAML tags, deep nesting, giant integers, NUL bytes, symlink loops, devices, FIFOs, folders, huge
files, bytes that are not UTF-8, control characters in keys and values, and files that are not
scenarios or track files at all (``/proc/self/environ``, a passwd file): ``hil validate`` and
``hil run`` print ``file:line: field: message`` lines, never a traceback, never the contents of
a file that is not a scenario, within seconds and under 1 GiB of address space.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from hil.commands import validate
from hil.safe_read import Unreadable, read_bytes, visible
from hil.scenario_loader import ScenarioError, check_file, load_scenario

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "scenarios" / "base" / "thesis-robot.yaml"
CANARY = "canary-7f3a9c"  # put into the environment and into files whose contents must not be shown
SEGMENTS = "track:\n  segments:\n    - straight: {length_mm: 1000}\n"
GiB = 1 << 30


def scenario(*lines: str, extends: str | Path = THESIS, track: str = SEGMENTS) -> str:
    """A valid scenario with ``lines`` from line 2 on, then ``extends`` and ``track``."""
    head = "".join(line + "\n" for line in lines)
    return f"name: t\n{head}extends: {extends}\n{track}" if extends else f"name: t\n{head}{track}"


def track_file(name: str) -> str:
    return f'track:\n  file: "{name}"\n'


# name → (how to make the file: text, bytes or a callable(tmp) -> path; full-line patterns, the path as {p})
CASES: dict[str, tuple[object, list[str]]] = {
    "tag_timestamp": (scenario("description: !!timestamp x"),
                      [r"{p}:2: description: unsupported YAML tag '!!timestamp' \(a scenario holds .*\)"]),
    "tag_float": (scenario("description: !!float ''"), [r"{p}:2: description: cannot read '' as !!float"]),
    "tag_int": (scenario("description: !!int x"), [r"{p}:2: description: cannot read 'x' as !!int"]),
    "tag_bool": (scenario("description: !!bool maybe"), [r"{p}:2: description: cannot read 'maybe' as !!bool"]),
    "tag_python": (scenario("description: !!python/object/apply:os.system [echo]"),
                   [r"{p}:2: description: unsupported YAML tag '!!python/object/apply:os.system' .*"]),
    "tag_set": (scenario("description: !!set {a, b}"), [r"{p}:2: description: unsupported YAML tag '!!set' .*"]),
    "tag_local": (scenario("robot: !thing {offset_mm: 100}"), [r"{p}:2: robot: unsupported YAML tag '!thing' .*"]),
    "deep_flow": (scenario("description: " + "[" * 600 + "]" * 600),
                  [r"{p}:2: nested too deeply \(over 64 levels of mappings and lists\)"]),
    "deep_unclosed": (scenario("description: " + "[" * 100_000), [r"{p}:2: nested too deeply .*"]),
    "deep_block": ("name: t\n" + "".join(" " * i + f"k{i}:\n" for i in range(200)),
                   [r"{p}:\d+: nested too deeply .*"]),
    "int_4301_digits": (scenario("run: {seeds: " + "1" * 4301 + "}"),
                        [r"{p}:2: run\.seeds: an integer of 4301 digits \(at most 4300\)"]),
    "hex_int_huge": (scenario("run: {seeds: 0x" + "f" * 4000 + "}"),
                     [r"{p}:2: run\.seeds: integer too large \(over 4300 digits\)"]),
    "key_int_huge": (scenario("? " + "1" * 5000 + "\n: 1"), [r"{p}:2: an integer of 5000 digits \(at most 4300\)"]),
    "nul_extends": (scenario(extends='"base\\0.yaml"'),
                    [r"{p}:2: extends: text with a NUL character: 'base\\x00\.yaml'"]),
    "nul_track_file": (scenario(track=track_file("a\\0b.csv")),
                       [r"{p}:4: track\.file: text with a NUL character: 'a\\x00b\.csv'"]),
    "extends_passwd": (scenario(extends="/etc/passwd"),
                       [r"{p}:2: extends: expected a scenario file \(\.yaml or \.yml\), got '/etc/passwd'"]),
    "extends_dev_zero": (scenario(extends="/dev/zero"), [r"{p}:2: extends: expected a scenario file .*"]),
    "real_duplicate": (scenario("robot:\n  offset_mm: 100\n  offset_mm: 120"),
                       [r"{p}:4: robot\.offset_mm: duplicate key"]),
    "merge_not_a_mapping": (scenario("robot:\n  <<: 5\n  offset_mm: 100"),
                            [r"{p}:3: robot: a merge key '<<' takes a mapping or a list of mappings .*"]),
    "control_key": (scenario('robot: {"bad\\nkey\\e[31m": 1}'),
                    [r"{p}:2: robot\.bad\\nkey\\x1b\[31m: unknown key 'bad\\nkey\\x1b\[31m' \(allowed: .*\)"]),
    "control_value": (scenario('robot: {wheel_diameter_mm: "4\\e[2J\\n2"}'),
                      [r"{p}:2: robot\.wheel_diameter_mm: expected a number, got '4\\x1b\[2J\\n2'"]),
    "bidi_key": (scenario('"\\u202eemanr": 1'), [r"{p}:2: \\u202eemanr: unknown key '\\u202eemanr' .*"]),
    "non_utf8": (b"name: t\ndescription: \xff\xfe\n", [r"{p}:2: cannot read: not UTF-8 text \(byte 0xff\)"]),
    "huge_file": (lambda tmp: sparse(tmp / "huge_file.yaml", 20 << 20),
                  [r"{p}: cannot read: too large \(20\.0 MiB; the limit is 1 MiB\)"]),
    "top_is_dev_zero": (lambda tmp: Path("/dev/zero"), [r"/dev/zero: cannot read: a character device, not a file"]),
    "top_is_fifo": (lambda tmp: fifo(tmp / "top_is_fifo.yaml"),
                    [r"{p}: cannot read: a FIFO \(named pipe\), not a file"]),
    "top_is_symlink_loop": (lambda tmp: loop(tmp / "top_is_symlink_loop.yaml"),
                            [r"{p}: cannot read: a symlink loop \(the link points back to itself\)"]),
    "extends_fifo": (lambda tmp: write(tmp / "extends_fifo.yaml", scenario(extends=fifo(tmp / "pipe.yaml"))),
                     [r"{p}:2: extends: '.*pipe\.yaml': a FIFO \(named pipe\), not a file"]),
    "extends_symlink_loop": (lambda tmp: write(tmp / "extends_symlink_loop.yaml",
                                               scenario(extends=loop(tmp / "self.yaml"))),
                             [r"{p}:2: extends: '.*self\.yaml': a symlink loop \(the link points back to itself\)"]),
    "extends_folder": (lambda tmp: write(tmp / "extends_folder.yaml", scenario(extends=folder(tmp / "dir.yaml"))),
                       [r"{p}:2: extends: '.*dir\.yaml': a folder, not a file"]),
    "extends_not_a_scenario": (
        lambda tmp: write(tmp / "extends_not_a_scenario.yaml",
                          scenario(extends=write(tmp / "secret.yaml", f"root:x:0:0:{CANARY}:/root:/bin/sh\n"))),
        [r".*secret\.yaml:1: the top level must be a mapping of sections \(name, track, robot, \.\.\.\), got text"]),
    "track_symlink_loop": (lambda tmp: write(tmp / "track_symlink_loop.yaml",
                                             scenario(track=track_file(loop(tmp / "loop.csv").name))),
                           [r"{p}:4: track\.file: 'loop\.csv': a symlink loop \(the link points back to itself\)"]),
    "track_dev_zero": (scenario(track=track_file("/dev/zero")),
                       [r"{p}:4: track\.file: '/dev/zero': a character device, not a file"]),
    "track_fifo": (lambda tmp: write(tmp / "track_fifo.yaml", scenario(track=track_file(fifo(tmp / "p.csv").name))),
                   [r"{p}:4: track\.file: 'p\.csv': a FIFO \(named pipe\), not a file"]),
    "track_folder": (scenario(track=track_file(".")), [r"{p}:4: track\.file: '\.': a folder, not a file"]),
    "track_huge": (lambda tmp: write(tmp / "track_huge.yaml",
                                     scenario(track=track_file(sparse(tmp / "huge.csv", 20 << 20).name))),
                   [r"{p}:4: track\.file: .*huge\.csv: cannot read the track file: too large \(20\.0 MiB; the limit is "
                    r"16 MiB\)"]),
    "track_environ": (scenario(track=track_file("/proc/self/environ")),
                      [r"{p}:4: track\.file: /proc/\d+/environ:1: not a text point file \(control character 0x00\)"]),
    "track_passwd": (lambda tmp: write(tmp / "track_passwd.yaml", scenario(track=track_file(
        write(tmp / "passwd", f"root:x:0:0:{CANARY}:/root:/bin/bash\nuser:x:1000:1000::/home/u:/bin/sh\n").name))),
                     [r"{p}:4: track\.file: .*passwd:1: no column x_mm or line_x_mm \(units mm\) in the header "
                      r"\(line with 1 field, not a header of column names\)"]),
    "track_etc_passwd": (scenario(track=track_file("/etc/passwd")),
                         [r"{p}:4: track\.file: /etc/passwd:1: no column x_mm or line_x_mm \(units mm\) in the header "
                          r"\(line with \d+ fields?, not a header of column names\)"]),
    "track_env_file": (lambda tmp: write(tmp / "track_env_file.yaml", scenario(track=track_file(
        write(tmp / "app.env", f"API_KEY={CANARY},DB_PASSWORD={CANARY}\n1,2\n").name))),
                       [r"{p}:4: track\.file: .*app\.env:1: no column x_mm or line_x_mm \(units mm\) in the header "
                        r"\(line with 2 fields, not a header of column names\)"]),
    "track_garbage_row": (lambda tmp: write(tmp / "track_garbage_row.yaml", scenario(track=track_file(
        write(tmp / "g.csv", "x_mm,y_mm\n0,0\n1,\x1b[2J\n").name))),
                          [r"{p}:4: track\.file: .*g\.csv:3: not a text point file \(control character 0x1b\)"]),
    "track_non_utf8": (lambda tmp: write(tmp / "track_non_utf8.yaml", scenario(track=track_file(
        write(tmp / "b.csv", b"x_mm,y_mm\n0,0\n\xc3\x28,1\n").name))),
                       [r"{p}:4: track\.file: .*b\.csv:3: not a text point file \(not UTF-8: byte 0xc3\)"]),
}

# valid files that once gave a traceback or a refusal: they validate (exit 0 on their own)
VALID = {
    "date_invalid_as_text": scenario("description: 2001-13-45"),  # no field is a date: YAML 1.2 reads text
    "date_valid_as_text": scenario("description: 2001-12-14 21:59:43.10 -5"),
    "date_as_name": scenario().replace("name: t", "name: 2001-12-14"),
    "equals_sign_as_text": scenario("description: ="),
    "merge_override": scenario("robot:\n  <<: &r {offset_mm: 100, wheel_base_mm: 140}\n  offset_mm: 120"),
}


def write(path: Path, content: str | bytes) -> Path:
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


def sparse(path: Path, size: int) -> Path:
    with open(path, "wb") as f:
        f.truncate(size)
    return path


def fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def loop(path: Path) -> Path:
    path.symlink_to(path.name)
    return path


def folder(path: Path) -> Path:
    path.mkdir()
    return path


def make(tmp: Path, name: str, how: object) -> Path:
    if callable(how):
        return how(tmp)
    return write(tmp / f"{name}.yaml", how)


@pytest.fixture
def cases(tmp_path: Path) -> dict[str, tuple[Path, list[re.Pattern[str]]]]:
    out = {}
    for name, (how, patterns) in CASES.items():
        folder_ = tmp_path / name
        folder_.mkdir()
        path = make(folder_, name, how)
        out[name] = (path, [re.compile(p.replace("{p}", re.escape(str(path)))) for p in patterns])
    return out


def limited() -> None:
    """preexec_fn: 1 GiB of address space, so that a runaway allocation fails instead of swapping."""
    resource.setrlimit(resource.RLIMIT_AS, (GiB, GiB))


def hil(*args: str | Path, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "HIL_TEST_CANARY": CANARY}
    return subprocess.run([sys.executable, "-m", "hil.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=120, preexec_fn=limited)  # the timeout guards hangs only


def assert_clean(text: str) -> None:
    """No traceback, nothing of the environment or of /etc/passwd, no raw escape character."""
    assert "Traceback" not in text and CANARY not in text and "\x1b" not in text, text
    assert "root:x:" not in text and "PATH=" not in text and "/bin/bash" not in text, text


# --------------------------------------------------------------------------- in process, one case at a time
@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_file_is_one_problem_per_line(name: str, cases, capsys: pytest.CaptureFixture[str]) -> None:
    path, patterns = cases[name]
    with pytest.raises(ScenarioError) as info:
        check_file(path)
    lines = [str(p) for p in info.value.problems]
    assert len(lines) == len(patterns), lines
    for line, pattern in zip(lines, patterns):
        assert pattern.fullmatch(line), line
        assert_clean(line)


@pytest.mark.parametrize("name", sorted(VALID))
def test_once_refused_files_are_valid(name: str, tmp_path: Path) -> None:
    load_scenario(write(tmp_path / f"{name}.yaml", VALID[name]))


# --------------------------------------------------------------------------- the real command line
def test_hil_validate_every_hostile_file_at_once(cases, tmp_path: Path) -> None:
    """One ``hil validate`` of all cases (``/dev/zero`` and FIFOs included: no hang): exit 2, each case
    exactly its lines, nothing else."""
    valid = [write(tmp_path / f"{name}.yaml", text) for name, text in VALID.items()]
    result = hil("validate", *(path for path, _ in cases.values()), *valid)
    assert result.returncode == 2
    assert_clean(result.stdout + result.stderr)
    assert result.stdout.splitlines() == [line for line in result.stdout.splitlines() if line.startswith("ok  ")]
    assert {line.split("  ")[1] for line in result.stdout.splitlines()} == {str(p) for p in valid}
    lines = result.stderr.splitlines()
    patterns = [pattern for _, pats in cases.values() for pattern in pats]
    assert len(lines) == len(patterns), result.stderr
    for pattern in patterns:
        assert sum(bool(pattern.fullmatch(line)) for line in lines) == 1, (pattern.pattern, result.stderr)


@pytest.mark.parametrize("name", ["top_is_fifo", "deep_unclosed", "track_environ", "control_key"])
def test_hil_run_refuses_a_hostile_file_in_one_line(name: str, cases) -> None:
    path, (pattern,) = cases[name]
    result = hil("run", path)
    assert result.returncode == 2 and result.stdout == ""
    assert_clean(result.stderr)
    (line,) = result.stderr.splitlines()
    assert line.startswith("hil: error: ") and pattern.fullmatch(line.removeprefix("hil: error: ")), line


# --------------------------------------------------------------------------- merge keys, as YAML defines them
def load_robot(tmp_path: Path, robot: str) -> dict:
    return load_scenario(write(tmp_path / "m.yaml", scenario("robot:\n" + robot))).raw["robot"]


def test_merge_key_explicit_key_wins(tmp_path: Path) -> None:
    robot = load_robot(tmp_path, "  <<: &r {offset_mm: 100, wheel_base_mm: 140}\n  offset_mm: 120")
    assert robot["offset_mm"] == 120 and robot["wheel_base_mm"] == 140


def test_merge_key_explicit_key_wins_also_before_the_merge(tmp_path: Path) -> None:
    robot = load_robot(tmp_path, "  offset_mm: 120\n  <<: {offset_mm: 100, wheel_base_mm: 140}")
    assert robot["offset_mm"] == 120 and robot["wheel_base_mm"] == 140


def test_merge_key_earlier_mapping_wins(tmp_path: Path) -> None:
    robot = load_robot(tmp_path, "  <<: [{offset_mm: 110}, {offset_mm: 100, wheel_base_mm: 140}]")
    assert robot["offset_mm"] == 110 and robot["wheel_base_mm"] == 140


def test_merge_key_nested_merges(tmp_path: Path) -> None:
    text = scenario("track:\n  segments:\n    - straight: &a {length_mm: 300}\n"
                    "    - straight: &b {<<: *a}\n    - straight: {<<: *b, length_mm: 200}", track="")
    track = load_scenario(write(tmp_path / "n.yaml", text)).raw["track"]
    assert [s["straight"]["length_mm"] for s in track["segments"]] == [300, 300, 200]


def test_merge_key_points_at_the_line_that_wrote_the_value(tmp_path: Path) -> None:
    path = write(tmp_path / "l.yaml", scenario("robot:\n  <<: {offset_mm: abc}\n  wheel_base_mm: 140"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert [str(p) for p in info.value.problems] == [f"{path}:3: robot.offset_mm: expected a number, got 'abc'"]


def test_recursive_merge_is_a_problem(tmp_path: Path) -> None:
    path = write(tmp_path / "r.yaml", scenario("robot: &r\n  <<: *r"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert [str(p) for p in info.value.problems] == [f"{path}:3: robot: recursive YAML alias"]


def test_merge_bomb_is_bounded(tmp_path: Path) -> None:
    chain = "".join(f"  m{i}: &m{i} {{<<: [{', '.join([f'*m{i - 1}'] * 10)}]}}\n" for i in range(1, 10))
    path = write(tmp_path / "b.yaml", "name: t\nrun:\n  m0: &m0 {a: 1}\n" + chain)
    with pytest.raises(ScenarioError, match=r"document too large \(over 100000 values\)"):
        load_scenario(path)


# --------------------------------------------------------------------------- the reading helpers
def test_a_read_stops_at_the_limit_whatever_the_size_says() -> None:
    """Files in /proc say they are empty; the read is bounded all the same."""
    assert os.stat("/proc/self/environ").st_size == 0
    with pytest.raises(Unreadable, match=r"too large \(over"):
        read_bytes("/proc/self/environ", 1)


def test_visible_escapes_control_and_invisible_characters() -> None:
    assert visible("a\nb\x1b[31m\u202e\x00\tc") == "a\\nb\\x1b[31m\\u202e\\x00\\tc"
    assert visible("plain: ünïcode, 'quotes'") == "plain: ünïcode, 'quotes'"


# --------------------------------------------------------------------------- extends chains
def test_extends_chain_is_bounded(tmp_path: Path) -> None:
    for i in range(40):
        write(tmp_path / f"f{i}.yaml", f"base: true\nextends: f{i + 1}.yaml\n")
    with pytest.raises(ScenarioError) as info:
        check_file(tmp_path / "f0.yaml")
    (problem,) = info.value.problems
    assert str(problem) == f"{tmp_path / 'f31.yaml'}:2: extends: more than 32 files in one extends chain"


def test_a_scenario_and_its_bases_share_one_size_budget(tmp_path: Path) -> None:
    """Each file under 1 MiB, together over it: a chain of 32 big files costs what one does."""
    filler = "#" * 99 + "\n"
    write(tmp_path / "base.yaml", "base: true\n" + filler * 6000)
    path = write(tmp_path / "top.yaml", "name: t\nextends: base.yaml\n" + filler * 6000)
    with pytest.raises(ScenarioError) as info:
        check_file(path)
    assert [str(p) for p in info.value.problems] == [
        f"{tmp_path / 'base.yaml'}: cannot read: too large (a scenario and its bases hold at most 1 MiB together)"]


def test_a_name_the_system_refuses_is_one_problem_and_the_next_file_is_still_checked(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    long_name, good = str(tmp_path / ("a" * 5000)), write(tmp_path / "good.yaml", scenario())
    assert validate.run(argparse.Namespace(paths=[long_name, str(good)])) == 2
    out, err = capsys.readouterr()
    assert err == f"{long_name}: cannot read: file name too long\n" and out.startswith(f"ok  {good}  ")


# --------------------------------------------------------------------------- point files read directly
@pytest.mark.parametrize("text, message", [
    ("X (mm), Y (mm)\n0,0\n1,1\n", ":1: no column x_mm or line_x_mm (units mm) in the header (columns x (mm), y (mm))"),
    (f"root:x:0:0:{CANARY}:/root:/bin/bash\n", ":1: no column x_mm or line_x_mm (units mm) in the header (line with 1 "
                                               "field, not a header of column names)"),
    (f"TOKEN={CANARY}\tOTHER=1\n", ":1: no column x_mm or line_x_mm (units mm) in the header (line with 2 fields, "
                                   "not a header of column names)"),
    ("x_mm,y_mm\n0,0\n" + "9." * 40 + ",1\n", ":3: column x_mm: '9.9.9.9.9.9.9.9.9.9.9...' is not a number"),
    ("x_mm,y_mm\n0,0\n1\x002,1\n", ":3: not a text point file (control character 0x00)"),
])
def test_point_file_errors_do_not_quote_the_file(tmp_path: Path, text: str, message: str) -> None:
    from hil.errors import HilError
    from hil.track_build import read_points

    path = write(tmp_path / "p.csv", text)
    with pytest.raises(HilError) as info:
        read_points(path)
    assert str(info.value) == f"{path}{message}"


def test_point_file_has_a_point_limit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from device_models import track_io
    from hil.errors import HilError
    from hil.track_build import read_points

    monkeypatch.setattr(track_io, "MAX_POINTS", 3)
    path = write(tmp_path / "p.csv", "x_mm,y_mm\n# comment\n0,0\n1,0\n2,0\n3,0\n")
    with pytest.raises(HilError) as info:
        read_points(path)
    assert str(info.value) == f"{path}:6: more than 3 points (the limit of a point file)"

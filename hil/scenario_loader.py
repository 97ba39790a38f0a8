"""Load scenario files: safe YAML, ``extends`` merging, source lines, readable errors.

``load_scenario(path)`` returns a :class:`LoadedScenario` or raises
:class:`ScenarioError`, whose problems read ``file:line: field.path: message``.
Every field path of the merged document maps to the file and line that supplied
it, so a problem in a base file points into the base file.
"""

from __future__ import annotations

import difflib
import os
import re
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import UnionType
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from device_models.track import Track
from hil.errors import HilError
from hil.safe_read import MiB, Unreadable, check_name, read_text, resolve, visible
from hil.safe_read import problem as file_problem
from hil.scenario import SEGMENT_KINDS, Scenario
from hil.track_build import build_track

FieldPath = tuple[str | int, ...]
Source = tuple[str, int | None]  # (file as shown to the user, 1-based line)

MAX_NODES = 100_000  # a bigger document is an alias bomb, not a scenario (a scenario and its bases together)
MAX_DEPTH = 64  # mappings and lists nested deeper than this are not a scenario (nor a recursion error)
MAX_BYTES = 1 * MiB  # a scenario and its bases hold a few kB; more is refused before parsing
MAX_EXTENDS = 32  # files in one extends chain
MAX_INT_DIGITS = 4300  # Python's own limit for int <-> text; YAML integers beyond it are refused
_INT_LIMIT = 10**MAX_INT_DIGITS
SCENARIO_SUFFIXES = (".yaml", ".yml")
_YAML = "tag:yaml.org,2002:"
_MAP_TAG, _SEQ_TAG, _STR_TAG, _INT_TAG = _YAML + "map", _YAML + "seq", _YAML + "str", _YAML + "int"
_MERGE_TAG = _YAML + "merge"
_SCALAR_TAGS = frozenset(_YAML + t for t in ("str", "int", "float", "bool", "null"))


# --------------------------------------------------------------------------- results and errors
@dataclass(frozen=True)
class Problem:
    """One thing wrong with a scenario file."""

    file: str
    line: int | None
    field: str  # dotted field path, "" when the problem is not about one field
    message: str

    def __str__(self) -> str:
        """One line: control characters of the file name, the field and the message are escaped."""
        where = f"{self.file}:{self.line}" if self.line else self.file
        return ": ".join(visible(part) for part in (where, self.field, self.message) if part)


class ScenarioError(HilError):
    """A scenario file is invalid; ``problems`` lists every problem found."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        super().__init__("\n".join(map(str, problems)))


@dataclass
class LoadedScenario:
    """A validated scenario and where it came from.

    ``path`` is the file as given, ``base_dir`` its (absolute) folder, ``raw`` the
    merged document (``track.file`` made absolute), ``sources`` maps each field
    path to the (file, line) that supplied it, ``track`` is the built track of
    ``scenario.track`` (rebuild it if you replace the scenario's track).
    """

    scenario: Scenario
    path: Path
    base_dir: Path
    raw: dict[str, Any]
    sources: dict[FieldPath, Source] = field(repr=False)
    track: Track = field(repr=False)


@dataclass
class _Document:
    """One file's merged tree, before schema validation."""

    display: str
    real: Path
    raw: dict[str, Any]
    sources: dict[FieldPath, Source]
    files: dict[str, Path]  # shown name → real path, for every file of the extends chain
    track_file: str | None = None  # track.file as written, before it is made absolute


# --------------------------------------------------------------------------- public API
def load_scenario(path: str | os.PathLike[str]) -> LoadedScenario:
    """Read, merge, validate a scenario file and build its track; raise :class:`ScenarioError`."""
    doc = _read_document(Path(path))
    if doc.raw.get("base") is True:
        raise ScenarioError([_problem(doc.sources, ("base",), "a base file is extended by scenarios, not run")])
    return _validate(doc)


def check_file(path: str | os.PathLike[str]) -> LoadedScenario | None:
    """Validate a scenario or a base file (``base: true``): ``None`` for a valid base file."""
    doc = _read_document(Path(path))
    if doc.raw.get("base") is True:
        _check_base(doc)
        return None
    return _validate(doc)


# --------------------------------------------------------------------------- reading YAML
def _read_document(path: Path) -> _Document:
    """The merged document of ``path`` and its bases, with ``track.file`` made absolute."""
    doc = _read_chain(path, str(path), (), _Budget())
    _resolve_track_file(doc)
    return doc


@dataclass
class _Budget:
    """What one scenario and all its bases may spend together, so that a chain of 32 big files
    costs no more than one: bytes read, YAML nodes composed, values built."""

    bytes: int = MAX_BYTES
    nodes: int = 0
    values: int = 0


def _read_chain(path: Path, display: str, chain: tuple[Path, ...], budget: _Budget) -> _Document:
    """Parse ``path`` and, recursively, the files it extends; merge them (this file wins)."""
    real = resolve(path)
    raw, sources = _parse(_read_text(path, display, budget, bool(chain)), display, budget)
    doc = _Document(display, real, raw, sources, {display: real})
    if raw.get("extends") is None:
        return doc
    if len(chain) + 1 >= MAX_EXTENDS:
        message = f"more than {MAX_EXTENDS} files in one extends chain"
        raise ScenarioError([_problem(doc.sources, ("extends",), message)])
    base = _read_chain(*_extends_target(doc, chain + (real,)), chain + (real,), budget)
    return _merge_documents(base, doc)


def _read_text(path: Path, display: str, budget: _Budget, is_base: bool) -> str:
    """The text of a scenario file: a regular file, UTF-8, within what the chain may still read."""
    try:
        text = read_text(path, budget.bytes)
    except Unreadable as err:
        message = str(err)
        if is_base and message.startswith("too large"):
            message = f"too large (a scenario and its bases hold at most {MAX_BYTES / MiB:g} MiB together)"
        raise ScenarioError([Problem(display, err.line, "", f"cannot read: {message}")]) from None
    budget.bytes -= len(text)
    return text


class _Loader(yaml.SafeLoader):
    """The safe loader, bounded in depth and size, without YAML 1.1's dates and ``=``.

    No scenario field is a date, so ``2001-12-14`` (or ``2001-13-45``) is text, as in YAML 1.2
    and JSON Schema editors. Composing is recursive in PyYAML: :data:`MAX_DEPTH` stops a file of
    ``[[[[...`` before Python's recursion limit does, :data:`MAX_NODES` a file of a million items.
    """

    yaml_implicit_resolvers = {
        first: [(tag, regexp) for tag, regexp in resolvers if tag not in (_YAML + "timestamp", _YAML + "value")]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, text: str, display: str, budget: _Budget) -> None:
        super().__init__(text)
        self.display = display
        self.depth = 0
        self.budget = budget

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node | None:
        self.budget.nodes += 1
        if self.budget.nodes > MAX_NODES or self.depth >= MAX_DEPTH:
            line = self.peek_event().start_mark.line + 1
            message = (f"document too large (over {MAX_NODES} values)" if self.budget.nodes > MAX_NODES
                       else f"nested too deeply (over {MAX_DEPTH} levels of mappings and lists)")
            raise ScenarioError([Problem(self.display, line, "", message)])
        self.depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


def _parse(text: str, display: str, budget: _Budget) -> tuple[dict[str, Any], dict[FieldPath, Source]]:
    """Safe-load one YAML document into plain data plus a field path → (file, line) map."""
    loader = None
    try:
        loader = _Loader(text, display, budget)
        root = loader.get_single_node()
        if root is None:
            raise ScenarioError([Problem(display, None, "", "empty file: expected a mapping of sections")])
        walker = _Walker(loader, display, budget)
        data = walker.build(root, (), root.start_mark.line + 1)
    except yaml.MarkedYAMLError as err:
        raise ScenarioError([_yaml_problem(err, display)]) from None
    except yaml.YAMLError as err:  # reader errors (bad characters) carry a position only
        line = text.count("\n", 0, getattr(err, "position", 0)) + 1
        message = f"YAML syntax error: {_one_line(str(err).splitlines()[0])}"
        raise ScenarioError([Problem(display, line, "", message)]) from None
    finally:
        if loader is not None:
            loader.dispose()
    if walker.problems:
        raise ScenarioError(list(dict.fromkeys(walker.problems)))
    if not isinstance(data, dict):
        message = f"the top level must be a mapping of sections (name, track, robot, ...), got {_kind(data)}"
        raise ScenarioError([Problem(display, root.start_mark.line + 1, "", message)])
    return data, walker.sources


def _yaml_problem(err: yaml.MarkedYAMLError, display: str) -> Problem:
    """``YAML syntax error: problem (context at line N)``; unsupported tags say so."""
    mark = err.problem_mark or err.context_mark
    text = _clip(_one_line(err.problem or "").replace(_YAML, "!!"), 120)
    if err.context and err.context_mark and err.context_mark is not mark:
        text += f" ({_clip(_one_line(err.context), 80)} at line {err.context_mark.line + 1})"
    kind = "unsupported YAML" if isinstance(err, yaml.constructor.ConstructorError) else "YAML syntax error"
    return Problem(display, mark.line + 1 if mark else None, "", f"{kind}: {text}")


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _tag(tag: str) -> str:
    return _clip(tag.replace(_YAML, "!!"), 60)


class _Walker:
    """Builds plain data from a composed YAML node tree, recording each node's line.

    Only text, numbers, booleans, null, mappings and lists are built; any other tag is a
    problem. Merge keys (``<<``) are applied as YAML defines them: the mapping's own keys win
    over merged ones, an earlier merged mapping over a later one; a key written twice in one
    mapping is a problem.
    """

    def __init__(self, loader: _Loader, display: str, budget: _Budget) -> None:
        self.loader = loader
        self.display = display
        self.budget = budget
        self.sources: dict[FieldPath, Source] = {}
        self.problems: list[Problem] = []
        self._active: set[int] = set()

    def _tick(self, line: int) -> None:
        self.budget.values += 1
        if self.budget.values > MAX_NODES:
            raise ScenarioError([Problem(self.display, line, "", f"document too large (over {MAX_NODES} values)")])

    def _add(self, line: int, path: FieldPath, message: str) -> None:
        self.problems.append(Problem(self.display, line, _dotted(path), message))

    def build(self, node: yaml.Node, path: FieldPath, line: int) -> Any:
        self._tick(line)
        if len(path) > MAX_DEPTH:
            message = f"nested too deeply (over {MAX_DEPTH} levels of mappings and lists)"
            raise ScenarioError([Problem(self.display, line, "", message)])
        if id(node) in self._active:
            raise ScenarioError([Problem(self.display, line, _dotted(path), "recursive YAML alias")])
        self.sources[path] = (self.display, line)
        if isinstance(node, yaml.ScalarNode):
            return self._scalar(node, path, line)
        if (node.tag, type(node)) not in ((_MAP_TAG, yaml.MappingNode), (_SEQ_TAG, yaml.SequenceNode)):
            self._add(line, path, f"unsupported YAML tag '{_tag(node.tag)}' (a scenario holds text, numbers, "
                                  "true/false, null, lists and mappings)")
            return None
        self._active.add(id(node))
        try:
            if isinstance(node, yaml.MappingNode):
                return self._mapping(node, path)
            assert isinstance(node, yaml.SequenceNode)  # the only other tag let through above
            return self._sequence(node, path)
        finally:
            self._active.discard(id(node))

    def _scalar(self, node: yaml.ScalarNode, path: FieldPath, line: int) -> Any:
        """The value of a scalar of a supported tag, or ``None`` with a problem recorded."""
        tag = node.tag
        if tag not in _SCALAR_TAGS:
            self._add(line, path, f"unsupported YAML tag '{_tag(tag)}' (a scenario holds text, numbers, "
                                  "true/false, null, lists and mappings)")
            return None
        digits = node.value.lstrip("+-").replace("_", "")
        decimal = digits.isdigit() and not digits.startswith("0")  # YAML 1.1: a leading 0 is octal
        if tag == _INT_TAG and (len(digits) > 2 * MAX_INT_DIGITS or decimal and len(digits) > MAX_INT_DIGITS):
            self._add(line, path, f"an integer of {len(digits)} digits (at most {MAX_INT_DIGITS})")
            return None
        try:
            value = self.loader.construct_object(node)
        except Exception:  # noqa: BLE001 - !!int x, !!float '', !!bool maybe: whatever PyYAML raises
            self._add(line, path, f"cannot read {_show(node.value)} as {_tag(tag)}")
            return None
        if isinstance(value, int) and abs(value) >= _INT_LIMIT:  # 0x..., 0o..., 1:2:3 beyond 4300 digits
            self._add(line, path, f"integer too large (over {MAX_INT_DIGITS} digits)")
            return None
        if isinstance(value, str) and "\0" in value:  # "\0" in quotes: no name, file name or text holds one
            self._add(line, path, f"text with a NUL character: {_show(value)}")
            return None
        return value

    def _key(self, node: yaml.Node, path: FieldPath) -> str | None:
        """The text of a mapping key, or ``None`` with a problem recorded."""
        line = node.start_mark.line + 1
        if isinstance(node, yaml.ScalarNode) and node.tag == _STR_TAG:
            return node.value
        if isinstance(node, yaml.ScalarNode) and node.tag in _SCALAR_TAGS:
            before = len(self.problems)
            value = self._scalar(node, path, line)
            if len(self.problems) > before:
                return None
            got = _show(value)
        elif isinstance(node, yaml.ScalarNode):
            got = f"a value tagged '{_tag(node.tag)}'"
        else:
            got = "a mapping" if isinstance(node, yaml.MappingNode) else "a list"
        self._add(line, path, f"keys must be text, got {got}")
        return None

    def _pairs(self, node: yaml.MappingNode, path: FieldPath) -> dict[str, tuple[yaml.Node, yaml.Node]]:
        """The (key node, value node) that wins for each key of a mapping, merge keys applied."""
        out: dict[str, tuple[yaml.Node, yaml.Node]] = {}
        merges = []
        for key_node, value_node in node.value:
            line = key_node.start_mark.line + 1
            self._tick(line)
            if key_node.tag == _MERGE_TAG:
                merges.append((line, value_node))
                continue
            key = self._key(key_node, path)
            if key is None:
                continue
            if key in out:
                self._add(line, path + (key,), "duplicate key")
            else:
                out[key] = (key_node, value_node)
        for line, value_node in merges:
            for source in self._merge_sources(value_node, path, line):
                self._active.add(id(source))
                try:
                    for key, pair in self._pairs(source, path).items():
                        out.setdefault(key, pair)
                finally:
                    self._active.discard(id(source))
        return out

    def _merge_sources(self, node: yaml.Node, path: FieldPath, line: int) -> list[yaml.MappingNode]:
        """The mappings a merge key (``<<``) names: one mapping or a list of them."""
        items = node.value if isinstance(node, yaml.SequenceNode) and node.tag == _SEQ_TAG else [node]
        out = []
        for item in items:
            if not (isinstance(item, yaml.MappingNode) and item.tag == _MAP_TAG):
                self._add(line, path, "a merge key '<<' takes a mapping or a list of mappings (an alias such as *base)")
            elif id(item) in self._active:
                self._add(line, path, "recursive YAML alias")
            else:
                out.append(item)
        return out

    def _mapping(self, node: yaml.MappingNode, path: FieldPath) -> dict[str, Any]:
        return {key: self.build(value_node, path + (key,), key_node.start_mark.line + 1)
                for key, (key_node, value_node) in self._pairs(node, path).items()}

    def _sequence(self, node: yaml.SequenceNode, path: FieldPath) -> list[Any]:
        return [self.build(item, path + (i,), item.start_mark.line + 1) for i, item in enumerate(node.value)]


# --------------------------------------------------------------------------- extends
def _extends_target(doc: _Document, chain: tuple[Path, ...]) -> tuple[Path, str]:
    """The (path, shown name) of the file ``doc`` extends, checked to exist and not loop."""
    target = doc.raw["extends"]
    if not isinstance(target, str) or not target:
        raise ScenarioError([_problem(doc.sources, ("extends",), f"expected a file name, got {_show(target)}")])
    bad = check_name(target)
    if bad:
        raise ScenarioError([_problem(doc.sources, ("extends",), bad)])
    if os.path.splitext(target)[1].lower() not in SCENARIO_SUFFIXES:
        message = f"expected a scenario file ({' or '.join(SCENARIO_SUFFIXES)}), got {_show(target, 200)}"
        raise ScenarioError([_problem(doc.sources, ("extends",), message)])
    path = doc.real.parent / target
    display = os.path.normpath(os.path.join(os.path.dirname(doc.display), target))
    real = resolve(path)
    if real in chain:
        cycle = " → ".join(os.path.basename(p) for p in (*chain[chain.index(real):], path))
        raise ScenarioError([_problem(doc.sources, ("extends",), f"cycle: {cycle}")])
    why = file_problem(path)
    if why == "no such file":
        raise ScenarioError([_problem(doc.sources, ("extends",), f"no such file '{path}' ({target})")])
    if why:
        raise ScenarioError([_problem(doc.sources, ("extends",), f"{_show(target, 200)}: {why}")])
    return path, display


def _merge_documents(base: _Document, over: _Document) -> _Document:
    """``over`` on top of ``base``: mappings merge key by key, anything else replaces."""
    base.raw.pop("base", None)  # being a base file is not inherited
    sources = dict(over.sources)
    raw = _merge(base.raw, over.raw, (), base.sources, sources)
    return _Document(over.display, over.real, raw, sources, {**base.files, **over.files})


def _merge(base: Any, over: Any, path: FieldPath, base_sources: dict[FieldPath, Source],
           sources: dict[FieldPath, Source]) -> Any:
    if not (isinstance(base, dict) and isinstance(over, dict)):
        return over
    merged = dict(over)
    for key, value in base.items():
        if key in over:
            merged[key] = _merge(value, over[key], path + (key,), base_sources, sources)
        else:
            merged[key] = value
            sub = path + (key,)
            sources.update((p, s) for p, s in base_sources.items() if p[: len(sub)] == sub)
    return merged


def _resolve_track_file(doc: _Document) -> None:
    """Make ``track.file`` absolute, relative to the file that wrote it."""
    track = doc.raw.get("track")
    if isinstance(track, dict) and isinstance(track.get("file"), str):
        writer = doc.files[doc.sources[("track", "file")][0]]
        doc.track_file = track["file"]
        if not check_name(track["file"]):  # a NUL byte stays as written; _missing_track_file says so
            track["file"] = str(resolve(writer.parent / track["file"]))


# --------------------------------------------------------------------------- validation
def _validate(doc: _Document) -> LoadedScenario:
    problems = _missing_track_file(doc)
    try:
        scenario = Scenario.model_validate(doc.raw)
    except ValidationError as err:
        raise ScenarioError(_schema_problems(err, doc) + problems) from None
    if problems:
        raise ScenarioError(problems)
    return LoadedScenario(scenario, Path(doc.display), doc.real.parent, doc.raw, doc.sources,
                          _build_track(scenario, doc))


def _check_base(doc: _Document) -> None:
    """Validate a base file: as a scenario, except that it may omit ``name`` and ``track``."""
    problems = _missing_track_file(doc)
    try:
        Scenario.model_validate(doc.raw)
    except ValidationError as err:
        problems = _schema_problems(err, doc, optional=frozenset({("name",), ("track",)})) + problems
    if problems:
        raise ScenarioError(problems)


def _missing_track_file(doc: _Document) -> list[Problem]:
    """``track.file`` is not a regular file (missing, a folder, a device, a FIFO, a symlink loop...)."""
    why = None if doc.track_file is None else file_problem(doc.raw["track"]["file"])
    if why is None:
        return []
    if why == "no such file":
        message = f"no such file {_show(doc.track_file, 200)} ({doc.raw['track']['file']})"
    else:
        message = f"{_show(doc.track_file, 200)}: {why}"
    return [_problem(doc.sources, ("track", "file"), message)]


def _build_track(scenario: Scenario, doc: _Document) -> Track:
    """Build the track geometry; report its errors on the ``track.file`` (or ``track``) line."""
    try:
        return build_track(scenario.track, doc.real.parent)
    except HilError as err:
        field_path = ("track", "file") if scenario.track.file else ("track",)
        raise ScenarioError([_problem(doc.sources, field_path, str(err))]) from None
    except (ArithmeticError, ValueError, MemoryError) as err:  # geometry no schema range caught: a line, not a trace
        message = f"cannot build this track ({type(err).__name__}: {_clip(str(err), 80)}); check its lengths and radii"
        raise ScenarioError([_problem(doc.sources, ("track",), message)]) from None


# --------------------------------------------------------------------------- pydantic errors → problems
def _schema_problems(err: ValidationError, doc: _Document,
                     optional: frozenset[FieldPath] = frozenset()) -> list[Problem]:
    """One problem per pydantic error; a missing key listed in ``optional`` is no problem."""
    problems = []
    for error in err.errors():
        if error["type"] == "missing" and error["loc"] in optional:
            continue
        loc = _clean_loc(error["loc"], doc.raw, error["type"])
        problems.append(_problem(doc.sources, loc, _message(error, loc)))
    return sorted(problems, key=lambda p: (p.file, p.line or 0))


def _clean_loc(loc: tuple[Any, ...], raw: Any, kind: str) -> FieldPath:
    """Drop the union tags pydantic puts into ``loc`` (parts that name nothing in the data).

    A part that is absent from the data is kept only when it is the missing key itself.
    """
    out: list[str | int] = []
    node = raw
    for i, part in enumerate(loc):
        in_dict = isinstance(node, dict) and part in node
        if in_dict or isinstance(node, list) and isinstance(part, int) and part < len(node):
            out.append(part)
            node = node[part]
        elif i == len(loc) - 1 and kind == "missing":
            out.append(part)
    return tuple(out)


def _message(error: Mapping[str, Any], loc: FieldPath) -> str:
    kind, value, ctx = error["type"], error.get("input"), error.get("ctx") or {}
    if kind == "extra_forbidden":
        return _unknown_key(str(loc[-1]), _allowed_keys(loc[:-1]))
    if kind == "segment_kind":
        return _segment_kind_message(value)
    if kind == "missing":
        return "required item is missing" if isinstance(loc[-1], int) else "required key is missing"
    if kind in _EXPECTED:
        hint = ""
        if kind == "float_type" and isinstance(value, str) and _YAML11_EXPONENT.fullmatch(value.strip()):
            hint = " (YAML 1.1 reads an exponent without a dot and a sign as text: write e.g. 1.0e+3)"
        return f"expected {_EXPECTED[kind]}, got {_show(value)}{hint}"
    if kind in _COMPARE:
        op, key = _COMPARE[kind]
        return f"must be {op} {ctx[key]:g}, got {_show(value)}"
    if kind == "literal_error":
        return f"expected {ctx['expected']}, got {_show(value)}"
    if kind in ("too_short", "too_long"):
        return f"expected {_count(ctx)} items, got {ctx.get('actual_length')}"
    if kind in ("value_error", "assertion_error"):
        return str(ctx.get("error", error["msg"]))
    return error["msg"][0].lower() + error["msg"][1:]


_YAML11_EXPONENT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")  # 1e3, 2.5E-4: numbers YAML 1.1 reads as text
_EXPECTED = {
    "float_type": "a number", "float_parsing": "a number", "finite_number": "a finite number",
    "int_type": "an integer", "int_parsing": "an integer", "int_from_float": "an integer",
    "bool_type": "true or false", "bool_parsing": "true or false", "string_type": "text",
    "list_type": "a list", "tuple_type": "a list", "model_type": "a mapping", "dict_type": "a mapping",
    "model_attributes_type": "a mapping",
}
_COMPARE = {"greater_than": (">", "gt"), "greater_than_equal": ("≥", "ge"),
            "less_than": ("<", "lt"), "less_than_equal": ("≤", "le")}


def _count(ctx: dict[str, Any]) -> str:
    lo, hi = ctx.get("min_length"), ctx.get("max_length")
    if lo == hi:
        return str(lo)
    if hi is None:
        return f"at least {lo}"
    return f"at most {hi}" if lo is None else f"{lo} to {hi}"


def _unknown_key(key: str, allowed: list[str]) -> str:
    """``unknown key 'radius' (typo of 'radius_mm'?)``; the key quoted, clipped and escaped."""
    shown = _show(key, 60)
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6) if len(key) <= 60 else []
    if close:
        return f"unknown key {shown} (typo of '{close[0]}'?)"
    return f"unknown key {shown} (allowed: {', '.join(allowed)})" if allowed else f"unknown key {shown}"


def _segment_kind_message(value: Any) -> str:
    kinds = ", ".join(f"'{k}'" for k in SEGMENT_KINDS)
    if not isinstance(value, dict):
        return f"expected a mapping with one of {kinds}, got {_show(value)}"
    given = [str(k) for k in value]
    if len(given) == 1:
        return _unknown_key(given[0], list(SEGMENT_KINDS)).replace("unknown key", "unknown segment kind")
    shown = ", ".join(_show(k) for k in given[:5]) + (", ..." if len(given) > 5 else "")
    return f"a segment has exactly one of {kinds}, got {shown or 'none'}"


def _allowed_keys(loc: FieldPath) -> list[str]:
    """Field names of the model(s) at ``loc`` in the schema."""
    types: list[Any] = [Scenario]
    for part in loc:
        types = [child for tp in types for child in _children(tp, part)]
    names = {name for tp in types for t in _members(tp) if _is_model(t) for name in t.model_fields}
    return sorted(names)


def _children(tp: Any, part: str | int) -> list[Any]:
    out = []
    for t in _members(tp):
        if _is_model(t) and isinstance(part, str) and part in t.model_fields:
            out.append(t.model_fields[part].annotation)
        elif isinstance(part, int) and typing.get_origin(t) in (list, tuple):
            out.extend(typing.get_args(t))
    return out


def _members(tp: Any) -> list[Any]:
    """``tp`` with ``Annotated`` and unions unwrapped."""
    if typing.get_origin(tp) is typing.Annotated:
        return _members(typing.get_args(tp)[0])
    if typing.get_origin(tp) in (typing.Union, UnionType):
        return [m for arg in typing.get_args(tp) for m in _members(arg)]
    return [tp]


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


# --------------------------------------------------------------------------- helpers
def _problem(sources: dict[FieldPath, Source], path: FieldPath, message: str) -> Problem:
    file, line = _source_of(sources, path)
    return Problem(file, line, _dotted(path), message)


def _source_of(sources: dict[FieldPath, Source], path: FieldPath) -> Source:
    """Source of ``path``, or of its nearest ancestor present in the files (the root always is)."""
    return next(sources[path[:n]] for n in range(len(path), -1, -1) if path[:n] in sources)


def _dotted(path: FieldPath) -> str:
    return ".".join(_clip(str(part), 60) for part in path)


def _clip(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _show(value: Any, limit: int = 40) -> str:
    """A short, YAML-flavoured rendering of a value for messages (text quoted, control characters escaped)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(_clip(value, limit))
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, int) and abs(value) >= 10**20:
        return f"an integer of {len(str(abs(value)))} digits"
    if isinstance(value, (int, float)):
        return str(value)
    return f"a value of type {type(value).__name__}"


def _kind(value: Any) -> str:
    """What a value is, without showing it (for files that may not be scenarios at all)."""
    if value is None or isinstance(value, (bool, dict, list, tuple)):
        return _show(value)
    return {str: "text", int: "a number", float: "a number"}.get(type(value), "a value")

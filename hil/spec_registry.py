"""The spec registry: each spec is one registered function with its parameter model and its comparators.

A spec is registered with :func:`spec`::

    class LapTimeSpec(Strict):
        max_s: float = Field(60.0, gt=0)

    @spec("lap_time", LapTimeSpec, Measurement("s", "s", "le", "max_s", better="lower"),
          judges="fast-lap time")
    def lap_time(run, params) -> dict[str, Measured] | NotApplicable | None:
        ...

The function measures; the registry compares (``le`` ≤, ``ge`` ≥, ``range`` within
[low, high], ``eq`` equals) against the limit each :class:`Measurement` names — a field
of the parameter model (two for a range), a number, or a function of the parameters
and the run — and builds the :class:`Verdict`\\ s. From the registry come the
scenario's ``specs`` section (:func:`specs_model`), :data:`SPEC_NAMES` (via
:func:`spec_names`), the table in ``docs/scenario-format.md`` (:func:`docs_table`)
and which way each measurement is better (:func:`better_directions`).

A spec whose parameter model is ``None`` is judged on every run (``lap_completed``,
``target_link``); the others only when a scenario names them. Specs from outside the
package are modules named in the entry-point group :data:`PLUGIN_GROUP`, imported
(:func:`load_plugins`) before the scenario schema is built.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from importlib.metadata import entry_points
from typing import Any, Literal

from pydantic import BaseModel, Field, create_model

from hil.errors import HilError
from hil.model_base import Strict
from hil.numbers import COMPARATOR_SIGNS

PLUGIN_GROUP = "lf_hil.specs"
COUNT_UNITS = ("lap", "event")  # units of counts: "1 lap", "2 events"
Comparator = Literal["le", "ge", "range", "eq"]
Limit = str | tuple[str, str] | float | Callable[[Any, Any], "float | tuple[float, float]"]


@dataclass(frozen=True)
class Verdict:
    """A measured value beside its limit: passed (True), failed (False) or not applicable (None)."""

    name: str          # spec name (see spec_names())
    measurement: str   # what was measured, e.g. "overshoot_mm"
    passed: bool | None  # None: n/a, the spec cannot apply to this run (``detail`` says why)
    value: float | None
    limit: float | tuple[float, float] | None
    unit: str
    where_s_m: float | None = None
    where_t_s: float | None = None
    detail: str = ""   # what went wrong (or why n/a), in words, where a number alone does not say it
    comparator: Comparator = "le"

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def applicable(self) -> bool:
        return self.passed is not None

    @property
    def failed(self) -> bool:
        return self.passed is False

    @property
    def result(self) -> str:
        """``PASS``, ``FAIL`` or ``n/a``."""
        return "n/a" if self.passed is None else ("PASS" if self.passed else "FAIL")

    def quantity(self, x: float | None) -> str:
        """``x`` with the verdict's unit, counts in the plural where they are not one."""
        if x is None:
            return "—"
        if not self.unit:
            return f"{x:.4g}"
        plural = "s" if self.unit in COUNT_UNITS and x != 1 else ""
        return f"{x:.4g} {self.unit}{plural}"

    def value_text(self) -> str:
        if self.comparator == "eq" and self.unit in COUNT_UNITS and self.value is not None:
            return f"{self.value:.4g} of {self.limit:.4g} {self.unit}s"  # "1 of 1 laps"
        return self.quantity(self.value)

    def limit_text(self) -> str:
        if self.limit is None:
            return ""
        if isinstance(self.limit, tuple):  # the comparator is "range"
            low, high = self.limit
            return f"in [{low:.4g}, {self.quantity(high)}]"
        return f"{COMPARATOR_SIGNS[self.comparator]} {self.quantity(self.limit)}"

    def describe(self) -> str:
        detail = f" — {self.detail}" if self.detail else ""
        if self.passed is None:
            return f"{self.name}.{self.measurement}: n/a{detail}"
        where = f" at s = {self.where_s_m:.2f} m" if self.where_s_m is not None else ""
        return (f"{self.name}.{self.measurement} = {self.value_text()}, limit {self.limit_text()}, "
                f"{self.result}{where}{detail}")


@dataclass(frozen=True)
class Measured:
    """What a spec function measured for one measurement.

    ``failed``: the measurement fails whatever its value (e.g. the time of a lap that did not finish).
    """

    value: float
    where_s_m: float | None = None
    where_t_s: float | None = None
    detail: str = ""
    failed: bool = False


@dataclass(frozen=True)
class NotApplicable:
    """The spec (or one measurement) cannot apply to this run; ``reason`` says why (e.g. no right angle)."""

    reason: str


@dataclass(frozen=True)
class Measurement:
    """One measured quantity of a spec and how it is judged.

    ``limit``: a field of the parameter model (a pair of fields for ``range``), a number,
    or ``f(params, run)``; ``limit_doc`` says in words what a function's limit is (docs).
    ``better``: which way the value improves (``lower``, ``higher``; ``None`` for an
    ``eq`` comparison), for comparing two runs.
    """

    name: str
    unit: str
    comparator: Comparator
    limit: Limit
    better: Literal["lower", "higher"] | None = None
    limit_doc: str = ""

    def limit_of(self, params, run) -> float | tuple[float, float]:
        if callable(self.limit):
            return self.limit(params, run)
        if isinstance(self.limit, str):
            return float(getattr(params, self.limit))
        if isinstance(self.limit, tuple):
            return float(getattr(params, self.limit[0])), float(getattr(params, self.limit[1]))
        return float(self.limit)

    def passes(self, value: float, limit) -> bool:
        if self.comparator == "le":
            return value <= limit
        if self.comparator == "ge":
            return value >= limit
        if self.comparator == "range":
            return limit[0] <= value <= limit[1]
        return value == limit

    def doc(self) -> str:
        if self.limit_doc:
            limit = self.limit_doc
        elif isinstance(self.limit, str):
            limit = f"`{self.limit}`"
        elif isinstance(self.limit, tuple):
            limit = f"[`{self.limit[0]}`, `{self.limit[1]}`]"
        else:
            limit = f"{self.limit:g}"
        return f"`{self.name}` {COMPARATOR_SIGNS[self.comparator]} {limit}"


SpecResult = dict[str, "Measured | NotApplicable"] | NotApplicable | None


@dataclass(frozen=True)
class SpecDef:
    """A registered spec: ``judge(run, params)`` → measurements by name, ``NotApplicable``, or ``None``
    (not judged on this run, e.g. ``target_link`` on an in-process target). A measurement missing
    from the answer is not judged either."""

    name: str
    params: type[BaseModel] | None
    measurements: tuple[Measurement, ...]
    judge: Callable[[Any, Any], SpecResult]
    judges: str  # what it judges, one line (docs table)

    def verdicts(self, run, params) -> list[Verdict]:
        got = self.judge(run, params)
        if got is None:
            return []
        out = []
        for m in self.measurements:
            answer = got if isinstance(got, NotApplicable) else got.get(m.name)
            if answer is None:
                continue
            limit = m.limit_of(params, run)
            if isinstance(answer, NotApplicable):
                out.append(Verdict(self.name, m.name, None, None, limit, m.unit, detail=answer.reason,
                                   comparator=m.comparator))
                continue
            value = float(answer.value)
            passed = not answer.failed and bool(m.passes(value, limit))
            out.append(Verdict(self.name, m.name, passed, value, limit, m.unit,
                               None if answer.where_s_m is None else float(answer.where_s_m),
                               None if answer.where_t_s is None else float(answer.where_t_s),
                               answer.detail, m.comparator))
        return out


REGISTRY: dict[str, SpecDef] = {}
_built: list[type[BaseModel]] = []  # the specs model, once built: later registrations would miss the schema


def spec(name: str, params: type[BaseModel] | None, *measurements: Measurement, judges: str):
    """Register the decorated function as spec ``name`` (see the module docstring)."""
    if not name.isidentifier():
        raise ValueError(f"spec name {name!r} is not an identifier")

    def register(fn):
        if name in REGISTRY:
            raise ValueError(f"spec {name!r} is registered twice ({REGISTRY[name].judge.__module__}, {fn.__module__})")
        if _built and params is not None:
            raise ValueError(f"spec {name!r} registered after the scenario schema was built: "
                             f"name its module in the entry-point group {PLUGIN_GROUP!r}")
        for m in measurements:
            if m.comparator not in COMPARATOR_SIGNS:
                raise ValueError(f"spec {name!r}.{m.name}: comparator {m.comparator!r} is not one of "
                                 f"{', '.join(COMPARATOR_SIGNS)}")
        REGISTRY[name] = SpecDef(name, params, tuple(measurements), fn, judges)
        return fn

    return register


def load_plugins() -> None:
    """Import the modules of the entry-point group ``lf_hil.specs`` (each registers its specs)."""
    for ep in entry_points(group=PLUGIN_GROUP):
        try:
            ep.load()
        except Exception as err:
            raise HilError(f"spec plugin '{ep.name}' ({ep.value}): cannot import: {type(err).__name__}: {err}") \
                from None


def specs_model(module: str = "hil.scenario") -> type[BaseModel]:
    """The scenario's ``specs`` section: one optional field per registered spec with parameters.

    Built once; ``module`` is where it lives as ``SpecsSpec`` (so that scenarios pickle)."""
    if _built:
        return _built[0]
    fields: dict[str, Any] = {d.name: (d.params | None, Field(None, description=d.judges))
              for d in REGISTRY.values() if d.params is not None}
    model = create_model("SpecsSpec", __base__=Strict, __module__=module, __doc__="Limits of the specs a run must "
                         "meet; a spec left out is not judged.", **fields)
    _built.append(model)
    return model


def spec_names() -> tuple[str, ...]:
    """Every registered spec's name, in registration order (the vocabulary of ``Verdict.name``)."""
    return tuple(REGISTRY)


def better_directions() -> dict[str, str]:
    """``SPEC.MEASUREMENT`` → ``"lower"`` or ``"higher"``: which way each measurement improves."""
    return {f"{d.name}.{m.name}": m.better for d in REGISTRY.values() for m in d.measurements if m.better}


def docs_table() -> str:
    """The markdown table of the scenario's specs (docs/scenario-format.md)."""
    rows = ["| spec | keys (defaults) | measurements | judges |", "|---|---|---|---|"]
    for d in REGISTRY.values():
        if d.params is None:
            continue
        keys = ", ".join(f"`{k}` ({_default(f)})" for k, f in d.params.model_fields.items())
        rows.append(f"| `{d.name}` | {keys} | {', '.join(m.doc() for m in d.measurements)} | {d.judges} |")
    return "\n".join(rows)


def _default(field) -> str:
    value = field.default
    return f"`{value}`" if isinstance(value, str) else f"{value:g}" if isinstance(value, float) else str(value)

"""Numbers as the terminal shows them: the digits chosen per quantity, ± with its n.

One place decides how many decimals a quantity gets (mm to 0.1, s to 0.01, % to 0.01,
m/s to 0.001, ratios to 0.001, counts whole), so a table, a summary line and a note
say the same value the same way. A mean over several seeds is ``12.0 ± 0.3 mm`` with
the ± (the standard error of the mean) and n said once — in the text or in a header
(:data:`SEM_NOTE`); over one seed it has no ±.
"""

from __future__ import annotations

import math

# decimals per unit; a unit not here gets 4 significant digits
DECIMALS: dict[str, int] = {
    "mm": 1, "m": 2, "km": 3, "s": 2, "ms": 2, "%": 2, "m/s": 3, "m/s²": 2, "mps": 3, "rad": 3, "deg": 1, "°": 1,
    "Hz": 0, "kHz": 2, "": 3,
}
COUNT = "#"  # the unit of a count without a noun (``sign_changes``): whole numbers, shown without a unit
COUNT_UNITS = ("lap", "event", "seed", "run", "step", "trial", "offset", COUNT)  # counts: whole numbers
METRIC_UNITS = {"mm": "mm", "pct": "%", "mps2": "m/s²", "mps": "m/s", "ms": "ms", "s": "s", "m": "m", "ratio": ""}
UNKNOWN = "?"  # a quantity whose unit its name does not say: 4 significant digits
SEM_NOTE = "± SEM"  # what the ± of a mean over seeds is


def plural(n: float, noun: str) -> str:
    """``1 run``, ``7 runs``, ``0 runs``."""
    return f"{n:g} {noun}" + ("" if n == 1 else "s")


def metric_unit(metric: str) -> str:
    """The unit of a metric or a verdict from its name's last word: ``lap_time_s`` → ``s``,
    ``corner_speed_mps`` → ``m/s``, ``lap_time.s`` → ``s``, ``corner_ratio`` → ``""``; else :data:`UNKNOWN`."""
    last = metric.replace(".", "_").rsplit("_", 1)[-1]
    return METRIC_UNITS.get(last, UNKNOWN) if "_" in metric or "." in metric else UNKNOWN


def decimals(unit: str) -> int | None:
    """Decimals of a quantity in ``unit``: 0 for counts, None (4 significant digits) for a unit not known."""
    return 0 if unit in COUNT_UNITS else DECIMALS.get(unit)


def number(x: float | None, unit: str = "") -> str:
    """``x`` with the digits of its unit, no unit: ``number(0.81193, "mm")`` → ``0.8``; None → ``—``."""
    if x is None:
        return "—"
    x = float(x)
    if not math.isfinite(x):
        return "∞" if x > 0 else ("−∞" if x < 0 else "nan")
    places = decimals(unit)
    if places is None:
        return f"{x:.4g}"
    if unit in COUNT_UNITS and x != round(x):
        places = 1  # a mean of counts
    text = f"{x:.{places}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text  # no "-0.0"


def quantity(x: float | None, unit: str = "") -> str:
    """``x`` and its unit: ``12.3 mm``, ``0.88 m``, ``2 laps``, ``1 lap``, ``0.976`` (a ratio)."""
    return number(x, unit) if x is None else _with_unit(number(x, unit), x, unit)


def mean_sem(mean: float | None, sem: float | None, n: int, unit: str = "", *, say_n: bool = True) -> str:
    """A mean over ``n`` samples: ``12.0 ± 0.3 mm (± SEM, n = 7)``; ``say_n=False`` leaves the
    parenthesis to a header (:func:`sem_header`). One sample has no ±: ``12.0 mm (n = 1)``."""
    if mean is None or n < 1:
        return "—"
    unit_text = "" if not unit or unit in (*COUNT_UNITS, UNKNOWN) else f" {unit}"  # counts: the header names them
    if n == 1 or sem is None:
        return f"{number(mean, unit)}{unit_text}" + (" (n = 1)" if say_n else "")
    return f"{number(mean, unit)} ± {number(sem, unit)}{unit_text}" + (f" ({SEM_NOTE}, n = {n})" if say_n else "")


def sem_header(n: int | str) -> str:
    """The header that says once what the ± of a table's cells are: ``mean ± SEM, n = 7``."""
    return f"mean {SEM_NOTE}, n = {n}" if n != 1 else "n = 1, no ±"


def where(s_m: float | None, t_s: float | None = None) -> str:
    """``s = 0.88 m`` (and ``t = 2.91 s``): where along a lap something happened."""
    parts = []
    if s_m is not None:
        parts.append(f"s = {number(s_m, 'm')} m")
    if t_s is not None:
        parts.append(f"t = {number(t_s, 's')} s")
    return ", ".join(parts)


def duration(seconds: float) -> str:
    """A wall time or an ETA: ``0.4 s``, ``12 s``, ``3 min 5 s``, ``1 h 2 min``."""
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    if seconds < 10:
        return f"{seconds:.1f} s"
    whole = int(round(seconds))
    if whole < 60:
        return f"{whole} s"
    if whole < 3600:
        return f"{whole // 60} min {whole % 60} s"
    return f"{whole // 3600} h {whole % 3600 // 60} min"


COMPARATOR_SIGNS = {"le": "≤", "ge": "≥", "eq": "=", "range": "in"}
BROKEN_SIGNS = {"le": ">", "ge": "<", "eq": "≠", "range": "outside"}


def signed(x: float | None, unit: str = "") -> str:
    """A difference with its sign: ``+1.2``, ``−0.3``, ``0.0``; None or NaN → ``—``."""
    if x is None or math.isnan(x):
        return "—"
    text = number(abs(x), unit)
    return text if float(text) == 0 else ("+" if x > 0 else "−") + text


def limit_number(x: float) -> str:
    """A limit as the scenario set it (``150``, ``63.5``, ``0.001``): a setting, not a measurement."""
    return f"{float(x):g}"


def beside(x: float | None, limit: float | tuple[float, float] | None, unit: str = "") -> str:
    """``x`` with its unit's digits, more where fewer would compare with the limit otherwise than ``x``
    does (60.04 beside 60 is not "60.0"; 1.27 beside 1.28722 is not "1.3")."""
    if x is None or limit is None:
        return number(x, unit)
    places = decimals(unit)
    if places is None or not math.isfinite(float(x)):
        return number(x, unit)
    bounds = [float(b) for b in (limit if isinstance(limit, tuple | list) else (limit,))]

    def sign(v: float, b: float) -> int:
        return (v > b) - (v < b)

    text = number(x, unit)
    while places < 8 and any(sign(float(text), b) != sign(float(x), b) for b in bounds):
        places += 1
        text = f"{float(x):.{places}f}"
    return text


def _with_unit(text: str, x: float, unit: str) -> str:
    if not unit or unit in (COUNT, UNKNOWN):
        return text
    if unit in COUNT_UNITS:
        return f"{text} {unit}" + ("" if float(x) == 1 else "s")
    return f"{text} {unit}"


def verdict_unit(measurement: str, unit: str) -> str:
    """The unit a verdict's digits follow: a measurement without a unit is a ratio (``*_ratio``: 0.001)
    or else a count (``sign_changes``: whole numbers, :data:`COUNT`)."""
    return unit if unit or measurement.endswith("ratio") else COUNT


def verdict_value(value: float | None, limit, unit: str, comparator: str = "le") -> str:
    """A verdict's measured value: ``60.04 mm``, ``2 of 2 laps`` (``1 of 1 laps``), ``0.976``; ``""`` when n/a."""
    if value is None:
        return ""
    if comparator == "eq" and unit in COUNT_UNITS and isinstance(limit, int | float):
        return f"{number(value, unit)} of {limit_number(limit)} {unit}s"  # "1 of 1 laps", as the registry says
    return _with_unit(beside(value, limit, unit), value, unit)


def verdict_limit(limit, unit: str, comparator: str = "le") -> str:
    """A verdict's limit: ``≤ 150 mm``, ``= 2 laps``, ``in [0.5, 1.5]``."""
    return _limit_text(limit, unit, comparator, COMPARATOR_SIGNS)


def broken_limit(limit, unit: str, comparator: str = "le") -> str:
    """The limit a failed value broke, as the failure reads: ``> 150 mm``, ``≠ 2 laps``, ``outside [a, b]``."""
    return _limit_text(limit, unit, comparator, BROKEN_SIGNS)


def _limit_text(limit, unit: str, comparator: str, signs: dict[str, str]) -> str:
    if limit is None:
        return ""
    if comparator == "range":
        low, high = limit
        return f"{signs['range']} [{limit_number(low)}, {_with_unit(limit_number(high), high, unit)}]"
    return f"{signs.get(comparator, comparator)} {_with_unit(limit_number(limit), limit, unit)}"

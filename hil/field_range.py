"""Physical ranges of scenario and spec fields: in the JSON Schema, and in the error message.

``Annotated[float, ranged(lo, hi)]`` is a number (``Annotated[int, ranged(lo, hi, kind=int)]``
an integer) with pydantic bounds, so that the range lands in the generated JSON Schema
(``minimum``/``exclusiveMinimum``/...), and a value outside it is reported with the whole range
and the unit that the field's name ends in: ``must be ≥ 1 and ≤ 1e5 mm, got 1e+15``.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import Field, ValidationError, ValidationInfo, ValidatorFunctionWrapHandler, WrapValidator
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

# a field name's suffix → the unit shown in messages (longest suffix first)
UNITS = (
    ("_dps_per_rthz", "deg/s/√Hz"), ("_counts_per_rev", "counts/rev"), ("_per_offset_mm", "mm per mm of offset"),
    ("_kgm2", "kg·m²"), ("_mps2", "m/s²"), ("_mps", "m/s"), ("_rpm", "rpm"), ("_ohm", "Ω"), ("_deg", "deg"),
    ("_dps", "deg/s"), ("_hz", "Hz"), ("_mm", "mm"), ("_kg", "kg"), ("_nm", "N·m"), ("_ut", "µT"), ("_mg", "mg"),
    ("_counts", "counts"), ("_steps", "steps"), ("_pct", "%"), ("_s", "s"), ("_a", "A"), ("_v", "V"),
)
_BOUND_ERRORS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}
_TYPE_ERRORS = {"float_type", "float_parsing", "finite_number"}
_INT_ERRORS = {"int_type", "int_from_float", "int_parsing"}
_LONG_INT_DIGITS = 20  # a longer integer is shown by its number of digits


def unit_of(field_name: str | None) -> str:
    """The unit a field's name ends in (``radius_mm`` → ``mm``), or ``""``."""
    for suffix, unit in UNITS:
        if field_name and field_name.endswith(suffix):
            return unit
    return ""


def number_text(value: float) -> str:
    """A bound, short: ``0.1``, ``1000``, ``1e5``, ``1e-7``, ``4294967295``."""
    if float(value).is_integer() and abs(value) < 1e5:
        return str(int(value))
    if isinstance(value, int):
        return str(value)
    text = f"{value:g}"
    mantissa, _, exponent = text.partition("e")
    return f"{mantissa}e{int(exponent)}" if exponent else text


def value_text(value: Any) -> str:
    """The value a user wrote, short (a giant integer by its number of digits)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**_LONG_INT_DIGITS:
        bits = abs(value).bit_length()  # str() of an integer of over 4300 digits is refused by Python
        digits = len(str(abs(value))) if bits < 14_000 else f"about {int(bits * math.log10(2)) + 1}"
        return f"an integer of {digits} digits"
    if isinstance(value, float):
        text = repr(value)
        return text if "e" in text or len(text) <= 12 else f"{value:.6g}"
    return str(value)


def range_text(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool, unit: str) -> str:
    """``≥ 1 and ≤ 1e5 mm``, ``> 0 and ≤ 10 m/s``, ``≥ 0 counts``."""
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '≥'} {number_text(lo)}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '≤'} {number_text(hi)}")
    return " and ".join(parts) + (f" {unit}" if unit else "")


def ranged(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False, hi_open: bool = False,
           kind: type = float, unit: str | None = None, description: str | None = None) -> FieldInfo:
    """The metadata of a ``kind`` (float or int) in [lo, hi] (``lo_open``/``hi_open``: the bound excluded).

    Used as ``Annotated[kind, ranged(...)]`` (a type checker reads the ``kind``); ``unit``
    overrides the unit found from the field's name (``""``: none).
    """
    def check(value: Any, handler: ValidatorFunctionWrapHandler, info: ValidationInfo) -> Any:
        try:
            return handler(value)
        except ValidationError as err:
            kinds = {e["type"] for e in err.errors()}
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            shown = unit if unit is not None else unit_of(info.field_name)
            bounds = range_text(lo, hi, lo_open, hi_open, shown)
            if number and (kinds & _BOUND_ERRORS or isinstance(value, int) and kinds & _TYPE_ERRORS):
                text = f"must be {bounds}, got {value_text(value)}"  # out of range, or too big for a float
            elif kind is int and isinstance(value, float) and kinds & _INT_ERRORS:
                text = f"expected an integer {bounds}, got {value_text(value)}"
            else:
                raise
            raise PydanticCustomError("number_range", "{text}", {"text": text}) from None

    low, high = (None, lo) if lo_open else (lo, None), (None, hi) if hi_open else (hi, None)
    field: FieldInfo = Field(description=description, ge=low[0], gt=low[1], le=high[0], lt=high[1])
    field.metadata.append(WrapValidator(check))  # after the bounds: it rewords their errors
    return field

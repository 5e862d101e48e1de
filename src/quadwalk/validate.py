"""The one check of a user's number, for the library's readers and the editor server.

A number from JSON may be a boolean, a string, ``NaN`` or an integer of 400
digits (``float()`` of which overflows): :func:`number` refuses each with an
:class:`~quadwalk.errors.InputError` naming the field, comparing before it
converts; :func:`shown` prints any value short enough for a one-line message.
"""

from __future__ import annotations

import json
import math
from typing import Any, Literal

from quadwalk.errors import InputError, Name, Ref

#: Largest magnitude taken as a number (beyond, a JSON integer is refused unconverted).
HUGE = 1e300


def shown(v: Any) -> str:
    """``v`` for a message, short whatever it is: a 400-digit integer as ``1e+400``."""
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10**15:
        # No str(v): Python refuses to print integers of more than 4300 digits.
        e = max(int(abs(v).bit_length() * math.log10(2)) - 4, 0)
        lead = str(abs(v) // 10**e)
        mantissa = int(lead) / 10 ** (len(lead) - 1)
        return f"{'-' if v < 0 else ''}{mantissa:.4g}e+{e + len(lead) - 1}"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, int) and not isinstance(v, bool):
        return str(v)
    try:
        text = json.dumps(v)
    except (TypeError, ValueError):
        text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def is_number(v: Any, limit: float = HUGE) -> bool:
    """Whether ``v`` is an int or float (not a bool) of magnitude below ``limit``
    (at most the float range): huge integers are compared as integers, never converted."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    return -limit < v < limit  # False for NaN and infinities


def number(
    value: Any,
    name: Name | str,
    lo: float,
    hi: float,
    *,
    style: Literal["between", "in"] = "between",
    unit: str = "",
    objects: tuple[Ref, ...] = (),
    field: Name | None = None,
) -> float:
    """``value`` as a float in ``[lo, hi]``, or an InputError naming ``name``.

    ``style`` words the refusal: ``"between"`` (the editor's: ``'speed' must be
    a number between 0.05 and 10``) or ``"in"`` (the files': ``center must be a
    number in [-1e+06, 1e+06] m``, ``unit`` after the range). ``field`` is the
    field at fault when it is not ``name`` (a name inside a longer phrase).
    """
    typed = isinstance(value, int | float) and not isinstance(value, bool)
    ok = is_number(value) and lo <= value <= hi  # compared before any float()
    if ok:
        return float(value)
    if style == "in":
        rng = f" in [{lo:g}, {hi:g}]{' ' + unit if unit else ''}"
        tail = f" must be a number{rng if typed else ''}, got {shown(value)}"
    elif not is_number(value):
        tail = f" must be a number between {lo:g} and {hi:g}, got {shown(value)}"
    else:
        tail = f" must be between {lo:g} and {hi:g}, got {float(value):g}"
    raise InputError(name, tail, field=field, objects=objects)


__all__ = ["HUGE", "is_number", "number", "shown"]

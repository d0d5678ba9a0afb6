"""Unit conversion of case-file values to SI, done once when a case is loaded.

Everything inside :mod:`sph` is SI (m, s, m/s, Pa). A case file may give a
quantity either as a plain number, taken to be in SI already, or as a string
``"value unit"``, for example ``"0.1 m/day"``, ``"2 day"``, ``"10 kPa"`` or
``"1 cm"`` (the space is optional). Unit names are case-sensitive, because
``MPa`` and ``mPa`` differ.
"""

import math
import numbers
import re

#: Accepted units of each kind of quantity and the factor that takes one of them to SI.
UNITS = {
    "length": {"m": 1.0, "cm": 1.0e-2, "mm": 1.0e-3},
    "time": {"s": 1.0, "min": 60.0, "h": 3600.0, "day": 86400.0},
    "velocity": {"m/s": 1.0, "m/h": 1.0 / 3600.0, "m/day": 1.0 / 86400.0, "cm/s": 1.0e-2},
    "pressure": {"Pa": 1.0, "kPa": 1.0e3, "MPa": 1.0e6},
    "dimensionless": {},
}

#: The SI unit each kind is stored in, used in messages.
SI_UNITS = {"length": "m", "time": "s", "velocity": "m/s", "pressure": "Pa", "dimensionless": "-"}

#: The kinds of quantity :func:`to_si` understands.
KINDS = tuple(UNITS)

_QUANTITY = re.compile(
    r"^\s*(?P<number>[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*(?P<unit>\S.*?)?\s*$"
)


class CaseError(ValueError):
    """A case file or case dictionary is invalid; the message names every bad key and value."""


def convert(value, kind):
    """Return ``value`` of the given ``kind`` as a float in SI units.

    Parameters
    ----------
    value : int, float or str. A number is taken as SI; a string is ``"value unit"``.
    kind : one of :data:`KINDS` ("length", "time", "velocity", "pressure", "dimensionless").

    Raises
    ------
    ValueError whose message is only the reason (for example
    ``unknown length unit 'parsec' (use m, cm, mm)``), so that callers can
    prefix the key and value; :func:`to_si` does that.
    """
    if kind not in UNITS:
        raise ValueError(f"unknown kind of quantity {kind!r} (use {', '.join(KINDS)})")
    if isinstance(value, bool):
        raise ValueError(_expected(kind))
    if isinstance(value, numbers.Real):
        number = float(value)
    elif isinstance(value, str):
        number = _parse(value, kind)
    else:
        raise ValueError(_expected(kind))
    if not math.isfinite(number):
        raise ValueError("must be a finite number")
    return number


def to_si(value, kind, key):
    """Return ``value`` in SI units (float), raising :class:`CaseError` naming ``key`` and ``value``.

    ``key`` is the dotted case-file key, e.g. ``"domain.spacing"``; a bad value
    gives, for example, ``domain.spacing = '1 parsec': unknown length unit
    'parsec' (use m, cm, mm)``.
    """
    try:
        return convert(value, kind)
    except ValueError as error:
        raise CaseError(f"{key} = {value!r}: {error}") from None


def _parse(text, kind):
    """Number in SI from a string ``"value unit"`` of the given kind."""
    match = _QUANTITY.match(text)
    if match is None:
        raise ValueError(_expected(kind))
    number = float(match["number"])
    unit = match["unit"]
    units = UNITS[kind]
    if kind == "dimensionless":
        if unit is not None:
            raise ValueError(f"takes no unit, got {unit!r}; write a plain number")
        return number
    if unit is None:
        raise ValueError(
            f"a string needs a unit, e.g. '{text.strip()} {SI_UNITS[kind]}' "
            f"(or write a plain number, taken as {SI_UNITS[kind]})"
        )
    if unit not in units:
        reason = f"unknown {kind} unit {unit!r} (use {', '.join(units)})"
        other = [name for name, table in UNITS.items() if unit in table]
        if other:
            reason += f"; {unit!r} is a {other[0]} unit"
        raise ValueError(reason)
    return number * units[unit]


def _expected(kind):
    """The reason given for a value that is neither a number nor a quantity string."""
    if kind == "dimensionless":
        return "expected a number"
    examples = {"length": "'1 cm'", "time": "'2 day'", "velocity": "'0.1 m/day'", "pressure": "'10 kPa'"}
    return f"expected a number in {SI_UNITS[kind]} or a string with a unit such as {examples[kind]}"

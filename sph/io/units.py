"""Unit conversion of case-file values to SI, done once when a case is loaded.

Everything inside :mod:`sph` is SI (m, s, m/s, Pa, kg/m^3, ...), except angles, which are kept in degrees.
Each case-file value has a kind of quantity (length, time, density, ...; :data:`UNITS`). A case file may give
a quantity either as a plain number, taken to be in the kind's stored unit (:data:`SI_UNITS`) already, or as a
string ``"value unit"``, for example ``"0.1 m/day"``, ``"2 day"``, ``"10 kPa"``, ``"1 cm"``, ``"1.9 g/cm^3"``
or ``"0.5 1/m"`` (the space is optional, except before a unit ``1/...``). Unit names are case-sensitive,
because ``MPa`` and ``mPa`` differ. A value of kind "dimensionless" is a plain number only.
"""

import math
import numbers
import re

#: Accepted units of each kind of quantity and the factor that takes one of them to the stored unit
#: (:data:`SI_UNITS`, the first of each kind).
UNITS = {
    "length": {"m": 1.0, "cm": 1.0e-2, "mm": 1.0e-3},
    "time": {"s": 1.0, "min": 60.0, "h": 3600.0, "day": 86400.0},
    # Also fluxes (Darcy velocities) and hydraulic conductivities.
    "velocity": {"m/s": 1.0, "m/h": 1.0 / 3600.0, "m/day": 1.0 / 86400.0, "cm/s": 1.0e-2},
    "acceleration": {"m/s^2": 1.0},
    # Also stresses and elastic and bulk moduli.
    "pressure": {"Pa": 1.0, "kPa": 1.0e3, "MPa": 1.0e6, "GPa": 1.0e9},
    "density": {"kg/m^3": 1.0, "g/cm^3": 1.0e3, "t/m^3": 1.0e3},
    # m^3/kg: per unit of density, e.g. the clogging coefficient k_r of Eq. 94 (f_r = 1 - k_r m_de).
    "1/density": {"m^3/kg": 1.0, "cm^3/g": 1.0e-3},
    # 1/m: e.g. the shape parameter g_a of Eqs. 47 and 92, the erosion coefficient lambda_e of Table 1.
    "1/length": {"1/m": 1.0, "1/cm": 1.0e2, "1/mm": 1.0e3},
    # 1/s: rates, e.g. the shear rate of the simple-shear test.
    "1/time": {"1/s": 1.0, "1/min": 1.0 / 60.0, "1/h": 1.0 / 3600.0, "1/day": 1.0 / 86400.0},
    # s/m^2: the deposition coefficient lambda_d of deposition law 3 (lambda_d (1 - phi) C |q|^2).
    "time/area": {"s/m^2": 1.0},
    # Stored in degrees.
    "angle": {"deg": 1.0, "rad": 180.0 / math.pi},
    "dimensionless": {},
}

#: The unit each kind is stored in (SI but for the angle, in degrees), used in messages.
SI_UNITS = {kind: next(iter(units), "-") for kind, units in UNITS.items()}

#: The kinds of quantity :func:`to_si` understands.
KINDS = tuple(UNITS)

#: An example of a value with a unit for each kind, used in messages.
EXAMPLES = {"length": "'1 cm'", "time": "'2 day'", "velocity": "'0.1 m/day'", "acceleration": "'9.81 m/s^2'",
            "pressure": "'10 kPa'", "density": "'1.9 g/cm^3'", "1/density": "'0.012 m^3/kg'",
            "1/length": "'0.5 1/m'", "1/time": "'5 1/s'", "time/area": "'0.2 s/m^2'", "angle": "'30 deg'"}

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
    kind : one of :data:`KINDS` ("length", "time", "velocity", "pressure", "density", "angle", ...).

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
        raise ValueError(f"expected a plain number, not a string; write {match['number']} without quotes")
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
    return f"expected a number in {SI_UNITS[kind]} or a string with a unit such as {EXAMPLES[kind]}"

"""Validated quantities of a case file: the field validators, the bounds of every numeric key and their reasons.

Each validator returns the value in SI (see :mod:`sph.io.units`) or raises ``ValueError`` whose message is only
the reason; :mod:`sph.io.case` adds the key and the value when it reports. The annotated types at the end
(``Length``, ``Density``, ``Fraction``, ...) are what the section models of :mod:`sph.io.case` declare their
fields with; :func:`unit_kinds` reads back the kind each field declares.
"""

import numbers
import re
from typing import Annotated, get_args, get_origin

from pydantic import BeforeValidator

from sph.io.units import KINDS, SI_UNITS, convert

#: Physics a case may ask for; each has a section of the same name.
PHYSICS = ("advection", "seepage", "erosion", "simple_shear", "consolidation")

#: Sections each physics needs besides the common ones ("erosion" builds on the seepage section).
PHYSICS_SECTIONS = {"advection": ("advection",), "seepage": ("seepage",), "erosion": ("seepage", "erosion"),
                    "simple_shear": ("soil", "shear"), "consolidation": ("seepage", "consolidation")}

#: Sections that belong to a physics without being named after one.
EXTRA_SECTIONS = ("soil", "shear", "consolidation")

#: Sections a physics may take besides those it needs: the coupled solver erodes with an [erosion] section
#: and its skeleton is the Drucker-Prager model of a [soil] section (elastic without one).
OPTIONAL_SECTIONS = {"consolidation": ("erosion", "soil")}

#: Initial stress states of the [consolidation] section.
INITIAL_STATES = ("uniform", "equilibrium")

#: Law names of the erosion section (see :mod:`sph.models.erosion`, :mod:`sph.models.hydraulics`,
#: :mod:`sph.solvers.seepage_erosion`).
EROSION_LAWS = ("law1", "law2", "law3")
DEPOSITION_LAWS = ("none", "law1", "law2", "law3")
ULTIMATE_FINES = ("constant", "cividini_gioda", "sterpi")
PERMEABILITY_MODELS = ("constant", "kozeny_carman", "modified_kozeny_carman")
#: Kind of quantity of the deposition coefficient lambda_d under each deposition law (Table 1).
DEPOSITION_KINDS = {"none": "1/length", "law1": "1/length", "law2": "1/length", "law3": "time/area"}
MIXTURE_BALANCES = ("volume", "paper")
TRANSPORT_SCHEMES = ("central", "upwind", "limited")

#: Hydraulic model names (see :mod:`sph.models.hydraulics`) and boundary condition kinds (:mod:`sph.core.boundaries`).
RETENTION_MODELS = ("gardner", "van_genuchten")
CONDUCTIVITY_MODELS = ("gardner", "mualem")
CONDITION_KINDS = ("impervious", "flux", "head")
MECHANICAL_KINDS = ("fixed", "slip", "traction", "free")
INTEGRATION_MODES = ("explicit", "implicit")
#: Linear solvers of the implicit mode's Picard iterations (the names of sph.solvers.implicit_head.LINEAR_SOLVERS).
LINEAR_SOLVERS = ("auto", "direct", "gmres", "amg")
MOMENTUM_EQUATIONS = ("mixture", "solid")

#: Initial concentration profiles of the advection case (see :mod:`reference.analytical`).
PROFILES = ("gaussian", "top_hat")

#: A case name: letters, digits, "_" and "-" (it names a file of sph/cases and result directories).
CASE_NAME_PATTERN = re.compile(r"[A-Za-z0-9_-]+")


# --------------------------------------------------------------------------
# Field validators. Each returns the value in SI or raises ValueError whose
# message is only the reason; the key and value are added when reporting.
# --------------------------------------------------------------------------


def _requirement(minimum, maximum, include_minimum, include_maximum):
    """Words of a range requirement, e.g. "must be positive", "must lie in [0, 1)"; '' for no bounds."""
    if minimum is None and maximum is None:
        return ""
    if minimum == 0.0 and maximum is None and not include_minimum:
        return "must be positive"
    if maximum is None:
        return f"must be {'>=' if include_minimum else '>'} {minimum:g}"
    if minimum is None:
        return f"must be {'<=' if include_maximum else '<'} {maximum:g}"
    left, right = "[" if include_minimum else "(", "]" if include_maximum else ")"
    return f"must lie in {left}{minimum:g}, {maximum:g}{right}"


def _range_reason(number, minimum, maximum, include_minimum, include_maximum, why, floor=None):
    """``(requirement, why)`` of a number that breaks its bounds (``why`` '' or the reason of the broken bound),
    or None when it keeps them.

    Without ``why`` and ``floor`` both bounds are physical and the whole range is given ("must lie in [0, 1)").
    ``why`` is the reason of a plausibility maximum, ``floor`` that of a plausibility minimum: a value below a
    physical minimum gets the minimum alone ("must be positive"), one beyond a plausibility bound that bound and
    its reason ("must be <= 25000 (kg/m^3): plausibility bound, ..."); a symmetric range (minimum = -maximum) is
    given whole, with ``why``."""
    too_low = minimum is not None and (number < minimum if include_minimum else number <= minimum)
    too_high = maximum is not None and (number > maximum if include_maximum else number >= maximum)
    if not (too_low or too_high):
        return None
    if why is None and floor is None:
        return _requirement(minimum, maximum, include_minimum, include_maximum), ""
    if minimum is not None and maximum is not None and minimum == -maximum:
        return _requirement(minimum, maximum, include_minimum, include_maximum), why or floor
    if too_low:
        return _requirement(minimum, None, include_minimum, include_maximum), floor or ""
    return _requirement(None, maximum, include_minimum, include_maximum), why or ""


def _bounded(value, kind, minimum, maximum, include_minimum, include_maximum, why=None, floor=None):
    """``value`` of ``kind`` converted to SI and checked against the bounds (ValueError with the reason, which
    names the unit, e.g. "must be <= 25000 (kg/m^3): plausibility bound, above osmium")."""
    number = convert(value, kind)
    broken = _range_reason(number, minimum, maximum, include_minimum, include_maximum, why, floor)
    if broken is not None:
        requirement, reason = broken
        unit = "" if kind == "dimensionless" else f" ({SI_UNITS[kind]})"
        raise ValueError(requirement + unit + (f": {reason}" if reason else ""))
    return number


def quantity_field(kind, minimum=None, maximum=None, include_minimum=True, include_maximum=True, why=None, floor=None):
    """Validator of one quantity of ``kind`` (see :mod:`sph.io.units`) within optional bounds; ``why`` and
    ``floor``: the reasons of a plausibility maximum and minimum (see :func:`_range_reason`).

    The kind is kept as the validator's ``kind`` attribute (see :func:`unit_kinds`)."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind of quantity {kind!r}")

    def validate(value):
        return _bounded(value, kind, minimum, maximum, include_minimum, include_maximum, why, floor)

    validate.kind = kind
    return BeforeValidator(validate)


def number_field(minimum=None, maximum=None, include_minimum=True, include_maximum=True, why=None):
    """Validator of a plain finite real number (no bool, no string) within bounds, for a value that is not a
    quantity of one kind (Sterpi's a is in h^b): like ``quantity_field("dimensionless", ...)`` but without a kind."""

    def validate(value):
        return _bounded(value, "dimensionless", minimum, maximum, include_minimum, include_maximum, why)

    return BeforeValidator(validate)


def quantity_by_field(selector, kinds, minimum=None, maximum=None, why=None):
    """Validator of a quantity whose kind depends on the value of the earlier field ``selector`` of the same
    section: ``kinds`` maps each value of it to a kind, ``maximum`` (optional) each kind to its largest value
    (with ``why`` its reason). ``kind`` is then that mapping (see :func:`unit_kinds`)."""
    if not set(kinds.values()) <= set(KINDS):
        raise ValueError(f"unknown kind of quantity in {kinds!r}")
    maximum = maximum or {}

    def bounded(value, kind):
        return _bounded(value, kind, minimum, maximum.get(kind), True, True, why)

    def validate(value, info):
        choice = info.data.get(selector)
        if choice in kinds:
            try:
                return bounded(value, kinds[choice])
            except ValueError as error:
                raise ValueError(f"with {selector} = {choice!r}, {error}") from None
        # The selector is itself invalid (and reported): accept the value in any of its kinds.
        reasons = []
        for kind in dict.fromkeys(kinds.values()):
            try:
                return bounded(value, kind)
            except ValueError as error:
                reasons.append(str(error))
        raise ValueError(reasons[0])

    validate.kind = dict(kinds)
    return BeforeValidator(validate)


def unit_kinds(model):
    """Declared kind of quantity of each field of a section model that holds quantities: field name -> kind
    (for a list, a table or an optional value, the kind of its entries; for a field whose kind depends on
    another field, a dict value of that field -> kind). Fields holding no quantity are left out."""

    def kinds_in(annotation, metadata=()):
        found = [item.func.kind for item in metadata
                 if isinstance(item, BeforeValidator) and hasattr(item.func, "kind")]
        for argument in get_args(annotation):
            found += kinds_in(argument, get_args(argument)[1:] if get_origin(argument) is Annotated else ())
        return found

    declared = {}
    for name, field in model.model_fields.items():
        found = kinds_in(field.annotation, field.metadata)
        if found:
            declared[name] = found[0]
    return declared


def integer_field(minimum=None, choices=None, maximum=None, why=None):
    """Validator of an integer (not a bool, not a float) with an optional minimum, maximum (``why``: its reason)
    or choice list."""

    def validate(value):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ValueError("expected an integer")
        number = int(value)
        if choices is not None and number not in choices:
            listed = ", ".join(str(choice) for choice in choices[:-1]) + f" or {choices[-1]}"
            raise ValueError(f"must be {listed}")
        if minimum is not None and number < minimum:
            raise ValueError(f"must be >= {minimum}")
        if maximum is not None and number > maximum:
            raise ValueError(f"must be <= {maximum}" + (f": {why}" if why else ""))
        return number

    return BeforeValidator(validate)


def boolean_value(value):
    """Validator of true/false (no 0/1, no strings)."""
    if not isinstance(value, bool):
        raise ValueError("expected true or false")
    return value


def text_value(value):
    """Validator of a string."""
    if not isinstance(value, str):
        raise ValueError("expected a string")
    return value


def case_name_value(value):
    """Validator of a case name: letters, digits, '_' and '-' only."""
    text_value(value)
    if not CASE_NAME_PATTERN.fullmatch(value):
        raise ValueError("must be non-empty and use only letters, digits, '_' and '-'")
    return value


def choice_field(choices, what):
    """Validator of a string out of ``choices``."""

    def validate(value):
        text_value(value)
        if value not in choices:
            raise ValueError(f"unknown {what} {value!r} (use {', '.join(choices)})")
        return value

    return BeforeValidator(validate)


# --------------------------------------------------------------------------
# Bounds. A physical range where physics gives one (fractions, porosity, saturations, angles, Poisson's ratio,
# h/dx); elsewhere a plausibility bound far beyond any soil test, so that no absurd value reaches a kernel
# (docs/decisions.md D62). The reason of each is in the WHY_ strings, quoted by the error messages, and in the
# docstrings of the fields.
# --------------------------------------------------------------------------

#: Largest magnitude of a coordinate, elevation or length (m): 1000 km, beyond any soil body.
COORDINATE_LIMIT = 1.0e6
#: Largest magnitude of a pressure head (m): ten times the suction of oven-dry soil (pF 7, 1e5 m).
HEAD_LIMIT = 1.0e6
#: Longest time (s), about 317 years: beyond the consolidation of any clay layer studied.
TIME_LIMIT = 1.0e10
#: Largest density (kg/m^3): above osmium (22590 kg/m^3), the densest element.
DENSITY_LIMIT = 25000.0
#: Smallest density (kg/m^3): below air (1.2 kg/m^3); a density divides the stress divergence.
DENSITY_MINIMUM = 1.0
#: Largest gravitational acceleration (m/s^2), about 1000 g: above the accelerations of geotechnical centrifuges.
GRAVITY_LIMIT = 1.0e4
#: Largest elastic or bulk modulus (Pa): above diamond (Young's modulus about 1.1e12 Pa).
MODULUS_LIMIT = 2.0e12
#: Smallest bulk modulus of the pore fluid (Pa): a hundredth of that of air at atmospheric pressure (about 1.4e5
#: Pa), the softest pore fluid there is; below it the storage and the wave speeds leave float64 (a K_f of 1e-300
#: Pa made the growth rates of Eqs. 79-80 infinite).
FLUID_MODULUS_MINIMUM = 1.0e3
#: Largest magnitude of a stress, cohesion, suction or load (Pa): 10 GPa, above the strength of any rock.
STRESS_LIMIT = 1.0e10
#: Largest hydraulic conductivity or flux (m/s): above open gravel (about 1 m/s).
CONDUCTIVITY_LIMIT = 10.0
#: Largest advection speed (m/s): above the speed of sound in water (1480 m/s) and in soils.
SPEED_LIMIT = 1.0e4
#: Largest g_a (1/m): an air-entry suction of 0.1 mm, below that of the coarsest gravel.
SHAPE_A_LIMIT = 1.0e4
#: Largest g_n (-): measured van Genuchten n stay below about 10; with n <= 20 and the head and g_a bounds
#: (g_a |h|)^n stays below 1e200, finite in float64.
SHAPE_N_LIMIT = 20.0
#: Largest magnitude of Mualem's g_l (-): fitted values of soils lie within a few units of Mualem's 0.5.
MUALEM_LIMIT = 10.0
#: Largest shear rate (1/s): above the strain rates of impact tests on soil (about 1e4 1/s in split Hopkinson bars).
SHEAR_RATE_LIMIT = 1.0e4
#: Largest erosion (law 1, 2 or 3) and deposition (law 1, 2) coefficient (1/m): 1e8 1/m erodes at 1e3 1/s
#: under a Darcy flux of 1e-5 m/s (the shipped coupled column uses 1e5 1/m).
RATE_COEFFICIENT_LIMIT = 1.0e8
#: Largest deposition coefficient of deposition law 3 (s/m^2): 1e12 s/m^2 deposits at 1e2 1/s under 1e-5 m/s.
QUADRATIC_COEFFICIENT_LIMIT = 1.0e12
#: Largest critical hydraulic gradient (-): piping and suffusion tests reach gradients of a few tens.
GRADIENT_LIMIT = 100.0
#: Largest decay coefficient of the soil model (B_s, eta, alpha; -): Table 5 uses up to 200.
DECAY_LIMIT = 1.0e4
#: Largest exponent n_r of Eq. 94 (-): Kozeny-Carman's is 3; fitted exponents stay below about 10.
PERMEABILITY_EXPONENT_LIMIT = 20.0
#: Largest clogging coefficient k_r (m^3/kg): f_r = 1 - k_r m_de then reaches 0 at 10 g of deposit per m^3.
CLOGGING_LIMIT = 100.0
#: Largest Monaghan coefficient alpha or beta (-): the literature uses 0.01-1 (beta up to 2 in shocks).
VISCOSITY_LIMIT = 10.0
#: Largest exponent n of the artificial stress (-): Monaghan (2000) uses 4, Gray et al. (2001) 2.55.
STRESS_EXPONENT_LIMIT = 10.0
#: Largest Sterpi coefficient a (h^b): Sterpi's fit is 4.02, the shipped coupled column uses 1e-3.
STERPI_A_LIMIT = 1.0e6
#: Largest Sterpi exponent b of t (hours) and c of i (-): Sterpi's fit is b = 0.5, c = 2.64.
STERPI_EXPONENT_LIMIT = 10.0
#: Largest count of steps between two regularisations: beyond it the interval means "never", like 0.
INTERVAL_LIMIT = 2**31 - 1
#: Largest seed of the jitter (a 64-bit integer, TOML's integer range).
SEED_LIMIT = 2**63 - 1
#: Smallest spacing (m): 1 micrometre, below a clay platelet (2 micrometres), where a continuum of soil ends.
SPACING_MINIMUM = 1.0e-6
#: Smallest spacing relative to the largest coordinate magnitude (-): positions then keep 1e-7 of dx in float64.
SPACING_RESOLUTION = 1.0e-9
#: Picard tolerance of the implicit mode (m): below 1e-12 m the iteration cannot converge in float64 on heads of
#: metres; above 1 m it does not iterate.
PICARD_TOLERANCE_RANGE = (1.0e-12, 1.0)

WHY_COORDINATE = "plausibility bound, 1000 km, beyond any soil body"
WHY_HEAD = "plausibility bound, ten times the suction of oven-dry soil (pF 7, 1e5 m)"
WHY_TIME = "plausibility bound, about 317 years"
WHY_DENSITY = "plausibility bound, above osmium (22590 kg/m^3)"
FLOOR_DENSITY = "plausibility bound, below air (1.2 kg/m^3)"
WHY_GRAVITY = "plausibility bound, about 1000 g, above geotechnical centrifuges"
WHY_MODULUS = "plausibility bound, above diamond (Young's modulus about 1.1e12 Pa)"
FLOOR_FLUID_MODULUS = "plausibility bound, a hundredth of the bulk modulus of air at atmospheric pressure"
WHY_STRESS = "plausibility bound, 10 GPa, above the strength of any rock"
WHY_CONDUCTIVITY = "plausibility bound, above open gravel (about 1 m/s)"
WHY_SPEED = "plausibility bound, above the speed of sound in water"
WHY_SHAPE_A = "plausibility bound, an air-entry suction of 0.1 mm"
WHY_SHAPE_N = "plausibility bound, measured n stay below about 10"
WHY_MUALEM = "plausibility bound, fitted values lie within a few units of 0.5"
WHY_SHEAR_RATE = "plausibility bound, above impact tests on soil"
WHY_RATE_COEFFICIENT = "plausibility bound, 1e3 1/s under a Darcy flux of 1e-5 m/s"
WHY_GRADIENT = "plausibility bound, piping tests reach a few tens"
WHY_DECAY = "plausibility bound, Table 5 uses up to 200"
WHY_EXPONENT = "plausibility bound, Kozeny-Carman's is 3"
WHY_CLOGGING = "plausibility bound, f_r = 0 at 10 g of deposit per m^3"
WHY_VISCOSITY = "plausibility bound, the literature uses 0.01-1"
WHY_STRESS_EXPONENT = "plausibility bound, the literature uses 2.55-4"
WHY_STERPI_A = "plausibility bound, Sterpi's fit is 4.02"
WHY_STERPI_EXPONENT = "plausibility bound, Sterpi's fit is b = 0.5, c = 2.64"
WHY_INTERVAL = "a 32-bit integer; a longer interval is never reached"
WHY_SEED = "a 64-bit integer"
WHY_SPACING = "plausibility bound, 1 micrometre, below a clay platelet"

Length = Annotated[float, quantity_field("length", -COORDINATE_LIMIT, COORDINATE_LIMIT, why=WHY_COORDINATE)]
PositiveLength = Annotated[float, quantity_field("length", 0.0, COORDINATE_LIMIT, include_minimum=False,
                                            why=WHY_COORDINATE)]
Head = Annotated[float, quantity_field("length", -HEAD_LIMIT, HEAD_LIMIT, why=WHY_HEAD)]
PositiveTime = Annotated[float, quantity_field("time", 0.0, TIME_LIMIT, include_minimum=False, why=WHY_TIME)]
Time = Annotated[float, quantity_field("time", 0.0, TIME_LIMIT, why=WHY_TIME)]
Duration = Annotated[float, quantity_field("time", 0.0, TIME_LIMIT, why=WHY_TIME)]
Velocity = Annotated[float, quantity_field("velocity", -SPEED_LIMIT, SPEED_LIMIT, why=WHY_SPEED)]
Flux = Annotated[float, quantity_field("velocity", -CONDUCTIVITY_LIMIT, CONDUCTIVITY_LIMIT, why=WHY_CONDUCTIVITY)]
Conductivity = Annotated[float, quantity_field("velocity", 0.0, CONDUCTIVITY_LIMIT, include_minimum=False,
                                          why=WHY_CONDUCTIVITY)]
Density = Annotated[float, quantity_field("density", DENSITY_MINIMUM, DENSITY_LIMIT, why=WHY_DENSITY,
                                     floor=FLOOR_DENSITY)]
Modulus = Annotated[float, quantity_field("pressure", 0.0, MODULUS_LIMIT, include_minimum=False, why=WHY_MODULUS)]
FluidModulus = Annotated[float, quantity_field("pressure", FLUID_MODULUS_MINIMUM, MODULUS_LIMIT, why=WHY_MODULUS,
                                               floor=FLOOR_FLUID_MODULUS)]
PoissonRatio = Annotated[float, quantity_field("dimensionless", minimum=-1.0, maximum=0.5, include_minimum=False,
                                          include_maximum=False)]
Stress = Annotated[float, quantity_field("pressure", -STRESS_LIMIT, STRESS_LIMIT, why=WHY_STRESS)]
NonNegativeStress = Annotated[float, quantity_field("pressure", 0.0, STRESS_LIMIT, why=WHY_STRESS)]
PositiveStress = Annotated[float, quantity_field("pressure", 0.0, STRESS_LIMIT, include_minimum=False, why=WHY_STRESS)]
Fraction = Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0)]
Angle = Annotated[float, quantity_field("angle", minimum=0.0, maximum=90.0, include_minimum=False,
                                        include_maximum=False)]
NonNegativeAngle = Annotated[float, quantity_field("angle", minimum=0.0, maximum=90.0, include_maximum=False)]
Decay = Annotated[float, quantity_field("dimensionless", 0.0, DECAY_LIMIT, why=WHY_DECAY)]
Viscosity = Annotated[float, quantity_field("dimensionless", 0.0, VISCOSITY_LIMIT, why=WHY_VISCOSITY)]
Interval = Annotated[int, integer_field(minimum=0, maximum=INTERVAL_LIMIT, why=WHY_INTERVAL)]


#: Largest ``domain.max_particles``: the neighbour lists hold 32-bit particle indices.
PARTICLE_LIMIT = 2**31 - 1
#: Default of ``time.max_steps``: three times the longest shipped case (consolidation_k6_*, 3.33e9 steps of 1e-7 s).
DEFAULT_MAX_STEPS = 10**10
#: Largest ``time.max_steps``: 2^53, below which step numbers and step times are exact in float64.
STEP_LIMIT = 2**53

#: Smallest relative conductivity k / k_sat at the largest suction of the initial state and the boundaries (-):
#: beyond it k(h) is zero or subnormal in float64, and Eq. 84's stable step divides by it.
RELATIVE_CONDUCTIVITY_MINIMUM = 1.0e-300

#: Largest strain increment of a simple-shear step, shear_rate * time_step (-): a soil yields at strains of about
#: 1e-3 (5 kPa of strength over E = 2 MPa is 2.5e-3), so a larger step passes the elastic range in one update.
SHEAR_STRAIN_STEP_LIMIT = 1.0e-3

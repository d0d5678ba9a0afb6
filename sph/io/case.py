"""Case files: every parameter of a run, validated and converted to SI when loaded.

A case is a TOML file (or a dictionary of the same structure) with the
sections ``[case]``, ``[domain]``, ``[time]`` and one section named after the
physics, for example ``[advection]``. :func:`load_case` checks every value,
converts quantities given with units (see :mod:`sph.io.units`) to SI, fills
defaults and returns an immutable :class:`Case`. Every problem found is
reported at once in a single :class:`CaseError`, one line per problem in the
form ``key.path = value: reason``. Besides each value's range, quantities derived from several keys are
checked before anything is allocated: the particle count and its memory (``domain.max_particles``), the step
count (``time.max_steps``), end_time against the last output time. A case that loads but whose output times
are not whole numbers of time steps in a fixed-step mode gets one :class:`CaseWarning` (a ``UserWarning``) from
:func:`load_case` saying where the snapshots are stored (:meth:`Case.snapshot_times`).

Shipped cases live in ``sph/cases/<name>.toml``; see :func:`available_cases`
and :func:`case_path`.
"""

import difflib
import hashlib
import json
import math
import numbers
import re
import warnings
from collections.abc import Mapping
from itertools import pairwise
from pathlib import Path
from typing import Annotated, Optional, get_args, get_origin

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, ValidationError, model_validator

from sph.io.units import KINDS, SI_UNITS, CaseError, convert

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = [
    "PHYSICS",
    "PROFILES",
    "Advection",
    "FaceBoundary",
    "Seepage",
    "Erosion",
    "Soil",
    "Shear",
    "Consolidation",
    "Case",
    "CaseError",
    "CaseInfo",
    "CaseWarning",
    "Domain",
    "TimeSettings",
    "available_cases",
    "case_path",
    "load_case",
    "parameter_hash",
    "unit_kinds",
]

class CaseWarning(UserWarning):
    """A case loads and runs, but not quite as written: e.g. output times moved to the nearest whole step.
    :func:`load_case` issues at most one per kind of concern, one line each."""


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

#: Law names of the erosion section (see :mod:`sph.models.erosion`, :mod:`sph.models.hydraulics`, :mod:`sph.solvers.seepage_erosion`).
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
MECHANICAL_KINDS = ("fixed", "slip", "traction")
INTEGRATION_MODES = ("explicit", "implicit")
#: Linear solvers of the implicit mode's Picard iterations (the names of sph.solvers.implicit_head.LINEAR_SOLVERS).
LINEAR_SOLVERS = ("auto", "direct", "gmres", "amg")
MOMENTUM_EQUATIONS = ("mixture", "solid")

#: Initial concentration profiles of the advection case (see :mod:`reference.analytical`).
PROFILES = ("gaussian", "top_hat")

#: Directory of the case files shipped with the package.
CASES_DIRECTORY = Path(__file__).resolve().parents[1] / "cases"

_NAME_PATTERN = re.compile(r"[A-Za-z0-9_-]+")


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


def _quantity(kind, minimum=None, maximum=None, include_minimum=True, include_maximum=True, why=None, floor=None):
    """Validator of one quantity of ``kind`` (see :mod:`sph.io.units`) within optional bounds; ``why`` and
    ``floor``: the reasons of a plausibility maximum and minimum (see :func:`_range_reason`).

    The kind is kept as the validator's ``kind`` attribute (see :func:`unit_kinds`)."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind of quantity {kind!r}")

    def validate(value):
        return _bounded(value, kind, minimum, maximum, include_minimum, include_maximum, why, floor)

    validate.kind = kind
    return BeforeValidator(validate)


def _number(minimum=None, maximum=None, include_minimum=True, include_maximum=True, why=None):
    """Validator of a plain finite real number (no bool, no string) within bounds, for a value that is not a
    quantity of one kind (Sterpi's a is in h^b): like ``_quantity("dimensionless", ...)`` but without a kind."""

    def validate(value):
        return _bounded(value, "dimensionless", minimum, maximum, include_minimum, include_maximum, why)

    return BeforeValidator(validate)


def _quantity_by(selector, kinds, minimum=None, maximum=None, why=None):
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


def _integer(minimum=None, choices=None, maximum=None, why=None):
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


def _boolean(value):
    """Validator of true/false (no 0/1, no strings)."""
    if not isinstance(value, bool):
        raise ValueError("expected true or false")
    return value


def _text(value):
    """Validator of a string."""
    if not isinstance(value, str):
        raise ValueError("expected a string")
    return value


def _case_name(value):
    """Validator of a case name: letters, digits, '_' and '-' only."""
    _text(value)
    if not _NAME_PATTERN.fullmatch(value):
        raise ValueError("must be non-empty and use only letters, digits, '_' and '-'")
    return value


def _choice(choices, what):
    """Validator of a string out of ``choices``."""

    def validate(value):
        _text(value)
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

Length = Annotated[float, _quantity("length", -COORDINATE_LIMIT, COORDINATE_LIMIT, why=WHY_COORDINATE)]
PositiveLength = Annotated[float, _quantity("length", 0.0, COORDINATE_LIMIT, include_minimum=False,
                                            why=WHY_COORDINATE)]
Head = Annotated[float, _quantity("length", -HEAD_LIMIT, HEAD_LIMIT, why=WHY_HEAD)]
PositiveTime = Annotated[float, _quantity("time", 0.0, TIME_LIMIT, include_minimum=False, why=WHY_TIME)]
Time = Annotated[float, _quantity("time", 0.0, TIME_LIMIT, why=WHY_TIME)]
Duration = Annotated[float, _quantity("time", 0.0, TIME_LIMIT, why=WHY_TIME)]
Velocity = Annotated[float, _quantity("velocity", -SPEED_LIMIT, SPEED_LIMIT, why=WHY_SPEED)]
Flux = Annotated[float, _quantity("velocity", -CONDUCTIVITY_LIMIT, CONDUCTIVITY_LIMIT, why=WHY_CONDUCTIVITY)]
Conductivity = Annotated[float, _quantity("velocity", 0.0, CONDUCTIVITY_LIMIT, include_minimum=False,
                                          why=WHY_CONDUCTIVITY)]
Density = Annotated[float, _quantity("density", DENSITY_MINIMUM, DENSITY_LIMIT, why=WHY_DENSITY,
                                     floor=FLOOR_DENSITY)]
Modulus = Annotated[float, _quantity("pressure", 0.0, MODULUS_LIMIT, include_minimum=False, why=WHY_MODULUS)]
PoissonRatio = Annotated[float, _quantity("dimensionless", minimum=-1.0, maximum=0.5, include_minimum=False,
                                          include_maximum=False)]
Stress = Annotated[float, _quantity("pressure", -STRESS_LIMIT, STRESS_LIMIT, why=WHY_STRESS)]
NonNegativeStress = Annotated[float, _quantity("pressure", 0.0, STRESS_LIMIT, why=WHY_STRESS)]
PositiveStress = Annotated[float, _quantity("pressure", 0.0, STRESS_LIMIT, include_minimum=False, why=WHY_STRESS)]
Fraction = Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0)]
Angle = Annotated[float, _quantity("angle", minimum=0.0, maximum=90.0, include_minimum=False, include_maximum=False)]
NonNegativeAngle = Annotated[float, _quantity("angle", minimum=0.0, maximum=90.0, include_maximum=False)]
Decay = Annotated[float, _quantity("dimensionless", 0.0, DECAY_LIMIT, why=WHY_DECAY)]
Viscosity = Annotated[float, _quantity("dimensionless", 0.0, VISCOSITY_LIMIT, why=WHY_VISCOSITY)]
Interval = Annotated[int, _integer(minimum=0, maximum=INTERVAL_LIMIT, why=WHY_INTERVAL)]


class _Section(BaseModel):
    """Common configuration: immutable, unknown keys rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid")


class CaseInfo(_Section):
    """The ``[case]`` section: what is run."""

    name: Annotated[str, BeforeValidator(_case_name)]
    """Case name, letters, digits, '_' and '-'."""
    physics: Annotated[str, _choice(PHYSICS, "physics")]
    """One of :data:`PHYSICS`; the case must then have a section of that name."""
    description: Annotated[str, BeforeValidator(_text)] = ""
    """Free text."""


#: Largest ``domain.max_particles``: the neighbour lists hold 32-bit particle indices.
PARTICLE_LIMIT = 2**31 - 1
#: Default of ``time.max_steps``: three times the longest shipped case (consolidation_k6_*, 3.33e9 steps of 1e-7 s).
DEFAULT_MAX_STEPS = 10**10
#: Largest ``time.max_steps``: 2^53, below which step numbers and step times are exact in float64.
STEP_LIMIT = 2**53


class Domain(_Section):
    """The ``[domain]`` section: the box filled with particles (lengths in m)."""

    dimension: Annotated[int, _integer(choices=(1, 2, 3))]
    """Number of space dimensions, 1, 2 or 3."""
    lower: tuple[Length, ...]
    """Lower corner (m), one entry per dimension, each within +-1e6 m (plausibility bound: 1000 km)."""
    upper: tuple[Length, ...]
    """Upper corner (m), one entry per dimension, each above ``lower`` and within +-1e6 m."""
    spacing: Annotated[float, _quantity("length", SPACING_MINIMUM, COORDINATE_LIMIT, why=WHY_COORDINATE,
                                        floor=WHY_SPACING)]
    """Particle spacing dx (m), at most a quarter of the box on every axis; at least 1e-6 m (plausibility bound:
    below a clay platelet) and 1e-9 of the largest coordinate magnitude (float64 resolution of the positions)."""
    smoothing_ratio: Annotated[float, _quantity("dimensionless", minimum=1.0, maximum=2.0)] = 1.3
    """Smoothing length over spacing, h/dx (-), in [1, 2]."""
    jitter: Annotated[
        float, _quantity("dimensionless", minimum=0.0, maximum=0.5, include_maximum=False)
    ] = 0.0
    """Random displacement of the lattice as a fraction of dx (-), in [0, 0.5)."""
    seed: Annotated[int, _integer(minimum=0, maximum=SEED_LIMIT, why=WHY_SEED)] = 0
    """Seed of the jitter's random generator, in [0, 2^63 - 1]."""
    skin_ratio: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0)] = 0.1
    """Neighbour-list skin as a fraction of the smoothing length (-), in [0, 1]."""
    max_particles: Optional[Annotated[int, _integer(minimum=1, maximum=PARTICLE_LIMIT,
                                                    why="the neighbour lists hold 32-bit indices")]] = None
    """Largest number of particles (ghosts included) the case may have; default (not given): as many as the
    physics is estimated to hold in :data:`MEMORY_BUDGET`, 8 GB, a third of a 24 GB machine
    (:attr:`Case.particle_limit`, :data:`MEMORY_PER_PARTICLE`: about 2e7 for 2D advection, 2e6 for 2D seepage
    in the implicit mode, 4e5 for 2D consolidation in the implicit mode). The loader estimates the count and
    the memory before anything is allocated; give this to run a larger case."""


class TimeSettings(_Section):
    """The ``[time]`` section (times in s)."""

    time_step: PositiveTime
    """Time step dt (s), at most 1e10 s (plausibility bound: about 317 years)."""
    end_time: PositiveTime
    """Time at which the run stops (s), larger than ``time_step``, at most 1e10 s (plausibility bound: about 317
    years); the last of ``output_times``."""
    output_times: tuple[Time, ...] = ()
    """Times of the stored snapshots (s), increasing, in [0, end_time] (end_time at most 1e10 s, a plausibility
    bound); default (0, end_time). In the fixed-step
    modes each is stored at the nearest whole step (:meth:`Case.snapshot_steps`; load_case warns when one moves)."""
    progress: Annotated[bool, BeforeValidator(_boolean)] = True
    """Whether to show a progress bar."""
    integration: Annotated[str, _choice(INTEGRATION_MODES, "integration")] = "explicit"
    """Pressure head: "explicit" (the paper's leap-frog, bound by Eq. 84) or "implicit". Seepage and erosion
    (sph.solvers.implicit_head): BDF2 in mixed form with Picard iterations, ``time_step`` the first step.
    Consolidation (sph.solvers.coupled_implicit): the head and its coupling to the velocity implicit in every
    step, the mechanics explicit; ``time_step`` is then bound by the drained wave speed only."""
    max_time_step: Optional[PositiveTime] = None
    """Largest step of the implicit mode (s); default 100 time_step. Seepage and erosion. At most 1e10 s
    (plausibility bound)."""
    picard_tolerance: Annotated[float, _quantity("length", *PICARD_TOLERANCE_RANGE)] = 1.0e-8
    """Convergence of the implicit mode's Picard iteration on the head (m), in [1e-12, 1] m (below, float64 cannot
    converge on heads of metres; above, it does not iterate)."""
    linear_solver: Annotated[str, _choice(LINEAR_SOLVERS, "linear_solver")] = "auto"
    """Linear solver of each Picard iteration of the implicit mode, seepage and erosion (sph.solvers.implicit_head):
    "auto" (SuperLU in 1D and below 2000 soil particles, algebraic multigrid above), "direct" (SuperLU),
    "gmres" (incomplete-LU GMRES) or "amg" (multigrid-preconditioned GMRES)."""
    max_steps: Optional[Annotated[int, _integer(minimum=1, maximum=STEP_LIMIT,
                                                why="2^53, where float64 stops counting steps exactly")]] = None
    """Largest number of time steps the case may take; default (not given) :data:`DEFAULT_MAX_STEPS`, 1e10, three
    times the longest shipped case. Checked at load against end_time / time_step (fixed steps) or
    end_time / max_time_step (the implicit mode of seepage and erosion, its fewest steps)."""

    @property
    def step_limit(self):
        """``max_steps``, or its default :data:`DEFAULT_MAX_STEPS` when not given."""
        return DEFAULT_MAX_STEPS if self.max_steps is None else self.max_steps

    @model_validator(mode="before")
    @classmethod
    def _default_output_times(cls, data):
        """Fill ``output_times`` with (0, end_time) when it is not given."""
        if isinstance(data, Mapping) and "output_times" not in data:
            try:
                end_time = convert(data.get("end_time"), "time")
            except ValueError:
                return data  # reported as an error of end_time
            data = {**data, "output_times": (0.0, end_time)}
        return data


class Advection(_Section):
    """The ``[advection]`` section: a profile carried by a uniform velocity (paper Sec. 3.4.3, Eq. 90-91)."""

    velocity: tuple[Velocity, ...]
    """Uniform velocity relative to the particles (m/s), one entry per dimension, each within +-1e4 m/s
    (plausibility bound: above the speed of sound in water)."""
    profile: Annotated[str, _choice(PROFILES, "profile")]
    """Initial profile, "gaussian" or "top_hat"."""
    centre: tuple[Length, ...]
    """Centre of the initial profile (m), one entry per dimension, inside the domain (and within +-1e6 m)."""
    width: PositiveLength
    """Standard deviation (gaussian) or half width (top_hat) of the profile (m), at most 1e6 m (plausibility
    bound: 1000 km) and 1000 box diagonals
    (wider, the profile is uniform across the box to 5e-7) and at least half a spacing (narrower, a spike on at
    most one particle, or a top hat that may hold none)."""
    amplitude: Annotated[float, _quantity("dimensionless", 0.0, 1.0e6, include_minimum=False,
                                          why="plausibility bound; Eq. 90 is linear in C, so the scale is free")] = 1.0
    """Peak concentration (-), in (0, 1e6] (a plausibility bound: Eq. 90 is linear in C)."""
    regularisation_interval: Interval = 0
    """Steps between Shepard regularisations of C (Eq. 91); 0 for none; at most 2^31 - 1."""
    scheme: Annotated[str, _choice(("central", "upwind", "limited"), "transport scheme")] = "central"
    """Transport scheme: "central" (the paper's Eq. 90), "upwind" (first order, monotone) or
    "limited" (pairwise MUSCL with minmod, second order where smooth, no wiggles)."""


class FaceBoundary(_Section):
    """One face's hydraulic condition: ``{ type = "head", head = 0.0 }``, ``{ type = "flux", flux = "0.1 m/day" }``
    (into the soil) or ``{ type = "impervious" }``."""

    type: Annotated[str, _choice(CONDITION_KINDS, "boundary type")]
    head: Optional[Head] = None
    """Pressure head on the face (m), for type "head"; within +-1e6 m (plausibility bound: ten times oven-dry)."""
    flux: Optional[Flux] = None
    """Inflow flux through the face (m/s, positive into the soil), for type "flux"; within +-10 m/s (plausibility
    bound: above the conductivity of open gravel)."""

    @model_validator(mode="after")
    def _value_for_type(self):
        needed = {"head": "head", "flux": "flux"}.get(self.type)
        for name in ("head", "flux"):
            given = getattr(self, name) is not None
            if name == needed and not given:
                raise ValueError(f"type {self.type!r} needs the key {name!r}")
            if name != needed and given:
                raise ValueError(f"key {name!r} does not belong to type {self.type!r}")
        return self

    @property
    def value(self):
        """The condition's value in SI (m for head, m/s for flux, 0 for impervious)."""
        return self.head if self.type == "head" else (self.flux if self.type == "flux" else 0.0)


class HeadProfile(_Section):
    """An initial pressure-head profile: ``{ elevation = [0.0, 3.0], head = [0.0, -3.0] }`` (m, m)."""

    elevation: tuple[Length, ...]
    """Elevations z (m), increasing, at least two, each within +-1e6 m."""
    head: tuple[Head, ...]
    """Pressure heads h (m) at those elevations, each within +-1e6 m (plausibility bound: ten times oven-dry)."""

    @model_validator(mode="after")
    def _consistent(self):
        if len(self.elevation) < 2 or len(self.elevation) != len(self.head):
            raise ValueError("elevation and head need the same number of entries, at least two")
        if any(b <= a for a, b in zip(self.elevation, self.elevation[1:])):
            raise ValueError("elevation must increase")
        return self


class Seepage(_Section):
    """The ``[seepage]`` section: transient seepage in rigid soil (paper Sec. 4.3, Eqs. 46-48, 80, 92-93)."""

    porosity: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0, include_minimum=False, include_maximum=False)]
    """Porosity phi (-), in (0, 1)."""
    fluid_bulk_modulus: Modulus = 2.0e9
    """Bulk modulus of the pore fluid K_f (Pa), at most 2e12 Pa (plausibility bound: above diamond)."""
    fluid_density: Density = 1000.0
    """Density of the pore fluid (kg/m^3), in [1, 25000] kg/m^3 (plausibility bounds: below air, above osmium)."""
    gravity: Annotated[float, _quantity("acceleration", 0.0, GRAVITY_LIMIT, include_minimum=False,
                                        why=WHY_GRAVITY)] = 9.81
    """Gravitational acceleration g (m/s^2), acting along -z (the last axis); at most 1e4 m/s^2 (plausibility
    bound: about 1000 g, above geotechnical centrifuges)."""
    retention: Annotated[str, _choice(RETENTION_MODELS, "retention model")]
    """Retention curve: "gardner" (Eq. 92) or "van_genuchten" (Eq. 47)."""
    conductivity: Annotated[str, _choice(CONDUCTIVITY_MODELS, "conductivity model")]
    """Conductivity function: "gardner" (Eq. 93) or "mualem" (Eq. 48)."""
    saturated_conductivity: Conductivity
    """k_sat (m/s), at most 10 m/s (plausibility bound: above open gravel)."""
    residual_saturation: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0, include_maximum=False)]
    """S_res (-), below saturated_saturation."""
    saturated_saturation: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0, include_minimum=False)] = 1.0
    """S_sat (-), in (0, 1]."""
    shape_a: Annotated[float, _quantity("1/length", 0.0, SHAPE_A_LIMIT, include_minimum=False, why=WHY_SHAPE_A)]
    """g_a (1/m) of Eqs. 47 and 92, at most 1e4 1/m (plausibility bound: an air-entry suction of 0.1 mm)."""
    shape_n: Annotated[float, _quantity("dimensionless", 1.0, SHAPE_N_LIMIT, include_minimum=False,
                                        why=WHY_SHAPE_N)] = 2.0
    """g_n (-) of Eq. 47, in (1, 20] (van Genuchten only; plausibility bound: measured n stay below about 10)."""
    mualem_exponent: Annotated[float, _quantity("dimensionless", -MUALEM_LIMIT, MUALEM_LIMIT, why=WHY_MUALEM)] = 0.5
    """g_l (-) of Eq. 48, in [-10, 10] (plausibility bound: fitted values lie within a few units of 0.5)."""
    initial_water_table: Optional[Length] = None
    """Elevation z of the initial water table (m): the initial head is hydrostatic, h = z_wt - z; within +-1e6 m."""
    initial_profile: Optional["HeadProfile"] = None
    """Or a given initial profile: pressure head (m) at elevations (m), interpolated linearly in z."""
    boundaries: dict[str, FaceBoundary] = {}
    """Face name -> condition; faces not named are impervious. Faces: bottom/top (z), left/right (x, 2D)."""


class Erosion(_Section):
    """The ``[erosion]`` section: internal erosion, deposition and fines transport.

    Paper Secs. 2.7, 3.4.3, 4.4, 4.5; laws of Table 1 (:mod:`sph.models.erosion`),
    Eqs. 19, 20, 75, 76, 80, 94 (:mod:`sph.solvers.seepage_erosion`). Used with
    ``case.physics = "erosion"`` next to a ``[seepage]`` section (rigid soil), or with
    ``case.physics = "consolidation"`` (the deforming soil of :mod:`sph.solvers.coupled_erosion`; ``flow`` must then
    be "transient" and ``solid_density`` that of the skeleton).
    """

    initial_fines: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0, include_maximum=False)]
    """Initial fines content f_c0 = V_se / V_s (-), in [0, 1)."""
    initial_concentration: Fraction = 0.0
    """Initial concentration of fluidised fines C_0 (-), in [0, 1]."""
    solid_density: Density = 2650.0
    """Intrinsic density of the grains rho_s (kg/m^3), the same for skeleton and fines; in [1, 25000] kg/m^3
    (plausibility bounds: below air, above osmium)."""
    erosion_law: Annotated[str, _choice(EROSION_LAWS, "erosion law")] = "law1"
    """Table 1: "law1" lambda_e (fc - fc_inf)|q|, "law2" lambda_e (1 - phi)(fc - fc_inf)|q|, "law3" lambda_e fc |q|."""
    erosion_coefficient: Annotated[float, _quantity("1/length", 0.0, RATE_COEFFICIENT_LIMIT,
                                                    why=WHY_RATE_COEFFICIENT)]
    """lambda_e (1/m), in [0, 1e8] (plausibility bound: 1e3 1/s under a Darcy flux of 1e-5 m/s)."""
    ultimate_fines: Annotated[str, _choice(ULTIMATE_FINES, "ultimate fines model")] = "constant"
    """Ultimate fines content f_c_inf: "constant", "cividini_gioda" or "sterpi"."""
    ultimate_fines_content: Fraction = 0.0
    """f_c_inf (-) of the "constant" model, in [0, 1]."""
    sterpi: Optional[tuple[
        Annotated[float, _number(0.0, STERPI_A_LIMIT, include_minimum=False, why=WHY_STERPI_A)],
        Annotated[float, _number(0.0, STERPI_EXPONENT_LIMIT, why=WHY_STERPI_EXPONENT)],
        Annotated[float, _number(0.0, STERPI_EXPONENT_LIMIT, why=WHY_STERPI_EXPONENT)],
    ]] = None
    """[a, b, c] of Sterpi's f_c_inf = f_c0 exp(-t^b i^c / a), t in hours (the "sterpi" model): plain numbers,
    a in (0, 1e6] (in h^b), b and c in [0, 10] (plausibility bounds: Sterpi's fit is 4.02, 0.5, 2.64)."""
    cividini_limit: Optional[Fraction] = None
    """f*_c_inf (-) of the "cividini_gioda" model, in [0, 1]."""
    cividini_reference_flux: Optional[Conductivity] = None
    """q* (m/s) of the "cividini_gioda" model, at most 10 m/s (plausibility bound: above open gravel)."""
    cividini_slope: Optional[Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0)]] = None
    """alpha_er (-) of the "cividini_gioda" model, the drop of f_c_inf per decade of |q| / q*, in [0, 1] (1 takes
    every fine out within a decade)."""
    critical_gradient: Annotated[float, _quantity("dimensionless", 0.0, GRADIENT_LIMIT, why=WHY_GRADIENT)] = 0.0
    """i_c (-): no erosion where |grad H| <= i_c (assumption (b) of Sec. 2.1); in [0, 100] (plausibility bound:
    piping tests reach gradients of a few tens)."""
    saturation_threshold: Fraction = 0.0
    """No erosion where S_r is below this (-) (assumption (b) of Sec. 2.1), in [0, 1]."""
    deposition_law: Annotated[str, _choice(DEPOSITION_LAWS, "deposition law")] = "none"
    """Table 1: "none", "law1" lambda_d C |q|, "law2" lambda_d (1 - phi) C |q|, "law3" lambda_d (1 - phi) C |q|^2."""
    deposition_coefficient: Annotated[float, _quantity_by(
        "deposition_law", DEPOSITION_KINDS, minimum=0.0,
        maximum={"1/length": RATE_COEFFICIENT_LIMIT, "time/area": QUADRATIC_COEFFICIENT_LIMIT},
        why="plausibility bound, a rate of 1e3 1/s (law3: 1e2 1/s) under a Darcy flux of 1e-5 m/s")] = 0.0
    """lambda_d (1/m; s/m^2 for law3, whose rate is lambda_d (1 - phi) C |q|^2); at most 1e8 1/m (law3: 1e12 s/m^2;
    plausibility bounds: rates of 1e3 and 1e2 1/s under a Darcy flux of 1e-5 m/s)."""
    permeability: Annotated[str, _choice(PERMEABILITY_MODELS, "permeability model")] = "constant"
    """k_sat against the state: "constant", "kozeny_carman" (Eq. 49) or "modified_kozeny_carman" (Eq. 94)."""
    permeability_exponent: Annotated[float, _quantity("dimensionless", 0.0, PERMEABILITY_EXPONENT_LIMIT,
                                                      include_minimum=False, why=WHY_EXPONENT)] = 3.0
    """n_r (-) of Eq. 94, in (0, 20] (plausibility bound: Kozeny-Carman's is 3)."""
    clogging_coefficient: Annotated[float, _quantity("1/density", 0.0, CLOGGING_LIMIT, why=WHY_CLOGGING)] = 0.0
    """k_r (m^3/kg) of Eq. 94: f_r = 1 - k_r m_de; in [0, 100] (plausibility bound: f_r = 0 at 10 g of deposit per
    m^3)."""
    residual_permeability: Fraction = 0.0
    """k_a (-) of Eq. 94, in [0, 1]: the share of the pore space's permeability left where clogging is complete."""
    mixture_balance: Annotated[str, _choice(MIXTURE_BALANCES, "mixture balance")] = "volume"
    """"volume" (beta = 1, water and fines volumes conserved) or "paper" (beta = rho_s / rho_f as printed in
    Eqs. 76 and 80, which creates pore water as fines erode); see ``docs/errata.md`` E6."""
    scheme: Annotated[str, _choice(TRANSPORT_SCHEMES, "transport scheme")] = "central"
    """Transport of C: "central" (the paper's Eq. 90), "upwind" or "limited" (see the advection section)."""
    regularisation_interval: Interval = 0
    """Steps between Shepard regularisations of C (Eq. 91); 0 for none; at most 2^31 - 1."""
    inflow_concentration: dict[str, Fraction] = {}
    """Face name -> concentration C (-) of the water entering there (0 for clear water), in [0, 1]; other faces let
    C out freely."""
    flow: Annotated[str, _choice(("transient", "steady"), "flow")] = "transient"
    """"transient" (the head follows Eq. 80) or "steady": the head is held at its initial profile, which must be
    the steady solution (a saturated specimen with constant k_sat, Sterpi's test); needs permeability "constant"."""

    @model_validator(mode="after")
    def _parameters_of_model(self):
        needed = {"sterpi": ("sterpi",), "cividini_gioda": ("cividini_limit", "cividini_reference_flux",
                                                             "cividini_slope")}.get(self.ultimate_fines, ())
        for name in ("sterpi", "cividini_limit", "cividini_reference_flux", "cividini_slope"):
            given = getattr(self, name) is not None
            if name in needed and not given:
                raise ValueError(f"ultimate_fines = {self.ultimate_fines!r} needs the key {name!r}")
            if name not in needed and given:
                raise ValueError(f"key {name!r} does not belong to ultimate_fines = {self.ultimate_fines!r}")
        if self.flow == "steady" and self.permeability != "constant":
            raise ValueError(f"flow = 'steady' needs permeability = 'constant', not {self.permeability!r}")
        return self

    def ultimate_parameters(self):
        """Parameter vector of :func:`sph.models.erosion.ultimate_fines_content` for this model."""
        if self.ultimate_fines == "sterpi":
            return (self.initial_fines, *self.sterpi)
        if self.ultimate_fines == "cividini_gioda":
            return (self.initial_fines, self.cividini_limit, self.cividini_reference_flux, self.cividini_slope)
        return (self.ultimate_fines_content,)


class Soil(_Section):
    """The ``[soil]`` section: the suction- and erosion-dependent Drucker-Prager model (Sec. 2.8, Eqs. 51-65).

    Angles in degrees, stresses in Pa (or with units). See :mod:`sph.models.drucker_prager`.
    """

    young_modulus: Modulus
    """E (Pa), at most 2e12 Pa (plausibility bound: above diamond)."""
    poisson_ratio: PoissonRatio
    """nu (-), in (-1, 0.5)."""
    density: Optional[Density] = None
    """Density of the soil (kg/m^3), in [1, 25000] kg/m^3 (plausibility bounds: below air, above osmium);
    simple_shear needs it, consolidation takes its densities from consolidation.solid_density and the porosity."""
    peak_friction_angle: Angle
    """phi'_pk0 (degrees), the initial (uneroded) peak effective friction angle, in (0, 90)."""
    residual_friction_angle: Angle
    """phi'_res (degrees), at most the peak."""
    peak_cohesion: NonNegativeStress
    """c'_pk0 (Pa), in [0, 1e10] (plausibility bound: above the strength of any rock)."""
    residual_cohesion: NonNegativeStress = 0.0
    """c'_res (Pa), at most the peak (and 1e10 Pa, a plausibility bound)."""
    suction_friction_angle: NonNegativeAngle = 0.0
    """phi_s0 (degrees) of Eq. 53, in [0, 90)."""
    suction_cohesion: NonNegativeStress = 0.0
    """c_s0 (Pa) of Eq. 54, in [0, 1e10] (plausibility bound: above the strength of any rock)."""
    suction_cohesion_rate: Decay = 0.0
    """B_s (-) of Eq. 54, in [0, 1e4] (plausibility bound: Table 5 uses 200)."""
    softening_rate: Decay = 0.0
    """eta (-) of Eqs. 55-56, in [0, 1e4] (plausibility bound)."""
    dilatancy_decay: Decay = 0.0
    """alpha (-) of Eq. 62, in [0, 1e4] (plausibility bound)."""
    initial_dilatancy_angle: NonNegativeAngle = 0.0
    """psi_0 (degrees), in [0, 90)."""
    initial_fines: Fraction = 0.0
    """f_c0 (-) of Eqs. 57-58, in [0, 1]."""
    ultimate_fines: Fraction = 0.0
    """f_c_inf (-) of Eqs. 57-58, in [0, 1]."""
    atmospheric_pressure: PositiveStress = 101.0e3
    """p_atm (Pa), at most 1e10 Pa (plausibility bound)."""
    friction_cap: Angle = 89.0
    """Largest total friction angle (degrees): Eq. 53 grows without bound, so this package caps the total."""

    @model_validator(mode="after")
    def _residual_below_peak(self):
        if self.residual_friction_angle > self.peak_friction_angle:
            raise ValueError(f"residual_friction_angle = {self.residual_friction_angle!r} exceeds "
                             f"peak_friction_angle = {self.peak_friction_angle!r}")
        if self.residual_cohesion > self.peak_cohesion:
            raise ValueError(f"residual_cohesion = {self.residual_cohesion!r} exceeds peak_cohesion = "
                             f"{self.peak_cohesion!r}")
        if self.ultimate_fines > self.initial_fines:
            raise ValueError(f"ultimate_fines = {self.ultimate_fines!r} exceeds initial_fines = {self.initial_fines!r}")
        if self.friction_cap < self.peak_friction_angle:
            raise ValueError(f"friction_cap = {self.friction_cap!r} is below peak_friction_angle = "
                             f"{self.peak_friction_angle!r}")
        return self


#: Smallest relative conductivity k / k_sat at the largest suction of the initial state and the boundaries (-):
#: beyond it k(h) is zero or subnormal in float64, and Eq. 84's stable step divides by it.
RELATIVE_CONDUCTIVITY_MINIMUM = 1.0e-300

#: Largest strain increment of a simple-shear step, shear_rate * time_step (-): a soil yields at strains of about
#: 1e-3 (5 kPa of strength over E = 2 MPa is 2.5e-3), so a larger step passes the elastic range in one update.
SHEAR_STRAIN_STEP_LIMIT = 1.0e-3


class Shear(_Section):
    """The ``[shear]`` section: the simple-shear test of Sec. 4.1 (Fig. 4a) on the domain's box (2D)."""

    shear_rate: Annotated[float, _quantity("1/time", 0.0, SHEAR_RATE_LIMIT, include_minimum=False,
                                           why=WHY_SHEAR_RATE)]
    """theta (1/s): the ring is driven with v_x = theta (y - y_centre), v_y = 0; at most 1e4 1/s (plausibility
    bound: above impact tests on soil), and shear_rate * time_step at most 1e-3 (the strain of one step)."""
    ring_width: PositiveLength
    """Width of the driven ring (m), at least one kernel support (2 h); at most 1e6 m (plausibility bound)."""
    initial_stress: Stress
    """Isotropic initial effective stress (Pa, compression negative), within +-1e10 Pa (plausibility bound)."""
    suction: NonNegativeStress = 0.0
    """Suction p_s (Pa), held constant; in [0, 1e10] (plausibility bound)."""
    erosion_degree: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0)] = 0.0
    """Degree of erosion (-): the fines content is f_c0 (1 - degree)."""
    artificial_viscosity: Viscosity = 0.1
    """Monaghan's coefficient alpha (-) of the viscous part of C_ij in Eq. 77 (default 0.1); 0 for none; in [0, 10]
    (plausibility bound: the literature uses 0.01-1)."""


class Consolidation(_Section):
    """The ``[consolidation]`` section: a skeleton coupled to the [seepage] head (Sec. 4.2, Eqs. 34-36, 77, 80),
    elastic, or the Drucker-Prager model of a ``[soil]`` section (Sec. 2.8) with the same E and nu.

    Stage 1 (until ``undrained_duration``) uses ``seepage.boundaries``; stage 2 uses
    ``drained_boundaries``. See :mod:`sph.solvers.coupled`.
    """

    young_modulus: Modulus
    """E of the skeleton (Pa), at most 2e12 Pa (plausibility bound: above diamond)."""
    poisson_ratio: PoissonRatio
    """nu (-), in (-1, 0.5)."""
    solid_density: Density
    """Density of the grains rho_s (kg/m^3), in [1, 25000] kg/m^3 (plausibility bounds: below air, above osmium)."""
    momentum: Annotated[str, _choice(MOMENTUM_EQUATIONS, "momentum equation")] = "mixture"
    """"mixture" (Eq. 34) or "solid" (Eq. 36, discretised as Eq. 77)."""
    load: NonNegativeStress = 0.0
    """Normal pressure on the traction face (Pa, compression positive), in [0, 1e10] (plausibility bound)."""
    ramp_duration: Duration = 0.0
    """The load rises linearly from 0 over this time (s), at most 1e10 s (plausibility bound: about 317 years)."""
    undrained_duration: Duration = 0.0
    """End of stage 1 (s): from then on ``drained_boundaries`` replace ``seepage.boundaries``; at most end_time
    (and 1e10 s, a plausibility bound)."""
    damping: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0)] = 0.0
    """theta of the viscous damping of Eq. 86 (-), in [0, 1]: a damping ratio, mu_d = theta sqrt(E / rho_s) / h
    (1 damps the wave of length h critically); the paper uses 0.02 for elastic soil."""
    damping_form: Annotated[str, _choice(("absolute", "relative"), "damping form")] = "absolute"
    """Eq. 86 on the particle velocity ("absolute") or on its difference from the neighbours' ("relative")."""
    damping_duration: Optional[Duration] = None
    """The damping acts until this time (s); not given: throughout. At most 1e10 s (plausibility bound)."""
    artificial_viscosity: Viscosity = 0.0
    """Monaghan's alpha in C_ij (-); 0 for none; in [0, 10] (plausibility bound: the literature uses 0.01-1)."""
    artificial_viscosity_beta: Viscosity = 0.0
    """Monaghan's beta in C_ij (-), in [0, 10] (plausibility bound)."""
    artificial_stress: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0)] = 0.0
    """epsilon of the artificial stress in C_ij (-), in [0, 1] (the fraction of the tensile stress it takes);
    0 for none (common value 0.5)."""
    artificial_stress_exponent: Annotated[float, _quantity("dimensionless", 0.0, STRESS_EXPONENT_LIMIT,
                                                           why=WHY_STRESS_EXPONENT)] = 2.55
    """n of the artificial stress (-), in [0, 10] (plausibility bound: the literature uses 2.55-4)."""
    stress_regularisation_interval: Interval = 0
    """Shepard regularisation of the stress (Eq. 87) every this many steps; 0 for never; at most 2^31 - 1."""
    self_weight: Annotated[bool, BeforeValidator(_boolean)] = True
    """Gravity on the mixture and H = h + z; false solves for the excess over the geostatic state."""
    inertial_seepage: Annotated[bool, BeforeValidator(_boolean)] = True
    """Keep the solid-acceleration terms of Eqs. 79-80. With them the equations let waves grow where
    M phi rho_w > K_f (rho_t - rho_w), M the constrained modulus (a stiff skeleton in a soft pore fluid;
    sph.solvers.inertial_seepage, docs/errata.md E21, docs/findings.md F5; the run warns there): switch them off there."""
    initial_stress: Stress = 0.0
    """Isotropic initial effective stress (Pa, tension positive), with ``initial_state = "uniform"``; within
    +-1e10 Pa (plausibility bound)."""
    initial_state: Annotated[str, _choice(INITIAL_STATES, "initial state")] = "uniform"
    """"uniform": the effective stress ``initial_stress`` everywhere. "equilibrium": a laterally uniform column
    in equilibrium with the initial head, the load and (with ``self_weight``) its own weight: the vertical
    total stress -load - g int_z^top rho_t dz, the vertical effective stress that plus S_r gamma_f h (Eq. 11),
    the horizontal ones K0 = nu / (1 - nu) times it (see :func:`sph.simulation.equilibrium_stress`); in
    equilibrium up to the SPH stress divergence's own error (a 2D column with a water table moved 56 times
    less in its first 4 ms than from zero stress)."""
    boundaries: dict[str, Annotated[str, _choice(MECHANICAL_KINDS, "mechanical boundary")]] = {}
    """Face name -> "fixed" (no-slip), "slip" (free-slip) or "traction" (carries ``load``); unnamed faces are fixed."""
    drained_boundaries: dict[str, FaceBoundary] = {}
    """Hydraulic conditions of stage 2 (face -> condition); unnamed faces are impervious."""


#: Section models of each physics, keyed by the physics name (= section name).
_PHYSICS_SECTIONS = {"advection": Advection, "seepage": Seepage, "erosion": Erosion, "soil": Soil, "shear": Shear,
                     "consolidation": Consolidation}

#: Sections every case has, in file order.
_COMMON_SECTIONS = {"case": CaseInfo, "domain": Domain, "time": TimeSettings}


class Case(_Section):
    """A validated case, all values in SI. Build it with :func:`load_case`.

    Attributes are the sections: ``case`` (:class:`CaseInfo`), ``domain``
    (:class:`Domain`), ``time`` (:class:`TimeSettings`) and the section of the
    physics, e.g. ``advection`` (:class:`Advection`, None for other physics).
    """

    case: CaseInfo
    domain: Domain
    time: TimeSettings
    advection: Optional[Advection] = None
    seepage: Optional[Seepage] = None
    erosion: Optional[Erosion] = None
    soil: Optional[Soil] = None
    shear: Optional[Shear] = None
    consolidation: Optional[Consolidation] = None

    @model_validator(mode="after")
    def _check_across_sections(self):
        """Checks that need more than one field (also when built directly, not by load_case)."""
        problems = _cross_field_problems(self.model_dump(exclude_none=True), _sections_of(self))
        if problems:
            raise ValueError("; ".join(problems))
        return self

    @property
    def smoothing_length(self):
        """Smoothing length, smoothing_ratio * spacing (m)."""
        return self.domain.smoothing_ratio * self.domain.spacing

    @property
    def neighbour_skin(self):
        """Skin of the neighbour list, skin_ratio * smoothing_length (m)."""
        return self.domain.skin_ratio * self.smoothing_length

    @property
    def physics_settings(self):
        """The main section of the chosen physics, e.g. ``self.advection`` (``self.shear`` for simple_shear,
        ``self.consolidation`` for consolidation)."""
        return getattr(self, PHYSICS_SECTIONS[self.case.physics][-1])

    @property
    def particle_limit(self):
        """``domain.max_particles``, or its default (:func:`default_particle_limit`) when not given."""
        if self.domain.max_particles is not None:
            return self.domain.max_particles
        return default_particle_limit(self.case.physics, self.domain.dimension, self.time.integration,
                                      len(self.time.output_times))

    @property
    def adaptive_steps(self):
        """True when the run takes steps of its own length and stops exactly at each output time (the implicit
        mode of seepage and erosion); False in the fixed-step modes (explicit, and consolidation's implicit
        head), which store each output time at its nearest whole step (:meth:`snapshot_steps`)."""
        return _adaptive(self.case.physics, self.time.integration)

    def snapshot_steps(self):
        """Whole step numbers (int64 array) of the output times, np.rint(output_times / time_step): the steps
        at which the fixed-step runners store their snapshots (in the adaptive mode, the steps of time_step
        nearest to the output times, not the steps the run takes)."""
        return whole_steps(self.time.output_times, self.time.time_step)

    def snapshot_times(self):
        """Times (s, float array) at which the snapshots are stored: snapshot_steps() * time_step in the fixed-step
        modes, the output times themselves in the adaptive mode (:attr:`adaptive_steps`)."""
        if self.adaptive_steps:
            return np.asarray(self.time.output_times, dtype=np.float64)
        return self.snapshot_steps() * self.time.time_step

    def output_time_note(self):
        """One line saying which output times the fixed-step modes move to the nearest whole step (how many, the
        largest shift and the first that moves), or None when none moves by more than a millionth of a step."""
        if self.adaptive_steps:
            return None
        wanted = np.asarray(self.time.output_times, dtype=np.float64)
        stored = self.snapshot_times()
        shifts = np.abs(stored - wanted)
        moved = shifts > 1e-6 * self.time.time_step
        if not np.any(moved):
            return None
        index = int(np.argmax(moved))  # the first that moves
        step = self.time.time_step
        count = int(np.count_nonzero(moved))
        return (f"time.output_times: {count} of {wanted.size} times are not whole numbers of time.time_step = "
                f"{step:.6g} s and are stored at the nearest step, by up to {shifts.max():.3g} s; e.g. "
                f"time.output_times[{index}] = {wanted[index]:.10g} s is stored at {stored[index]:.6g} s "
                f"({self.snapshot_steps()[index]} steps of {step:.6g} s)")

    def to_dict(self):
        """Plain JSON-able dictionary of the case, SI units, defaults filled; load_case accepts it back."""
        return self.model_dump(mode="json", exclude_none=True)

    def parameter_hash(self):
        """SHA-256 hex digest of the canonical JSON of :meth:`to_dict` (sorted keys)."""
        return parameter_hash(self.to_dict())


def parameter_hash(case_dict):
    """SHA-256 hex digest of a case dictionary as canonical JSON (sorted keys, no spaces)."""
    text = json.dumps(case_dict, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# --------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------


def load_case(path_or_dict):
    """Read, validate and convert a case; return a frozen :class:`Case` in SI units.

    Parameters
    ----------
    path_or_dict : str or os.PathLike naming a TOML file, or a mapping with the
        same structure (sections as nested mappings). A :class:`Case` is
        returned unchanged.

    Raises
    ------
    CaseError listing every problem as ``key.path = value: reason``, or naming
    the file if it is missing or not valid TOML.

    Warns
    -----
    CaseWarning (once, one line) when output times are not whole numbers of time steps in a fixed-step mode
    and so are stored at the nearest step (:meth:`Case.output_time_note`).
    """
    if isinstance(path_or_dict, Case):
        return path_or_dict
    case = _read(path_or_dict)
    note = case.output_time_note()
    if note is not None:
        warnings.warn(note, CaseWarning, stacklevel=2)
    return case


def _read(path_or_dict):
    """The validated case of a path or a mapping (see :func:`load_case`), without warnings."""
    if isinstance(path_or_dict, Mapping):
        return _validate(path_or_dict, "case dictionary")
    if isinstance(path_or_dict, (str, Path)) or hasattr(path_or_dict, "__fspath__"):
        path = Path(path_or_dict)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise CaseError(f"case file {str(path)!r} not found") from None
        except IsADirectoryError:
            raise CaseError(f"case file {str(path)!r} is a directory, not a TOML file") from None
        except (OSError, UnicodeDecodeError) as error:
            raise CaseError(f"case file {str(path)!r} cannot be read: {error}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as error:
            raise CaseError(f"case file {str(path)!r} is not valid TOML: {error}") from None
        return _validate(data, f"case file {str(path)!r}")
    raise CaseError(
        f"expected a path to a TOML case file or a dictionary, got {type(path_or_dict).__name__}"
    )


def available_cases():
    """Names of the case files shipped in ``sph/cases`` (sorted)."""
    return sorted(path.stem for path in CASES_DIRECTORY.glob("*.toml"))


def case_path(name):
    """Path of the shipped case file ``sph/cases/<name>.toml``; CaseError listing the names if absent."""
    path = CASES_DIRECTORY / f"{name}.toml"
    if not _NAME_PATTERN.fullmatch(str(name)) or not path.is_file():
        available = ", ".join(available_cases()) or "none"
        raise CaseError(f"no shipped case named {str(name)!r} (available: {available})")
    return path


def _validate(data, source):
    """Validate each section separately so that every problem is reported, then check across sections."""
    problems = []
    allowed = list(_COMMON_SECTIONS) + list(PHYSICS[:3]) + list(EXTRA_SECTIONS)
    for key in data:
        if key not in allowed:
            problems.append(f"{_format_key((key,))}: unknown section{_suggest(key, allowed)} (allowed: {', '.join(allowed)})")

    sections = {}
    models = {**_COMMON_SECTIONS, **_PHYSICS_SECTIONS}
    for name, model in models.items():
        if name not in data:
            if name in _COMMON_SECTIONS:
                problems.append(f"{name}: missing required section")
            continue
        raw = data[name]
        if not isinstance(raw, Mapping):
            problems.append(f"{name} = {raw!r}: expected a table [{name}] of keys")
            continue
        try:
            sections[name] = model.model_validate(raw)
        except ValidationError as error:
            problems.extend(_describe(error, (name,), model))

    problems.extend(_cross_field_problems(data, sections))
    if problems:
        count = len(problems)
        heading = f"{source} has {count} problem{'s' if count > 1 else ''}:"
        raise CaseError("\n".join([heading] + [f"  {line}" for line in problems]))
    return Case(**sections)


def _sections_of(case):
    """The sections of a built case as a dict name -> section model (physics section only if set)."""
    sections = {name: getattr(case, name) for name in _COMMON_SECTIONS}
    for name in PHYSICS[:3] + EXTRA_SECTIONS:
        if getattr(case, name, None) is not None:
            sections[name] = getattr(case, name)
    return sections


def _describe(error, prefix, model):
    """One line ``key = value: reason`` per pydantic error, no pydantic wording or URLs."""
    lines = []
    for item in error.errors(include_url=False):
        location = prefix + tuple(item["loc"])
        key = _format_key(location)
        kind = item["type"]
        if kind == "missing" and isinstance(item["loc"][-1], int):
            # an entry of a fixed-length list: report the list and its length
            field = model.model_fields.get(str(item["loc"][0]))
            count = _fixed_length(field.annotation) if field is not None and len(item["loc"]) == 2 else None
            parent = _format_key(location[:-1])
            if count is not None:
                lines.append(f"{parent} = {item['input']!r}: expected {count} entries, got {len(item['input'])}")
            else:
                lines.append(f"{key}: missing required value")
        elif kind == "missing":
            lines.append(f"{key}: missing required value")
        elif kind == "too_long":
            count = item.get("ctx", {}).get("max_length")
            actual = item.get("ctx", {}).get("actual_length")
            lines.append(f"{key} = {item['input']!r}: expected {count} entries, got {actual}")
        elif kind == "extra_forbidden":
            allowed = list(model.model_fields)
            unknown = str(item["loc"][-1])
            lines.append(f"{key}: unknown key{_suggest(unknown, allowed)} (allowed: {', '.join(allowed)})")
        else:
            lines.append(f"{key} = {item['input']!r}: {_reason(item)}")
    return list(dict.fromkeys(lines))  # one line for the several missing entries of a list


def _fixed_length(annotation):
    """Number of entries of a fixed-length tuple annotation (also inside Optional), else None."""
    if get_origin(annotation) is tuple:
        arguments = get_args(annotation)
        return None if len(arguments) == 2 and arguments[1] is Ellipsis else len(arguments)
    for argument in get_args(annotation):
        found = _fixed_length(argument)
        if found is not None:
            return found
    return None


def _reason(item):
    """Plain-words reason of one pydantic error."""
    kind = item["type"]
    if kind == "value_error":
        return str(item["ctx"]["error"])
    if kind in ("tuple_type", "list_type", "iterable_type"):
        return "expected a list"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return "expected a table of keys"
    message = item.get("msg", "invalid value")
    return message[0].lower() + message[1:] if message else "invalid value"


def _suggest(word, candidates):
    """'; did you mean 'x'?' for a near miss, else ''."""
    close = difflib.get_close_matches(str(word), candidates, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _format_key(location):
    """Dotted key with list indices, e.g. ('domain', 'lower', 0) -> 'domain.lower[0]'."""
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += ("." if text else "") + str(part)
    return text


def _raw_value(data, location):
    """The value the user wrote at ``location`` (section, key[, index]), or None when absent."""
    value = data
    for part in location:
        try:
            value = value[part]
        except (KeyError, IndexError, TypeError):
            return None
    return value


def _cross_field_problems(data, sections):
    """Problems that involve more than one field, for the sections that validated.

    ``data`` is what the user gave (to quote their values), ``sections`` maps
    section names to validated section models.
    """
    problems = []

    def problem(location, reason):
        value = _raw_value(data, location)
        key = _format_key(location)
        problems.append(f"{key}: {reason}" if value is None else f"{key} = {value!r}: {reason}")

    info = sections.get("case")
    if info is not None:
        wanted = PHYSICS_SECTIONS[info.physics]
        for name in wanted:
            if name not in data:
                problems.append(f"{name}: missing required section for physics {info.physics!r}")
        for other in PHYSICS[:3] + EXTRA_SECTIONS:
            if other not in wanted and other not in OPTIONAL_SECTIONS.get(info.physics, ()) and other in data:
                problems.append(f"{other}: section not allowed when case.physics = {info.physics!r}")

    domain = sections.get("domain")
    axes_ok = False
    if domain is not None:
        dimension = domain.dimension
        for name in ("lower", "upper"):
            values = getattr(domain, name)
            if len(values) != dimension:
                problem(("domain", name), _length_reason(len(values), dimension))
        if len(domain.lower) == dimension and len(domain.upper) == dimension:
            axes_ok = True
            for axis, (low, high) in enumerate(zip(domain.lower, domain.upper)):
                if not high > low:
                    axes_ok = False
                    problem(("domain", "upper", axis), f"must exceed domain.lower[{axis}] = {low:.10g} m")
            if axes_ok:
                largest = min(high - low for low, high in zip(domain.lower, domain.upper)) / 4.0
                if domain.spacing > largest:
                    problem(
                        ("domain", "spacing"),
                        f"too large: at most (upper - lower) / 4 = {largest:.10g} m on every axis",
                    )

    time = sections.get("time")
    if time is not None:
        if not time.end_time > time.time_step:
            problem(("time", "end_time"), f"must exceed time.time_step = {time.time_step:.10g} s")
        if not time.output_times:
            problem(("time", "output_times"), "must list at least one time (s)")
        for index, value in enumerate(time.output_times):
            if value < 0.0 or value > time.end_time:
                problem(("time", "output_times", index), f"must lie in [0, time.end_time = {time.end_time:.10g} s]")
        for index in range(1, len(time.output_times)):
            previous = time.output_times[index - 1]
            gap = time.output_times[index] - previous
            if not gap > 0.0:
                problem(
                    ("time", "output_times", index),
                    f"must be later than time.output_times[{index - 1}] = {previous:.10g} s "
                    "(list the times in increasing order, without repeats)",
                )
            elif gap < time.time_step * (1.0 - 1e-9):
                problem(
                    ("time", "output_times", index),
                    f"must be at least one time step ({time.time_step:.10g} s) after "
                    f"time.output_times[{index - 1}] = {previous:.10g} s",
                )

    advection = sections.get("advection")
    if advection is not None and domain is not None:
        dimension = domain.dimension
        for name in ("velocity", "centre"):
            values = getattr(advection, name)
            if len(values) != dimension:
                problem(("advection", name), _length_reason(len(values), dimension))
        if axes_ok and len(advection.centre) == dimension:
            for axis, value in enumerate(advection.centre):
                low, high = domain.lower[axis], domain.upper[axis]
                if not low <= value <= high:
                    problem(("advection", "centre", axis), f"must lie inside the domain, [{low:.10g}, {high:.10g}] m")


    if time is not None and info is not None and time.integration == "implicit" and info.physics not in (
            "seepage", "erosion", "consolidation"):
        problem(("time", "integration"), f"the implicit mode is available for physics 'seepage', 'erosion' and "
                                         f"'consolidation', not {info.physics!r}")
    if time is not None and time.max_time_step is not None and time.max_time_step < time.time_step:
        problem(("time", "max_time_step"), f"must be at least time.time_step = {time.time_step:.10g} s")

    seepage = sections.get("seepage")
    if seepage is not None:
        if (seepage.initial_water_table is None) == (seepage.initial_profile is None):
            problems.append("seepage: give exactly one of initial_water_table and initial_profile")
        if not seepage.residual_saturation < seepage.saturated_saturation:
            problem(
                ("seepage", "residual_saturation"),
                f"must be below seepage.saturated_saturation = {seepage.saturated_saturation:.10g}",
            )
        if domain is not None:
            faces = {1: ("bottom", "top"), 2: ("left", "right", "bottom", "top"), 3: ("left", "right", "front", "back", "bottom", "top")}[domain.dimension]
            for face in seepage.boundaries:
                if face not in faces:
                    problems.append(
                        f"seepage.boundaries.{face}: unknown face of a {domain.dimension}D box (use {', '.join(faces)})"
                    )
            if axes_ok:
                # the rule of sph.core.boundaries.box_with_ghosts (np.allclose) and a millionth of a spacing
                extents = [high - low for low, high in zip(domain.lower, domain.upper)]
                uneven = [abs(extent / domain.spacing - round(extent / domain.spacing)) > 1e-6
                          or abs(round(extent / domain.spacing) * domain.spacing - extent) > 1e-8 + 1e-9 * extent
                          for extent in extents]
                if any(uneven):
                    problem(("domain", "spacing"),
                            "must divide the box evenly for the ghost boundary layers of seepage")
                if domain.jitter != 0.0:
                    problem(("domain", "jitter"), "must be 0 for seepage (the ghost boundaries need a regular lattice)")
    shear = sections.get("shear")
    soil = sections.get("soil")
    if shear is not None and soil is not None and soil.density is None:
        problems.append("soil.density: simple_shear needs the density of the soil (kg/m^3)")
    if shear is not None and domain is not None:
        if domain.dimension != 2:
            problem(("domain", "dimension"), "must be 2 for simple_shear (plane strain)")
        elif axes_ok:
            smoothing_length = domain.smoothing_ratio * domain.spacing
            if shear.ring_width < 2.0 * smoothing_length * (1.0 - 1e-9):
                problem(("shear", "ring_width"), f"must be at least one kernel support, 2 h = {2 * smoothing_length:.6g} m")
            if any(high - low <= 2.0 * shear.ring_width + domain.spacing for low, high in zip(domain.lower, domain.upper)):
                problem(("shear", "ring_width"), "leaves no free particles in the box")
            counts = [(high - low) / domain.spacing for low, high in zip(domain.lower, domain.upper)]
            if any(abs(c - round(c)) > 1e-6 for c in counts):
                problem(("domain", "spacing"), "must divide the box evenly for simple_shear")

    consolidation = sections.get("consolidation")
    if consolidation is not None and domain is not None and domain.dimension == 3:
        problem(("domain", "dimension"), "must be 1 or 2 for consolidation (the coupled momentum pass has no "
                                         "third component yet)")
    if consolidation is not None and domain is not None:
        faces = {1: ("bottom", "top"), 2: ("left", "right", "bottom", "top"),
                 3: ("left", "right", "front", "back", "bottom", "top")}[domain.dimension]
        for key in ("boundaries", "drained_boundaries"):
            for face in getattr(consolidation, key):
                if face not in faces:
                    problems.append(f"consolidation.{key}.{face}: unknown face of a {domain.dimension}D box "
                                    f"(use {', '.join(faces)})")
        if consolidation.load > 0.0 and "traction" not in consolidation.boundaries.values():
            problem(("consolidation", "load"), "needs a face with the condition \"traction\" in consolidation.boundaries")
        if seepage is not None:
            for key, conditions in (("seepage.boundaries", seepage.boundaries),
                                    ("consolidation.drained_boundaries", consolidation.drained_boundaries)):
                for face, condition in conditions.items():
                    if condition.type == "flux":
                        problems.append(f"{key}.{face}: type 'flux' is not available with consolidation "
                                        "(use 'head' or 'impervious')")
        if time is not None and consolidation.undrained_duration > time.end_time:
            problem(("consolidation", "undrained_duration"), f"must not exceed time.end_time = {time.end_time:.10g} s")

    if soil is not None and consolidation is not None:
        for name in ("young_modulus", "poisson_ratio"):
            if getattr(soil, name) != getattr(consolidation, name):
                problem(("soil", name), f"must equal consolidation.{name} = {getattr(consolidation, name):.10g} "
                                        "(the elastic part of the Drucker-Prager skeleton)")

    erosion = sections.get("erosion")
    if erosion is not None and consolidation is not None:
        if erosion.flow != "transient":
            problem(("erosion", "flow"), "must be 'transient' with consolidation (the coupled head is integrated)")
        if erosion.solid_density != consolidation.solid_density:
            problem(("erosion", "solid_density"),
                    f"must equal consolidation.solid_density = {consolidation.solid_density:.10g} kg/m^3 (one grain)")
    if erosion is not None and domain is not None:
        faces = {1: ("bottom", "top"), 2: ("left", "right", "bottom", "top"),
                 3: ("left", "right", "front", "back", "bottom", "top")}[domain.dimension]
        for face in erosion.inflow_concentration:
            if face not in faces:
                problems.append(
                    f"erosion.inflow_concentration.{face}: unknown face of a {domain.dimension}D box "
                    f"(use {', '.join(faces)})"
                )
    _derived_problems(sections, problem, axes_ok)
    return problems


# --------------------------------------------------------------------------
# Quantities derived from several keys, checked at load before anything is allocated or written
# --------------------------------------------------------------------------

#: Physics whose particle set has ghost layers round the box (sph.core.boundaries.box_with_ghosts).
GHOST_PHYSICS = ("seepage", "erosion", "consolidation")

#: Resident memory of a run per particle, ghosts included (bytes), with two snapshots:
#: (physics, dimension, "explicit" or "implicit") -> bytes; 1D takes the 2D figure (fewer neighbours, so less).
#: Measured as the peak resident set a run adds to its process after a run of 12 particles per axis (imports,
#: compiled code), sampled from /proc/self/statm every 2 ms; dx = 0.01 m, 20 steps of the shipped case's physics
#: (seepage_infiltration_2d_strip, erosion_column_1d, simple_shear_s00_e00, consolidation_k4_mixture,
#: coupled_erosion_column_1d for consolidation with erosion), NUMBA_NUM_THREADS=1, 200^2 and 500^2 particles
#: in 2D, 35^3 and 60^3 (implicit: 50^3) in 3D. Measured per particle (small, large box):
#: advection 2D 305, 309, 3D 632, 670; seepage 2D 528, 523, 3D 1209, 1220, implicit 2D 3139, 3151,
#: implicit 3D 5850, 6236; erosion 2D 1049, 1051, 3D 1236, 1305, implicit 2D 3365, 3205, implicit 3D 6005, 6435;
#: simple_shear 2D 778, 818; consolidation 2D 1273, 1286, with erosion 1539, 1586, implicit 2D 12291, 15147
#: (the sparse factorisation's fill-in grows with the count), implicit with erosion 12553, 15377. The peaks of
#: ``/usr/bin/time -v`` ("Maximum resident set size") of the small and large runs give the same slopes within
#: 5 % (advection 2D 319, seepage 2D 505 bytes). The table is the largest figure times 1.2, rounded; the
#: implicit consolidation's 20000 holds to about 2e6 particles if its growth (N^0.11) continues.
MEMORY_PER_PARTICLE = {
    ("advection", 2, "explicit"): 370, ("advection", 3, "explicit"): 800,
    ("seepage", 2, "explicit"): 640, ("seepage", 3, "explicit"): 1500,
    ("seepage", 2, "implicit"): 3800, ("seepage", 3, "implicit"): 7500,
    ("erosion", 2, "explicit"): 1300, ("erosion", 3, "explicit"): 1600,
    ("erosion", 2, "implicit"): 4100, ("erosion", 3, "implicit"): 7800,
    ("simple_shear", 2, "explicit"): 1000,
    ("consolidation", 2, "explicit"): 1900, ("consolidation", 2, "implicit"): 20000,
}

#: Memory a case may take under the default ``domain.max_particles`` (bytes): 8 GB, a third of a 24 GB
#: two-core machine, which leaves room for a second run on the other core, the system and the result files.
MEMORY_BUDGET = 8.0e9

#: Fields each runner stores per particle and snapshot besides the positions (sph.simulation.field_names; the
#: largest set, a consolidation with erosion counted at 20 + 2 per axis).
SNAPSHOT_FIELDS = {"advection": 2, "seepage": 8, "erosion": 18, "simple_shear": 9, "consolidation": 22}

#: Copies of each snapshot a run holds at its end: the runner's list, the arrays of the Result and their copy.
SNAPSHOT_COPIES = 3

#: Snapshots in the runs of :data:`MEMORY_PER_PARTICLE`; each further one adds its fields to the estimate.
MEASURED_SNAPSHOTS = 2


def ghost_layers(domain, physics):
    """Number of ghost layers on every face (0 for a physics without ghosts), as sph.core.boundaries makes them:
    ceil((2 h + skin) / dx)."""
    if physics not in GHOST_PHYSICS:
        return 0
    smoothing_length = domain.smoothing_ratio * domain.spacing
    return math.ceil((2.0 * smoothing_length + domain.skin_ratio * smoothing_length) / domain.spacing - 1e-9)


def lattice_counts(domain):
    """Particles per axis of the box, round((upper - lower) / dx) (at least 1), as sph.core.particles.lattice."""
    return [max(round((high - low) / domain.spacing), 1) for low, high in zip(domain.lower, domain.upper)]


def estimated_particles(domain, physics):
    """Number of particles of the case, ghost layers included (an exact integer, however large)."""
    layers = ghost_layers(domain, physics)
    return math.prod(count + 2 * layers for count in lattice_counts(domain))


def memory_per_particle(physics, dimension, integration="explicit", snapshots=MEASURED_SNAPSHOTS):
    """Estimated resident memory of a run per particle (bytes): :data:`MEMORY_PER_PARTICLE` and the snapshots
    beyond :data:`MEASURED_SNAPSHOTS` (8 bytes per field and coordinate, :data:`SNAPSHOT_COPIES` copies)."""
    mode = "implicit" if integration == "implicit" else "explicit"
    per_particle = MEMORY_PER_PARTICLE.get((physics, max(dimension, 2), mode))
    if per_particle is None:  # a combination the loader refuses anyway (simple_shear in 3D, ...): the largest
        per_particle = max(value for (name, _, _), value in MEMORY_PER_PARTICLE.items() if name == physics)
    per_snapshot = 8 * (SNAPSHOT_FIELDS[physics] + dimension) * SNAPSHOT_COPIES
    return per_particle + per_snapshot * max(snapshots - MEASURED_SNAPSHOTS, 0)


def default_particle_limit(physics, dimension, integration="explicit", snapshots=MEASURED_SNAPSHOTS):
    """The default of ``domain.max_particles``: the particles estimated to fit in :data:`MEMORY_BUDGET`."""
    return min(PARTICLE_LIMIT, int(MEMORY_BUDGET // memory_per_particle(physics, dimension, integration,
                                                                       snapshots)))


def whole_steps(times, time_step):
    """The whole step numbers at which the fixed-step runners store the snapshots of ``times`` (s):
    np.rint(times / time_step) as int64, so that a snapshot's time is exactly steps * time_step."""
    return np.rint(np.asarray(times, dtype=np.float64) / time_step).astype(np.int64)


def _adaptive(physics, integration):
    """Whether the run takes steps of its own length and stops exactly at each output time: the implicit mode of
    seepage and erosion (sph.solvers.implicit_head, sph.solvers.seepage_erosion). The other modes (explicit, and
    consolidation's implicit head, sph.solvers.coupled) take whole steps of time_step."""
    return integration == "implicit" and physics in ("seepage", "erosion")


def _derived_problems(sections, problem, axes_ok):
    """Problems of quantities derived from several keys: the spacing against the coordinates' float64
    resolution, the ghost layers against the box, the particle count and memory against domain.max_particles,
    the step count against time.max_steps, end_time against the last output time, output times that share a
    step, the advection profile's width against the box, and the strain of a simple-shear step."""
    info, domain, time = sections.get("case"), sections.get("domain"), sections.get("time")
    physics = info.physics if info is not None else None

    spacing_ok = axes_ok and domain.spacing <= min(high - low for low, high in zip(domain.lower, domain.upper)) / 4
    if spacing_ok:
        largest = max(abs(value) for value in domain.lower + domain.upper)
        if domain.spacing < SPACING_RESOLUTION * largest:
            problem(("domain", "spacing"), f"must be at least {SPACING_RESOLUTION:g} of the largest coordinate "
                                           f"magnitude, {largest:.10g} m, i.e. {SPACING_RESOLUTION * largest:.3g} m "
                                           "(float64 then keeps the positions to 1e-7 of dx)")
        elif physics is not None:
            layers = ghost_layers(domain, physics)
            counts = lattice_counts(domain)
            if layers and min(counts) < layers:
                problem(("domain", "spacing"),
                        f"the box is {min(counts)} particle{'s' if min(counts) > 1 else ''} across on its narrowest "
                        f"axis, fewer than the {layers} "
                        f"ghost layers of {physics} (2 h + skin = {2 + domain.skin_ratio:g} x domain.smoothing_ratio "
                        f"= {domain.smoothing_ratio:g} spacings) need: take a smaller spacing")
            particles = estimated_particles(domain, physics)
            snapshots = len(time.output_times) if time is not None else MEASURED_SNAPSHOTS
            integration = time.integration if time is not None else "explicit"
            per_particle = memory_per_particle(physics, domain.dimension, integration, snapshots)
            limit = domain.max_particles
            default = ""
            if limit is None:
                limit = default_particle_limit(physics, domain.dimension, integration, snapshots)
                default = (f" (its default: the particles of {physics} in {domain.dimension}D that fit in "
                           f"{MEMORY_BUDGET / 1e9:g} GB)")
            if particles > limit:
                ghosts = f", {layers} ghost layers on every face included" if layers else ""
                problem(("domain", "spacing"),
                        f"the box {list(domain.lower)} - {list(domain.upper)} m needs {particles:.4g} particles"
                        f"{ghosts}, about {particles * per_particle / 1e9:.3g} GB, above domain.max_particles = "
                        f"{limit}{default}: take a larger spacing or a smaller box, or raise domain.max_particles")

    times = time.output_times if time is not None else ()
    times_ok = (time is not None and bool(times) and time.end_time > time.time_step
                and all(0.0 <= value <= time.end_time for value in times)
                and all(later - earlier >= time.time_step * (1.0 - 1e-9) for earlier, later in pairwise(times)))
    steps_ok = False
    if time is not None and time.end_time > time.time_step:
        limit = time.step_limit
        if physics is not None and _adaptive(physics, time.integration):
            largest_step = time.max_time_step or 100.0 * time.time_step
            fewest = time.end_time / largest_step
            if fewest > limit:
                given = ("" if time.max_time_step is not None
                         else f" (its default, 100 time_step = {largest_step:.6g} s)")
                problem(("time", "max_time_step"),
                        f"the implicit run takes at least end_time / max_time_step{given} = {fewest:.4g} steps, "
                        f"above time.max_steps = {limit}: take a larger max_time_step or raise time.max_steps")
        else:
            steps = time.end_time / time.time_step
            steps_ok = steps <= limit
            if not steps_ok:
                problem(("time", "time_step"),
                        f"the run to time.end_time = {time.end_time:.10g} s takes end_time / time_step = {steps:.4g} "
                        f"steps, above time.max_steps = {limit}: take a larger time_step or a shorter end_time, or "
                        "raise time.max_steps")

    if times_ok:
        last = times[-1]
        if last < time.end_time and not math.isclose(last, time.end_time, rel_tol=1e-9):
            problem(("time", "end_time"), f"the last of time.output_times is {last:.10g} s, where the run stops; "
                                          f"set end_time to {last:.10g} s or add it to output_times")
        if steps_ok:  # a fixed-step mode: no two output times may fall on one whole step
            stored = whole_steps(times, time.time_step)
            for index in range(1, stored.size):
                if stored[index] <= stored[index - 1]:
                    problem(("time", "output_times", index),
                            f"is stored at step {stored[index]}, the step of time.output_times[{index - 1}] "
                            f"(the nearest whole step of time.time_step = {time.time_step:.6g} s): move it "
                            "by half a step")

    advection = sections.get("advection")
    if advection is not None and domain is not None and axes_ok:
        diagonal = math.sqrt(sum((high - low) ** 2 for low, high in zip(domain.lower, domain.upper)))
        if advection.width > 1000.0 * diagonal:
            problem(("advection", "width"), f"must be at most 1000 box diagonals, {1000.0 * diagonal:.6g} m: wider, "
                                            "the profile is uniform across the box to 5e-7")
        if advection.width < 0.5 * domain.spacing:
            problem(("advection", "width"), f"must be at least half a spacing, {0.5 * domain.spacing:.6g} m: a "
                                            "narrower profile is a spike on at most one particle (gaussian) or may "
                                            "hold no particle (top_hat)")

    shear = sections.get("shear")
    if shear is not None and time is not None:
        strain = shear.shear_rate * time.time_step
        if strain > SHEAR_STRAIN_STEP_LIMIT:
            problem(("shear", "shear_rate"),
                    f"shears {strain:.3g} per step of time.time_step = {time.time_step:.6g} s, above "
                    f"{SHEAR_STRAIN_STEP_LIMIT:g} (a soil yields at strains of about 1e-3): take a smaller "
                    "shear_rate or time_step")

    seepage = sections.get("seepage")
    consolidation = sections.get("consolidation")
    if consolidation is not None and seepage is not None and consolidation.load > 0.0:
        nu = consolidation.poisson_ratio
        constrained = consolidation.young_modulus * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))
        strain = consolidation.load / constrained
        if strain >= seepage.porosity:
            problem(("consolidation", "load"),
                    f"compresses the skeleton elastically by load / M = {strain:.3g} (M = E (1 - nu) / ((1 + nu) "
                    f"(1 - 2 nu)) = {constrained:.4g} Pa, the constrained modulus), at least the porosity "
                    f"{seepage.porosity:g}: the pores would close")
    if seepage is not None and domain is not None and axes_ok:
        heads = [condition.head for condition in seepage.boundaries.values() if condition.type == "head"]
        if consolidation is not None:
            heads += [condition.head for condition in consolidation.drained_boundaries.values()
                      if condition.type == "head"]
        if seepage.initial_profile is not None:
            heads += list(seepage.initial_profile.head)
        elif seepage.initial_water_table is not None:
            heads.append(seepage.initial_water_table - domain.upper[-1])
        if heads:
            suction = max(0.0, -min(heads))
            relative = _relative_conductivity(seepage, suction)
            if not relative >= RELATIVE_CONDUCTIVITY_MINIMUM:
                law = ("k_sat exp(-g_a s)" if seepage.conductivity == "gardner"
                       else "Mualem's k_sat S_e^g_l [1 - (1 - S_e^(1/m))^m]^2")
                problem(("seepage", "shape_a"),
                        f"at the largest suction of the initial state and the boundaries, s = {suction:.6g} m, the "
                        f"conductivity {law} is {relative:.3g} k_sat, below {RELATIVE_CONDUCTIVITY_MINIMUM:g} k_sat "
                        "(zero in float64; the stable step of Eq. 84 divides by it): take a smaller shape_a")
            lowest = min(heads)
            content = 1.0 + seepage.fluid_density * seepage.gravity * lowest / seepage.fluid_bulk_modulus
            if not content > 0.0:
                problem(("seepage", "fluid_bulk_modulus"),
                        f"with the lowest initial or boundary head, {lowest:.6g} m, the pore water's content "
                        f"1 + gamma_f h / K_f (Eq. 23 linearised) is {content:.3g}, not positive: the fluid is "
                        "too soft for that suction")


def _relative_conductivity(seepage, suction):
    """k / k_sat (-) at ``suction`` s = -h >= 0 (m) by the case's functions (Eqs. 47, 48, 93; the formulas of
    sph.models.hydraulics): Gardner's exp(-g_a s), or Mualem's on van Genuchten's or Gardner's effective saturation.
    0 where it underflows, nan where it does not evaluate."""
    if suction <= 0.0:
        return 1.0
    with np.errstate(all="ignore"):
        if seepage.conductivity == "gardner":
            return float(np.exp(-seepage.shape_a * suction))
        if seepage.retention == "gardner":
            effective = np.exp(-seepage.shape_a * suction)
        else:
            exponent = (1.0 - seepage.shape_n) / seepage.shape_n
            effective = (1.0 + np.float64(seepage.shape_a * suction) ** seepage.shape_n) ** exponent
        if not effective > 0.0:
            return 0.0
        shape_m = (seepage.shape_n - 1.0) / seepage.shape_n
        inner = 1.0 - (1.0 - effective ** (1.0 / shape_m)) ** shape_m
        return float(effective ** seepage.mualem_exponent * inner * inner)


def _length_reason(count, dimension):
    """Reason for a list with the wrong number of entries."""
    entries = "entry" if dimension == 1 else "entries"
    return f"expected {dimension} {entries} (domain.dimension = {dimension}), got {count}"

"""Case files: every parameter of a run, validated and converted to SI when loaded.

A case is a TOML file (or a dictionary of the same structure) with the
sections ``[case]``, ``[domain]``, ``[time]`` and one section named after the
physics, for example ``[advection]``. :func:`load_case` checks every value,
converts quantities given with units (see :mod:`sph.io.units`) to SI, fills
defaults and returns an immutable :class:`Case`. Every problem found is
reported at once in a single :class:`CaseError`, one line per problem in the
form ``key.path = value: reason``.

Shipped cases live in ``sph/cases/<name>.toml``; see :func:`available_cases`
and :func:`case_path`.
"""

import difflib
import hashlib
import json
import numbers
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Optional, get_args, get_origin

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
    "Domain",
    "TimeSettings",
    "available_cases",
    "case_path",
    "load_case",
    "parameter_hash",
    "unit_kinds",
]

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


def _bounded(value, kind, minimum, maximum, include_minimum, include_maximum):
    """``value`` of ``kind`` converted to SI and checked against the bounds (ValueError with the reason)."""
    number = convert(value, kind)
    too_low = minimum is not None and (number < minimum if include_minimum else number <= minimum)
    too_high = maximum is not None and (number > maximum if include_maximum else number >= maximum)
    if too_low or too_high:
        suffix = "" if kind == "dimensionless" else f" ({SI_UNITS[kind]})"
        raise ValueError(_requirement(minimum, maximum, include_minimum, include_maximum) + suffix)
    return number


def _quantity(kind, minimum=None, maximum=None, include_minimum=True, include_maximum=True):
    """Validator of one quantity of ``kind`` (see :mod:`sph.io.units`) within optional bounds.

    The kind is kept as the validator's ``kind`` attribute (see :func:`unit_kinds`)."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind of quantity {kind!r}")

    def validate(value):
        return _bounded(value, kind, minimum, maximum, include_minimum, include_maximum)

    validate.kind = kind
    return BeforeValidator(validate)


def _quantity_by(selector, kinds, minimum=None):
    """Validator of a quantity whose kind depends on the value of the earlier field ``selector`` of the same
    section: ``kinds`` maps each value of it to a kind. ``kind`` is then that mapping (see :func:`unit_kinds`)."""
    if not set(kinds.values()) <= set(KINDS):
        raise ValueError(f"unknown kind of quantity in {kinds!r}")

    def validate(value, info):
        choice = info.data.get(selector)
        if choice in kinds:
            try:
                return _bounded(value, kinds[choice], minimum, None, True, True)
            except ValueError as error:
                raise ValueError(f"with {selector} = {choice!r}, {error}") from None
        # The selector is itself invalid (and reported): accept the value in any of its kinds.
        reasons = []
        for kind in dict.fromkeys(kinds.values()):
            try:
                return _bounded(value, kind, minimum, None, True, True)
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


def _integer(minimum=None, choices=None):
    """Validator of an integer (not a bool, not a float) with an optional minimum or choice list."""

    def validate(value):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ValueError("expected an integer")
        number = int(value)
        if choices is not None and number not in choices:
            listed = ", ".join(str(choice) for choice in choices[:-1]) + f" or {choices[-1]}"
            raise ValueError(f"must be {listed}")
        if minimum is not None and number < minimum:
            raise ValueError(f"must be >= {minimum}")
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


Length = Annotated[float, _quantity("length")]
PositiveLength = Annotated[float, _quantity("length", minimum=0.0, include_minimum=False)]
PositiveTime = Annotated[float, _quantity("time", minimum=0.0, include_minimum=False)]
Time = Annotated[float, _quantity("time")]
Velocity = Annotated[float, _quantity("velocity")]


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


class Domain(_Section):
    """The ``[domain]`` section: the box filled with particles (lengths in m)."""

    dimension: Annotated[int, _integer(choices=(1, 2, 3))]
    """Number of space dimensions, 1, 2 or 3."""
    lower: tuple[Length, ...]
    """Lower corner (m), one entry per dimension."""
    upper: tuple[Length, ...]
    """Upper corner (m), one entry per dimension, each above ``lower``."""
    spacing: PositiveLength
    """Particle spacing dx (m), at most a quarter of the box on every axis."""
    smoothing_ratio: Annotated[float, _quantity("dimensionless", minimum=1.0, maximum=2.0)] = 1.3
    """Smoothing length over spacing, h/dx (-), in [1, 2]."""
    jitter: Annotated[
        float, _quantity("dimensionless", minimum=0.0, maximum=0.5, include_maximum=False)
    ] = 0.0
    """Random displacement of the lattice as a fraction of dx (-), in [0, 0.5)."""
    seed: Annotated[int, _integer(minimum=0)] = 0
    """Seed of the jitter's random generator."""
    skin_ratio: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0)] = 0.1
    """Neighbour-list skin as a fraction of the smoothing length (-), in [0, 1]."""


class TimeSettings(_Section):
    """The ``[time]`` section (times in s)."""

    time_step: PositiveTime
    """Time step dt (s)."""
    end_time: PositiveTime
    """Time at which the run stops (s), larger than ``time_step``."""
    output_times: tuple[Time, ...] = ()
    """Times of the stored snapshots (s), increasing, in [0, end_time]; default (0, end_time)."""
    progress: Annotated[bool, BeforeValidator(_boolean)] = True
    """Whether to show a progress bar."""
    integration: Annotated[str, _choice(INTEGRATION_MODES, "integration")] = "explicit"
    """Pressure head: "explicit" (the paper's leap-frog, bound by Eq. 84) or "implicit". Seepage and erosion
    (sph.solvers.implicit_head): BDF2 in mixed form with Picard iterations, ``time_step`` the first step.
    Consolidation (sph.solvers.coupled_implicit): the head and its coupling to the velocity implicit in every
    step, the mechanics explicit; ``time_step`` is then bound by the drained wave speed only."""
    max_time_step: Optional[PositiveTime] = None
    """Largest step of the implicit mode (s); default 100 time_step. Seepage and erosion."""
    picard_tolerance: Annotated[float, _quantity("length", minimum=0.0, include_minimum=False)] = 1.0e-8
    """Convergence of the implicit mode's Picard iteration on the head (m)."""
    linear_solver: Annotated[str, _choice(LINEAR_SOLVERS, "linear_solver")] = "auto"
    """Linear solver of each Picard iteration of the implicit mode, seepage and erosion (sph.solvers.implicit_head):
    "auto" (SuperLU in 1D and below 2000 soil particles, algebraic multigrid above), "direct" (SuperLU),
    "gmres" (incomplete-LU GMRES) or "amg" (multigrid-preconditioned GMRES)."""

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
    """Uniform velocity relative to the particles (m/s), one entry per dimension."""
    profile: Annotated[str, _choice(PROFILES, "profile")]
    """Initial profile, "gaussian" or "top_hat"."""
    centre: tuple[Length, ...]
    """Centre of the initial profile (m), one entry per dimension, inside the domain."""
    width: PositiveLength
    """Standard deviation (gaussian) or half width (top_hat) of the profile (m)."""
    amplitude: Annotated[float, _quantity("dimensionless", minimum=0.0, include_minimum=False)] = 1.0
    """Peak concentration (-)."""
    regularisation_interval: Annotated[int, _integer(minimum=0)] = 0
    """Steps between Shepard regularisations of C (Eq. 91); 0 for none."""
    scheme: Annotated[str, _choice(("central", "upwind", "limited"), "transport scheme")] = "central"
    """Transport scheme: "central" (the paper's Eq. 90), "upwind" (first order, monotone) or
    "limited" (pairwise MUSCL with minmod, second order where smooth, no wiggles)."""


class FaceBoundary(_Section):
    """One face's hydraulic condition: ``{ type = "head", head = 0.0 }``, ``{ type = "flux", flux = "0.1 m/day" }``
    (into the soil) or ``{ type = "impervious" }``."""

    type: Annotated[str, _choice(CONDITION_KINDS, "boundary type")]
    head: Optional[Length] = None
    """Pressure head on the face (m), for type "head"."""
    flux: Optional[Velocity] = None
    """Inflow flux through the face (m/s, positive into the soil), for type "flux"."""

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
    """Elevations z (m), increasing, at least two."""
    head: tuple[Length, ...]
    """Pressure heads h (m) at those elevations."""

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
    fluid_bulk_modulus: Annotated[float, _quantity("pressure", minimum=0.0, include_minimum=False)] = 2.0e9
    """Bulk modulus of the pore fluid K_f (Pa)."""
    fluid_density: Annotated[float, _quantity("density", minimum=0.0, include_minimum=False)] = 1000.0
    """Density of the pore fluid (kg/m^3)."""
    gravity: Annotated[float, _quantity("acceleration", minimum=0.0, include_minimum=False)] = 9.81
    """Gravitational acceleration g (m/s^2), acting along -z (the last axis)."""
    retention: Annotated[str, _choice(RETENTION_MODELS, "retention model")]
    """Retention curve: "gardner" (Eq. 92) or "van_genuchten" (Eq. 47)."""
    conductivity: Annotated[str, _choice(CONDUCTIVITY_MODELS, "conductivity model")]
    """Conductivity function: "gardner" (Eq. 93) or "mualem" (Eq. 48)."""
    saturated_conductivity: Annotated[float, _quantity("velocity", minimum=0.0, include_minimum=False)]
    """k_sat (m/s)."""
    residual_saturation: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0, include_maximum=False)]
    """S_res (-), below saturated_saturation."""
    saturated_saturation: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0, include_minimum=False)] = 1.0
    """S_sat (-), in (0, 1]."""
    shape_a: Annotated[float, _quantity("1/length", minimum=0.0, include_minimum=False)]
    """g_a (1/m) of Eqs. 47 and 92."""
    shape_n: Annotated[float, _quantity("dimensionless", minimum=1.0, include_minimum=False)] = 2.0
    """g_n (-) of Eq. 47, > 1 (van Genuchten only)."""
    mualem_exponent: Annotated[float, _quantity("dimensionless")] = 0.5
    """g_l (-) of Eq. 48."""
    initial_water_table: Optional[Length] = None
    """Elevation z of the initial water table (m): the initial head is hydrostatic, h = z_wt - z."""
    initial_profile: Optional["HeadProfile"] = None
    """Or a given initial profile: pressure head (m) at elevations (m), interpolated linearly in z."""
    boundaries: dict[str, FaceBoundary] = {}
    """Face name -> condition; faces not named are impervious. Faces: bottom/top (z), left/right (x, 2D)."""


Fraction = Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0)]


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
    """Initial concentration of fluidised fines C_0 (-)."""
    solid_density: Annotated[float, _quantity("density", minimum=0.0, include_minimum=False)] = 2650.0
    """Intrinsic density of the grains rho_s (kg/m^3), the same for skeleton and fines."""
    erosion_law: Annotated[str, _choice(EROSION_LAWS, "erosion law")] = "law1"
    """Table 1: "law1" lambda_e (fc - fc_inf)|q|, "law2" lambda_e (1 - phi)(fc - fc_inf)|q|, "law3" lambda_e fc |q|."""
    erosion_coefficient: Annotated[float, _quantity("1/length", minimum=0.0)]
    """lambda_e (1/m)."""
    ultimate_fines: Annotated[str, _choice(ULTIMATE_FINES, "ultimate fines model")] = "constant"
    """Ultimate fines content f_c_inf: "constant", "cividini_gioda" or "sterpi"."""
    ultimate_fines_content: Fraction = 0.0
    """f_c_inf (-) of the "constant" model."""
    sterpi: Optional[tuple[float, float, float]] = None
    """[a, b, c] of Sterpi's f_c_inf = f_c0 exp(-t^b i^c / a), t in hours (the "sterpi" model)."""
    cividini_limit: Optional[Fraction] = None
    """f*_c_inf (-) of the "cividini_gioda" model."""
    cividini_reference_flux: Optional[Annotated[float, _quantity("velocity", minimum=0.0, include_minimum=False)]] = None
    """q* (m/s) of the "cividini_gioda" model."""
    cividini_slope: Optional[Annotated[float, _quantity("dimensionless", minimum=0.0)]] = None
    """alpha_er (-) of the "cividini_gioda" model."""
    critical_gradient: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.0
    """i_c (-): no erosion where |grad H| <= i_c (assumption (b) of Sec. 2.1)."""
    saturation_threshold: Fraction = 0.0
    """No erosion where S_r is below this (-) (assumption (b) of Sec. 2.1)."""
    deposition_law: Annotated[str, _choice(DEPOSITION_LAWS, "deposition law")] = "none"
    """Table 1: "none", "law1" lambda_d C |q|, "law2" lambda_d (1 - phi) C |q|, "law3" lambda_d (1 - phi) C |q|^2."""
    deposition_coefficient: Annotated[float, _quantity_by("deposition_law", DEPOSITION_KINDS, minimum=0.0)] = 0.0
    """lambda_d (1/m; s/m^2 for law3, whose rate is lambda_d (1 - phi) C |q|^2)."""
    permeability: Annotated[str, _choice(PERMEABILITY_MODELS, "permeability model")] = "constant"
    """k_sat against the state: "constant", "kozeny_carman" (Eq. 49) or "modified_kozeny_carman" (Eq. 94)."""
    permeability_exponent: Annotated[float, _quantity("dimensionless", minimum=0.0, include_minimum=False)] = 3.0
    """n_r (-) of Eq. 94."""
    clogging_coefficient: Annotated[float, _quantity("1/density", minimum=0.0)] = 0.0
    """k_r (m^3/kg) of Eq. 94: f_r = 1 - k_r m_de."""
    residual_permeability: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.0
    """k_a (-) of Eq. 94."""
    mixture_balance: Annotated[str, _choice(MIXTURE_BALANCES, "mixture balance")] = "volume"
    """"volume" (beta = 1, water and fines volumes conserved) or "paper" (beta = rho_s / rho_f as printed in
    Eqs. 76 and 80, which creates pore water as fines erode); see ``docs/errata.md`` E6."""
    scheme: Annotated[str, _choice(TRANSPORT_SCHEMES, "transport scheme")] = "central"
    """Transport of C: "central" (the paper's Eq. 90), "upwind" or "limited" (see the advection section)."""
    regularisation_interval: Annotated[int, _integer(minimum=0)] = 0
    """Steps between Shepard regularisations of C (Eq. 91); 0 for none."""
    inflow_concentration: dict[str, Fraction] = {}
    """Face name -> concentration C (-) of the water entering there (0 for clear water); other faces let C out
    freely."""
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
        if self.sterpi is not None and not all(value > 0.0 for value in self.sterpi[:1]):
            raise ValueError(f"sterpi = {list(self.sterpi)!r}: a must be positive")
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


Angle = Annotated[float, _quantity("angle", minimum=0.0, maximum=90.0, include_minimum=False, include_maximum=False)]
NonNegativeAngle = Annotated[float, _quantity("angle", minimum=0.0, maximum=90.0, include_maximum=False)]
Stress = Annotated[float, _quantity("pressure")]
NonNegativeStress = Annotated[float, _quantity("pressure", minimum=0.0)]


class Soil(_Section):
    """The ``[soil]`` section: the suction- and erosion-dependent Drucker-Prager model (Sec. 2.8, Eqs. 51-65).

    Angles in degrees, stresses in Pa (or with units). See :mod:`sph.models.drucker_prager`.
    """

    young_modulus: Annotated[float, _quantity("pressure", minimum=0.0, include_minimum=False)]
    """E (Pa)."""
    poisson_ratio: Annotated[float, _quantity("dimensionless", minimum=-1.0, maximum=0.5, include_minimum=False,
                                              include_maximum=False)]
    """nu (-), in (-1, 0.5)."""
    density: Optional[Annotated[float, _quantity("density", minimum=0.0, include_minimum=False)]] = None
    """Density of the soil (kg/m^3); simple_shear needs it, consolidation takes its densities from
    consolidation.solid_density and the porosity."""
    peak_friction_angle: Angle
    """phi'_pk0 (degrees), the initial (uneroded) peak effective friction angle, in (0, 90)."""
    residual_friction_angle: Angle
    """phi'_res (degrees), at most the peak."""
    peak_cohesion: NonNegativeStress
    """c'_pk0 (Pa)."""
    residual_cohesion: NonNegativeStress = 0.0
    """c'_res (Pa), at most the peak."""
    suction_friction_angle: NonNegativeAngle = 0.0
    """phi_s0 (degrees) of Eq. 53."""
    suction_cohesion: NonNegativeStress = 0.0
    """c_s0 (Pa) of Eq. 54."""
    suction_cohesion_rate: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.0
    """B_s (-) of Eq. 54."""
    softening_rate: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.0
    """eta (-) of Eqs. 55-56."""
    dilatancy_decay: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.0
    """alpha (-) of Eq. 62."""
    initial_dilatancy_angle: NonNegativeAngle = 0.0
    """psi_0 (degrees)."""
    initial_fines: Fraction = 0.0
    """f_c0 (-) of Eqs. 57-58."""
    ultimate_fines: Fraction = 0.0
    """f_c_inf (-) of Eqs. 57-58."""
    atmospheric_pressure: Annotated[float, _quantity("pressure", minimum=0.0, include_minimum=False)] = 101.0e3
    """p_atm (Pa)."""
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


class Shear(_Section):
    """The ``[shear]`` section: the simple-shear test of Sec. 4.1 (Fig. 4a) on the domain's box (2D)."""

    shear_rate: Annotated[float, _quantity("1/time", minimum=0.0, include_minimum=False)]
    """theta (1/s): the ring is driven with v_x = theta (y - y_centre), v_y = 0."""
    ring_width: PositiveLength
    """Width of the driven ring (m), at least one kernel support (2 h)."""
    initial_stress: Stress
    """Isotropic initial effective stress (Pa, compression negative)."""
    suction: NonNegativeStress = 0.0
    """Suction p_s (Pa), held constant."""
    erosion_degree: Annotated[float, _quantity("dimensionless", minimum=0.0, maximum=1.0)] = 0.0
    """Degree of erosion (-): the fines content is f_c0 (1 - degree)."""
    artificial_viscosity: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.1
    """Monaghan's coefficient alpha (-) of the viscous part of C_ij in Eq. 77 (default 0.1); 0 for none."""


class Consolidation(_Section):
    """The ``[consolidation]`` section: a skeleton coupled to the [seepage] head (Sec. 4.2, Eqs. 34-36, 77, 80),
    elastic, or the Drucker-Prager model of a ``[soil]`` section (Sec. 2.8) with the same E and nu.

    Stage 1 (until ``undrained_duration``) uses ``seepage.boundaries``; stage 2 uses
    ``drained_boundaries``. See :mod:`sph.solvers.coupled`.
    """

    young_modulus: Annotated[float, _quantity("pressure", minimum=0.0, include_minimum=False)]
    """E of the skeleton (Pa)."""
    poisson_ratio: Annotated[float, _quantity("dimensionless", minimum=-1.0, maximum=0.5, include_minimum=False,
                                              include_maximum=False)]
    """nu (-), in (-1, 0.5)."""
    solid_density: Annotated[float, _quantity("density", minimum=0.0, include_minimum=False)]
    """Density of the grains rho_s (kg/m^3)."""
    momentum: Annotated[str, _choice(MOMENTUM_EQUATIONS, "momentum equation")] = "mixture"
    """"mixture" (Eq. 34) or "solid" (Eq. 36, discretised as Eq. 77)."""
    load: NonNegativeStress = 0.0
    """Normal pressure on the traction face (Pa, compression positive)."""
    ramp_duration: Annotated[float, _quantity("time", minimum=0.0)] = 0.0
    """The load rises linearly from 0 over this time (s)."""
    undrained_duration: Annotated[float, _quantity("time", minimum=0.0)] = 0.0
    """End of stage 1 (s): from then on ``drained_boundaries`` replace ``seepage.boundaries``."""
    damping: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.0
    """theta of the viscous damping of Eq. 86 (-); the paper uses 0.02 for elastic soil."""
    damping_form: Annotated[str, _choice(("absolute", "relative"), "damping form")] = "absolute"
    """Eq. 86 on the particle velocity ("absolute") or on its difference from the neighbours' ("relative")."""
    damping_duration: Optional[Annotated[float, _quantity("time", minimum=0.0)]] = None
    """The damping acts until this time (s); not given: throughout."""
    artificial_viscosity: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.0
    """Monaghan's alpha in C_ij (-); 0 for none."""
    artificial_viscosity_beta: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.0
    """Monaghan's beta in C_ij (-)."""
    artificial_stress: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 0.0
    """epsilon of the artificial stress in C_ij (-); 0 for none (common value 0.5)."""
    artificial_stress_exponent: Annotated[float, _quantity("dimensionless", minimum=0.0)] = 2.55
    """n of the artificial stress (-)."""
    stress_regularisation_interval: Annotated[int, _integer(minimum=0)] = 0
    """Shepard regularisation of the stress (Eq. 87) every this many steps; 0 for never."""
    self_weight: Annotated[bool, BeforeValidator(_boolean)] = True
    """Gravity on the mixture and H = h + z; false solves for the excess over the geostatic state."""
    inertial_seepage: Annotated[bool, BeforeValidator(_boolean)] = True
    """Keep the solid-acceleration terms of Eqs. 79-80. With them the equations let waves grow where
    M phi rho_w > K_f (rho_t - rho_w), M the constrained modulus (a stiff skeleton in a soft pore fluid;
    sph.solvers.inertial_seepage, docs/errata.md E21, docs/findings.md F5; the run warns there): switch them off there."""
    initial_stress: Stress = 0.0
    """Isotropic initial effective stress (Pa, tension positive), with ``initial_state = "uniform"``."""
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
    """
    if isinstance(path_or_dict, Case):
        return path_or_dict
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
        if kind == "missing":
            lines.append(f"{key}: missing required value")
        elif kind == "extra_forbidden":
            allowed = list(model.model_fields)
            unknown = str(item["loc"][-1])
            lines.append(f"{key}: unknown key{_suggest(unknown, allowed)} (allowed: {', '.join(allowed)})")
        else:
            lines.append(f"{key} = {item['input']!r}: {_reason(item)}")
    return lines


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
                counts = [(high - low) / domain.spacing for low, high in zip(domain.lower, domain.upper)]
                if any(abs(c - round(c)) > 1e-6 for c in counts):
                    problem(("domain", "spacing"), "must divide the box evenly for the ghost boundary layers of seepage")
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
    return problems


def _length_reason(count, dimension):
    """Reason for a list with the wrong number of entries."""
    entries = "entry" if dimension == 1 else "entries"
    return f"expected {dimension} {entries} (domain.dimension = {dimension}), got {count}"

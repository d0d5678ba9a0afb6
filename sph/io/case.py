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
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Optional, get_args, get_origin

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, ValidationError, model_validator

from sph.io.case_checks import cross_field_problems, default_particle_limit, format_key, is_adaptive, whole_steps
from sph.io.quantities import (CASE_NAME_PATTERN, CLOGGING_LIMIT, CONDITION_KINDS, CONDUCTIVITY_MODELS,
                               COORDINATE_LIMIT, DEFAULT_MAX_STEPS, DEPOSITION_KINDS, DEPOSITION_LAWS, EROSION_LAWS,
                               EXTRA_SECTIONS, GRADIENT_LIMIT, GRAVITY_LIMIT, INITIAL_STATES, INTEGRATION_MODES,
                               LINEAR_SOLVERS, MECHANICAL_KINDS, MIXTURE_BALANCES, MOMENTUM_EQUATIONS, MUALEM_LIMIT,
                               PARTICLE_LIMIT, PERMEABILITY_EXPONENT_LIMIT, PERMEABILITY_MODELS, PHYSICS,
                               PHYSICS_SECTIONS, PICARD_TOLERANCE_RANGE, PROFILES, QUADRATIC_COEFFICIENT_LIMIT,
                               RATE_COEFFICIENT_LIMIT, RETENTION_MODELS, SEED_LIMIT, SHAPE_A_LIMIT, SHAPE_N_LIMIT,
                               SHEAR_RATE_LIMIT, SPACING_MINIMUM, STEP_LIMIT, STERPI_A_LIMIT, STERPI_EXPONENT_LIMIT,
                               STRESS_EXPONENT_LIMIT, TRANSPORT_SCHEMES, ULTIMATE_FINES, WHY_CLOGGING, WHY_COORDINATE,
                               WHY_EXPONENT, WHY_GRADIENT, WHY_GRAVITY, WHY_MUALEM, WHY_RATE_COEFFICIENT, WHY_SEED,
                               WHY_SHAPE_A, WHY_SHAPE_N, WHY_SHEAR_RATE, WHY_SPACING, WHY_STERPI_A, WHY_STERPI_EXPONENT,
                               WHY_STRESS_EXPONENT, Angle, Conductivity, Decay, Density, Duration, FluidModulus, Flux,
                               Fraction, Head, Interval, Length, Modulus, NonNegativeAngle, NonNegativeStress,
                               PoissonRatio, PositiveLength, PositiveStress, PositiveTime, Stress, Time, Velocity,
                               Viscosity, boolean_value, case_name_value, choice_field, integer_field, number_field,
                               quantity_by_field, quantity_field, text_value)
from sph.io.units import CaseError, convert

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
]

class CaseWarning(UserWarning):
    """A case loads and runs, but not quite as written: e.g. output times moved to the nearest whole step.
    :func:`load_case` issues at most one per kind of concern, one line each."""


#: Directory of the case files shipped with the package.
CASES_DIRECTORY = Path(__file__).resolve().parents[1] / "cases"




class _Section(BaseModel):
    """Common configuration: immutable, unknown keys rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid")


class CaseInfo(_Section):
    """The ``[case]`` section: what is run."""

    name: Annotated[str, BeforeValidator(case_name_value)]
    """Case name, letters, digits, '_' and '-'."""
    physics: Annotated[str, choice_field(PHYSICS, "physics")]
    """One of :data:`PHYSICS`; the case must then have a section of that name."""
    description: Annotated[str, BeforeValidator(text_value)] = ""
    """Free text."""




class GroundSurface(_Section):
    """A ground surface over a 2D box: ``{ x = [0.0, 0.8, 2.0, 2.8], z = [1.2, 1.2, 0.6, 0.6] }`` (m, m)."""

    x: tuple[Length, ...]
    """Horizontal coordinates (m), increasing from the box's lower x to its upper x, at least two."""
    z: tuple[Length, ...]
    """Heights of the surface there (m), within the box."""

    @model_validator(mode="after")
    def _consistent(self):
        if len(self.x) < 2 or len(self.x) != len(self.z):
            raise ValueError("x and z need the same number of entries, at least two")
        if any(b <= a for a, b in zip(self.x, self.x[1:])):
            raise ValueError("x must increase")
        return self


class Domain(_Section):
    """The ``[domain]`` section: the box filled with particles (lengths in m)."""

    dimension: Annotated[int, integer_field(choices=(1, 2, 3))]
    """Number of space dimensions, 1, 2 or 3."""
    lower: tuple[Length, ...]
    """Lower corner (m), one entry per dimension, each within +-1e6 m (plausibility bound: 1000 km)."""
    upper: tuple[Length, ...]
    """Upper corner (m), one entry per dimension, each above ``lower`` and within +-1e6 m."""
    spacing: Annotated[float, quantity_field("length", SPACING_MINIMUM, COORDINATE_LIMIT, why=WHY_COORDINATE,
                                        floor=WHY_SPACING)]
    """Particle spacing dx (m), at most a quarter of the box on every axis; at least 1e-6 m (plausibility bound:
    below a clay platelet) and 1e-9 of the largest coordinate magnitude (float64 resolution of the positions)."""
    smoothing_ratio: Annotated[float, quantity_field("dimensionless", minimum=1.0, maximum=2.0)] = 1.3
    """Smoothing length over spacing, h/dx (-), in [1, 2]."""
    jitter: Annotated[
        float, quantity_field("dimensionless", minimum=0.0, maximum=0.5, include_maximum=False)
    ] = 0.0
    """Random displacement of the lattice as a fraction of dx (-), in [0, 0.5)."""
    seed: Annotated[int, integer_field(minimum=0, maximum=SEED_LIMIT, why=WHY_SEED)] = 0
    """Seed of the jitter's random generator, in [0, 2^63 - 1]."""
    skin_ratio: Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0)] = 0.1
    """Neighbour-list skin as a fraction of the smoothing length (-), in [0, 1]."""
    max_particles: Optional[Annotated[int, integer_field(minimum=1, maximum=PARTICLE_LIMIT,
                                                    why="the neighbour lists hold 32-bit indices")]] = None
    """Largest number of particles (ghosts included) the case may have; default (not given): as many as the
    physics is estimated to hold in :data:`MEMORY_BUDGET`, 8 GB, a third of a 24 GB machine
    (:attr:`Case.particle_limit`, :data:`MEMORY_PER_PARTICLE`: about 2e7 for 2D advection, 2e6 for 2D seepage
    in the implicit mode, 4e5 for 2D consolidation in the implicit mode). The loader estimates the count and
    the memory before anything is allocated; give this to run a larger case."""
    ground_surface: Optional[GroundSurface] = None
    """Consolidation in 2D: the soil particles above this polyline are left out, a body with a free surface
    (``consolidation.boundaries.top = "free"``; docs/decisions.md D70). Not given: the whole box."""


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
    progress: Annotated[bool, BeforeValidator(boolean_value)] = True
    """Whether to show a progress bar."""
    integration: Annotated[str, choice_field(INTEGRATION_MODES, "integration")] = "explicit"
    """Pressure head: "explicit" (the paper's leap-frog, bound by Eq. 84) or "implicit". Seepage and erosion
    (sph.solvers.implicit_head): BDF2 in mixed form with Picard iterations, ``time_step`` the first step.
    Consolidation (sph.solvers.coupled_implicit): the head and its coupling to the velocity implicit in every
    step, the mechanics explicit; ``time_step`` is then bound by the drained wave speed only."""
    max_time_step: Optional[PositiveTime] = None
    """Largest step of the implicit mode (s); default 100 time_step. Seepage and erosion. At most 1e10 s
    (plausibility bound)."""
    picard_tolerance: Annotated[float, quantity_field("length", *PICARD_TOLERANCE_RANGE)] = 1.0e-8
    """Convergence of the implicit mode's Picard iteration on the head (m), in [1e-12, 1] m (below, float64 cannot
    converge on heads of metres; above, it does not iterate)."""
    linear_solver: Annotated[str, choice_field(LINEAR_SOLVERS, "linear_solver")] = "auto"
    """Linear solver of each Picard iteration of the implicit mode, seepage and erosion (sph.solvers.implicit_head):
    "auto" (SuperLU in 1D and below 2000 soil particles, algebraic multigrid above), "direct" (SuperLU),
    "gmres" (incomplete-LU GMRES) or "amg" (multigrid-preconditioned GMRES)."""
    max_steps: Optional[Annotated[int, integer_field(minimum=1, maximum=STEP_LIMIT,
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
    profile: Annotated[str, choice_field(PROFILES, "profile")]
    """Initial profile, "gaussian" or "top_hat"."""
    centre: tuple[Length, ...]
    """Centre of the initial profile (m), one entry per dimension, inside the domain (and within +-1e6 m)."""
    width: PositiveLength
    """Standard deviation (gaussian) or half width (top_hat) of the profile (m), at most 1e6 m (plausibility
    bound: 1000 km) and 1000 box diagonals
    (wider, the profile is uniform across the box to 5e-7) and at least half a spacing (narrower, a spike on at
    most one particle, or a top hat that may hold none)."""
    amplitude: Annotated[float, quantity_field("dimensionless", 0.0, 1.0e6, include_minimum=False,
                                          why="plausibility bound; Eq. 90 is linear in C, so the scale is free")] = 1.0
    """Peak concentration (-), in (0, 1e6] (a plausibility bound: Eq. 90 is linear in C)."""
    regularisation_interval: Interval = 0
    """Steps between Shepard regularisations of C (Eq. 91); 0 for none; at most 2^31 - 1."""
    scheme: Annotated[str, choice_field(("central", "upwind", "limited"), "transport scheme")] = "central"
    """Transport scheme: "central" (the paper's Eq. 90), "upwind" (first order, monotone) or
    "limited" (pairwise MUSCL with minmod, second order where smooth, no wiggles)."""


class FaceBoundary(_Section):
    """One face's hydraulic condition: ``{ type = "head", head = 0.0 }``, ``{ type = "flux", flux = "0.1 m/day" }``
    (into the soil) or ``{ type = "impervious" }``."""

    type: Annotated[str, choice_field(CONDITION_KINDS, "boundary type")]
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

    porosity: Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0, include_minimum=False,
                                              include_maximum=False)]
    """Porosity phi (-), in (0, 1)."""
    fluid_bulk_modulus: FluidModulus = 2.0e9
    """Bulk modulus of the pore fluid K_f (Pa), in [1e3, 2e12] Pa (plausibility bounds: a hundredth of air's at
    atmospheric pressure, above diamond)."""
    fluid_density: Density = 1000.0
    """Density of the pore fluid (kg/m^3), in [1, 25000] kg/m^3 (plausibility bounds: below air, above osmium)."""
    gravity: Annotated[float, quantity_field("acceleration", 0.0, GRAVITY_LIMIT, include_minimum=False,
                                        why=WHY_GRAVITY)] = 9.81
    """Gravitational acceleration g (m/s^2), acting along -z (the last axis); at most 1e4 m/s^2 (plausibility
    bound: about 1000 g, above geotechnical centrifuges)."""
    retention: Annotated[str, choice_field(RETENTION_MODELS, "retention model")]
    """Retention curve: "gardner" (Eq. 92) or "van_genuchten" (Eq. 47)."""
    conductivity: Annotated[str, choice_field(CONDUCTIVITY_MODELS, "conductivity model")]
    """Conductivity function: "gardner" (Eq. 93) or "mualem" (Eq. 48)."""
    saturated_conductivity: Conductivity
    """k_sat (m/s), at most 10 m/s (plausibility bound: above open gravel)."""
    residual_saturation: Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0,
                                                         include_maximum=False)]
    """S_res (-), below saturated_saturation."""
    saturated_saturation: Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0,
                                                          include_minimum=False)] = 1.0
    """S_sat (-), in (0, 1]."""
    shape_a: Annotated[float, quantity_field("1/length", 0.0, SHAPE_A_LIMIT, include_minimum=False, why=WHY_SHAPE_A)]
    """g_a (1/m) of Eqs. 47 and 92, at most 1e4 1/m (plausibility bound: an air-entry suction of 0.1 mm)."""
    shape_n: Annotated[float, quantity_field("dimensionless", 1.0, SHAPE_N_LIMIT, include_minimum=False,
                                        why=WHY_SHAPE_N)] = 2.0
    """g_n (-) of Eq. 47, in (1, 20] (van Genuchten only; plausibility bound: measured n stay below about 10)."""
    mualem_exponent: Annotated[float, quantity_field("dimensionless", -MUALEM_LIMIT, MUALEM_LIMIT,
                                                     why=WHY_MUALEM)] = 0.5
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

    initial_fines: Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0, include_maximum=False)]
    """Initial fines content f_c0 = V_se / V_s (-), in [0, 1)."""
    initial_concentration: Fraction = 0.0
    """Initial concentration of fluidised fines C_0 (-), in [0, 1]."""
    solid_density: Density = 2650.0
    """Intrinsic density of the grains rho_s (kg/m^3), the same for skeleton and fines; in [1, 25000] kg/m^3
    (plausibility bounds: below air, above osmium)."""
    erosion_law: Annotated[str, choice_field(EROSION_LAWS, "erosion law")] = "law1"
    """Table 1: "law1" lambda_e (fc - fc_inf)|q|, "law2" lambda_e (1 - phi)(fc - fc_inf)|q|, "law3" lambda_e fc |q|."""
    erosion_coefficient: Annotated[float, quantity_field("1/length", 0.0, RATE_COEFFICIENT_LIMIT,
                                                    why=WHY_RATE_COEFFICIENT)]
    """lambda_e (1/m), in [0, 1e8] (plausibility bound: 1e3 1/s under a Darcy flux of 1e-5 m/s)."""
    ultimate_fines: Annotated[str, choice_field(ULTIMATE_FINES, "ultimate fines model")] = "constant"
    """Ultimate fines content f_c_inf: "constant", "cividini_gioda" or "sterpi"."""
    ultimate_fines_content: Fraction = 0.0
    """f_c_inf (-) of the "constant" model, in [0, 1]."""
    sterpi: Optional[tuple[
        Annotated[float, number_field(0.0, STERPI_A_LIMIT, include_minimum=False, why=WHY_STERPI_A)],
        Annotated[float, number_field(0.0, STERPI_EXPONENT_LIMIT, why=WHY_STERPI_EXPONENT)],
        Annotated[float, number_field(0.0, STERPI_EXPONENT_LIMIT, why=WHY_STERPI_EXPONENT)],
    ]] = None
    """[a, b, c] of Sterpi's f_c_inf = f_c0 exp(-t^b i^c / a), t in hours (the "sterpi" model): plain numbers,
    a in (0, 1e6] (in h^b), b and c in [0, 10] (plausibility bounds: Sterpi's fit is 4.02, 0.5, 2.64)."""
    cividini_limit: Optional[Fraction] = None
    """f*_c_inf (-) of the "cividini_gioda" model, in [0, 1]."""
    cividini_reference_flux: Optional[Conductivity] = None
    """q* (m/s) of the "cividini_gioda" model, at most 10 m/s (plausibility bound: above open gravel)."""
    cividini_slope: Optional[Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0)]] = None
    """alpha_er (-) of the "cividini_gioda" model, the drop of f_c_inf per decade of |q| / q*, in [0, 1] (1 takes
    every fine out within a decade)."""
    critical_gradient: Annotated[float, quantity_field("dimensionless", 0.0, GRADIENT_LIMIT, why=WHY_GRADIENT)] = 0.0
    """i_c (-): no erosion where |grad H| <= i_c (assumption (b) of Sec. 2.1); in [0, 100] (plausibility bound:
    piping tests reach gradients of a few tens)."""
    saturation_threshold: Fraction = 0.0
    """No erosion where S_r is below this (-) (assumption (b) of Sec. 2.1), in [0, 1]."""
    deposition_law: Annotated[str, choice_field(DEPOSITION_LAWS, "deposition law")] = "none"
    """Table 1: "none", "law1" lambda_d C |q|, "law2" lambda_d (1 - phi) C |q|, "law3" lambda_d (1 - phi) C |q|^2."""
    deposition_coefficient: Annotated[float, quantity_by_field(
        "deposition_law", DEPOSITION_KINDS, minimum=0.0,
        maximum={"1/length": RATE_COEFFICIENT_LIMIT, "time/area": QUADRATIC_COEFFICIENT_LIMIT},
        why="plausibility bound, a rate of 1e3 1/s (law3: 1e2 1/s) under a Darcy flux of 1e-5 m/s")] = 0.0
    """lambda_d (1/m; s/m^2 for law3, whose rate is lambda_d (1 - phi) C |q|^2); at most 1e8 1/m (law3: 1e12 s/m^2;
    plausibility bounds: rates of 1e3 and 1e2 1/s under a Darcy flux of 1e-5 m/s)."""
    permeability: Annotated[str, choice_field(PERMEABILITY_MODELS, "permeability model")] = "constant"
    """k_sat against the state: "constant", "kozeny_carman" (Eq. 49) or "modified_kozeny_carman" (Eq. 94)."""
    permeability_exponent: Annotated[float, quantity_field("dimensionless", 0.0, PERMEABILITY_EXPONENT_LIMIT,
                                                      include_minimum=False, why=WHY_EXPONENT)] = 3.0
    """n_r (-) of Eq. 94, in (0, 20] (plausibility bound: Kozeny-Carman's is 3)."""
    clogging_coefficient: Annotated[float, quantity_field("1/density", 0.0, CLOGGING_LIMIT, why=WHY_CLOGGING)] = 0.0
    """k_r (m^3/kg) of Eq. 94: f_r = 1 - k_r m_de; in [0, 100] (plausibility bound: f_r = 0 at 10 g of deposit per
    m^3)."""
    residual_permeability: Fraction = 0.0
    """k_a (-) of Eq. 94, in [0, 1]: the share of the pore space's permeability left where clogging is complete."""
    mixture_balance: Annotated[str, choice_field(MIXTURE_BALANCES, "mixture balance")] = "volume"
    """"volume" (beta = 1, water and fines volumes conserved) or "paper" (beta = rho_s / rho_f as printed in
    Eqs. 76 and 80, which creates pore water as fines erode); see ``docs/errata.md`` E6."""
    scheme: Annotated[str, choice_field(TRANSPORT_SCHEMES, "transport scheme")] = "central"
    """Transport of C: "central" (the paper's Eq. 90), "upwind" or "limited" (see the advection section)."""
    regularisation_interval: Interval = 0
    """Steps between Shepard regularisations of C (Eq. 91); 0 for none; at most 2^31 - 1."""
    inflow_concentration: dict[str, Fraction] = {}
    """Face name -> concentration C (-) of the water entering there (0 for clear water), in [0, 1]; other faces let
    C out freely."""
    flow: Annotated[str, choice_field(("transient", "steady"), "flow")] = "transient"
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





class Shear(_Section):
    """The ``[shear]`` section: the simple-shear test of Sec. 4.1 (Fig. 4a) on the domain's box (2D)."""

    shear_rate: Annotated[float, quantity_field("1/time", 0.0, SHEAR_RATE_LIMIT, include_minimum=False,
                                           why=WHY_SHEAR_RATE)]
    """theta (1/s): the ring is driven with v_x = theta (y - y_centre), v_y = 0; at most 1e4 1/s (plausibility
    bound: above impact tests on soil), and shear_rate * time_step at most 1e-3 (the strain of one step)."""
    ring_width: PositiveLength
    """Width of the driven ring (m), at least one kernel support (2 h); at most 1e6 m (plausibility bound)."""
    initial_stress: Stress
    """Isotropic initial effective stress (Pa, compression negative), within +-1e10 Pa (plausibility bound)."""
    suction: NonNegativeStress = 0.0
    """Suction p_s (Pa), held constant; in [0, 1e10] (plausibility bound)."""
    erosion_degree: Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0)] = 0.0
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
    momentum: Annotated[str, choice_field(MOMENTUM_EQUATIONS, "momentum equation")] = "mixture"
    """"mixture" (Eq. 34) or "solid" (Eq. 36, discretised as Eq. 77)."""
    load: NonNegativeStress = 0.0
    """Normal pressure on the traction face (Pa, compression positive), in [0, 1e10] (plausibility bound)."""
    ramp_duration: Duration = 0.0
    """The load rises linearly from 0 over this time (s), at most 1e10 s (plausibility bound: about 317 years)."""
    undrained_duration: Duration = 0.0
    """End of stage 1 (s): from then on ``drained_boundaries`` replace ``seepage.boundaries``; at most end_time
    (and 1e10 s, a plausibility bound)."""
    damping: Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0)] = 0.0
    """theta of the viscous damping of Eq. 86 (-), in [0, 1]: a damping ratio, mu_d = theta sqrt(E / rho_s) / h
    (1 damps the wave of length h critically); the paper uses 0.02 for elastic soil."""
    damping_form: Annotated[str, choice_field(("absolute", "relative"), "damping form")] = "absolute"
    """Eq. 86 on the particle velocity ("absolute") or on its difference from the neighbours' ("relative")."""
    damping_duration: Optional[Duration] = None
    """The damping acts until this time (s); not given: throughout. At most 1e10 s (plausibility bound)."""
    artificial_viscosity: Viscosity = 0.0
    """Monaghan's alpha in C_ij (-); 0 for none; in [0, 10] (plausibility bound: the literature uses 0.01-1)."""
    artificial_viscosity_beta: Viscosity = 0.0
    """Monaghan's beta in C_ij (-), in [0, 10] (plausibility bound)."""
    artificial_stress: Annotated[float, quantity_field("dimensionless", minimum=0.0, maximum=1.0)] = 0.0
    """epsilon of the artificial stress in C_ij (-), in [0, 1] (the fraction of the tensile stress it takes);
    0 for none (common value 0.5)."""
    artificial_stress_exponent: Annotated[float, quantity_field("dimensionless", 0.0, STRESS_EXPONENT_LIMIT,
                                                           why=WHY_STRESS_EXPONENT)] = 2.55
    """n of the artificial stress (-), in [0, 10] (plausibility bound: the literature uses 2.55-4)."""
    stress_regularisation_interval: Interval = 0
    """Shepard regularisation of the stress (Eq. 87) every this many steps; 0 for never; at most 2^31 - 1."""
    self_weight: Annotated[bool, BeforeValidator(boolean_value)] = True
    """Gravity on the mixture and H = h + z; false solves for the excess over the geostatic state."""
    stress_divergence: Annotated[str, choice_field(("corrected", "raw"), "stress divergence")] = "corrected"
    """Kernel gradient of the momentum equation: "corrected", (M_i^-1 + M_j^-1) / 2 grad W, so that a column
    under its own weight settles to it (docs/decisions.md D68); "raw", Eq. 72 as the paper prints it (the
    effective stress then settles 2.2 % (1D) or 1.1 % (2D) short of the weight)."""
    inertial_seepage: Annotated[bool, BeforeValidator(boolean_value)] = True
    """Keep the solid-acceleration terms of Eqs. 79-80. With them the equations let waves grow where
    M phi rho_w > K_f (rho_t - rho_w), M the constrained modulus (a stiff skeleton in a soft pore fluid;
    sph.solvers.inertial_seepage, docs/errata.md E21, docs/findings.md F5; the run warns there): switch them off
    there."""
    initial_stress: Stress = 0.0
    """Isotropic initial effective stress (Pa, tension positive), with ``initial_state = "uniform"``; within
    +-1e10 Pa (plausibility bound)."""
    initial_state: Annotated[str, choice_field(INITIAL_STATES, "initial state")] = "uniform"
    """"uniform": the effective stress ``initial_stress`` everywhere. "equilibrium": a laterally uniform column
    in equilibrium with the initial head, the load and (with ``self_weight``) its own weight: the vertical
    total stress -load - g int_z^top rho_t dz, the vertical effective stress that plus S_r gamma_f h (Eq. 11),
    the horizontal ones K0 = nu / (1 - nu) times it (see :func:`sph.simulation.equilibrium_stress`); in
    equilibrium up to the SPH stress divergence's own error (a 2D column with a water table moved 56 times
    less in its first 4 ms than from zero stress)."""
    boundaries: dict[str, Annotated[str, choice_field(MECHANICAL_KINDS, "mechanical boundary")]] = {}
    """Face name -> "fixed" (no-slip), "slip" (free-slip), "traction" (carries ``load``) or "free" (no ghosts: a
    stress-free surface whose particles see a truncated support, as in the paper; impervious, so no other
    hydraulic condition may be named on it); unnamed faces are fixed."""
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
        problems = cross_field_problems(self.model_dump(exclude_none=True), _sections_of(self))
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
        return is_adaptive(self.case.physics, self.time.integration)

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
    if not CASE_NAME_PATTERN.fullmatch(str(name)) or not path.is_file():
        available = ", ".join(available_cases()) or "none"
        raise CaseError(f"no shipped case named {str(name)!r} (available: {available})")
    return path


def _validate(data, source):
    """Validate each section separately so that every problem is reported, then check across sections."""
    problems = []
    allowed = list(_COMMON_SECTIONS) + list(PHYSICS[:3]) + list(EXTRA_SECTIONS)
    for key in data:
        if key not in allowed:
            problems.append(f"{format_key((key,))}: unknown section{_suggest(key, allowed)} "
                            f"(allowed: {', '.join(allowed)})")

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

    problems.extend(cross_field_problems(data, sections))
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
        key = format_key(location)
        kind = item["type"]
        if kind == "missing" and isinstance(item["loc"][-1], int):
            # an entry of a fixed-length list: report the list and its length
            field = model.model_fields.get(str(item["loc"][0]))
            count = _fixed_length(field.annotation) if field is not None and len(item["loc"]) == 2 else None
            parent = format_key(location[:-1])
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

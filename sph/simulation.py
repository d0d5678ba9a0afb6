"""Run a validated case: ``sph.run(case)``.

The physics named in the case file picks a setup from :data:`SETUPS`; each
setup builds the particle set and the solver of its physics module and returns a
:class:`PreparedRun`: the time step's stability bounds (and other bounds of the
built material) and a generator that calls the compiled time loop and yields
snapshots. :func:`prepare` refuses a case whose time step or driven speed is
above its bound (:class:`~sph.io.units.CaseError`) before :func:`run` creates
any file. Snapshots go to an in-memory :class:`~sph.io.results.Result` and,
when ``out`` is given, to HDF5 and VTK as they are produced, so a run that
fails keeps its last good output.
"""

import time
from collections import namedtuple

import numpy as np

from sph.core.boundaries import FaceCondition
from sph.core.integrate import ADVECTION_COURANT, ADVECTION_COURANT_LIMITS, StabilityError
from sph.core.neighbours import cell_sort_order
from sph.core.particles import apply_order, lattice
from sph.io.case import load_case
from sph.io.results import Result, ResultWriter
from sph.io.units import CaseError
from sph.models.drucker_prager import DruckerPrager
from sph.models.hydraulics import HydraulicModel
from sph.solvers.coupled import CoupledColumn, Skeleton
from sph.solvers.implicit_head import ImplicitHead
from sph.solvers.seepage import SeepageColumn
from sph.solvers.erosion_settings import ErosionSettings
from sph.solvers.seepage_erosion import SeepageErosion
from sph.solvers.simple_shear import DRIVEN_SPEED_FRACTION, SimpleShear
from sph.solvers.transport import NonFiniteError, inflow_particles, iterate_advection


class SimulationError(RuntimeError):
    """A run stopped: a field outside its physical bounds or not finite (the message names the field, particle,
    value, bound and step), a CFL breach during the run, or a volume fraction outside [0, 1]."""


#: A bound that :func:`prepare` checks before the run: the case key, its value and the bound (both in
#: ``unit``), and what the bound is ("the stability bound 0.2 s of ...").
PreRunLimit = namedtuple("PreRunLimit", ["key", "value", "bound", "unit", "kind", "what"])

#: A case built for running: ``limits`` (:class:`PreRunLimit`, checked by :func:`prepare`) and ``snapshots``,
#: a function ``snapshots(progress, summary)`` returning the generator of (time, positions, fields).
PreparedRun = namedtuple("PreparedRun", ["limits", "snapshots"])


def time_step_limit(case, bound, what):
    """The :class:`PreRunLimit` of ``time.time_step`` against ``bound`` (s), the stability bound of ``what``."""
    return PreRunLimit("time.time_step", float(case.time.time_step), float(bound), "s", "stability", what)


def _output_steps(output_times, time_step):
    """Whole step numbers of the output times; snapshot times are steps * time_step exactly."""
    return np.rint(np.asarray(output_times) / time_step).astype(np.int64)


def _fixed_step_states(iterate, case, progress):
    """(time, state, step) at the case's output steps of a fixed-step loop ``iterate(time_step, steps, progress)``
    that yields (step, state); time = step * time_step (s)."""
    steps = _output_steps(case.time.output_times, case.time.time_step)
    return ((step * case.time.time_step, state, step) for step, state in iterate(case.time.time_step, steps, progress))


def _particles(domain):
    positions, volumes = lattice(domain.lower, domain.upper, domain.spacing, domain.jitter, domain.seed)
    smoothing_length = domain.smoothing_ratio * domain.spacing
    order = cell_sort_order(positions, 2.0 * smoothing_length)
    positions, volumes = apply_order(order, positions, volumes)
    return positions, volumes, smoothing_length


def initial_concentration(positions, advection):
    """C0 of the advection case at ``positions`` (m): Gaussian or top hat (-)."""
    offset = positions - np.asarray(advection.centre)[None, :]
    if advection.profile == "gaussian":
        return advection.amplitude * np.exp(-0.5 * np.sum(offset**2, axis=1) / advection.width**2)
    return np.where(np.all(np.abs(offset) <= advection.width, axis=1), advection.amplitude, 0.0)


def _setup_advection(case):
    """Eq. 90 on a fixed lattice; the particles within 2 h of an inflow face keep C0 (the inflow condition).

    The time step is bound by the Courant condition |v| dt / h <= C of the scheme
    (:data:`sph.core.integrate.ADVECTION_COURANT_LIMITS`, derived in :mod:`sph.core.integrate`).
    """
    positions, volumes, smoothing_length = _particles(case.domain)
    concentration = initial_concentration(positions, case.advection)
    velocity = np.asarray(case.advection.velocity, dtype=np.float64)
    scheme = case.advection.scheme
    courant = ADVECTION_COURANT_LIMITS[scheme]
    speed = float(np.linalg.norm(velocity))
    limits = []
    if speed > 0.0:
        limits.append(time_step_limit(case, courant * smoothing_length / speed,
                                      f"the advection Courant condition |v| dt / h <= {courant:g} of the {scheme} "
                                      f"scheme (Eq. 90 with the leap-frog of sph.core.integrate)"))

    def snapshots(progress, summary):
        steps = _output_steps(case.time.output_times, case.time.time_step)
        states = iterate_advection(
            positions,
            volumes,
            smoothing_length,
            velocity,
            concentration,
            case.time.time_step,
            steps,
            case.advection.regularisation_interval,
            fixed=inflow_particles(positions, velocity, case.domain.lower, case.domain.upper, 2.0 * smoothing_length),
            skin=case.domain.skin_ratio * smoothing_length,
            progress=progress,
            scheme=scheme,
        )
        for step, values in states:
            yield step * case.time.time_step, positions, {"concentration": values, "volume": volumes}
            summary["steps"] = int(step)

    return PreparedRun(limits, snapshots)


def _initial_head(settings, vertical):
    """h0(points) (m): hydrostatic below and above the water table, or the given profile."""
    if settings.initial_profile is not None:
        elevation = np.asarray(settings.initial_profile.elevation)
        head = np.asarray(settings.initial_profile.head)
        return lambda points: np.interp(points[:, vertical], elevation, head)
    return lambda points: settings.initial_water_table - points[:, vertical]


def _seepage_column(case):
    """The rigid soil box of the case's [seepage] section, with its ghosts (sph.solvers.seepage.SeepageColumn)."""
    settings = case.seepage
    model = HydraulicModel(
        settings.retention,
        settings.conductivity,
        settings.residual_saturation,
        settings.saturated_saturation,
        settings.shape_a,
        settings.saturated_conductivity,
        settings.shape_n,
        settings.mualem_exponent,
    )
    conditions = {face: FaceCondition(b.type, b.value) for face, b in settings.boundaries.items()}
    vertical = case.domain.dimension - 1
    column = SeepageColumn(
        case.domain.lower,
        case.domain.upper,
        case.domain.spacing,
        case.smoothing_length,
        model,
        settings.porosity,
        settings.fluid_bulk_modulus,
        conditions,
        _initial_head(settings, vertical),
        skin=case.neighbour_skin,
        fluid_density=settings.fluid_density,
        gravity=settings.gravity,
    )
    return column, model


def _setup_seepage(case):
    """Eq. 80 on rigid soil with ghost boundaries (sph.solvers.seepage); writes the water balance into ``summary``.

    The explicit head is bound by Eq. 84 at the initial state (the loop checks it again as the soil wets); the
    implicit one by nothing."""
    column, model = _seepage_column(case)
    vertical = case.domain.dimension - 1
    positions = column.positions[column.interior]
    volumes = column.volumes[column.interior]
    axes = AXIS_NAMES[case.domain.dimension]
    implicit = case.time.integration == "implicit"
    limits = [] if implicit else [time_step_limit(case, column.stable_time_step(),
                                                  "Eq. 84 (the pressure-head equation at the initial state)")]

    def snapshots(progress, summary):
        if implicit:
            max_step = case.time.max_time_step or 100.0 * case.time.time_step
            integrator = ImplicitHead(column, max_step, tolerance=case.time.picard_tolerance,
                                      linear_solver=case.time.linear_solver)
            states = ((elapsed, head, steps) for elapsed, head, steps in
                      integrator.iterate(case.time.output_times, case.time.time_step, progress))
            summary["integration"] = "implicit"
            summary["linear_solver"] = integrator.linear_solver  # "auto" resolved
        else:
            states = _fixed_step_states(column.iterate, case, progress)
        try:
            for elapsed, head, step in states:
                velocity = column.darcy_velocity(column.head)
                fields = {
                    "head": head,
                    "total_head": head + positions[:, vertical],
                    "saturation": model.saturation(head),
                    "conductivity": column.conductivity[column.interior],
                    "volume": volumes,
                }
                fields.update({f"darcy_velocity_{axis}": velocity[:, k] for k, axis in enumerate(axes)})
                yield elapsed, positions, fields
                stored = column.stored_water(column.head) - column.initial_water
                exchanged = dict(zip(column.lattice.face_names, column.face_volume.tolist()))
                prescribed = column.prescribed_inflow(elapsed)
                if implicit:
                    summary["direct_fallbacks"] = integrator.direct_fallbacks
                summary.update(
                    {
                        "steps": int(step),
                        "water_prescribed_inflow": prescribed,
                        "water_stored_change": stored,
                        "water_net_boundary_exchange": float(column.face_volume.sum()),
                        **{f"water_exchange_{face}": value for face, value in exchanged.items()},
                        "water_balance_error": column.water_balance_error(elapsed),
                    }
                )
        except NonFiniteError:
            raise
        except (StabilityError, FloatingPointError) as error:
            raise NonFiniteError(str(error), -1, -1) from error

    return PreparedRun(limits, snapshots)


def erosion_settings(case):
    """:class:`sph.solvers.erosion_settings.ErosionSettings` from a validated case's [erosion] and
    [seepage] sections."""
    section = case.erosion
    return ErosionSettings(
        erosion_law=section.erosion_law,
        erosion_coefficient=section.erosion_coefficient,
        ultimate_fines=section.ultimate_fines,
        ultimate_parameters=tuple(section.ultimate_parameters()),
        critical_gradient=section.critical_gradient,
        saturation_threshold=section.saturation_threshold,
        deposition_law=section.deposition_law,
        deposition_coefficient=section.deposition_coefficient,
        permeability=section.permeability,
        permeability_exponent=section.permeability_exponent,
        clogging_coefficient=section.clogging_coefficient,
        residual_permeability=section.residual_permeability,
        solid_density=section.solid_density,
        water_density=case.seepage.fluid_density,
        mixture_balance=section.mixture_balance,
        scheme=section.scheme,
        regularisation_interval=section.regularisation_interval,
        inflow_concentration=dict(section.inflow_concentration),
        flow=section.flow,
    )


#: Fields written by the erosion runner besides the Darcy velocity components.
EROSION_FIELDS = ("head", "total_head", "pressure", "saturation", "porosity", "fines_content", "concentration",
                  "deposited_mass", "conductivity", "saturated_conductivity", "erosion_rate", "deposition_rate",
                  "net_exchange", "hydraulic_gradient", "volume")


def _setup_erosion(case):
    """Seepage with erosion, deposition and fines transport (sph.solvers.seepage_erosion); audits in ``summary``.

    The explicit run is bound by Eq. 84 and the fines' advection Courant condition at the initial state (the
    loop checks both again); the implicit one limits its own steps to the advection bound."""
    column, _ = _seepage_column(case)
    settings = erosion_settings(case)
    soil = SeepageErosion(column, settings, case.erosion.initial_fines, case.erosion.initial_concentration)
    vertical = case.domain.dimension - 1
    positions = column.positions[column.interior]
    volumes = column.volumes[column.interior]
    axes = AXIS_NAMES[case.domain.dimension]
    implicit = case.time.integration == "implicit"
    limits = [] if implicit else [time_step_limit(
        case, soil.stable_time_step(), f"Eq. 84 and the fines' advection Courant condition |q / (S_r phi)| dt / h "
                                       f"<= {ADVECTION_COURANT:g} at the initial state")]

    def snapshots(progress, summary):
        if implicit:
            max_step = case.time.max_time_step or 100.0 * case.time.time_step
            states = soil.iterate_implicit(case.time.output_times, case.time.time_step, max_step,
                                           case.time.picard_tolerance, progress, case.time.linear_solver)
            summary["integration"] = "implicit"
        else:
            states = _fixed_step_states(soil.iterate, case, progress)
        try:
            for elapsed, state, step in states:
                flux = state.pop("darcy_flux")
                fields = {name: state[name] for name in EROSION_FIELDS if name in state}
                fields["total_head"] = state["head"] + positions[:, vertical]
                fields["volume"] = volumes
                fields.update({f"darcy_velocity_{axis}": flux[:, k] for k, axis in enumerate(axes)})
                yield elapsed, positions, {name: fields[name] for name in field_names(case)}
                if implicit:
                    summary["linear_solver"] = soil.implicit_head.linear_solver  # "auto" resolved
                    summary["direct_fallbacks"] = soil.implicit_head.direct_fallbacks
                fines = dict(zip(column.lattice.face_names, (settings.solid_density * soil.face_fines).tolist()))
                summary.update(
                    {
                        "steps": int(step),
                        "solid_mass": soil.solid_mass(),
                        "solid_mass_initial": soil.initial_solids,
                        "solid_audit_drift": soil.solid_audit(),
                        **{f"fines_mass_in_{face}": value for face, value in fines.items()},
                        "eroded_volume": soil.eroded_volume(),
                        "water_stored_change": soil.stored_water() - soil.initial_water,
                        "water_net_boundary_exchange": float(column.face_volume.sum()),
                        "water_balance_error": soil.water_balance_error(),
                    }
                )
        except NonFiniteError:
            raise
        except (StabilityError, FloatingPointError) as error:
            raise NonFiniteError(str(error), -1, -1) from error

    return PreparedRun(limits, snapshots)


def soil_model(section):
    """:class:`sph.models.drucker_prager.DruckerPrager` from a validated [soil] section."""
    return DruckerPrager(
        young_modulus=section.young_modulus, poisson_ratio=section.poisson_ratio,
        peak_friction_angle=section.peak_friction_angle, residual_friction_angle=section.residual_friction_angle,
        peak_cohesion=section.peak_cohesion, residual_cohesion=section.residual_cohesion,
        suction_friction_angle=section.suction_friction_angle, suction_cohesion=section.suction_cohesion,
        suction_cohesion_rate=section.suction_cohesion_rate, softening_rate=section.softening_rate,
        dilatancy_decay=section.dilatancy_decay, initial_dilatancy_angle=section.initial_dilatancy_angle,
        initial_fines=section.initial_fines, ultimate_fines=section.ultimate_fines,
        atmospheric_pressure=section.atmospheric_pressure, friction_cap=section.friction_cap,
    )


SHEAR_FIELDS = ("stress_xx", "stress_yy", "stress_zz", "stress_xy", "plastic_strain", "driven", "velocity_x",
                "velocity_y", "volume")


def _setup_simple_shear(case):
    """The simple-shear test of Sec. 4.1 (sph.solvers.simple_shear); the free element's mean stresses go into
    ``summary``.

    Bound by Eq. 83 (P-wave speed) and by the quasi-static driven speed: the ring's shear_rate times half the
    box at most DRIVEN_SPEED_FRACTION of the P-wave speed."""
    soil, shear = case.soil, case.shear
    model = soil_model(soil)
    test = SimpleShear(model, case.domain.lower, case.domain.upper, shear.ring_width, case.domain.spacing,
                       case.domain.smoothing_ratio, soil.density, shear.shear_rate, shear.suction,
                       soil.initial_fines * (1.0 - shear.erosion_degree), shear.initial_stress,
                       skin_ratio=max(case.domain.skin_ratio, 0.05), artificial_viscosity=shear.artificial_viscosity)
    limits = [
        time_step_limit(case, test.stable_time_step * (1.0 + 1e-12),
                        f"Eq. 83 with the P-wave speed {test.sound_speed:.6g} m/s"),
        PreRunLimit("shear.shear_rate", test.shear_rate, test.shear_rate_bound, "1/s", "quasi-static",
                    f"a driven ring speed (shear_rate times half the box, {test.driven_speed:.6g} m/s) of at most "
                    f"{DRIVEN_SPEED_FRACTION:g} of the P-wave speed {test.sound_speed:.6g} m/s"),
    ]

    def snapshots(progress, summary):
        steps = _output_steps(case.time.output_times, case.time.time_step)
        strains, shear_stress = [], []
        try:
            for step, fields in test.iterate(case.time.time_step, steps, progress):
                fields["volume"] = test.volumes
                average, plastic = test.free_average()
                strains.append(step * case.time.time_step * shear.shear_rate)
                shear_stress.append(float(average[0, 1]))
                summary.update({"steps": int(step), "shear_strain": strains[-1],
                                "free_shear_stress": shear_stress[-1], "free_plastic_strain": plastic,
                                "peak_free_shear_stress": max(shear_stress)})
                yield step * case.time.time_step, test.positions + test.centre, fields
        except NonFiniteError:
            raise
        except (ValueError, FloatingPointError) as error:
            raise NonFiniteError(str(error), -1, -1) from error

    return PreparedRun(limits, snapshots)


#: Points per metre of the vertical integration of the weight in :func:`equilibrium_stress` (at least 1001).
EQUILIBRIUM_POINTS_PER_METRE = 20000


def equilibrium_stress(case, model):
    """The initial effective stress of ``initial_state = "equilibrium"``: a function of the soil particles'
    positions (n, dim) -> (n, 3, 3) (Pa, tension positive).

    For a laterally uniform column with its traction face on top: the vertical total stress
    sigma_zz(z) = -q - g int_z^top rho_t(z') dz' (q the load at t = 0, zero where it is ramped;
    rho_t = (1 - phi) rho_s + phi S_r(h0) rho_f, the weight only with ``self_weight``), the effective stress
    sigma'_zz = sigma_zz + S_r(h0) gamma_f h0 (Eq. 11) and sigma'_xx = sigma'_yy = nu / (1 - nu) sigma'_zz (K0,
    no lateral strain). The weight is integrated by the
    trapezoidal rule on EQUILIBRIUM_POINTS_PER_METRE points per metre from the initial head h0(z).
    """
    settings, coupled = case.seepage, case.consolidation
    dimension = case.domain.dimension
    vertical = dimension - 1
    top = case.domain.upper[vertical]
    bottom = case.domain.lower[vertical]
    head = _initial_head(settings, vertical)
    unit_weight = settings.fluid_density * settings.gravity
    lateral = coupled.poisson_ratio / (1.0 - coupled.poisson_ratio)

    def stress(points):
        count = max(1001, int(EQUILIBRIUM_POINTS_PER_METRE * (top - bottom)) + 1)
        levels = np.linspace(bottom, top, count)
        probe = np.zeros((count, dimension))
        probe[:, vertical] = levels
        saturation = model.saturation(head(probe))
        density = ((1.0 - settings.porosity) * coupled.solid_density
                   + settings.porosity * saturation * settings.fluid_density)
        weight = np.zeros(count)
        if coupled.self_weight:
            # int_z^top rho_t dz', accumulated downwards from the top
            pieces = 0.5 * (density[1:] + density[:-1]) * np.diff(levels)
            weight[:-1] = np.cumsum(pieces[::-1])[::-1]
        z = points[:, vertical]
        # the load at t = 0: none yet where it is ramped up from zero
        load = coupled.load if coupled.ramp_duration <= 0.0 else 0.0
        total = -load - settings.gravity * np.interp(z, levels, weight)
        pressure = unit_weight * head(points)
        vertical_stress = total + model.saturation(head(points)) * pressure
        values = np.zeros((points.shape[0], 3, 3))
        for axis in range(3):
            values[:, axis, axis] = lateral * vertical_stress
        values[:, vertical, vertical] = vertical_stress
        return values

    return stress


def _ground_surface(case):
    """The (x, z) points of ``[domain] ground_surface``, or None."""
    surface = case.domain.ground_surface
    return None if surface is None else np.column_stack([surface.x, surface.z])


def coupled_column(case):
    """The :class:`sph.solvers.coupled.CoupledColumn` of a validated consolidation case, at its initial state."""
    settings, coupled = case.seepage, case.consolidation
    model = HydraulicModel(settings.retention, settings.conductivity, settings.residual_saturation,
                           settings.saturated_saturation, settings.shape_a, settings.saturated_conductivity,
                           settings.shape_n, settings.mualem_exponent)
    skeleton = Skeleton(coupled.young_modulus, coupled.poisson_ratio, coupled.solid_density, coupled.momentum,
                        coupled.load, coupled.ramp_duration, coupled.damping, coupled.artificial_viscosity,
                        coupled.artificial_viscosity_beta, coupled.artificial_stress,
                        coupled.artificial_stress_exponent, coupled.self_weight, coupled.inertial_seepage,
                        coupled.damping_form, coupled.damping_duration,
                        None if case.soil is None else soil_model(case.soil), coupled.stress_divergence)
    undrained = {face: FaceCondition(b.type, b.value) for face, b in settings.boundaries.items()}
    drained = {face: FaceCondition(b.type, b.value) for face, b in coupled.drained_boundaries.items()}
    vertical = case.domain.dimension - 1
    initial_stress = (equilibrium_stress(case, model) if coupled.initial_state == "equilibrium"
                      else coupled.initial_stress)
    erosion = {}
    if case.erosion is not None:
        erosion = {"erosion": erosion_settings(case), "initial_fines": case.erosion.initial_fines,
                   "initial_concentration": case.erosion.initial_concentration}
    column = CoupledColumn(case.domain.lower, case.domain.upper, case.domain.spacing, case.smoothing_length,
                           skeleton, model, settings.porosity, settings.fluid_bulk_modulus, dict(coupled.boundaries),
                           undrained, drained, coupled.undrained_duration, _initial_head(settings, vertical),
                           initial_stress, skin=case.neighbour_skin, fluid_density=settings.fluid_density,
                           gravity=settings.gravity,
                           stress_regularisation_interval=coupled.stress_regularisation_interval,
                           ground_surface=_ground_surface(case), **erosion)
    return column


def _setup_consolidation(case):
    """The skeleton (elastic, or Drucker-Prager with a [soil] section) coupled to the head (sph.solvers.coupled):
    stage 1 with seepage.boundaries, then drained_boundaries.

    ``summary`` gets the surface displacement (m, positive upward, extrapolated to the traction face) at every
    snapshot, the stage-switch time, the undrained wave speed and the stable step. Bound by Eqs. 83-85 at the
    initial state (explicit head), or Eq. 83 at the drained wave speed (implicit head); the loop checks again.
    """
    coupled = case.consolidation
    column = coupled_column(case)
    implicit = case.time.integration == "implicit"
    stable_step = column.stable_time_step(implicit)
    limits = [time_step_limit(case, stable_step, "Eq. 83 at the drained wave speed (the implicit head)" if implicit
                              else "Eqs. 83-85 (the undrained P-wave speed and the pressure-head equation) at the "
                                   "initial state")]

    def snapshots(progress, summary):
        traction = [face for face, kind in coupled.boundaries.items() if kind == "traction"]
        steps = _output_steps(case.time.output_times, case.time.time_step)
        surface = []
        summary.update({"stage_time_s": coupled.undrained_duration, "wave_speed_m_per_s": column.wave_speed(),
                        "stable_time_step_s": stable_step, "particles": int(column.interior.size),
                        "integration": case.time.integration})
        try:
            for step, fields in column.iterate(case.time.time_step, steps, progress, implicit_head=implicit):
                if implicit:
                    summary["factorisations"] = column._implicit.factorisations
                if traction:
                    surface.append(column.surface_displacement(traction[0]))
                    summary["surface_displacement"] = list(surface)
                summary["steps"] = int(step)
                yield step * case.time.time_step, column.positions[column.interior], fields
        except NonFiniteError:
            raise
        except (StabilityError, FloatingPointError, ValueError) as error:
            raise NonFiniteError(str(error), -1, -1) from error

    return PreparedRun(limits, snapshots)


def _consolidation_fields(dimension):
    axes = AXIS_NAMES[dimension]
    names = ["pore_pressure", "head", "porosity", "volume"]
    for axis in axes:
        names += [f"displacement_{axis}", f"velocity_{axis}", f"effective_stress_{axis}{axis}",
                  f"total_stress_{axis}{axis}"]
    if dimension > 1:
        names.append("effective_stress_xz")
    return tuple(names)


#: Fields of the coupled solver's erosion (sph.solvers.coupled.CoupledColumn.erosion_snapshot) besides the Darcy flux.
COUPLED_EROSION_FIELDS = ("fines_content", "concentration", "deposited_mass", "saturated_conductivity",
                          "erosion_rate", "deposition_rate", "hydraulic_gradient")

#: Axis names by dimension; the last axis is vertical.
AXIS_NAMES = {1: ("z",), 2: ("x", "z"), 3: ("x", "y", "z")}

#: physics name -> setup(case) returning its :class:`PreparedRun`.
SETUPS = {"advection": _setup_advection, "seepage": _setup_seepage, "erosion": _setup_erosion,
          "simple_shear": _setup_simple_shear, "consolidation": _setup_consolidation}


def prepare(case):
    """Build the solver of ``case`` and check its time step (and the other bounds of :class:`PreRunLimit`) before
    anything runs or is written: a :class:`PreparedRun`, or :class:`~sph.io.units.CaseError` naming the key,
    its value, the bound and the equation."""
    prepared = SETUPS[case.case.physics](case)
    for limit in prepared.limits:
        if not limit.value <= limit.bound:
            raise CaseError(f"{case.case.name}: {limit.key} = {limit.value:.6g} {limit.unit}: above the {limit.kind} "
                            f"bound {limit.bound:.6g} {limit.unit} of {limit.what}")
    return prepared


def field_names(case):
    """The fields the runner of ``case`` writes at every snapshot."""
    if case.case.physics == "advection":
        return ("concentration", "volume")
    if case.case.physics == "simple_shear":
        return SHEAR_FIELDS
    if case.case.physics == "consolidation":
        names = _consolidation_fields(case.domain.dimension)
        if case.soil is not None:
            names += ("plastic_strain",)
        if case.erosion is not None:
            names += COUPLED_EROSION_FIELDS + tuple(f"darcy_flux_{a}" for a in AXIS_NAMES[case.domain.dimension])
        return names
    axes = AXIS_NAMES[case.domain.dimension]
    velocity = tuple(f"darcy_velocity_{a}" for a in axes)
    if case.case.physics == "erosion":
        return EROSION_FIELDS + velocity
    return ("head", "total_head", "saturation", "conductivity", "volume") + velocity


def run(case, out=None, overwrite=False, progress=False):
    """Run ``case`` (a :class:`~sph.io.case.Case` from :func:`sph.load_case`, or a path or dict it accepts) and
    return a :class:`~sph.io.results.Result`; the result's attributes carry ``output_time_note`` when output
    times were moved to whole steps (:meth:`~sph.io.case.Case.output_time_note`).

    ``out``: directory for ``result.h5`` and ``vtk/`` (nothing written when None); its ``status`` ends
    "completed", "failed: <why>", or "interrupted: <why>" for KeyboardInterrupt and SystemExit.
    ``overwrite``: replace a result in ``out``; the old one stays until the first snapshot is written.
    ``progress``: show a progress bar on stderr.

    A case whose time step (or driven speed) is above its bound raises :class:`~sph.io.units.CaseError` before
    anything is written (:func:`prepare`); a run that leaves the physical bounds of its fields stops with
    :class:`SimulationError` and keeps its last good snapshot.
    """
    case = load_case(case)  # a Case is returned as it is; a path or a dict is loaded and checked
    # pre-run step: the solver built and its time step checked against its bounds (CaseError), before any file
    prepared = prepare(case)
    bar = None

    def report(step, last_step):
        if bar is not None:
            bar.total = last_step
            bar.n = step
            bar.refresh()

    times, positions, fields, summary = [], [], {}, {}
    started = time.perf_counter()
    writer = None
    # --- the result writer: created here only, after the case was checked; it refuses a directory that holds
    # anything but a result, and with overwrite keeps the old result until the first snapshot ---
    if out is not None:
        writer = ResultWriter(out, case, field_names(case), case.domain.dimension, overwrite=overwrite)
    # --- end of the writer's creation ---
    if progress:  # after the checks, so that a refused case prints no empty bar
        from tqdm import tqdm

        bar = tqdm(desc=case.case.name, unit="step", leave=False)
    note = case.output_time_note()
    if note is not None:
        summary["output_time_note"] = note
    try:
        for snapshot_time, snapshot_positions, snapshot_fields in prepared.snapshots(report, summary):
            times.append(snapshot_time)
            positions.append(snapshot_positions.copy())
            for name, values in snapshot_fields.items():
                fields.setdefault(name, []).append(np.array(values, copy=True))
            if writer is not None:
                writer.write_snapshot(snapshot_time, snapshot_positions, snapshot_fields)
        wall_time = time.perf_counter() - started
        # built before the writer finishes: running out of memory here fails the run, in the file too
        result = Result(
            np.asarray(times),
            np.asarray(positions),
            {name: np.asarray(values) for name, values in fields.items()},
            case.to_dict(),
            "completed",
            {"wall_time_s": wall_time, **summary},
        )
    except NonFiniteError as error:
        message = f"{case.case.name}: {error}; the last good snapshot is at t = {times[-1] if times else 0.0:g} s"
        if writer is not None:
            writer.finish(status=f"failed: {message}")
        raise SimulationError(message) from error
    except BaseException as error:
        if writer is not None:
            from sph.io.results import exception_status

            # "interrupted: ..." for KeyboardInterrupt (and SIGTERM under `sph run`) and SystemExit
            writer.finish(status=exception_status(error))
        raise
    finally:
        if bar is not None:
            bar.close()
    if writer is not None:
        writer.finish(status="completed", wall_time_s=wall_time, **summary)
    return result

"""Time steps against their stability bounds before a run, fields against their physical bounds at every step.

For each physics: a time step (or driven speed) above its bound is refused by ``sph.run`` with a CaseError
naming the key, its value, the bound and the equation, before anything is written; and a run made to blow up
anyway (the solver called directly, the check of its step bypassed) stops at the first step whose state is
outside its bounds, naming the field, while every snapshot it yielded before is inside them. Running the same
solver with the bound lifted shows that the check only reads: the states agree bit for bit up to that step,
and the reported value is the first outside.
"""

import copy

import numpy as np
import pytest

import sph
import sph.solvers.coupled
import sph.solvers.seepage
import sph.solvers.seepage_erosion
from sph.core.boundaries import FaceCondition
from sph.core.integrate import (
    ADVECTION_COURANT_LIMITS,
    NO_BOUND,
    OutOfBoundsError,
    advance_half_step,
    predict_whole_step,
)
from sph.core.neighbours import build_neighbour_list
from sph.core.operators import renormalisation_matrices
from sph.core.particles import lattice
from sph.models.hydraulics import HydraulicModel
from sph.simulation import SimulationError, _particles, erosion_settings, initial_concentration, prepare
from sph.solvers.coupled import CoupledColumn, Skeleton
from sph.solvers.coupled_step import P_SPEED_LIMIT
from sph.solvers.seepage import SeepageColumn
from sph.solvers.seepage_erosion import SeepageErosion
from sph.solvers.simple_shear import SimpleShear
from sph.solvers.transport import SCHEMES, concentration_bounds, inflow_particles, iterate_advection, transport_rates


def _case_data(name, **time):
    data = copy.deepcopy(sph.load_case(sph.case_path(name)).to_dict())
    data["time"].update(progress=False, **time)
    return data


def _refused_before_any_file(data, tmp_path, *fragments):
    """sph.run refuses the case with a CaseError whose message has every fragment; ``out`` is not created."""
    out = tmp_path / "run"
    with pytest.raises(sph.CaseError) as error:
        sph.run(sph.load_case(data), out=out)
    assert not out.exists()
    for fragment in fragments:
        assert fragment in str(error.value)
    return str(error.value)


def _run_until_it_stops(states, copy_state):
    """The (step, state copy) pairs a generator yields before it raises OutOfBoundsError, and the error."""
    yielded = []
    with pytest.raises(OutOfBoundsError) as error:
        for step, state in states:
            yielded.append((step, copy_state(state)))
    return yielded, error.value


def _no_step_check(time_step, bound, step, what="Eq. 84"):
    """Stands in for sph.core.integrate.check_stable_step: the bypass of the step check."""


# --------------------------------------------------------------------------------------------------------------
# advection
# --------------------------------------------------------------------------------------------------------------
def _leap_frog_growth(z):
    """Largest |g| of g^2 - (1 + 3z/2) g + z/2 = 0: the predictor leap-frog (AB2 for the whole steps)."""
    b, c = -(1.0 + 1.5 * z), 0.5 * z
    root = np.sqrt(b * b - 4.0 * c + 0j)
    return np.maximum(np.abs(0.5 * (-b + root)), np.abs(0.5 * (-b - root)))


def _symbol(scheme, dimension, direction, samples):
    """mu(k) = h sum_j a_j exp(i k . (x_j - x_c)): the von Neumann symbol of the transport operator at the centre
    of a uniform lattice (dx = 1, h = 1.3, |v| = 1), so that lambda = mu |v| / h."""
    side = 15.0
    positions, volumes = lattice([0.0] * dimension, [side] * dimension, 1.0)
    smoothing_length = 1.3
    neighbours = build_neighbour_list(positions, smoothing_length, 0.1 * smoothing_length)
    renormalisation = renormalisation_matrices(positions, volumes, neighbours, smoothing_length)
    count = len(positions)
    unit = np.asarray(direction, dtype=np.float64) / np.linalg.norm(direction)
    velocity = np.ascontiguousarray(np.tile(unit, (count, 1)))
    centre = int(np.argmin(np.linalg.norm(positions - 0.5 * side, axis=1)))
    weights = np.zeros(count)
    rate = np.empty(count)
    for k in [centre, *neighbours.indices[centre, :neighbours.counts[centre]]]:
        field = np.zeros(count)
        field[k] = 1.0
        transport_rates(SCHEMES[scheme], field, velocity, np.zeros(count, dtype=np.bool_), positions, volumes,
                        neighbours.indices, neighbours.counts, smoothing_length, renormalisation, rate)
        weights[k] = rate[centre]
    axis = np.linspace(-np.pi, np.pi, samples)
    waves = np.array(np.meshgrid(*[axis] * dimension, indexing="ij")).reshape(dimension, -1).T
    return smoothing_length * np.exp(1j * waves @ (positions - positions[centre]).T) @ weights


def test_the_predictor_leap_frog_is_adams_bashforth_for_the_whole_steps():
    # chi_{n+1} = chi_n + dt (3/2 f_n - 1/2 f_{n-1}) for the whole-step values of sph.core.integrate, the basis
    # of the Courant limits of the advection schemes
    rate_constant, time_step = -0.7, 0.3
    half = np.array([1.0 + 0.5 * time_step * rate_constant])
    rate = np.array([rate_constant])  # the rate at chi_0 = 1
    whole = np.empty(1)
    values = [1.0]
    for _ in range(20):
        predict_whole_step(half, rate, time_step, whole)
        rate[0] = rate_constant * whole[0]
        advance_half_step(half, rate, time_step)
        values.append(whole[0])
    z = rate_constant * time_step
    for n in range(2, len(values)):
        expected = values[n - 1] + 1.5 * z * values[n - 1] - 0.5 * z * values[n - 2]
        assert values[n] == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("dimension, direction", [(1, [1.0]), (2, [1.0, 0.0]), (2, [1.0, 1.0])])
def test_advection_courant_limits_keep_each_scheme_bounded(dimension, direction):
    samples = 181 if dimension == 1 else 61
    upwind = _symbol("upwind", dimension, direction, samples)
    # a dissipative spectrum: |g| <= 1 at the limit (strictly stable)
    assert _leap_frog_growth(upwind * ADVECTION_COURANT_LIMITS["upwind"]).max() <= 1.0 + 1e-12
    central = _symbol("central", dimension, direction, samples)
    assert np.abs(central.real).max() < 1e-12 * np.abs(central).max()  # skew: an imaginary spectrum
    courant = ADVECTION_COURANT_LIMITS["central"]
    # no step is strictly stable on the imaginary axis: the shortest waves grow by at most 1.1 % per smoothing
    # length travelled at the limit, against 6 % or more at C = 0.5
    assert _leap_frog_growth(central * courant).max() ** (1.0 / courant) < 1.011
    assert _leap_frog_growth(central * 0.5).max() ** 2.0 > 1.06
    assert ADVECTION_COURANT_LIMITS["limited"] == min(ADVECTION_COURANT_LIMITS["central"],
                                                      ADVECTION_COURANT_LIMITS["upwind"])


def test_advection_above_its_courant_bound_is_refused_before_any_file(tmp_path):
    data = _case_data("advection_gaussian", time_step=5.0, end_time=50.0, output_times=[0.0, 50.0])
    _refused_before_any_file(data, tmp_path, "time.time_step = 5 s: above the stability bound 0.458824 s",
                             "the advection Courant condition |v| dt / h <= 0.3 of the central scheme")
    data["advection"]["scheme"] = "upwind"
    _refused_before_any_file(data, tmp_path, "bound 0.688235 s", "|v| dt / h <= 0.45 of the upwind scheme")


@pytest.mark.parametrize("name", ["advection_gaussian", "advection_top_hat"])
def test_shipped_advection_cases_pass_the_check_and_stay_within_bounds(name):
    case = sph.load_case(sph.case_path(name))
    assert prepare(case).limits[0].value < 0.01 * prepare(case).limits[0].bound
    result = sph.run(sph.load_case(_case_data(name, end_time=2.0, output_times=[0.0, 1.0, 2.0])))
    low, high = concentration_bounds(result.field("concentration", 0))
    for k in range(len(result)):
        values = result.field("concentration", k)
        assert low <= values.min() and values.max() <= high


def _advection(name):
    case = sph.load_case(sph.case_path(name))
    positions, volumes, smoothing_length = _particles(case.domain)
    velocity = np.asarray(case.advection.velocity)
    fixed = inflow_particles(positions, velocity, case.domain.lower, case.domain.upper, 2.0 * smoothing_length)
    return positions, volumes, smoothing_length, velocity, initial_concentration(positions, case.advection), fixed


def test_unstable_advection_stops_at_the_first_step_out_of_bounds():
    positions, volumes, smoothing_length, velocity, initial, fixed = _advection("advection_gaussian")
    time_step = 5.0  # C = 3.3, eleven times the bound: the solver called directly, without the pre-run check
    steps = np.arange(60)
    yielded, error = _run_until_it_stops(
        iterate_advection(positions, volumes, smoothing_length, velocity, initial, time_step, steps, fixed=fixed),
        np.copy)
    low, high = concentration_bounds(initial)
    assert error.field == "concentration" and error.bounds == (low, high)
    assert error.step == yielded[-1][0] + 1 > 1
    assert not low <= error.value <= high
    assert f"at particle {error.particle} left its bounds" in str(error) and f"at step {error.step} " in str(error)
    assert all(low <= values.min() and values.max() <= high for _, values in yielded)
    # the bound lifted (NaN and inf still stop it): the same states, and the reported one is the first outside
    free = [values.copy() for _, values in iterate_advection(
        positions, volumes, smoothing_length, velocity, initial, time_step, np.arange(error.step + 1), fixed=fixed,
        bounds=(-NO_BOUND, NO_BOUND))]
    for (_, values), unchecked in zip(yielded, free):
        assert np.array_equal(values, unchecked)
    outside = np.flatnonzero((free[-1] < low) | (free[-1] > high))
    assert outside[0] == error.particle and free[-1][error.particle] == error.value


# --------------------------------------------------------------------------------------------------------------
# seepage on rigid soil
# --------------------------------------------------------------------------------------------------------------
GARDNER = HydraulicModel("gardner", "gardner", 0.23, 1.0, 2.0, 1.0 / 86400.0)


def _draining_column():
    """A saturated base draining through a head face, impervious top: the maximum principle's bounds apply."""
    return SeepageColumn([0.0], [1.0], 0.02, 0.026, GARDNER, 0.4, 2e9, {"bottom": FaceCondition("head", 0.0)},
                         lambda p: 0.5 - p[:, 0])


def test_seepage_above_eq_84_is_refused_before_any_file(tmp_path):
    data = _case_data("seepage_infiltration_1d")
    bound = prepare(sph.load_case(data)).limits[0].bound
    data["time"]["time_step"] = 3.0 * bound
    _refused_before_any_file(data, tmp_path, f"time.time_step = {3.0 * bound:.6g} s: above the stability bound",
                             "of Eq. 84")


def test_total_head_bounds_follow_the_faces():
    column = _draining_column()
    assert column.total_head_bounds == pytest.approx((-0.5, 1.0))  # H in [0, 0.5] (initial and face), widened
    infiltration = SeepageColumn([0.0], [1.0], 0.02, 0.026, GARDNER, 0.4, 2e9,
                                 {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 1e-6)},
                                 lambda p: -p[:, 0])
    assert infiltration.total_head_bounds == (-NO_BOUND, NO_BOUND)  # a flux face: finiteness only
    healthy = [head.copy() for _, head in column.iterate(0.9 * column.stable_time_step(), [0, 2000])]
    total = healthy[-1] + column.positions[column.interior, 0]
    low, high = column.total_head_bounds
    assert low <= total.min() and total.max() <= high


def test_unstable_seepage_stops_at_the_first_step_out_of_bounds(monkeypatch):
    monkeypatch.setattr(sph.solvers.seepage, "check_stable_step", _no_step_check)
    column = _draining_column()
    time_step = 5.0 * column.stable_time_step()
    elevation = column.positions[column.interior, 0]
    yielded, error = _run_until_it_stops(column.iterate(time_step, np.arange(400)), np.copy)
    low, high = column.total_head_bounds
    assert error.field == "total_head" and error.bounds == (low, high)
    assert error.step == yielded[-1][0] + 1 > 1
    assert not low <= error.value <= high
    assert f"total_head = {error.value!r} at soil particle {error.particle} left its bounds" in str(error)
    assert "maximum principle" in str(error)
    assert all(low <= (head + elevation).min() and (head + elevation).max() <= high for _, head in yielded)
    free_column = _draining_column()
    free_column.total_head_bounds = (-NO_BOUND, NO_BOUND)
    free = [head.copy() for _, head in free_column.iterate(time_step, np.arange(error.step + 1))]
    for (_, head), unchecked in zip(yielded, free):
        assert np.array_equal(head, unchecked)
    total = free[-1] + elevation
    assert np.flatnonzero((total < low) | (total > high))[0] == error.particle
    assert total[error.particle] == error.value


# --------------------------------------------------------------------------------------------------------------
# erosion on rigid soil
# --------------------------------------------------------------------------------------------------------------
def _erosion_solver(case):
    column, _ = sph.simulation._seepage_column(case)
    return SeepageErosion(column, erosion_settings(case), case.erosion.initial_fines, case.erosion.initial_concentration)


def test_erosion_above_its_bound_is_refused_before_any_file(tmp_path):
    data = _case_data("erosion_column_1d")
    bound = prepare(sph.load_case(data)).limits[0].bound
    data["time"]["time_step"] = 2.0 * bound
    _refused_before_any_file(data, tmp_path, "time.time_step = ", "above the stability bound",
                             "Eq. 84 and the fines' advection Courant condition")


def _within_erosion_bounds(state, model):
    fractions_inside = all(np.all((state[name] >= 0.0) & (state[name] <= 1.0))
                           for name in ("porosity", "fines_content", "concentration"))
    saturation = state["saturation"]
    return (fractions_inside and np.all(np.isfinite(state["head"]))
            and np.all((saturation >= model.residual_saturation) & (saturation <= model.saturated_saturation)))


def test_unstable_erosion_stops_at_the_first_step_out_of_bounds(monkeypatch):
    monkeypatch.setattr(sph.solvers.seepage_erosion, "check_stable_step", _no_step_check)
    case = sph.load_case(sph.case_path("erosion_column_1d"))
    soil = _erosion_solver(case)
    time_step = 3.0 * soil.stable_time_step()
    yielded, error = _run_until_it_stops(soil.iterate(time_step, np.arange(2000)), dict)
    assert error.field in ("porosity", "fines_content", "concentration", "saturation", "head")
    assert error.step == yielded[-1][0] + 1 > 1
    low, high = error.bounds
    assert not low - 1e-12 <= error.value <= high + 1e-12
    assert f"{error.field} = {error.value!r} at soil particle {error.particle}" in str(error)
    assert all(_within_erosion_bounds(state, soil.column.model) for _, state in yielded)


def test_saturation_bounds_are_the_retention_range():
    case = sph.load_case(sph.case_path("erosion_column_1d"))
    soil = _erosion_solver(case)
    model = soil.column.model
    assert soil._saturation_bounds.tolist() == pytest.approx([model.residual_saturation, model.saturated_saturation])


# --------------------------------------------------------------------------------------------------------------
# consolidation (the coupled solver)
# --------------------------------------------------------------------------------------------------------------
def _coupled_column(viscosity=0.1, erosion=None):
    skeleton = Skeleton(2.0e7, 0.33, 2000.0, load=1.0e4, ramp_duration=0.01, damping=0.02, viscosity_alpha=viscosity,
                        self_weight=False)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
    return CoupledColumn([0.0], [1.0], 0.05, 0.065, skeleton, model, 0.36, 2.5e8, {"bottom": "fixed", "top": "traction"},
                         {}, {"top": FaceCondition("head", 0.0)}, 10.0, skin=0.0065, erosion=erosion,
                         initial_fines=0.0 if erosion is None else 0.2)


def _one_dimensional_consolidation(**time):
    data = _case_data("consolidation_k4_mixture", **time)
    data["domain"].update(dimension=1, lower=[0.0], upper=[1.0], spacing=0.05)
    data["consolidation"]["boundaries"] = {"bottom": "fixed", "top": "traction"}
    data["consolidation"]["undrained_duration"] = 0.5 * data["time"]["end_time"]
    data["seepage"]["fluid_bulk_modulus"] = 2.5e8
    return data


def test_consolidation_above_eqs_83_to_85_is_refused_before_any_file(tmp_path):
    data = _one_dimensional_consolidation(time_step=1.0e-4, end_time=0.01, output_times=[0.0, 0.01])
    _refused_before_any_file(data, tmp_path, "time.time_step = 0.0001 s: above the stability bound",
                             "Eqs. 83-85")


def test_speed_limit_is_above_every_wave_speed():
    column = _coupled_column()
    assert column.parameters[P_SPEED_LIMIT] == column.speed_limit() >= column.wave_speed() > 0.0


def _coupled_state(snapshot):
    return {name: values.copy() for name, values in snapshot.items()}


def test_unstable_consolidation_stops_at_the_first_step_out_of_bounds(monkeypatch):
    monkeypatch.setattr(sph.solvers.coupled, "check_stable_step", _no_step_check)
    column = _coupled_column()
    # at 16 times the bound the run stays slow (and wrong: p = 260 q), at 64 times the storage goes to zero first
    time_step = 128.0 * column.stable_time_step()
    limit = column.speed_limit()
    yielded, error = _run_until_it_stops(column.iterate(time_step, np.arange(3000)), _coupled_state)
    assert error.step == yielded[-1][0] + 1 > 1
    assert error.field == "speed" and error.bounds == (0.0, limit) and error.value > limit
    assert "times the saturated undrained P-wave speed" in str(error)
    for _, state in yielded:
        assert np.abs(state["velocity_z"]).max() <= limit and np.all(np.isfinite(state["pore_pressure"]))
        assert np.all((state["porosity"] > 0.0) & (state["porosity"] < 1.0))
    # the speed bound lifted: the same states up to the last yield; the step after breaks another bound (the
    # storage goes to zero with the head at -3e4 m)
    free_column = _coupled_column()
    free_column.parameters[P_SPEED_LIMIT] = NO_BOUND
    free = [_coupled_state(state) for _, state in free_column.iterate(time_step, np.arange(error.step))]
    for (_, state), unchecked in zip(yielded, free):
        assert all(np.array_equal(state[name], unchecked[name]) for name in state)


@pytest.mark.parametrize(("field", "value", "code"), [
    ("head", np.nan, "NOT_FINITE"), ("velocity", np.inf, "NOT_FINITE"), ("stress", -np.inf, "NOT_FINITE"),
    ("stress", 1e308, "IN_BOUNDS"), ("porosity", 1.0, "POROSITY_OUTSIDE"), ("porosity", 0.0, "POROSITY_OUTSIDE"),
    ("velocity", 1e6, "TOO_FAST"), ("saturation", 1.5, "SATURATION_OUTSIDE"),
    ("storage", 0.0, "STORAGE_NOT_POSITIVE"),
    ("conductivity", -1.0, "CONDUCTIVITY_NOT_POSITIVE"), ("concentration", 1.1, "CONCENTRATION_OUTSIDE"),
    ("concentration", -0.1, "CONCENTRATION_OUTSIDE"), ("coarse", -1.0, "FINES_OUTSIDE"),
])
def test_the_per_step_check_finds_each_bound_at_its_particle(field, value, code):
    # the branch-free pass over all particles (sph.solvers.coupled_step._all_in_bounds) and the per-particle
    # scan behind it: the code and the slot of the one particle spoilt, or none for a large finite stress
    import sph.solvers.coupled_step as step
    from sph.solvers.coupled_erosion import F_COARSE, F_CONCENTRATION
    from sph.solvers.erosion_settings import ErosionSettings

    column = _coupled_column(erosion=ErosionSettings(erosion_law="law1", erosion_coefficient=1.0,
                                                     ultimate_parameters=(0.05,), solid_density=2000.0,
                                                     inflow_concentration={"top": 0.0}))
    time_step = column.stable_time_step()
    slot = 5
    i = column.interior[slot]
    if field in ("concentration", "coarse"):
        column.erosion.fields[F_CONCENTRATION if field == "concentration" else F_COARSE, i] = value
    elif field in ("velocity", "stress"):
        getattr(column, field)[i].flat[0] = value
    else:
        getattr(column, field)[i] = value
    state, _, _, _, _, erosion = column.step_state(0, time_step)
    found, where = step.first_out_of_bounds(state, erosion, column.parameters)
    assert found == getattr(step, code)
    assert where == (-1 if code == "IN_BOUNDS" else slot)


def test_a_spoilt_state_stops_the_implicit_head_at_the_next_step():
    column = _coupled_column()
    states = column.iterate(0.5 * column.stable_time_step(implicit_head=True), [5, 10], check_every=5,
                            implicit_head=True)
    assert next(states)[0] == 5
    column.velocity[column.interior[7]] = np.inf
    with pytest.raises(OutOfBoundsError, match=r"velocity_z = (inf|nan) is not finite at soil particle \d+, step 6 "):
        next(states)


def test_huge_artificial_viscosity_stops_the_run_instead_of_crashing(tmp_path):
    # before the per-step bounds, the viscous force flung particles to huge but finite positions within a chunk,
    # and the neighbour search after it overflowed its cell count (a segmentation fault)
    data = _one_dimensional_consolidation(time_step=1.0e-5, end_time=0.01, output_times=[0.0, 0.005, 0.01])
    case = sph.load_case(data)
    # the case schema refuses this value (above 10, D62); a copy without validation puts it past the schema to
    # show that the run itself still stops
    consolidation = case.consolidation.model_copy(update={"artificial_viscosity": 1e300})
    case = case.model_copy(update={"consolidation": consolidation})
    stopped = r"(speed \|v_s\| = [\d.e+]+ m/s above|is not finite|not positive|outside).* at soil particle \d+, step \d "
    with pytest.raises(SimulationError, match=stopped):
        sph.run(case, out=tmp_path / "run")
    assert "failed" in sph.open_result(tmp_path / "run").status


# --------------------------------------------------------------------------------------------------------------
# simple shear
# --------------------------------------------------------------------------------------------------------------
def _shear_data(**shear):
    data = _case_data("simple_shear_s10_e00", time_step=5e-5, end_time=0.004, output_times=[0.0, 0.002, 0.004])
    data["domain"]["spacing"] = 0.01
    data["shear"].update(ring_width=0.03, **shear)
    return data


def _shear_test(data):
    case = sph.load_case(data)
    soil, shear = case.soil, case.shear
    return SimpleShear(sph.simulation.soil_model(soil), case.domain.lower, case.domain.upper, shear.ring_width,
                       case.domain.spacing, case.domain.smoothing_ratio, soil.density, shear.shear_rate, shear.suction,
                       soil.initial_fines, shear.initial_stress, skin_ratio=0.05,
                       artificial_viscosity=shear.artificial_viscosity)


# within the case schema's plausibility bound (1e4 1/s, D62), far above the quasi-static bound of this soil; the
# step small enough for the schema's strain per step (<= 1e-3)
@pytest.mark.parametrize("shear_rate", [1e3, 1e4])
def test_a_driven_ring_above_the_quasi_static_speed_is_refused_before_any_file(shear_rate, tmp_path):
    data = _shear_data(shear_rate=shear_rate)
    data["time"].update(time_step=5e-8, output_times=[0.0, 0.002, 0.004])
    message = _refused_before_any_file(data, tmp_path,
                                       f"shear.shear_rate = {shear_rate:.6g} 1/s: above the quasi-static bound",
                                       "of the P-wave speed")
    assert "time.time_step" not in message


def test_simple_shear_above_eq_83_is_refused_before_any_file(tmp_path):
    data = _shear_data()
    # about twice the bound of Eq. 83 (6.9e-5 s), with a strain per step (7.5e-4) the case schema accepts
    data["time"]["time_step"] = 1.5e-4
    _refused_before_any_file(data, tmp_path, "time.time_step = 0.00015 s: above the stability bound", "Eq. 83")


def test_a_ring_driven_far_too_fast_stops_at_the_first_step():
    data = _shear_data(shear_rate=1e4)  # the case schema's largest, with a step for its strain per step
    data["time"].update(time_step=5e-8, output_times=[0.0, 0.002, 0.004])
    test = _shear_test(data)
    with pytest.raises(ValueError, match="not quasi-static"):
        next(test.iterate(1e-5, [0, 10]))
    test.driven_speed_bound = np.inf  # the bypass: the ring's speed alone then breaks the bound at step 1
    yielded, error = _run_until_it_stops(test.iterate(1e-5, np.arange(10)), dict)
    assert [step for step, _ in yielded] == [0]
    assert error.step == 1 and error.field in ("speed", "stress_xx", "stress_xy", "stress_yy", "stress_zz")


def test_unstable_simple_shear_stops_at_the_first_step_out_of_bounds():
    test = _shear_test(_shear_data())
    time_step = 40.0 * test.stable_time_step
    test.stable_time_step = np.inf  # the bypass of the step check
    yielded, error = _run_until_it_stops(test.iterate(time_step, np.arange(3000)), dict)
    assert error.step == yielded[-1][0] + 1 > 1
    assert error.field == "speed" and error.value > test.speed_limit
    for _, state in yielded:
        assert np.hypot(state["velocity_x"], state["velocity_y"]).max() <= test.speed_limit
        assert np.all(np.isfinite(state["stress_xy"]))

"""Seepage on rigid soil: ghost boundaries, steady states with closed forms, water balance, bad input."""

import numpy as np
import pytest

import sph
from sph.core.boundaries import FaceCondition, box_with_ghosts
from sph.models.hydraulics import HydraulicModel
from sph.solvers.seepage import SeepageColumn, StabilityError

DAY = 86400.0
GARDNER = HydraulicModel("gardner", "gardner", 0.23, 1.0, 2.0, 1.0 / DAY)


def test_ghost_mirrors_are_reflections():
    lattice = box_with_ghosts([0.0, 0.0], [0.1, 0.3], 0.02, 0.026, 0.0026, {})
    ghosts, mirrors = lattice.positions[lattice.ghosts], lattice.positions[lattice.mirror]
    assert not lattice.is_ghost[lattice.mirror].any()
    for axis, (low, high) in enumerate(((0.0, 0.1), (0.0, 0.3))):
        below, above = ghosts[:, axis] < low, ghosts[:, axis] > high
        assert np.allclose(mirrors[below, axis], 2 * low - ghosts[below, axis])
        assert np.allclose(mirrors[above, axis], 2 * high - ghosts[above, axis])
        inside = ~(below | above)
        assert np.allclose(mirrors[inside, axis], ghosts[inside, axis])


def test_hydrostatic_state_stays_put():
    """Water table at the base, impervious top: h = -z is a steady state (no flow)."""
    column = SeepageColumn([0.0], [1.0], 0.02, 0.026, GARDNER, 0.4, 2e9, {"bottom": FaceCondition("head", 0.0)},
                           lambda p: -p[:, 0])
    *_, (step, head) = column.iterate(0.864, [0, 20000])
    assert np.max(np.abs(head + column.positions[column.interior, 0])) < 1e-9
    assert np.max(np.abs(column.darcy_velocity(column.head))) < 1e-15


def test_steady_infiltration_matches_closed_form():
    """Gardner's steady infiltration q into a column over a water table:
    K(z) = q + (k_sat - q) exp(-g_a z), h = ln(K / k_sat) / g_a (exact).
    dx = 0.02 m; the tolerance 2e-3 m is 1.25 x the measured 1.6e-3 m after 6 days.
    """
    flux = 0.1 / DAY
    column = SeepageColumn([0.0], [1.0], 0.02, 0.026, GARDNER, 0.4, 2e9,
                           {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", flux)},
                           lambda p: -p[:, 0])
    steps = int(6 * DAY / 0.864)
    *_, (_, head) = column.iterate(0.864, [0, steps])
    z = column.positions[column.interior, 0]
    conductivity = flux + (GARDNER.saturated_conductivity - flux) * np.exp(-GARDNER.shape_a * z)
    exact = np.log(conductivity / GARDNER.saturated_conductivity) / GARDNER.shape_a
    assert np.max(np.abs(head - exact)) < 2e-3
    velocity = column.darcy_velocity(column.head)[:, 0]
    assert np.allclose(velocity, -flux, rtol=0.02)


def test_water_balance_of_infiltration():
    """Stored change = prescribed inflow + exchange at the base, to the accuracy of the ghost flux condition.

    Measured at 0.5 day: -4.9e-3 at dx = 0.05 m (and at 2 days -6.9e-4, -1.2e-4,
    -2.1e-5 at dx = 0.04, 0.02, 0.01 m: order 2.5). Tolerance 1.25 x measured.
    The exchange bookkeeping closes to the time-discretisation error (the
    exchange is summed with whole-step rates, the storage is of the state):
    measured 1.2e-5 of the stored change, bound 1e-4.
    """
    column = SeepageColumn([0.0], [3.0], 0.05, 0.065, GARDNER, 0.4, 2e9,
                           {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 0.1 / DAY)},
                           lambda p: -p[:, 0])
    *_, (_, head) = column.iterate(0.864, [0, 50000])
    stored = column.stored_water(column.head) - column.initial_water
    assert abs(stored - column.face_volume.sum()) < 1e-4 * abs(stored)
    assert abs(column.water_balance_error(50000 * 0.864)) < 1.25 * 4.9e-3


def test_too_large_a_step_stops_with_a_diagnostic():
    column = SeepageColumn([0.0], [1.0], 0.02, 0.026, GARDNER, 0.4, 2e9, {"bottom": FaceCondition("head", 0.0)},
                           lambda p: 0.5 - p[:, 0])  # saturated base: storage gamma/K_f, tiny bound
    with pytest.raises(StabilityError, match="exceeds the stable bound of Eq. 84"):
        list(column.iterate(0.864, [0, 10]))


BAD_SEEPAGE = [
    ({"residual_saturation": 1.0}, "seepage.residual_saturation = 1.0"),
    ({"residual_saturation": 0.5, "saturated_saturation": 0.4}, "seepage.residual_saturation"),
    ({"retention": "van_genuchten", "shape_n": 1.0}, "seepage.shape_n = 1.0"),
    ({"saturated_conductivity": -1.0}, "seepage.saturated_conductivity = -1.0"),
    ({"porosity": 1.2}, "seepage.porosity = 1.2"),
    ({"porosity": 0.0}, "seepage.porosity = 0.0"),
    ({"boundaries": {"top": {"type": "flux"}}}, "seepage.boundaries.top"),
    ({"boundaries": {"left": {"type": "impervious"}}}, "seepage.boundaries.left"),
]


@pytest.mark.parametrize("change, fragment", BAD_SEEPAGE)
def test_bad_seepage_input_is_named(change, fragment, tmp_path):
    data = sph.load_case(sph.case_path("seepage_infiltration_1d")).to_dict()
    data["seepage"].update(change)
    with pytest.raises(sph.CaseError, match=fragment.replace(".", r"\.").replace("[", r"\[")):
        sph.load_case(data)


def test_shipped_seepage_case_runs_and_saves(tmp_path):
    data = sph.load_case(sph.case_path("seepage_infiltration_1d")).to_dict()
    data["domain"]["spacing"] = 0.02
    data["time"]["end_time"] = 0.01 * DAY
    data["time"]["output_times"] = [0.0, 0.01 * DAY]
    data["time"]["progress"] = False
    result = sph.run(sph.load_case(data), out=tmp_path / "run")
    again = sph.open_result(tmp_path / "run")
    assert again.status == "completed"
    assert set(again.field_names) >= {"head", "total_head", "saturation", "conductivity", "darcy_velocity_z"}
    assert np.allclose(again.field("head", -1), result.field("head", -1))
    # the first 0.01 day into dry soil is the hardest for the ghost flux condition:
    # measured -9.0e-3 at dx = 0.02 m (-5.0e-2 at 0.05 m, -0.16 at 0.1 m); bound 1.25 x measured
    assert abs(again.attrs["water_balance_error"]) < 1.25 * 9.0e-3


def test_initial_profile_equals_the_water_table_it_describes():
    data = sph.load_case(sph.case_path("seepage_infiltration_1d")).to_dict()
    data["domain"]["spacing"] = 0.1
    data["time"].update(end_time=864.0, output_times=[0.0, 864.0], progress=False)
    profile = {key: (dict(value) if isinstance(value, dict) else value) for key, value in data.items()}
    profile["seepage"] = dict(data["seepage"])
    del profile["seepage"]["initial_water_table"]
    profile["seepage"]["initial_profile"] = {"elevation": [0.0, 3.0], "head": [0.0, -3.0]}
    first, second = sph.run(sph.load_case(data)), sph.run(sph.load_case(profile))
    assert np.array_equal(first.field("head", -1), second.field("head", -1))
    profile["seepage"]["initial_water_table"] = 0.0
    with pytest.raises(sph.CaseError, match="exactly one of initial_water_table and initial_profile"):
        sph.load_case(profile)
    del profile["seepage"]["initial_water_table"]
    profile["seepage"]["initial_profile"] = {"elevation": [3.0, 0.0], "head": [0.0, -3.0]}
    with pytest.raises(sph.CaseError, match="elevation must increase"):
        sph.load_case(profile)


@pytest.mark.parametrize("head_mirror, rise, flux", [(-3.0, 0.02, 2e-6), (-0.5, 0.0, -2e-6), (-1.0, -0.02, 3e-7),
                                                     (0.5, 0.02, 1e-6), (-0.01, 0.02, 5e-5)])
def test_flux_jump_solves_its_equation_in_closed_form(head_mirror, rise, flux):
    """J k(h_m + (J - rise)/2) = q d with Gardner's k = k_s exp(a min(h, 0)).

    Where the halfway head stays negative, J exp(a J / 2) = c with
    c = |q| d / (k_s exp(a (h_m - rise/2))), so J = 2 W(a c / 2) / a (inflow) and
    J = 2 W(-a c / 2) / a (outflow), W the Lambert function (scipy); where it is
    saturated, J = q d / k_s. The iteration stops at 1e-14 of q d in the residual
    or 1e-13 of J in the bracket, so 1e-12 relative is its tolerance with margin.
    """
    from scipy.special import lambertw

    from sph.solvers.seepage import flux_jump

    shape_a, k_sat, distance = 2.0, 1.0e-5, 0.04
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, shape_a, k_sat)
    jump = flux_jump(head_mirror, rise, flux, distance, k_sat, *model.codes, model.parameters)
    scaled = abs(flux) * distance / (k_sat * np.exp(shape_a * (head_mirror - 0.5 * rise)))
    exact = 2.0 * lambertw(np.sign(flux) * shape_a * scaled / 2.0).real / shape_a
    if head_mirror + 0.5 * (exact - rise) >= 0.0:
        exact = flux * distance / k_sat
    assert jump == pytest.approx(exact, rel=1e-12)


def test_boundary_pairs_give_the_pair_terms_of_the_laplacian():
    """The stored soil-ghost weights times k_ig (H_g - H_i) equal the pair terms recomputed from the
    neighbour list in NumPy (Eq. 73 without the gradient correction), summed per face."""
    from sph.core.kernels import gradient_shape, normalisation
    from sph.solvers.seepage import boundary_exchange

    column = SeepageColumn([0.0, 0.0], [0.1, 0.2], 0.02, 0.026, GARDNER, 0.4, 2e9,
                           {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", -1e-6)},
                           lambda p: -p[:, 1])
    rng = np.random.default_rng(3)
    total_head = rng.uniform(0.0, 1.0, column.positions.shape[0])
    conductivity = rng.uniform(1e-6, 1e-5, column.positions.shape[0])
    concentration = rng.uniform(0.0, 0.1, column.positions.shape[0])
    faces = column.face_volume.shape[0]
    face_flux, face_fines = np.zeros(faces), np.zeros(faces)
    boundary_exchange(total_head, conductivity, concentration, column.face_of_particle, column.boundary_pairs,
                       column.boundary_weights, face_flux, face_fines)
    h = column.smoothing_length
    scale = normalisation(h, 2) / h**2
    expected_flux, expected_fines = np.zeros(faces), np.zeros(faces)
    indices, counts, ghost = column.neighbours.indices, column.neighbours.counts, column.lattice.is_ghost
    for i in column.next_to_ghosts:
        js = indices[i, :counts[i]]
        r = np.linalg.norm(column.positions[js] - column.positions[i], axis=1)
        factor = scale * np.array([gradient_shape(q) for q in r / h])
        normaliser = -np.sum(column.volumes[js] * r**2 * factor)
        for j, f in zip(js[ghost[js]], factor[ghost[js]]):
            k_ij = 2 * conductivity[i] * conductivity[j] / (conductivity[i] + conductivity[j])
            inflow = -column.volumes[i] * 2 / (0.5 * normaliser) * column.volumes[j] * k_ij * (
                total_head[j] - total_head[i]) * f
            expected_flux[column.face_of_particle[j]] += inflow
            expected_fines[column.face_of_particle[j]] += inflow * (concentration[j] if inflow > 0 else concentration[i])
    assert np.allclose(face_flux, expected_flux, rtol=1e-12, atol=1e-12 * np.abs(expected_flux).max())
    assert np.allclose(face_fines, expected_fines, rtol=1e-12, atol=1e-12 * np.abs(expected_fines).max())
    assert np.count_nonzero(expected_flux) >= 2  # the test sees exchange through more than one face


def test_outflow_beyond_what_the_soil_conducts_stops_the_run():
    """|J| k_s exp(a (h_m - |J|/2)) is at most 2 k_s exp(a h_m - 1) / a (Gardner, no rise), at |J| = 2/a.
    Below it the jump is the root on the rising branch, J = 2 W(-a c / 2) / a (principal branch; see the
    test above); 1e-10 relative because near the largest outflow the root is ill-conditioned (the residual
    is flat there). A larger prescribed outflow has no ghost head: the jump is NaN, and a run stops (explicit
    or implicit head) naming the face."""
    from sph.solvers.seepage import flux_jump

    shape_a, k_sat, distance, head_mirror = 2.0, 1.0e-5, 0.04, -2.0
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, shape_a, k_sat)
    largest = 2.0 * k_sat * np.exp(shape_a * head_mirror - 1.0) / shape_a / distance  # m/s
    from scipy.special import lambertw

    for fraction in (0.5, 0.99, 0.9999):  # the doubling steps over the rising branch near the largest
        jump = flux_jump(head_mirror, 0.0, -fraction * largest, distance, k_sat, *model.codes, model.parameters)
        scaled = fraction * largest * distance / (k_sat * np.exp(shape_a * head_mirror))
        assert jump == pytest.approx(2.0 * lambertw(-shape_a * scaled / 2.0).real / shape_a, rel=1e-10)
    assert np.isnan(flux_jump(head_mirror, 0.0, -1.01 * largest, distance, k_sat, *model.codes, model.parameters))
    column = SeepageColumn([0.0], [1.0], 0.02, 0.026, model, 0.4, 2e9,
                           {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", -1.0e-3)},
                           lambda p: -2.0 - p[:, 0])
    with pytest.raises(FloatingPointError, match="face 'top' has no ghost head"):
        list(column.iterate(0.1, [100]))
    from sph.solvers.implicit_head import ImplicitHead

    column = SeepageColumn([0.0], [1.0], 0.02, 0.026, model, 0.4, 2e9,
                           {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", -1.0e-3)},
                           lambda p: -2.0 - p[:, 0])
    with pytest.raises(FloatingPointError, match="face 'top' has no ghost head"):
        list(ImplicitHead(column, 100.0).iterate(np.array([1000.0]), 10.0))

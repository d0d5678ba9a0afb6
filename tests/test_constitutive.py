"""The suction/erosion-dependent Drucker-Prager model (sph.models.drucker_prager) and its case-file validation.

Parameters: Table 5's strength set of the simple-shear case files (docs/errata.md E17).
"""

import numpy as np
import pytest

import sph
from sph.io.case import CaseError, load_case
from sph.models.drucker_prager import (APEX, CONE, ELASTIC, UPDATE_BLOCK, DruckerPrager, material_point_simple_shear,
                                       strength, update_stress, update_stresses, yield_value)


def model(**changes):
    values = dict(young_modulus=2e6, poisson_ratio=0.3, peak_friction_angle=35.0, residual_friction_angle=25.0,
                  peak_cohesion=1000.0, residual_cohesion=0.0, suction_cohesion=500.0, suction_cohesion_rate=10.0,
                  softening_rate=2.0, dilatancy_decay=25.0, initial_dilatancy_angle=5.0, initial_fines=0.1)
    values.update(changes)
    return DruckerPrager(**values)


def hooke(strain, m):
    bulk, shear = m.bulk_modulus, m.shear_modulus
    return 2 * shear * strain + (bulk - 2 * shear / 3) * np.trace(strain) * np.eye(3)


def test_elastic_step_is_exact():
    m = model()
    stress = np.diag([-50e3] * 3)
    strain = np.zeros((3, 3))
    strain[0, 1] = strain[1, 0] = 1e-5
    strain[0, 0] = -2e-5
    expected = stress + hooke(strain, m)
    state = np.array([0.0, 0.0, 0.1])
    mode = update_stress(stress, strain, np.zeros((3, 3)), 1e-3, state, m.vector)
    assert mode == ELASTIC
    np.testing.assert_allclose(stress, expected, rtol=0, atol=1e-12 * 50e3)
    assert state[0] == 0.0


def test_blocked_update_of_many_particles_equals_the_single_update():
    """update_stresses (blocks of UPDATE_BLOCK, shared scratch) gives each particle what update_stress gives it.

    2.5 blocks of particles with random gradients (elastic, cone and apex returns among them) and every
    seventh particle inactive: equal to round-off, inactive ones untouched.
    """
    m = model()
    parameters = m.vector
    count = 5 * UPDATE_BLOCK // 2
    generator = np.random.default_rng(3)
    gradients = generator.normal(scale=5.0, size=(count, 3, 3))
    stresses = np.tile(np.diag([-50e3, -50e3, -50e3]), (count, 1, 1)) + generator.normal(scale=5e3, size=(count, 3, 3))
    stresses = 0.5 * (stresses + stresses.transpose(0, 2, 1))
    states = np.column_stack([np.zeros(count), generator.uniform(0, 10e3, count), np.full(count, 0.1)])
    active = np.arange(count) % 7 != 0
    modes = np.full(count, -1, dtype=np.int64)
    expected_stresses, expected_states = stresses.copy(), states.copy()
    expected_modes = modes.copy()
    dt = 1e-3
    for i in np.flatnonzero(active):
        strain = 0.5 * (gradients[i] + gradients[i].T) * dt
        spin = 0.5 * (gradients[i] - gradients[i].T)
        expected_modes[i] = update_stress(expected_stresses[i], strain, spin, dt, expected_states[i], parameters)
    update_stresses(stresses, gradients, dt, states, parameters, active, modes)
    np.testing.assert_allclose(stresses, expected_stresses, rtol=0, atol=1e-9 * 50e3)
    np.testing.assert_allclose(states, expected_states, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(modes, expected_modes)
    assert {ELASTIC, CONE} <= set(modes[active].tolist())


@pytest.mark.parametrize("suction, fines", [(0.0, 0.1), (10e3, 0.1), (0.0, 0.05)])
def test_plastic_steps_end_on_the_yield_surface(suction, fines):
    """Every plastic step of a simple-shear path ends with |y| / (k_c + |alpha I1|) <= 1e-8."""
    m = model()
    parameters = m.vector
    stress = np.diag([-50e3] * 3)
    state = np.array([0.0, suction, fines])
    gradient = np.zeros((3, 3))
    gradient[0, 1] = 1.0
    dt = 1e-3
    strain = 0.5 * (gradient + gradient.T) * dt
    spin = 0.5 * (gradient - gradient.T)
    plastic_steps = 0
    for _ in range(600):
        mode = update_stress(stress, strain, spin, dt, state, parameters)
        if mode == CONE:
            plastic_steps += 1
            alpha, k_c, _, _, _ = strength(parameters, state[0], suction, fines)
            first = np.trace(stress)
            assert abs(yield_value(stress, state, parameters)) <= 1e-8 * (k_c + abs(alpha * first))
    assert plastic_steps > 400


def test_apex_return_for_tension():
    m = model()
    stress = np.zeros((3, 3))
    state = np.array([0.0, 0.0, 0.1])
    strain = np.eye(3) * 1e-2  # large isotropic extension
    strain[0, 1] = strain[1, 0] = 1e-3
    mode = update_stress(stress, strain, np.zeros((3, 3)), 1.0, state, m.vector)
    assert mode == APEX
    alpha, k_c, _, _, _ = strength(m.vector, state[0], 0.0, 0.1)
    np.testing.assert_allclose(stress - np.trace(stress) / 3 * np.eye(3), 0.0, atol=1e-9)
    assert np.trace(stress) == pytest.approx(k_c / alpha, rel=1e-12)


def test_rigid_rotation_keeps_the_invariants():
    """A spin alone (Jaumann rate, rotated exactly) keeps I1, J2 and J3 to round-off over a quarter turn."""
    m = model()
    stress = np.array([[-40e3, 5e3, 0.0], [5e3, -60e3, 0.0], [0.0, 0.0, -50e3]])
    start = stress.copy()
    state = np.array([0.0, 0.0, 0.1])
    rate = 1.0
    spin = np.array([[0.0, rate, 0.0], [-rate, 0.0, 0.0], [0.0, 0.0, 0.0]])
    steps = 20000
    dt = 0.5 * np.pi / rate / steps
    for _ in range(steps):
        update_stress(stress, np.zeros((3, 3)), spin, dt, state, m.vector)

    def invariants(s):
        deviator = s - np.trace(s) / 3 * np.eye(3)
        return np.trace(s), 0.5 * np.sum(deviator**2), np.linalg.det(deviator)

    scale = 60e3
    for power, (value, expected) in enumerate(zip(invariants(stress), invariants(start)), start=1):
        assert value == pytest.approx(expected, rel=1e-10, abs=1e-10 * scale**power)
    # and the stress is the rotated one: a quarter turn about z swaps xx and yy and flips xy
    np.testing.assert_allclose(stress[[1, 0, 2]][:, [1, 0, 2]] * [[1, -1, 1], [-1, 1, 1], [1, 1, 1]], start,
                               atol=1e-6 * 60e3)


def test_strength_reaches_residual_and_responds_to_suction_and_erosion():
    parameters = model().vector
    alpha_res, k_res, psi_res, _, _ = strength(parameters, 60.0, 0.0, 0.1)
    tan = np.tan(np.radians(25.0))
    assert alpha_res == pytest.approx(tan / np.sqrt(9 + 12 * tan**2), rel=1e-12)
    assert k_res == pytest.approx(0.0, abs=1e-12)
    assert psi_res == pytest.approx(0.0, abs=1e-12)
    dry = strength(parameters, 0.0, 20e3, 0.1)[1]
    wet = strength(parameters, 0.0, 0.0, 0.1)[1]
    assert dry > wet
    eroded = strength(parameters, 0.0, 0.0, 0.05)
    intact = strength(parameters, 0.0, 0.0, 0.1)
    assert eroded[0] < intact[0] and eroded[1] < intact[1]


def test_peak_rises_with_suction_and_falls_with_erosion():
    m = model()
    peaks = {}
    for suction, fines in ((0.0, 0.1), (20e3, 0.1), (0.0, 0.05)):
        shear = material_point_simple_shear(m, suction, fines, 1.0, 0.5, 1000, initial_stress=-5e3)[1]
        peaks[(suction, fines)] = shear.max()
    assert peaks[(20e3, 0.1)] > peaks[(0.0, 0.1)] > peaks[(0.0, 0.05)]


@pytest.mark.parametrize(
    "change, fragment",
    [
        ({"residual_friction_angle": 40.0}, "residual_friction_angle = 40.0: must not exceed"),
        ({"peak_friction_angle": 95.0}, "peak_friction_angle = 95.0: must lie in (0, 90)"),
        ({"peak_cohesion": -1.0}, "peak_cohesion = -1.0: must be non-negative"),
        ({"poisson_ratio": 0.5}, "poisson_ratio = 0.5: must lie in (-1, 0.5)"),
    ],
)
def test_model_rejects_bad_parameters(change, fragment):
    with pytest.raises(ValueError) as error:
        model(**change)
    assert fragment in str(error.value)


@pytest.mark.parametrize(
    "section, change, fragment",
    [
        ("soil", {"residual_friction_angle": 40.0}, "residual_friction_angle = 40.0 exceeds peak_friction_angle"),
        ("soil", {"peak_friction_angle": 90.0}, "soil.peak_friction_angle = 90.0"),
        ("soil", {"peak_cohesion": -5.0}, "soil.peak_cohesion = -5.0"),
        ("soil", {"poisson_ratio": 0.6}, "soil.poisson_ratio = 0.6"),
        ("shear", {"ring_width": 0.005}, "shear.ring_width = 0.005: must be at least one kernel support"),
        ("domain", {"dimension": 1, "lower": [0.0], "upper": [0.1]}, "domain.dimension = 1: must be 2 for simple_shear"),
    ],
)
def test_case_file_rejects_bad_soil(section, change, fragment):
    data = load_case(sph.case_path("simple_shear_s00_e00")).to_dict()
    data[section].update(change)
    with pytest.raises(CaseError) as error:
        load_case(data)
    assert fragment in str(error.value)


def test_simple_shear_case_runs_homogeneously():
    """The shipped case at dx = 1 cm: the free element stays homogeneous and matches the single-element update."""
    data = load_case(sph.case_path("simple_shear_s10_e00")).to_dict()
    data["domain"]["spacing"] = 0.01
    data["shear"]["ring_width"] = 0.03
    data["time"].update(time_step=5e-5, end_time=0.04, output_times=[0.0, 0.02, 0.04], progress=False)
    result = sph.run(load_case(data))
    free = result.field("driven", 0) == 0
    shear = result.field("stress_xy", 2)[free]
    assert np.ptp(shear) < 1e-6 * abs(shear.mean())
    m = model()
    point = material_point_simple_shear(m, 10e3, 0.1, 5.0, 0.04, 800, initial_stress=-5e3)[1]
    assert shear.mean() == pytest.approx(point[-1], rel=5e-3)

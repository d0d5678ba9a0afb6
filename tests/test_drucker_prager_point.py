"""The material-point reference of the suction/erosion-dependent Drucker-Prager model
(reference.drucker_prager_point): exactness, consistency, strength laws, convergence,
input validation and objectivity. Expected values are computed here from the paper's
formulas (Eqs. 51-62), not taken from the module."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from reference.drucker_prager_point import (APEX, CONE, ELASTIC, DruckerPragerParameters, integrate_strain_path,
                                            oedometer, simple_shear, strength)

PARAMETERS = DruckerPragerParameters()
SUCTIONS = (0.0, 10.0e3, 20.0e3)
DEGREES = (0.0, 0.25, 0.5)


def lame(parameters):
    """Lame constants (lambda, mu) (Pa) from E and nu."""
    e, nu = parameters.young_modulus, parameters.poisson_ratio
    return e * nu / ((1 + nu) * (1 - 2 * nu)), e / (2 * (1 + nu))


def drucker_prager_alpha(angle_deg):
    t = math.tan(math.radians(angle_deg))
    return t / math.sqrt(9 + 12 * t * t)


def expected_strength(parameters, strain, suction, fines):
    """(phi deg, c Pa, psi deg, alpha_phi, k_c) from Eqs. 51-62, written out independently."""
    p = parameters
    r = min(max((fines - p.ultimate_fines) / (p.initial_fines - p.ultimate_fines), 0.0), 1.0)
    phi_peak = p.residual_friction_angle + (p.peak_friction_angle - p.residual_friction_angle) * r
    c_peak = p.residual_cohesion + (p.peak_cohesion - p.residual_cohesion) * r
    phi = p.residual_friction_angle + (phi_peak - p.residual_friction_angle) * math.exp(-p.softening_rate * strain)
    c = p.residual_cohesion + (c_peak - p.residual_cohesion) * math.exp(-p.softening_rate * strain)
    ratio = max(suction, 0.0) / p.atmospheric_pressure
    phi = min(phi + p.suction_friction_angle * ratio, p.friction_cap)
    c = c + p.suction_cohesion * (1 - math.exp(-p.suction_cohesion_rate * ratio))
    psi = p.initial_dilatancy_angle * math.exp(-p.dilatancy_decay * strain)
    t = math.tan(math.radians(phi))
    return phi, c, psi, t / math.sqrt(9 + 12 * t * t), 3 * c / math.sqrt(9 + 12 * t * t)


def invariants(stress):
    first = np.trace(stress)
    s = stress - first / 3 * np.eye(3)
    return first, math.sqrt(0.5 * np.sum(s * s)), s


def mixed_path():
    """A plane-strain path of shear, compression, extension and unloading (L in 1/s, dt = 1 s)."""
    rng = np.random.default_rng(7)
    blocks = [np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[-0.5, 0.8], [0.3, 0.2]]),
              np.array([[0.6, -1.0], [0.0, -0.2]]), np.array([[0.0, -1.0], [0.0, 0.0]])]
    gradients = [block * 1e-3 * (1 + 0.2 * rng.random()) for block in blocks for _ in range(60)]
    return np.array(gradients)


# 1. Elastic steps are exact -------------------------------------------------------------

def test_elastic_steps_give_hooke_stress_to_round_off():
    """Inside the surface every step is the trial step: sigma = sigma_0 + lambda tr(eps) I + 2 mu eps,
    eps_zz = 0, sigma_zz = lambda tr(eps). Tolerance 1e-12 of the stress scale (round-off of
    ~100 additions of increments 1e-14 of the stress)."""
    gradient = np.array([[2.0, 1.5], [-0.5, -1.0]]) * 1e-5
    steps, dt = 100, 1.0
    sigma0 = np.diag([-60e3, -40e3, -50e3])
    path = integrate_strain_path(PARAMETERS, np.broadcast_to(gradient, (steps, 2, 2)), dt, sigma0,
                                 suction=10e3, fines_content=0.075)
    assert np.all(path.mode[1:] == ELASTIC)
    lam, mu = lame(PARAMETERS)
    strain = np.zeros((3, 3))
    strain[:2, :2] = 0.5 * (gradient + gradient.T) * dt * steps
    expected = sigma0 + lam * np.trace(strain) * np.eye(3) + 2 * mu * strain
    assert np.abs(path.stress[-1] - expected).max() <= 1e-12 * np.abs(sigma0).max()
    assert path.stress[-1][2, 2] == pytest.approx(-50e3 + lam * np.trace(strain), rel=1e-14, abs=1e-9)
    assert np.all(path.equivalent_plastic_strain == 0.0) and np.all(path.plastic_strain == 0.0)
    assert np.all(path.yield_value < 0.0)


# 2. Plastic steps end on the surface and satisfy the backward-Euler equations ----------

@pytest.mark.parametrize("suction, degree", [(0.0, 0.0), (20e3, 0.5), (10e3, 0.25)])
def test_plastic_steps_end_on_the_yield_surface(suction, degree):
    """|f| / (k_c + |alpha_phi I1|) <= 1e-10 after every plastic step (Newton stops at 1e-12 of a
    scale at most ~3 times this one), along simple shear and along a mixed path."""
    fines = PARAMETERS.fines_for_erosion(degree)
    shear = simple_shear(PARAMETERS, suction, fines, 1e-2, 60.0, 600).path
    mixed = integrate_strain_path(PARAMETERS, mixed_path(), 1.0, -30e3, suction, fines)
    for path in (shear, mixed):
        plastic = path.mode > ELASTIC
        assert plastic.sum() > 50
        assert np.max(np.abs(path.yield_value[plastic]) / path.yield_scale[plastic]) <= 1e-10
        for n in np.flatnonzero(plastic):
            phi, c, _, alpha, k_c = expected_strength(PARAMETERS, path.equivalent_plastic_strain[n], suction, fines)
            first, root_j2, _ = invariants(path.stress[n])
            assert abs(alpha * first + root_j2 - k_c) <= 1e-10 * (k_c + abs(alpha * first))


def test_plastic_steps_satisfy_the_implicit_equations():
    """Backward Euler: sigma_{n+1} = sigma_n + D:(d eps - d eps_p), dev(d eps_p) = d lambda
    s_{n+1} / (2 sqrt J2_{n+1}), tr(d eps_p) = 3 alpha_psi(eps_eq_{n+1}) d lambda,
    d eps_eq = |dev d eps_p| (m = 1). Relative tolerance 1e-9 (the Newton tolerance 1e-12
    of the stress, divided by stress increments ~1e-3 of the stress)."""
    path = integrate_strain_path(PARAMETERS, mixed_path(), 1.0, -30e3, 10e3, 0.08)
    lam, mu = lame(PARAMETERS)
    cone = np.flatnonzero(path.mode == CONE)
    assert cone.size > 50
    for n in cone:
        d_strain = path.strain[n] - path.strain[n - 1]
        d_plastic = path.plastic_strain[n] - path.plastic_strain[n - 1]
        elastic = d_strain - d_plastic
        predicted = path.stress[n - 1] + lam * np.trace(elastic) * np.eye(3) + 2 * mu * elastic
        scale = np.abs(path.stress[n]).max()
        assert np.abs(predicted - path.stress[n]).max() <= 1e-12 * scale
        dev = d_plastic - np.trace(d_plastic) / 3 * np.eye(3)
        norm = math.sqrt(np.sum(dev * dev))
        multiplier = math.sqrt(2.0) * norm
        _, root_j2, s = invariants(path.stress[n])
        assert np.abs(dev - multiplier * s / (2 * root_j2)).max() <= 1e-9 * norm
        psi = PARAMETERS.initial_dilatancy_angle * math.exp(-PARAMETERS.dilatancy_decay * path.equivalent_plastic_strain[n])
        assert np.trace(d_plastic) == pytest.approx(3 * drucker_prager_alpha(psi) * multiplier, rel=1e-9)
        d_eq = path.equivalent_plastic_strain[n] - path.equivalent_plastic_strain[n - 1]
        assert d_eq == pytest.approx(norm, rel=1e-9)


def test_apex_return():
    """A plane-strain extension crosses the apex: s = 0 and I1 = k_c / alpha_phi there (f = 0 to
    1e-10 of k_c); eps_eq grows by |dev d eps_p| = |s_tr| / (2 G)."""
    gradient = np.diag([1.0, 1.0, 0.0]) * 1e-3
    path = integrate_strain_path(PARAMETERS, np.broadcast_to(gradient, (20, 3, 3)), 1.0, 0.0)
    apex = np.flatnonzero(path.mode == APEX)
    assert apex.size >= 10
    for n in apex:
        _, c, _, alpha, k_c = expected_strength(PARAMETERS, path.equivalent_plastic_strain[n], 0.0, 0.1)
        first, root_j2, _ = invariants(path.stress[n])
        assert root_j2 <= 1e-12 * k_c
        assert alpha * first - k_c == pytest.approx(0.0, abs=1e-10 * k_c)
        dev = path.plastic_strain[n] - path.plastic_strain[n - 1]
        dev = dev - np.trace(dev) / 3 * np.eye(3)
        d_eq = path.equivalent_plastic_strain[n] - path.equivalent_plastic_strain[n - 1]
        assert d_eq == pytest.approx(math.sqrt(np.sum(dev * dev)), rel=1e-12)


# 3. Strength laws ------------------------------------------------------------------------

@pytest.mark.parametrize("suction", SUCTIONS)
@pytest.mark.parametrize("degree", DEGREES)
def test_strength_laws_and_residual_values(suction, degree):
    """Eqs. 51-62 at eps_eq = 0, 0.3 and 60 (residual: e^-120 = 0) to 1e-12; analytic
    eps_eq-derivatives against central differences (h = 1e-6) to 1e-6."""
    p = PARAMETERS
    fines = p.fines_for_erosion(degree)
    for strain in (0.0, 0.3, 60.0):
        state = strength(p, strain, suction, fines)
        phi, c, psi, alpha, k_c = expected_strength(p, strain, suction, fines)
        assert state.friction_angle == pytest.approx(phi, rel=1e-12)
        assert state.cohesion == pytest.approx(c, rel=1e-12, abs=1e-12)
        assert state.dilatancy_angle == pytest.approx(psi, rel=1e-12, abs=1e-300)
        assert state.alpha_friction == pytest.approx(alpha, rel=1e-12)
        assert state.yield_cohesion == pytest.approx(k_c, rel=1e-12, abs=1e-12)
    residual = strength(p, 60.0, suction, fines)
    c_s = p.suction_cohesion * (1 - math.exp(-p.suction_cohesion_rate * suction / p.atmospheric_pressure))
    assert residual.friction_angle == pytest.approx(p.residual_friction_angle, rel=1e-12)
    assert residual.cohesion == pytest.approx(p.residual_cohesion + c_s, rel=1e-12, abs=1e-12)
    assert residual.dilatancy_angle == pytest.approx(0.0, abs=1e-12)
    peak = strength(p, 0.0, suction, fines)
    assert peak.friction_angle == pytest.approx(35.0 - 10.0 * degree, rel=1e-12)
    assert peak.cohesion == pytest.approx(1000.0 * (1 - degree) + c_s, rel=1e-12)
    h = 1e-6
    plus, minus, mid = strength(p, 0.3 + h, suction, fines), strength(p, 0.3 - h, suction, fines), strength(p, 0.3, suction, fines)
    assert mid.d_alpha_friction == pytest.approx((plus.alpha_friction - minus.alpha_friction) / (2 * h), rel=1e-6)
    assert mid.d_yield_cohesion == pytest.approx((plus.yield_cohesion - minus.yield_cohesion) / (2 * h), rel=1e-6)
    assert mid.d_alpha_dilatancy == pytest.approx((plus.alpha_dilatancy - minus.alpha_dilatancy) / (2 * h), rel=1e-6)


def test_suction_friction_is_capped():
    """Eq. 53 grows without bound: with phi_s0 = 30 deg, 1 MPa suction gives phi' + phi_s ~ 332 deg;
    the total friction angle stops at friction_cap."""
    p = DruckerPragerParameters(suction_friction_angle=30.0, friction_cap=80.0)
    assert strength(p, 0.0, 1.0e6, 0.1).friction_angle == 80.0
    assert strength(p, 0.0, 10.1e3, 0.1).friction_angle == pytest.approx(38.0, rel=1e-12)


def test_residual_state_reached_in_simple_shear():
    """Sheared to gamma = 6, eps_eq ~ 4.2 and e^(-eta eps_eq) ~ 2e-4: sigma_xy reaches the residual
    k_c,res - alpha_res I1 to 1e-3 relative. With dilatancy gone, I1 stops at
    I1_0 - 3 K * 3 sqrt(2) int alpha_psi(psi(eps)) d eps (plastic dilation under the no-volume-change
    constraint of simple shear; d lambda = sqrt(2) d eps_eq). Dilatancy dies within eps_eq ~ 0.1
    (alpha = 25), i.e. in a few dozen steps, so backward Euler's first-order error in this change
    is 0.8 % at d gamma = 1e-3: compared after Richardson extrapolation 2 I1(n) - I1(n/2) of
    n = 6000 and 3000 steps, to 5e-4 relative (measured 6e-5)."""
    p = PARAMETERS
    integral, _ = quad(lambda e: drucker_prager_alpha(p.initial_dilatancy_angle * math.exp(-p.dilatancy_decay * e)), 0, 5)
    expected_change = -3 * p.bulk_modulus * 3 * math.sqrt(2.0) * integral
    for suction, degree in ((0.0, 0.0), (20e3, 0.5)):
        fines = p.fines_for_erosion(degree)
        coarse, fine = (simple_shear(p, suction, fines, 1e-2, 600.0, n) for n in (3000, 6000))
        _, _, _, alpha_res, k_res = expected_strength(p, 60.0, suction, fines)
        first = fine.first_invariant[-1]
        assert fine.final_shear_stress == pytest.approx(k_res - alpha_res * first, rel=1e-3)
        assert fine.plastic_shear_strain[-1] > 4.0
        extrapolated = 2 * fine.first_invariant[-1] - coarse.first_invariant[-1]
        assert extrapolated - (-150e3) == pytest.approx(expected_change, rel=5e-4)


def test_suction_raises_and_erosion_lowers_the_peak():
    """Peak sigma_xy (gamma up to 0.4, d gamma = 5e-4) increases with suction at every degree of
    erosion and decreases with erosion at every suction, by more than the discretisation error
    (~0.05 %; the smallest difference, 10 to 20 kPa, is ~0.3 %)."""
    peaks = np.array([[simple_shear(PARAMETERS, s, PARAMETERS.fines_for_erosion(d), 1e-2, 40.0, 800).peak_shear_stress
                       for d in DEGREES] for s in SUCTIONS])
    assert np.all(np.diff(peaks, axis=0) > 2e-3 * peaks[1:])
    assert np.all(np.diff(peaks, axis=1) < -2e-3 * peaks[:, 1:])


# 4. Convergence of the reference itself --------------------------------------------------

@pytest.mark.parametrize("suction, degree", [(0.0, 0.0), (20e3, 0.5)])
def test_simple_shear_converges_at_first_order(suction, degree):
    """Backward Euler is first order: the max difference of sigma_xy(gamma) between n and 2n
    steps (gamma up to 0.4, n = 400 .. 3200) halves with each doubling (observed order in
    [0.85, 1.15]); the peak changes by < 0.1 % between the two finest."""
    fines = PARAMETERS.fines_for_erosion(degree)
    runs = [simple_shear(PARAMETERS, suction, fines, 1e-2, 40.0, n) for n in (400, 800, 1600, 3200)]
    differences = [np.abs(coarse.shear_stress - fine.shear_stress[::2]).max() for coarse, fine in zip(runs, runs[1:])]
    orders = np.log2(np.array(differences[:-1]) / np.array(differences[1:]))
    assert np.all((orders > 0.85) & (orders < 1.15)), orders
    assert abs(runs[-2].peak_shear_stress - runs[-1].peak_shear_stress) < 1e-3 * runs[-1].peak_shear_stress


# 5. Bad input ----------------------------------------------------------------------------

@pytest.mark.parametrize("field, value", [
    ("residual_friction_angle", 40.0),
    ("residual_cohesion", 2000.0),
    ("peak_friction_angle", 0.0),
    ("peak_friction_angle", 90.0),
    ("residual_friction_angle", -5.0),
    ("peak_cohesion", -1.0),
    ("suction_cohesion", -10.0),
    ("poisson_ratio", 0.5),
    ("poisson_ratio", -1.0),
    ("young_modulus", 0.0),
    ("friction_cap", 90.0),
    ("ultimate_fines", 0.1),
    ("initial_dilatancy_angle", float("nan")),
])
def test_bad_parameters_raise_naming_field_and_value(field, value):
    with pytest.raises(ValueError, match=rf"{field} = {value!r}"):
        DruckerPragerParameters(**{field: value})


def test_bad_path_input_raises():
    with pytest.raises(ValueError, match="time_step = -1.0"):
        integrate_strain_path(PARAMETERS, np.zeros((3, 2, 2)), -1.0)
    with pytest.raises(ValueError, match="fines_content = 1.5"):
        integrate_strain_path(PARAMETERS, np.zeros((3, 2, 2)), 1.0, fines_content=1.5)
    with pytest.raises(ValueError, match="initial_stress"):
        integrate_strain_path(PARAMETERS, np.zeros((3, 2, 2)), 1.0, np.array([[0.0, 1.0], [0.0, 0.0]]))


# 6. Objectivity --------------------------------------------------------------------------

@pytest.mark.parametrize("initial_plastic_strain", [0.0, 0.2])
def test_rigid_rotation_with_jaumann_keeps_invariants(initial_plastic_strain):
    """L = [[0, -w], [w, 0]] (pure spin, d eps = 0): with the Jaumann option the stress is
    R(wt) sigma_0 R(wt)^T, so I1, J2, J3 and the principal stresses are unchanged, to 1e-12
    of the stress (round-off over 200 exact rotations). The second case starts at yield."""
    w, steps = 0.01, 200
    sigma0 = np.array([[-50e3, 10e3, 0.0], [10e3, -80e3, 0.0], [0.0, 0.0, -60e3]])
    if initial_plastic_strain:
        _, _, _, alpha, k_c = expected_strength(PARAMETERS, initial_plastic_strain, 0.0, 0.1)
        first, root_j2, s = invariants(sigma0)
        sigma0 = first / 3 * np.eye(3) + s * (k_c - alpha * first) / root_j2
    gradient = np.array([[0.0, -w], [w, 0.0]])
    path = integrate_strain_path(PARAMETERS, np.broadcast_to(gradient, (steps, 2, 2)), 1.0, sigma0,
                                 jaumann=True, initial_plastic_strain=initial_plastic_strain)
    angle = w * steps
    rot = np.array([[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0], [0, 0, 1]])
    scale = np.abs(sigma0).max()
    assert np.abs(path.stress[-1] - rot @ sigma0 @ rot.T).max() <= 1e-12 * scale
    first0, root0, s0 = invariants(sigma0)
    for stress in path.stress:
        first, root_j2, s = invariants(stress)
        assert abs(first - first0) <= 1e-12 * scale and abs(root_j2 - root0) <= 1e-12 * scale
        assert abs(np.linalg.det(s) - np.linalg.det(s0)) <= 1e-12 * scale**3
    assert path.equivalent_plastic_strain[-1] == pytest.approx(initial_plastic_strain, abs=1e-12)


def test_simple_shear_spin_is_a_small_correction():
    """Simple shear to gamma = 0.4 with and without the spin term: peak sigma_xy within 0.2 %
    (the rotation, gamma / 2 = 0.2 rad at most, tilts the principal axes by a second-order amount)."""
    plain = simple_shear(PARAMETERS, 0.0, 0.1, 1e-2, 40.0, 800)
    spun = simple_shear(PARAMETERS, 0.0, 0.1, 1e-2, 40.0, 800, jaumann=True)
    assert spun.peak_shear_stress == pytest.approx(plain.peak_shear_stress, rel=2e-3)
    assert np.all(plain.stress_xx == plain.stress_yy)
    assert not np.allclose(spun.stress_xx, spun.stress_yy)


# --------------------------------------------------------------------------
# oedometric compression (the reference of the verification case "oedometer")
# --------------------------------------------------------------------------
OEDOMETER_SOIL = DruckerPragerParameters(peak_friction_angle=25.0, residual_friction_angle=20.0)


def test_oedometer_is_elastic_with_k0_until_the_cone():
    result = oedometer(OEDOMETER_SOIL, -0.03, 3000)
    elastic = result.plastic_strain == 0.0
    nu = OEDOMETER_SOIL.poisson_ratio
    lam, mu = lame(OEDOMETER_SOIL)
    assert elastic[:10].all() and not elastic[-10:].any()
    # Hooke along eps_xx alone: sigma_xx = (lambda + 2 mu) eps, sigma_yy = lambda eps, K0 = nu / (1 - nu)
    assert np.allclose(result.axial_stress[elastic], (lam + 2 * mu) * result.axial_strain[elastic], rtol=1e-12)
    assert np.allclose(result.lateral_stress[elastic], nu / (1 - nu) * result.axial_stress[elastic], rtol=1e-12)
    # first yield where sqrt(J2) + alpha I1 = k_c on that path (Eqs. 59-60, written out here)
    k0 = nu / (1 - nu)
    alpha = drucker_prager_alpha(25.0)
    k_c = 3 * OEDOMETER_SOIL.peak_cohesion / math.sqrt(9 + 12 * math.tan(math.radians(25.0)) ** 2)
    first_yield = -k_c / ((1 - k0) / math.sqrt(3) - alpha * (1 + 2 * k0))
    last_elastic = result.axial_stress[elastic][-1]
    assert first_yield <= last_elastic < first_yield + (lam + 2 * mu) * 1e-5 + 1.0


def test_oedometer_follows_the_cone_and_converges_at_first_order():
    values = []
    for steps in (750, 1500, 3000):
        result = oedometer(OEDOMETER_SOIL, -0.03, steps)
        assert np.all(np.abs(result.path.yield_value[result.plastic_strain > 0.0])
                      <= 1e-9 * result.path.yield_scale[result.plastic_strain > 0.0])
        values.append(result.at_axial_stress(-50.0e3)[2])
    first, second = values[0] - values[1], values[1] - values[2]
    assert second != 0.0 and 1.7 < first / second < 2.3  # halving the step halves the change: first order


def test_oedometer_reads_states_at_an_axial_stress_and_refuses_bad_input():
    result = oedometer(OEDOMETER_SOIL, -0.02, 400)
    strain, lateral, plastic = result.at_axial_stress(result.axial_stress[200])
    assert strain == pytest.approx(result.axial_strain[200], rel=1e-12)
    assert lateral == pytest.approx(result.lateral_stress[200], rel=1e-12)
    with pytest.raises(ValueError, match="axial_stress"):
        result.at_axial_stress(1.1 * result.axial_stress[-1])
    with pytest.raises(ValueError, match="final_strain"):
        oedometer(OEDOMETER_SOIL, 0.01, 10)
    with pytest.raises(ValueError, match="steps"):
        oedometer(OEDOMETER_SOIL, -0.01, 0)

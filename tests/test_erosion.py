"""Erosion and deposition laws (sph.models.erosion) and the Sterpi ODE reference (reference.erosion_ode)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import lambertw

from reference.erosion_ode import HOUR, SterpiTest, solve_sterpi
from sph.models import erosion


def test_signs_of_the_exchange():
    """Erosion alone raises phi and lowers fc; deposition alone does the opposite (docs/errata.md E7)."""
    phi, fc = 0.36, 0.2
    n_e = erosion.erosion_rate(1, 0.4, phi, fc, 0.0, 1e-5)
    n_d = erosion.deposition_rate(1, 0.2, phi, 0.05, 1e-5)
    assert n_e > 0 and n_d > 0
    assert erosion.porosity_rate(n_e) > 0 and erosion.fines_content_rate(n_e, phi, fc) < 0
    assert erosion.porosity_rate(-n_d) < 0 and erosion.fines_content_rate(-n_d, phi, fc) > 0


@pytest.mark.parametrize("law", [1, 2])
def test_no_erosion_at_or_below_the_ultimate_fines_content(law):
    assert erosion.erosion_rate(law, 0.4, 0.36, 0.1, 0.1, 1e-5) == 0.0
    assert erosion.erosion_rate(law, 0.4, 0.36, 0.05, 0.1, 1e-5) == 0.0
    assert erosion.erosion_rate(law, 0.4, 0.36, 0.15, 0.1, 1e-5) > 0.0


def test_gate_on_gradient_and_saturation():
    assert not erosion.erosion_active(0.18, 1.0, 0.18, 0.99)
    assert erosion.erosion_active(0.19, 1.0, 0.18, 0.99)
    assert not erosion.erosion_active(0.5, 0.9, 0.18, 0.99)


def test_law_formulas():
    q = 2e-5
    assert erosion.erosion_rate(2, 0.4, 0.3, 0.2, 0.05, q) == pytest.approx(0.4 * 0.7 * 0.15 * q)
    assert erosion.erosion_rate(3, 0.4, 0.3, 0.2, 0.05, q) == pytest.approx(0.4 * 0.2 * q)
    assert erosion.deposition_rate(2, 0.2, 0.3, 0.1, q) == pytest.approx(0.2 * 0.7 * 0.1 * q)
    assert erosion.deposition_rate(3, 0.2, 0.3, 0.1, q) == pytest.approx(0.2 * 0.7 * 0.1 * q * q)
    assert erosion.deposition_rate(0, 0.2, 0.3, 0.1, q) == 0.0


def test_ultimate_fines_laws():
    cividini = np.array([0.2, 0.05, 1e-4, 0.01])
    assert erosion.ultimate_fines_content(1, cividini, 0.0, 0.5, 0.0) == pytest.approx(0.2)
    assert erosion.ultimate_fines_content(1, cividini, 1e-4, 0.5, 0.0) == pytest.approx(0.05)
    assert erosion.ultimate_fines_content(1, cividini, 1e-3, 0.5, 0.0) == pytest.approx(0.04)
    sterpi = np.array([0.2, 4.02, 0.5, 2.64])
    assert erosion.ultimate_fines_content(2, sterpi, 0.0, 0.55, 4 * HOUR) == pytest.approx(0.2 * np.exp(-2 * 0.55**2.64 / 4.02))
    assert erosion.ultimate_fines_content(0, np.array([0.07]), 1.0, 1.0, 1.0) == 0.07
    with pytest.raises(ValueError, match="erosion_law = 'law4'"):
        erosion.law_code(erosion.EROSION_LAWS, "law4", "erosion_law")


def test_fines_ode_of_law_3_against_its_closed_form():
    """Rigid, uniform, law 3: with m = fc (1 - phi) and the coarse skeleton S = (1 - fc0)(1 - phi0),
    dm/dt = -lambda q m / (m + S), so m = S W((m0 / S) exp((m0 - lambda q t) / S)) (Lambert W)."""
    lam, q, fc0, phi0 = 0.4, 5e-4, 0.2, 0.36

    def rates(t, state):
        phi, fc = state
        n = erosion.erosion_rate(3, lam, phi, fc, 0.0, q)
        return [erosion.porosity_rate(n), erosion.fines_content_rate(n, phi, fc)]

    times = np.linspace(0, 4000, 9)
    solution = solve_ivp(rates, (0, 4000), [phi0, fc0], t_eval=times, rtol=1e-11, atol=1e-14, method="DOP853")
    phi, fc = solution.y
    skeleton = (1 - fc0) * (1 - phi0)
    m0 = fc0 * (1 - phi0)
    exact = skeleton * np.real(lambertw((m0 / skeleton) * np.exp((m0 - lam * q * times) / skeleton)))
    assert np.allclose(fc * (1 - phi), exact, rtol=1e-9)
    assert np.allclose((1 - fc) * (1 - phi), skeleton, rtol=1e-12)  # the coarse skeleton is not eroded


def test_sterpi_reference_behaves():
    times = np.linspace(0, 50 * HOUR, 51)
    below = solve_sterpi(SterpiTest(gradient=0.18), times)[2]
    assert np.all(below == 0.0)  # at the critical gradient nothing erodes
    previous = None
    for gradient in (0.3, 0.55, 0.75):
        eroded = solve_sterpi(SterpiTest(gradient=gradient), times)[2]
        assert np.all(np.diff(eroded) >= -1e-12) and 0 < eroded[-1] < 100
        if previous is not None:
            assert eroded[-1] > previous[-1]
        previous = eroded


def test_local_integration_matches_the_ode_and_stops_outside_zero_one():
    test = SterpiTest(gradient=0.55)
    speed = np.full(3, test.saturated_conductivity * 0.55)
    steps = np.arange(0, 20001, 5000)
    porosity, fines = erosion.integrate_local_erosion(
        np.full(3, 0.34), np.full(3, 0.2), speed, np.full(3, 0.55), np.ones(3), erosion_law="law1",
        erosion_coefficient=0.25, ultimate_fines="sterpi", ultimate_parameters=[0.2, 4.02, 0.5, 2.64],
        critical_gradient=0.18, saturation_threshold=0.999, time_step=3.6, output_steps=steps)
    reference_porosity, reference_fines, _ = solve_sterpi(test, steps * 3.6)
    assert np.allclose(porosity[:, 0], reference_porosity, atol=1e-9)
    assert np.allclose(fines[:, 0], reference_fines, atol=1e-9)
    with pytest.raises(FloatingPointError, match="volume fraction left"):
        erosion.integrate_local_erosion(
            np.full(1, 0.34), np.full(1, 0.2), np.full(1, 1.0), np.full(1, 0.55), np.ones(1), erosion_law="law3",
            erosion_coefficient=1e3, ultimate_fines="constant", ultimate_parameters=[0.0], critical_gradient=0.18,
            saturation_threshold=0.999, time_step=10.0, output_steps=[0, 10])

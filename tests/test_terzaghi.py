"""Terzaghi's series against the classical values of docs/decisions.md D15."""

import numpy as np
import pytest

from reference.analytical import consolidation_coefficient, constrained_modulus, terzaghi_degree, terzaghi_pressure


def test_degree_of_consolidation_checkpoints():
    assert terzaghi_degree(0.19673) == pytest.approx(0.5, abs=1e-5)
    assert terzaghi_degree(0.84809) == pytest.approx(0.9, abs=1e-5)
    assert terzaghi_degree(np.array([0.0]))[0] == pytest.approx(0.0, abs=5e-3)  # the series converges slowly at T_v = 0


def test_pore_pressure_checkpoint_and_boundaries():
    assert terzaghi_pressure(0.5, 0.1) == pytest.approx(0.73565, abs=1e-5)
    assert terzaghi_pressure(0.0, 0.3) == pytest.approx(0.0, abs=1e-14)  # drained face
    # impervious face z = H: zero gradient
    step = 1e-6
    assert (terzaghi_pressure(1.0, 0.3) - terzaghi_pressure(1.0 - step, 0.3)) / step == pytest.approx(0.0, abs=1e-4)


def test_average_of_pressure_is_one_minus_degree():
    depth = np.linspace(0.0, 1.0, 4001)
    for time_factor in (0.01, 0.1, 0.5):
        average = np.trapezoid(terzaghi_pressure(depth, time_factor), depth)
        assert average == pytest.approx(1.0 - terzaghi_degree(time_factor), abs=1e-6)


def test_consolidation_coefficient_of_the_paper_column():
    modulus = constrained_modulus(2e7, 0.33)
    assert modulus == pytest.approx(2e7 * 0.67 / (1.33 * 0.34))
    rigid_fluid = consolidation_coefficient(1e-4, 2e7, 0.33, 0.36)
    assert rigid_fluid == pytest.approx(1e-4 * modulus / 9810.0)
    assert consolidation_coefficient(1e-4, 2e7, 0.33, 0.36, 2e9) < rigid_fluid
    with pytest.raises(ValueError, match="poisson_ratio = 0.5"):
        constrained_modulus(2e7, 0.5)


def test_geostatic_stress_balances_the_weight_and_has_no_lateral_strain():
    """d sigma'_v / dd = -gamma' (the weight of each slice carried by the one below), and with K0 = nu/(1 - nu) the
    plane-strain lateral strain (sigma_h - nu (sigma_v + sigma_h)) (1 + nu) / E vanishes."""
    from reference.analytical import geostatic_stress

    depth = np.linspace(0.0, 3.0, 31)
    vertical, lateral = geostatic_stress(depth, 12.5e3, 0.33)
    assert np.allclose(np.gradient(vertical, depth), -12.5e3, rtol=1e-12)
    assert np.allclose(lateral - 0.33 * (vertical + lateral), 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="depth"):
        geostatic_stress([-0.1], 1.0, 0.3)

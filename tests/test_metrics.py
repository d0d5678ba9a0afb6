"""Norms, observed order and GCI on sequences with known answers."""

import math

import numpy as np
import pytest

from verification.metrics import error_norms, grid_convergence_index, observed_order


def test_norms_of_a_known_error():
    norms = error_norms(np.array([1.0, 2.0, 3.0]), np.array([1.0, 1.0, 1.0]), scale=2.0)
    assert norms["L1"] == pytest.approx(0.5)
    assert norms["L2"] == pytest.approx(math.sqrt(5 / 3) / 2)
    assert norms["Linf"] == pytest.approx(1.0)
    weighted = error_norms(np.array([1.0, 3.0]), np.zeros(2), 1.0, weights=np.array([3.0, 1.0]))
    assert weighted["L1"] == pytest.approx(1.5)


def test_observed_order_recovers_a_power_law():
    spacings = np.array([0.1, 0.05, 0.025, 0.0125])
    assert observed_order(spacings, 3.0 * spacings**1.7) == pytest.approx(1.7, abs=1e-12)
    assert math.isnan(observed_order([0.1], [1.0]))


def test_gci_of_an_exact_power_law():
    spacings = np.array([0.04, 0.02, 0.01])
    errors = 5.0 * spacings**2
    gci = grid_convergence_index(spacings, errors)
    assert gci["order"] == pytest.approx(2.0)
    # the band on the finest error equals it (1.25 times) when the limit is zero
    assert gci["gci_fine"] == pytest.approx(1.25 * errors[-1])
    assert gci["asymptotic_ratio"] == pytest.approx(1.0)


def test_gci_rejects_a_varying_ratio_and_flags_oscillation():
    with pytest.raises(ValueError, match="constant ratio"):
        grid_convergence_index([0.1, 0.05, 0.01], [1.0, 0.5, 0.1])
    assert math.isnan(grid_convergence_index([0.04, 0.02, 0.01], [1.0, 0.5, 0.7])["gci_fine"])


def test_scale_must_be_positive():
    with pytest.raises(ValueError, match="scale = 0"):
        error_norms([1.0], [0.0], 0)

"""Cubic spline kernel (Eq. 69): normalisation, support, gradient against finite differences."""

import numpy as np
import pytest
from scipy import integrate

from sph.core.kernels import gradient_factor, kernel, kernel_derivative, kernel_value


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_kernel_integrates_to_one(dim):
    smoothing_length = 0.7
    radial = {1: lambda r: 2.0, 2: lambda r: 2 * np.pi * r, 3: lambda r: 4 * np.pi * r * r}[dim]
    total, _ = integrate.quad(lambda r: radial(r) * kernel_value(r, smoothing_length, dim), 0, 2 * smoothing_length, points=[smoothing_length])
    assert total == pytest.approx(1.0, rel=1e-10)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_derivative_matches_finite_difference(dim):
    smoothing_length = 0.3
    for r in np.linspace(0.01, 0.59, 23):
        step = 1e-6
        numeric = (kernel_value(r + step, smoothing_length, dim) - kernel_value(r - step, smoothing_length, dim)) / (2 * step)
        assert kernel_derivative(r, smoothing_length, dim) == pytest.approx(numeric, rel=1e-6, abs=1e-9)
        assert gradient_factor(r, smoothing_length, dim) * r == pytest.approx(kernel_derivative(r, smoothing_length, dim), rel=1e-12)


def test_compact_support_and_continuity():
    smoothing_length = 1.0
    assert kernel_value(2.0, smoothing_length, 2) == 0.0
    assert kernel_value(2.5, smoothing_length, 2) == 0.0
    below, above = kernel_value(1 - 1e-12, 1.0, 1), kernel_value(1 + 1e-12, 1.0, 1)
    assert below == pytest.approx(above, abs=1e-10)
    assert np.all(kernel(np.array([0.0, 1.0, 3.0]), 1.0, 1) == np.array([2 / 3, 1 / 6, 0.0]))


def test_bad_dimension_rejected():
    with pytest.raises(ValueError, match="dim = 4"):
        kernel(np.array([0.1]), 1.0, 4)

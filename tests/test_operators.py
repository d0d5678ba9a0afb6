"""Exactness of the SPH operators (Eqs. 71-73, 87) to round-off.

Corrected gradient: exact for linear fields on any particle set, boundary
particles included (first-order consistency by construction of M^-1).
Laplacian: exact for quadratic fields on a regular lattice away from the
boundary (lattice symmetry cancels the odd moments, the correction removes
the gradient term). Symmetric divergence: pairwise antisymmetric, raw or with
the kernel gradient corrected by (M_i^-1 + M_j^-1) / 2, so the total force of
an internal stress field vanishes (momentum conservation); corrected, it is
exact for a linear stress on a regular lattice away from the boundary, where
the raw one carries the lattice factor 1 + eps.
Shepard: reproduces a constant exactly.
"""

import numpy as np
import pytest
from conftest import make_set

from sph.core.operators import (corrected_gradient, laplacian, renormalisation_matrices, shepard_filter,
                                symmetric_divergence)

ROUND_OFF = 1e-11  # relative to the field's gradient scale; sums of O(50) terms of O(1/h)


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_gradient_of_linear_field_is_exact(dim, jitter):
    positions, volumes, smoothing_length, neighbours = make_set(dim, 0.1 if dim < 3 else 0.2, jitter)
    slope = np.array([1.5, -2.0, 0.7])[:dim]
    field = 3.0 + positions @ slope
    gradient = corrected_gradient(field, positions, volumes, neighbours, smoothing_length)
    assert np.max(np.abs(gradient - slope)) < ROUND_OFF * np.abs(slope).max() * 100


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_laplacian_of_quadratic_is_exact_on_regular_interior(dim):
    spacing = 0.1 if dim < 3 else 0.125
    positions, volumes, smoothing_length, neighbours = make_set(dim, spacing, upper=1.0 if dim < 3 else 1.0)
    coefficients = np.array([1.0, 2.5, -0.5])[:dim]
    field = 1.0 + positions @ np.array([0.3, -1.0, 2.0])[:dim] + (positions**2) @ coefficients + 0.8 * positions[:, 0] * (positions[:, -1] if dim > 1 else 0)
    exact = 2.0 * coefficients.sum()
    result = laplacian(field, positions, volumes, neighbours, smoothing_length)
    support = 2 * smoothing_length
    interior = np.all((positions > support) & (positions < 1.0 - support), axis=1)
    assert interior.sum() > 0
    assert np.max(np.abs(result[interior] - exact)) < 1e-9 * abs(exact)


def test_laplacian_with_uniform_conductivity_scales():
    positions, volumes, smoothing_length, neighbours = make_set(2, 0.05)
    field = np.sin(positions[:, 0]) * positions[:, 1]
    plain = laplacian(field, positions, volumes, neighbours, smoothing_length)
    scaled = laplacian(field, positions, volumes, neighbours, smoothing_length, conductivity=np.full(len(field), 3.0))
    assert np.allclose(scaled, 3.0 * plain, rtol=1e-12, atol=1e-12)


def test_renormalisation_is_identity_like_in_the_interior():
    positions, volumes, smoothing_length, neighbours = make_set(2, 0.05)
    matrices = renormalisation_matrices(positions, volumes, neighbours, smoothing_length)
    interior = np.all((positions > 0.2) & (positions < 0.8), axis=1)
    assert np.allclose(matrices[interior], np.eye(2), atol=2e-2)


def test_symmetric_divergence_conserves_momentum(rng):
    positions, volumes, smoothing_length, neighbours = make_set(2, 0.05, jitter=0.2)
    count = len(positions)
    densities = rng.uniform(1800, 2200, count)
    masses = densities * volumes
    stress = rng.normal(size=(count, 2, 2))
    stress = stress + stress.transpose(0, 2, 1)
    divergence = symmetric_divergence(stress, masses, densities, positions, neighbours, smoothing_length)
    force = (volumes[:, None] * divergence).sum(axis=0)
    assert np.max(np.abs(force)) < 1e-10 * np.abs(volumes[:, None] * divergence).sum()


def test_corrected_symmetric_divergence_conserves_momentum(rng):
    """With (M_i^-1 + M_j^-1) / 2 grad W on a jittered set (M far from the identity at the free edges), the
    pair forces stay antisymmetric: sum_i V_i (div sigma)_i = 0 to round-off."""
    positions, volumes, smoothing_length, neighbours = make_set(2, 0.05, jitter=0.2)
    count = len(positions)
    densities = rng.uniform(1800, 2200, count)
    masses = densities * volumes
    stress = rng.normal(size=(count, 2, 2))
    stress = stress + stress.transpose(0, 2, 1)
    matrices = renormalisation_matrices(positions, volumes, neighbours, smoothing_length)
    assert np.abs(matrices - np.eye(2)).max() > 0.3  # the correction is far from trivial here
    divergence = symmetric_divergence(stress, masses, densities, positions, neighbours, smoothing_length, matrices)
    force = (volumes[:, None] * divergence).sum(axis=0)
    assert np.max(np.abs(force)) < 1e-10 * np.abs(volumes[:, None] * divergence).sum()


@pytest.mark.parametrize("dim", [1, 2])
def test_corrected_symmetric_divergence_of_linear_stress_is_exact_on_regular_interior(dim):
    """A geostatic stress sigma_zz = gamma (z - 1), sigma_xx = K0 sigma_zz on a lattice of uniform density:
    div sigma = (0, gamma) to round-off at the particles a support away from the edges with the correction;
    the raw Eq. 72 gives (1 + eps) gamma, eps = 2.24 % (1D) and 1.05 % (2D) at h = 1.3 dx
    (docs/findings.md F7), whatever dx."""
    spacing = 0.05
    positions, volumes, smoothing_length, neighbours = make_set(dim, spacing)
    count = len(positions)
    densities = np.full(count, 2000.0)
    masses = densities * volumes
    gamma = 2000.0 * 9.81
    vertical = positions[:, dim - 1]
    stress = np.zeros((count, dim, dim))
    stress[:, dim - 1, dim - 1] = gamma * (vertical - 1.0)
    if dim == 2:
        stress[:, 0, 0] = 0.5 * gamma * (vertical - 1.0)
    matrices = renormalisation_matrices(positions, volumes, neighbours, smoothing_length)
    # two supports from the edges: every neighbour j of i has a full support, so M_j is the lattice value
    interior = np.all((positions > 4.0 * smoothing_length) & (positions < 1.0 - 4.0 * smoothing_length), axis=1)
    exact = np.zeros(dim)
    exact[dim - 1] = gamma
    corrected = symmetric_divergence(stress, masses, densities, positions, neighbours, smoothing_length, matrices)
    raw = symmetric_divergence(stress, masses, densities, positions, neighbours, smoothing_length)
    assert np.abs(corrected[interior] - exact).max() < 1e-10 * gamma
    eps = {1: 0.0224, 2: 0.0105}[dim]
    assert np.allclose(raw[interior, dim - 1] / gamma - 1.0, eps, atol=5e-4)


def test_shepard_keeps_constants_and_smooths():
    positions, volumes, smoothing_length, neighbours = make_set(2, 0.05, jitter=0.2)
    constant = np.full(len(positions), 4.2)
    assert np.allclose(shepard_filter(constant, positions, volumes, neighbours, smoothing_length), 4.2, rtol=1e-13)
    cells = np.floor(positions / 0.05).astype(int).sum(axis=1)
    checkerboard = np.where(cells % 2 == 0, 1.0, -1.0)
    smoothed = shepard_filter(checkerboard, positions, volumes, neighbours, smoothing_length)
    assert np.sqrt(np.mean(smoothed**2)) < 0.5
    tensor = np.tile(np.eye(2), (len(positions), 1, 1))
    assert shepard_filter(tensor, positions, volumes, neighbours, smoothing_length).shape == tensor.shape


def test_bad_field_shape_is_rejected():
    positions, volumes, smoothing_length, neighbours = make_set(1, 0.1)
    with pytest.raises(ValueError, match="field: expected shape"):
        corrected_gradient(np.zeros(3), positions, volumes, neighbours, smoothing_length)


def test_corrected_symmetric_divergence_refuses_an_asymmetric_matrix():
    positions, volumes, smoothing_length, neighbours = make_set(2, 0.1)
    count = len(positions)
    matrices = np.tile(np.array([[1.0, 0.2], [0.0, 1.0]]), (count, 1, 1))
    with pytest.raises(ValueError, match="renormalisation: must be symmetric"):
        symmetric_divergence(np.zeros((count, 2, 2)), np.ones(count), np.ones(count), positions, neighbours,
                             smoothing_length, matrices)

"""Shared fixtures: small particle sets."""

import numpy as np
import pytest

from sph.neighbours import build_neighbour_list, cell_sort_order
from sph.particles import apply_order, lattice


def make_set(dim, spacing, jitter=0.0, seed=0, ratio=1.3, upper=1.0):
    """A sorted lattice on [0, upper]^dim with its neighbour list: (positions, volumes, h, neighbours)."""
    positions, volumes = lattice([0.0] * dim, [upper] * dim, spacing, jitter, seed)
    smoothing_length = ratio * spacing
    order = cell_sort_order(positions, 2 * smoothing_length)
    positions, volumes = apply_order(order, positions, volumes)
    return positions, volumes, smoothing_length, build_neighbour_list(positions, smoothing_length, 0.1 * smoothing_length)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)

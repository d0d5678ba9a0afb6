"""Cell-list neighbour search against brute force, and the skin rebuild test."""

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from sph.core.neighbours import build_neighbour_list, cell_sort_order, needs_rebuild, rebuild_neighbour_list


def brute_force(positions, cutoff):
    distance = cdist(positions, positions)
    np.fill_diagonal(distance, np.inf)
    return [set(np.flatnonzero(row < cutoff)) for row in distance]


def as_sets(neighbours):
    return [set(neighbours.indices[i, : neighbours.counts[i]].tolist()) for i in range(len(neighbours.counts))]


@pytest.mark.parametrize("dim, count, smoothing_length", [(1, 400, 0.004), (2, 1500, 0.02), (3, 1500, 0.06)])
def test_matches_brute_force_on_random_sets(dim, count, smoothing_length, rng):
    positions = rng.uniform(0.0, 1.0, (count, dim))
    neighbours = build_neighbour_list(positions, smoothing_length, skin=0.1 * smoothing_length)
    assert as_sets(neighbours) == brute_force(positions, 2.1 * smoothing_length)


def test_row_width_grows_for_crowded_particles(rng):
    positions = rng.uniform(0.0, 0.01, (200, 2))  # all within one support
    neighbours = build_neighbour_list(positions, 0.05, width=4)
    assert np.all(neighbours.counts == 199)
    assert as_sets(neighbours) == brute_force(positions, 0.1)


def test_rebuild_only_after_half_the_skin(rng):
    positions = rng.uniform(0.0, 1.0, (500, 2))
    neighbours = build_neighbour_list(positions, 0.02, skin=0.01)
    moved = positions.copy()
    moved[7, 0] += 0.0049
    assert not needs_rebuild(neighbours, moved)
    moved[7, 0] += 0.0002
    assert needs_rebuild(neighbours, moved)
    rebuild_neighbour_list(neighbours, moved, 0.02)
    assert not needs_rebuild(neighbours, moved)
    assert as_sets(neighbours) == brute_force(moved, 0.05)


def test_list_stays_valid_within_the_skin(rng):
    """Every true neighbour of moved particles is in the list while displacements stay below skin/2."""
    positions = rng.uniform(0.0, 1.0, (800, 2))
    smoothing_length, skin = 0.02, 0.01
    neighbours = build_neighbour_list(positions, smoothing_length, skin)
    angle = rng.uniform(0, 2 * np.pi, len(positions))
    moved = positions + 0.0049 * np.column_stack([np.cos(angle), np.sin(angle)])
    listed = as_sets(neighbours)
    for i, true in enumerate(brute_force(moved, 2 * smoothing_length)):
        assert true <= listed[i]


def test_cell_sort_order_is_a_permutation(rng):
    positions = rng.uniform(0.0, 1.0, (1000, 2))
    order = cell_sort_order(positions, 0.05)
    assert np.array_equal(np.sort(order), np.arange(1000))


def test_bad_input_names_the_value():
    with pytest.raises(ValueError, match="smoothing_length = -1"):
        build_neighbour_list(np.zeros((3, 2)), -1.0)
    with pytest.raises(ValueError, match="shape"):
        build_neighbour_list(np.zeros((3, 4)), 1.0)

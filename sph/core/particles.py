"""Particle sets: regular and jittered lattices, and cell sorting of a whole state.

A particle set is plain arrays: positions (n, dim) in metres and volumes (n,)
in m^dim. Physics modules keep their per-particle fields as separate float64
arrays of the same length, so that :func:`apply_order` can reorder them all.
"""

import numpy as np


def lattice(lower, upper, spacing, jitter=0.0, seed=0):
    """Particles at cell centres of a box, optionally jittered.

    Parameters
    ----------
    lower, upper : sequence of float, corners of the box (m), one entry per dimension.
    spacing : float, particle spacing dx (m).
    jitter : float, each coordinate displaced by a uniform random amount in
        [-jitter * dx, +jitter * dx] (dimensionless, 0 <= jitter < 0.5).
    seed : int, seed of the random generator, so sets are reproducible.

    Returns
    -------
    positions : (n, dim) array (m); volumes : (n,) array, dx**dim (m^dim).
    """
    lower = np.atleast_1d(np.asarray(lower, dtype=np.float64))
    upper = np.atleast_1d(np.asarray(upper, dtype=np.float64))
    if lower.shape != upper.shape or lower.size not in (1, 2, 3):
        raise ValueError(f"lower, upper: need 1 to 3 matching coordinates, got {lower} and {upper}")
    if np.any(upper <= lower):
        raise ValueError(f"upper = {upper.tolist()}: must exceed lower = {lower.tolist()}")
    if not spacing > 0.0:
        raise ValueError(f"spacing = {spacing!r}: must be positive (m)")
    if not 0.0 <= jitter < 0.5:
        raise ValueError(f"jitter = {jitter!r}: must lie in [0, 0.5)")
    counts = np.maximum(np.rint((upper - lower) / spacing).astype(int), 1)
    axes = [lower[d] + (np.arange(counts[d]) + 0.5) * spacing for d in range(lower.size)]
    grids = np.meshgrid(*axes, indexing="ij")
    positions = np.stack([g.ravel(order="F") for g in grids], axis=1)
    if jitter > 0.0:
        rng = np.random.default_rng(seed)
        positions += rng.uniform(-jitter * spacing, jitter * spacing, size=positions.shape)
    volumes = np.full(positions.shape[0], spacing ** lower.size)
    return np.ascontiguousarray(positions), volumes


def apply_order(order, *arrays):
    """Reorder every per-particle array by ``order`` (from :func:`sph.core.neighbours.cell_sort_order`)."""
    return tuple(np.ascontiguousarray(a[order]) for a in arrays)

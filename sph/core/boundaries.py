"""Boundary particles of a box: ghost layers for the hydraulic boundary conditions.

A regular lattice of cell-centred particles fills the box; every face gets
``layers = ceil((2 h + skin) / dx)`` layers of ghost particles outside it, so
that every soil particle sees a full kernel support. A ghost is the image of
an interior *mirror* particle reflected across each face it lies beyond, and
carries a total head set from its mirror every step (``sph.solvers.seepage``):

* impervious face: ``H_g = H_m`` (zero normal gradient, no flow);
* prescribed inflow flux ``q`` (m/s, positive into the soil): ``H_g = H_m +
  (q / k_m) d``, ``d`` the ghost-mirror distance, so that ``k dH/dn = q``;
* prescribed pressure head ``h_D`` (m) on the face: ``H_g = 2 H_D - H_m`` with
  ``H_D = h_D + z_face``: the head halfway between ghost and mirror, on the
  face, is ``H_D`` to second order.

Faces are named by axis, the last axis being vertical (z, upwards):
1D ``bottom``/``top``; 2D ``left``/``right`` (x) and ``bottom``/``top`` (z);
3D adds ``front``/``back`` (y).
"""

from dataclasses import dataclass

import numpy as np

#: Face names per dimension, (low side, high side) for each axis in order.
FACES = {
    1: (("bottom", "top"),),
    2: (("left", "right"), ("bottom", "top")),
    3: (("left", "right"), ("front", "back"), ("bottom", "top")),
}

IMPERVIOUS, FLUX, HEAD = 0, 1, 2
CONDITION_CODES = {"impervious": IMPERVIOUS, "flux": FLUX, "head": HEAD}


@dataclass(frozen=True)
class FaceCondition:
    """A hydraulic condition on one face: kind "impervious", "flux" (value m/s into the soil) or "head" (value m)."""

    kind: str
    value: float = 0.0

    def __post_init__(self):
        if self.kind not in CONDITION_CODES:
            raise ValueError(f"kind = {self.kind!r}: use one of {', '.join(CONDITION_CODES)}")


@dataclass
class GhostLattice:
    """Particles of a box with ghost layers.

    positions (n, dim) m, volumes (n,) m^dim, is_ghost (n,) bool; for the
    ghosts (in the order of ``ghosts``): mirror index, and per axis the
    condition code (-1 where the ghost is not beyond that axis' faces), the
    condition value and the ghost-mirror distance (m); face_area (m^(dim-1))
    of each face and, per ghost, the face (index into ``face_names``) it is
    counted against in the water balance.
    """

    positions: np.ndarray
    volumes: np.ndarray
    is_ghost: np.ndarray
    ghosts: np.ndarray
    mirror: np.ndarray
    codes: np.ndarray
    values: np.ndarray
    distances: np.ndarray
    face_names: tuple
    face_of_ghost: np.ndarray
    face_area: np.ndarray


def box_with_ghosts(lower, upper, spacing, smoothing_length, skin, conditions):
    """Regular lattice in the box [lower, upper] plus ghost layers for ``conditions``.

    ``conditions`` maps face names (see :data:`FACES`) to :class:`FaceCondition`;
    a face not named is impervious.
    """
    lower = np.asarray(lower, dtype=np.float64)
    upper = np.asarray(upper, dtype=np.float64)
    dim = lower.size
    names = [name for pair in FACES[dim] for name in pair]
    unknown = sorted(set(conditions) - set(names))
    if unknown:
        raise ValueError(f"boundary faces {unknown}: a {dim}D box has {', '.join(names)}")
    counts = np.rint((upper - lower) / spacing).astype(int)
    if np.any(counts < 1) or not np.allclose(counts * spacing, upper - lower, rtol=1e-9):
        raise ValueError(f"spacing = {spacing!r}: must divide the box {lower.tolist()} - {upper.tolist()} evenly")
    layers = int(np.ceil((2.0 * smoothing_length + skin) / spacing - 1e-9))
    if np.any(counts < layers):
        raise ValueError(f"spacing = {spacing!r}: the box {lower.tolist()} - {upper.tolist()} must be at least "
                         f"{layers} particles across on every axis to mirror {layers} ghost layers "
                         f"(it has {counts.tolist()})")
    ranges = [np.arange(-layers, counts[a] + layers) for a in range(dim)]
    grid = np.stack([g.ravel(order="F") for g in np.meshgrid(*ranges, indexing="ij")], axis=1)
    beyond_low = grid < 0
    beyond_high = grid >= counts
    is_ghost = np.any(beyond_low | beyond_high, axis=1)
    positions = lower + (grid + 0.5) * spacing
    mirror_grid = np.where(beyond_low, -1 - grid, np.where(beyond_high, 2 * counts - 1 - grid, grid))
    strides = np.cumprod(np.concatenate([[1], counts[:-1]]))
    interior_number = (mirror_grid * strides).sum(axis=1)  # number of the mirror among interior particles
    # interior particles are numbered in Fortran order like interior_number
    order_of_interior = np.empty(counts.prod(), dtype=np.int64)
    interior_grid = grid[~is_ghost]
    order_of_interior[(interior_grid * strides).sum(axis=1)] = np.flatnonzero(~is_ghost)
    ghosts = np.flatnonzero(is_ghost)
    mirror = order_of_interior[interior_number[ghosts]]
    codes = np.full((ghosts.size, dim), -1, dtype=np.int64)
    values = np.zeros((ghosts.size, dim))
    distances = np.zeros((ghosts.size, dim))
    face_of_ghost = np.full(ghosts.size, -1, dtype=np.int64)
    face_area = np.zeros(len(names))
    for axis in range(dim):
        others = [a for a in range(dim) if a != axis]
        area = float(np.prod((upper - lower)[others])) if others else 1.0
        for side, (mask, face_coordinate) in enumerate(
            ((beyond_low[ghosts, axis], lower[axis]), (beyond_high[ghosts, axis], upper[axis]))
        ):
            name = FACES[dim][axis][side]
            face_index = names.index(name)
            face_area[face_index] = area
            condition = conditions.get(name, FaceCondition("impervious"))
            codes[mask, axis] = CONDITION_CODES[condition.kind]
            if condition.kind == "head":
                # total head on the face: pressure head plus the elevation of the face point
                vertical = positions[ghosts[mask], dim - 1].copy()
                if axis == dim - 1:
                    vertical[:] = face_coordinate
                values[mask, axis] = condition.value + vertical
            else:
                values[mask, axis] = condition.value
            distances[mask, axis] = np.abs(positions[ghosts[mask], axis] - positions[mirror[mask], axis])
            unassigned = mask & (face_of_ghost < 0)
            face_of_ghost[unassigned] = face_index
    volumes = np.full(len(positions), spacing**dim)
    return GhostLattice(
        positions, volumes, is_ghost, ghosts, mirror, codes, values, distances, tuple(names), face_of_ghost, face_area
    )


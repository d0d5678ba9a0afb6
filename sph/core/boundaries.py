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

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from sph.core.jit import inlined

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


def box_with_ghosts(lower, upper, spacing, smoothing_length, skin, conditions, free_faces=()):
    """Regular lattice in the box [lower, upper] plus ghost layers for ``conditions``.

    ``conditions`` maps face names (see :data:`FACES`) to :class:`FaceCondition`;
    a face not named is impervious. ``free_faces``: faces with no ghosts at all (a free surface, whose
    particles see a truncated support); a ghost beyond a free face and another face is left out too; a free face is
    impervious (no other hydraulic condition may be named on it).
    """
    lower = np.asarray(lower, dtype=np.float64)
    upper = np.asarray(upper, dtype=np.float64)
    dim = lower.size
    names = [name for pair in FACES[dim] for name in pair]
    unknown = sorted(set(conditions) - set(names))
    if unknown:
        raise ValueError(f"boundary faces {unknown}: a {dim}D box has {', '.join(names)}")
    unknown = sorted(set(free_faces) - set(names))
    if unknown:
        raise ValueError(f"free faces {unknown}: a {dim}D box has {', '.join(names)}")
    conditioned = sorted(face for face in set(free_faces) & set(conditions) if conditions[face].kind != "impervious")
    if conditioned:
        raise ValueError(f"boundary faces {conditioned}: a free face is impervious, with no ghosts to carry "
                         f"another hydraulic condition")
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
    kept = np.ones(grid.shape[0], dtype=bool)
    for name in free_faces:
        axis, side = next((a, pair.index(name)) for a, pair in enumerate(FACES[dim]) if name in pair)
        kept &= ~(beyond_high[:, axis] if side else beyond_low[:, axis])
    grid, beyond_low, beyond_high = grid[kept], beyond_low[kept], beyond_high[kept]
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



def keep_soil(lattice, keep):
    """The :class:`GhostLattice` of ``lattice`` with only the soil particles where ``keep`` (a bool per soil
    particle, in the order of the soil particles) and the ghosts whose mirrors are kept: a body cut out of the
    box (a ground surface, docs/decisions.md D70). Where the cut runs, the particles see a truncated support
    (a free surface)."""
    soil = np.flatnonzero(~lattice.is_ghost)
    keep = np.asarray(keep, dtype=bool)
    if keep.shape != soil.shape:
        raise ValueError(f"keep: one entry per soil particle ({soil.size}), got shape {keep.shape}")
    if not keep.any():
        raise ValueError("keep: no soil particle left")
    retained = np.ones(lattice.positions.shape[0], dtype=bool)
    retained[soil[~keep]] = False
    ghost_kept = retained[lattice.mirror]
    retained[lattice.ghosts[~ghost_kept]] = False
    new_index = np.cumsum(retained) - 1
    ghosts = new_index[lattice.ghosts[ghost_kept]]
    return GhostLattice(
        lattice.positions[retained], lattice.volumes[retained], lattice.is_ghost[retained], ghosts,
        new_index[lattice.mirror[ghost_kept]], lattice.codes[ghost_kept], lattice.values[ghost_kept],
        lattice.distances[ghost_kept], lattice.face_names, lattice.face_of_ghost[ghost_kept], lattice.face_area)


@inlined
def head_face_ghost(face_total_head, total_head):
    """The ghost rule of a prescribed-head face: H_g = 2 H_D - H (m), ``face_total_head`` H_D the total head
    on the face (m, pressure head plus the face point's elevation, as in ``GhostLattice.values``) and
    ``total_head`` H the mirror's (or, beyond two faces, the value reflected across the other): the head
    halfway between them, on the face, is H_D to second order."""
    return 2.0 * face_total_head - total_head


#: The affine ghost heads of :func:`affine_ghost_maps`: slot_of (the soil slot of each particle, -1 for a
#: ghost), mirror_of (the soil slot of each ghost's mirror, -1 for a soil particle) and ghost_scale s (-).
AffineGhostMap = namedtuple("AffineGhostMap", ["slot_of", "mirror_of", "ghost_scale"])


def affine_ghost_maps(count, interior, ghosts, mirror, codes):
    """The ghost head rules of the implicit heads, affine in the mirror's: H_g = s_g H_m + t_g.

    Beyond impervious and flux faces s_g = 1, beyond each head face the sign flips
    (:func:`head_face_ghost`), so s_g = (-1)^(number of head faces the ghost lies beyond). ``count`` the
    number of particles, ``interior`` the indices of the soil particles, ``ghosts``, ``mirror`` and
    ``codes`` (ghosts, dim) as in :class:`GhostLattice` (or a stage's codes). Returns the
    :class:`AffineGhostMap` ``(slot_of, mirror_of, ghost_scale)``, each (count,): the soil slot of each
    particle (-1 for a ghost), the soil slot of each ghost's mirror (-1 for a soil particle) and s (1 for a
    soil particle). Raises ValueError where a ghost
    mirrors another ghost.
    """
    slot_of = np.full(count, -1, dtype=np.int64)
    slot_of[interior] = np.arange(interior.size)
    if np.any(slot_of[mirror] < 0):
        raise ValueError("a ghost mirrors another ghost: the implicit head needs soil-particle mirrors")
    mirror_of = np.full(count, -1, dtype=np.int64)
    mirror_of[ghosts] = slot_of[mirror]
    ghost_scale = np.ones(count)
    ghost_scale[ghosts] = (-1.0) ** np.sum(codes == HEAD, axis=1)
    return AffineGhostMap(slot_of, mirror_of, ghost_scale)


def inflow_ghosts(lattice, interior, inflow_concentration, key="inflow_concentration"):
    """The ghosts that take a prescribed concentration, from the faces of ``inflow_concentration``.

    ``lattice`` a :class:`GhostLattice`, ``interior`` the indices of its soil particles,
    ``inflow_concentration`` a dict face name -> C (-) of the water entering there; ``key`` names the
    setting in the error raised for a face the box does not have. A ghost beyond such a face on any axis
    takes its value (the last face named wins where a ghost lies beyond two). Returns ``(prescribed,
    concentration)``, (ghosts,) bool and (ghosts,) float in the order of ``lattice.ghosts``, for
    :func:`refresh_ghost_concentration`.
    """
    prescribed = np.zeros(lattice.ghosts.size, dtype=np.bool_)
    concentration = np.zeros(lattice.ghosts.size)
    unknown = sorted(set(inflow_concentration) - set(lattice.face_names))
    if unknown:
        raise ValueError(f"{key} faces {unknown}: this box has {', '.join(lattice.face_names)}")
    for name, value in inflow_concentration.items():
        axis, side = divmod(lattice.face_names.index(name), 2)
        coordinate = lattice.positions[lattice.ghosts, axis]
        bounds = lattice.positions[interior, axis]
        beyond = coordinate > bounds.max() if side else coordinate < bounds.min()
        prescribed |= beyond
        concentration[beyond] = value
    return prescribed, concentration


@inlined
def refresh_ghost_concentration(concentration, ghosts, mirror, ghost_concentration, ghost_prescribed):
    """The ghost rule of the fines concentration: C_g = C_face where the face prescribes an inflow
    concentration (``ghost_prescribed[g]``, value ``ghost_concentration[g]``, -), else C_g = C_m of the
    ghost's mirror (free outflow, zero normal gradient). Writes ``concentration`` (n,) at ``ghosts`` in place;
    the arrays of the ghosts from :func:`inflow_ghosts`."""
    for g in range(ghosts.shape[0]):
        concentration[ghosts[g]] = ghost_concentration[g] if ghost_prescribed[g] else concentration[mirror[g]]

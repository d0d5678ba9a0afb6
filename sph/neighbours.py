"""Cell-list neighbour search with a skin (Verlet list).

Particles are binned into cubic cells of edge ``cutoff = 2 h + skin``; every
particle gathers, from its own and the adjacent cells, the particles closer
than ``cutoff``. The list stays valid while no particle has moved farther than
``skin / 2`` since it was built (two particles then approach by at most
``skin``), so :func:`needs_rebuild` tells the time loop when to build again.

The list is stored padded: ``indices[i, :counts[i]]`` are the neighbours of
``i`` (itself excluded), in the order of the sorted cells. Each particle
writes only its own row, so the parallel build has no data race. When a row
would overflow, the width grows and the build is repeated once.

Positions are ``(n, dim)`` float64 arrays with ``dim`` 1, 2 or 3; the cell grid
is always three-dimensional with one cell along the missing axes, so one code
path serves every dimension.
"""

from dataclasses import dataclass

import numpy as np

from sph._jit import parallel, prange, serial

_INITIAL_WIDTH = 32


@dataclass
class NeighbourList:
    """Neighbour list of a particle set.

    Attributes
    ----------
    indices : (n, width) int32 array, neighbour ``j`` of particle ``i`` in ``indices[i, :counts[i]]``.
    counts : (n,) int32 array, the number of neighbours of each particle.
    reference_positions : (n, dim) float64 array, positions at the build (m).
    cutoff : float, search radius 2 h + skin (m).
    skin : float, extra search distance (m).
    """

    indices: np.ndarray
    counts: np.ndarray
    reference_positions: np.ndarray
    cutoff: float
    skin: float

    @property
    def pair_count(self):
        """Number of stored (ordered) pairs."""
        return int(self.counts.sum())

    @property
    def nbytes(self):
        """Memory held by the list (bytes)."""
        return self.indices.nbytes + self.counts.nbytes + self.reference_positions.nbytes


@serial
def _cell_coordinates(positions, origin, cell_size, shape):
    count = positions.shape[0]
    dim = positions.shape[1]
    coords = np.zeros((count, 3), dtype=np.int64)
    for i in range(count):
        for axis in range(dim):
            c = int((positions[i, axis] - origin[axis]) / cell_size)
            if c < 0:
                c = 0
            elif c >= shape[axis]:
                c = shape[axis] - 1
            coords[i, axis] = c
    return coords


@serial
def _bin_particles(coords, shape):
    """Counting sort of particles by linear cell index: (cell_start, cell_particles)."""
    count = coords.shape[0]
    cell_count = shape[0] * shape[1] * shape[2]
    cell_start = np.zeros(cell_count + 1, dtype=np.int64)
    linear = np.empty(count, dtype=np.int64)
    for i in range(count):
        cell = (coords[i, 2] * shape[1] + coords[i, 1]) * shape[0] + coords[i, 0]
        linear[i] = cell
        cell_start[cell + 1] += 1
    for cell in range(cell_count):
        cell_start[cell + 1] += cell_start[cell]
    fill = cell_start[:-1].copy()
    cell_particles = np.empty(count, dtype=np.int64)
    for i in range(count):
        cell = linear[i]
        cell_particles[fill[cell]] = i
        fill[cell] += 1
    return cell_start, cell_particles


@parallel
def _gather(positions, coords, shape, cell_start, cell_particles, cutoff, indices, counts):
    count = positions.shape[0]
    dim = positions.shape[1]
    width = indices.shape[1]
    cutoff_squared = cutoff * cutoff
    reach_y = 1 if shape[1] > 1 else 0
    reach_z = 1 if shape[2] > 1 else 0
    for i in prange(count):
        found = 0
        for dz in range(-reach_z, reach_z + 1):
            cz = coords[i, 2] + dz
            if cz < 0 or cz >= shape[2]:
                continue
            for dy in range(-reach_y, reach_y + 1):
                cy = coords[i, 1] + dy
                if cy < 0 or cy >= shape[1]:
                    continue
                for dx in range(-1, 2):
                    cx = coords[i, 0] + dx
                    if cx < 0 or cx >= shape[0]:
                        continue
                    cell = (cz * shape[1] + cy) * shape[0] + cx
                    for slot in range(cell_start[cell], cell_start[cell + 1]):
                        j = cell_particles[slot]
                        if j == i:
                            continue
                        distance_squared = 0.0
                        for axis in range(dim):
                            delta = positions[i, axis] - positions[j, axis]
                            distance_squared += delta * delta
                        if distance_squared < cutoff_squared:
                            if found < width:
                                indices[i, found] = j
                            found += 1
        counts[i] = found


def _grid(positions, cutoff):
    dim = positions.shape[1]
    low = positions.min(axis=0)
    high = positions.max(axis=0)
    origin = np.zeros(3)
    origin[:dim] = low
    shape = np.ones(3, dtype=np.int64)
    shape[:dim] = np.floor((high - low) / cutoff).astype(np.int64) + 1
    return origin, shape


def build_neighbour_list(positions, smoothing_length, skin=0.0, width=None):
    """Build the neighbour list of ``positions`` ((n, dim) array, m).

    ``smoothing_length`` and ``skin`` are in metres; the search radius is
    ``2 * smoothing_length + skin``. ``width`` is the initial row width (grown
    automatically when a particle has more neighbours).
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] not in (1, 2, 3):
        raise ValueError(f"positions: expected an (n, dim) array with dim 1-3, got shape {positions.shape}")
    if not smoothing_length > 0.0:
        raise ValueError(f"smoothing_length = {smoothing_length!r}: must be positive (m)")
    if not skin >= 0.0:
        raise ValueError(f"skin = {skin!r}: must be non-negative (m)")
    cutoff = 2.0 * smoothing_length + skin
    origin, shape = _grid(positions, cutoff)
    coords = _cell_coordinates(positions, origin, cutoff, shape)
    cell_start, cell_particles = _bin_particles(coords, shape)
    width = _INITIAL_WIDTH if width is None else int(width)
    counts = np.zeros(positions.shape[0], dtype=np.int32)
    while True:
        indices = np.full((positions.shape[0], width), -1, dtype=np.int32)
        _gather(positions, coords, shape, cell_start, cell_particles, cutoff, indices, counts)
        largest = int(counts.max()) if counts.size else 0
        if largest <= width:
            break
        width = int(np.ceil(1.25 * largest))
    return NeighbourList(indices, counts, positions.copy(), cutoff, skin)


def rebuild_neighbour_list(neighbours, positions, smoothing_length):
    """Rebuild ``neighbours`` in place for new ``positions``, reusing its row width."""
    fresh = build_neighbour_list(positions, smoothing_length, neighbours.skin, neighbours.indices.shape[1])
    neighbours.indices = fresh.indices
    neighbours.counts = fresh.counts
    neighbours.reference_positions = fresh.reference_positions
    neighbours.cutoff = fresh.cutoff
    return neighbours


@serial
def max_displacement(positions, reference_positions):
    """Largest distance (m) any particle has moved since ``reference_positions``."""
    largest = 0.0
    for i in range(positions.shape[0]):
        distance_squared = 0.0
        for axis in range(positions.shape[1]):
            delta = positions[i, axis] - reference_positions[i, axis]
            distance_squared += delta * delta
        if distance_squared > largest:
            largest = distance_squared
    return np.sqrt(largest)


def needs_rebuild(neighbours, positions):
    """True when a particle has moved farther than half the skin since the build."""
    return max_displacement(positions, neighbours.reference_positions) > 0.5 * neighbours.skin


def cell_sort_order(positions, cell_size):
    """Permutation that orders particles by cell (x fastest), for memory locality.

    Apply it to every per-particle array: ``positions[order]`` and so on.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    if not cell_size > 0.0:
        raise ValueError(f"cell_size = {cell_size!r}: must be positive (m)")
    origin, shape = _grid(positions, cell_size)
    coords = _cell_coordinates(positions, origin, cell_size, shape)
    _, cell_particles = _bin_particles(coords, shape)
    return cell_particles

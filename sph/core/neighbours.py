"""Cell-list neighbour search with a skin (Verlet list).

Particles are binned into cubic cells of edge ``cutoff / 2`` (``cutoff = 2 h +
skin``); every particle gathers, from the cells within two of its own, the particles closer
than ``cutoff``. The list stays valid while no particle has moved farther than
``skin / 2`` since it was built (two particles then approach by at most
``skin``), so :func:`needs_rebuild` tells the time loop when to build again.
A search refuses positions that are not finite or spread over more than
:data:`MAX_GRID_CELLS` cells (a blown-up particle set).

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

from sph.core.jit import inlined, parallel, prange, serial

_INITIAL_WIDTH = 32
#: The most cells the grid of a search may have. A particle set spread wider has blown up (a particle flung
#: away at a huge but finite speed); its cell counts would overflow int64 in the compiled binning and index
#: outside its arrays (a segmentation fault), so the search refuses it (:func:`_checked_grid`).
MAX_GRID_CELLS = 2**31
#: Cells per search radius: cells of edge cutoff/2 and a stencil of two cells
#: each way scan about 30 % fewer candidates in 2D than cells of edge cutoff.
_CELLS_PER_CUTOFF = 2


@dataclass
class NeighbourList:
    """Neighbour list of a particle set.

    Attributes
    ----------
    indices : (n, width + 1) int32 array, neighbour ``j`` of particle ``i`` in
        ``indices[i, :counts[i]]``; the last column is scratch space.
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


@inlined
def neighbour_at(indices, i, slot):
    """Neighbour ``slot`` of particle ``i``, ``indices[i, slot]``, as an unsigned integer: for indexing only.

    numba indexes an array with a signed integer through a test for a negative (wrap-around) index, one
    test and a few integer operations per load of a neighbour's field; in a pair loop that loads eight
    fields these take more instructions than the arithmetic. An unsigned index has no such test
    (docs/decisions.md D45). Mixed with a signed integer in arithmetic, numba gives a float: use the result to index
    arrays, not to compute.
    """
    return np.uint64(indices[i, slot])


@parallel
def _cell_coordinates(positions, origin, cell_size, shape):
    count = positions.shape[0]
    dim = positions.shape[1]
    coords = np.zeros((count, 3), dtype=np.int64)
    for i in prange(count):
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
def _sorted_coordinates(positions, cell_particles):
    """Coordinates copied into cell order, padded to three axes, for streaming access."""
    count = positions.shape[0]
    dim = positions.shape[1]
    sorted_xyz = np.zeros((3, count))
    for slot in prange(count):
        i = cell_particles[slot]
        for axis in range(dim):
            sorted_xyz[axis, slot] = positions[i, axis]
    return sorted_xyz


@parallel
def _inverse_permutation(order):
    inverse = np.empty_like(order)
    for slot in prange(order.shape[0]):
        inverse[order[slot]] = slot
    return inverse


@parallel
def _gather(positions, coords, shape, cell_start, cell_particles, slot_of, sorted_xyz, cutoff, indices, counts):
    count = positions.shape[0]
    dim = positions.shape[1]
    width = indices.shape[1] - 1
    cutoff_squared = cutoff * cutoff
    reach = _CELLS_PER_CUTOFF
    reach_y = reach if shape[1] > 1 else 0
    reach_z = reach if shape[2] > 1 else 0
    xs = sorted_xyz[0]
    ys = sorted_xyz[1]
    zs = sorted_xyz[2]
    for i in prange(count):
        xi = positions[i, 0]
        yi = positions[i, 1] if dim > 1 else 0.0
        zi = positions[i, 2] if dim > 2 else 0.0
        own_slot = slot_of[i]
        found = 0
        for dz in range(-reach_z, reach_z + 1):
            cz = coords[i, 2] + dz
            if cz < 0 or cz >= shape[2]:
                continue
            for dy in range(-reach_y, reach_y + 1):
                cy = coords[i, 1] + dy
                if cy < 0 or cy >= shape[1]:
                    continue
                # the three cells along x are contiguous in the sorted order
                cx_low = max(coords[i, 0] - reach, 0)
                cx_high = min(coords[i, 0] + reach, shape[0] - 1)
                row = (cz * shape[1] + cy) * shape[0]
                # branch-free: always write, advance only on a hit; the last
                # column is scratch space for rows that overflow
                first = cell_start[row + cx_low]
                last = cell_start[row + cx_high + 1]
                if dim == 3:
                    for slot in range(first, last):
                        ddx = xs[slot] - xi
                        ddy = ys[slot] - yi
                        ddz = zs[slot] - zi
                        indices[i, min(found, width)] = cell_particles[slot]
                        found += (ddx * ddx + ddy * ddy + ddz * ddz < cutoff_squared) & (slot != own_slot)
                else:
                    for slot in range(first, last):
                        ddx = xs[slot] - xi
                        ddy = ys[slot] - yi
                        indices[i, min(found, width)] = cell_particles[slot]
                        found += (ddx * ddx + ddy * ddy < cutoff_squared) & (slot != own_slot)
        counts[i] = found


@serial
def _grid(positions, cutoff):
    """Origin and cell counts (padded to three axes) of a grid of cells of edge ``cutoff``."""
    dim = positions.shape[1]
    origin = np.zeros(3)
    shape = np.ones(3, dtype=np.int64)
    for axis in range(dim):
        low = positions[0, axis]
        high = positions[0, axis]
        for i in range(positions.shape[0]):
            low = min(low, positions[i, axis])
            high = max(high, positions[i, axis])
        origin[axis] = low
        shape[axis] = int(np.floor((high - low) / cutoff)) + 1
    return origin, shape


def _checked_grid(positions, cell_size):
    """:func:`_grid` of ``positions`` ((n, dim), m) for cells of edge ``cell_size`` (m), after checking that the
    positions are finite (FloatingPointError) and that the grid has at most MAX_GRID_CELLS cells (ValueError):
    a NaN or inf would be binned into an edge cell and miss its neighbours, a set spread too wide would
    overflow the cell count."""
    finite = np.isfinite(positions).all(axis=1)
    if not finite.all():
        bad = int(np.flatnonzero(~finite)[0])
        raise FloatingPointError(f"positions: particle {bad} at {positions[bad].tolist()} m is not finite: no "
                                 f"neighbour search")
    if positions.shape[0]:
        extent = positions.max(axis=0) - positions.min(axis=0)
        cells = float(np.prod(np.floor(extent / cell_size) + 1.0))
        if not cells <= MAX_GRID_CELLS:
            raise ValueError(f"positions spread over {extent.tolist()} m: {cells:.3g} cells of {cell_size:.3g} m, "
                             f"more than {MAX_GRID_CELLS}: the particle set has blown up")
    return _grid(positions, cell_size)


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
    width = _INITIAL_WIDTH if width is None else int(width)
    neighbours = NeighbourList(
        np.empty((positions.shape[0], width + 1), dtype=np.int32),
        np.zeros(positions.shape[0], dtype=np.int32),
        positions.copy(),
        2.0 * smoothing_length + skin,
        float(skin),
    )
    return rebuild_neighbour_list(neighbours, positions, smoothing_length)


def rebuild_neighbour_list(neighbours, positions, smoothing_length):
    """Rebuild ``neighbours`` in place for new ``positions`` (same particle count).

    The arrays are reused, and the row width grows only when a particle has
    more neighbours than fit. Returns ``neighbours``.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    if positions.shape != neighbours.reference_positions.shape:
        raise ValueError(
            f"positions: shape {positions.shape} differs from the list's {neighbours.reference_positions.shape}"
        )
    cutoff = 2.0 * smoothing_length + neighbours.skin
    cell_size = cutoff / _CELLS_PER_CUTOFF
    origin, shape = _checked_grid(positions, cell_size)
    coords = _cell_coordinates(positions, origin, cell_size, shape)
    cell_start, cell_particles = _bin_particles(coords, shape)
    sorted_xyz = _sorted_coordinates(positions, cell_particles)
    slot_of = _inverse_permutation(cell_particles)
    while True:
        _gather(
            positions, coords, shape, cell_start, cell_particles, slot_of, sorted_xyz, cutoff,
            neighbours.indices, neighbours.counts,
        )
        largest = int(neighbours.counts.max()) if neighbours.counts.size else 0
        if largest <= neighbours.indices.shape[1] - 1:
            break
        width = int(np.ceil(1.25 * largest))
        neighbours.indices = np.empty((positions.shape[0], width + 1), dtype=np.int32)
    neighbours.reference_positions[:] = positions
    neighbours.cutoff = cutoff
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
    origin, shape = _checked_grid(positions, cell_size)
    coords = _cell_coordinates(positions, origin, cell_size, shape)
    _, cell_particles = _bin_particles(coords, shape)
    return cell_particles

r"""SPH differential operators on a particle set (paper Sec. 3.1 and 3.4.2).

All operators gather over the neighbour list of :mod:`sph.neighbours`; each
particle writes only its own result, so the parallel drivers are race-free.
Notation: :math:`\mathbf{x}_{ji} = \mathbf{x}_j - \mathbf{x}_i`,
:math:`f_{ji} = f_j - f_i`, :math:`V_j` the particle volume (m^dim) and
:math:`\nabla_i W_{ij}` the kernel gradient of :mod:`sph.kernels`.

Renormalisation matrix and corrected gradient (Eq. 71)
    .. math::
        M_i^{ab} = \sum_j V_j\, \nabla_i^a W_{ij}\, x_{ji}^b, \qquad
        \hat\nabla_i W_{ij} = M_i^{-1} \nabla_i W_{ij}, \qquad
        \nabla f_i = \sum_j V_j f_{ji}\, \hat\nabla_i W_{ij}.

    With this index order the gradient of any linear field is exact on any
    particle set (the paper prints the inverse of the transpose,
    :math:`[\sum_j V_j x^m_{ji} \nabla^n_i W_{ij}]^{-1}`, applied as
    :math:`L^{mn}\nabla^n W`, which is exact only where :math:`M` is
    symmetric). Where :math:`M_i` is singular (a particle with too few
    neighbours to span the space) the uncorrected gradient is used.

Symmetric divergence (Eq. 72), conserving linear momentum pairwise
    .. math::
        (\nabla\cdot\boldsymbol\sigma)_i = \rho_i \sum_j m_j
        \left(\frac{\boldsymbol\sigma_i}{\rho_i^2} + \frac{\boldsymbol\sigma_j}{\rho_j^2}\right)
        \cdot \nabla_i W_{ij}.

Corrected Laplacian (Eq. 73), with a pairwise coefficient
    .. math::
        \nabla\cdot(k\nabla f)_i = \frac{d}{K_i}\Big[\sum_j V_j k_{ij} f_{ji} F_{ij}
        - \Big(\sum_j V_j k_{ij} f_{ji} \hat\nabla_i W_{ij}\Big)\cdot
          \sum_j V_j \mathbf{x}_{ji} F_{ij}\Big],
        \quad F_{ij} = \frac{\mathbf{x}_{ji}\cdot\nabla_i W_{ij}}{|\mathbf{x}_{ji}|^2},
        \quad K_i = \tfrac12 \sum_j V_j |\mathbf{x}_{ji}|^2 F_{ij},

    :math:`k_{ij} = 2 k_i k_j / (k_i + k_j)` (harmonic mean, as in Eq. 80) and
    :math:`d` the dimension. The paper writes :math:`2/K_{ij}`, which is the
    2D case of :math:`d/K_i`: on a full isotropic support
    :math:`\sum_j V_j x^a_{ji} x^b_{ji} F_{ij} = 2K_i\,\delta^{ab}/d`, so only
    :math:`d/K_i` reproduces :math:`\nabla^2 f` in 1D and 3D as well.

Shepard regularisation (Eqs. 87, 88, 91)
    .. math:: f_i^{new} = \frac{\sum_j V_j f_j W_{ij}}{\sum_j V_j W_{ij}},
    the sums including the particle itself.
"""

import numpy as np

from sph._jit import parallel, prange, serial
from sph.kernels import gradient_factor, kernel_value
from sph.neighbours import NeighbourList

#: Relative size of det(M) below which the renormalisation is not applied.
SINGULAR_DETERMINANT = 1.0e-8


# --------------------------------------------------------------------------
# serial kernels: one particle
# --------------------------------------------------------------------------


@serial
def _invert_small(matrix, dim, inverse):
    """Invert a dim x dim matrix in place into ``inverse``; False if singular."""
    if dim == 1:
        det = matrix[0, 0]
        if abs(det) < SINGULAR_DETERMINANT:
            return False
        inverse[0, 0] = 1.0 / det
        return True
    if dim == 2:
        det = matrix[0, 0] * matrix[1, 1] - matrix[0, 1] * matrix[1, 0]
        if abs(det) < SINGULAR_DETERMINANT:
            return False
        inverse[0, 0] = matrix[1, 1] / det
        inverse[0, 1] = -matrix[0, 1] / det
        inverse[1, 0] = -matrix[1, 0] / det
        inverse[1, 1] = matrix[0, 0] / det
        return True
    a, b, c = matrix[0, 0], matrix[0, 1], matrix[0, 2]
    d, e, f = matrix[1, 0], matrix[1, 1], matrix[1, 2]
    g, h, k = matrix[2, 0], matrix[2, 1], matrix[2, 2]
    cof00 = e * k - f * h
    cof01 = -(d * k - f * g)
    cof02 = d * h - e * g
    det = a * cof00 + b * cof01 + c * cof02
    if abs(det) < SINGULAR_DETERMINANT:
        return False
    inverse[0, 0] = cof00 / det
    inverse[1, 0] = cof01 / det
    inverse[2, 0] = cof02 / det
    inverse[0, 1] = -(b * k - c * h) / det
    inverse[1, 1] = (a * k - c * g) / det
    inverse[2, 1] = -(a * h - b * g) / det
    inverse[0, 2] = (b * f - c * e) / det
    inverse[1, 2] = -(a * f - c * d) / det
    inverse[2, 2] = (a * e - b * d) / det
    return True


@serial
def _renormalisation_at(i, positions, volumes, indices, counts, smoothing_length, out):
    dim = positions.shape[1]
    matrix = np.zeros((dim, dim))
    for slot in range(counts[i]):
        j = indices[i, slot]
        distance_squared = 0.0
        for axis in range(dim):
            delta = positions[i, axis] - positions[j, axis]
            distance_squared += delta * delta
        factor = volumes[j] * gradient_factor(np.sqrt(distance_squared), smoothing_length, dim)
        if factor == 0.0:
            continue
        for a in range(dim):
            # grad_i W^a = factor * (x_i - x_j)^a ; x_ji^b = -(x_i - x_j)^b
            grad_a = factor * (positions[i, a] - positions[j, a])
            for b in range(dim):
                matrix[a, b] -= grad_a * (positions[i, b] - positions[j, b])
    if not _invert_small(matrix, dim, out):
        for a in range(dim):
            for b in range(dim):
                out[a, b] = 1.0 if a == b else 0.0


@serial
def _gradient_at(i, field, positions, volumes, indices, counts, smoothing_length, renormalisation, out):
    dim = positions.shape[1]
    raw = np.zeros(dim)
    for slot in range(counts[i]):
        j = indices[i, slot]
        distance_squared = 0.0
        for axis in range(dim):
            delta = positions[i, axis] - positions[j, axis]
            distance_squared += delta * delta
        weight = volumes[j] * (field[j] - field[i]) * gradient_factor(
            np.sqrt(distance_squared), smoothing_length, dim
        )
        for a in range(dim):
            raw[a] += weight * (positions[i, a] - positions[j, a])
    for a in range(dim):
        total = 0.0
        for b in range(dim):
            total += renormalisation[i, a, b] * raw[b]
        out[a] = total


@serial
def _diffusion_at(i, field, conductivity, positions, volumes, indices, counts, smoothing_length, renormalisation):
    dim = positions.shape[1]
    pair_sum = 0.0
    normaliser = 0.0
    raw_gradient = np.zeros(dim)
    first_moment = np.zeros(dim)
    for slot in range(counts[i]):
        j = indices[i, slot]
        distance_squared = 0.0
        for axis in range(dim):
            delta = positions[i, axis] - positions[j, axis]
            distance_squared += delta * delta
        if distance_squared == 0.0:
            continue
        factor = gradient_factor(np.sqrt(distance_squared), smoothing_length, dim)
        if factor == 0.0:
            continue
        # x_ji . grad_i W = -factor |x_ij|^2, so F_ij = -factor
        pair_f = -factor
        k_i = conductivity[i]
        k_j = conductivity[j]
        k_ij = 2.0 * k_i * k_j / (k_i + k_j) if k_i + k_j > 0.0 else 0.0
        weighted = volumes[j] * k_ij * (field[j] - field[i])
        pair_sum += weighted * pair_f
        normaliser += volumes[j] * distance_squared * pair_f
        for a in range(dim):
            separation_a = positions[i, a] - positions[j, a]
            raw_gradient[a] += weighted * factor * separation_a
            first_moment[a] -= volumes[j] * separation_a * pair_f
    if normaliser <= 0.0:
        return 0.0
    correction = 0.0
    for a in range(dim):
        corrected = 0.0
        for b in range(dim):
            corrected += renormalisation[i, a, b] * raw_gradient[b]
        correction += corrected * first_moment[a]
    return dim * (pair_sum - correction) / (0.5 * normaliser)


# --------------------------------------------------------------------------
# parallel drivers
# --------------------------------------------------------------------------


@parallel
def _renormalisation_all(positions, volumes, indices, counts, smoothing_length, out):
    for i in prange(positions.shape[0]):
        _renormalisation_at(i, positions, volumes, indices, counts, smoothing_length, out[i])


@parallel
def _gradient_all(field, positions, volumes, indices, counts, smoothing_length, renormalisation, out):
    for i in prange(positions.shape[0]):
        _gradient_at(i, field, positions, volumes, indices, counts, smoothing_length, renormalisation, out[i])


@parallel
def _diffusion_all(field, conductivity, positions, volumes, indices, counts, smoothing_length, renormalisation, out):
    for i in prange(positions.shape[0]):
        out[i] = _diffusion_at(
            i, field, conductivity, positions, volumes, indices, counts, smoothing_length, renormalisation
        )


@parallel
def _divergence_all(tensor, masses, densities, positions, indices, counts, smoothing_length, out):
    dim = positions.shape[1]
    for i in prange(positions.shape[0]):
        for a in range(dim):
            out[i, a] = 0.0
        inv_rho_i2 = 1.0 / (densities[i] * densities[i])
        for slot in range(counts[i]):
            j = indices[i, slot]
            distance_squared = 0.0
            for axis in range(dim):
                delta = positions[i, axis] - positions[j, axis]
                distance_squared += delta * delta
            factor = masses[j] * gradient_factor(np.sqrt(distance_squared), smoothing_length, dim)
            if factor == 0.0:
                continue
            inv_rho_j2 = 1.0 / (densities[j] * densities[j])
            for a in range(dim):
                total = 0.0
                for b in range(dim):
                    grad_b = factor * (positions[i, b] - positions[j, b])
                    total += (tensor[i, a, b] * inv_rho_i2 + tensor[j, a, b] * inv_rho_j2) * grad_b
                out[i, a] += densities[i] * total


@parallel
def _shepard_all(values, positions, volumes, indices, counts, smoothing_length, out):
    dim = positions.shape[1]
    components = values.shape[1]
    for i in prange(positions.shape[0]):
        self_weight = volumes[i] * kernel_value(0.0, smoothing_length, dim)
        denominator = self_weight
        for c in range(components):
            out[i, c] = self_weight * values[i, c]
        for slot in range(counts[i]):
            j = indices[i, slot]
            distance_squared = 0.0
            for axis in range(dim):
                delta = positions[i, axis] - positions[j, axis]
                distance_squared += delta * delta
            weight = volumes[j] * kernel_value(np.sqrt(distance_squared), smoothing_length, dim)
            denominator += weight
            for c in range(components):
                out[i, c] += weight * values[j, c]
        for c in range(components):
            out[i, c] /= denominator


# --------------------------------------------------------------------------
# public functions: validate, then call the drivers
# --------------------------------------------------------------------------


def _check_set(positions, volumes, neighbours, smoothing_length):
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    volumes = np.ascontiguousarray(volumes, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] not in (1, 2, 3):
        raise ValueError(f"positions: expected an (n, dim) array with dim 1-3, got shape {positions.shape}")
    if volumes.shape != (positions.shape[0],):
        raise ValueError(f"volumes: expected shape ({positions.shape[0]},), got {volumes.shape}")
    if not isinstance(neighbours, NeighbourList) or neighbours.counts.shape[0] != positions.shape[0]:
        raise ValueError("neighbours: a NeighbourList built for these positions is required")
    if not smoothing_length > 0.0:
        raise ValueError(f"smoothing_length = {smoothing_length!r}: must be positive (m)")
    return positions, volumes


def _check_field(field, count, name="field"):
    field = np.ascontiguousarray(field, dtype=np.float64)
    if field.shape != (count,):
        raise ValueError(f"{name}: expected shape ({count},), got {field.shape}")
    return field


def renormalisation_matrices(positions, volumes, neighbours, smoothing_length):
    """Inverse renormalisation matrices M_i^-1 of Eq. 71, shape (n, dim, dim) (dimensionless)."""
    positions, volumes = _check_set(positions, volumes, neighbours, smoothing_length)
    dim = positions.shape[1]
    out = np.empty((positions.shape[0], dim, dim))
    _renormalisation_all(positions, volumes, neighbours.indices, neighbours.counts, float(smoothing_length), out)
    return out


def corrected_gradient(field, positions, volumes, neighbours, smoothing_length, renormalisation=None):
    """Corrected gradient of a scalar field (Eq. 71): (n, dim) array in field units per metre.

    ``renormalisation`` is the output of :func:`renormalisation_matrices`;
    computed here when not given (pass it to reuse it between calls).
    """
    positions, volumes = _check_set(positions, volumes, neighbours, smoothing_length)
    field = _check_field(field, positions.shape[0])
    if renormalisation is None:
        renormalisation = renormalisation_matrices(positions, volumes, neighbours, smoothing_length)
    out = np.empty_like(positions)
    _gradient_all(
        field, positions, volumes, neighbours.indices, neighbours.counts, float(smoothing_length), renormalisation, out
    )
    return out


def laplacian(field, positions, volumes, neighbours, smoothing_length, renormalisation=None, conductivity=None):
    """Corrected Laplacian (Eq. 73), or div(k grad f) with harmonic-mean k_ij (Eq. 80).

    Returns an (n,) array in field units per m^2 (times the units of
    ``conductivity`` when one is given).
    """
    positions, volumes = _check_set(positions, volumes, neighbours, smoothing_length)
    field = _check_field(field, positions.shape[0])
    if conductivity is None:
        conductivity = np.ones(positions.shape[0])
    conductivity = _check_field(conductivity, positions.shape[0], "conductivity")
    if np.any(conductivity < 0.0):
        raise ValueError("conductivity: must be non-negative")
    if renormalisation is None:
        renormalisation = renormalisation_matrices(positions, volumes, neighbours, smoothing_length)
    out = np.empty(positions.shape[0])
    _diffusion_all(
        field,
        conductivity,
        positions,
        volumes,
        neighbours.indices,
        neighbours.counts,
        float(smoothing_length),
        renormalisation,
        out,
    )
    return out


def symmetric_divergence(tensor, masses, densities, positions, neighbours, smoothing_length):
    """Momentum-conserving divergence of a tensor field (Eq. 72).

    ``tensor`` has shape (n, dim, dim) (for example stress, Pa), ``masses``
    (kg) and ``densities`` (kg/m^3) shape (n,). Returns (n, dim) in tensor
    units per metre. For a scalar pressure ``p`` pass ``p[:, None, None] * I``.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    count, dim = positions.shape
    tensor = np.ascontiguousarray(tensor, dtype=np.float64)
    if tensor.shape != (count, dim, dim):
        raise ValueError(f"tensor: expected shape ({count}, {dim}, {dim}), got {tensor.shape}")
    masses = _check_field(masses, count, "masses")
    densities = _check_field(densities, count, "densities")
    if np.any(densities <= 0.0):
        raise ValueError("densities: must be positive")
    out = np.empty((count, dim))
    _divergence_all(
        tensor, masses, densities, positions, neighbours.indices, neighbours.counts, float(smoothing_length), out
    )
    return out


def shepard_filter(values, positions, volumes, neighbours, smoothing_length):
    """Shepard regularisation (Eqs. 87, 88, 91) of a field of shape (n,) or (n, ...).

    Returns the regularised field with the shape and units of ``values``.
    """
    positions, volumes = _check_set(positions, volumes, neighbours, smoothing_length)
    values = np.asarray(values, dtype=np.float64)
    if values.shape[0] != positions.shape[0]:
        raise ValueError(f"values: first axis must have length {positions.shape[0]}, got {values.shape}")
    flat = np.ascontiguousarray(values.reshape(values.shape[0], -1))
    out = np.empty_like(flat)
    _shepard_all(flat, positions, volumes, neighbours.indices, neighbours.counts, float(smoothing_length), out)
    return out.reshape(values.shape)

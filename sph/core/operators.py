r"""SPH differential operators on a particle set (paper Sec. 3.1 and 3.4.2).

All operators gather over the neighbour list of :mod:`sph.core.neighbours`; each
particle writes only its own result, so the parallel drivers are race-free.
Notation: :math:`\mathbf{x}_{ji} = \mathbf{x}_j - \mathbf{x}_i`,
:math:`f_{ji} = f_j - f_i`, :math:`V_j` the particle volume (m^dim) and
:math:`\nabla_i W_{ij}` the kernel gradient of :mod:`sph.core.kernels`.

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
        \cdot \tilde\nabla_i W_{ij}, \qquad
        \tilde\nabla_i W_{ij} = \tfrac12\left(M_i^{-1} + M_j^{-1}\right)\nabla_i W_{ij}.

    The paper prints the raw gradient :math:`\nabla_i W_{ij}`. On a lattice its sums carry the first moment
    :math:`M = (1 + \epsilon) I` (:math:`\epsilon` = 2.2 % in 1D, 1.1 % in 2D at h = 1.3 dx), which a body
    force such as gravity does not: a column in geostatic equilibrium is pushed up by :math:`\epsilon g`.
    The symmetric correction :math:`\tfrac12(M_i^{-1} + M_j^{-1})` removes the factor, is exact for a
    linear stress where M is uniform, and is antisymmetric in i and j like the raw gradient, so linear
    momentum is still conserved pair by pair (docs/decisions.md D68). With ``renormalisation`` left out
    :func:`symmetric_divergence` is the raw Eq. 72.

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

from sph.core.jit import inlined, parallel, prange
from sph.core.kernels import gradient_shape, normalisation, value_shape
from sph.core.neighbours import NeighbourList, neighbour_at

#: Relative size of det(M) below which the renormalisation is not applied.
SINGULAR_DETERMINANT = 1.0e-8


# --------------------------------------------------------------------------
# serial kernels: one particle. Vectors are carried as three scalars (unused
# components stay zero) so that no kernel allocates inside the particle loop.
# --------------------------------------------------------------------------


@inlined
def separation(positions, i, j, dim):
    """Components of x_i - x_j, padded to three, and the squared distance (m^2)."""
    sx = positions[i, 0] - positions[j, 0]
    sy = positions[i, 1] - positions[j, 1] if dim > 1 else 0.0
    sz = positions[i, 2] - positions[j, 2] if dim > 2 else 0.0
    return sx, sy, sz, sx * sx + sy * sy + sz * sz


@inlined
def apply_matrix(matrix, i, dim, vx, vy, vz):
    """matrix[i] @ (vx, vy, vz) restricted to ``dim`` components."""
    if dim == 1:
        return matrix[i, 0, 0] * vx, 0.0, 0.0
    if dim == 2:
        return (
            matrix[i, 0, 0] * vx + matrix[i, 0, 1] * vy,
            matrix[i, 1, 0] * vx + matrix[i, 1, 1] * vy,
            0.0,
        )
    return (
        matrix[i, 0, 0] * vx + matrix[i, 0, 1] * vy + matrix[i, 0, 2] * vz,
        matrix[i, 1, 0] * vx + matrix[i, 1, 1] * vy + matrix[i, 1, 2] * vz,
        matrix[i, 2, 0] * vx + matrix[i, 2, 1] * vy + matrix[i, 2, 2] * vz,
    )


@inlined
def pair_direction(matrix, i, j, dim, sx, sy, sz):
    """(matrix[i] + matrix[j]) / 2 @ (sx, sy, sz), restricted to ``dim`` components: with the renormalisations
    M^-1 for ``matrix`` and s = x_i - x_j, the direction of the symmetric corrected kernel gradient of Eq. 72
    (module docstring). Antisymmetric in i and j, as s is. The matrices must be symmetric (M is, and so its
    inverse): only the upper triangle is read, one load fewer per pair in 2D."""
    if dim == 1:
        return 0.5 * (matrix[i, 0, 0] + matrix[j, 0, 0]) * sx, 0.0, 0.0
    a00 = 0.5 * (matrix[i, 0, 0] + matrix[j, 0, 0])
    a01 = 0.5 * (matrix[i, 0, 1] + matrix[j, 0, 1])
    a11 = 0.5 * (matrix[i, 1, 1] + matrix[j, 1, 1])
    if dim == 2:
        return a00 * sx + a01 * sy, a01 * sx + a11 * sy, 0.0
    a02 = 0.5 * (matrix[i, 0, 2] + matrix[j, 0, 2])
    a12 = 0.5 * (matrix[i, 1, 2] + matrix[j, 1, 2])
    a22 = 0.5 * (matrix[i, 2, 2] + matrix[j, 2, 2])
    return a00 * sx + a01 * sy + a02 * sz, a01 * sx + a11 * sy + a12 * sz, a02 * sx + a12 * sy + a22 * sz


@inlined
def _renormalisation_at(dim, i, positions, volumes, indices, counts, smoothing_length, scale, out):
    """Store M_i^-1 in out[i] (identity where M_i is singular); ``dim``, the dimension, a constant where the
    caller can make it one (see :func:`renormalisation_all`)."""
    inverse_h = 1.0 / smoothing_length
    m00 = m01 = m02 = m11 = m12 = m22 = 0.0
    for slot in range(counts[i]):
        j = neighbour_at(indices, i, slot)
        sx, sy, sz, r2 = separation(positions, i, j, dim)
        # grad_i W = f (x_i - x_j) and x_ji = -(x_i - x_j): M^ab = -V f s^a s^b
        w = -volumes[j] * scale * gradient_shape(np.sqrt(r2) * inverse_h)
        m00 += w * sx * sx
        # the components beyond ``dim`` behind tests on it: products with sz = 0 are not folded away under
        # fast-math without nnan, and their sums cost time (docs/decisions.md D36)
        if dim > 1:
            m01 += w * sx * sy
            m11 += w * sy * sy
        if dim > 2:
            m02 += w * sx * sz
            m12 += w * sy * sz
            m22 += w * sz * sz
    store_inverse(out, i, dim, m00, m01, m02, m11, m12, m22)


@inlined
def store_inverse(out, i, dim, m00, m01, m02, m11, m12, m22):
    """out[i] <- M^-1 of the symmetric moment matrix M (upper triangle given); identity where M is singular."""
    m10 = m01
    m20 = m02
    m21 = m12
    det = m00
    if dim == 2:
        det = m00 * m11 - m01 * m10
    elif dim == 3:
        det = m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20) + m02 * (m10 * m21 - m11 * m20)
    if abs(det) < SINGULAR_DETERMINANT:
        for a in range(dim):
            for b in range(dim):
                out[i, a, b] = 1.0 if a == b else 0.0
    elif dim == 1:
        out[i, 0, 0] = 1.0 / det
    elif dim == 2:
        out[i, 0, 0] = m11 / det
        out[i, 0, 1] = -m01 / det
        out[i, 1, 0] = -m10 / det
        out[i, 1, 1] = m00 / det
    else:
        out[i, 0, 0] = (m11 * m22 - m12 * m21) / det
        out[i, 0, 1] = -(m01 * m22 - m02 * m21) / det
        out[i, 0, 2] = (m01 * m12 - m02 * m11) / det
        out[i, 1, 0] = -(m10 * m22 - m12 * m20) / det
        out[i, 1, 1] = (m00 * m22 - m02 * m20) / det
        out[i, 1, 2] = -(m00 * m12 - m02 * m10) / det
        out[i, 2, 0] = (m10 * m21 - m11 * m20) / det
        out[i, 2, 1] = -(m00 * m21 - m01 * m20) / det
        out[i, 2, 2] = (m00 * m11 - m01 * m10) / det


@inlined
def raw_gradient_at(dim, i, field, positions, volumes, indices, counts, smoothing_length, scale):
    """sum_j V_j f_ji grad_i W_ij, three components (zero beyond ``dim``)."""
    inverse_h = 1.0 / smoothing_length
    gx = gy = gz = 0.0
    field_i = field[i]
    for slot in range(counts[i]):
        j = neighbour_at(indices, i, slot)
        sx, sy, sz, r2 = separation(positions, i, j, dim)
        w = volumes[j] * (field[j] - field_i) * scale * gradient_shape(np.sqrt(r2) * inverse_h)
        gx += w * sx
        if dim > 1:
            gy += w * sy
        if dim > 2:
            gz += w * sz
    return gx, gy, gz


@inlined
def harmonic_mean(k_i, k_j):
    r"""Pair conductivity of Eqs. 73 and 80: the harmonic mean k_ij = 2 k_i k_j / (k_i + k_j), 0 where both vanish.

    In the units of ``k_i`` and ``k_j`` (m/s for hydraulic conductivities). Evaluated as
    ``2.0 * k_i * k_j / (k_i + k_j)``, left to right, in every pass that needs it.
    """
    k_sum = k_i + k_j
    return 2.0 * k_i * k_j / k_sum if k_sum > 0.0 else 0.0


@inlined
def harmonic_ratio(k_i, k_j):
    r"""k_ij / k_i = 2 k_j / (k_i + k_j) (-) of the harmonic mean of :func:`harmonic_mean`, 0 where both vanish.

    The drag of the momentum balance carries k_ij / k_i (Eq. 79 divided by k_i); evaluated as
    ``2.0 * k_j / (k_i + k_j)``.
    """
    k_sum = k_i + k_j
    return 2.0 * k_j / k_sum if k_sum > 0.0 else 0.0


@inlined
def corrected_laplacian(dim, pair_sum, correction, normaliser):
    """Eq. 73 with d/K_i from its sums at a particle: d (pair_sum - correction) / K_i, K_i = normaliser / 2 =
    -1/2 sum_j V_j r_ij^2 F_ij; ``correction`` the first-moment term (M^-1 sum_j V_j k_ij df_ij grad W) .
    (sum_j V_j x_ji F_ij). 0 where K_i <= 0 (an isolated particle). The matrix form of the implicit heads
    (:func:`sph.solvers.implicit_head.assemble_head_matrix`) multiplies each pair by d / K_i instead."""
    if normaliser <= 0.0:
        return 0.0
    return dim * (pair_sum - correction) / (0.5 * normaliser)


@inlined
def diffusion_at(dim, i, field, conductivity, positions, volumes, indices, counts, smoothing_length, scale,
                  renormalisation):
    """div(k grad f) at particle i by the corrected Laplacian (Eq. 73 with d/K_i)."""
    inverse_h = 1.0 / smoothing_length
    pair_sum = 0.0
    normaliser = 0.0
    gx = gy = gz = 0.0
    mx = my = mz = 0.0
    k_i = conductivity[i]
    field_i = field[i]
    for slot in range(counts[i]):
        j = neighbour_at(indices, i, slot)
        sx, sy, sz, r2 = separation(positions, i, j, dim)
        factor = scale * gradient_shape(np.sqrt(r2) * inverse_h)
        # x_ji . grad_i W / |x_ji|^2 = -factor
        k_ij = harmonic_mean(k_i, conductivity[j])
        weighted = volumes[j] * k_ij * (field[j] - field_i) * factor
        pair_sum -= weighted
        # first moment sum_j V_j x_ji F_ij, with x_ji = -s and F_ij = -factor
        w = volumes[j] * factor
        normaliser -= w * r2
        gx += weighted * sx
        mx += w * sx
        if dim > 1:
            gy += weighted * sy
            my += w * sy
        if dim > 2:
            gz += weighted * sz
            mz += w * sz
    if normaliser <= 0.0:
        return 0.0
    cx, cy, cz = apply_matrix(renormalisation, i, dim, gx, gy, gz)
    return corrected_laplacian(dim, pair_sum, cx * mx + cy * my + cz * mz, normaliser)


# --------------------------------------------------------------------------
# parallel drivers
# --------------------------------------------------------------------------


# Each driver branches once on the dimension and runs a loop over particles per dimension, in which the
# kernel sees the dimension as a constant: its unused components drop out and the neighbour loop is
# vectorised (docs/decisions.md D36).


@inlined
def _gradient_into(dim, i, field, positions, volumes, indices, counts, smoothing_length, scale, renormalisation,
                   out):
    gx, gy, gz = raw_gradient_at(dim, i, field, positions, volumes, indices, counts, smoothing_length, scale)
    cx, cy, cz = apply_matrix(renormalisation, i, dim, gx, gy, gz)
    out[i, 0] = cx
    if dim > 1:
        out[i, 1] = cy
    if dim > 2:
        out[i, 2] = cz


@parallel
def renormalisation_all(positions, volumes, indices, counts, smoothing_length, out):
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    if dim == 1:
        for i in prange(positions.shape[0]):
            _renormalisation_at(1, i, positions, volumes, indices, counts, smoothing_length, scale, out)
    elif dim == 2:
        for i in prange(positions.shape[0]):
            _renormalisation_at(2, i, positions, volumes, indices, counts, smoothing_length, scale, out)
    else:
        for i in prange(positions.shape[0]):
            _renormalisation_at(3, i, positions, volumes, indices, counts, smoothing_length, scale, out)


@parallel
def gradient_all(field, positions, volumes, indices, counts, smoothing_length, renormalisation, out):
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    if dim == 1:
        for i in prange(positions.shape[0]):
            _gradient_into(1, i, field, positions, volumes, indices, counts, smoothing_length, scale,
                           renormalisation, out)
    elif dim == 2:
        for i in prange(positions.shape[0]):
            _gradient_into(2, i, field, positions, volumes, indices, counts, smoothing_length, scale,
                           renormalisation, out)
    else:
        for i in prange(positions.shape[0]):
            _gradient_into(3, i, field, positions, volumes, indices, counts, smoothing_length, scale,
                           renormalisation, out)


@parallel
def diffusion_all(field, conductivity, positions, volumes, indices, counts, smoothing_length, renormalisation, out):
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    if dim == 1:
        for i in prange(positions.shape[0]):
            out[i] = diffusion_at(1, i, field, conductivity, positions, volumes, indices, counts,
                                   smoothing_length, scale, renormalisation)
    elif dim == 2:
        for i in prange(positions.shape[0]):
            out[i] = diffusion_at(2, i, field, conductivity, positions, volumes, indices, counts,
                                   smoothing_length, scale, renormalisation)
    else:
        for i in prange(positions.shape[0]):
            out[i] = diffusion_at(3, i, field, conductivity, positions, volumes, indices, counts,
                                   smoothing_length, scale, renormalisation)


@parallel
def divergence_all(tensor, masses, densities, positions, indices, counts, smoothing_length, renormalisation, out):
    """Eq. 72 with the kernel gradient (renormalisation[i] + renormalisation[j]) / 2 grad W (module
    docstring); identity matrices give the raw Eq. 72."""
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    inverse_h = 1.0 / smoothing_length
    for i in prange(positions.shape[0]):
        inv_rho_i2 = 1.0 / (densities[i] * densities[i])
        for a in range(dim):
            total = 0.0
            for slot in range(counts[i]):
                j = neighbour_at(indices, i, slot)
                rx, ry, rz, r2 = separation(positions, i, j, dim)
                sx, sy, sz = pair_direction(renormalisation, i, j, dim, rx, ry, rz)
                factor = masses[j] * scale * gradient_shape(np.sqrt(r2) * inverse_h)
                inv_rho_j2 = 1.0 / (densities[j] * densities[j])
                # sum over b of (sigma_i/rho_i^2 + sigma_j/rho_j^2)^ab * grad^b
                term = (tensor[i, a, 0] * inv_rho_i2 + tensor[j, a, 0] * inv_rho_j2) * sx
                if dim > 1:
                    term += (tensor[i, a, 1] * inv_rho_i2 + tensor[j, a, 1] * inv_rho_j2) * sy
                if dim > 2:
                    term += (tensor[i, a, 2] * inv_rho_i2 + tensor[j, a, 2] * inv_rho_j2) * sz
                total += factor * term
            out[i, a] = densities[i] * total


@parallel
def shepard_all(values, positions, volumes, indices, counts, smoothing_length, out):
    dim = positions.shape[1]
    components = values.shape[1]
    alpha = normalisation(smoothing_length, dim)
    inverse_h = 1.0 / smoothing_length
    for i in prange(positions.shape[0]):
        self_weight = volumes[i] * alpha * value_shape(0.0)
        denominator = self_weight
        for c in range(components):
            out[i, c] = self_weight * values[i, c]
        for slot in range(counts[i]):
            j = neighbour_at(indices, i, slot)
            sx, sy, sz, r2 = separation(positions, i, j, dim)
            weight = volumes[j] * alpha * value_shape(np.sqrt(r2) * inverse_h)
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
    renormalisation_all(positions, volumes, neighbours.indices, neighbours.counts, float(smoothing_length), out)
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
    gradient_all(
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
    diffusion_all(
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


def symmetric_divergence(tensor, masses, densities, positions, neighbours, smoothing_length, renormalisation=None):
    """Momentum-conserving divergence of a tensor field (Eq. 72).

    ``tensor`` has shape (n, dim, dim) (for example stress, Pa), ``masses``
    (kg) and ``densities`` (kg/m^3) shape (n,). Returns (n, dim) in tensor
    units per metre. For a scalar pressure ``p`` pass ``p[:, None, None] * I``.
    ``renormalisation``: the M^-1 of :func:`renormalisation_matrices` (n, dim, dim), for the symmetric
    correction (M_i^-1 + M_j^-1) / 2 of the kernel gradient (module docstring); left out, the raw Eq. 72.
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
    if renormalisation is None:
        renormalisation = np.broadcast_to(np.eye(dim), (count, dim, dim))
    renormalisation = np.ascontiguousarray(renormalisation, dtype=np.float64)
    if renormalisation.shape != (count, dim, dim):
        raise ValueError(f"renormalisation: expected shape ({count}, {dim}, {dim}), got {renormalisation.shape}")
    asymmetry = np.abs(renormalisation - renormalisation.transpose(0, 2, 1)).max(initial=0.0)
    if asymmetry > 1e-12 * max(np.abs(renormalisation).max(initial=0.0), 1.0):
        raise ValueError(f"renormalisation: must be symmetric per particle (as M^-1 is); largest "
                         f"|M^-1 - M^-T| = {asymmetry:.3g}")
    out = np.empty((count, dim))
    divergence_all(tensor, masses, densities, positions, neighbours.indices, neighbours.counts,
                   float(smoothing_length), renormalisation, out)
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
    shepard_all(flat, positions, volumes, neighbours.indices, neighbours.counts, float(smoothing_length), out)
    return out.reshape(values.shape)

r"""Kernels of the deforming soil skeleton: elastic stress update, stabilisation, damping.

Stress is tension positive and effective (Eq. 11), a full 3x3 tensor per
particle so that plane strain keeps :math:`\sigma_{zz}`.

Elastic update with the Jaumann rate (Eq. 65 with :math:`\mathbf{D}^e`)
    .. math:: \boldsymbol\sigma_{n+1} = Q\boldsymbol\sigma_n Q^T + \lambda\,\mathrm{tr}(d\boldsymbol\epsilon) I
              + 2G\, d\boldsymbol\epsilon,\qquad d\boldsymbol\epsilon = \tfrac12(L + L^T)\Delta t,
              \quad Q = \exp(W\Delta t),\ W = \tfrac12(L - L^T),

    :math:`L_{ab} = \partial v_a/\partial x_b`; the rotation exactly (Rodrigues), as in
    :mod:`sph.models.drucker_prager`, whose Drucker-Prager update uses the same trial state, so the
    elastoplastic model drops in for :func:`elastic_update`.

Stabilisation term C_ij of Eq. 77 (docs/errata.md E24)
    Artificial viscosity (Monaghan; Bui et al. 2008):
    :math:`\Pi_{ij} = (-\alpha\, c\, \mu_{ij} + \beta \mu_{ij}^2)/\bar\rho_{ij}` for approaching pairs,
    :math:`\mu_{ij} = h\,\mathbf{v}_{ij}\cdot\mathbf{x}_{ij}/(r_{ij}^2 + 0.01 h^2)`, zero otherwise.
    Artificial stress (Gray, Monaghan & Swift 2001):
    :math:`f_{ij}^n (R_i + R_j)`, :math:`f_{ij} = W(r_{ij})/W(\Delta x)`, with :math:`R_i` from the
    principal in-plane stresses, :math:`R'^{aa} = -\epsilon\,\sigma'^{aa}/\rho_i^2` where
    :math:`\sigma'^{aa} > 0` (tension) and zero otherwise, rotated back. Both enter the
    acceleration as :math:`\sum_j m_j (-\Pi_{ij} I + f^n_{ij}(R_i + R_j))\cdot\nabla_i W_{ij}`
    (tension positive; R is negative, so the term acts against tension).

Viscous damping (Eq. 86)
    :math:`\mathbf{F}_d = -\mu_d \mathbf{v}` per unit mass, :math:`\mu_d = \vartheta\sqrt{E/(\rho_s h^2)}` (1/s).
"""

import numpy as np

from sph.core.jit import inlined, serial
from sph.core.kernels import value_shape
from sph.core.operators import apply_matrix, raw_gradient_at

#: Momentum equations: the whole mixture (Eq. 34) and the solid mixture with drag and buoyancy (Eqs. 36, 77).
MIXTURE, SOLID = 0, 1
MOMENTUM_EQUATIONS = {"mixture": MIXTURE, "solid": SOLID}


def damping_coefficient(damping_ratio, young_modulus, solid_density, smoothing_length):
    """mu_d of Eq. 86 (1/s): theta sqrt(E / (rho_s h^2)); damping_ratio theta (-), E (Pa), rho_s (kg/m^3), h (m)."""
    if not damping_ratio >= 0.0:
        raise ValueError(f"damping = {damping_ratio!r}: must be non-negative")
    return float(damping_ratio * np.sqrt(young_modulus / (solid_density * smoothing_length**2)))


def lame_constants(young_modulus, poisson_ratio):
    """(lambda, G) in Pa from E (Pa) and nu (-)."""
    if not young_modulus > 0.0:
        raise ValueError(f"young_modulus = {young_modulus!r}: must be positive (Pa)")
    if not -1.0 < poisson_ratio < 0.5:
        raise ValueError(f"poisson_ratio = {poisson_ratio!r}: must lie in (-1, 0.5)")
    shear = young_modulus / (2.0 * (1.0 + poisson_ratio))
    return young_modulus * poisson_ratio / ((1.0 + poisson_ratio) * (1.0 - 2.0 * poisson_ratio)), shear


@inlined
def _rotation_coefficients(rate_squared, time_step):
    """(sin(a) / w, (1 - cos a) / w^2) for the spin rate w (1/s), rate_squared = w^2, and a = w dt: Q = exp(W dt)
    = I + first W + second W^2 (Rodrigues). Below a = 0.01 rad from their Taylor series to a^6."""
    angle_squared = rate_squared * time_step * time_step
    if angle_squared < 1.0e-4:
        first = time_step * (1.0 - angle_squared / 6.0 * (1.0 - angle_squared / 20.0 * (1.0 - angle_squared / 42.0)))
        second = time_step * time_step * (0.5 - angle_squared / 24.0
                                          * (1.0 - angle_squared / 30.0 * (1.0 - angle_squared / 56.0)))
        return first, second
    rate = np.sqrt(rate_squared)
    angle = rate * time_step
    return np.sin(angle) / rate, (1.0 - np.cos(angle)) / rate_squared


@inlined
def jaumann_rotation_into(spin, time_step, rotation):
    """rotation (3, 3) <- Q = exp(W dt) for the skew spin W (1/s), by Rodrigues' formula.

    Q sigma Q^T integrates the Jaumann terms W sigma - sigma W of Eq. 65 exactly over a step of constant W.
    Scalar loops into the caller's array: a 3x3 ``@`` in numba goes through BLAS, and a small heap array
    per particle costs more than the arithmetic. Below a rotation angle of 0.01 rad (every explicit step of
    this package) sin(a)/a and (1 - cos a)/a^2 are taken from their Taylor series to a^6, whose remainder
    a^8/9! is below 1e-21: the same numbers to rounding, without the sine and cosine.
    """
    wx, wy, wz = spin[2, 1], spin[0, 2], spin[1, 0]
    first, second = _rotation_coefficients(wx * wx + wy * wy + wz * wz, time_step)
    for a in range(3):
        for b in range(3):
            square = spin[a, 0] * spin[0, b] + spin[a, 1] * spin[1, b] + spin[a, 2] * spin[2, b]
            rotation[a, b] = (1.0 if a == b else 0.0) + first * spin[a, b] + second * square


@inlined
def rotated_into(stress, rotation, out):
    """out (3, 3) <- Q stress Q^T for the rotation Q (3, 3); out must not be stress.

    As two 3x3 products, row by row (54 multiply-adds instead of 162 for the quadruple sum).
    """
    for a in range(3):
        row0 = rotation[a, 0] * stress[0, 0] + rotation[a, 1] * stress[1, 0] + rotation[a, 2] * stress[2, 0]
        row1 = rotation[a, 0] * stress[0, 1] + rotation[a, 1] * stress[1, 1] + rotation[a, 2] * stress[2, 1]
        row2 = rotation[a, 0] * stress[0, 2] + rotation[a, 1] * stress[1, 2] + rotation[a, 2] * stress[2, 2]
        for b in range(3):
            out[a, b] = row0 * rotation[b, 0] + row1 * rotation[b, 1] + row2 * rotation[b, 2]


@inlined
def elastic_update(stress, gradient, time_step, lame_lambda, shear, scratch):
    """In place: stress (3, 3) Pa <- Q stress Q^T + D^e : d epsilon; gradient L (3, 3) 1/s; scratch (3, 3, 3)."""
    spin = scratch[0]
    rotation = scratch[1]
    rotated = scratch[2]
    for a in range(3):
        for b in range(3):
            spin[a, b] = 0.5 * (gradient[a, b] - gradient[b, a])
    jaumann_rotation_into(spin, time_step, rotation)
    rotated_into(stress, rotation, rotated)
    volumetric = (gradient[0, 0] + gradient[1, 1] + gradient[2, 2]) * time_step
    for a in range(3):
        for b in range(3):
            strain = 0.5 * (gradient[a, b] + gradient[b, a]) * time_step
            stress[a, b] = rotated[a, b] + 2.0 * shear * strain + (lame_lambda * volumetric if a == b else 0.0)


@inlined
def plane_elastic_update(stress, i, gradients, slot, time_step, lame_lambda, shear):
    """In place: stress[i] (3, 3) Pa <- :func:`elastic_update` for an in-plane gradients[slot] (3, 3) 1/s.

    For 1D and 2D (plane strain): L has no z row or column and sigma no xz or yz component, so Q is a
    rotation about z, Q = [[c, -s], [s, c]] with c = cos a and s = sin a for the angle a = W_10 dt
    (from the same Taylor series below 0.01 rad), and sigma_zz changes only by lambda tr(d epsilon). The same
    numbers as :func:`elastic_update` to rounding, in a fraction of its time (docs/decisions.md D42), without scratch;
    takes (array, index) rather than views, as the pair kernels do.
    """
    l00 = gradients[slot, 0, 0]
    l01 = gradients[slot, 0, 1]
    l10 = gradients[slot, 1, 0]
    l11 = gradients[slot, 1, 1]
    spin = 0.5 * (l10 - l01)  # W_10
    first, second = _rotation_coefficients(spin * spin, time_step)
    # Q = I + first W + second W^2 with W^2 = -W_10^2 in the plane
    cosine = 1.0 - second * spin * spin
    sine = first * spin
    sxx = stress[i, 0, 0]
    syy = stress[i, 1, 1]
    sxy = stress[i, 0, 1]
    cc = cosine * cosine
    ss = sine * sine
    cs = cosine * sine
    volumetric = lame_lambda * (l00 + l11) * time_step
    stress[i, 0, 0] = cc * sxx - 2.0 * cs * sxy + ss * syy + 2.0 * shear * l00 * time_step + volumetric
    stress[i, 1, 1] = ss * sxx + 2.0 * cs * sxy + cc * syy + 2.0 * shear * l11 * time_step + volumetric
    stress[i, 2, 2] += volumetric
    rotated_shear = cs * (sxx - syy) + (cc - ss) * sxy + shear * (l01 + l10) * time_step
    stress[i, 0, 1] = rotated_shear
    stress[i, 1, 0] = rotated_shear


@inlined
def artificial_stress_of(stress, density, dim, coefficient):
    """R_i (xx, zz-in-plane yy, xy) of Gray, Monaghan & Swift for the in-plane stress (Pa) of one particle
    (m^5/kg s^2... per rho^2)."""
    if coefficient == 0.0:
        return 0.0, 0.0, 0.0
    inverse = coefficient / (density * density)
    if dim == 1:
        return (-inverse * stress[0, 0] if stress[0, 0] > 0.0 else 0.0), 0.0, 0.0
    sxx, syy, sxy = stress[0, 0], stress[1, 1], stress[0, 1]
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    c, s = np.cos(angle), np.sin(angle)
    first = c * c * sxx + 2.0 * c * s * sxy + s * s * syy
    second = s * s * sxx - 2.0 * c * s * sxy + c * c * syy
    r1 = -inverse * first if first > 0.0 else 0.0
    r2 = -inverse * second if second > 0.0 else 0.0
    return c * c * r1 + s * s * r2, s * s * r1 + c * c * r2, c * s * (r1 - r2)


@inlined
def pair_viscosity(vx, vy, sx, sy, r2, smoothing_length, sound_speed, mean_density, alpha, beta):
    """Monaghan's Pi_ij (m^5 / (kg s^2)) for relative velocity (vx, vy) and separation (sx, sy) = x_i - x_j.

    Zero for pairs that move apart. Without a branch: the approach rate v_ij . x_ij is clipped at zero, so
    mu_ij and Pi_ij vanish for those pairs. A branch on its sign is taken at random in a flow with noisy
    velocities, and the mispredictions cost more than the arithmetic saved (docs/decisions.md D39).
    """
    approach = min(vx * sx + vy * sy, 0.0)
    mu = smoothing_length * approach / (r2 + 0.01 * smoothing_length * smoothing_length)
    return (-alpha * sound_speed * mu + beta * mu * mu) / mean_density


@inlined
def stress_ratio_power(r, smoothing_length, spacing, exponent):
    """f_ij^n = (W(r) / W(dx))^n of the artificial stress (-)."""
    reference = value_shape(spacing / smoothing_length)
    if reference <= 0.0:
        return 0.0
    return (value_shape(r / smoothing_length) / reference) ** exponent


@serial
def velocity_gradient_at(i, velocity, positions, volumes, indices, counts, smoothing_length, scale, renormalisation,
                         out):
    """out (3, 3) <- L_i = sum_j V_j (v_j - v_i) (x) grad-hat W (Eq. 71), 1/s; zero volumes leave a neighbour out."""
    dim = positions.shape[1]
    for a in range(3):
        for b in range(3):
            out[a, b] = 0.0
    for a in range(dim):
        gx, gy, gz = raw_gradient_at(dim, i, velocity[:, a], positions, volumes, indices, counts, smoothing_length,
                                      scale)
        cx, cy, cz = apply_matrix(renormalisation, i, dim, gx, gy, gz)
        out[a, 0] = cx
        if dim > 1:
            out[a, 1] = cy
        if dim > 2:
            out[a, 2] = cz

r"""Closed-form reference solutions.

Pure advection (paper Eq. 89 with f = 0, Sec. 3.4.3)
    :math:`C(\mathbf{x}, t) = C_0(\mathbf{x} - \mathbf{v} t)` for a uniform
    velocity :math:`\mathbf{v}` (m/s). Two initial profiles:

    * Gaussian: :math:`C_0 = A \exp(-|\mathbf{x} - \mathbf{x}_c|^2 / (2 w^2))`, ``w`` the standard deviation (m);
    * top hat: :math:`C_0 = A` where every :math:`|x^a - x_c^a| \le w`, else 0, ``w`` the half width (m).

The total variation of a 1D profile sampled at increasing x,
:math:`TV = \sum_k |C_{k+1} - C_k|`, is invariant under exact advection: for
the top hat it is ``2 A`` as long as the profile is inside the sampled range.

Geostatic stress of a laterally confined elastic layer at rest under its weight
    :math:`\sigma'_v(d) = -\gamma' d`, :math:`\sigma'_h = K_0 \sigma'_v`, :math:`K_0 = \nu / (1 - \nu)`
    (no lateral strain), ``d`` the depth below the free surface (m), :math:`\gamma'` the unit weight
    carried by the skeleton (N/m^3: dry, or buoyant below a water table), tension positive.
"""

import numpy as np

PROFILES = ("gaussian", "top_hat")


def initial_profile(points, profile, centre, width, amplitude=1.0):
    """C0 at ``points`` ((n, dim) array, m) for a named profile; returns (n,) array."""
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    centre = np.asarray(centre, dtype=np.float64).reshape(1, -1)
    if centre.shape[1] != points.shape[1]:
        raise ValueError(f"centre: {centre.shape[1]} coordinates for points of dimension {points.shape[1]}")
    if not width > 0:
        raise ValueError(f"width = {width!r}: must be positive (m)")
    offset = points - centre
    if profile == "gaussian":
        return amplitude * np.exp(-0.5 * np.sum(offset**2, axis=1) / width**2)
    if profile == "top_hat":
        return np.where(np.all(np.abs(offset) <= width, axis=1), amplitude, 0.0)
    raise ValueError(f"profile = {profile!r}: expected one of {PROFILES}")


def advected_profile(points, time, velocity, profile, centre, width, amplitude=1.0):
    """Exact C(x, t) = C0(x - v t) at ``points`` (m) and ``time`` (s), velocity (m/s)."""
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    shift = np.asarray(velocity, dtype=np.float64).reshape(1, -1) * float(time)
    return initial_profile(points - shift, profile, centre, width, amplitude)


def total_variation(values):
    """Total variation sum |C_{k+1} - C_k| of a profile sampled in increasing order."""
    return float(np.sum(np.abs(np.diff(np.asarray(values, dtype=np.float64)))))


# --------------------------------------------------------------------------
# Manufactured smooth field for operator verification
# --------------------------------------------------------------------------
# f(x) = prod_a sin(k_a x_a + c_a): smooth, not periodic on the unit box and
# not symmetric about the box centre, so neither boundary nor lattice
# symmetry hides an error. k = (3, 2, 1.5), c = (1, -0.5, 0.3).
_WAVENUMBERS = np.array([3.0, 2.0, 1.5])
_PHASES = np.array([1.0, -0.5, 0.3])


def manufactured_field(points):
    """f at ``points`` ((n, dim), m)."""
    points = np.atleast_2d(points)
    dim = points.shape[1]
    return np.prod(np.sin(_WAVENUMBERS[:dim] * points + _PHASES[:dim]), axis=1)


def manufactured_gradient(points):
    """grad f at ``points``: (n, dim) array (1/m)."""
    points = np.atleast_2d(points)
    dim = points.shape[1]
    argument = _WAVENUMBERS[:dim] * points + _PHASES[:dim]
    sines, cosines = np.sin(argument), np.cos(argument)
    gradient = np.empty_like(points)
    for axis in range(dim):
        others = np.prod(np.delete(sines, axis, axis=1), axis=1) if dim > 1 else 1.0
        gradient[:, axis] = _WAVENUMBERS[axis] * cosines[:, axis] * others
    return gradient


def manufactured_laplacian(points):
    """Laplacian of f at ``points``: (n,) array (1/m^2); f is separable, so -|k|^2 f."""
    points = np.atleast_2d(points)
    dim = points.shape[1]
    return -np.sum(_WAVENUMBERS[:dim] ** 2) * manufactured_field(points)


def manufactured_gradient_scale(dim):
    """An upper bound of |grad f| (1/m), the scale that gradient errors are divided by."""
    return float(np.sqrt(np.sum(_WAVENUMBERS[:dim] ** 2)))


def manufactured_laplacian_scale(dim):
    """max |Laplacian f| bound (1/m^2), the scale that Laplacian errors are divided by."""
    return float(np.sum(_WAVENUMBERS[:dim] ** 2))


# --------------------------------------------------------------------------
# Terzaghi's one-dimensional consolidation (paper Sec. 4.2)
# --------------------------------------------------------------------------
# With z measured from the drained boundary and H the drainage path (m),
#   u(z, t) = sum_m (2 u0 / M) sin(M z / H) exp(-M^2 T_v),  M = pi (2m + 1) / 2,
#   U(T_v)  = 1 - sum_m (2 / M^2) exp(-M^2 T_v),
# T_v = c_v t / H^2 with c_v = k / (gamma_w (1 / E_oed + phi / K_f)) (m^2/s),
# E_oed = E (1 - nu) / ((1 + nu)(1 - 2 nu)) (Pa).


def constrained_modulus(youngs_modulus, poisson_ratio):
    """E_oed = E (1 - nu) / ((1 + nu)(1 - 2 nu)) (Pa)."""
    if not -1.0 < poisson_ratio < 0.5:
        raise ValueError(f"poisson_ratio = {poisson_ratio!r}: must lie in (-1, 0.5)")
    return youngs_modulus * (1.0 - poisson_ratio) / ((1.0 + poisson_ratio) * (1.0 - 2.0 * poisson_ratio))


def consolidation_coefficient(permeability, youngs_modulus, poisson_ratio, porosity, fluid_bulk_modulus=np.inf,
                              unit_weight=9810.0):
    """c_v (m^2/s) with the pore fluid's compressibility: k / (gamma_w (1/E_oed + phi/K_f)); k in m/s."""
    compressibility = 1.0 / constrained_modulus(youngs_modulus, poisson_ratio) + porosity / fluid_bulk_modulus
    return permeability / (unit_weight * compressibility)


def _terms(time_factor, terms):
    order = np.arange(terms)
    return np.pi * (2 * order + 1) / 2.0, np.asarray(time_factor, dtype=np.float64)


def terzaghi_pressure(depth_ratio, time_factor, initial_pressure=1.0, terms=200):
    """Excess pore pressure u (units of u0) at z/H = ``depth_ratio`` from the drained face, time factor T_v."""
    eigen, time_factor = _terms(time_factor, terms)
    depth_ratio = np.asarray(depth_ratio, dtype=np.float64)
    series = (2.0 / eigen) * np.sin(np.multiply.outer(depth_ratio, eigen)) * np.exp(-(eigen**2) * time_factor)
    return initial_pressure * series.sum(axis=-1)


def terzaghi_degree(time_factor, terms=200):
    """Average degree of consolidation U(T_v) (-)."""
    eigen, time_factor = _terms(time_factor, terms)
    return 1.0 - np.sum((2.0 / eigen**2) * np.exp(-np.multiply.outer(time_factor, eigen**2)), axis=-1)


def geostatic_stress(depth, unit_weight, poisson_ratio):
    """(sigma'_v, sigma'_h) (Pa, tension positive) at ``depth`` (m, >= 0) below the free surface of a laterally
    confined elastic layer of skeleton unit weight ``unit_weight`` (N/m^3) at rest (module docstring)."""
    depth = np.asarray(depth, dtype=np.float64)
    if np.any(depth < 0.0):
        raise ValueError("depth: must be non-negative (m below the surface)")
    if not -1.0 < poisson_ratio < 0.5:
        raise ValueError(f"poisson_ratio = {poisson_ratio!r}: must lie in (-1, 0.5)")
    vertical = -unit_weight * depth
    return vertical, poisson_ratio / (1.0 - poisson_ratio) * vertical

r"""Cubic spline smoothing kernel (paper Eq. 69) and its gradient.

.. math::

    W(q, h) = \alpha_d \begin{cases}
        2/3 - q^2 + q^3/2, & 0 \le q < 1 \\
        (2 - q)^3 / 6,      & 1 \le q < 2 \\
        0,                  & q \ge 2
    \end{cases}, \qquad q = r / h,

with :math:`\alpha_d = 1/h` (1D), :math:`15/(7\pi h^2)` (2D) and
:math:`3/(2\pi h^3)` (3D), so that the kernel integrates to one. The support
radius is ``2 h``. Here ``h`` is always called ``smoothing_length`` (m), never
``h``, to keep it apart from the pressure head.

The gradient with respect to the position of particle ``i`` is

.. math::  \nabla_i W_{ij} = \frac{1}{r}\frac{dW}{dr}\,(\mathbf{x}_i - \mathbf{x}_j),

so the compiled code works with ``gradient_factor = (dW/dr) / r`` (1/m^(d+2))
and multiplies it by the separation vector.
"""

import math

import numpy as np

from sph.core.jit import inlined, parallel, prange, serial

#: Support radius in units of the smoothing length.
SUPPORT_RADIUS = 2.0


@serial
def normalisation(smoothing_length, dim):
    """Normalisation factor alpha_d of Eq. 69 (1/m^dim) for ``dim`` in 1, 2, 3."""
    if dim == 1:
        return 1.0 / smoothing_length
    if dim == 2:
        return 15.0 / (7.0 * math.pi * smoothing_length**2)
    return 3.0 / (2.0 * math.pi * smoothing_length**3)


@serial
def kernel_value(distance, smoothing_length, dim):
    """W(r, h) of Eq. 69 (1/m^dim)."""
    q = distance / smoothing_length
    if q < 1.0:
        shape = 2.0 / 3.0 - q * q + 0.5 * q * q * q
    elif q < 2.0:
        shape = (2.0 - q) ** 3 / 6.0
    else:
        return 0.0
    return normalisation(smoothing_length, dim) * shape


@serial
def kernel_derivative(distance, smoothing_length, dim):
    """dW/dr of Eq. 69 (1/m^(dim+1)); zero at r = 0 and beyond 2 h."""
    q = distance / smoothing_length
    if q < 1.0:
        shape = -2.0 * q + 1.5 * q * q
    elif q < 2.0:
        shape = -0.5 * (2.0 - q) ** 2
    else:
        return 0.0
    return normalisation(smoothing_length, dim) * shape / smoothing_length


@serial
def gradient_factor(distance, smoothing_length, dim):
    """(dW/dr) / r (1/m^(dim+2)), finite at r -> 0, so grad_i W = factor * (x_i - x_j)."""
    scale = normalisation(smoothing_length, dim) / (smoothing_length * smoothing_length)
    return scale * gradient_shape(distance / smoothing_length)


@inlined
def gradient_shape(q):
    """Dimensionless (dW/dq) / q of Eq. 69 without alpha_d; times alpha_d / h^2 gives (dW/dr) / r."""
    if q < 1.0:
        return -2.0 + 1.5 * q
    if q < 2.0:
        return -0.5 * (2.0 - q) ** 2 / q
    return 0.0


@inlined
def value_shape(q):
    """Dimensionless shape of Eq. 69 without alpha_d; times alpha_d gives W."""
    if q < 1.0:
        return 2.0 / 3.0 - q * q + 0.5 * q * q * q
    if q < 2.0:
        return (2.0 - q) ** 3 / 6.0
    return 0.0


@parallel
def _kernel_all(distance, smoothing_length, dim, values, factors):
    for i in prange(distance.shape[0]):
        values[i] = kernel_value(distance[i], smoothing_length, dim)
        factors[i] = gradient_factor(distance[i], smoothing_length, dim)


def kernel(distance, smoothing_length, dim):
    """W(r, h) (1/m^dim) for an array of distances (m)."""
    _check_dim(dim)
    distance = np.asarray(distance, dtype=np.float64)
    flat = np.ascontiguousarray(distance.ravel())
    values, factors = np.empty_like(flat), np.empty_like(flat)
    _kernel_all(flat, float(smoothing_length), dim, values, factors)
    return values.reshape(distance.shape)


def kernel_gradient(separation, smoothing_length):
    """grad_i W for separation vectors x_i - x_j of shape (n, dim) (1/m^(dim+1))."""
    separation = np.atleast_2d(np.asarray(separation, dtype=np.float64))
    dim = separation.shape[1]
    _check_dim(dim)
    distance = np.ascontiguousarray(np.linalg.norm(separation, axis=1))
    values, factors = np.empty_like(distance), np.empty_like(distance)
    _kernel_all(distance, float(smoothing_length), dim, values, factors)
    return factors[:, None] * separation


def _check_dim(dim):
    if dim not in (1, 2, 3):
        raise ValueError(f"dim = {dim!r}: the kernel is defined for 1, 2 or 3 dimensions")

"""Numerical core: numba options, smoothing kernel, neighbour search, SPH operators, time integration,
particle lattices and the ghost rules of box faces. Nothing here knows a soil or a fluid.

Modules: :mod:`~sph.core.jit` (numba options, thread count), :mod:`~sph.core.kernels` (cubic spline,
Eq. 69), :mod:`~sph.core.neighbours` (cell list with a skin), :mod:`~sph.core.operators` (corrected
gradient Eq. 71, stress divergence Eq. 72, Laplacian Eq. 73, Shepard filter Eq. 87),
:mod:`~sph.core.integrate` (leap-frog Eqs. 81-82, stable steps Eqs. 83-85), :mod:`~sph.core.particles`
(lattices, cell sorting), :mod:`~sph.core.boundaries` (ghost layers and face conditions).
"""

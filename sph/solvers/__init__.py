"""Time loops over particle sets, built from :mod:`sph.core` and :mod:`sph.models`.

Rigid soil: :mod:`~sph.solvers.seepage` (explicit head), :mod:`~sph.solvers.implicit_head` (implicit
head), :mod:`~sph.solvers.seepage_erosion` (with erosion and fines transport). Deforming soil:
:mod:`~sph.solvers.coupled` (the column and its driver), :mod:`~sph.solvers.coupled_step` (the compiled
step), :mod:`~sph.solvers.coupled_implicit` (implicit head coupled to the skeleton),
:mod:`~sph.solvers.coupled_erosion` (erosion in the deforming soil). Also
:mod:`~sph.solvers.transport` (advection of a concentration), :mod:`~sph.solvers.simple_shear` (the soil
model's element test) and :mod:`~sph.solvers.inertial_seepage` (the stability bound of the
solid-acceleration terms).
"""

r"""When the solid-acceleration terms of Eqs. 79-80 make the saturated coupled equations unstable.

Eq. 79 writes Darcy's law with the solid's acceleration, :math:`\mathbf{q} = -k(\nabla H + \mathbf{a}_s/g)`,
and Eq. 80 takes its divergence into the storage equation; the momentum equation of the mixture (Eq. 34)
has no matching term for the fluid's acceleration relative to the solid. Linearised about rest, saturated,
in one dimension (:math:`v` the solid velocity, :math:`\sigma'` the effective stress, :math:`h` the pressure
head, :math:`p = \rho_w g h`):

.. math::

    \rho_t \dot v = \partial_z \sigma' - \rho_w g\,\partial_z h, \qquad
    \dot\sigma' = M\,\partial_z v, \qquad
    C_r \dot h = \partial_z\!\left(k\,\partial_z h + \frac{k}{g}\dot v\right) - \partial_z v,

with :math:`M` the constrained modulus, :math:`\rho_t = (1-\phi)\rho_s + \phi\rho_w` and the storage
:math:`C_r = \phi\rho_w g / K_f`. A plane wave :math:`e^{i(\kappa z - \omega t)}` obeys

.. math::

    -i C_r\rho_t\,\omega^3 + (\rho_t - \rho_w) k\kappa^2\,\omega^2 + i(M C_r + \rho_w g)\kappa^2\,\omega
    - M k\kappa^4 = 0,

and grows where :math:`\mathrm{Im}\,\omega > 0`. Without the inertial term (drop :math:`(k/g)\dot v`) every
root decays. With it, waves short enough to be drained (:math:`k\kappa^2 \gg \omega C_r`) grow at

.. math::

    \gamma_\infty = \frac{\rho_w}{2 k (\rho_t - \rho_w)}\left(\frac{M C_r}{\rho_t - \rho_w} - g\right),

positive exactly when :math:`M\phi\rho_w > K_f(\rho_t - \rho_w)`: a stiff skeleton around a soft pore fluid.
The growth rate of shorter waves rises towards :math:`\gamma_\infty`; how short the waves of a particle set
can be is set by its spacing, so finer sets and larger k (which drain shorter waves) show it first. This is
a property of the equations, not of SPH: a finite-difference solution of the same system in a drained column
grows at the same rate (docs/findings.md F5). The full Biot equations, with the fluid's relative
acceleration in both momentum balances, have a positive kinetic energy and do not grow.

Not covered: the momentum equation of the solid (Eq. 77), whose drag changes the balance, and unsaturated
soil (its storage dS_r/dh enters C_r; the check of :class:`sph.solvers.coupled.CoupledColumn` uses the saturated
storage).
"""

import numpy as np

from sph.core.integrate import GRAVITY


class InertialSeepageWarning(RuntimeWarning):
    """The solid-acceleration terms of Eqs. 79-80 are switched on where they make short waves grow."""


def _check(name, value, positive=True):
    value = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(value)) or not np.all(value > 0.0 if positive else value >= 0.0):
        raise ValueError(f"{name} = {value.tolist()!r}: must be {'positive' if positive else 'non-negative'}")
    return value


def _densities(porosity, solid_density, fluid_density):
    if not 0.0 < porosity < 1.0:
        raise ValueError(f"porosity = {porosity!r}: must lie in (0, 1)")
    _check("solid_density", solid_density)
    _check("fluid_density", fluid_density)
    return (1.0 - porosity) * solid_density + porosity * fluid_density


def wave_growth_rates(wavenumbers, constrained_modulus, porosity, solid_density, fluid_density,
                      fluid_bulk_modulus, conductivity, gravity=GRAVITY):
    """Largest growth rate Im(omega) (1/s) of the three roots of the dispersion relation above, per wavenumber.

    wavenumbers kappa (1/m, positive), constrained_modulus M (Pa), porosity (-), solid_density and
    fluid_density (kg/m^3), fluid_bulk_modulus K_f (Pa), conductivity k (m/s), gravity (m/s^2). Negative: the
    wave decays.
    """
    kappa = _check("wavenumbers", np.atleast_1d(wavenumbers))
    _check("constrained_modulus", constrained_modulus)
    _check("fluid_bulk_modulus", fluid_bulk_modulus)
    _check("conductivity", conductivity)
    _check("gravity", gravity)
    total = _densities(porosity, solid_density, fluid_density)
    storage = porosity * fluid_density * gravity / fluid_bulk_modulus
    squared = kappa**2
    # roots of the cubic as eigenvalues of its companion matrices, one per wavenumber
    leading = -1j * storage * total
    coefficients = np.stack([
        np.full(kappa.shape, (total - fluid_density) * conductivity) * squared / leading,
        1j * (constrained_modulus * storage + fluid_density * gravity) * squared / leading,
        -constrained_modulus * conductivity * squared**2 / leading,
    ], axis=-1)
    companion = np.zeros(kappa.shape + (3, 3), dtype=np.complex128)
    companion[..., 0, :] = -coefficients
    companion[..., 1, 0] = 1.0
    companion[..., 2, 1] = 1.0
    return np.linalg.eigvals(companion).imag.max(axis=-1)


def short_wave_growth_rate(constrained_modulus, porosity, solid_density, fluid_density, fluid_bulk_modulus,
                           conductivity, gravity=GRAVITY):
    """gamma_inf (1/s), the growth rate of drained short waves (the limit kappa -> infinity of
    :func:`wave_growth_rates`); positive exactly when M phi rho_w > K_f (rho_t - rho_w)."""
    _check("constrained_modulus", constrained_modulus)
    _check("fluid_bulk_modulus", fluid_bulk_modulus)
    _check("conductivity", conductivity)
    total = _densities(porosity, solid_density, fluid_density)
    storage = porosity * fluid_density * gravity / fluid_bulk_modulus
    excess = total - fluid_density
    return fluid_density / (2.0 * conductivity * excess) * (constrained_modulus * storage / excess - gravity)


def resolved_growth_rate(spacing, length, constrained_modulus, porosity, solid_density, fluid_density,
                         fluid_bulk_modulus, conductivity, gravity=GRAVITY, samples=256):
    """(rate (1/s), wavelength (m)) of the fastest-growing wave between the box size ``length`` (m) and twice the
    particle ``spacing`` (m): the waves a particle set can carry. A negative rate: every such wave decays."""
    _check("spacing", spacing)
    _check("length", length)
    kappa = np.geomspace(np.pi / max(length, spacing), np.pi / spacing, samples)
    rates = wave_growth_rates(kappa, constrained_modulus, porosity, solid_density, fluid_density,
                              fluid_bulk_modulus, conductivity, gravity)
    worst = int(np.argmax(rates))
    return float(rates[worst]), float(2.0 * np.pi / kappa[worst])

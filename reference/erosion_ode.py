r"""Erosion of a uniformly seeping, rigid, saturated specimen as ODEs (paper Sec. 4.4, Sterpi's test).

With uniform flow the state of every point is the same, so the five-phase
equations reduce to ODEs in time for the porosity and the fines content
(Eqs. 19, 20 with the solid at rest and no deposition):

.. math::
    \dot\phi = \hat n_e, \qquad \dot f_c = \frac{f_c - 1}{1 - \phi} \hat n_e, \qquad
    \hat n_e = \lambda_e (f_c - f_{c\infty}(t)) |q| \ \text{(law 1, where } f_c > f_{c\infty}, i > i_c),

with Sterpi's :math:`f_{c\infty} = f_{c0} \exp(-t^b i^c / a)`, t in hours,
and :math:`|q| = k_{sat} i`. The eroded fines, in percent of the initial
fines mass, are :math:`100 (1 - f_c (1 - \phi) / (f_{c0} (1 - \phi_0)))`.
Integrated with scipy's DOP853 at rtol 1e-10. Every law is re-implemented
here, independently of :mod:`sph.models.erosion`.
"""

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

HOUR = 3600.0


@dataclass(frozen=True)
class SterpiTest:
    """Parameters of Sterpi's test (SI): gradient i (-), k_sat (m/s), fc0, phi0 (-),
    lambda_e (1/m), Sterpi's a, b, c (t in hours), critical gradient i_c (-)."""

    gradient: float
    saturated_conductivity: float = 0.36 / HOUR
    initial_fines: float = 0.2
    initial_porosity: float = 0.34
    erosion_coefficient: float = 0.25
    sterpi_a: float = 4.02
    sterpi_b: float = 0.5
    sterpi_c: float = 2.64
    critical_gradient: float = 0.18

    def __post_init__(self):
        if not 0.0 < self.initial_porosity < 1.0:
            raise ValueError(f"initial_porosity = {self.initial_porosity!r}: must lie in (0, 1)")
        if not 0.0 <= self.initial_fines < 1.0:
            raise ValueError(f"initial_fines = {self.initial_fines!r}: must lie in [0, 1)")
        if self.gradient < 0 or self.saturated_conductivity <= 0 or self.erosion_coefficient < 0:
            raise ValueError("gradient, saturated_conductivity and erosion_coefficient must be non-negative (k_sat > 0)")

    def ultimate_fines(self, time):
        """Sterpi's f_c_inf at ``time`` (s)."""
        hours = np.maximum(np.asarray(time, dtype=np.float64) / HOUR, 0.0)
        return self.initial_fines * np.exp(-(hours**self.sterpi_b) * self.gradient**self.sterpi_c / self.sterpi_a)

    def erosion(self, time, porosity, fines):
        """n_e (1/s): erosion law 1 behind the critical-gradient gate."""
        if self.gradient <= self.critical_gradient:
            return 0.0
        excess = fines - self.ultimate_fines(time)
        speed = self.saturated_conductivity * self.gradient
        return self.erosion_coefficient * excess * speed if excess > 0 else 0.0

    def rates(self, time, state):
        porosity, fines = state
        erosion = self.erosion(time, porosity, fines)
        return [erosion, (fines - 1.0) * erosion / (1.0 - porosity)]


def eroded_percent(test, porosity, fines):
    """Eroded fines in percent of the initial fines mass."""
    initial = test.initial_fines * (1.0 - test.initial_porosity)
    return 100.0 * (1.0 - np.asarray(fines) * (1.0 - np.asarray(porosity)) / initial)


def solve_sterpi(test, times):
    """(porosity, fines content, eroded percent) at ``times`` (s), each an array."""
    times = np.asarray(times, dtype=np.float64)
    solution = solve_ivp(
        test.rates, (0.0, float(times.max())), [test.initial_porosity, test.initial_fines],
        t_eval=times, method="DOP853", rtol=1e-10, atol=1e-13,
    )
    if not solution.success:
        raise RuntimeError(f"Sterpi ODE failed: {solution.message}")
    porosity, fines = solution.y
    return porosity, fines, eroded_percent(test, porosity, fines)

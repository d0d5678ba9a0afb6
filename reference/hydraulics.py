r"""Soil-water retention and hydraulic conductivity models for the reference solvers.

Independent implementations (this module never imports :mod:`sph`). Units: pressure
head ``head`` = p / (rho_w g) in m (negative = suction), conductivity in m/s, the
shape parameter ``g_a`` in 1/m; saturations are dimensionless. Every function is
vectorised over ``head`` and returns a float array of the same shape.

Gardner (paper Eq. 92/93)
    .. math::

        S_r = S_{res} + (S_{sat} - S_{res}) \exp(-g_a |\psi|), \qquad
        K = k_{sat} \exp(-g_a |\psi|) \qquad (\psi < 0),

    and :math:`S_r = S_{sat}`, :math:`K = k_{sat}` for :math:`\psi \ge 0`.

van Genuchten (paper Eq. 47) with Mualem conductivity (paper Eq. 48)
    .. math::

        S_e = [1 + (g_a |\psi|)^{g_n}]^{-g_m}, \quad g_m = 1 - 1/g_n, \qquad
        S_r = S_{res} + (S_{sat} - S_{res}) S_e \qquad (\psi < 0),

    .. math::

        K = k_{sat} S_e^{g_l} \left[1 - (1 - S_e^{1/g_m})^{g_m}\right]^2,

    and :math:`S_e = 1` (so :math:`S_r = S_{sat}`, :math:`K = k_{sat}`) for :math:`\psi \ge 0`.
    The conductivity is evaluated through :math:`1 - S_e^{1/g_m} = y / (1 + y)`,
    :math:`y = (g_a |\psi|)^{g_n}`, which avoids the cancellation of the literal formula
    near saturation.

The slope :math:`dS_r/d\psi` (1/m) is analytical; it is 0 for :math:`\psi \ge 0` (the
one-sided limit from the saturated side).
"""

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class HydraulicModel(Protocol):
    """What the Richards reference solvers need from a retention/conductivity model."""

    def saturation(self, head):
        """Degree of saturation S_r(head) (-), head in m."""

    def saturation_slope(self, head):
        """dS_r/dhead (1/m), head in m."""

    def conductivity(self, head):
        """Hydraulic conductivity K(head) (m/s), head in m."""


def _check_common(s_res, s_sat, g_a, k_sat):
    """Shared parameter checks; raises ValueError naming the parameter and its value."""
    for name, value in (("s_res", s_res), ("s_sat", s_sat), ("g_a", g_a), ("k_sat", k_sat)):
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value!r}: must be finite")
    if not 0.0 <= s_res < 1.0:
        raise ValueError(f"s_res = {s_res!r}: residual saturation must lie in [0, 1)")
    if not s_res < s_sat <= 1.0:
        raise ValueError(f"s_sat = {s_sat!r}: must satisfy s_res = {s_res!r} < s_sat <= 1")
    if not g_a > 0.0:
        raise ValueError(f"g_a = {g_a!r}: must be positive (1/m)")
    if not k_sat > 0.0:
        raise ValueError(f"k_sat = {k_sat!r}: saturated conductivity must be positive (m/s)")


def _suction(head):
    """(head as float array, suction = max(-head, 0) in m, mask head < 0)."""
    head = np.asarray(head, dtype=np.float64)
    return head, np.maximum(-head, 0.0), head < 0.0


@dataclass(frozen=True)
class Gardner:
    """Gardner exponential model (paper Eq. 92/93).

    Parameters
    ----------
    s_res, s_sat : residual and maximum degree of saturation (-), 0 <= s_res < s_sat <= 1.
    g_a : decay rate of saturation and conductivity with suction (1/m), > 0.
    k_sat : saturated hydraulic conductivity (m/s), > 0.
    """

    s_res: float
    s_sat: float
    g_a: float
    k_sat: float

    def __post_init__(self):
        _check_common(self.s_res, self.s_sat, self.g_a, self.k_sat)

    def _decay(self, head):
        head, suction, unsaturated = _suction(head)
        return head, np.exp(-self.g_a * suction), unsaturated

    def saturation(self, head):
        """S_r = s_res + (s_sat - s_res) exp(-g_a |head|) for head < 0, s_sat otherwise (-)."""
        _, decay, _ = self._decay(head)
        return self.s_res + (self.s_sat - self.s_res) * decay

    def saturation_slope(self, head):
        """dS_r/dhead = (s_sat - s_res) g_a exp(-g_a |head|) for head < 0, 0 otherwise (1/m)."""
        _, decay, unsaturated = self._decay(head)
        return np.where(unsaturated, (self.s_sat - self.s_res) * self.g_a * decay, 0.0)

    def conductivity(self, head):
        """K = k_sat exp(-g_a |head|) for head < 0, k_sat otherwise (m/s)."""
        _, decay, _ = self._decay(head)
        return self.k_sat * decay


@dataclass(frozen=True)
class VanGenuchten:
    """van Genuchten retention (paper Eq. 47) with Mualem conductivity (paper Eq. 48).

    Parameters
    ----------
    s_res, s_sat : residual and maximum degree of saturation (-), 0 <= s_res < s_sat <= 1.
    g_a : inverse air-entry head (1/m), > 0.
    g_n : pore-size distribution exponent (-), > 1; g_m = 1 - 1/g_n.
    k_sat : saturated hydraulic conductivity (m/s), > 0.
    g_l : Mualem pore-connectivity exponent (-), default 0.5.
    """

    s_res: float
    s_sat: float
    g_a: float
    g_n: float
    k_sat: float
    g_l: float = 0.5

    def __post_init__(self):
        _check_common(self.s_res, self.s_sat, self.g_a, self.k_sat)
        if not (math.isfinite(self.g_n) and self.g_n > 1.0):
            raise ValueError(f"g_n = {self.g_n!r}: must be finite and > 1")
        if not math.isfinite(self.g_l):
            raise ValueError(f"g_l = {self.g_l!r}: must be finite")

    @property
    def g_m(self):
        """g_m = 1 - 1/g_n (-)."""
        return 1.0 - 1.0 / self.g_n

    def _scaled(self, head):
        """(y = (g_a |head|)^g_n, 0 where head >= 0; mask head < 0)."""
        _, suction, unsaturated = _suction(head)
        return (self.g_a * suction) ** self.g_n, unsaturated

    def effective_saturation(self, head):
        """S_e = [1 + (g_a |head|)^g_n]^(-g_m) for head < 0, 1 otherwise (-)."""
        scaled, _ = self._scaled(head)
        return (1.0 + scaled) ** (-self.g_m)

    def saturation(self, head):
        """S_r = s_res + (s_sat - s_res) S_e (-)."""
        return self.s_res + (self.s_sat - self.s_res) * self.effective_saturation(head)

    def saturation_slope(self, head):
        """dS_r/dhead = (s_sat - s_res) g_m g_n g_a (g_a|head|)^(g_n-1) [1 + (g_a|head|)^g_n]^(-g_m-1)
        for head < 0, 0 otherwise (1/m)."""
        _, suction, unsaturated = _suction(head)
        scaled_suction = self.g_a * suction
        slope = (
            (self.s_sat - self.s_res)
            * self.g_m
            * self.g_n
            * self.g_a
            * scaled_suction ** (self.g_n - 1.0)
            * (1.0 + scaled_suction**self.g_n) ** (-self.g_m - 1.0)
        )
        return np.where(unsaturated, slope, 0.0)

    def conductivity(self, head):
        """K = k_sat S_e^g_l [1 - (1 - S_e^(1/g_m))^g_m]^2 (m/s); k_sat for head >= 0."""
        scaled, _ = self._scaled(head)
        effective = (1.0 + scaled) ** (-self.g_m)
        # 1 - S_e^(1/g_m) = y / (1 + y); 1 - (y / (1 + y))^g_m = -expm1(g_m log1p(-1 / (1 + y)))
        with np.errstate(divide="ignore"):
            bracket = -np.expm1(self.g_m * np.log1p(-1.0 / (1.0 + scaled)))
        return self.k_sat * effective**self.g_l * bracket**2

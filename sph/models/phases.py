r"""The five-phase state (paper Sec. 2.1, Eqs. 1-5).

Phases: solid skeleton (ss), erodible fines (se), water (w), fluidised fines
(sf) and air (a). From the porosity :math:`\phi`, fines content
:math:`f_c = V_{se}/V_s`, concentration :math:`C = V_{sf}/V_f` and degree of
saturation :math:`S_r` (Eq. 2):

.. math::
    n_{ss} = (1 - f_c)(1 - \phi),\; n_{se} = f_c (1 - \phi),\; n_w = (1 - C) S_r \phi,\;
    n_{sf} = C S_r \phi,\; n_a = (1 - S_r)\phi,

which sum to one (Eq. 1). Partial densities (Eqs. 3-5), with one intrinsic
solid density :math:`\rho_s` for ss, se and sf:
:math:`\bar\rho_s = (1 - \phi)\rho_s`,
:math:`\rho_f = (1 - C)\rho_w + C\rho_s`, :math:`\bar\rho_f = S_r\phi\rho_f`,
:math:`\rho_t = \bar\rho_s + \bar\rho_f + (1 - S_r)\phi\rho_a`.
Fines masses per unit volume (kg/m^3): erodible :math:`f_c (1 - \phi)\rho_s`,
fluidised :math:`C S_r \phi \rho_s`.
"""

from dataclasses import dataclass

import numpy as np

from sph.core.jit import inlined, python_function

PHASES = ("solid_skeleton", "erodible_fines", "water", "fluidised_fines", "air")


@inlined
def fines_content(skeleton_volume, volume, porosity):
    r"""Eq. 2 solved for the fines content: :math:`f_c = 1 - V_{ss} / (V (1 - \phi))` (-).

    ``skeleton_volume`` :math:`V_{ss}` the volume of the coarse grains (which neither erode nor deform) in
    the volume ``volume`` :math:`V` (both m^dim, or volume fractions with ``volume = 1.0``), ``porosity``
    :math:`\phi` (-). Evaluated as ``1.0 - skeleton_volume / (volume * (1.0 - porosity))``. Compiled and
    inlined into the solvers' loops; ``python_function(fines_content)`` takes numpy arrays.
    """
    return 1.0 - skeleton_volume / (volume * (1.0 - porosity))


@inlined
def fluid_density(concentration, water_density, solid_density):
    r"""Eq. 4: intrinsic density of the fluid mixture, :math:`\rho_f = (1 - C)\rho_w + C\rho_s` (kg/m^3).

    Evaluated as ``(1.0 - concentration) * water_density + concentration * solid_density``;
    ``python_function(fluid_density)`` takes numpy arrays.
    """
    return (1.0 - concentration) * water_density + concentration * solid_density


@inlined
def mixture_factor(paper, concentration, water_density, solid_density):
    r"""The mixture factor :math:`\beta` (-) of the erosion sources of Eqs. 41, 46, 76 and 80.

    ``paper`` true: :math:`\beta = \rho_s / \rho_f`, as printed (:math:`\rho_f` of Eq. 4,
    :func:`fluid_density`); false: :math:`\beta = 1`, the volume balance of Eqs. 16-17 (the default
    ``mixture_balance = "volume"`` of :class:`sph.solvers.erosion_settings.ErosionSettings`). Densities in kg/m^3.
    """
    if paper:
        return solid_density / fluid_density(concentration, water_density, solid_density)
    return 1.0


@inlined
def pore_velocity_factor(saturation, porosity):
    """1 / (S_r phi) (-), the factor that turns the Darcy flux q into the velocity of the pore water relative to
    the skeleton, v_r = q / (S_r phi) (Eqs. 76, 90); 0 where the pores hold no water."""
    pore_water = saturation * porosity
    return 1.0 / pore_water if pore_water > 0.0 else 0.0


def volume_fractions(porosity, fines_content, concentration, saturation):
    """Eq. 2: dict phase -> volume fraction (-), arrays broadcast together."""
    porosity, fines_content, concentration, saturation = np.broadcast_arrays(
        *(np.asarray(v, dtype=np.float64) for v in (porosity, fines_content, concentration, saturation))
    )
    return {
        "solid_skeleton": (1.0 - fines_content) * (1.0 - porosity),
        "erodible_fines": fines_content * (1.0 - porosity),
        "water": (1.0 - concentration) * saturation * porosity,
        "fluidised_fines": concentration * saturation * porosity,
        "air": (1.0 - saturation) * porosity,
    }


def check_volume_fractions(porosity, fines_content, concentration, saturation, where=""):
    """Raise ValueError naming the first particle whose state puts a volume fraction outside [0, 1]."""
    for name, values in (("porosity", porosity), ("fines_content", fines_content),
                         ("concentration", concentration), ("saturation", saturation)):
        values = np.atleast_1d(np.asarray(values, dtype=np.float64))
        bad = np.flatnonzero(~((values >= 0.0) & (values <= 1.0)))
        if bad.size:
            raise ValueError(
                f"{name} = {float(values[bad[0]])!r} at particle {bad[0]}{where}: outside [0, 1] "
                f"({bad.size} particle{'s' if bad.size > 1 else ''} in all)"
            )


@dataclass(frozen=True)
class Densities:
    """Intrinsic densities (kg/m^3): solid grains (all solid phases), water, air."""

    solid: float = 2650.0
    water: float = 1000.0
    air: float = 1.2

    def __post_init__(self):
        for name in ("solid", "water", "air"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} density = {getattr(self, name)!r}: must be non-negative (kg/m^3)")

    def fluid(self, concentration):
        """Eq. 4: intrinsic density of the fluid mixture, (1 - C) rho_w + C rho_s."""
        concentration = np.asarray(concentration, dtype=np.float64)
        return python_function(fluid_density)(concentration, self.water, self.solid)

    def partial(self, porosity, fines_content, concentration, saturation):
        """Eqs. 3-5: dict with solid, fluid, air and total partial densities (kg/m^3)."""
        porosity = np.asarray(porosity, dtype=np.float64)
        saturation = np.asarray(saturation, dtype=np.float64)
        solid = (1.0 - porosity) * self.solid
        fluid = saturation * porosity * self.fluid(concentration)
        air = (1.0 - saturation) * porosity * self.air
        return {"solid": solid, "fluid": fluid, "air": air, "total": solid + fluid + air}

    def fines_masses(self, porosity, fines_content, concentration, saturation):
        """Erodible and fluidised fines per unit volume (kg/m^3)."""
        porosity = np.asarray(porosity, dtype=np.float64)
        return (
            np.asarray(fines_content) * (1.0 - porosity) * self.solid,
            np.asarray(concentration) * np.asarray(saturation) * porosity * self.solid,
        )

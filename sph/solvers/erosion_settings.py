"""Settings and errors shared by the erosion solvers of rigid soil (:mod:`sph.solvers.seepage_erosion`) and of
deforming soil (:mod:`sph.solvers.coupled_erosion`): the laws and coefficients of erosion, deposition, transport
and permeability (:class:`ErosionSettings`, SI units), the mixture balances and flow modes, and the error raised
when a volume fraction leaves [0, 1] or a saturation [S_res, S_sat]."""

from dataclasses import dataclass, field

import numpy as np

from sph.core.integrate import OutOfBoundsError
from sph.models.erosion import (DEPOSITION_LAWS, EROSION_LAWS, R_CRITICAL_GRADIENT, R_DEPOSITION_COEFFICIENT,
                                R_EROSION_COEFFICIENT, R_SATURATION_THRESHOLD, R_SOLID_DENSITY, R_WATER_DENSITY,
                                RATE_PARAMETER_COUNT, ULTIMATE_FINES, law_code)
from sph.models.hydraulics import (K_CLOGGING_COEFFICIENT, K_INITIAL_CONDUCTIVITY, K_INITIAL_POROSITY,
                                   K_PERMEABILITY_EXPONENT, K_RESIDUAL_PERMEABILITY, PERMEABILITY_MODELS,
                                   PERMEABILITY_PARAMETER_COUNT)
from sph.solvers.transport import SCHEMES

#: Balances of the erosion sources: "volume" (beta = 1, Eqs. 16-17) or "paper" (beta = rho_s / rho_f as printed).
MIXTURE_BALANCES = {"volume": 0, "paper": 1}

#: Rows of :meth:`ErosionSettings.codes`, the law codes of the rigid-soil loop: erosion law, ultimate fines
#: content, deposition law, permeability model, mixture balance, transport scheme, flow mode.
(L_EROSION_LAW, L_ULTIMATE, L_DEPOSITION_LAW, L_PERMEABILITY, L_MIXTURE, L_SCHEME, L_FLOW) = range(7)

#: The code of the paper's mixture balance, a compiled constant.
PAPER_BALANCE = MIXTURE_BALANCES["paper"]
#: "transient": the head follows Eq. 80. "steady": the head is held at its initial profile, which must then
#: be the steady solution (a saturated rigid specimen with constant k_sat, as in Sterpi's test, Sec. 4.4);
#: the explicit bound of Eq. 84 does not apply, only the advection bound.
FLOW_MODES = {"transient": 0, "steady": 1}
#: Round-off allowed outside [0, 1] before a volume fraction counts as broken (and outside [S_res, S_sat]
#: before a saturation does).
FRACTION_TOLERANCE = 1.0e-12


class VolumeFractionError(OutOfBoundsError):
    """A volume fraction left [0, 1] (a saturation [S_res, S_sat]); ``field``, ``particle`` (soil index),
    ``value``, ``bounds``, ``step`` say where."""

    def __init__(self, message, field_name, particle, value, step, bounds=(0.0, 1.0)):
        super().__init__(message, field_name, particle, value, bounds, step)


@dataclass(frozen=True)
class ErosionSettings:
    """Laws and coefficients of erosion, deposition, transport and permeability (SI units).

    erosion_law "law1" | "law2" | "law3"; erosion_coefficient lambda_e (1/m);
    ultimate_fines "constant" | "cividini_gioda" | "sterpi" with
    ultimate_parameters as in :func:`sph.models.erosion.ultimate_fines_content`;
    critical_gradient i_c (-); saturation_threshold (-) of the gate;
    deposition_law "none" | "law1" | "law2" | "law3" with deposition_coefficient
    lambda_d (1/m; s/m^2 for law 3); permeability "constant" | "kozeny_carman"
    | "modified_kozeny_carman" with permeability_exponent n_r, clogging_coefficient k_r
    (m^3/kg), residual_permeability k_a; solid_density rho_s (kg/m^3); water_density
    (kg/m^3); mixture_balance "volume" | "paper"; scheme "central" |
    "upwind" | "limited"; regularisation_interval (steps, 0 = never);
    inflow_concentration: face name -> C of the water entering there;
    flow "transient" | "steady" (:data:`FLOW_MODES`).
    """

    erosion_law: str = "law1"
    erosion_coefficient: float = 0.0
    ultimate_fines: str = "constant"
    ultimate_parameters: tuple = (0.0,)
    critical_gradient: float = 0.0
    saturation_threshold: float = 0.0
    deposition_law: str = "none"
    deposition_coefficient: float = 0.0
    permeability: str = "constant"
    permeability_exponent: float = 3.0
    clogging_coefficient: float = 0.0
    residual_permeability: float = 0.0
    solid_density: float = 2650.0
    water_density: float = 1000.0
    mixture_balance: str = "volume"
    scheme: str = "central"
    regularisation_interval: int = 0
    inflow_concentration: dict = field(default_factory=dict)
    flow: str = "transient"

    def __post_init__(self):
        law_code(FLOW_MODES, self.flow, "flow")
        if self.flow == "steady" and self.permeability != "constant":
            raise ValueError(f"flow = 'steady' needs permeability = 'constant', got {self.permeability!r}")
        law_code(EROSION_LAWS, self.erosion_law, "erosion_law")
        law_code(ULTIMATE_FINES, self.ultimate_fines, "ultimate_fines")
        law_code(DEPOSITION_LAWS, self.deposition_law, "deposition_law")
        law_code(PERMEABILITY_MODELS, self.permeability, "permeability")
        law_code(MIXTURE_BALANCES, self.mixture_balance, "mixture_balance")
        law_code(SCHEMES, self.scheme, "scheme")
        for name in ("erosion_coefficient", "deposition_coefficient", "critical_gradient", "clogging_coefficient",
                     "residual_permeability"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be non-negative")
        for name in ("solid_density", "water_density", "permeability_exponent"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be positive")
        if not 0.0 <= self.saturation_threshold <= 1.0:
            raise ValueError(f"saturation_threshold = {self.saturation_threshold!r}: must lie in [0, 1]")
        if int(self.regularisation_interval) != self.regularisation_interval or self.regularisation_interval < 0:
            raise ValueError(f"regularisation_interval = {self.regularisation_interval!r}: a non-negative integer")
        for face, value in self.inflow_concentration.items():
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"inflow_concentration.{face} = {value!r}: must lie in [0, 1]")

    def rate_parameters(self):
        """The compiled loops' rate parameters, by the R_ rows of :mod:`sph.models.erosion` (SI)."""
        values = np.zeros(RATE_PARAMETER_COUNT)
        values[[R_EROSION_COEFFICIENT, R_CRITICAL_GRADIENT, R_SATURATION_THRESHOLD, R_DEPOSITION_COEFFICIENT,
                R_SOLID_DENSITY, R_WATER_DENSITY]] = (
            self.erosion_coefficient, self.critical_gradient, self.saturation_threshold,
            self.deposition_coefficient, self.solid_density, self.water_density)
        return values

    def permeability_parameters(self, initial_porosity, initial_conductivity):
        """The vector of :func:`sph.models.hydraulics.saturated_conductivity_of` (its K_ rows) from the initial
        porosity phi_0 (-) and k_sat0 (m/s)."""
        values = np.zeros(PERMEABILITY_PARAMETER_COUNT)
        values[[K_INITIAL_POROSITY, K_INITIAL_CONDUCTIVITY, K_PERMEABILITY_EXPONENT, K_CLOGGING_COEFFICIENT,
                K_RESIDUAL_PERMEABILITY]] = (initial_porosity, initial_conductivity, self.permeability_exponent,
                                             self.clogging_coefficient, self.residual_permeability)
        return values

    def codes(self):
        """The law codes by the L_ rows above."""
        return (EROSION_LAWS[self.erosion_law], ULTIMATE_FINES[self.ultimate_fines],
                DEPOSITION_LAWS[self.deposition_law], PERMEABILITY_MODELS[self.permeability],
                MIXTURE_BALANCES[self.mixture_balance], SCHEMES[self.scheme], FLOW_MODES[self.flow])

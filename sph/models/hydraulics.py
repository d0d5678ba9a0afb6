r"""Hydraulic constitutive models (paper Sec. 2.6, Eqs. 46-49, 92-94).

Pressure head ``head`` (m) is negative in unsaturated soil; suction head is
``-head``. Every model saturates at ``head >= 0``.

Retention curves, degree of saturation :math:`S_r(h)`
    Gardner (Eq. 92): :math:`S_r = S_{res} + (S_{sat} - S_{res}) e^{-g_a |h|}`.
    van Genuchten (Eq. 47): :math:`S_r = S_{res} + (S_{sat} - S_{res}) [1 + (g_a |h|)^{g_n}]^{g_c}`,
    :math:`g_c = (1 - g_n)/g_n`.

Conductivity :math:`k(h)` (m/s)
    Gardner (Eqs. 92, 93): :math:`k = k_{sat} e^{-g_a |h|}`.
    Mualem-van Genuchten (Eq. 48): :math:`k = k_{sat} S_e^{g_l} [1 - (1 - S_e^{1/g_m})^{g_m}]^2`,
    :math:`g_m = (g_n - 1)/g_n`, :math:`S_e = (S_r - S_{res})/(S_{sat} - S_{res})`.
    (The paper prints the inner exponent as :math:`g_n/(g_n - 1) = 1/g_m`, the same.)

Storage coefficient of Eq. 46
    :math:`C_r = S_r \phi \gamma_f / K_f + \phi\, dS_r/dh` (1/m), with the
    analytical :math:`dS_r/dh`.

Saturated conductivity against porosity
    Kozeny-Carman (Eq. 49): :math:`k_{sat} = k_{sat0} \frac{(1-\phi_0)^2}{\phi_0^3}\frac{\phi^3}{(1-\phi)^2}`.
    Modified (Eq. 94): :math:`k_{sat} = k_{sat0} [(1 - f_r) k_a + f_r \phi/\phi_0]^{n_r} / (1 + 2.5 C)`,
    :math:`f_r = 1 - k_r m_{de}` (``m_de`` the deposited fines mass per unit volume, kg/m^3).

The compiled functions take a model code and a parameter vector, so the time
loops can evaluate them per particle; :class:`HydraulicModel` is the
validated, vectorised front end.
"""

from dataclasses import dataclass

import numpy as np

from sph.core.jit import inlined, parallel, prange, serial

RETENTION_MODELS = {"gardner": 0, "van_genuchten": 1}
CONDUCTIVITY_MODELS = {"gardner": 0, "mualem": 1}

# positions in the parameter vector of the compiled functions
_RESIDUAL, _SATURATED, _SHAPE_A, _SHAPE_N, _MUALEM_L, _K_SAT = range(6)


@inlined
def saturation_of(head, retention, parameters):
    """Degree of saturation S_r (-) at pressure head ``head`` (m)."""
    residual = parameters[_RESIDUAL]
    span = parameters[_SATURATED] - residual
    if head >= 0.0:
        return parameters[_SATURATED]
    suction = -head
    if retention == 0:
        return residual + span * np.exp(-parameters[_SHAPE_A] * suction)
    shape_n = parameters[_SHAPE_N]
    exponent = (1.0 - shape_n) / shape_n
    return residual + span * (1.0 + (parameters[_SHAPE_A] * suction) ** shape_n) ** exponent


@serial
def saturation_slope_of(head, retention, parameters):
    """dS_r/dh (1/m) at pressure head ``head`` (m); zero where saturated."""
    if head >= 0.0:
        return 0.0
    span = parameters[_SATURATED] - parameters[_RESIDUAL]
    shape_a = parameters[_SHAPE_A]
    suction = -head
    if retention == 0:
        # S = Sres + span exp(-a s), s = -h  =>  dS/dh = a span exp(-a s)
        return shape_a * span * np.exp(-shape_a * suction)
    shape_n = parameters[_SHAPE_N]
    exponent = (1.0 - shape_n) / shape_n
    power = (shape_a * suction) ** shape_n
    # dS/ds = span * exponent * (1 + p)^(exponent - 1) * n p / s ; dS/dh = -dS/ds
    return -span * exponent * (1.0 + power) ** (exponent - 1.0) * shape_n * power / suction


@inlined
def conductivity_of(head, retention, conductivity_model, parameters, saturated_conductivity):
    """k (m/s) at pressure head ``head`` (m) for a local saturated conductivity (m/s)."""
    if head >= 0.0:
        return saturated_conductivity
    if conductivity_model == 0:
        return saturated_conductivity * np.exp(-parameters[_SHAPE_A] * (-head))
    span = parameters[_SATURATED] - parameters[_RESIDUAL]
    effective = (saturation_of(head, retention, parameters) - parameters[_RESIDUAL]) / span
    if effective <= 0.0:
        return 0.0
    shape_m = (parameters[_SHAPE_N] - 1.0) / parameters[_SHAPE_N]
    inner = 1.0 - (1.0 - effective ** (1.0 / shape_m)) ** shape_m
    return saturated_conductivity * effective ** parameters[_MUALEM_L] * inner * inner


@inlined
def pore_water_compression(head, fluid_unit_weight, fluid_bulk_modulus):
    r"""The pore water's content per unit of its volume at zero pressure, :math:`1 + \gamma_f h / K_f` (-):
    the compressibility of Eq. 23 linearised, whose derivative gives the :math:`S_r\phi\gamma_f/K_f` of the
    storage of Eq. 46. The stored water is :math:`W = \phi S_r (1 + \gamma_f h / K_f)`. ``head`` h (m),
    ``fluid_unit_weight`` :math:`\gamma_f` (N/m^3), ``fluid_bulk_modulus`` :math:`K_f` (Pa); evaluated as
    ``1.0 + fluid_unit_weight * head / fluid_bulk_modulus``; ``sph.core.jit.python_function(pore_water_compression)``
    takes numpy arrays.
    """
    return 1.0 + fluid_unit_weight * head / fluid_bulk_modulus


@inlined
def storage_of(head, retention, parameters, porosity, fluid_unit_weight, fluid_bulk_modulus):
    """Storage coefficient C_r of Eq. 46 (1/m)."""
    saturation = saturation_of(head, retention, parameters)
    return saturation * porosity * fluid_unit_weight / fluid_bulk_modulus + porosity * saturation_slope_of(
        head, retention, parameters
    )


@dataclass(frozen=True)
class HydraulicModel:
    """A retention curve and a conductivity function with their parameters (validated).

    residual_saturation, saturated_saturation : S_res < S_sat <= 1 (-).
    shape_a : g_a (1/m), > 0.  shape_n : g_n (-), > 1 (van Genuchten only).
    mualem_exponent : g_l (-) of Eq. 48.  saturated_conductivity : k_sat (m/s), > 0.
    """

    retention: str
    conductivity: str
    residual_saturation: float
    saturated_saturation: float
    shape_a: float
    saturated_conductivity: float
    shape_n: float = 2.0
    mualem_exponent: float = 0.5

    def __post_init__(self):
        if self.retention not in RETENTION_MODELS:
            raise ValueError(f"retention = {self.retention!r}: use one of {', '.join(RETENTION_MODELS)}")
        if self.conductivity not in CONDUCTIVITY_MODELS:
            raise ValueError(f"conductivity = {self.conductivity!r}: use one of {', '.join(CONDUCTIVITY_MODELS)}")
        if not 0.0 <= self.residual_saturation < self.saturated_saturation <= 1.0:
            raise ValueError(
                f"residual_saturation = {self.residual_saturation!r}, saturated_saturation = "
                f"{self.saturated_saturation!r}: need 0 <= residual < saturated <= 1"
            )
        if not self.shape_a > 0.0:
            raise ValueError(f"shape_a = {self.shape_a!r}: must be positive (1/m)")
        if not self.shape_n > 1.0:
            raise ValueError(f"shape_n = {self.shape_n!r}: must exceed 1")
        if not self.saturated_conductivity > 0.0:
            raise ValueError(f"saturated_conductivity = {self.saturated_conductivity!r}: must be positive (m/s)")

    @property
    def codes(self):
        """(retention code, conductivity code) for the compiled functions."""
        return RETENTION_MODELS[self.retention], CONDUCTIVITY_MODELS[self.conductivity]

    @property
    def parameters(self):
        """Parameter vector of the compiled functions."""
        return np.array(
            [
                self.residual_saturation,
                self.saturated_saturation,
                self.shape_a,
                self.shape_n,
                self.mualem_exponent,
                self.saturated_conductivity,
            ]
        )

    def saturation(self, head):
        """S_r (-) at pressure heads ``head`` (m), array in, array out."""
        return self._map(_SATURATION, head)

    def saturation_slope(self, head):
        """dS_r/dh (1/m) at ``head`` (m)."""
        return self._map(_SLOPE, head)

    def hydraulic_conductivity(self, head, saturated_conductivity=None):
        """k (m/s) at ``head`` (m); ``saturated_conductivity`` overrides k_sat (m/s, e.g. from Eq. 94)."""
        k_sat = self.saturated_conductivity if saturated_conductivity is None else float(saturated_conductivity)
        return self._map(_CONDUCTIVITY, head, k_sat)

    def _map(self, quantity, head, saturated_conductivity=0.0):
        head = np.asarray(head, dtype=np.float64)
        flat = np.ascontiguousarray(head.ravel())
        out = np.empty_like(flat)
        retention, conductivity = self.codes
        _map_all(quantity, flat, retention, conductivity, self.parameters, saturated_conductivity, out)
        return out.reshape(head.shape)

    def storage(self, head, porosity, fluid_bulk_modulus, fluid_unit_weight=9810.0):
        """C_r of Eq. 46 (1/m) at ``head`` (m), porosity (-), K_f (Pa), gamma_f (N/m^3)."""
        return (self.saturation(head) * porosity * fluid_unit_weight / fluid_bulk_modulus
                + porosity * self.saturation_slope(head))


_SATURATION, _SLOPE, _CONDUCTIVITY = range(3)


@parallel
def _map_all(quantity, heads, retention, conductivity_model, parameters, saturated_conductivity, out):
    """Evaluate one hydraulic quantity at every head, in compiled code."""
    for i in prange(heads.shape[0]):
        if quantity == _SATURATION:
            out[i] = saturation_of(heads[i], retention, parameters)
        elif quantity == _SLOPE:
            out[i] = saturation_slope_of(heads[i], retention, parameters)
        else:
            out[i] = conductivity_of(heads[i], retention, conductivity_model, parameters, saturated_conductivity)


#: Saturated-conductivity models of an eroding soil: held constant, Kozeny-Carman (Eq. 49), modified (Eq. 94).
PERMEABILITY_MODELS = {"constant": 0, "kozeny_carman": 1, "modified_kozeny_carman": 2}
#: Rows of the parameter vector of :func:`saturated_conductivity_of`: phi_0 (-), k_sat0 (m/s), n_r (-),
#: k_r (m^3/kg), k_a (-); the case keys are ``permeability_exponent``, ``clogging_coefficient`` and
#: ``residual_permeability``.
(K_INITIAL_POROSITY, K_INITIAL_CONDUCTIVITY, K_PERMEABILITY_EXPONENT, K_CLOGGING_COEFFICIENT,
 K_RESIDUAL_PERMEABILITY) = range(5)
PERMEABILITY_PARAMETER_COUNT = 5


@serial
def saturated_conductivity_of(model, parameters, porosity, concentration, deposited_mass):
    """k_sat (m/s) of one particle; ``parameters`` by the K_ rows above: [phi_0, k_sat0 (m/s), n_r, k_r (m^3/kg), k_a].

    0 constant: k_sat0. 1 Kozeny-Carman (Eq. 49). 2 modified Kozeny-Carman
    (Eq. 94) with f_r = 1 - k_r m_de kept in [0, 1] (``deposited_mass`` m_de
    in kg/m^3, ``concentration`` C). Same formulas as :func:`kozeny_carman`
    and :func:`modified_kozeny_carman`, for the compiled time loops.
    """
    initial_porosity, initial_conductivity = parameters[K_INITIAL_POROSITY], parameters[K_INITIAL_CONDUCTIVITY]
    if model == 0:
        return initial_conductivity
    if model == 1:
        return (initial_conductivity * (1.0 - initial_porosity) ** 2 / initial_porosity**3
                * porosity**3 / (1.0 - porosity) ** 2)
    permeability_exponent = parameters[K_PERMEABILITY_EXPONENT]
    clogging_coefficient, residual_permeability = (parameters[K_CLOGGING_COEFFICIENT],
                                                   parameters[K_RESIDUAL_PERMEABILITY])
    clogging = min(max(1.0 - clogging_coefficient * deposited_mass, 0.0), 1.0)
    base = (1.0 - clogging) * residual_permeability + clogging * porosity / initial_porosity
    return initial_conductivity * base**permeability_exponent / (1.0 + 2.5 * concentration)


def kozeny_carman(porosity, initial_porosity, initial_conductivity):
    """Eq. 49: saturated conductivity (m/s) at ``porosity`` from its initial value (m/s, porosities -)."""
    porosity = np.asarray(porosity, dtype=np.float64)
    _check_porosity(porosity, "porosity")
    _check_porosity(initial_porosity, "initial_porosity")
    return (
        initial_conductivity
        * (1.0 - initial_porosity) ** 2
        / initial_porosity**3
        * porosity**3
        / (1.0 - porosity) ** 2
    )


def modified_kozeny_carman(
    porosity, concentration, deposited_mass, initial_porosity, initial_conductivity, permeability_exponent,
    clogging_coefficient, residual_permeability
):
    """Eq. 94: k_sat (m/s) with clogging by deposited fines and the fluid's concentration.

    porosity, initial_porosity (-); concentration C (-); deposited_mass m_de
    (kg/m^3); permeability_exponent n_r (-); clogging_coefficient k_r (m^3/kg);
    residual_permeability k_a (-). f_r = 1 - k_r m_de is kept in [0, 1].
    """
    porosity = np.asarray(porosity, dtype=np.float64)
    _check_porosity(porosity, "porosity")
    clogging = np.clip(1.0 - clogging_coefficient * np.asarray(deposited_mass, dtype=np.float64), 0.0, 1.0)
    base = (1.0 - clogging) * residual_permeability + clogging * porosity / initial_porosity
    return initial_conductivity * base**permeability_exponent / (1.0 + 2.5 * np.asarray(concentration,
                                                                                        dtype=np.float64))


def _check_porosity(value, name):
    value = np.asarray(value)
    if np.any((value <= 0.0) | (value >= 1.0)):
        raise ValueError(f"{name} = {value.tolist() if value.size < 6 else '...'}: must lie in (0, 1)")

r"""1D seepage-erosion column, finite volumes on FiPy (paper Sec. 4.5, rigid soil).

Independent of :mod:`sph`: every constitutive function is re-implemented here.
SI units throughout: z in m (vertical, positive upwards, 0 <= z <= L), t in s,
pressure head h in m, total head H = h + z in m, Darcy flux q in m/s (positive
upwards), rates in 1/s, densities in kg/m^3, pressure p_f = gamma_w h in Pa with
gamma_w = rho_w g.

Unknowns per cell
    pressure head h, porosity phi, concentration C (volume of fluidised fines per
    volume of pore fluid), deposited fines mass m_de (kg/m^3). The skeleton
    fraction n_ss = (1 - f_c0)(1 - phi_0) is constant, so the fines content is
    f_c = 1 - n_ss / (1 - phi), the exact solution of
    d f_c/dt = (f_c - 1) n_ex / (1 - phi) when d phi/dt = n_ex.

Constitutive functions (h < 0; for h >= 0: S_r = S_max, k = k_sat)
    * retention, van Genuchten:
      S_r = S_min + (S_max - S_min) [1 + (a|h|)^n]^((1 - n)/n);
      or Gardner: S_r = S_min + (S_max - S_min) exp(-a|h|);
    * conductivity, Gardner: k = k_sat exp(-a|h|) (the retention's a);
    * saturated conductivity: constant k_sat0, or modified Kozeny-Carman (paper
      Eq. 94) k_sat = k_sat0 [(1 - f_r) k_a + f_r phi/phi_0]^n_r / (1 + 2.5 C),
      f_r = max(1 - k_r m_de, 0);
    * erosion n_e >= 0: law1 lambda_e (f_c - f_cinf)|q|; law2
      lambda_e (1 - phi)(f_c - f_cinf)|q|; law3 lambda_e f_c |q|; laws 1 and 2
      vanish where f_c <= f_cinf; n_e = 0 unless i > i_c (1 + 1e-9) and
      S_r >= S_gate, i = |dH/dz|;
    * deposition n_d >= 0: none 0; law1 lambda_d C|q|; law2
      lambda_d (1 - phi) C|q|; law3 lambda_d (1 - phi) C |q|^2;
    * net exchange n_ex = n_e - n_d; mixture factor beta = 1 ("volume") or
      rho_s / rho_f, rho_f = (1 - C) rho_w + C rho_s ("paper").

Equations
    .. math::

        \frac{\partial W}{\partial t}
        = \frac{\partial}{\partial z}\left(k \frac{\partial H}{\partial z}\right) + \beta n_{ex},
        \qquad W = \phi S_r \left(1 + \frac{\gamma_w h}{K_f}\right),

    .. math::

        \frac{d\phi}{dt} = n_{ex}, \qquad \frac{d m_{de}}{dt} = \rho_s n_d, \qquad
        \frac{\partial (C w)}{\partial t} + \frac{\partial (C q)}{\partial z} = n_{ex}, \quad w = S_r \phi,
        \quad q = -k \frac{\partial H}{\partial z}.

    W is the stored water (pore fluid volume scaled by its density,
    rho / rho_w = 1 + p_f / K_f). Expanded, dW/dt =
    (1 + gamma_w h/K_f) d(phi S_r)/dt + (phi S_r gamma_w/K_f) dh/dt: the head
    equation d(phi S_r)/dt + (phi S_r gamma_w / K_f) dh/dt = ... of the
    specification up to a factor 1 + gamma_w h / K_f <= 1 + 2e-5 (h <= 4 m,
    K_f = 2e9 Pa) on its first term. This form is chosen because it makes the
    water balance of the stored water W against the face fluxes exact to the
    sweep tolerance. Its storage coefficient is
    C_r = dW/dh = phi [S_r gamma_w / K_f + (1 + gamma_w h / K_f) dS_r/dh].
    K_f = inf (rigid water) is allowed.

    The fines equation equals the paper's Eq. 76, S_r phi dC/dt + q dC/dz =
    n_ex (1 - beta C), after subtracting C times the head equation, up to the
    compressibility term C (d(phi S_r gamma_w h / K_f)/dt), of relative size
    gamma_w dh / K_f, that the paper drops too. The conservative form is solved
    for both mixture factors (the fines are conserved either way).

Boundary conditions
    Top face (z = L): head h_top (Dirichlet) or a prescribed inflow q_in (m/s,
    positive into the column). Bottom face (z = 0): head h_bottom or impervious.
    Fines: where q points into the column through a face, C_top q enters at the
    top and nothing (C = 0) at the bottom; where q points out, the cell value
    leaves with q (upwind).

Initial state
    h = h_bottom - z (hydrostatic, the water table at the base), phi = phi_0,
    C = 0, m_de = 0 (or ``initial_head`` if given).

Discretisation
    * Space: ``fipy.Grid1D`` of equal cells, values at the cell centres. Face
      conductivity: the harmonic mean of the two cells' k; at a head face the
      harmonic mean of the cell's k and of k(h_boundary) with the cell's k_sat,
      over the half-cell distance dx/2 (FiPy's ``DiffusionTerm`` with a value
      constraint on the face). The cell Darcy flux is the mean of its two face
      fluxes; the cell gradient is i = |q_cell| / k_cell.
    * Time: backward Euler. Each step is a sequence of sweeps m = 0, 1, ...;
      one sweep is
        1. head (FiPy: ``ImplicitSourceTerm(C_r^m/dt) == DiffusionTerm(k^m) +
           source``), the modified Picard form of Celia, Bouloutas & Zarba
           (1990): C_r^m (H^{m+1} - H^m)/dt + (W^m - W^n)/dt
           = d/dz(k^m dH^{m+1}/dz) + beta^m n_ex^m;
        2. face fluxes q^{m+1} = -k^m dH^{m+1}/dz (the very fluxes the head
           equation balanced), rates n_e, n_d from q^{m+1}, S_r(h^{m+1}),
           phi^m, C^m;
        3. local ODEs, backward Euler with these rates:
           phi^{m+1} = phi^n + dt n_ex, m_de^{m+1} = m_de^n + dt rho_s n_d;
        4. fines (FiPy: ``TransientTerm(w^{m+1} + dt q_out/dx) +
           UpwindConvectionTerm [+ CentralDifferenceConvectionTerm] == source``):
           (w^{m+1} C^{m+1} - w^n C^n)/dt + div(C q^{m+1}) = n_ex, with the
           same n_ex as in step 3, so the solid audit holds exactly (to
           round-off) after every sweep, converged or not.
      The step is accepted when a sweep changes H by less than
      ``head_tolerance`` (1e-10 m) and phi and C by less than
      ``concentration_tolerance`` (1e-12); the accepted state is that sweep's
      output. The converged state is the fully implicit backward Euler
      solution. The sweeps converge linearly (the lagged k of Picard); the
      iterate fed to the next sweep is Anderson-accelerated (depth 3, on
      (H, phi, C, m_de, n_ex) scaled by their tolerances), and the first
      iterate of a step is the linear extrapolation of the last two steps;
      both save sweeps.
    * Advection: "upwind" (first order) or "van_leer": face value
      C_f = C_U + psi (C_D - C_U)/2, psi = 2a/(a + b) if ab > 0 else 0,
      a = C_U - C_UU, b = C_D - C_U (van Leer's limiter), U/D the upwind and
      downwind cells; beyond a boundary cell the ghost 2 C_in - C_cell of an
      inflow face (the cell itself otherwise). The limiter is frozen within a
      sweep and written as an upwind term with velocity q (1 - theta) plus a
      central term with velocity q theta, theta = min(psi, 1); the part
      psi > 1 (which FiPy's upwind term cannot carry: a velocity of the wrong
      sign flips its upwind cell) is a deferred correction from the sweep's
      previous iterate. Converged sweeps give the implicit limited scheme;
      backward Euler being SSP for any step, it creates no new extrema.
    * FiPy's treatment of convection at exterior faces (checked with FiPy
      4.0.3): without a constraint an exterior face carries no convective
      flux (closed: mass piles up in the outflow cell). With a value
      constraint the implicit terms (``UpwindConvectionTerm``) take the
      constrained value on inflow and the cell value on outflow, but the
      explicit ones (``VanLeerConvectionTerm``, ``ExplicitUpwindConvectionTerm``)
      take the constrained value whichever way q points, so an outflow face
      constrained to 0 is closed. ``VanLeerConvectionTerm`` is moreover
      explicit in time (it reads ``var.old`` only, so sweeps do not update it)
      and its Courant correction |u| dt / dx assumes a unit transient
      coefficient, which is wrong for w = S_r phi. Hence here: no constraints
      on C and no convective flux through the exterior faces in FiPy; the
      outflow q_out C/dx of a boundary cell is implicit, carried by its
      transient coefficient ((w + dt q_out/dx)(C - C^n)/dt - q_out C^n/dx),
      the inflow is an explicit source (C_in q_in/dx), and the limiter is as
      above. The fines that cross the faces are tallied from these very
      terms.
    * Linear solves: FiPy's scipy ``LinearLUSolver`` (SuperLU), refined to a
      1e-14 relative residual. FiPy's assembly, not the solve, dominates the
      cost of a sweep, nearly independent of the cell count up to a few
      hundred cells.
    * Time steps: a geometric ramp, dt_k = min(first_time_step growth^k,
      time_step), each step shortened to land exactly on every output time;
      ``time_refinement`` r splits every step of that schedule into r equal
      parts, so :func:`richardson_in_time` (2 u(dt/2) - u(dt)) combines two
      runs on nested schedules.

Audits (per output time)
    * Solid: M = rho_s sum dx [(1 - phi) + C S_r phi] (skeleton + erodible and
      deposited fines + fluidised fines in the pores) plus the cumulative fines
      mass that left through the faces minus what entered, against M(0):
      drift (M(t) + out(t) - M(0)) / M(0).
    * Water: W_tot = sum dx W against the time-integrated face inflows and the
      exchange source sum dx beta n_ex: (W_tot(t) - W_tot(0) - in(t)) divided by
      max(|W_tot(t) - W_tot(0)|, gross in(t)).
"""

import math
import numbers
from dataclasses import dataclass, fields, replace
from typing import Callable, Optional

import numpy as np
from fipy import (CellVariable, CentralDifferenceConvectionTerm, DiffusionTerm, FaceVariable, Grid1D,
                  ImplicitSourceTerm, TransientTerm, UpwindConvectionTerm)
from fipy.solvers.scipy import LinearLUSolver

HOUR = 3600.0  # s

RETENTION_MODELS = ("van_genuchten", "gardner")
SATURATED_CONDUCTIVITY_MODELS = ("constant", "modified_kozeny_carman")
EROSION_LAWS = ("law1", "law2", "law3")
DEPOSITION_LAWS = ("none", "law1", "law2", "law3")
MIXTURE_BALANCES = ("volume", "paper")
TOP_KINDS = ("head", "flux")
BOTTOM_KINDS = ("head", "impervious")
ADVECTION_SCHEMES = ("upwind", "van_leer")
GATE_MARGIN = 1e-9  # relative round-off margin of the critical-gradient gate (docs/decisions.md D8)


# --------------------------------------------------------------------------
# Problem
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class ErosionColumnProblem:
    """A rigid soil column under seepage with internal erosion (SI units).

    Attributes
    ----------
    height : column height L (m); 0 <= z <= L, z upwards.
    initial_fines : initial fines content f_c0 (-), in [0, 1).
    initial_porosity : initial porosity phi_0 (-), in (0, 1).
    fluid_bulk_modulus : K_f (Pa), > 0; inf = rigid water.
    top_kind : "head" (pressure head ``top_head``) or "flux" (inflow ``top_inflow``).
    top_head : h_top (m), for top_kind "head".
    top_inflow : prescribed flux into the column through the top (m/s, > 0 = downward infiltration).
    bottom_kind : "head" (pressure head ``bottom_head``) or "impervious".
    bottom_head : h_bottom (m); also sets the initial water table (h = h_bottom - z).
    top_concentration : C of the fluid entering through the top, C_top (-).
    retention : "van_genuchten" or "gardner".
    retention_a : a (1/m) of the retention and of Gardner's conductivity, > 0.
    retention_n : van Genuchten n (-), > 1 (unused for Gardner).
    saturation_min, saturation_max : S_min, S_max (-), 0 <= S_min < S_max <= 1.
    saturated_conductivity_model : "constant" or "modified_kozeny_carman".
    saturated_conductivity : k_sat0 (m/s), > 0.
    kozeny_exponent : n_r (-) of Eq. 94.
    kozeny_ka : k_a (-) of Eq. 94, >= 0.
    kozeny_kr : k_r (m^3/kg) of Eq. 94, >= 0.
    erosion_law : "law1", "law2" or "law3".
    erosion_coefficient : lambda_e (1/m), >= 0.
    ultimate_fines : f_cinf (-), in [0, 1).
    critical_gradient : i_c (-), >= 0.
    gate_saturation : S_gate (-): no erosion where S_r < S_gate.
    deposition_law : "none", "law1", "law2" or "law3".
    deposition_coefficient : lambda_d (1/m; s/m^2 for law3), >= 0.
    grain_density : rho_s (kg/m^3), > 0.
    mixture_balance : "volume" (beta = 1) or "paper" (beta = rho_s / rho_f).
    water_density : rho_w (kg/m^3), > 0.
    gravity : g (m/s^2), > 0.
    initial_head : optional callable z (m, array) -> h (m) replacing the hydrostatic start.
    """

    height: float
    initial_fines: float
    initial_porosity: float
    fluid_bulk_modulus: float
    top_kind: str
    top_head: float
    bottom_kind: str
    bottom_head: float
    top_concentration: float
    retention: str
    retention_a: float
    retention_n: float
    saturation_min: float
    saturation_max: float
    saturated_conductivity_model: str
    saturated_conductivity: float
    kozeny_exponent: float
    kozeny_ka: float
    kozeny_kr: float
    erosion_law: str
    erosion_coefficient: float
    ultimate_fines: float
    critical_gradient: float
    gate_saturation: float
    deposition_law: str
    deposition_coefficient: float
    grain_density: float
    top_inflow: float = 0.0
    mixture_balance: str = "volume"
    water_density: float = 1000.0
    gravity: float = 9.81
    initial_head: Optional[Callable] = None

    @classmethod
    def paper(cls, **changes):
        """Ma et al. (2022) Sec. 4.5, Table 4, in SI; ``changes`` override fields by name."""
        values = dict(
            height=6.0,
            initial_fines=0.2,
            initial_porosity=0.36,
            fluid_bulk_modulus=2e9,
            top_kind="head",
            top_head=4.0,
            bottom_kind="head",
            bottom_head=0.0,
            top_concentration=0.0,
            retention="van_genuchten",
            retention_a=0.5,
            retention_n=1.8,
            saturation_min=0.0,
            saturation_max=1.0,
            saturated_conductivity_model="modified_kozeny_carman",
            saturated_conductivity=0.18 / HOUR,
            kozeny_exponent=3.0,
            kozeny_ka=0.0,
            kozeny_kr=0.012,
            erosion_law="law1",
            erosion_coefficient=0.4,
            ultimate_fines=0.0,
            critical_gradient=0.0,
            gate_saturation=0.0,
            deposition_law="law1",
            deposition_coefficient=0.2,
            grain_density=2656.0,
            mixture_balance="volume",
        )
        unknown = sorted(set(changes) - {field.name for field in fields(cls)})
        if unknown:
            raise ValueError(f"ErosionColumnProblem.paper: unknown field(s) {unknown}")
        values.update(changes)
        return cls(**values)

    def __post_init__(self):
        choices = (
            ("top_kind", TOP_KINDS),
            ("bottom_kind", BOTTOM_KINDS),
            ("retention", RETENTION_MODELS),
            ("saturated_conductivity_model", SATURATED_CONDUCTIVITY_MODELS),
            ("erosion_law", EROSION_LAWS),
            ("deposition_law", DEPOSITION_LAWS),
            ("mixture_balance", MIXTURE_BALANCES),
        )
        for name, allowed in choices:
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"{name} = {value!r}: expected one of {allowed}")
        for field in fields(self):
            if field.name in dict(choices) or field.name == "initial_head":
                continue
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"{field.name} = {value!r}: must be a real number")
            if math.isnan(value) or (math.isinf(value) and field.name != "fluid_bulk_modulus"):
                raise ValueError(f"{field.name} = {value!r}: must be finite")
        positive = ("height", "retention_a", "saturated_conductivity", "grain_density", "water_density", "gravity")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be positive")
        non_negative = (
            "kozeny_ka", "kozeny_kr", "erosion_coefficient", "critical_gradient",
            "deposition_coefficient", "top_concentration",
        )
        for name in non_negative:
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be >= 0")
        if not 0.0 < self.initial_porosity < 1.0:
            raise ValueError(f"initial_porosity = {self.initial_porosity!r}: must lie in (0, 1)")
        if not 0.0 <= self.initial_fines < 1.0:
            raise ValueError(f"initial_fines = {self.initial_fines!r}: must lie in [0, 1)")
        if not 0.0 <= self.ultimate_fines < 1.0:
            raise ValueError(f"ultimate_fines = {self.ultimate_fines!r}: must lie in [0, 1)")
        if not self.fluid_bulk_modulus > 0.0:
            raise ValueError(f"fluid_bulk_modulus = {self.fluid_bulk_modulus!r}: must be positive (Pa), inf allowed")
        if not 0.0 <= self.saturation_min < 1.0:
            raise ValueError(f"saturation_min = {self.saturation_min!r}: must lie in [0, 1)")
        if not self.saturation_min < self.saturation_max <= 1.0:
            raise ValueError(
                f"saturation_max = {self.saturation_max!r}: must satisfy saturation_min = "
                f"{self.saturation_min!r} < saturation_max <= 1"
            )
        if self.retention == "van_genuchten" and not self.retention_n > 1.0:
            raise ValueError(f"retention_n = {self.retention_n!r}: van Genuchten n must be > 1")
        if not 0.0 <= self.gate_saturation <= 1.0:
            raise ValueError(f"gate_saturation = {self.gate_saturation!r}: must lie in [0, 1]")
        if not self.top_concentration <= 1.0:
            raise ValueError(f"top_concentration = {self.top_concentration!r}: must lie in [0, 1]")
        if self.initial_head is not None and not callable(self.initial_head):
            raise ValueError(f"initial_head = {self.initial_head!r}: must be None or a callable z -> head (m)")

    @property
    def unit_weight(self):
        """gamma_w = rho_w g (Pa/m)."""
        return self.water_density * self.gravity

    @property
    def skeleton_fraction(self):
        """n_ss = (1 - f_c0)(1 - phi_0) (-), constant on rigid soil."""
        return (1.0 - self.initial_fines) * (1.0 - self.initial_porosity)


# --------------------------------------------------------------------------
# Constitutive functions (plain arrays)
# --------------------------------------------------------------------------
def saturation(problem, head):
    """S_r(h) (-): van Genuchten or Gardner retention for h < 0, S_max for h >= 0."""
    suction = np.maximum(-np.asarray(head, dtype=np.float64), 0.0)
    span = problem.saturation_max - problem.saturation_min
    if problem.retention == "gardner":
        return problem.saturation_min + span * np.exp(-problem.retention_a * suction)
    exponent = (1.0 - problem.retention_n) / problem.retention_n
    return problem.saturation_min + span * (1.0 + (problem.retention_a * suction) ** problem.retention_n) ** exponent


def saturation_slope(problem, head):
    """dS_r/dh (1/m); 0 for h >= 0.

    van Genuchten: (S_max - S_min) (n - 1) a (a|h|)^(n-1) [1 + (a|h|)^n]^((1 - 2n)/n);
    Gardner: (S_max - S_min) a exp(-a|h|).
    """
    head = np.asarray(head, dtype=np.float64)
    suction = np.maximum(-head, 0.0)
    span = problem.saturation_max - problem.saturation_min
    a = problem.retention_a
    if problem.retention == "gardner":
        slope = span * a * np.exp(-a * suction)
    else:
        n = problem.retention_n
        scaled = a * suction
        slope = span * (n - 1.0) * a * scaled ** (n - 1.0) * (1.0 + scaled**n) ** ((1.0 - 2.0 * n) / n)
    return np.where(head < 0.0, slope, 0.0)


def relative_conductivity(problem, head):
    """Gardner k / k_sat = exp(-a|h|) for h < 0, 1 for h >= 0 (-)."""
    suction = np.maximum(-np.asarray(head, dtype=np.float64), 0.0)
    return np.exp(-problem.retention_a * suction)


def saturated_conductivity(problem, porosity, concentration, deposited_mass):
    """k_sat (m/s): k_sat0, or Eq. 94 k_sat0 [(1 - f_r) k_a + f_r phi/phi_0]^n_r / (1 + 2.5 C),
    f_r = max(1 - k_r m_de, 0)."""
    porosity = np.asarray(porosity, dtype=np.float64)
    if problem.saturated_conductivity_model == "constant":
        return np.full(porosity.shape, problem.saturated_conductivity)
    retained = np.maximum(1.0 - problem.kozeny_kr * np.asarray(deposited_mass, dtype=np.float64), 0.0)
    base = (1.0 - retained) * problem.kozeny_ka + retained * porosity / problem.initial_porosity
    return problem.saturated_conductivity * base**problem.kozeny_exponent / (1.0 + 2.5 * np.asarray(concentration))


def fines_content(problem, porosity):
    """f_c = 1 - n_ss / (1 - phi) (-)."""
    return 1.0 - problem.skeleton_fraction / (1.0 - np.asarray(porosity, dtype=np.float64))


def water_content(problem, porosity, head):
    """Stored water W = phi S_r (1 + gamma_w h / K_f) (m^3/m^3)."""
    head = np.asarray(head, dtype=np.float64)
    return porosity * saturation(problem, head) * (1.0 + problem.unit_weight * head / problem.fluid_bulk_modulus)


def storage_coefficient(problem, porosity, head):
    """C_r = dW/dh = phi [S_r gamma_w / K_f + (1 + gamma_w h / K_f) dS_r/dh] (1/m)."""
    head = np.asarray(head, dtype=np.float64)
    compressibility = problem.unit_weight / problem.fluid_bulk_modulus
    return porosity * (
        saturation(problem, head) * compressibility + (1.0 + compressibility * head) * saturation_slope(problem, head)
    )


def erosion_rate(problem, porosity, darcy_speed, gradient, saturation_degree):
    """n_e (1/s) of the problem's erosion law, behind the gate i > i_c (1 + 1e-9), S_r >= S_gate."""
    porosity = np.asarray(porosity, dtype=np.float64)
    fines = fines_content(problem, porosity)
    coefficient = problem.erosion_coefficient
    if problem.erosion_law == "law3":
        rate = coefficient * np.maximum(fines, 0.0) * darcy_speed
    else:
        excess = np.maximum(fines - problem.ultimate_fines, 0.0)
        rate = coefficient * excess * darcy_speed
        if problem.erosion_law == "law2":
            rate = rate * (1.0 - porosity)
    open_gate = (gradient > problem.critical_gradient * (1.0 + GATE_MARGIN)) & (
        saturation_degree >= problem.gate_saturation
    )
    return np.where(open_gate, rate, 0.0)


def deposition_rate(problem, porosity, concentration, darcy_speed):
    """n_d (1/s) of the problem's deposition law (C < 0 from round-off counts as 0)."""
    concentration = np.maximum(np.asarray(concentration, dtype=np.float64), 0.0)
    coefficient = problem.deposition_coefficient
    if problem.deposition_law == "none":
        return np.zeros_like(concentration)
    if problem.deposition_law == "law1":
        return coefficient * concentration * darcy_speed
    if problem.deposition_law == "law2":
        return coefficient * (1.0 - porosity) * concentration * darcy_speed
    return coefficient * (1.0 - porosity) * concentration * darcy_speed**2


def mixture_factor(problem, concentration):
    """beta (-): 1 ("volume") or rho_s / ((1 - C) rho_w + C rho_s) ("paper")."""
    concentration = np.asarray(concentration, dtype=np.float64)
    if problem.mixture_balance == "volume":
        return np.ones_like(concentration)
    fluid_density = (1.0 - concentration) * problem.water_density + concentration * problem.grain_density
    return problem.grain_density / fluid_density


def harmonic_mean(first, second):
    """2 a b / (a + b), 0 where a + b = 0."""
    total = first + second
    return np.divide(2.0 * first * second, total, out=np.zeros_like(total), where=total > 0.0)


# --------------------------------------------------------------------------
# Time steps and Richardson extrapolation
# --------------------------------------------------------------------------
def _check_output_times(output_times):
    times = np.atleast_1d(np.asarray(output_times, dtype=np.float64))
    if times.ndim != 1 or times.size == 0:
        raise ValueError(f"output_times = {output_times!r}: expected a non-empty 1D sequence (s)")
    if not np.all(np.isfinite(times)) or times[0] < 0.0 or np.any(np.diff(times) < 0.0):
        raise ValueError(f"output_times = {output_times!r}: must be finite, >= 0 and non-decreasing (s)")
    return times


def step_schedule(output_times, time_step, first_time_step=None, growth=1.0, time_refinement=1):
    """End times of the backward Euler steps (s), and the index of the step that ends on each output time.

    dt_k = min(first_time_step growth^k, time_step); a step that would pass an
    output time (or stop within 1e-9 dt of it) is shortened to land on it, and
    the ramp carries on. Every step is then split into ``time_refinement`` equal
    parts. Returns (end_times, output_step_index), index -1 for t = 0.
    """
    output_times = _check_output_times(output_times)
    if not (math.isfinite(time_step) and time_step > 0.0):
        raise ValueError(f"time_step = {time_step!r}: must be positive and finite (s)")
    first = time_step if first_time_step is None else first_time_step
    if not (math.isfinite(first) and 0.0 < first <= time_step):
        raise ValueError(f"first_time_step = {first_time_step!r}: must lie in (0, time_step = {time_step!r}] (s)")
    if not (math.isfinite(growth) and growth >= 1.0):
        raise ValueError(f"growth = {growth!r}: must be >= 1")
    if not (isinstance(time_refinement, int) and time_refinement >= 1):
        raise ValueError(f"time_refinement = {time_refinement!r}: must be an integer >= 1")
    ends, output_index = [], []
    time, count = 0.0, 0
    for output_time in output_times:
        while True:
            size = min(first * growth**count, time_step)
            if output_time - time <= 1e-9 * size:
                break
            new_time = output_time if output_time - (time + size) <= 1e-9 * size else time + size
            for part in range(1, time_refinement + 1):
                ends.append(time + (new_time - time) * part / time_refinement)
            ends[-1] = new_time
            time = new_time
            count += 1
        output_index.append(len(ends) - 1)
    return np.array(ends), np.array(output_index, dtype=np.int64)


# --------------------------------------------------------------------------
# FiPy equations
# --------------------------------------------------------------------------
def _lu_solver():
    """FiPy's scipy LU solver, with up to 3 refinement passes to a 1e-14 relative residual."""
    return LinearLUSolver(tolerance=1e-14, iterations=3)


def limiter_split(concentration, face_flux, bottom_inflow_value, top_inflow_value):
    """van Leer's limiter on the interior faces, split for the FiPy terms.

    Parameters: cell concentrations (N,), face fluxes q (N + 1,) (m/s, + up),
    the C of fluid entering through the bottom / top face.
    Returns (theta, correction), each (N - 1,) over the interior faces: the
    central weight theta = min(psi, 1) and the deferred flux
    q (psi - theta)(C_D - C_U)/2 (m/s), so that the face flux is
    q [C_U + psi (C_D - C_U)/2].
    """
    concentration = np.asarray(concentration, dtype=np.float64)
    interior_flux = face_flux[1:-1]
    bottom_ghost = 2.0 * bottom_inflow_value - concentration[0] if face_flux[0] > 0.0 else concentration[0]
    top_ghost = 2.0 * top_inflow_value - concentration[-1] if face_flux[-1] < 0.0 else concentration[-1]
    extended = np.concatenate(([bottom_ghost], concentration, [top_ghost]))  # extended[k] = cell k - 1
    lower, upper = concentration[:-1], concentration[1:]
    upward = interior_flux > 0.0
    upwind = np.where(upward, lower, upper)
    downwind = np.where(upward, upper, lower)
    far_upwind = np.where(upward, extended[:-3], extended[3:])
    upstream_step = upwind - far_upwind
    downstream_step = downwind - upwind
    same_sign = upstream_step * downstream_step > 0.0
    psi = np.zeros_like(interior_flux)
    psi[same_sign] = 2.0 * upstream_step[same_sign] / (upstream_step[same_sign] + downstream_step[same_sign])
    theta = np.minimum(psi, 1.0)
    correction = interior_flux * (psi - theta) * downstream_step / 2.0
    return theta, correction


class _TransportEquation:
    """(w C - w^n C^n)/dt + d(C q)/dz = source on a FiPy Grid1D, with the column's in/outflow faces."""

    def __init__(self, mesh, cell_size, advection):
        if advection not in ADVECTION_SCHEMES:
            raise ValueError(f"advection = {advection!r}: expected one of {ADVECTION_SCHEMES}")
        self.cell_size = cell_size
        self.advection = advection
        self.cell_count = mesh.numberOfCells
        self.concentration = CellVariable(mesh=mesh, value=0.0, hasOld=True)
        self.water = CellVariable(mesh=mesh, value=1.0)
        self.upwind_velocity = FaceVariable(mesh=mesh, rank=1, value=0.0)
        self.central_velocity = FaceVariable(mesh=mesh, rank=1, value=0.0)
        self.source = CellVariable(mesh=mesh, value=0.0)
        left = TransientTerm(coeff=self.water) + UpwindConvectionTerm(coeff=self.upwind_velocity)
        if advection == "van_leer":
            left = left + CentralDifferenceConvectionTerm(coeff=self.central_velocity)
        self.equation = left == self.source
        self.solver = _lu_solver()

    def solve(self, previous, water_previous, water, face_flux, exchange, time_step, iterate,
              bottom_inflow_value, top_inflow_value):
        """One linear solve; returns (C (N,), fines flux out through the bottom, through the top (m/s)).

        ``previous``, ``water_previous``: C^n, w^n; ``water``: w^{n+1}; ``face_flux``: q (N + 1,);
        ``exchange``: n_ex (1/s); ``iterate``: the C that freezes the limiter.
        """
        count, dx = self.cell_count, self.cell_size
        interior_flux = face_flux[1:-1]
        if self.advection == "van_leer":
            theta, correction = limiter_split(iterate, face_flux, bottom_inflow_value, top_inflow_value)
        else:
            theta, correction = np.zeros(count - 1), np.zeros(count - 1)
        upwind_velocity = np.zeros(count + 1)
        central_velocity = np.zeros(count + 1)
        upwind_velocity[1:-1] = interior_flux * (1.0 - theta)
        central_velocity[1:-1] = interior_flux * theta
        bottom_out, bottom_in = max(-face_flux[0], 0.0), max(face_flux[0], 0.0)
        top_out, top_in = max(face_flux[-1], 0.0), max(-face_flux[-1], 0.0)
        outflow = np.zeros(count)
        inflow = np.zeros(count)
        outflow[0] += bottom_out / dx
        outflow[-1] += top_out / dx
        inflow[0] += bottom_in * bottom_inflow_value / dx
        inflow[-1] += top_in * top_inflow_value / dx
        deferred = np.zeros(count + 1)
        deferred[1:-1] = correction
        source = exchange - (water - water_previous) * previous / time_step + inflow - np.diff(deferred) / dx

        # the outflow q_out C / dx, implicit in C, rides on the transient coefficient:
        # (w + dt q_out/dx)(C - C^n)/dt = w (C - C^n)/dt + q_out C/dx - q_out C^n/dx
        self.water.setValue(water + time_step * outflow)
        self.upwind_velocity.setValue(upwind_velocity[np.newaxis, :])
        self.central_velocity.setValue(central_velocity[np.newaxis, :])
        self.source.setValue(source - outflow * previous)
        self.concentration.setValue(previous)
        self.concentration.updateOld()
        self.equation.solve(var=self.concentration, dt=time_step, solver=self.solver)
        concentration = np.array(self.concentration.value, dtype=np.float64)
        bottom_flux = bottom_out * concentration[0] - bottom_in * bottom_inflow_value
        top_flux = top_out * concentration[-1] - top_in * top_inflow_value
        return concentration, bottom_flux, top_flux


class _HeadEquation:
    """Modified Picard head equation on a FiPy Grid1D, solved for the total head H = h + z."""

    def __init__(self, mesh, problem, initial_total_head):
        self.total_head = CellVariable(mesh=mesh, value=initial_total_head)
        self.storage = CellVariable(mesh=mesh, value=0.0)
        self.face_conductivity = FaceVariable(mesh=mesh, value=0.0)
        self.source = CellVariable(mesh=mesh, value=0.0)
        if problem.top_kind == "head":
            self.total_head.constrain(problem.top_head + problem.height, mesh.facesRight)
        if problem.bottom_kind == "head":
            self.total_head.constrain(problem.bottom_head, mesh.facesLeft)
        self.equation = ImplicitSourceTerm(coeff=self.storage) == (
            DiffusionTerm(coeff=self.face_conductivity) + self.source
        )
        self.solver = _lu_solver()

    def solve(self, storage, face_conductivity, source):
        """storage C_r/dt (1/s), face k (N + 1,) (m/s), source (1/s); returns H (N,) (m)."""
        self.storage.setValue(storage)
        self.face_conductivity.setValue(face_conductivity)
        self.source.setValue(source)
        self.equation.solve(var=self.total_head, solver=self.solver)
        return np.array(self.total_head.value, dtype=np.float64)


# --------------------------------------------------------------------------
# Column solver
# --------------------------------------------------------------------------
class _Anderson:
    """Anderson acceleration (Walker & Ni, SIAM J. Numer. Anal. 49 (2011) 1715) of the sweep map G.

    With f = (G(x) - x) / scales and the last ``depth`` differences dF, dG of f and G,
    x_next = G(x) - dG gamma, gamma = argmin |f - dF gamma|. depth 0 = plain sweeps. Only
    the iterate is mixed: the state a step accepts is always a plain sweep's output.
    """

    def __init__(self, depth, scales):
        self.depth = depth
        self.scales = scales
        self.previous = None  # (f, g) of the last call
        self.residual_steps, self.value_steps = [], []

    def next(self, state, mapped):
        """Next iterate from the iterate ``state`` and its image ``mapped`` (tuples of arrays)."""
        sizes = [part.size for part in state]
        iterate, image = np.concatenate(state), np.concatenate(mapped)
        residual = (image - iterate) / self.scales
        if self.depth > 0 and self.previous is not None:
            self.residual_steps.append(residual - self.previous[0])
            self.value_steps.append(image - self.previous[1])
            del self.residual_steps[: -self.depth], self.value_steps[: -self.depth]
        self.previous = (residual, image)
        if self.depth == 0 or not self.residual_steps:
            return mapped
        coefficients = np.linalg.lstsq(np.array(self.residual_steps).T, residual, rcond=None)[0]
        accelerated = image - np.array(self.value_steps).T @ coefficients
        return tuple(np.split(accelerated, np.cumsum(sizes)[:-1]))


# --------------------------------------------------------------------------
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class ErosionColumnSolution:
    """Result of :func:`solve_erosion_column`; field arrays are (times, cells), SI units.

    centres : (N,) cell centres z (m); times : output times (s);
    head h (m), saturation S_r (-), porosity phi (-), fines_content f_c (-),
    concentration C (-), deposited_mass m_de (kg/m^3), conductivity k (m/s),
    saturated_conductivity k_sat (m/s), erosion_rate n_e and deposition_rate n_d (1/s),
    darcy_flux q at the cells (m/s, + up), pressure p_f = gamma_w h (Pa);
    solid_audit : relative solid-mass drift per output time (module docstring);
    water_balance : relative water-balance error per output time;
    fines_outflow : cumulative fines mass out minus in through the faces (kg/m^2) per output time;
    step_times : end time of every step (s); sweeps : sweeps per step.
    """

    centres: np.ndarray
    times: np.ndarray
    head: np.ndarray
    saturation: np.ndarray
    porosity: np.ndarray
    fines_content: np.ndarray
    concentration: np.ndarray
    deposited_mass: np.ndarray
    conductivity: np.ndarray
    saturated_conductivity: np.ndarray
    erosion_rate: np.ndarray
    deposition_rate: np.ndarray
    darcy_flux: np.ndarray
    pressure: np.ndarray
    solid_audit: np.ndarray
    water_balance: np.ndarray
    fines_outflow: np.ndarray
    step_times: np.ndarray
    sweeps: np.ndarray

    FIELDS = (
        "head", "saturation", "porosity", "fines_content", "concentration", "deposited_mass",
        "conductivity", "saturated_conductivity", "erosion_rate", "deposition_rate", "darcy_flux", "pressure",
    )

    def at(self, name, z, time_index):
        """Field ``name`` at heights ``z`` (m) and output ``time_index``, linear between cell centres."""
        return np.interp(z, self.centres, getattr(self, name)[time_index])


def _face_conductivity(problem, conductivity, saturated):
    """Face k (N + 1,) (m/s): harmonic means inside; at a head face the harmonic mean of the cell's k
    and k(h_boundary) with the cell's k_sat; 0 at flux and impervious faces (FiPy then adds no flux)."""
    faces = np.zeros(conductivity.size + 1)
    faces[1:-1] = harmonic_mean(conductivity[:-1], conductivity[1:])
    if problem.bottom_kind == "head":
        boundary = saturated[0] * relative_conductivity(problem, problem.bottom_head)
        faces[0] = harmonic_mean(conductivity[:1], np.atleast_1d(boundary))[0]
    if problem.top_kind == "head":
        boundary = saturated[-1] * relative_conductivity(problem, problem.top_head)
        faces[-1] = harmonic_mean(conductivity[-1:], np.atleast_1d(boundary))[0]
    return faces


def _face_fluxes(problem, face_conductivity, total_head, cell_size):
    """Darcy flux q (N + 1,) (m/s, + up) through every face, as the head equation balances it."""
    flux = np.zeros(total_head.size + 1)
    flux[1:-1] = -face_conductivity[1:-1] * np.diff(total_head) / cell_size
    half = cell_size / 2.0
    if problem.bottom_kind == "head":
        flux[0] = -face_conductivity[0] * (total_head[0] - problem.bottom_head) / half
    if problem.top_kind == "head":
        flux[-1] = -face_conductivity[-1] * (problem.top_head + problem.height - total_head[-1]) / half
    else:
        flux[-1] = -problem.top_inflow
    return flux


def _rates(problem, porosity, concentration, saturation_degree, conductivity, face_flux):
    """(n_e, n_d, cell q, |q|, i) from the face fluxes; i = |q_cell| / k_cell (0 where k = 0)."""
    cell_flux = 0.5 * (face_flux[:-1] + face_flux[1:])
    speed = np.abs(cell_flux)
    gradient = np.divide(speed, conductivity, out=np.zeros_like(speed), where=conductivity > 0.0)
    erosion = erosion_rate(problem, porosity, speed, gradient, saturation_degree)
    deposition = deposition_rate(problem, porosity, concentration, speed)
    return erosion, deposition, cell_flux


def solve_erosion_column(
    problem,
    cell_count,
    output_times,
    time_step=10.0,
    advection="van_leer",
    *,
    first_time_step=0.01,
    growth=1.25,
    time_refinement=1,
    head_tolerance=1e-10,
    concentration_tolerance=1e-12,
    anderson_depth=3,
    max_sweeps=100,
):
    """Solve the erosion column of ``problem`` (module docstring) up to max(output_times).

    Parameters
    ----------
    problem : :class:`ErosionColumnProblem`.
    cell_count : number of equal cells N (dx = L / N).
    output_times : non-decreasing times (s) at which the fields are stored (0 = initial state).
    time_step : largest backward Euler step (s).
    advection : "van_leer" (default) or "upwind".
    first_time_step, growth : geometric ramp of the steps, dt_k = min(first growth^k, time_step) (s, -).
    time_refinement : split every step of the schedule into this many (for Richardson in time).
    head_tolerance : sweep tolerance on max|H^{m+1} - H^m| (m).
    concentration_tolerance : sweep tolerance on max|C^{m+1} - C^m| and max|phi^{m+1} - phi^m| (-).
    anderson_depth : Anderson acceleration of the sweeps over this many previous sweeps (0 = plain sweeps).
    max_sweeps : RuntimeError if a step has not converged after this many sweeps.

    Returns
    -------
    :class:`ErosionColumnSolution`.
    """
    if not isinstance(problem, ErosionColumnProblem):
        raise ValueError(f"problem = {problem!r}: expected an ErosionColumnProblem")
    if not (isinstance(cell_count, numbers.Integral) and cell_count >= 2):
        raise ValueError(f"cell_count = {cell_count!r}: must be an integer >= 2")
    if not (head_tolerance > 0.0 and concentration_tolerance > 0.0):
        raise ValueError(
            f"head_tolerance = {head_tolerance!r}, concentration_tolerance = {concentration_tolerance!r}: "
            "must be positive"
        )
    if not (isinstance(max_sweeps, int) and max_sweeps >= 2):
        raise ValueError(f"max_sweeps = {max_sweeps!r}: must be an integer >= 2")
    output_times = _check_output_times(output_times)
    step_ends, output_steps = step_schedule(output_times, time_step, first_time_step, growth, time_refinement)

    cell_count = int(cell_count)
    dx = problem.height / cell_count
    mesh = Grid1D(nx=cell_count, dx=dx)
    centres = np.array(mesh.cellCenters.value[0], dtype=np.float64)

    if problem.initial_head is None:
        head = problem.bottom_head - centres
    else:
        head = np.broadcast_to(np.asarray(problem.initial_head(centres), dtype=np.float64), centres.shape).copy()
    if not np.all(np.isfinite(head)):
        raise ValueError("initial_head: returned non-finite values")
    porosity = np.full(cell_count, problem.initial_porosity)
    concentration = np.zeros(cell_count)
    deposited = np.zeros(cell_count)

    head_equation = _HeadEquation(mesh, problem, head + centres)
    transport = _TransportEquation(mesh, dx, advection)
    bottom_inflow_value, top_inflow_value = 0.0, problem.top_concentration
    no_fines_anywhere = top_inflow_value == 0.0  # no fines enter; C stays 0 until an exchange starts

    def solid_volume(porosity_now, concentration_now, head_now):
        fines_in_pores = concentration_now * saturation(problem, head_now) * porosity_now
        return dx * float(np.sum((1.0 - porosity_now) + fines_in_pores))

    def stored_water(porosity_now, head_now):
        return dx * float(np.sum(water_content(problem, porosity_now, head_now)))

    def diagnose(head_now, porosity_now, concentration_now, deposited_now, face_flux):
        saturated = saturated_conductivity(problem, porosity_now, concentration_now, deposited_now)
        conductivity = saturated * relative_conductivity(problem, head_now)
        degree = saturation(problem, head_now)
        erosion, deposition, cell_flux = _rates(
            problem, porosity_now, concentration_now, degree, conductivity, face_flux
        )
        return dict(
            head=head_now.copy(), saturation=degree, porosity=porosity_now.copy(),
            fines_content=fines_content(problem, porosity_now), concentration=concentration_now.copy(),
            deposited_mass=deposited_now.copy(), conductivity=conductivity, saturated_conductivity=saturated,
            erosion_rate=erosion, deposition_rate=deposition, darcy_flux=cell_flux,
            pressure=problem.unit_weight * head_now,
        )

    initial_solid = solid_volume(porosity, concentration, head)
    initial_water = stored_water(porosity, head)
    saturated = saturated_conductivity(problem, porosity, concentration, deposited)
    face_k = _face_conductivity(problem, saturated * relative_conductivity(problem, head), saturated)
    face_flux = _face_fluxes(problem, face_k, head + centres, dx)
    exchange = np.zeros(cell_count)
    old_exchange = exchange

    snapshots = {name: [] for name in ErosionColumnSolution.FIELDS}
    solid_drift, water_errors, outflows = [], [], []
    fines_out_total = 0.0  # m^3 of fines per m^2, out minus in
    water_in_total = 0.0
    water_gross_total = 0.0
    sweep_counts = []

    def record():
        for name, values in diagnose(head, porosity, concentration, deposited, face_flux).items():
            snapshots[name].append(values)
        solid = solid_volume(porosity, concentration, head)
        solid_drift.append((solid + fines_out_total - initial_solid) / initial_solid)
        change = stored_water(porosity, head) - initial_water
        scale = max(abs(change), water_gross_total, np.finfo(float).eps * initial_water)
        water_errors.append((change - water_in_total) / scale)
        outflows.append(problem.grain_density * fines_out_total)

    pending = list(output_steps)
    while pending and pending[0] == -1:
        record()
        pending.pop(0)

    def sweep(state, old, dt):
        """One sweep (module docstring): head, rates, local ODEs, fines. ``state`` and the result are
        (H, phi, C, m_de, n_ex); also returns the face fluxes, the exchange source of the head equation
        (m/s per m^2) and the fines fluxes out through the bottom and top (m/s)."""
        total_head_now, porosity_now, concentration_now, deposited_now, exchange_now = state
        head_old_step, porosity_old_step, concentration_old_step, deposited_old_step, water_old, fluid_old = old
        head_now = total_head_now - centres
        saturated_now = saturated_conductivity(problem, porosity_now, concentration_now, deposited_now)
        conductivity_now = saturated_now * relative_conductivity(problem, head_now)
        face_k_now = _face_conductivity(problem, conductivity_now, saturated_now)
        storage = storage_coefficient(problem, porosity_now, head_now)
        beta_exchange = mixture_factor(problem, concentration_now) * exchange_now
        source = storage * total_head_now / dt - (water_content(problem, porosity_now, head_now) - water_old) / dt
        source = source + beta_exchange
        if problem.top_kind == "flux":
            source[-1] += problem.top_inflow / dx
        new_total_head = head_equation.solve(storage / dt, face_k_now, source)
        new_head = new_total_head - centres
        flux = _face_fluxes(problem, face_k_now, new_total_head, dx)
        degree = saturation(problem, new_head)
        conductivity = saturated_now * relative_conductivity(problem, new_head)
        erosion, deposition, _ = _rates(problem, porosity_now, concentration_now, degree, conductivity, flux)
        new_exchange = erosion - deposition
        new_porosity = porosity_old_step + dt * new_exchange
        new_deposited = deposited_old_step + dt * problem.grain_density * deposition
        if no_fines_anywhere and not np.any(concentration_old_step) and not np.any(new_exchange):
            # nothing to carry: C = 0 solves the fines equation exactly
            new_concentration, bottom_out, top_out = np.zeros(cell_count), 0.0, 0.0
        else:
            new_concentration, bottom_out, top_out = transport.solve(
                concentration_old_step, fluid_old, degree * new_porosity, flux, new_exchange, dt, concentration_now,
                bottom_inflow_value, top_inflow_value,
            )
        new_state = (new_total_head, new_porosity, new_concentration, new_deposited, new_exchange)
        return new_state, flux, dx * float(np.sum(beta_exchange)), bottom_out, top_out

    time = 0.0
    previous_step, previous_state = None, None
    for step_index, new_time in enumerate(step_ends):
        dt = new_time - time
        head_old, porosity_old, concentration_old, deposited_old = head, porosity, concentration, deposited
        old = (
            head_old, porosity_old, concentration_old, deposited_old,
            water_content(problem, porosity_old, head_old), saturation(problem, head_old) * porosity_old,
        )
        state = (head + centres, porosity, concentration, deposited, exchange)
        if previous_state is not None:  # linear extrapolation in time: the first iterate of the step
            ratio = dt / previous_step
            state = tuple(now + (now - before) * ratio for now, before in zip(state, previous_state))
        scales = np.concatenate([
            np.full(cell_count, head_tolerance), np.full(cell_count, concentration_tolerance),
            np.full(cell_count, concentration_tolerance),
            np.full(cell_count, problem.grain_density * concentration_tolerance),
            np.full(cell_count, concentration_tolerance / dt),
        ])
        accelerator = _Anderson(anderson_depth, scales)
        sweeps = 0
        while True:
            new_state, face_flux, source_in, bottom_out, top_out = sweep(state, old, dt)
            sweeps += 1
            changes = [float(np.max(np.abs(new - now))) for new, now in zip(new_state[:3], state[:3])]
            if not all(np.isfinite(change) for change in changes):
                raise RuntimeError(f"sweeps diverged at t = {new_time!r} s (step {step_index})")
            if (
                changes[0] < head_tolerance
                and changes[1] < concentration_tolerance
                and changes[2] < concentration_tolerance
            ):
                state = new_state
                break
            if sweeps >= max_sweeps:
                raise RuntimeError(
                    f"no convergence in max_sweeps = {max_sweeps} at t = {new_time!r} s: max|dH| = {changes[0]:.3e} m, "
                    f"max|dphi| = {changes[1]:.3e}, max|dC| = {changes[2]:.3e}"
                )
            state = accelerator.next(state, new_state)
        total_head, porosity, concentration, deposited, exchange = state
        head = total_head - centres
        fines_out_total += dt * (bottom_out + top_out)
        water_in_total += dt * (face_flux[0] - face_flux[-1] + source_in)
        water_gross_total += dt * (abs(face_flux[0]) + abs(face_flux[-1]) + abs(source_in))
        sweep_counts.append(sweeps)
        previous_step = dt
        previous_state = (head_old + centres, porosity_old, concentration_old, deposited_old, old_exchange)
        old_exchange = exchange
        time = new_time
        while pending and pending[0] == step_index:
            record()
            pending.pop(0)

    return ErosionColumnSolution(
        centres=centres,
        times=output_times.copy(),
        **{name: np.array(values) for name, values in snapshots.items()},
        solid_audit=np.array(solid_drift),
        water_balance=np.array(water_errors),
        fines_outflow=np.array(outflows),
        step_times=step_ends,
        sweeps=np.array(sweep_counts, dtype=np.int64),
    )


def richardson_in_time(coarse, fine):
    """2 u(dt/2) - u(dt) for every field of two :class:`ErosionColumnSolution` on nested schedules
    (``time_refinement`` 1 and 2, same grid and output times); audits and step data from ``fine``."""
    if coarse.centres.shape != fine.centres.shape or not np.array_equal(coarse.times, fine.times):
        raise ValueError("richardson_in_time: the two solutions must share the grid and the output times")
    extrapolated = {name: 2.0 * getattr(fine, name) - getattr(coarse, name) for name in ErosionColumnSolution.FIELDS}
    return replace(fine, **extrapolated)


def solve_erosion_column_richardson(problem, cell_count, output_times, **options):
    """:func:`solve_erosion_column` at ``time_refinement`` 1 and 2, combined by :func:`richardson_in_time`."""
    if "time_refinement" in options:
        raise ValueError("solve_erosion_column_richardson: time_refinement is set here (1 and 2)")
    coarse = solve_erosion_column(problem, cell_count, output_times, time_refinement=1, **options)
    fine = solve_erosion_column(problem, cell_count, output_times, time_refinement=2, **options)
    return richardson_in_time(coarse, fine)


# --------------------------------------------------------------------------
# Transport alone (self-verification)
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class AdvectionSolution:
    """Result of :func:`advect_profile`: centres (N,) (m), times (s), concentration (times, N),
    net fines volume out through the faces per output time (m^3/m^2), sweeps per step."""

    centres: np.ndarray
    times: np.ndarray
    concentration: np.ndarray
    outflow: np.ndarray
    sweeps: np.ndarray


def advect_profile(
    initial_profile,
    length,
    cell_count,
    darcy_flux,
    output_times,
    time_step,
    advection="van_leer",
    *,
    water=1.0,
    inflow_concentration=0.0,
    time_refinement=1,
    tolerance=1e-12,
    anderson_depth=3,
    max_sweeps=200,
):
    """Advect C with the column's transport code: w dC/dt + d(C q)/dz = 0, uniform q and w, no exchange.

    ``initial_profile``: callable z (m) -> C (-) at t = 0, sampled at the cell centres; ``length`` (m);
    ``darcy_flux`` q (m/s, + up; C moves at q / w); ``water`` w (-); ``inflow_concentration``: C of the
    fluid entering through the inflow face. Steps of ``time_step`` (s) land on the output times; the
    limiter is iterated (sweeps, Anderson-accelerated over ``anderson_depth`` sweeps) until
    max|C^{m+1} - C^m| < ``tolerance``.
    """
    if not (math.isfinite(length) and length > 0.0):
        raise ValueError(f"length = {length!r}: must be positive (m)")
    if not (isinstance(cell_count, numbers.Integral) and cell_count >= 3):
        raise ValueError(f"cell_count = {cell_count!r}: must be an integer >= 3")
    if not (math.isfinite(water) and water > 0.0):
        raise ValueError(f"water = {water!r}: must be positive")
    if not math.isfinite(darcy_flux):
        raise ValueError(f"darcy_flux = {darcy_flux!r}: must be finite (m/s)")
    output_times = _check_output_times(output_times)
    step_ends, output_steps = step_schedule(output_times, time_step, time_refinement=time_refinement)
    cell_count = int(cell_count)
    dx = length / cell_count
    mesh = Grid1D(nx=cell_count, dx=dx)
    centres = np.array(mesh.cellCenters.value[0], dtype=np.float64)
    concentration = np.asarray(initial_profile(centres), dtype=np.float64).copy()
    transport = _TransportEquation(mesh, dx, advection)
    face_flux = np.full(cell_count + 1, float(darcy_flux))
    water_cells = np.full(cell_count, float(water))
    exchange = np.zeros(cell_count)
    snapshots, outflows, sweep_counts = [], [], []
    outflow_total = 0.0
    previous_concentration = None  # C of the step before, for the extrapolated first iterate
    pending = list(output_steps)
    while pending and pending[0] == -1:
        snapshots.append(concentration.copy())
        outflows.append(outflow_total)
        pending.pop(0)
    time = 0.0
    for step_index, new_time in enumerate(step_ends):
        dt = new_time - time
        previous = concentration
        iterate = previous if previous_concentration is None else 2.0 * previous - previous_concentration
        previous_concentration = previous
        accelerator = _Anderson(anderson_depth, np.full(cell_count, tolerance))
        for sweep in range(1, max_sweeps + 1):
            new, bottom_out, top_out = transport.solve(
                previous, water_cells, water_cells, face_flux, exchange, dt, iterate,
                inflow_concentration, inflow_concentration,
            )
            change = float(np.max(np.abs(new - iterate)))
            if advection == "upwind" or change < tolerance:
                break
            (iterate,) = accelerator.next((iterate,), (new,))
        else:
            raise RuntimeError(f"advect_profile: limiter sweeps did not converge at t = {new_time!r} s ({change:.3e})")
        concentration = new
        outflow_total += dt * (bottom_out + top_out)
        sweep_counts.append(sweep)
        time = new_time
        while pending and pending[0] == step_index:
            snapshots.append(concentration.copy())
            outflows.append(outflow_total)
            pending.pop(0)
    return AdvectionSolution(
        centres=centres, times=output_times.copy(), concentration=np.array(snapshots),
        outflow=np.array(outflows), sweeps=np.array(sweep_counts, dtype=np.int64),
    )

r"""Material-point integrator of the suction/erosion-dependent Drucker-Prager model (paper Sec. 2.8).

Independent of :mod:`sph`: the reference for the SPH implementation of Eqs. 51-65,
which uses the paper's one-shot semi-implicit corrector of Table 2. This module uses a
different algorithm, a FULLY IMPLICIT (backward Euler) return map, iterated to
convergence, with the strength variables (softening, dilatancy) evaluated at the end
of the step.

Conventions
    SI units (Pa, s, -); angles in degrees in the parameters, radians inside. Tension
    positive; the stress is the effective stress, a 3x3 tensor in plane strain
    (eps_zz = 0, sigma_zz kept). Small strains, additive split eps = eps_e + eps_p.
    Invariants: I1 = tr(sigma), s = sigma - I1/3 I, J2 = s:s / 2.

Strength (the paper's Eqs. 51-58; p_s the suction, fc the fines content)
    .. math::

        r &= \mathrm{clip}\left(\frac{f_c - f_{c\infty}}{f_{c0} - f_{c\infty}}, 0, 1\right)
            \qquad \text{(erosion factor, Eqs. 57-58)} \\
        \varphi'_{peak} &= \varphi'_{res} + (\varphi'_{pk0} - \varphi'_{res})\, r, \qquad
        c'_{peak} = c'_{res} + (c'_{pk0} - c'_{res})\, r \\
        \varphi' &= \varphi'_{res} + (\varphi'_{peak} - \varphi'_{res}) e^{-\eta \varepsilon_p^{eq}}, \qquad
        c' = c'_{res} + (c'_{peak} - c'_{res}) e^{-\eta \varepsilon_p^{eq}} \quad (55, 56) \\
        \varphi_s &= \varphi_{s0}\, \hat p_s / p_{atm} \quad (53), \qquad
        c_s = c_{s0} \left[1 - e^{-B_s \hat p_s / p_{atm}}\right] \quad (54), \qquad
        \hat p_s = \max(p_s, 0) \\
        \varphi &= \min(\varphi' + \varphi_s,\ \varphi_{cap}) \quad (51), \qquad c = c' + c_s \quad (52) \\
        \psi &= \psi_0 e^{-\alpha \varepsilon_p^{eq}} \quad (62)

    B_s is dimensionless (it multiplies p_s / p_atm in Eq. 54); p_atm = 101 kPa as in
    the paper. Only the effective parts soften and erode; the suction parts do not.
    The cap phi_cap (default 89 deg) bounds Eq. 53, which grows without limit;
    where phi_s0 = 0 it is inactive. Negative suction (positive
    pore pressure) is taken as zero suction: the saturated strength.

Yield function and plastic potential (Eqs. 59-61, plane-strain Mohr-Coulomb match,
with the k_c typo of Eq. 60 corrected, docs/errata.md E12)
    .. math::

        f &= \alpha_\varphi I_1 + \sqrt{J_2} - k_c, \qquad
        \alpha_\varphi = \frac{\tan\varphi}{\sqrt{9 + 12\tan^2\varphi}}, \qquad
        k_c = \frac{3 c}{\sqrt{9 + 12 \tan^2\varphi}} \\
        g &= \alpha_\psi I_1 + \sqrt{J_2}, \qquad
        \frac{\partial g}{\partial \sigma} = \alpha_\psi \mathbf I + \frac{\mathbf s}{2\sqrt{J_2}}

    with alpha_psi the same function of psi. The equivalent plastic shear strain
    accumulates the norm of the deviatoric plastic strain increment (the text after
    Eq. 56: eps_p^eq = (e_p : e_p)^0.5, e_p deviatoric), times a configurable factor m:

    .. math::

        d\varepsilon_p^{eq} = m \sqrt{\mathrm{dev}(d\boldsymbol\epsilon_p) : \mathrm{dev}(d\boldsymbol\epsilon_p)}
            = \frac{m}{\sqrt 2}\, d\lambda \quad \text{(on the cone)},

    m = 1 by default; m = sqrt(2/3) gives the von Mises-type measure that the sqrt(2/3)
    in the denominator of Table 2 suggests.

Elasticity
    sigma = K tr(eps_e) I + 2 G dev(eps_e), K = E / (3 (1 - 2 nu)), G = E / (2 (1 + nu)).

Return map (backward Euler, the algorithm of this module)
    Per step with velocity gradient L (constant over the step, L_ij = dv_i/dx_j) and
    step dt: d eps = sym(L) dt, and with the Jaumann option the spin W = skew(L) rotates
    the old stress by Q = exp(W dt) (Rodrigues' formula), the exact solution of the
    spin part d sigma/dt = W sigma - sigma W of the Jaumann rate over the step:

    .. math::

        \boldsymbol\sigma^{tr} = \mathbf Q \boldsymbol\sigma_n \mathbf Q^T + \mathbf D^e : d\boldsymbol\epsilon .

    Sign of the spin: W = (L - L^T) / 2 and the Jaumann rate d sigma/dt = D^e : D + W sigma
    - sigma W, so a rigid rotation R carries sigma_0 to R sigma_0 R^T. The paper's Eq. 65,
    d sigma = ... - d omega . sigma + sigma . d omega, is this only if d omega = -W dt,
    i.e. omega_ij = (dv_j/dx_i - dv_i/dx_j) / 2; with d omega = +W dt it would turn the
    stress against the body. Table 2's additive spin term is the forward-Euler form of
    the same rotation and differs from Q sigma Q^T by O((|W| dt)^2) per step.

    Strength is evaluated with the suction and fines content of the END of the step.
    If f(sigma_tr, eps_eq_n) <= 0 the step is elastic (sigma = sigma_tr, exact).
    Otherwise the implicit equations

    .. math::

        \boldsymbol\sigma_{n+1} = \boldsymbol\sigma^{tr} - d\lambda\, \mathbf D^e :
            \frac{\partial g}{\partial \boldsymbol\sigma}\Big|_{n+1}, \qquad
        \varepsilon^{eq}_{n+1} = \varepsilon^{eq}_n + \frac{m}{\sqrt 2} d\lambda, \qquad
        f(\boldsymbol\sigma_{n+1}, \varepsilon^{eq}_{n+1}) = 0,

    (flow direction, alpha_psi, alpha_phi and k_c all at n+1) reduce exactly, because
    D^e is isotropic and the deviatoric flow is along s_{n+1}, which is then parallel
    to s_tr, to one scalar equation in d lambda:

    .. math::

        \sqrt{J_2^{n+1}} = \sqrt{J_2^{tr}} - G\, d\lambda, \qquad
        I_1^{n+1} = I_1^{tr} - 9 K \alpha_\psi(\varepsilon^{eq}_{n+1})\, d\lambda, \\
        F(d\lambda) = \alpha_\varphi(\varepsilon^{eq}_{n+1}) I_1^{n+1} + \sqrt{J_2^{n+1}}
            - k_c(\varepsilon^{eq}_{n+1}) = 0 .

    F is solved by Newton's method with the analytic derivative, safeguarded by
    bisection on the bracket [0, sqrt(J2_tr)/G], to |F| <= NEWTON_TOLERANCE (1e-12)
    times the stress scale k_c(eps_n) + |alpha_phi I1_tr| + sqrt(J2_tr); at most
    NEWTON_MAX_ITERATIONS (60), else RuntimeError.

Apex (the tension limit of the cone)
    The cone return is valid only while sqrt(J2_{n+1}) >= 0, i.e. d lambda <=
    sqrt(J2_tr)/G. If F(sqrt(J2_tr)/G) > 0 the return would cross the apex, and the
    stress returns to the apex instead: s_{n+1} = 0, dev(d eps_p) = s_tr / (2 G),
    eps_eq_{n+1} = eps_eq_n + m sqrt(J2_tr) / (sqrt 2 G) (explicit: the strength depends
    only on the deviatoric plastic strain), I1_{n+1} = k_c / alpha_phi at eps_eq_{n+1},
    and the plastic volumetric strain is (I1_tr - I1_{n+1}) / (3 K). No separate
    tension cut-off is used: the apex I1 = k_c / alpha_phi is the tensile limit.

The SPH side must give the same answer to first order in the step (Table 2 and this
return map agree as dt -> 0); this module itself is first order in the step and
exact for elastic steps and for rigid rotations.
"""

import math
from dataclasses import dataclass

import numpy as np

NEWTON_TOLERANCE = 1e-12
NEWTON_MAX_ITERATIONS = 60

ELASTIC, CONE, APEX = 0, 1, 2

SECTION_4_1_SUCTIONS = (0.0, 10.0e3, 20.0e3)
SECTION_4_1_EROSION_DEGREES = (0.0, 0.25, 0.5)
DEFAULT_INITIAL_STRESS = -50.0e3


def _finite(value):
    return isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)


@dataclass(frozen=True)
class DruckerPragerParameters:
    """Parameters of the suction/erosion-dependent Drucker-Prager model (Eqs. 51-62).

    Defaults: the Sec. 4.1 simple-shear set of this project, i.e. the
    strength set of Table 5 with B_s = 10 instead of Table 5's 200. Reason: Eq. 54
    with B_s = 200 gives c_s = c_s0 (1 - exp(-200 p_s / 101 kPa)), already 86 % of
    c_s0 at 1 kPa and 100.000 % at 10 and 20 kPa, so those suctions would not differ;
    B_s = 10 (a suction scale p_atm / B_s = 10.1 kPa) gives c_s / c_s0 = 0.628 at 10 kPa
    and 0.862 at 20 kPa.

    Attributes (angles in degrees, stored as given)
    ----------
    young_modulus : E (Pa), > 0. Table 5: 2 MPa.
    poisson_ratio : nu (-), in (-1, 0.5). Table 5: 0.3.
    peak_friction_angle : phi'_pk0, initial (uneroded) peak effective friction angle (deg), in (0, 90).
    residual_friction_angle : phi'_res (deg), in (0, 90), <= peak_friction_angle.
    peak_cohesion : c'_pk0, initial peak effective cohesion (Pa), >= 0.
    residual_cohesion : c'_res (Pa), in [0, peak_cohesion].
    suction_friction_angle : phi_s0 of Eq. 53 (deg), in [0, 90). Table 5: 0.
    suction_cohesion : c_s0 of Eq. 54, the largest cohesion gain by suction (Pa), >= 0.
        Table 5: c_s = 500 Pa at 6 kPa suction with B_s = 200, i.e. c_s0 = 500 Pa.
    suction_cohesion_rate : B_s of Eq. 54 (dimensionless), >= 0.
    softening_rate : eta of Eqs. 55-56 (-), >= 0.
    dilatancy_decay : alpha of Eq. 62 (-), >= 0.
    initial_dilatancy_angle : psi_0 (deg), in [0, 90).
    initial_fines : fc0 (-), in (0, 1]. Table 5: 0.1.
    ultimate_fines : fc_inf of Eqs. 57-58 (-), in [0, initial_fines). Sec. 4.6: 0.
    atmospheric_pressure : p_atm (Pa), > 0. The paper: 101 kPa.
    friction_cap : upper bound of the total friction angle phi' + phi_s (deg), in
        [peak_friction_angle, 90).
    equivalent_strain_factor : m in d eps_eq = m |dev d eps_p| (-), > 0; 1 reads the
        text after Eq. 56, sqrt(2/3) the factor of Table 2.
    """

    young_modulus: float = 2.0e6
    poisson_ratio: float = 0.3
    peak_friction_angle: float = 35.0
    residual_friction_angle: float = 25.0
    peak_cohesion: float = 1000.0
    residual_cohesion: float = 0.0
    suction_friction_angle: float = 0.0
    suction_cohesion: float = 500.0
    suction_cohesion_rate: float = 10.0
    softening_rate: float = 2.0
    dilatancy_decay: float = 25.0
    initial_dilatancy_angle: float = 5.0
    initial_fines: float = 0.1
    ultimate_fines: float = 0.0
    atmospheric_pressure: float = 101.0e3
    friction_cap: float = 89.0
    equivalent_strain_factor: float = 1.0

    def __post_init__(self):
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not _finite(value):
                raise ValueError(f"{name} = {value!r}: must be a finite number")
        if not self.young_modulus > 0.0:
            raise ValueError(f"young_modulus = {self.young_modulus!r}: must be positive (Pa)")
        if not -1.0 < self.poisson_ratio < 0.5:
            raise ValueError(f"poisson_ratio = {self.poisson_ratio!r}: must lie in (-1, 0.5)")
        for name in ("peak_friction_angle", "residual_friction_angle"):
            value = getattr(self, name)
            if not 0.0 < value < 90.0:
                raise ValueError(f"{name} = {value!r}: must lie in (0, 90) degrees")
        if not self.residual_friction_angle <= self.peak_friction_angle:
            raise ValueError(
                f"residual_friction_angle = {self.residual_friction_angle!r}: must not exceed "
                f"peak_friction_angle = {self.peak_friction_angle!r} (degrees)"
            )
        for name in ("peak_cohesion", "residual_cohesion", "suction_cohesion"):
            value = getattr(self, name)
            if not value >= 0.0:
                raise ValueError(f"{name} = {value!r}: must be non-negative (Pa)")
        if not self.residual_cohesion <= self.peak_cohesion:
            raise ValueError(
                f"residual_cohesion = {self.residual_cohesion!r}: must not exceed "
                f"peak_cohesion = {self.peak_cohesion!r} (Pa)"
            )
        for name in ("suction_friction_angle", "initial_dilatancy_angle"):
            value = getattr(self, name)
            if not 0.0 <= value < 90.0:
                raise ValueError(f"{name} = {value!r}: must lie in [0, 90) degrees")
        for name in ("suction_cohesion_rate", "softening_rate", "dilatancy_decay"):
            value = getattr(self, name)
            if not value >= 0.0:
                raise ValueError(f"{name} = {value!r}: must be non-negative")
        if not 0.0 < self.initial_fines <= 1.0:
            raise ValueError(f"initial_fines = {self.initial_fines!r}: must lie in (0, 1]")
        if not 0.0 <= self.ultimate_fines < self.initial_fines:
            raise ValueError(
                f"ultimate_fines = {self.ultimate_fines!r}: must lie in [0, initial_fines = {self.initial_fines!r})"
            )
        if not self.atmospheric_pressure > 0.0:
            raise ValueError(f"atmospheric_pressure = {self.atmospheric_pressure!r}: must be positive (Pa)")
        if not self.peak_friction_angle <= self.friction_cap < 90.0:
            raise ValueError(
                f"friction_cap = {self.friction_cap!r}: must lie in [peak_friction_angle = "
                f"{self.peak_friction_angle!r}, 90) degrees"
            )
        if not self.equivalent_strain_factor > 0.0:
            raise ValueError(f"equivalent_strain_factor = {self.equivalent_strain_factor!r}: must be positive")

    @property
    def bulk_modulus(self):
        """K = E / (3 (1 - 2 nu)) (Pa)."""
        return self.young_modulus / (3.0 * (1.0 - 2.0 * self.poisson_ratio))

    @property
    def shear_modulus(self):
        """G = E / (2 (1 + nu)) (Pa)."""
        return self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))

    def fines_for_erosion(self, degree):
        """Fines content fc = fc0 (1 - degree) for a degree of erosion in [0, 1] (Sec. 4.1)."""
        degree = float(degree)
        if not 0.0 <= degree <= 1.0:
            raise ValueError(f"degree = {degree!r}: must lie in [0, 1]")
        return self.initial_fines * (1.0 - degree)


@dataclass(frozen=True)
class Strength:
    """Strength at one state and its derivatives with respect to eps_eq (per unit strain).

    friction_angle, dilatancy_angle in degrees; cohesion (total c, Pa); alpha_friction =
    alpha_phi (-), yield_cohesion = k_c (Pa), alpha_dilatancy = alpha_psi (-); the
    ``d_*`` fields are d/d eps_eq of alpha_phi (-), k_c (Pa) and alpha_psi (-).
    """

    friction_angle: float
    cohesion: float
    dilatancy_angle: float
    alpha_friction: float
    yield_cohesion: float
    alpha_dilatancy: float
    d_alpha_friction: float
    d_yield_cohesion: float
    d_alpha_dilatancy: float


def _alpha_and_slope(angle_rad):
    """alpha(a) = tan a / sqrt(9 + 12 tan^2 a) and d alpha / d a = 9 sec^2 a / (9 + 12 tan^2 a)^(3/2)."""
    tangent = math.tan(angle_rad)
    root = math.sqrt(9.0 + 12.0 * tangent * tangent)
    secant2 = 1.0 + tangent * tangent
    return tangent / root, 9.0 * secant2 / root**3, root, tangent, secant2


def erosion_factor(parameters, fines_content):
    """r = clip((fc - fc_inf) / (fc0 - fc_inf), 0, 1) of Eqs. 57-58 (-)."""
    p = parameters
    ratio = (float(fines_content) - p.ultimate_fines) / (p.initial_fines - p.ultimate_fines)
    return min(max(ratio, 0.0), 1.0)


def strength(parameters, equivalent_plastic_strain, suction, fines_content):
    """Strength (Eqs. 51-62) at eps_eq (-), suction p_s (Pa) and fines content fc (-); see the module docstring."""
    p = parameters
    strain = float(equivalent_plastic_strain)
    suction = max(float(suction), 0.0)
    ratio = erosion_factor(p, fines_content)
    friction_peak = p.residual_friction_angle + (p.peak_friction_angle - p.residual_friction_angle) * ratio
    cohesion_peak = p.residual_cohesion + (p.peak_cohesion - p.residual_cohesion) * ratio
    decay = math.exp(-p.softening_rate * strain)
    friction_effective = p.residual_friction_angle + (friction_peak - p.residual_friction_angle) * decay
    d_friction_effective = -p.softening_rate * (friction_peak - p.residual_friction_angle) * decay
    cohesion_effective = p.residual_cohesion + (cohesion_peak - p.residual_cohesion) * decay
    d_cohesion = -p.softening_rate * (cohesion_peak - p.residual_cohesion) * decay
    suction_ratio = suction / p.atmospheric_pressure
    friction_total = friction_effective + p.suction_friction_angle * suction_ratio
    if friction_total >= p.friction_cap:
        friction_total, d_friction = p.friction_cap, 0.0
    else:
        d_friction = d_friction_effective
    cohesion = cohesion_effective + p.suction_cohesion * (1.0 - math.exp(-p.suction_cohesion_rate * suction_ratio))
    dilatancy_decay = math.exp(-p.dilatancy_decay * strain)
    dilatancy = p.initial_dilatancy_angle * dilatancy_decay
    d_dilatancy = -p.dilatancy_decay * dilatancy

    alpha_phi, slope_phi, root, tangent, secant2 = _alpha_and_slope(math.radians(friction_total))
    d_friction_rad = math.radians(d_friction)
    yield_cohesion = 3.0 * cohesion / root
    d_root = 12.0 * tangent * secant2 * d_friction_rad / root
    d_yield_cohesion = 3.0 * d_cohesion / root - 3.0 * cohesion * d_root / root**2
    alpha_psi, slope_psi, *_ = _alpha_and_slope(math.radians(dilatancy))
    return Strength(
        friction_angle=friction_total,
        cohesion=cohesion,
        dilatancy_angle=dilatancy,
        alpha_friction=alpha_phi,
        yield_cohesion=yield_cohesion,
        alpha_dilatancy=alpha_psi,
        d_alpha_friction=slope_phi * d_friction_rad,
        d_yield_cohesion=d_yield_cohesion,
        d_alpha_dilatancy=slope_psi * math.radians(d_dilatancy),
    )


def invariants(stress):
    """(I1 (Pa), sqrt(J2) (Pa), deviator s (Pa)) of a 3x3 stress."""
    stress = np.asarray(stress, dtype=np.float64)
    first = np.trace(stress)
    deviator = stress - first / 3.0 * np.eye(3)
    return first, math.sqrt(0.5 * float(np.sum(deviator * deviator))), deviator


def yield_value(parameters, stress, equivalent_plastic_strain, suction, fines_content):
    """f = alpha_phi I1 + sqrt(J2) - k_c (Pa), Eq. 59."""
    state = strength(parameters, equivalent_plastic_strain, suction, fines_content)
    first, root_j2, _ = invariants(stress)
    return state.alpha_friction * first + root_j2 - state.yield_cohesion


def hooke(parameters, strain_increment):
    """D^e : d eps = K tr(d eps) I + 2 G dev(d eps) (Pa) for a 3x3 strain increment."""
    strain_increment = np.asarray(strain_increment, dtype=np.float64)
    volumetric = np.trace(strain_increment)
    deviator = strain_increment - volumetric / 3.0 * np.eye(3)
    return parameters.bulk_modulus * volumetric * np.eye(3) + 2.0 * parameters.shear_modulus * deviator


def rotation(spin_increment):
    """Q = exp(Omega) for a 3x3 skew Omega = W dt, by Rodrigues' formula (orthogonal to round-off)."""
    omega = np.asarray(spin_increment, dtype=np.float64)
    axial = np.array([omega[2, 1], omega[0, 2], omega[1, 0]])
    angle = float(np.linalg.norm(axial))
    if angle == 0.0:
        return np.eye(3)
    return np.eye(3) + math.sin(angle) / angle * omega + (1.0 - math.cos(angle)) / angle**2 * (omega @ omega)


@dataclass(frozen=True)
class StepResult:
    """One return-map step: new stress (3x3, Pa), plastic strain increment (3x3, -), new eps_eq (-),
    mode (ELASTIC, CONE or APEX), Newton iterations, and the strength at the new state."""

    stress: np.ndarray
    plastic_strain_increment: np.ndarray
    equivalent_plastic_strain: float
    mode: int
    iterations: int
    strength: Strength


def return_map(parameters, trial_stress, equivalent_plastic_strain, suction, fines_content):
    """Backward-Euler return of ``trial_stress`` (3x3, Pa) with eps_eq_n, p_s and fc of the new state."""
    p = parameters
    bulk, shear = p.bulk_modulus, p.shear_modulus
    rate = p.equivalent_strain_factor / math.sqrt(2.0)
    strain_n = float(equivalent_plastic_strain)
    trial_stress = np.asarray(trial_stress, dtype=np.float64)
    first_trial, root_trial, deviator_trial = invariants(trial_stress)
    state_n = strength(p, strain_n, suction, fines_content)
    trial_value = state_n.alpha_friction * first_trial + root_trial - state_n.yield_cohesion
    if trial_value <= 0.0:
        return StepResult(trial_stress.copy(), np.zeros((3, 3)), strain_n, ELASTIC, 0, state_n)

    scale = state_n.yield_cohesion + abs(state_n.alpha_friction * first_trial) + root_trial
    tolerance = NEWTON_TOLERANCE * scale

    def residual(multiplier):
        """F(d lambda) and dF/d(d lambda) of the cone return."""
        state = strength(p, strain_n + rate * multiplier, suction, fines_content)
        first = first_trial - 9.0 * bulk * state.alpha_dilatancy * multiplier
        value = state.alpha_friction * first + root_trial - shear * multiplier - state.yield_cohesion
        d_first = -9.0 * bulk * (state.alpha_dilatancy + rate * state.d_alpha_dilatancy * multiplier)
        slope = (rate * state.d_alpha_friction * first + state.alpha_friction * d_first
                 - shear - rate * state.d_yield_cohesion)
        return value, slope, state, first

    upper = root_trial / shear
    value_upper, _, _, _ = residual(upper)
    if value_upper > 0.0:
        strain_new = strain_n + rate * upper
        state = strength(p, strain_new, suction, fines_content)
        first_apex = state.yield_cohesion / state.alpha_friction
        increment = (first_trial - first_apex) / (9.0 * bulk) * np.eye(3) + deviator_trial / (2.0 * shear)
        return StepResult(first_apex / 3.0 * np.eye(3), increment, strain_new, APEX, 0, state)

    lower, multiplier = 0.0, 0.0
    for iteration in range(1, NEWTON_MAX_ITERATIONS + 1):
        value, slope, state, first = residual(multiplier)
        if abs(value) <= tolerance:
            break
        if value > 0.0:
            lower = multiplier
        else:
            upper = multiplier
        step = multiplier - value / slope if slope < 0.0 else math.nan
        multiplier = step if lower < step < upper else 0.5 * (lower + upper)
    else:
        raise RuntimeError(
            f"return map: Newton did not converge in {NEWTON_MAX_ITERATIONS} iterations "
            f"(|F| = {abs(value):.3e} Pa, tolerance {tolerance:.3e} Pa)"
        )
    root_new = root_trial - shear * multiplier
    direction = deviator_trial / root_trial
    stress = first / 3.0 * np.eye(3) + root_new * direction
    increment = multiplier * (state.alpha_dilatancy * np.eye(3) + 0.5 * direction)
    return StepResult(stress, increment, strain_n + rate * multiplier, CONE, iteration, state)


def _as_3x3(matrix, name):
    matrix = np.asarray(matrix, dtype=np.float64)
    if matrix.shape[-2:] == (2, 2):
        full = np.zeros(matrix.shape[:-2] + (3, 3))
        full[..., :2, :2] = matrix
        matrix = full
    if matrix.shape[-2:] != (3, 3) or not np.all(np.isfinite(matrix)):
        raise ValueError(f"{name}: expected finite 2x2 or 3x3 matrices, got shape {matrix.shape}")
    return matrix


def _initial_stress(initial_stress):
    if np.ndim(initial_stress) == 0:
        value = float(initial_stress)
        if not math.isfinite(value):
            raise ValueError(f"initial_stress = {initial_stress!r}: must be finite (Pa)")
        return value * np.eye(3)
    stress = _as_3x3(initial_stress, "initial_stress")
    if stress.shape != (3, 3) or not np.allclose(stress, stress.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(stress).max())):
        raise ValueError(f"initial_stress = {initial_stress!r}: must be a symmetric 3x3 (or 2x2) tensor (Pa)")
    return 0.5 * (stress + stress.T)


@dataclass(frozen=True)
class StrainPathResult:
    """States at the n + 1 times of a strain path (index 0 is the initial state).

    time (s); strain: accumulated sym(L) dt (3x3, -); stress (3x3, Pa); plastic_strain
    (3x3, -, accumulated increments); equivalent_plastic_strain (-); yield_value f (Pa);
    yield_scale = k_c + |alpha_phi I1| (Pa), the scale for |f|; friction_angle,
    dilatancy_angle (deg); cohesion (Pa); mode (ELASTIC, CONE, APEX); iterations.
    """

    time: np.ndarray
    strain: np.ndarray
    stress: np.ndarray
    plastic_strain: np.ndarray
    equivalent_plastic_strain: np.ndarray
    yield_value: np.ndarray
    yield_scale: np.ndarray
    friction_angle: np.ndarray
    cohesion: np.ndarray
    dilatancy_angle: np.ndarray
    mode: np.ndarray
    iterations: np.ndarray


def integrate_strain_path(parameters, velocity_gradients, time_step, initial_stress=DEFAULT_INITIAL_STRESS,
                          suction=0.0, fines_content=None, jaumann=False, initial_plastic_strain=0.0):
    """Integrate the model along a prescribed velocity-gradient history.

    velocity_gradients : (n, 2, 2) or (n, 3, 3) array, L_ij = dv_i/dx_j (1/s), constant
        over each step (a single 2x2/3x3 matrix is used for one step).
    time_step : dt (s), > 0.
    initial_stress : 3x3 (or 2x2, zz = 0) effective stress (Pa), or a number for an
        isotropic stress; default -50 kPa (isotropic compression).
    suction, fines_content : p_s (Pa) and fc (-), numbers or length-n arrays of the values
        at the end of each step; fines_content defaults to fc0 (no erosion).
    jaumann : rotate the stress with the spin skew(L) each step (module docstring).
    initial_plastic_strain : eps_eq at t = 0 (-).
    """
    p = parameters
    gradients = _as_3x3(velocity_gradients, "velocity_gradients")
    if gradients.ndim == 2:
        gradients = gradients[None]
    steps = gradients.shape[0]
    if not (_finite(time_step) and time_step > 0.0):
        raise ValueError(f"time_step = {time_step!r}: must be positive (s)")
    if not (_finite(initial_plastic_strain) and initial_plastic_strain >= 0.0):
        raise ValueError(f"initial_plastic_strain = {initial_plastic_strain!r}: must be non-negative")
    fines_content = p.initial_fines if fines_content is None else fines_content
    suctions = np.broadcast_to(np.asarray(suction, dtype=np.float64), (steps,))
    fines = np.broadcast_to(np.asarray(fines_content, dtype=np.float64), (steps,))
    if not np.all(np.isfinite(suctions)):
        raise ValueError(f"suction = {suction!r}: must be finite (Pa)")
    if not np.all((fines >= 0.0) & (fines <= 1.0)):
        raise ValueError(f"fines_content = {fines_content!r}: must lie in [0, 1]")

    time = time_step * np.arange(steps + 1)
    strain = np.zeros((steps + 1, 3, 3))
    stress = np.zeros((steps + 1, 3, 3))
    plastic = np.zeros((steps + 1, 3, 3))
    equivalent = np.zeros(steps + 1)
    value = np.zeros(steps + 1)
    scale = np.zeros(steps + 1)
    friction = np.zeros(steps + 1)
    cohesion = np.zeros(steps + 1)
    dilatancy = np.zeros(steps + 1)
    mode = np.zeros(steps + 1, dtype=np.int64)
    iterations = np.zeros(steps + 1, dtype=np.int64)

    def record(index, state):
        first, root_j2, _ = invariants(stress[index])
        value[index] = state.alpha_friction * first + root_j2 - state.yield_cohesion
        scale[index] = state.yield_cohesion + abs(state.alpha_friction * first)
        friction[index], cohesion[index], dilatancy[index] = state.friction_angle, state.cohesion, state.dilatancy_angle

    stress[0] = _initial_stress(initial_stress)
    equivalent[0] = initial_plastic_strain
    record(0, strength(p, equivalent[0], suctions[0], fines[0]))
    for n in range(steps):
        gradient = gradients[n]
        increment = 0.5 * (gradient + gradient.T) * time_step
        old = stress[n]
        if jaumann:
            turn = rotation(0.5 * (gradient - gradient.T) * time_step)
            old = turn @ old @ turn.T
        trial = old + hooke(p, increment)
        step = return_map(p, trial, equivalent[n], suctions[n], fines[n])
        stress[n + 1] = 0.5 * (step.stress + step.stress.T)
        strain[n + 1] = strain[n] + increment
        plastic[n + 1] = plastic[n] + step.plastic_strain_increment
        equivalent[n + 1] = step.equivalent_plastic_strain
        mode[n + 1], iterations[n + 1] = step.mode, step.iterations
        record(n + 1, step.strength)
    return StrainPathResult(time, strain, stress, plastic, equivalent, value, scale, friction, cohesion,
                            dilatancy, mode, iterations)


@dataclass(frozen=True)
class SimpleShearResult:
    """Simple shear v_x = theta y, v_y = 0 (L = [[0, theta], [0, 0]]).

    time (s); shear_strain gamma_xy = theta t (engineering, -); stress_xx, stress_yy,
    stress_zz, shear_stress = sigma_xy (Pa); sqrt_j2 (Pa); first_invariant I1 (Pa);
    plastic_shear_strain eps_eq (-); yield_value f (Pa); path: the full
    :class:`StrainPathResult`.
    """

    time: np.ndarray
    shear_strain: np.ndarray
    stress_xx: np.ndarray
    stress_yy: np.ndarray
    stress_zz: np.ndarray
    shear_stress: np.ndarray
    sqrt_j2: np.ndarray
    first_invariant: np.ndarray
    plastic_shear_strain: np.ndarray
    yield_value: np.ndarray
    path: StrainPathResult

    @property
    def peak_shear_stress(self):
        """max sigma_xy (Pa) over the path."""
        return float(self.shear_stress.max())

    @property
    def final_shear_stress(self):
        """sigma_xy (Pa) at the end of the path."""
        return float(self.shear_stress[-1])


def simple_shear(parameters, suction=0.0, fines_content=None, shear_strain_rate=1.0e-2, duration=100.0,
                 steps=2000, initial_stress=DEFAULT_INITIAL_STRESS, jaumann=False):
    """Simple shear at constant rate theta = ``shear_strain_rate`` (1/s) for ``duration`` (s) in
    ``steps`` equal steps, from ``initial_stress`` (default isotropic -50 kPa). Defaults:
    gamma_xy up to 1.0 at 0.01 1/s in 2000 steps; the model is rate independent."""
    if not (_finite(shear_strain_rate) and shear_strain_rate != 0.0):
        raise ValueError(f"shear_strain_rate = {shear_strain_rate!r}: must be finite and non-zero (1/s)")
    if not (_finite(duration) and duration > 0.0):
        raise ValueError(f"duration = {duration!r}: must be positive (s)")
    if not (isinstance(steps, (int, np.integer)) and steps >= 1):
        raise ValueError(f"steps = {steps!r}: must be a positive integer")
    gradient = np.zeros((3, 3))
    gradient[0, 1] = shear_strain_rate
    path = integrate_strain_path(parameters, np.broadcast_to(gradient, (steps, 3, 3)), duration / steps,
                                 initial_stress, suction, fines_content, jaumann)
    stress = path.stress
    first = np.trace(stress, axis1=1, axis2=2)
    deviator = stress - first[:, None, None] / 3.0 * np.eye(3)
    sqrt_j2 = np.sqrt(0.5 * np.sum(deviator * deviator, axis=(1, 2)))
    return SimpleShearResult(
        time=path.time,
        shear_strain=shear_strain_rate * path.time,
        stress_xx=stress[:, 0, 0].copy(),
        stress_yy=stress[:, 1, 1].copy(),
        stress_zz=stress[:, 2, 2].copy(),
        shear_stress=stress[:, 0, 1].copy(),
        sqrt_j2=sqrt_j2,
        first_invariant=first,
        plastic_shear_strain=path.equivalent_plastic_strain.copy(),
        yield_value=path.yield_value.copy(),
        path=path,
    )


def strength_table(parameters, suctions=SECTION_4_1_SUCTIONS, erosion_degrees=SECTION_4_1_EROSION_DEGREES, **shear):
    """{(suction (Pa), degree (-)): (peak sigma_xy, final sigma_xy) (Pa)} from :func:`simple_shear`
    with keyword arguments ``shear``, fc = fc0 (1 - degree)."""
    table = {}
    for suction in suctions:
        for degree in erosion_degrees:
            result = simple_shear(parameters, suction, parameters.fines_for_erosion(degree), **shear)
            table[(suction, degree)] = (result.peak_shear_stress, result.final_shear_stress)
    return table


@dataclass(frozen=True)
class OedometerResult:
    """One-dimensional (oedometric) compression along axis 0, the other two strains held at zero.

    axial_strain eps_00 (-, compression negative), axial_stress sigma_00 and lateral_stress sigma_11 = sigma_22
    (Pa, tension positive), plastic_strain eps_eq (-), each (steps + 1,); path: the :class:`StrainPathResult`.
    """

    axial_strain: np.ndarray
    axial_stress: np.ndarray
    lateral_stress: np.ndarray
    plastic_strain: np.ndarray
    path: StrainPathResult

    def at_axial_stress(self, axial_stress):
        """(axial strain, lateral stress (Pa), plastic strain) where sigma_00 = ``axial_stress`` (Pa), linearly
        interpolated along the path; ValueError if the path does not reach it or its stress is not monotonic."""
        stress = self.axial_stress
        if not np.all(np.diff(stress) < 0.0):
            raise ValueError("the axial stress does not fall monotonically along the path: no unique state")
        if not stress[-1] <= axial_stress <= stress[0]:
            raise ValueError(f"axial_stress = {axial_stress!r} Pa: the path spans [{stress[-1]!r}, {stress[0]!r}] Pa")
        order = slice(None, None, -1)  # np.interp needs rising abscissae
        return tuple(float(np.interp(axial_stress, stress[order], field[order]))
                     for field in (self.axial_strain, self.lateral_stress, self.plastic_strain))


def oedometer(parameters, final_strain, steps, suction=0.0, fines_content=None, initial_stress=0.0):
    """Oedometric compression to the axial strain ``final_strain`` (-, negative) in ``steps`` equal strain steps
    (the model is rate independent; the step's length is 1 s), from ``initial_stress`` (number: isotropic, or
    3x3; Pa), at a constant ``suction`` (Pa) and ``fines_content`` (default fc0)."""
    if not (_finite(final_strain) and final_strain < 0.0):
        raise ValueError(f"final_strain = {final_strain!r}: must be negative (compression)")
    if not (isinstance(steps, (int, np.integer)) and steps >= 1):
        raise ValueError(f"steps = {steps!r}: must be a positive integer")
    gradient = np.zeros((3, 3))
    gradient[0, 0] = final_strain / steps
    path = integrate_strain_path(parameters, np.broadcast_to(gradient, (steps, 3, 3)), 1.0, initial_stress,
                                 suction, fines_content)
    return OedometerResult(path.strain[:, 0, 0].copy(), path.stress[:, 0, 0].copy(), path.stress[:, 1, 1].copy(),
                           path.equivalent_plastic_strain.copy(), path)

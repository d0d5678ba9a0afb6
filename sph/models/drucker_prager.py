r"""The suction- and erosion-dependent Drucker-Prager soil model (paper Sec. 2.8, Eqs. 51-65, Table 2).

Stress is tension positive and effective (Eq. 11); a full 3x3 tensor per
particle, so that plane strain keeps :math:`\sigma_{zz}`. Angles in radians
inside (the case file takes degrees).

Strength
    Erosion (Eqs. 57-58): :math:`r = (f_c - f_{c\infty})/(f_{c0} - f_{c\infty})` clipped to [0, 1],
    :math:`\varphi'_{peak} = \varphi'_{res} + (\varphi'_{pk0} - \varphi'_{res}) r`, the same for :math:`c'`.
    Softening (Eqs. 55-56): :math:`\varphi' = \varphi'_{res} +
    (\varphi'_{peak} - \varphi'_{res}) e^{-\eta\varepsilon^{eq}_p}`, the same for :math:`c'`.
    Suction (Eqs. 53-54), :math:`\hat p_s = \max(p_s, 0)`: :math:`\varphi_s = \varphi_{s0}\hat p_s/p_{atm}`,
    :math:`c_s = c_{s0}[1 - e^{-B_s \hat p_s/p_{atm}}]`.
    Totals (Eqs. 51-52): :math:`\varphi = \min(\varphi' + \varphi_s, \varphi_{cap})` (Eq. 53 grows without
    bound; the cap, 89 degrees by default, is this package's), :math:`c = c' + c_s`. Only the effective
    parts soften and erode.
    Dilatancy (Eq. 62): :math:`\psi = \psi_0 e^{-\alpha\varepsilon^{eq}_p}`.

Yield and potential (Eqs. 59-61, plane strain; :math:`k_c` of Eq. 60 corrected, docs/errata.md E12)
    :math:`y = \sqrt{J_2} + \alpha_\varphi I_1 - k_c`, :math:`\alpha_\varphi = \tan\varphi/\sqrt{9 + 12\tan^2\varphi}`,
    :math:`k_c = 3c/\sqrt{9 + 12\tan^2\varphi}`; :math:`g = \alpha_\psi I_1 + \sqrt{J_2}`, so
    :math:`\partial g/\partial\sigma = \alpha_\psi I + s/(2\sqrt{J_2})` and
    :math:`\mathbf{D}^e : \partial g/\partial\sigma = 3K\alpha_\psi I + G s/\sqrt{J_2}`.
    Equivalent plastic strain :math:`d\varepsilon^{eq}_p = |\mathrm{dev}\, d\epsilon_p| = d\lambda/\sqrt 2`
    (the definition after Eq. 56; Table 2's :math:`\sqrt{2/3}` belongs to another convention).

Stress update (Table 2, semi-implicit)
    Trial: :math:`\sigma^{tr} = Q\sigma_t Q^T + \mathbf{D}^e : d\epsilon`, :math:`Q = \exp(W dt)`, with the
    spin :math:`W = (L - L^T)/2`, :math:`L_{ab} = \partial v_a/\partial x_b`: the Jaumann rate of Eq. 65
    (:math:`\dot\sigma = W\sigma - \sigma W + \ldots`), whose printed :math:`-d\omega\cdot\sigma + \sigma\cdot d\omega`
    is this with :math:`d\omega = -W dt`. The rotation is applied exactly (Rodrigues) rather than as the
    first-order increment :math:`(W\sigma - \sigma W)dt`, which grows the stress norm by
    :math:`(W dt)^2` per step; the two agree to first order, and a rigid rotation keeps the invariants.
    Strength at the step's suction and fines content (Table 2's
    :math:`\partial y/\partial p_s\, dp_s + \partial y/\partial f_c\, df_c` terms, taken exactly).
    If :math:`y^{tr} > 0`: the corrector
    :math:`\sigma = \sigma^{tr} - d\lambda\,\mathbf{D}^e:\partial g/\partial\sigma|_{tr}` with the flow direction
    fixed at the trial state (the "semi-implicit" part), and
    :math:`d\lambda` from Table 2's formula, repeated on the updated strength until
    :math:`|y| \le 10^{-10}(k_c + |\alpha_\varphi I_1|)` (the first pass is Table 2's single corrector; the
    repeats remove its drift off the surface when the strength softens). Where the return would
    cross the apex (:math:`d\lambda > \sqrt{J_2^{tr}}/G`), the stress goes to the apex,
    :math:`s = 0`, :math:`I_1 = k_c/\alpha_\varphi`, the tensile limit of the cone.
"""

from dataclasses import dataclass

import numpy as np

from sph.core.jit import parallel, prange, serial
from sph.models.mechanics import jaumann_rotation_into, rotated_into

#: Positions in the parameter vector of the compiled functions.
(_YOUNG, _POISSON, _PHI_PEAK, _PHI_RES, _C_PEAK, _C_RES, _PHI_SUCTION, _C_SUCTION, _B_SUCTION, _ETA, _ALPHA,
 _PSI0, _FC0, _FC_INF, _P_ATM, _PHI_CAP) = range(16)
#: Length of the parameter vector (:attr:`DruckerPrager.vector`); the f_c0 entry, for callers without erosion.
MODEL_PARAMETER_COUNT = 16
INITIAL_FINES_ENTRY = _FC0

#: Relative tolerance of the return: |y| <= RETURN_TOLERANCE (k_c + |alpha I1|).
RETURN_TOLERANCE = 1.0e-10
_MAX_CORRECTIONS = 50
#: Particles per block of update_stresses (one scratch allocation per block; blocks are shared among threads).
UPDATE_BLOCK = 256
ELASTIC, CONE, APEX = 0, 1, 2


@dataclass(frozen=True)
class DruckerPrager:
    """Parameters of the model (angles in degrees, stresses in Pa), validated.

    young_modulus E, poisson_ratio nu; peak (initial, uneroded) and residual
    effective friction angles and cohesions; suction_friction_angle phi_s0,
    suction_cohesion c_s0, suction_cohesion_rate B_s (-); softening_rate eta,
    dilatancy_decay alpha, initial_dilatancy_angle psi_0; initial_fines f_c0,
    ultimate_fines f_c_inf; atmospheric_pressure p_atm; friction_cap (degrees).
    """

    young_modulus: float
    poisson_ratio: float
    peak_friction_angle: float
    residual_friction_angle: float
    peak_cohesion: float
    residual_cohesion: float
    suction_friction_angle: float = 0.0
    suction_cohesion: float = 0.0
    suction_cohesion_rate: float = 0.0
    softening_rate: float = 0.0
    dilatancy_decay: float = 0.0
    initial_dilatancy_angle: float = 0.0
    initial_fines: float = 0.0
    ultimate_fines: float = 0.0
    atmospheric_pressure: float = 101.0e3
    friction_cap: float = 89.0

    def __post_init__(self):
        if not self.young_modulus > 0.0:
            raise ValueError(f"young_modulus = {self.young_modulus!r}: must be positive (Pa)")
        if not -1.0 < self.poisson_ratio < 0.5:
            raise ValueError(f"poisson_ratio = {self.poisson_ratio!r}: must lie in (-1, 0.5)")
        for name in ("peak_friction_angle", "residual_friction_angle"):
            if not 0.0 < getattr(self, name) < 90.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must lie in (0, 90) degrees")
        if self.residual_friction_angle > self.peak_friction_angle:
            raise ValueError(f"residual_friction_angle = {self.residual_friction_angle!r}: must not exceed "
                             f"peak_friction_angle = {self.peak_friction_angle!r} (degrees)")
        for name in ("peak_cohesion", "residual_cohesion", "suction_cohesion", "suction_cohesion_rate",
                     "softening_rate", "dilatancy_decay", "suction_friction_angle"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be non-negative")
        if self.residual_cohesion > self.peak_cohesion:
            raise ValueError(f"residual_cohesion = {self.residual_cohesion!r}: must not exceed "
                             f"peak_cohesion = {self.peak_cohesion!r} (Pa)")
        if not 0.0 <= self.initial_dilatancy_angle < 90.0:
            raise ValueError(f"initial_dilatancy_angle = {self.initial_dilatancy_angle!r}: must lie in [0, 90) degrees")
        if not 0.0 <= self.ultimate_fines <= self.initial_fines <= 1.0:
            raise ValueError(f"ultimate_fines = {self.ultimate_fines!r}, initial_fines = {self.initial_fines!r}: "
                             "need 0 <= ultimate <= initial <= 1")
        if not self.atmospheric_pressure > 0.0:
            raise ValueError(f"atmospheric_pressure = {self.atmospheric_pressure!r}: must be positive (Pa)")
        if not self.peak_friction_angle <= self.friction_cap < 90.0:
            raise ValueError(f"friction_cap = {self.friction_cap!r}: must lie in [peak_friction_angle, 90) degrees")

    @property
    def bulk_modulus(self):
        return self.young_modulus / (3.0 * (1.0 - 2.0 * self.poisson_ratio))

    @property
    def shear_modulus(self):
        return self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def vector(self):
        """Parameter vector of the compiled functions (radians)."""
        radians = np.radians
        return np.array([
            self.young_modulus, self.poisson_ratio, radians(self.peak_friction_angle),
            radians(self.residual_friction_angle), self.peak_cohesion, self.residual_cohesion,
            radians(self.suction_friction_angle), self.suction_cohesion, self.suction_cohesion_rate,
            self.softening_rate, self.dilatancy_decay, radians(self.initial_dilatancy_angle), self.initial_fines,
            self.ultimate_fines, self.atmospheric_pressure, radians(self.friction_cap)])


# --------------------------------------------------------------------------
# compiled kernels
# --------------------------------------------------------------------------
@serial
def _cone(angle):
    """(alpha, d alpha / d angle, 1 / sqrt(9 + 12 tan^2), d(1/sqrt)/d angle) of Eq. 60."""
    t = np.tan(angle)
    secant2 = 1.0 + t * t
    base = 9.0 + 12.0 * t * t
    root = np.sqrt(base)
    alpha = t / root
    d_alpha = 9.0 * secant2 / (base * root)
    d_inverse = -12.0 * t * secant2 / (base * root)
    return alpha, d_alpha, 1.0 / root, d_inverse


@serial
def strength(parameters, plastic_strain, suction, fines_content):
    """(alpha_phi, k_c (Pa), alpha_psi, d alpha_phi/d eps, d k_c/d eps) at eps = accumulated plastic strain."""
    span = parameters[_FC0] - parameters[_FC_INF]
    ratio = 1.0 if span <= 0.0 else min(max((fines_content - parameters[_FC_INF]) / span, 0.0), 1.0)
    phi_peak = parameters[_PHI_RES] + (parameters[_PHI_PEAK] - parameters[_PHI_RES]) * ratio
    c_peak = parameters[_C_RES] + (parameters[_C_PEAK] - parameters[_C_RES]) * ratio
    decay = np.exp(-parameters[_ETA] * plastic_strain)
    pressure_ratio = max(suction, 0.0) / parameters[_P_ATM]
    friction = (parameters[_PHI_RES] + (phi_peak - parameters[_PHI_RES]) * decay
                + parameters[_PHI_SUCTION] * pressure_ratio)
    d_friction = -parameters[_ETA] * (phi_peak - parameters[_PHI_RES]) * decay
    if friction >= parameters[_PHI_CAP]:
        friction = parameters[_PHI_CAP]
        d_friction = 0.0
    cohesion = (parameters[_C_RES] + (c_peak - parameters[_C_RES]) * decay
                + parameters[_C_SUCTION] * (1.0 - np.exp(-parameters[_B_SUCTION] * pressure_ratio)))
    d_cohesion = -parameters[_ETA] * (c_peak - parameters[_C_RES]) * decay
    alpha, d_alpha, inverse_root, d_inverse = _cone(friction)
    k_c = 3.0 * cohesion * inverse_root
    d_k = 3.0 * (d_cohesion * inverse_root + cohesion * d_inverse * d_friction)
    dilatancy = parameters[_PSI0] * np.exp(-parameters[_ALPHA] * plastic_strain)
    alpha_psi = _cone(dilatancy)[0]
    return alpha, k_c, alpha_psi, d_alpha * d_friction, d_k


@serial
def _invariants(stress):
    mean = (stress[0, 0] + stress[1, 1] + stress[2, 2]) / 3.0
    j2 = 0.0
    for a in range(3):
        for b in range(3):
            deviator = stress[a, b] - (mean if a == b else 0.0)
            j2 += 0.5 * deviator * deviator
    return 3.0 * mean, np.sqrt(j2)


@serial
def update_stress(stress, strain_increment, spin, time_step, state, parameters):
    """One step of Table 2 in place on ``stress`` (3x3, Pa).

    ``strain_increment`` (3x3, symmetric, -), ``spin`` W (3x3, 1/s),
    ``state`` = [accumulated plastic strain, suction (Pa), fines content (-)];
    the plastic strain is updated in place. Returns the mode (ELASTIC, CONE, APEX).
    """
    return _update_stress_into(stress, strain_increment, spin, time_step, state, parameters, np.empty((2, 3, 3)))


@serial
def _update_stress_into(stress, strain_increment, spin, time_step, state, parameters, work):
    """:func:`update_stress` with work[0] and work[1] (3x3 each) as scratch space (rotation, trial stress)."""
    young, poisson = parameters[_YOUNG], parameters[_POISSON]
    bulk = young / (3.0 * (1.0 - 2.0 * poisson))
    shear = young / (2.0 * (1.0 + poisson))
    volumetric = strain_increment[0, 0] + strain_increment[1, 1] + strain_increment[2, 2]
    rotation, trial = work[0], work[1]
    jaumann_rotation_into(spin, time_step, rotation)
    rotated_into(stress, rotation, trial)
    for a in range(3):
        for b in range(3):
            trial[a, b] += 2.0 * shear * strain_increment[a, b]
            if a == b:
                trial[a, b] += (bulk - 2.0 * shear / 3.0) * volumetric
    mode, plastic = plastic_return(trial, state[0], state[1], state[2], parameters)
    state[0] = plastic
    for a in range(3):
        for b in range(3):
            stress[a, b] = trial[a, b]
    return mode


@serial
def plastic_return(stress, plastic_strain, suction, fines_content, parameters):
    """The plastic corrector of Table 2 in place on the trial ``stress`` (3x3, Pa): (mode, plastic strain).

    ``plastic_strain`` is the accumulated equivalent plastic strain (-) before the step, ``suction`` p_s (Pa;
    negative values count as zero), ``fines_content`` f_c (-). A trial state inside the yield surface is left
    as it is (ELASTIC); else it returns to the cone (CONE) or, past it, to the apex (APEX). Shared by
    :func:`update_stress` and the coupled step (:mod:`sph.solvers.coupled_step`), which form the trial stress each in
    its own way.
    """
    young, poisson = parameters[_YOUNG], parameters[_POISSON]
    bulk = young / (3.0 * (1.0 - 2.0 * poisson))
    shear = young / (2.0 * (1.0 + poisson))
    first, root_j2 = _invariants(stress)
    plastic = plastic_strain
    alpha, k_c, alpha_psi, d_alpha, d_k = strength(parameters, plastic, suction, fines_content)
    value = root_j2 + alpha * first - k_c
    if value <= RETURN_TOLERANCE * (k_c + abs(alpha * first)):
        return ELASTIC, plastic
    # the flow direction (s_tr / |s_tr| and alpha_psi) stays at the trial state: Table 2's semi-implicit corrector
    multiplier = 0.0
    mode = CONE
    for _ in range(_MAX_CORRECTIONS):
        slope = -shear - 9.0 * bulk * alpha * alpha_psi + (d_alpha * (first - 9.0 * bulk * alpha_psi * multiplier)
                                                           - d_k) / np.sqrt(2.0)
        multiplier -= value / slope
        if shear * multiplier >= root_j2:
            mode = APEX
            break
        alpha, k_c, _, d_alpha, d_k = strength(parameters, plastic + multiplier / np.sqrt(2.0), suction,
                                               fines_content)
        value = root_j2 - shear * multiplier + alpha * (first - 9.0 * bulk * alpha_psi * multiplier) - k_c
        if abs(value) <= RETURN_TOLERANCE * (k_c + abs(alpha * first)):
            break
    mean_trial = first / 3.0
    if mode == APEX:
        plastic_increment = root_j2 / (shear * np.sqrt(2.0))
        alpha, k_c, _, _, _ = strength(parameters, plastic + plastic_increment, suction, fines_content)
        apex_mean = k_c / (3.0 * alpha) if alpha > 0.0 else mean_trial
        for a in range(3):
            for b in range(3):
                stress[a, b] = apex_mean if a == b else 0.0
        return APEX, plastic + plastic_increment
    scale = 1.0 - shear * multiplier / root_j2
    mean = mean_trial - 3.0 * bulk * alpha_psi * multiplier
    for a in range(3):
        for b in range(3):
            deviator = stress[a, b] - (mean_trial if a == b else 0.0)
            stress[a, b] = deviator * scale + (mean if a == b else 0.0)
    return CONE, plastic + multiplier / np.sqrt(2.0)


@serial
def yield_value(stress, state, parameters):
    """y of Eq. 59 (Pa) at ``stress`` (3x3) and ``state`` = [plastic strain, suction, fines content]."""
    first, root_j2 = _invariants(stress)
    alpha, k_c, _, _, _ = strength(parameters, state[0], state[1], state[2])
    return root_j2 + alpha * first - k_c


@parallel
def update_stresses(stresses, velocity_gradients, time_step, states, parameters, active, modes):
    """Table 2 at every particle with ``active``: stresses (n, 3, 3), velocity_gradients (n, 3, 3) L (1/s).

    The particles go in blocks of UPDATE_BLOCK, each with its own scratch arrays, so that nothing is
    allocated per particle.
    """
    count = stresses.shape[0]
    for block in prange((count + UPDATE_BLOCK - 1) // UPDATE_BLOCK):
        work = np.empty((4, 3, 3))
        strain, spin = work[2], work[3]
        for i in range(block * UPDATE_BLOCK, min(count, (block + 1) * UPDATE_BLOCK)):
            if not active[i]:
                continue
            for a in range(3):
                for b in range(3):
                    strain[a, b] = 0.5 * (velocity_gradients[i, a, b] + velocity_gradients[i, b, a]) * time_step
                    spin[a, b] = 0.5 * (velocity_gradients[i, a, b] - velocity_gradients[i, b, a])
            modes[i] = _update_stress_into(stresses[i], strain, spin, time_step, states[i], parameters, work)


def material_point_simple_shear(model, suction, fines_content, shear_rate, duration, steps, initial_stress=-50.0e3,
                                jaumann=True):
    """Table 2 along v_x = theta y at one point (the single-element test of Sec. 4.1), for tests and comparisons.

    Returns (engineering shear strain (steps + 1,), shear stress sigma_xy (Pa), plastic strain).
    """
    parameters = model.vector
    stress = np.diag([initial_stress] * 3).astype(np.float64)
    state = np.array([0.0, float(suction), float(fines_content)])
    time_step = duration / steps
    gradient = np.zeros((3, 3))
    gradient[0, 1] = shear_rate
    strain = 0.5 * (gradient + gradient.T) * time_step
    spin = 0.5 * (gradient - gradient.T) if jaumann else np.zeros((3, 3))
    shear = np.empty(steps + 1)
    plastic = np.empty(steps + 1)
    shear[0], plastic[0] = stress[0, 1], 0.0
    for step in range(1, steps + 1):
        update_stress(stress, strain, spin, time_step, state, parameters)
        shear[step], plastic[step] = stress[0, 1], state[0]
    return shear_rate * time_step * np.arange(steps + 1), shear, plastic

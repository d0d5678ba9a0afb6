r"""Leap-frog time integration (paper Eqs. 81-82) and stable time steps (Eqs. 83-85).

Leap-frog
    Rates are evaluated at whole steps :math:`t_n`, first-order fields
    :math:`\chi` (head, concentration, velocity) live at half steps:

    .. math::
        \chi_n = \chi_{n-1/2} + \tfrac{\Delta t}{2} \dot\chi_{n-1}, \qquad
        \dot\chi_n = f(\chi_n, \mathbf{x}_n), \qquad
        \chi_{n+1/2} = \chi_{n-1/2} + \Delta t\, \dot\chi_n \quad \text{(Eq. 81)},

    and positions at whole steps, :math:`\mathbf{x}_{n+1} = \mathbf{x}_n +
    \Delta t\, \mathbf{v}_{n+1/2}` (Eq. 82). The paper does not say how the
    whole-step value that a rate needs is obtained; the half-step predictor
    above is the choice made here. It is second order in time (measured in
    ``tests/test_integrate.py``); for purely imaginary rates (advection) the
    amplification per step is :math:`1 + O((\lambda\Delta t)^4)`, negligible
    at the step sizes the CFL bounds allow. Start-up:
    :math:`\chi_{1/2} = \chi_0 + \tfrac{\Delta t}{2}\dot\chi_0`.

Stable time steps
    solid (Eq. 83): :math:`\Delta t_S \le C^s\, h / c_s`, :math:`c_s = \sqrt{E/\rho_s}`, :math:`C^s = 0.2`;
    fluid (Eq. 84): :math:`\Delta t_F \le C^f\, \phi\, (dS_r/dh)\, h^2 / k_{sat}` (unsaturated),
    :math:`C^f \phi\, \gamma_f h^2 / (K_f k_{sat})` (saturated), :math:`C^f = 0.1`;
    combined (Eq. 85): :math:`\Delta t = \min(\Delta t_S, \Delta t_F)`.
    Transport (not in the paper; the usual advective bound):
    :math:`\Delta t \le C^a h / \max|\mathbf{v}|`.

Courant limits of the advection schemes (:data:`ADVECTION_COURANT_LIMITS`)
    For the whole-step values the predictor above is the two-step Adams-Bashforth method,
    :math:`\chi_{n+1} = \chi_n + \Delta t\,(\tfrac32 \dot\chi_n - \tfrac12 \dot\chi_{n-1})`, whose
    amplification g for a rate :math:`\lambda\chi` solves :math:`g^2 - (1 + \tfrac32 z) g + \tfrac12 z = 0`,
    :math:`z = \lambda\Delta t`. Its stability region meets the real axis in [-1, 0] and the imaginary axis
    only at 0. The von Neumann symbols of the transport operators of :mod:`sph.solvers.transport` on a uniform
    lattice with h = 1.3 dx, :math:`\lambda = \mu |\mathbf{v}|/h`, with the Courant number
    :math:`C = |\mathbf{v}|\Delta t/h` (computed in ``tests/test_integrate.py``):

    * upwind: :math:`\mu` fills a loop in the left half-plane down to Re = -1.96 (1D) and -2.04 (2D along an
      axis), so :math:`|g| \le 1` up to C = 0.51 (1D), 0.49 (2D, the worst direction): limit 0.45;
    * central (Eq. 90): :math:`\mu` is imaginary, up to :math:`|\mu|` = 1.03 (1D) and 1.06 (2D). No step is
      strictly stable; :math:`|g| = 1 + (\mu C)^4/4` per step, which at C = 0.3 makes the shortest waves
      grow by 1 % per smoothing length travelled (3 % per step at C = 0.5): limit 0.3;
    * limited: the central scheme where the field is smooth, the upwind state at extrema: the smaller, 0.3.
"""

import numpy as np

from sph.core.jit import parallel, prange

#: Courant numbers of the paper (Sec. 3.3).
SOLID_COURANT = 0.2
FLUID_COURANT = 0.1
#: Courant number for transport by a velocity field (a default, not the paper's).
ADVECTION_COURANT = 0.5
#: Largest Courant number |v| dt / h of the advection physics per transport scheme (module docstring).
ADVECTION_COURANT_LIMITS = {"central": 0.3, "upwind": 0.45, "limited": 0.3}

GRAVITY = 9.81
WATER_DENSITY = 1000.0


def solid_time_step(smoothing_length, youngs_modulus, solid_density, courant=SOLID_COURANT):
    """Eq. 83: largest stable step (s) for the solid phase; E in Pa, density in kg/m^3."""
    if not (smoothing_length > 0 and youngs_modulus > 0 and solid_density > 0):
        raise ValueError(
            f"solid_time_step: smoothing_length = {smoothing_length}, youngs_modulus = {youngs_modulus}, "
            f"solid_density = {solid_density}: all must be positive"
        )
    return courant * smoothing_length / np.sqrt(youngs_modulus / solid_density)


def fluid_time_step(
    smoothing_length,
    porosity,
    conductivity,
    saturation_slope,
    fluid_bulk_modulus,
    fluid_unit_weight=WATER_DENSITY * GRAVITY,
    courant=FLUID_COURANT,
):
    """Eq. 84: largest stable step (s) for the pressure-head equation, minimum over particles.

    ``porosity`` (-), ``conductivity`` (m/s), ``saturation_slope`` dSr/dh
    (1/m) are scalars or per-particle arrays. Where dSr/dh vanishes
    (saturated) the saturated bound with ``fluid_bulk_modulus`` (Pa) applies
    (C_r = phi gamma_f / K_f at S_r = 1); the unsaturated bound uses the storage the slope gives.

    The paper writes k_sat. Pass the particles' current k(h) instead: the
    diffusivity k(h)/C_r governs stability, and with k_sat the unsaturated
    bound is e^{g_a |h|} times too small for Gardner's functions
    (``docs/errata.md`` E5). At saturation the two agree.
    """
    porosity = np.asarray(porosity, dtype=np.float64)
    conductivity = np.asarray(conductivity, dtype=np.float64)
    slope = np.abs(np.asarray(saturation_slope, dtype=np.float64))
    if np.any(conductivity <= 0) or np.any(porosity <= 0) or not fluid_bulk_modulus > 0:
        raise ValueError("fluid_time_step: porosity, conductivity and fluid_bulk_modulus must be positive")
    # Eq. 84 in one expression: the storage per unit head is dSr/dh where the
    # soil is unsaturated and gamma_f / K_f where it is saturated; the larger
    # storage governs (the saturated bound where dSr/dh -> 0).
    storage = np.maximum(slope, fluid_unit_weight / fluid_bulk_modulus)
    return float(np.min(courant * porosity * storage * smoothing_length**2 / conductivity))


def advection_time_step(smoothing_length, velocity, courant=ADVECTION_COURANT):
    """Largest step (s) for transport at ``velocity`` ((n, dim) or (dim,), m/s): courant h / max |v|."""
    speed = np.max(np.linalg.norm(np.atleast_2d(velocity), axis=1))
    return np.inf if speed == 0 else courant * smoothing_length / speed


def combined_time_step(*bounds):
    """Eq. 85: the smallest of the given bounds (s)."""
    if not bounds:
        raise ValueError("combined_time_step: give at least one bound")
    return float(min(bounds))


@parallel
def predict_whole_step(half_step_value, previous_rate, time_step, out):
    """chi_n = chi_{n-1/2} + dt/2 * rate_{n-1}, the value at the whole step."""
    for i in prange(half_step_value.shape[0]):
        out[i] = half_step_value[i] + 0.5 * time_step * previous_rate[i]


@parallel
def advance_half_step(half_step_value, rate, time_step):
    """chi_{n+1/2} = chi_{n-1/2} + dt * rate_n (Eq. 81), in place."""
    for i in prange(half_step_value.shape[0]):
        half_step_value[i] += time_step * rate[i]


@parallel
def drift_positions(positions, half_step_velocity, time_step):
    """x_{n+1} = x_n + dt v_{n+1/2} (Eq. 82), in place; arrays (n, dim) in m and m/s."""
    for i in prange(positions.shape[0]):
        for axis in range(positions.shape[1]):
            positions[i, axis] += time_step * half_step_velocity[i, axis]


def run_plan(output_steps, check_every=None):
    """How a time loop is cut into compiled chunks: yields (first_step, step_count) pairs.

    ``step_count`` > 0: advance from ``first_step`` by that many steps (a chunk
    between two checks; by default 1 % of the run). ``step_count`` = 0: the
    output step ``first_step`` is reached. ``output_steps`` must increase.
    """
    output_steps = np.asarray(output_steps, dtype=np.int64)
    last = int(output_steps[-1]) if output_steps.size else 0
    chunk = max(1, last // 100) if check_every is None else int(check_every)
    step = 0
    for target in output_steps:
        while step < target:
            todo = min(chunk, int(target) - step)
            yield step, todo
            step += todo
        yield int(target), 0


def check_stable_step(time_step, bound, step, what="Eq. 84"):
    """Raise :class:`StabilityError` when ``time_step`` exceeds ``bound`` (s), naming ``what`` and the time."""
    if time_step > bound:
        raise StabilityError(
            f"time_step = {time_step:.6g} s exceeds the stable bound of {what}, {bound:.6g} s, "
            f"at step {step} (t = {step * time_step:.6g} s)"
        )


class StabilityError(RuntimeError):
    """The time step exceeds a stable bound (Eqs. 83-85)."""


class NonFiniteError(FloatingPointError):
    """The solution stopped being finite; ``step`` and ``particle`` say where."""

    def __init__(self, message, step, particle):
        super().__init__(message)
        self.step = step
        self.particle = particle


class OutOfBoundsError(NonFiniteError):
    """A field left its physical bounds (or stopped being finite) at a step: ``field``, ``particle``, ``value``,
    ``bounds`` (low, high) in the field's units and ``step`` say where."""

    def __init__(self, message, field_name, particle, value, bounds, step):
        super().__init__(message, step, particle)
        self.field = field_name
        self.value = value
        self.bounds = bounds


def out_of_bounds(field_name, particle, value, bounds, step, time, where="particle", reason="", detail=""):
    """The :class:`OutOfBoundsError` of ``field_name`` = ``value`` at ``where`` ``particle``, outside ``bounds``
    (low, high) at ``step`` and ``time`` (s); ``reason`` says where the bounds come from, ``detail`` is appended
    to the message."""
    low, high = bounds
    value = float(value)
    if np.isfinite(value):
        because = f" ({reason})" if reason else ""
        outside = f"left its bounds [{low:.6g}, {high:.6g}]{because}"
    else:
        outside = "is not finite"
    return OutOfBoundsError(f"{field_name} = {value!r} at {where} {particle} {outside} at step {step} "
                            f"(t = {time:.6g} s){detail}", field_name, int(particle), value, (low, high), int(step))


#: The largest float64: the upper bound of a field without one, so that the comparison low <= x <= high
#: still fails for inf and NaN.
NO_BOUND = float(np.finfo(np.float64).max)

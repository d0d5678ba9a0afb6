r"""Transport of a concentration by a prescribed velocity field (paper Eqs. 89-91).

Equation (89) with no source, discretised by the corrected gradient (Eq. 90):

.. math::
    \frac{dC_i}{dt} = -\mathbf{v}_i \cdot \sum_j V_j (C_j - C_i)\, \hat\nabla_i W_{ij},

integrated by the leap-frog of :mod:`sph.core.integrate`, with the optional Shepard
regularisation of Eq. 91 applied to the concentration every
``regularisation_interval`` steps (the paper uses 160). ``v`` is the velocity
of the carrying fluid relative to the particles (for fines in the pores,
:math:`\mathbf{v}_f - \mathbf{v}_s = \mathbf{q}/(S_r \phi)`, the Darcy flux over the water content);
the particles themselves do not move here, so the neighbour list and the
renormalisation matrices are built once.

The time loop runs in compiled code (:func:`_advance`) in chunks of 1 % of
the run; between chunks Python reports progress, and at the output steps it yields the snapshots.

Bounds: every step checks the whole-step concentration of every particle against
:func:`concentration_bounds`, [C_low - a R, C_high + a R] with C_low = min(0, min C_0), C_high = max C_0,
R = C_high - C_low and a = :data:`CONCENTRATION_OVERSHOOT` = 1, and stops at the first step and particle
outside (or not finite) with :class:`sph.core.integrate.OutOfBoundsError`. The physical range is [C_low,
C_high] (no new extrema); the margin is there for the central scheme's wiggles, which stay bounded in a
healthy run: measured on the shipped cases (dx = 0.01 m, h = 1.3 dx, every step of the full run), the
Gaussian goes down to -0.042 (central) and the top hat to [-0.022, 1.022] with the Shepard filter every 160
steps, [-0.455, 1.455] without it (the same after three times the distance) and [-0.49, 1.47] at C = 0.3; the
upwind and limited schemes stay within [-0.15, 1.15]. A run that blows up grows geometrically and passes
the margin within a few steps of leaving that range.
"""

from collections import namedtuple

import numpy as np

from sph.core.integrate import NonFiniteError, advance_half_step, out_of_bounds, predict_whole_step  # noqa: F401
from sph.core.jit import inlined, parallel, prange, serial
from sph.core.kernels import gradient_shape, normalisation
from sph.core.neighbours import build_neighbour_list, neighbour_at
from sph.core.operators import (apply_matrix, gradient_all, raw_gradient_at, renormalisation_matrices, separation,
                                shepard_all)


#: The margin of :func:`concentration_bounds` beyond the physical range, in units of that range (module
#: docstring).
CONCENTRATION_OVERSHOOT = 1.0


def concentration_bounds(initial_concentration):
    """(low, high) of the per-step check: [C_low - a R, C_high + a R], C_low = min(0, min C_0), C_high =
    max C_0, R = C_high - C_low, a = :data:`CONCENTRATION_OVERSHOOT` (module docstring); C in its own unit."""
    initial = np.asarray(initial_concentration, dtype=np.float64)
    low = min(0.0, float(initial.min())) if initial.size else 0.0
    high = max(low, float(initial.max())) if initial.size else 0.0
    margin = CONCENTRATION_OVERSHOOT * (high - low)
    return low - margin, high + margin


@serial
def first_outside(values, low, high):
    """Index of the first entry of ``values`` outside [low, high] or not finite; -1 if none."""
    for i in range(values.shape[0]):
        if not low <= values[i] <= high:
            return i
    return -1


@inlined
def _padded(vectors, i, dim):
    """Row i of an (n, dim) array as three scalars, zero beyond ``dim``."""
    return vectors[i, 0], vectors[i, 1] if dim > 1 else 0.0, vectors[i, 2] if dim > 2 else 0.0


@parallel
def _advection_rates(
    concentration, velocity, fixed, positions, volumes, indices, counts, smoothing_length, renormalisation, rate
):
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    for i in prange(positions.shape[0]):
        if fixed[i]:
            rate[i] = 0.0
            continue
        gx, gy, gz = raw_gradient_at(dim, i, concentration, positions, volumes, indices, counts, smoothing_length,
                                      scale)
        cx, cy, cz = apply_matrix(renormalisation, i, dim, gx, gy, gz)
        vx, vy, vz = _padded(velocity, i, dim)
        rate[i] = -(vx * cx + vy * cy + vz * cz)


@parallel
def _upwind_rates(
    concentration, velocity, fixed, positions, volumes, indices, counts, smoothing_length, renormalisation, rate
):
    """-v . grad C with the gradient renormalised over the upstream half of the support only.

    Neighbours j with (x_j - x_i) . v_i < 0. In 1D the rate is then
    v sum_j a_j (C_j - C_i) with a_j >= 0: a monotone, first-order upwind
    scheme that creates no new extrema (no wiggles) at the price of
    numerical diffusion of about |v| dx / 2.
    """
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    inverse_h = 1.0 / smoothing_length
    for i in prange(positions.shape[0]):
        if fixed[i]:
            rate[i] = 0.0
            continue
        vx, vy, vz = _padded(velocity, i, dim)
        m00 = m01 = m02 = m11 = m12 = m22 = 0.0
        gx = gy = gz = 0.0
        for slot in range(counts[i]):
            j = neighbour_at(indices, i, slot)
            sx, sy, sz, r2 = separation(positions, i, j, dim)
            # s = x_i - x_j: upstream when s . v > 0
            if sx * vx + sy * vy + sz * vz <= 0.0:
                continue
            factor = volumes[j] * scale * gradient_shape(np.sqrt(r2) * inverse_h)
            m00 -= factor * sx * sx
            m01 -= factor * sx * sy
            m02 -= factor * sx * sz
            m11 -= factor * sy * sy
            m12 -= factor * sy * sz
            m22 -= factor * sz * sz
            weighted = factor * (concentration[j] - concentration[i])
            gx += weighted * sx
            gy += weighted * sy
            gz += weighted * sz
        if dim == 1:
            rate[i] = -vx * gx / m00 if m00 > 0.0 else 0.0
        elif dim == 2:
            det = m00 * m11 - m01 * m01
            if abs(det) < 1e-12 * (m00 * m11 + 1e-300):
                rate[i] = 0.0
            else:
                cx = (m11 * gx - m01 * gy) / det
                cy = (-m01 * gx + m00 * gy) / det
                rate[i] = -(vx * cx + vy * cy)
        else:
            det = m00 * (m11 * m22 - m12 * m12) - m01 * (m01 * m22 - m12 * m02) + m02 * (m01 * m12 - m11 * m02)
            if abs(det) < 1e-300:
                rate[i] = 0.0
            else:
                cx = ((m11 * m22 - m12 * m12) * gx - (m01 * m22 - m02 * m12) * gy + (m01 * m12 - m02 * m11) * gz) / det
                cy = (-(m01 * m22 - m12 * m02) * gx + (m00 * m22 - m02 * m02) * gy - (m00 * m12 - m02 * m01) * gz) / det
                cz = ((m01 * m12 - m11 * m02) * gx - (m00 * m12 - m01 * m02) * gy + (m00 * m11 - m01 * m01) * gz) / det
                rate[i] = -(vx * cx + vy * cy + vz * cz)


@inlined
def _minmod(first, second):
    if first * second <= 0.0:
        return 0.0
    return first if abs(first) < abs(second) else second


@parallel
def _limited_rates(
    concentration, gradient, velocity, fixed, positions, volumes, indices, counts, smoothing_length, renormalisation,
    rate,
):
    """Eq. 90 with each pair difference C_j - C_i replaced by 2 (C*_ij - C_i), C*_ij the upwind MUSCL state.

    At the pair midpoint, C*_ij = C_up + (1/2) minmod(grad C_up . x, C_down - C_up) extrapolated from the
    upstream particle of the pair (x the vector from it to the other): equal to
    (C_i + C_j) / 2 for smooth fields (second order, the central scheme
    there) and to the upstream value at an extremum or a jump (no new
    extrema). ``gradient`` is the corrected gradient of C (Eq. 71).
    """
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    inverse_h = 1.0 / smoothing_length
    for i in prange(positions.shape[0]):
        if fixed[i]:
            rate[i] = 0.0
            continue
        vx, vy, vz = _padded(velocity, i, dim)
        gx = gy = gz = 0.0
        c_i = concentration[i]
        for slot in range(counts[i]):
            j = neighbour_at(indices, i, slot)
            sx, sy, sz, r2 = separation(positions, i, j, dim)  # s = x_i - x_j
            c_j = concentration[j]
            if sx * vx + sy * vy + sz * vz > 0.0:
                if fixed[j]:
                    # j a boundary particle upstream: its value is the state entering (a ghost's prescribed
                    # inflow concentration, or its mirror's), not a reconstruction from its truncated support
                    state = c_j
                else:
                    # j upstream: extrapolate from j towards i along s
                    slope = gradient[j, 0] * sx
                    if dim > 1:
                        slope += gradient[j, 1] * sy
                    if dim > 2:
                        slope += gradient[j, 2] * sz
                    state = c_j + 0.5 * _minmod(slope, c_i - c_j)
            else:
                # i upstream: extrapolate from i towards j along -s
                slope = -gradient[i, 0] * sx
                if dim > 1:
                    slope -= gradient[i, 1] * sy
                if dim > 2:
                    slope -= gradient[i, 2] * sz
                state = c_i + 0.5 * _minmod(slope, c_j - c_i)
            weighted = volumes[j] * 2.0 * (state - c_i) * scale * gradient_shape(np.sqrt(r2) * inverse_h)
            gx += weighted * sx
            gy += weighted * sy
            gz += weighted * sz
        cx, cy, cz = apply_matrix(renormalisation, i, dim, gx, gy, gz)
        rate[i] = -(vx * cx + vy * cy + vz * cz)


#: Transport schemes: "central" is the paper's Eq. 90, "upwind" the upstream-renormalised
#: gradient (first order, monotone), "limited" the pairwise MUSCL reconstruction (second order, no wiggles).
SCHEMES = {"central": 0, "upwind": 1, "limited": 2}


@serial
def transport_rates(scheme, concentration, velocity, fixed, positions, volumes, indices, counts, smoothing_length,
           renormalisation, rate):
    if scheme == 1:
        _upwind_rates(concentration, velocity, fixed, positions, volumes, indices, counts, smoothing_length,
                      renormalisation, rate)
    elif scheme == 2:
        gradient = np.empty((positions.shape[0], positions.shape[1]))
        gradient_all(concentration, positions, volumes, indices, counts, smoothing_length, renormalisation, gradient)
        _limited_rates(concentration, gradient, velocity, fixed, positions, volumes, indices, counts,
                       smoothing_length, renormalisation, rate)
    else:
        _advection_rates(concentration, velocity, fixed, positions, volumes, indices, counts, smoothing_length,
                         renormalisation, rate)


#: The concentrations of the leap-frog (-): C at the half steps and the whole steps, the rate dC/dt (1/s), each
#: (n,), and a (n, 1) work array of the regularisation.
AdvectionState = namedtuple("AdvectionState", ["half_step", "whole_step", "rate", "scratch"])

#: The particles and the flow: velocity (m/s) as :func:`transport_rates` takes it, fixed (bool, n: the inflow
#: particles that keep C0), positions (m), volumes (m^3), the renormalisation M^-1 (n, dim, dim).
AdvectionParticles = namedtuple("AdvectionParticles", ["velocity", "fixed", "positions", "volumes", "renormalisation"])

#: The scheme's code (:data:`SCHEMES`), the steps between regularisations (0: none) and the bounds of C (-).
AdvectionControls = namedtuple("AdvectionControls", ["scheme", "regularisation_interval", "low", "high"])


@serial
def _advance(state, particles, indices, counts, smoothing_length, time_step, first_step, step_count, controls):
    """Steps first_step+1 .. first_step+step_count of ``time_step`` (s) on the :class:`AdvectionState` and
    :class:`AdvectionParticles` with the :class:`AdvectionControls`; whole_step ends as C at the last step.

    Returns (step, particle) of the first step whose whole-step C has a particle outside [low, high] (or not
    finite), the arrays then holding that step's predicted C; (first_step + step_count, -1) otherwise.
    """
    half_step, whole_step, rate, scratch = state.half_step, state.whole_step, state.rate, state.scratch
    velocity, fixed, positions, volumes = particles.velocity, particles.fixed, particles.positions, particles.volumes
    renormalisation = particles.renormalisation
    scheme, regularisation_interval, low, high = (controls.scheme, controls.regularisation_interval, controls.low,
                                                  controls.high)
    for step in range(first_step + 1, first_step + step_count + 1):
        predict_whole_step(half_step, rate, time_step, whole_step)
        outside = first_outside(whole_step, low, high)
        if outside >= 0:
            return step, outside
        transport_rates(
            scheme, whole_step, velocity, fixed, positions, volumes, indices, counts, smoothing_length,
            renormalisation, rate,
        )
        advance_half_step(half_step, rate, time_step)
        if regularisation_interval > 0 and step % regularisation_interval == 0:
            shepard_all(half_step.reshape((-1, 1)), positions, volumes, indices, counts, smoothing_length, scratch)
            for i in range(half_step.shape[0]):
                if not fixed[i]:
                    half_step[i] = scratch[i, 0]
    return first_step + step_count, -1


def iterate_advection(
    positions,
    volumes,
    smoothing_length,
    velocity,
    initial_concentration,
    time_step,
    output_steps,
    regularisation_interval=0,
    fixed=None,
    skin=0.0,
    progress=None,
    scheme="central",
    bounds=None,
):
    """Integrate Eq. 90, yielding ``(step, concentration)`` at each of ``output_steps``.

    A generator, so that a caller can store each snapshot as it comes and keep
    it if a later step fails (:class:`sph.core.integrate.OutOfBoundsError`, a :class:`NonFiniteError`, at the
    first step with a concentration outside ``bounds`` or not finite). The yielded array is
    reused: copy it to keep it.

    Parameters
    ----------
    positions : (n, dim) array (m); volumes : (n,) array (m^dim).
    smoothing_length : float (m).
    velocity : (n, dim) or (dim,) array, velocity relative to the particles (m/s).
    initial_concentration : (n,) array (-).
    time_step : float (s).
    output_steps : increasing non-negative step numbers; snapshot ``k`` is at ``output_steps[k] * time_step``.
    regularisation_interval : steps between Shepard regularisations (Eq. 91); 0 for none.
    fixed : optional (n,) bool array, particles whose concentration is prescribed
        (held at its initial value): the inflow boundary. Without it the
        corrected gradient's one-sided closure at an inflow boundary amplifies
        the upstream-running short waves of a discontinuous profile without
        bound (measured: a top hat grows to C = 50 at dx = 0.01 m).
    scheme : "central" (the paper's Eq. 90), "upwind" (the gradient renormalised over the
        upstream half of the support: monotone, no regularisation needed, first order) or
        "limited" (pairwise MUSCL with minmod: second order where smooth, no wiggles).
    progress : optional callable ``progress(step, last_step)`` called at each snapshot
        and at least every 1 % of the run.
    bounds : (low, high) of the concentration checked at every step; None: :func:`concentration_bounds` of
        the initial concentration.

    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    count, dim = positions.shape
    velocity = np.ascontiguousarray(np.broadcast_to(np.asarray(velocity, dtype=np.float64), (count, dim)))
    concentration = np.ascontiguousarray(initial_concentration, dtype=np.float64)
    if concentration.shape != (count,):
        raise ValueError(f"initial_concentration: expected shape ({count},), got {concentration.shape}")
    output_steps = np.asarray(output_steps, dtype=np.int64)
    if output_steps.ndim != 1 or np.any(output_steps < 0) or np.any(np.diff(output_steps) < 0):
        raise ValueError(f"output_steps = {output_steps.tolist()}: must be non-negative and increasing")
    if not time_step > 0:
        raise ValueError(f"time_step = {time_step!r}: must be positive (s)")
    if int(regularisation_interval) < 0:
        raise ValueError(f"regularisation_interval = {regularisation_interval!r}: must be >= 0 steps")

    neighbours = build_neighbour_list(positions, smoothing_length, skin)
    renormalisation = renormalisation_matrices(positions, volumes, neighbours, smoothing_length)
    indices, counts = neighbours.indices, neighbours.counts
    volumes = np.ascontiguousarray(volumes, dtype=np.float64)

    if scheme not in SCHEMES:
        raise ValueError(f"scheme = {scheme!r}: use one of {', '.join(SCHEMES)}")
    scheme_code = SCHEMES[scheme]
    fixed = np.zeros(count, dtype=np.bool_) if fixed is None else np.ascontiguousarray(fixed, dtype=np.bool_)
    if fixed.shape != (count,):
        raise ValueError(f"fixed: expected shape ({count},), got {fixed.shape}")
    rate = np.empty(count)
    transport_rates(scheme_code, concentration, velocity, fixed, positions, volumes, indices, counts, smoothing_length,
           renormalisation, rate)
    half_step = concentration + 0.5 * time_step * rate
    whole_step = concentration.copy()
    scratch = np.empty((count, 1))

    low, high = concentration_bounds(concentration) if bounds is None else (float(bounds[0]), float(bounds[1]))
    reason = "the initial range with the margin of sph.solvers.transport" if bounds is None else "as given"
    last_step = int(output_steps[-1]) if output_steps.size else 0
    chunk = max(1, last_step // 100)
    step = 0
    for target in output_steps:
        while step < target:
            todo = min(chunk, int(target) - step)
            step, outside = _advance(AdvectionState(half_step, whole_step, rate, scratch),
                                     AdvectionParticles(velocity, fixed, positions, volumes, renormalisation), indices,
                                     counts, float(smoothing_length), float(time_step), step, todo,
                                     AdvectionControls(scheme_code, int(regularisation_interval), low, high))
            if outside >= 0:
                raise out_of_bounds("concentration", outside, whole_step[outside], (low, high), step,
                                    step * time_step, reason=reason)
            if progress is not None:
                progress(step, last_step)
        yield int(target), (concentration if target == 0 else whole_step)


def advect(positions, volumes, smoothing_length, velocity, initial_concentration, time_step, output_steps, **options):
    """Integrate Eq. 90 and return the (len(output_steps), n) concentrations at ``output_steps``.

    Arguments as :func:`iterate_advection`.
    """
    snapshots = [
        values.copy()
        for _, values in iterate_advection(
            positions, volumes, smoothing_length, velocity, initial_concentration, time_step, output_steps, **options
        )
    ]
    return np.array(snapshots)


def inflow_particles(positions, velocity, lower, upper, depth):
    """Particles within ``depth`` (m) of a face through which ``velocity`` enters the box.

    ``lower``/``upper`` are the box corners (m), ``velocity`` (dim,) (m/s).
    Returns an (n,) bool array for the ``fixed`` argument of :func:`iterate_advection`.
    """
    positions = np.atleast_2d(positions)
    mask = np.zeros(positions.shape[0], dtype=bool)
    for axis, speed in enumerate(np.ravel(velocity)):
        if speed > 0:
            mask |= positions[:, axis] < lower[axis] + depth
        elif speed < 0:
            mask |= positions[:, axis] > upper[axis] - depth
    return mask

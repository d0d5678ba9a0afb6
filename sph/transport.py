r"""Transport of a concentration by a prescribed velocity field (paper Eqs. 89-91).

Equation (89) with no source, discretised by the corrected gradient (Eq. 90):

.. math::
    \frac{dC_i}{dt} = -\mathbf{v}_i \cdot \sum_j V_j (C_j - C_i)\, \hat\nabla_i W_{ij},

integrated by the leap-frog of :mod:`sph.integrate`, with the optional Shepard
regularisation of Eq. 91 applied to the concentration every
``regularisation_interval`` steps (the paper uses 160). ``v`` is the velocity
of the carrying fluid relative to the particles (for fines in the pores,
:math:`\mathbf{v}_f - \mathbf{v}_s = \mathbf{q}/(S_r \phi)`, spec-notes item 8);
the particles themselves do not move here, so the neighbour list and the
renormalisation matrices are built once.

Between output times the time loop runs entirely in compiled code
(:func:`_advance`); Python only stores snapshots, reports progress and checks
that the solution is finite.
"""

import numpy as np

from sph._jit import parallel, prange, serial
from sph.integrate import advance_half_step, predict_whole_step
from sph.kernels import normalisation
from sph.neighbours import build_neighbour_list
from sph.operators import _apply, _raw_gradient_at, _shepard_all, renormalisation_matrices


class NonFiniteError(FloatingPointError):
    """The solution stopped being finite; ``step`` and ``particle`` say where."""

    def __init__(self, message, step, particle):
        super().__init__(message)
        self.step = step
        self.particle = particle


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
        gx, gy, gz = _raw_gradient_at(i, concentration, positions, volumes, indices, counts, smoothing_length, scale)
        cx, cy, cz = _apply(renormalisation, i, dim, gx, gy, gz)
        total = velocity[i, 0] * cx
        if dim > 1:
            total += velocity[i, 1] * cy
        if dim > 2:
            total += velocity[i, 2] * cz
        rate[i] = -total


@serial
def _advance(
    half_step, whole_step, rate, scratch, velocity, fixed, positions, volumes, indices, counts,
    smoothing_length, renormalisation, time_step, first_step, step_count, regularisation_interval,
):
    """Steps first_step+1 .. first_step+step_count; whole_step ends as C at the last step."""
    for step in range(first_step + 1, first_step + step_count + 1):
        predict_whole_step(half_step, rate, time_step, whole_step)
        _advection_rates(
            whole_step, velocity, fixed, positions, volumes, indices, counts, smoothing_length, renormalisation, rate
        )
        advance_half_step(half_step, rate, time_step)
        if regularisation_interval > 0 and step % regularisation_interval == 0:
            _shepard_all(half_step.reshape((-1, 1)), positions, volumes, indices, counts, smoothing_length, scratch)
            for i in range(half_step.shape[0]):
                if not fixed[i]:
                    half_step[i] = scratch[i, 0]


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
):
    """Integrate Eq. 90, yielding ``(step, concentration)`` at each of ``output_steps``.

    A generator, so that a caller can store each snapshot as it comes and keep
    it if a later step fails (:class:`NonFiniteError`). The yielded array is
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
    progress : optional callable ``progress(step, last_step)`` called at each snapshot
        and at least every 1 % of the run.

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

    fixed = np.zeros(count, dtype=np.bool_) if fixed is None else np.ascontiguousarray(fixed, dtype=np.bool_)
    if fixed.shape != (count,):
        raise ValueError(f"fixed: expected shape ({count},), got {fixed.shape}")
    rate = np.empty(count)
    _advection_rates(concentration, velocity, fixed, positions, volumes, indices, counts, smoothing_length, renormalisation, rate)
    half_step = concentration + 0.5 * time_step * rate
    whole_step = concentration.copy()
    scratch = np.empty((count, 1))

    last_step = int(output_steps[-1]) if output_steps.size else 0
    chunk = max(1, last_step // 100)
    step = 0
    for target in output_steps:
        while step < target:
            todo = min(chunk, int(target) - step)
            _advance(
                half_step, whole_step, rate, scratch, velocity, fixed, positions, volumes, indices, counts,
                float(smoothing_length), renormalisation, float(time_step), step, todo, int(regularisation_interval),
            )
            step += todo
            _check_finite(whole_step, step)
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


def _check_finite(values, step):
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise NonFiniteError(
            f"concentration is not finite at step {step} (first bad particle {bad[0]}, {bad.size} in all)",
            step,
            int(bad[0]),
        )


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

"""Run a validated case: ``sph.run(case)``.

The physics named in the case file picks a runner from :data:`RUNNERS`; each
runner builds the particle set, calls the compiled time loop of its physics
module and yields snapshots. Snapshots go to an in-memory
:class:`~sph.results.Result` and, when ``out`` is given, to HDF5 and VTK as
they are produced, so a run that fails keeps its last good output.
"""

import time

import numpy as np

from sph.neighbours import cell_sort_order
from sph.particles import apply_order, lattice
from sph.results import Result, ResultWriter
from sph.transport import NonFiniteError, inflow_particles, iterate_advection


class SimulationError(RuntimeError):
    """A run stopped: non-finite values, a CFL breach or a volume fraction outside [0, 1]."""


def _output_steps(output_times, time_step):
    """Whole step numbers of the output times; snapshot times are steps * time_step exactly."""
    return np.rint(np.asarray(output_times) / time_step).astype(np.int64)


def _particles(domain):
    positions, volumes = lattice(domain.lower, domain.upper, domain.spacing, domain.jitter, domain.seed)
    smoothing_length = domain.smoothing_ratio * domain.spacing
    order = cell_sort_order(positions, 2.0 * smoothing_length)
    positions, volumes = apply_order(order, positions, volumes)
    return positions, volumes, smoothing_length


def initial_concentration(positions, advection):
    """C0 of the advection case at ``positions`` (m): Gaussian or top hat (-)."""
    offset = positions - np.asarray(advection.centre)[None, :]
    if advection.profile == "gaussian":
        return advection.amplitude * np.exp(-0.5 * np.sum(offset**2, axis=1) / advection.width**2)
    return np.where(np.all(np.abs(offset) <= advection.width, axis=1), advection.amplitude, 0.0)


def _run_advection(case, progress):
    """Eq. 90 on a fixed lattice; the particles within 2 h of an inflow face keep C0 (the inflow condition)."""
    positions, volumes, smoothing_length = _particles(case.domain)
    concentration = initial_concentration(positions, case.advection)
    steps = _output_steps(case.time.output_times, case.time.time_step)
    snapshots = iterate_advection(
        positions,
        volumes,
        smoothing_length,
        np.asarray(case.advection.velocity),
        concentration,
        case.time.time_step,
        steps,
        case.advection.regularisation_interval,
        fixed=inflow_particles(
            positions, case.advection.velocity, case.domain.lower, case.domain.upper, 2.0 * smoothing_length
        ),
        skin=case.domain.skin_ratio * smoothing_length,
        progress=progress,
    )
    for step, values in snapshots:
        yield step * case.time.time_step, positions, {"concentration": values, "volume": volumes}


#: physics name -> runner(case, progress) yielding (time, positions, fields).
RUNNERS = {"advection": _run_advection}
#: physics name -> the fields its runner writes.
FIELDS = {"advection": ("concentration", "volume")}


def run(case, out=None, overwrite=False, progress=False):
    """Run ``case`` (from :func:`sph.load_case`) and return a :class:`~sph.results.Result`.

    ``out``: directory for ``result.h5`` and ``vtk/`` (nothing written when None).
    ``progress``: show a progress bar on stderr.
    """
    runner = RUNNERS[case.case.physics]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(desc=case.case.name, unit="step", leave=False)

    def report(step, last_step):
        if bar is not None:
            bar.total = last_step
            bar.n = step
            bar.refresh()

    times, positions, fields = [], [], {}
    started = time.perf_counter()
    writer = None
    if out is not None:
        # created only now, after the case was validated; refuses to overwrite
        writer = ResultWriter(out, case, FIELDS[case.case.physics], case.domain.dimension, overwrite=overwrite)
    try:
        for snapshot_time, snapshot_positions, snapshot_fields in runner(case, report):
            times.append(snapshot_time)
            positions.append(snapshot_positions.copy())
            for name, values in snapshot_fields.items():
                fields.setdefault(name, []).append(np.array(values, copy=True))
            if writer is not None:
                writer.write_snapshot(snapshot_time, snapshot_positions, snapshot_fields)
    except NonFiniteError as error:
        message = f"{case.case.name}: {error}; the last good snapshot is at t = {times[-1] if times else 0.0:g} s"
        if writer is not None:
            writer.finish(status=f"failed: {message}")
        raise SimulationError(message) from error
    except BaseException as error:
        if writer is not None:
            writer.finish(status=f"failed: {type(error).__name__}: {error}")
        raise
    finally:
        if bar is not None:
            bar.close()
    wall_time = time.perf_counter() - started
    if writer is not None:
        writer.finish(status="completed", wall_time_s=wall_time)
    return Result(
        np.asarray(times),
        np.asarray(positions),
        {name: np.asarray(values) for name, values in fields.items()},
        case.to_dict(),
        "completed",
        {"wall_time_s": wall_time},
    )

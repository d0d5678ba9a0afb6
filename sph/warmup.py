"""Compile the coupled solver's time loops ahead of a run, one process per dimension.

numba compiles a function at its first call and keeps the machine code in its on-disk cache
(``cache=True``, :mod:`sph.core.jit`); later processes load it in a fraction of a second. The coupled step of
:mod:`sph.solvers.coupled_step` is large: compiling it takes about two minutes per dimension on a 2-core machine
(docs/decisions.md D49). Processes that start from a cold cache at the same time each compile it again, as numba's
cache has no lock: the workers of a parallel test run, or the jobs of a parameter sweep started together on
a fresh machine.

:func:`warm_up` compiles the coupled time loops once, the dimensions in parallel processes, and returns when
they are in the cache; started on a warm cache it takes a few seconds (the processes load the cached code).
From the command line::

    python -m sph.warmup              # 1D and 2D
    python -m sph.warmup --dims 2

The compiled loops depend on the argument types only, so one small column per dimension, with erosion
fields and with a few steps of either head mode, covers every column of that dimension.
"""

import argparse
import subprocess
import sys
import time

#: Dimensions compiled when none are given: those of the verification cases and the benchmark.
DEFAULT_DIMENSIONS = (1, 2)


def compile_dimension(dim):
    """Run a few steps of a small coupled column of ``dim`` dimensions (1 or 2:
    :class:`sph.solvers.coupled.CoupledColumn` refuses 3D boxes) with erosion fields, in both head modes, so that every
    compiled loop of the coupled solver for ``dim`` is in numba's cache."""
    from sph.core.boundaries import FaceCondition
    from sph.models.hydraulics import HydraulicModel
    from sph.solvers.coupled import CoupledColumn, Skeleton
    from sph.solvers.erosion_settings import ErosionSettings

    if dim not in (1, 2):
        raise ValueError(f"dim = {dim!r}: the coupled solver runs 1D and 2D boxes")
    spacing = 0.05
    lower, upper = [0.0] * dim, [0.2] * (dim - 1) + [0.5]
    mechanical = {"bottom": "fixed", "top": "traction"}
    for name in ("left", "right", "front", "back")[: 2 * (dim - 1)]:
        mechanical[name] = "slip"
    skeleton = Skeleton(2.0e7, 0.33, 2000.0, load=1.0e4, ramp_duration=0.01, damping=0.02, viscosity_alpha=0.1,
                        self_weight=False)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
    erosion = ErosionSettings(erosion_law="law1", erosion_coefficient=1.0, ultimate_parameters=(0.05,),
                              solid_density=2000.0, inflow_concentration={"top": 0.0})
    column = CoupledColumn(lower, upper, spacing, 1.3 * spacing, skeleton, model, 0.36, 2.0e8, mechanical, {},
                           {"top": FaceCondition("head", 0.0)}, 0.0, skin=0.13 * spacing, erosion=erosion,
                           initial_fines=0.2)
    time_step = 0.5 * column.stable_time_step()
    for _ in column.iterate(time_step, [2]):
        pass
    for _ in column.iterate(time_step, [2], implicit_head=True):
        pass


def warm_up(dims=DEFAULT_DIMENSIONS, timeout=1800.0):
    """Compile the coupled solver for each of ``dims``, one child process per dimension, all at once.

    Returns {dim: wall time (s)} of each child. Raises RuntimeError with the child's error output if one
    fails, and ValueError for a dimension other than 1 or 2 (before any process starts).
    """
    dims = tuple(int(dim) for dim in dims)
    bad = [dim for dim in dims if dim not in (1, 2)]
    if bad:
        raise ValueError(f"dims = {list(dims)}: {bad} not among 1, 2")
    started = time.perf_counter()
    children = {dim: subprocess.Popen([sys.executable, "-m", "sph.warmup", "--child", str(dim)],
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                for dim in dims}
    times, failures = {}, []
    for dim, child in children.items():
        try:
            _, error = child.communicate(timeout=max(timeout - (time.perf_counter() - started), 1.0))
        except subprocess.TimeoutExpired:
            child.kill()
            child.communicate()
            failures.append(f"dim {dim}: no result after {timeout:.0f} s")
            continue
        times[dim] = time.perf_counter() - started
        if child.returncode != 0:
            failures.append(f"dim {dim}: exit code {child.returncode}\n{error.strip()}")
    if failures:
        raise RuntimeError("compiling the coupled solver failed:\n" + "\n".join(failures))
    return times


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m sph.warmup", description=__doc__.split("\n\n")[0])
    parser.add_argument("--dims", type=int, nargs="+", default=list(DEFAULT_DIMENSIONS),
                        help="dimensions to compile (default: 1 2)")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    arguments = parser.parse_args(argv)
    if arguments.child is not None:
        compile_dimension(arguments.child)
        return 0
    try:
        times = warm_up(arguments.dims)
    except (ValueError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for dim, seconds in times.items():
        print(f"coupled solver, {dim}D: compiled or loaded from the cache in {seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

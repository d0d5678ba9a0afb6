"""Shared fixtures: small particle sets."""

import os

import numpy as np
import pytest

from sph.core.neighbours import build_neighbour_list, cell_sort_order
from sph.core.particles import apply_order, lattice


def make_set(dim, spacing, jitter=0.0, seed=0, ratio=1.3, upper=1.0):
    """A sorted lattice on [0, upper]^dim with its neighbour list: (positions, volumes, h, neighbours)."""
    positions, volumes = lattice([0.0] * dim, [upper] * dim, spacing, jitter, seed)
    smoothing_length = ratio * spacing
    order = cell_sort_order(positions, 2 * smoothing_length)
    positions, volumes = apply_order(order, positions, volumes)
    return positions, volumes, smoothing_length, build_neighbour_list(positions, smoothing_length, 0.1 * smoothing_length)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def pytest_addoption(parser):
    parser.addoption("--no-warm-up", action="store_true",
                     help="do not compile the coupled solver before the xdist workers start (sph.warmup)")


def _distributed(config):
    """True in the controller of a pytest-xdist run with workers (not in a worker, not with -n 0)."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        return False
    processes = getattr(config.option, "numprocesses", None)
    return bool(processes) and getattr(config.option, "dist", "no") != "no"


_WARM_UP_TIMES = pytest.StashKey[dict]()


def pytest_configure(config):
    # The controller compiles the coupled solver's 1D and 2D time loops once, in two processes, before the
    # workers start: from a cold cache each worker compiled both itself (about 110 s each, the same work
    # twice; docs/decisions.md D49). On a warm cache this takes a few seconds.
    if _distributed(config) and not config.getoption("--no-warm-up"):
        from sph.warmup import warm_up

        try:
            config.stash[_WARM_UP_TIMES] = warm_up()
        except RuntimeError as error:
            # a solver that does not compile or run fails in its own tests; the rest of the suite runs on
            config.stash[_WARM_UP_TIMES] = {"failed": " ".join(str(error).splitlines()[:2])}
    # Under pytest-xdist (``-n auto`` in pyproject.toml: two workers on the two-core machine) each worker
    # keeps numba's parallel loops on one thread: two workers with two threads each put four busy threads
    # on two cores, and the idle threads' spin-waits took the CPU time the other worker needed (measured:
    # the suite ran longer with two workers than with one; docs/decisions.md D48).
    if os.environ.get("PYTEST_XDIST_WORKER"):
        import numba

        numba.set_num_threads(1)


def pytest_report_header(config):
    times = config.stash.get(_WARM_UP_TIMES, None)
    if times and "failed" in times:
        return f"sph.warmup: {times['failed']} (see the coupled solver's tests)"
    if times:
        return "coupled solver compiled or loaded from numba's cache (sph.warmup): " + ", ".join(
            f"{dim}D {seconds:.0f} s" for dim, seconds in times.items())
    return None


def pytest_collection_modifyitems(config, items):
    """The verification cases first, each with its two tests in one xdist group, then the slow tests.

    One group per case keeps a case's pass and wrong-input tests in one worker, where the cached reference
    solution (the FiPy erosion column, about 45 s; the Biot FEM) is computed once. Starting the long tests
    first keeps them off the end of the run, where one worker would finish them alone.
    """
    for item in items:
        callspec = getattr(item, "callspec", None)
        if item.get_closest_marker("verification") is not None and callspec is not None and "name" in callspec.params:
            item.add_marker(pytest.mark.xdist_group(f"case-{callspec.params['name']}"))

    def rank(item):
        if item.get_closest_marker("verification") is not None:
            return 0
        return 1 if item.get_closest_marker("slow") is not None else 2

    items[:] = sorted(items, key=rank)

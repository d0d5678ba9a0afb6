"""The one place where numba options are set.

Every compiled function in :mod:`sph` is decorated with :func:`serial` (a
kernel for one particle or pair, or a loop that must stay in order),
:func:`inlined` (a small kernel of a hot loop, inlined into its callers) or
:func:`parallel` (a driver that loops over particles with ``prange``).

``cache=True`` keeps compiled machine code on disk next to the sources, so the
roughly two seconds of compilation per kernel set is paid once per machine.
Fast-math is on, with every flag but two: the loops are sums of products whose
order is not fixed anyway (``reassoc``, ``contract``), which lets the compiler
reorder and vectorise them. Left out are ``nnan`` and ``ninf``, under which the
compiler may assume that no value is NaN or infinite: with them, ``np.isfinite``
in a compiled loop folds to true (a check that never fails), and a NaN can pass
a comparison as a number. Without them a NaN or an inf reaches the checks of the
time loops, at a cost within the noise of the timings (docs/decisions.md D40).
"""

import numba

#: Fast-math flags: all of LLVM's but ``nnan`` and ``ninf`` (see above).
FAST_MATH_FLAGS = frozenset({"reassoc", "contract", "arcp", "nsz", "afn"})

#: Options shared by every compiled function.
JIT_OPTIONS = {"cache": True, "fastmath": set(FAST_MATH_FLAGS), "nogil": True, "error_model": "numpy"}

#: ``prange``, re-exported so modules take it from one place.
prange = numba.prange


def serial(function):
    """Compile ``function`` as a serial numba kernel with the shared options."""
    return numba.njit(**JIT_OPTIONS)(function)


def inlined(function):
    """Compile ``function`` as a serial kernel that numba inlines into every compiled caller.

    For the small per-particle and per-pair kernels of the hot loops: a call that is not inlined passes
    each array argument as a reference-counted structure, which costs more than these kernels' arithmetic
    (docs/decisions.md D35).
    """
    return numba.njit(inline="always", **JIT_OPTIONS)(function)


def parallel(function):
    """Compile ``function`` as a parallel numba driver with the shared options."""
    return numba.njit(parallel=True, **JIT_OPTIONS)(function)


def python_function(compiled):
    """The plain Python function behind a compiled kernel (numba's ``py_func``), for numpy arrays at Python
    level; the function itself when compilation is switched off (``NUMBA_DISABLE_JIT=1``)."""
    return getattr(compiled, "py_func", compiled)


def set_threads(count):
    """Set the number of threads used by parallel drivers (1 up to the core count).

    Returns the previous setting so that callers can restore it.
    """
    previous = numba.get_num_threads()
    if count is not None:
        if not 1 <= int(count) <= numba.config.NUMBA_NUM_THREADS:
            raise ValueError(
                f"threads = {count!r}: must lie between 1 and "
                f"{numba.config.NUMBA_NUM_THREADS} on this machine"
            )
        numba.set_num_threads(int(count))
    return previous


def thread_count():
    """Number of threads the parallel drivers use now."""
    return numba.get_num_threads()

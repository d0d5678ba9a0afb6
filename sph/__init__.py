"""Five-phase SPH for seepage-induced internal erosion (Ma, Bui, Lian, Tran & Nguyen, CMAME 401, 2022).

The user's entry points::

    case = sph.load_case("advection_gaussian.toml")   # or a dict, or sph.case_path(name)
    result = sph.run(case, out="runs/gauss")          # HDF5 + VTK when out is given
    result.times, result.positions(-1), result.field("concentration", -1)
    again = sph.open_result("runs/gauss")

The compiled building blocks live in :mod:`sph.core.kernels`, :mod:`sph.core.neighbours`,
:mod:`sph.core.operators`, :mod:`sph.core.integrate` and :mod:`sph.solvers.transport`.

Conventions: SI units; z upwards; tension positive; the smoothing length is
``smoothing_length``, never ``h``, which the paper also uses for the pressure head.
"""

from sph.io.case import Case, CaseError, available_cases, case_path, load_case
from sph.io.results import Result, open_result
from sph.simulation import SimulationError, run

__version__ = "0.1.0"

__all__ = [
    "Case",
    "CaseError",
    "Result",
    "SimulationError",
    "available_cases",
    "case_path",
    "load_case",
    "open_result",
    "run",
    "__version__",
]

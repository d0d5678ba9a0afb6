"""Five-phase SPH for seepage-induced internal erosion (Ma, Bui, Lian, Tran & Nguyen, CMAME 401, 2022).

The user's entry points::

    case = sph.load_case("advection_gaussian.toml")   # or a dict, or sph.case_path(name)
    result = sph.run(case, out="runs/gauss")          # HDF5 + VTK when out is given
    result.times, result.positions(-1), result.field("concentration", -1)
    again = sph.open_result("runs/gauss")

The compiled building blocks live in :mod:`sph.kernels`, :mod:`sph.neighbours`,
:mod:`sph.operators`, :mod:`sph.integrate` and :mod:`sph.transport`.

Conventions: SI units; z upwards; tension positive; the smoothing length is
``smoothing_length``, never ``h``, which the paper also uses for the pressure head.
"""

from sph.case import Case, CaseError, available_cases, case_path, load_case
from sph.results import Result, open_result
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

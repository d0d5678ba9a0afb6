r"""1D Biot consolidation (u-p) on scikit-fem: Taylor-Hood elements, backward Euler, two stages.

Independent of :mod:`sph`. SI units; z upwards from the fixed, impervious base (z = 0) to the loaded
top (z = H); tension positive; pore pressure p positive in compression.

Equations (quasi-static, no gravity: the excess over the geostatic state of a linear problem)
    .. math::
        \frac{\partial}{\partial z}\Big(E_{oed}\frac{\partial u}{\partial z} - p\Big) = 0, \qquad
        \frac{\phi}{K_f}\frac{\partial p}{\partial t} + \frac{\partial^2 u}{\partial z\,\partial t}
        - \frac{\partial}{\partial z}\Big(\frac{k}{\gamma_w}\frac{\partial p}{\partial z}\Big) = 0,

    with u(0) = 0, no flow through the base, a total stress :math:`-q` on the top. Stage 1: the load
    applied at once with the top impervious (undrained), which gives the uniform
    :math:`p_0 = q (K_f/\phi)/(E_{oed} + K_f/\phi)`. Stage 2: the top drained, p(H) = 0, load held.

Weak form, for test functions v (displacement) and w (pressure),
    .. math::
        \int E_{oed} u' v' - \int p\, v' = -q\, v(H), \qquad
        \int \frac{\phi}{K_f}\dot p\, w + \int \dot u' w + \int \frac{k}{\gamma_w} p' w' = 0,

    quadratic u and linear p (``ElementLineP2`` / ``ElementLineP1``, the inf-sup stable Taylor-Hood
    pair; equal order oscillates at early times). Backward Euler in time on a grid graded as
    :math:`t_1 (j/n)^g` up to the first output time (the drained top makes the start singular) and
    uniform after it; :func:`solve_consolidation` can Richardson-extrapolate two grids (second order).

Series solution (Terzaghi) for the self-checks: :func:`terzaghi_pressure`, :func:`terzaghi_degree`,
with :math:`c_v = k/(\gamma_w(1/E_{oed} + \phi/K_f))`, :math:`T_v = c_v t/H^2`.
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg
from skfem import Basis, BilinearForm, ElementLineP1, ElementLineP2, MeshLine, asm


@dataclass(frozen=True)
class ConsolidationProblem:
    """The 1D column (SI): height H (m), E (Pa), nu (-), porosity (-), K_f (Pa), k (m/s), load q (Pa)."""

    height: float
    young_modulus: float
    poisson_ratio: float
    porosity: float
    fluid_bulk_modulus: float
    permeability: float
    load: float
    unit_weight: float = 9810.0

    def __post_init__(self):
        for name in ("height", "young_modulus", "fluid_bulk_modulus", "permeability", "unit_weight"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be positive")
        if not -1.0 < self.poisson_ratio < 0.5:
            raise ValueError(f"poisson_ratio = {self.poisson_ratio!r}: must lie in (-1, 0.5)")
        if not 0.0 < self.porosity < 1.0:
            raise ValueError(f"porosity = {self.porosity!r}: must lie in (0, 1)")

    @property
    def constrained_modulus(self):
        """E_oed (Pa)."""
        nu = self.poisson_ratio
        return self.young_modulus * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))

    @property
    def consolidation_coefficient(self):
        """c_v (m^2/s), with the fluid's compressibility."""
        return self.permeability / (self.unit_weight * (1.0 / self.constrained_modulus
                                                        + self.porosity / self.fluid_bulk_modulus))

    @property
    def undrained_pressure(self):
        """p_0 after the undrained loading (Pa)."""
        fluid = self.fluid_bulk_modulus / self.porosity
        return self.load * fluid / (self.constrained_modulus + fluid)

    @property
    def consolidation_settlement(self):
        """Settlement of the top between the undrained state and the end of consolidation (m)."""
        return self.undrained_pressure * self.height / self.constrained_modulus

    def time_of(self, time_factor):
        """t (s) at time factor T_v."""
        return np.asarray(time_factor, dtype=np.float64) * self.height**2 / self.consolidation_coefficient


@dataclass
class ConsolidationSolution:
    """Stage-2 solution at ``times`` (s after the drainage starts).

    elevations (m) of the pressure nodes; pressure (times, nodes) Pa; settlement of the top since the
    undrained state (times,) m, positive downwards; degree = settlement / final consolidation settlement.
    undrained_pressure: nodal p after stage 1 (Pa).
    """

    times: np.ndarray
    elevations: np.ndarray
    pressure: np.ndarray
    settlement: np.ndarray
    degree: np.ndarray
    undrained_pressure: np.ndarray


@BilinearForm
def _stiffness(trial, test, coefficients):
    return coefficients["modulus"] * trial.grad[0] * test.grad[0]


@BilinearForm
def _coupling(trial, test, coefficients):
    """int p v' (trial p, test v)."""
    return trial * test.grad[0]


@BilinearForm
def _storage(trial, test, coefficients):
    return coefficients["storage"] * trial * test


@BilinearForm
def _conductance(trial, test, coefficients):
    return coefficients["conductance"] * trial.grad[0] * test.grad[0]


def _time_grid(output_times, steps_per_output, grading):
    """Step end times: graded as t_1 (j/n)^g on (0, t_1], uniform on each later output interval."""
    output_times = np.asarray(output_times, dtype=np.float64)
    if output_times.ndim != 1 or output_times.size == 0 or output_times[0] <= 0.0 or np.any(np.diff(output_times) <= 0):
        raise ValueError(f"output_times = {output_times.tolist()}: need positive, increasing times (s)")
    if steps_per_output < 1:
        raise ValueError(f"steps_per_output = {steps_per_output!r}: must be at least 1")
    n = int(steps_per_output)
    grid = [output_times[0] * (np.arange(1, n + 1) / n) ** grading]
    for start, end in zip(output_times[:-1], output_times[1:]):
        grid.append(start + (end - start) * np.arange(1, n + 1) / n)
    return np.concatenate(grid)


def _march(problem, output_times, elements, steps_per_output, grading):
    mesh = MeshLine(np.linspace(0.0, problem.height, elements + 1))
    displacement_basis = Basis(mesh, ElementLineP2(), intorder=4)
    pressure_basis = displacement_basis.with_element(ElementLineP1())  # same quadrature points
    stiffness = asm(_stiffness, displacement_basis, modulus=problem.constrained_modulus)
    coupling = asm(_coupling, pressure_basis, displacement_basis)  # (displacement dofs, pressure dofs)
    storage = asm(_storage, pressure_basis, storage=problem.porosity / problem.fluid_bulk_modulus)
    conductance = asm(_conductance, pressure_basis, conductance=problem.permeability / problem.unit_weight)
    n_u = displacement_basis.N
    n_p = pressure_basis.N
    top_u = displacement_basis.get_dofs(lambda x: np.isclose(x[0], problem.height)).all()
    base_u = displacement_basis.get_dofs(lambda x: np.isclose(x[0], 0.0)).all()
    top_p = pressure_basis.get_dofs(lambda x: np.isclose(x[0], problem.height)).all()
    force = np.zeros(n_u + n_p)
    force[top_u] = -problem.load
    elevations = pressure_basis.doflocs[0]
    order = np.argsort(elevations)

    def solve(matrix, right, fixed):
        free = np.setdiff1d(np.arange(n_u + n_p), fixed)
        solution = np.zeros(n_u + n_p)
        matrix = matrix.tocsr()
        solution[free] = sparse_linalg.spsolve(matrix[free][:, free].tocsc(), right[free])
        return solution

    # stage 1: undrained loading from rest, instantaneous
    undrained = sparse.bmat([[stiffness, -coupling], [coupling.T, storage]])
    state = solve(undrained, force, base_u)
    initial_top = state[top_u].item()
    p_undrained = state[n_u:][order].copy()
    # stage 2: top drained, backward Euler
    grid = _time_grid(output_times, steps_per_output, grading)
    fixed = np.concatenate([base_u, n_u + top_p])
    free = np.setdiff1d(np.arange(n_u + n_p), fixed)
    previous_time = 0.0
    wanted = set(np.round(np.asarray(output_times) / grid[-1], 14))
    pressures, settlements = [], []
    cached_step, factor = None, None
    for now in grid:
        step = now - previous_time
        if cached_step is None or not np.isclose(step, cached_step, rtol=1e-12, atol=0.0):
            matrix = sparse.bmat([[stiffness, -coupling], [coupling.T, storage + step * conductance]]).tocsr()
            factor = sparse_linalg.splu(matrix[free][:, free].tocsc())
            cached_step = step
        right = np.concatenate([force[:n_u], coupling.T @ state[:n_u] + storage @ state[n_u:]])
        state = np.zeros(n_u + n_p)
        state[free] = factor.solve(right[free])
        previous_time = now
        if np.round(now / grid[-1], 14) in wanted:
            pressures.append(state[n_u:][order].copy())
            settlements.append(initial_top - state[top_u].item())
    return elevations[order], np.array(pressures), np.array(settlements), p_undrained


def solve_consolidation(problem, output_times, elements=400, steps_per_output=200, grading=3.0, richardson=True):
    """Stage 2 of the column at ``output_times`` (s after drainage starts) -> :class:`ConsolidationSolution`.

    ``elements`` linear pressure / quadratic displacement elements over the height; ``steps_per_output``
    backward-Euler steps in every output interval (graded by ``grading`` in the first); with
    ``richardson`` the same grid with every step halved is run too and the two are combined,
    2 fine - coarse, which removes the first-order time error.
    """
    if not isinstance(problem, ConsolidationProblem):
        raise TypeError("problem must be a ConsolidationProblem")
    if int(elements) < 1:
        raise ValueError(f"elements = {elements!r}: must be at least 1")
    output_times = np.asarray(output_times, dtype=np.float64)
    elevations, pressure, settlement, undrained = _march(problem, output_times, int(elements), steps_per_output,
                                                         grading)
    if richardson:
        _, fine_p, fine_s, _ = _march(problem, output_times, int(elements), 2 * steps_per_output, grading)
        pressure = 2.0 * fine_p - pressure
        settlement = 2.0 * fine_s - settlement
    return ConsolidationSolution(output_times, elevations, pressure, settlement,
                                 settlement / problem.consolidation_settlement, undrained)


def terzaghi_pressure(depth_ratio, time_factor, initial_pressure=1.0, terms=400):
    """Excess pore pressure at z/H = ``depth_ratio`` below the drained face at time factor T_v (units of p_0)."""
    order = np.arange(terms)
    eigen = np.pi * (2 * order + 1) / 2.0
    depth_ratio = np.asarray(depth_ratio, dtype=np.float64)
    modes = (2.0 / eigen) * np.sin(np.multiply.outer(depth_ratio, eigen)) * np.exp(-(eigen**2) * float(time_factor))
    return initial_pressure * modes.sum(axis=-1)


def terzaghi_degree(time_factor, terms=400):
    """Average degree of consolidation U(T_v) (-)."""
    order = np.arange(terms)
    eigen = np.pi * (2 * order + 1) / 2.0
    time_factor = np.asarray(time_factor, dtype=np.float64)
    return 1.0 - np.sum((2.0 / eigen**2) * np.exp(-np.multiply.outer(time_factor, eigen**2)), axis=-1)

r"""1D Richards equation reference solver (P1 finite elements on scikit-fem).

Independent of :mod:`sph`. SI units: z in m (vertical, positive upwards, column from
z = 0 at the bottom to z = height at the top), t in s, pressure head ``head`` =
p / (rho_w g) in m, total head H = head + z.

Equation (mixed form)
    .. math::

        \frac{\partial w(\psi)}{\partial t}
        = \frac{\partial}{\partial z}\left[K(\psi)\left(\frac{\partial \psi}{\partial z} + 1\right)\right] + s(z, t),

    with the water content (m^3 water per m^3 soil)

    .. math::

        w(\psi) = n\, S_r(\psi) + S_s \max(\psi, 0), \qquad S_s = n \rho_w g / K_f ,

    n the porosity, K_f the fluid bulk modulus (Pa), S_s the storage coefficient
    (1/m). S_s models the compressible pore water of the SPH side; it acts only where
    head >= 0 (saturated), where it keeps the storage term non-degenerate. With
    K_f = 2e9 Pa and n = 0.4, S_s ~ 2e-6 1/m. K_f = inf gives S_s = 0. ``s`` is an
    optional volumetric source (m^3/m^3/s), used for manufactured solutions.

    The upward Darcy flux is q_z = -K (d psi/dz + 1) (m/s).

Boundary conditions (``ColumnProblem.bottom`` / ``.top``)
    * ``("head", value)``: Dirichlet pressure head (m);
    * ``("flux", value)``: prescribed volumetric flux INTO the column (m/s), i.e.
      positive upward at the bottom (q_z(0) = value) and positive downward at the top
      (-q_z(height) = value, infiltration);
    * ``("impervious",)``: zero flux.

    ``value`` is a number or a callable of time t (s) returning one; it is evaluated at
    the end of each time step (implicit).

Discretisation
    Linear Lagrange elements (``MeshLine``, ``ElementLineP1``); implicit Euler in time;
    the weak form, for every test function v,

    .. math::

        \int \frac{w^{n+1} - w^n}{\Delta t} v
        + \int K \frac{\partial \psi}{\partial z}\frac{\partial v}{\partial z}
        + \int K \frac{\partial v}{\partial z}
        = \left[q_{in} v\right]_{boundary} + \int s v ,

    i.e. the nodal residual R(psi) = M (w(psi) - w^n)/dt + A(K) psi + g(K) - b - f, with
    M the mass matrix (lumped to its row sums by default, so w is nodal), A the
    stiffness, g the gravity load int K dv/dz, b the nodal boundary inflows and f the
    source load. K enters A and g as the P1 interpolant of the nodal conductivities
    K(psi_i) (``basis.interpolate``); for linear elements this equals using the
    arithmetic mean of the two nodal K of each element.

    Modified Picard iteration (Celia, Bouloutas & Zarba, Water Resour. Res. 26 (1990)
    1483-1496): with the nodal capacity C = dw/dpsi at the iterate m,

    .. math::

        \left(\frac{M C^m}{\Delta t} + A(K^m)\right)\delta = -R(\psi^m), \qquad
        \psi^{m+1} = \psi^m + \delta ,

    with delta = 0 on Dirichlet nodes (eliminated by ``skfem.condense``); the iterate
    carries the Dirichlet values of the new time level from the start. A step converges
    when max|delta| < ``tolerance`` (m) AND the relative mass-balance residual of the
    free rows is below ``mass_tolerance``; the accepted state is the last iterate, at
    which the residual has been re-evaluated.

Mass balance
    Stored water (m^3 per m^2 of column cross-section, i.e. m): W = sum_i m_i w_i with
    m_i the lumped (row-sum) masses; W is the same for the consistent mass matrix. The
    inflow through a Dirichlet end is the residual of its row at the accepted state
    (the flux that makes that row hold), not a finite-difference gradient; through a
    flux end it is the prescribed value. Per step the relative error is

    .. math::

        e = \frac{|W^{n+1} - W^n - \Delta t\,(q_{top} + q_{bottom} + F)|}
                 {\max(|W^{n+1} - W^n|,\ \Delta t\,(|q_{top}| + |q_{bottom}| + |F|),\ \epsilon W^{n+1})},

    F = int s dz (m/s) the source, epsilon the machine epsilon (a round-off floor for
    steps in which nothing changes). The cumulative error uses W(t) - W(0) and the
    time-integrated inflows (and the time-integrated absolute values in the
    denominator) instead.
"""

import math
import numbers
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse as sparse
from scipy.sparse.linalg import spsolve
from skfem import Basis, BilinearForm, ElementLineP1, LinearForm, MeshLine, asm, condense

BOUNDARY_KINDS = ("head", "flux", "impervious")


@BilinearForm
def _conductance(trial, test, coefficients):
    """int K du/dz dv/dz (m/s per m of head)."""
    return coefficients["conductivity"] * trial.grad[0] * test.grad[0]


@BilinearForm
def _mass(trial, test, coefficients):
    """int u v (m)."""
    return trial * test


@LinearForm
def _gravity_load(test, coefficients):
    """int K dv/dz (m/s)."""
    return coefficients["conductivity"] * test.grad[0]


@LinearForm
def _source_load(test, coefficients):
    """int s v (m/s)."""
    return coefficients["source"] * test


def _check_boundary(name, spec):
    """Validate a boundary specification; returns it as a tuple."""
    if not isinstance(spec, tuple) or not spec or spec[0] not in BOUNDARY_KINDS:
        raise ValueError(f"{name} = {spec!r}: expected ('head', value), ('flux', value) or ('impervious',)")
    if spec[0] == "impervious":
        if len(spec) != 1:
            raise ValueError(f"{name} = {spec!r}: ('impervious',) takes no value")
        return spec
    if len(spec) != 2:
        raise ValueError(f"{name} = {spec!r}: ('{spec[0]}', value) takes exactly one value")
    value = spec[1]
    is_number = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if not callable(value) and not (is_number and math.isfinite(value)):
        raise ValueError(f"{name} = {spec!r}: value must be a finite number or a callable of time (s)")
    return spec


def _boundary_value(spec, time):
    """Value of a ('head'|'flux', value) specification at ``time`` (s); 0 for impervious."""
    if spec[0] == "impervious":
        return 0.0
    value = spec[1](time) if callable(spec[1]) else spec[1]
    return float(value)


@dataclass(frozen=True)
class ColumnProblem:
    """A vertical soil column for :func:`solve_richards`.

    Attributes
    ----------
    height : column height (m); the column spans 0 <= z <= height, z upwards.
    porosity : porosity n (-), in (0, 1).
    model : hydraulic model with ``saturation``, ``saturation_slope``, ``conductivity``
        (see :mod:`reference.hydraulics`).
    initial_head : callable z (m, array) -> pressure head (m) at t = 0.
    bottom, top : boundary conditions, see the module docstring. Defaults: bottom
        ``("head", 0.0)`` (water table at the base), top ``("impervious",)``.
    fluid_bulk_modulus : K_f (Pa) for the saturated storage coefficient; inf = rigid water.
    water_density : rho_w (kg/m^3).
    gravity : g (m/s^2).
    """

    height: float
    porosity: float
    model: object
    initial_head: Callable
    bottom: tuple = ("head", 0.0)
    top: tuple = ("impervious",)
    fluid_bulk_modulus: float = math.inf
    water_density: float = 1000.0
    gravity: float = 9.81

    def __post_init__(self):
        if not (math.isfinite(self.height) and self.height > 0.0):
            raise ValueError(f"height = {self.height!r}: must be positive and finite (m)")
        if not 0.0 < self.porosity < 1.0:
            raise ValueError(f"porosity = {self.porosity!r}: must lie in (0, 1)")
        for method in ("saturation", "saturation_slope", "conductivity"):
            if not callable(getattr(self.model, method, None)):
                raise ValueError(f"model = {self.model!r}: has no method {method}(head)")
        if not callable(self.initial_head):
            raise ValueError(f"initial_head = {self.initial_head!r}: must be a callable z -> head (m)")
        _check_boundary("bottom", self.bottom)
        _check_boundary("top", self.top)
        if not self.fluid_bulk_modulus > 0.0:
            raise ValueError(f"fluid_bulk_modulus = {self.fluid_bulk_modulus!r}: must be positive (Pa), inf allowed")
        if not (math.isfinite(self.water_density) and self.water_density > 0.0):
            raise ValueError(f"water_density = {self.water_density!r}: must be positive (kg/m^3)")
        if not (math.isfinite(self.gravity) and self.gravity > 0.0):
            raise ValueError(f"gravity = {self.gravity!r}: must be positive (m/s^2)")

    @property
    def storage_coefficient(self):
        """S_s = n rho_w g / K_f (1/m); 0 for K_f = inf."""
        return self.porosity * self.water_density * self.gravity / self.fluid_bulk_modulus

    def water_content(self, head):
        """w = n S_r(head) + S_s max(head, 0) (m^3/m^3)."""
        head = np.asarray(head, dtype=np.float64)
        return self.porosity * self.model.saturation(head) + self.storage_coefficient * np.maximum(head, 0.0)

    def capacity(self, head):
        """dw/dhead = n dS_r/dhead + S_s [head >= 0] (1/m)."""
        head = np.asarray(head, dtype=np.float64)
        return self.porosity * self.model.saturation_slope(head) + self.storage_coefficient * (head >= 0.0)


@dataclass(frozen=True)
class RichardsSolution:
    """Result of :func:`solve_richards`.

    Attributes
    ----------
    z : (n_nodes,) node heights (m), increasing.
    times : (n_outputs,) output times (s).
    heads : (n_outputs, n_nodes) pressure head (m) at the output times.
    step_times : (n_steps,) end time of every step (s).
    iterations : (n_steps,) Picard iterations (linear solves) per step.
    mass_balance : (n_steps,) relative mass-balance error per step (module docstring).
    cumulative_mass_balance : (n_steps,) relative error of W(t) - W(0) against the
        time-integrated inflow, after every step.
    top_inflow, bottom_inflow : (n_steps,) flux into the column through the top / bottom
        over every step (m/s; from the Dirichlet-row residual on head ends).
    stored_water : (n_steps + 1,) W after every step, W[0] at t = 0 (m).
    """

    z: np.ndarray
    times: np.ndarray
    heads: np.ndarray
    step_times: np.ndarray
    iterations: np.ndarray
    mass_balance: np.ndarray
    cumulative_mass_balance: np.ndarray
    top_inflow: np.ndarray
    bottom_inflow: np.ndarray
    stored_water: np.ndarray

    def head_at(self, z, time_index):
        """Pressure head (m) at heights ``z`` (m) and output ``time_index``, linear interpolation."""
        return np.interp(z, self.z, self.heads[time_index])


def _check_output_times(output_times):
    times = np.atleast_1d(np.asarray(output_times, dtype=np.float64))
    if times.ndim != 1 or times.size == 0:
        raise ValueError(f"output_times = {output_times!r}: expected a non-empty 1D sequence (s)")
    if not np.all(np.isfinite(times)) or times[0] < 0.0 or np.any(np.diff(times) < 0.0):
        raise ValueError(f"output_times = {output_times!r}: must be finite, >= 0 and non-decreasing (s)")
    return times


def solve_richards(
    problem,
    element_size,
    time_step,
    output_times,
    *,
    source=None,
    max_picard=50,
    tolerance=1e-10,
    mass_tolerance=1e-10,
    lumped=True,
):
    """Solve the 1D Richards equation of ``problem`` (module docstring) up to max(output_times).

    Parameters
    ----------
    problem : :class:`ColumnProblem`.
    element_size : target element length (m); the mesh is uniform with
        ceil(height / element_size) elements (so the actual size is <= element_size).
    time_step : implicit Euler step (s); a step is shortened to land on each output time.
    output_times : non-decreasing times (s) at which the head is stored (0 = initial state).
    source : optional callable (z, t) -> volumetric source (m^3/m^3/s), z an array (m);
        evaluated at the quadrature points at the end of each step.
    max_picard : maximum Picard iterations per step; RuntimeError beyond.
    tolerance : convergence threshold on max |delta head| (m).
    mass_tolerance : convergence threshold on the relative mass-balance residual of the
        free rows (same normalisation as ``RichardsSolution.mass_balance``).
    lumped : lump the mass matrix (row sums; default) or keep it consistent.

    Returns
    -------
    :class:`RichardsSolution`.
    """
    if not isinstance(problem, ColumnProblem):
        raise ValueError(f"problem = {problem!r}: expected a ColumnProblem")
    if not (math.isfinite(element_size) and 0.0 < element_size <= problem.height):
        raise ValueError(f"element_size = {element_size!r}: must lie in (0, height = {problem.height!r}] (m)")
    if not (math.isfinite(time_step) and time_step > 0.0):
        raise ValueError(f"time_step = {time_step!r}: must be positive and finite (s)")
    if not (isinstance(max_picard, int) and max_picard >= 1):
        raise ValueError(f"max_picard = {max_picard!r}: must be an integer >= 1")
    if not tolerance > 0.0:
        raise ValueError(f"tolerance = {tolerance!r}: must be positive (m)")
    if not mass_tolerance > 0.0:
        raise ValueError(f"mass_tolerance = {mass_tolerance!r}: must be positive")
    if source is not None and not callable(source):
        raise ValueError(f"source = {source!r}: must be None or a callable (z, t) -> m^3/m^3/s")
    output_times = _check_output_times(output_times)

    element_count = max(1, math.ceil(problem.height / element_size - 1e-9))
    mesh = MeshLine(np.linspace(0.0, problem.height, element_count + 1))
    basis = Basis(mesh, ElementLineP1())
    z_nodes = basis.doflocs[0].copy()
    bottom_node = int(np.argmin(z_nodes))
    top_node = int(np.argmax(z_nodes))
    node_count = z_nodes.size

    mass_matrix = asm(_mass, basis).tocsr()
    lumped_mass = np.asarray(mass_matrix.sum(axis=1)).ravel()
    quadrature_z = np.asarray(basis.global_coordinates()[0])

    ends = ((bottom_node, problem.bottom), (top_node, problem.top))
    dirichlet_nodes = np.array([node for node, spec in ends if spec[0] == "head"], dtype=np.int64)
    free_mask = np.ones(node_count, dtype=bool)
    free_mask[dirichlet_nodes] = False

    head = np.broadcast_to(np.asarray(problem.initial_head(z_nodes), dtype=np.float64), z_nodes.shape).copy()
    if not np.all(np.isfinite(head)):
        raise ValueError("initial_head: returned non-finite values")
    water = problem.water_content(head)
    stored_initial = float(lumped_mass @ water)

    output_heads = []
    step_times, iteration_counts, step_errors, cumulative_errors = [], [], [], []
    top_inflows, bottom_inflows, stored = [], [], [stored_initial]
    net_inflow_total = 0.0
    gross_inflow_total = 0.0
    time = 0.0

    for output_time in output_times:
        while output_time - time > 1e-9 * time_step:
            if output_time - (time + time_step) > 1e-9 * time_step:
                step, new_time = time_step, time + time_step
            else:  # last (possibly shortened) step lands exactly on the output time
                step, new_time = output_time - time, output_time

            boundary_load = np.zeros(node_count)
            for node, spec in ends:
                if spec[0] == "head":
                    head[node] = _boundary_value(spec, new_time)
                else:
                    boundary_load[node] += _boundary_value(spec, new_time)
            if source is None:
                source_load = np.zeros(node_count)
            else:
                source_values = np.broadcast_to(
                    np.asarray(source(quadrature_z, new_time), dtype=np.float64), quadrature_z.shape
                )
                source_load = asm(_source_load, basis, source=source_values)
            source_total = float(source_load.sum())

            water_old = water
            largest_update = math.inf
            iterations = 0
            while True:
                conductivity = basis.interpolate(problem.model.conductivity(head))
                conductance = asm(_conductance, basis, conductivity=conductivity).tocsr()
                gravity = asm(_gravity_load, basis, conductivity=conductivity)
                water = problem.water_content(head)
                change = water - water_old
                storage_rate = lumped_mass * change / step if lumped else mass_matrix @ change / step
                residual = storage_rate + conductance @ head + gravity - boundary_load - source_load

                inflow = boundary_load.copy()
                inflow[dirichlet_nodes] = residual[dirichlet_nodes]
                stored_new = float(lumped_mass @ water)
                stored_change = float(lumped_mass @ change)
                net_inflow = step * (inflow[top_node] + inflow[bottom_node] + source_total)
                gross_inflow = step * (abs(inflow[top_node]) + abs(inflow[bottom_node]) + abs(source_total))
                scale = max(abs(stored_change), gross_inflow, np.finfo(float).eps * abs(stored_new))
                balance_error = abs(stored_change - net_inflow) / scale if scale > 0.0 else 0.0

                if iterations > 0 and largest_update < tolerance and balance_error < mass_tolerance:
                    break
                if iterations >= max_picard or not np.all(np.isfinite(head)):
                    raise RuntimeError(
                        f"Picard iteration failed (diverged, or max_picard = {max_picard} iterations) at "
                        f"t = {new_time!r} s (max|delta| = {largest_update:.3e} m, mass error = {balance_error:.3e})"
                    )
                capacity = problem.capacity(head)
                if lumped:
                    storage_matrix = sparse.diags(lumped_mass * capacity / step)
                else:
                    storage_matrix = mass_matrix @ sparse.diags(capacity / step)
                jacobian = (storage_matrix + conductance).tocsr()
                if dirichlet_nodes.size:
                    reduced_matrix, reduced_rhs, delta, interior = condense(
                        jacobian, -residual, D=dirichlet_nodes, expand=True
                    )
                    delta = delta.copy()
                    delta[interior] = spsolve(reduced_matrix.tocsc(), reduced_rhs)
                else:
                    delta = spsolve(jacobian.tocsc(), -residual)
                head = head + delta
                largest_update = float(np.max(np.abs(delta)))
                iterations += 1

            time = new_time
            net_inflow_total += net_inflow
            gross_inflow_total += gross_inflow
            cumulative_change = stored_new - stored_initial
            cumulative_scale = max(
                abs(cumulative_change), gross_inflow_total, np.finfo(float).eps * abs(stored_new)
            )
            step_times.append(time)
            iteration_counts.append(iterations)
            step_errors.append(balance_error)
            cumulative_errors.append(
                abs(cumulative_change - net_inflow_total) / cumulative_scale if cumulative_scale > 0.0 else 0.0
            )
            top_inflows.append(float(inflow[top_node]))
            bottom_inflows.append(float(inflow[bottom_node]))
            stored.append(stored_new)
        output_heads.append(head.copy())

    return RichardsSolution(
        z=z_nodes,
        times=output_times.copy(),
        heads=np.array(output_heads),
        step_times=np.array(step_times),
        iterations=np.array(iteration_counts, dtype=np.int64),
        mass_balance=np.array(step_errors),
        cumulative_mass_balance=np.array(cumulative_errors),
        top_inflow=np.array(top_inflows),
        bottom_inflow=np.array(bottom_inflows),
        stored_water=np.array(stored),
    )

r"""Implicit integration of the pressure-head equation on rigid soil (Eq. 80 without solid terms).

The explicit leap-frog of :mod:`sph.solvers.seepage` is bound by Eq. 84,
:math:`\Delta t \propto \phi h^2 \gamma_f/(K_f k)` where the soil is saturated: 1e-8 h steps at the paper's
K_f = 2e9 Pa. Here the same SPH operator is
assembled as a sparse matrix and the equation is integrated in its mixed (mass-conservative) form,

.. math:: \frac{d W_i}{dt} = \nabla\cdot(k\nabla H)_i, \qquad W(h) = \phi S_r(h)\,(1 + \gamma_f h/K_f),

the stored water per unit volume of :meth:`sph.solvers.seepage.SeepageColumn.stored_water`, so that the change of
stored water is what the discrete fluxes deliver, not :math:`C_r\,dh` (which loses mass where
:math:`C_r` changes over a step, Celia et al. 1990).

Space: the corrected Laplacian of Eq. 73 is linear in H once the pairwise :math:`k_{ij}` are fixed,
:math:`\nabla\cdot(k\nabla H)_i = \sum_j a_{ij}(H_j - H_i)` with
:math:`a_{ij} = \frac{d}{K_i} V_j k_{ij}\,[F_{ij} - \hat\nabla_i W_{ij}\cdot\mathbf{m}_i]`,
:math:`\mathbf{m}_i = \sum_j V_j \mathbf{x}_{ji} F_{ij}` (the same numbers as :func:`sph.core.operators.diffusion_at`,
which a test checks to round-off). A ghost's head is affine in its mirror's, :math:`H_g = s_g H_m + t_g`
(:mod:`sph.core.boundaries`: s = 1 for impervious and flux faces, -1 across a head face), so its column
folds into the mirror's and t_g into the right-hand side; the flux jump of a flux face is taken at the
current iterate.

Time: variable-step BDF2 (the first step backward Euler), with :math:`\omega = \Delta t_n/\Delta t_{n-1}`,

.. math:: \tfrac{1+2\omega}{1+\omega}W^{n+1} - (1+\omega)W^n + \tfrac{\omega^2}{1+\omega}W^{n-1}
          = \Delta t_n \nabla\cdot(k\nabla H)^{n+1}.

Nonlinearity: modified Picard iteration (Celia, Bouloutas & Zarba 1990): with :math:`k_{ij}` and
:math:`C = dW/dh` at iterate m, :math:`(\alpha C^m/\Delta t - A^m)\,\delta = -R(h^m)`, R the residual of
the equation above with the exact W; converged when :math:`\max|\delta| \le` ``tolerance`` (m) and the
residual is at most ``tolerance`` / dt of water per unit volume. The linear system of each iteration is
solved by one of :data:`LINEAR_SOLVERS`: ``"direct"``, scipy's SuperLU; ``"gmres"``, GMRES preconditioned
with an incomplete LU factorisation; ``"amg"``, GMRES preconditioned with one V-cycle of Ruge-Stueben
algebraic multigrid (pyamg; classical AMG for the corrected SPH Laplacian, which is not symmetric, so
multigrid preconditions a Krylov method rather than solving alone). Either Krylov solve falls back to the
direct one when it does not converge. ``"auto"``, the default, takes the direct solve in 1D and below
:data:`AMG_MINIMUM_UNKNOWNS` soil particles, multigrid above: on 2D boxes the multigrid solve is the fastest
of the three from a few thousand unknowns on, and its iteration count depends neither on the step nor on
the size, while the incomplete LU loses its hold as the storage term that makes the matrix diagonally
dominant fades with the step (docs/decisions.md D46; ``python -m verification bench`` times the three).

Step control: on the iteration count. A step that converges in at most 5 iterations lets the next grow
by 1.25 (up to ``max_step``); one that needs more than 10 is followed by a step 0.7 times as long; one
that fails to converge in ``max_iterations`` is redone at half the step. Steps end exactly on the output
times.
"""

from collections import namedtuple

import numpy as np
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg

from sph.core.boundaries import affine_ghost_maps
from sph.core.jit import serial
from sph.core.kernels import gradient_shape, normalisation
from sph.core.operators import apply_matrix, harmonic_mean, separation
from sph.models.hydraulics import (conductivity_of, pore_water_compression, saturation_of, saturation_slope_of,
                                   storage_of)
from sph.solvers.seepage import boundary_exchange, update_ghosts


#: Entries of a sparse matrix in coordinate form: rows and columns (int64) and the values, written up to a count.
CooEntries = namedtuple("CooEntries", ["rows", "columns", "entries"])


@serial
def assemble_head_matrix(total_head, conductivity, ghost_map, interior, positions, volumes, indices, counts,
                         smoothing_length, renormalisation, coo, constant):
    """COO entries of A (interior x interior) into ``coo`` (:class:`CooEntries`) and the constant part b (1/s)
    into ``constant`` so that div(k grad H) = A H + b.

    Returns the number of entries written. ``ghost_map``: the :class:`sph.core.boundaries.AffineGhostMap`;
    ``slot_of[p]`` is the interior slot of a soil particle (-1 for ghosts); for a ghost, ``mirror_of[p]`` is
    its mirror's slot and H_p = ghost_scale[p] H_mirror + t_p with t_p = H_p - ghost_scale[p] H_mirror at the
    current iterate. ``renormalisation`` M^-1 (n, dim, dim); ``smoothing_length`` in m.
    """
    slot_of, mirror_of, ghost_scale = ghost_map.slot_of, ghost_map.mirror_of, ghost_map.ghost_scale
    rows, columns, entries = coo.rows, coo.columns, coo.entries
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    inverse_h = 1.0 / smoothing_length
    written = 0
    for slot in range(interior.shape[0]):
        i = interior[slot]
        constant[slot] = 0.0
        normaliser = 0.0
        mx = my = mz = 0.0
        for s in range(counts[i]):
            j = indices[i, s]
            sx, sy, sz, r2 = separation(positions, i, j, dim)
            factor = scale * gradient_shape(np.sqrt(r2) * inverse_h)
            normaliser -= volumes[j] * r2 * factor
            w = volumes[j] * factor
            mx += w * sx
            my += w * sy
            mz += w * sz
        rows[written] = slot
        columns[written] = slot
        entries[written] = 0.0
        diagonal = written
        written += 1
        if normaliser <= 0.0:
            continue
        weight = dim / (0.5 * normaliser)
        k_i = conductivity[i]
        for s in range(counts[i]):
            j = indices[i, s]
            sx, sy, sz, r2 = separation(positions, i, j, dim)
            factor = scale * gradient_shape(np.sqrt(r2) * inverse_h)
            k_ij = harmonic_mean(k_i, conductivity[j])
            cx, cy, cz = apply_matrix(renormalisation, i, dim, factor * sx, factor * sy, factor * sz)
            a = weight * volumes[j] * k_ij * (-factor - (cx * mx + cy * my + cz * mz))
            entries[diagonal] -= a
            target = slot_of[j]
            if target >= 0:
                rows[written] = slot
                columns[written] = target
                entries[written] = a
                written += 1
            else:
                m = mirror_of[j]
                mirror_head = total_head[interior[m]]
                rows[written] = slot
                columns[written] = m
                entries[written] = a * ghost_scale[j]
                written += 1
                constant[slot] += a * (total_head[j] - ghost_scale[j] * mirror_head)
    return written


@serial
def _soil_state(head, elevation, interior, retention, conductivity_model, parameters, saturated_conductivity, porosity,
                unit_weight, bulk_modulus, total_head, conductivity, storage):
    """Total head, k and C_r of the soil particles (serial: the implicit step calls it per iteration)."""
    for slot in range(interior.shape[0]):
        i = interior[slot]
        total_head[i] = head[i] + elevation[i]
        conductivity[i] = conductivity_of(head[i], retention, conductivity_model, parameters, saturated_conductivity[i])
        storage[i] = storage_of(head[i], retention, parameters, porosity[i], unit_weight, bulk_modulus)


@serial
def _water(head, interior, porosity, retention, parameters, unit_weight, bulk_modulus, water, capacity):
    """W(h) = phi S_r (1 + gamma h / K_f) and dW/dh at the soil particles."""
    for slot in range(interior.shape[0]):
        i = interior[slot]
        h = head[i]
        saturation = saturation_of(h, retention, parameters)
        compression = pore_water_compression(h, unit_weight, bulk_modulus)
        water[slot] = porosity[i] * saturation * compression
        capacity[slot] = porosity[i] * (saturation_slope_of(h, retention, parameters) * compression
                                        + saturation * unit_weight / bulk_modulus)


#: Step control: grow by GROWTH after a step of at most FEW_ITERATIONS, shrink by SHRINKAGE after more than MANY.
GROWTH, SHRINKAGE, FEW_ITERATIONS, MANY_ITERATIONS = 1.25, 0.7, 5, 10


#: Linear solvers of the Picard iteration (module docstring); "auto" chooses between "direct" and "amg".
LINEAR_SOLVERS = ("auto", "direct", "gmres", "amg")
#: "auto" takes the multigrid solve from this many soil particles in 2D and 3D: below it SuperLU with
#: DIRECT_ORDERING is as fast (docs/performance.md P12).
AMG_MINIMUM_UNKNOWNS = 2000
#: Column ordering of SuperLU for the direct solves here and in :mod:`sph.solvers.coupled_implicit`: minimum degree on
#: the structure of A^T + A. The SPH matrices are structurally symmetric (neighbour pairs are), which SuperLU's
#: default (COLAMD, for A^T A) does not use: the factorisation is several times faster with less fill, the
#: results the same to round-off (docs/decisions.md D47).
DIRECT_ORDERING = "MMD_AT_PLUS_A"
#: Settings of the GMRES solve: the incomplete LU's drop tolerance and fill factor (docs/decisions.md D46),
#: the relative residual reached (far below the Picard tolerance: the iteration converges as with the
#: direct solve), the restart length and the iteration budget.
ILU_DROP_TOLERANCE, ILU_FILL_FACTOR = 1.0e-2, 3.0
GMRES_RELATIVE_RESIDUAL, GMRES_RESTART, GMRES_MAX_ITERATIONS = 1.0e-10, 50, 20


def gmres_solve(matrix, right_hand_side):
    """x with ``matrix`` x = ``right_hand_side`` by ILU-preconditioned GMRES; None when it does not converge.

    ``matrix``: scipy CSC matrix; the ILU is built for this matrix only (the Picard matrix changes every
    iteration). GMRES_MAX_ITERATIONS restarts of GMRES_RESTART inner iterations at most.
    """
    try:
        factor = sparse_linalg.spilu(matrix, drop_tol=ILU_DROP_TOLERANCE, fill_factor=ILU_FILL_FACTOR)
    except RuntimeError:  # a zero pivot: no preconditioner from this matrix
        return None
    preconditioner = sparse_linalg.LinearOperator(matrix.shape, factor.solve)
    solution, info = sparse_linalg.gmres(matrix, right_hand_side, M=preconditioner, rtol=GMRES_RELATIVE_RESIDUAL,
                                         atol=0.0, restart=GMRES_RESTART, maxiter=GMRES_MAX_ITERATIONS)
    if info != 0 or not np.all(np.isfinite(solution)):
        return None
    return solution


def amg_solve(matrix, right_hand_side):
    """x with ``matrix`` x = ``right_hand_side`` by GMRES preconditioned with Ruge-Stueben AMG; None when it
    does not converge (same budget and residual as :func:`gmres_solve`).

    ``matrix``: scipy sparse matrix. The multigrid hierarchy is built for this matrix only (its setup costs
    about one GMRES solve). pyamg is imported here, not with the module, so that a run with the direct solve
    does not pay for its import.
    """
    import pyamg

    matrix = sparse.csr_matrix(matrix)
    try:
        hierarchy = pyamg.ruge_stuben_solver(matrix)
    except (ValueError, RuntimeError, ZeroDivisionError, np.linalg.LinAlgError):
        return None
    solution, info = sparse_linalg.gmres(matrix, right_hand_side, M=hierarchy.aspreconditioner(cycle="V"),
                                         rtol=GMRES_RELATIVE_RESIDUAL, atol=0.0, restart=GMRES_RESTART,
                                         maxiter=GMRES_MAX_ITERATIONS)
    if info != 0 or not np.all(np.isfinite(solution)):
        return None
    return solution


#: The Krylov solves of :data:`LINEAR_SOLVERS` by name.
_KRYLOV_SOLVES = {"gmres": gmres_solve, "amg": amg_solve}


def chosen_solver(linear_solver, dimension, unknowns):
    """The solver that ``linear_solver`` names for a set of ``unknowns`` soil particles in ``dimension`` D:
    "auto" resolved (module docstring), any other name returned as it is."""
    if linear_solver != "auto":
        return linear_solver
    return "direct" if dimension == 1 or unknowns < AMG_MINIMUM_UNKNOWNS else "amg"


def next_step(step, length, iterations, max_step):
    """The step (s) after one of ``length`` s that took ``iterations`` Picard iterations; ``step`` the last request."""
    if iterations <= FEW_ITERATIONS:
        return min(GROWTH * max(step, length), max_step)
    if iterations > MANY_ITERATIONS:
        return SHRINKAGE * length
    return step


class ImplicitHead:
    """Implicit, mass-conservative integrator of a :class:`sph.solvers.seepage.SeepageColumn` (module docstring).

    ``tolerance``: Picard convergence on the head (m); ``max_iterations`` per step; ``max_step`` (s);
    ``linear_solver``: one of :data:`LINEAR_SOLVERS`.
    """

    def __init__(self, column, max_step, tolerance=1.0e-8, max_iterations=25, linear_solver="auto"):
        if linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver = {linear_solver!r}: must be one of {', '.join(LINEAR_SOLVERS)}")
        if not max_step > 0.0:
            raise ValueError(f"max_step = {max_step!r}: must be positive (s)")
        if not tolerance > 0.0:
            raise ValueError(f"tolerance = {tolerance!r}: must be positive (m)")
        if int(max_iterations) < 2:
            raise ValueError(f"max_iterations = {max_iterations!r}: must be at least 2")
        self.column = column
        #: the solver of every Picard iteration: ``linear_solver`` with "auto" resolved
        self.linear_solver = chosen_solver(linear_solver, column.positions.shape[1], column.interior.size)
        #: Picard iterations whose Krylov solve did not converge and was redone directly
        self.direct_fallbacks = 0
        self.max_step = float(max_step)
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        lattice = column.lattice
        count = column.positions.shape[0]
        interior = column.interior
        self.ghost_map = affine_ghost_maps(count, interior, lattice.ghosts, lattice.mirror, lattice.codes)
        capacity = int(interior.size + column.neighbours.counts[interior].sum())
        self.rows = np.zeros(capacity, dtype=np.int64)
        self.columns = np.zeros(capacity, dtype=np.int64)
        self.entries = np.zeros(capacity)
        self.constant = np.zeros(interior.size)
        self.water = np.zeros(interior.size)
        self.capacity = np.zeros(interior.size)
        self.iterations = []
        self.rejected = 0

    def _state(self, head):
        column = self.column
        retention, conductivity_model = column.model.codes
        parameters = column.model.parameters
        _soil_state(head, column.elevation, column.interior, retention, conductivity_model, parameters,
                    column.saturated_conductivity, column.porosity, column.unit_weight, column.bulk_modulus,
                    column.total_head, column.conductivity, column.storage)
        lattice = column.lattice
        update_ghosts(column.total_head, column.conductivity, column.elevation, column.saturated_conductivity,
                       lattice.ghosts, lattice.mirror, lattice.codes, lattice.values, lattice.distances, retention,
                       conductivity_model, parameters)

    def operator(self, head):
        """(A, b) with div(k grad H) = A H_soil + b at ``head`` (full array, m); A sparse (1/s)."""
        column = self.column
        self._state(head)
        written = assemble_head_matrix(column.total_head, column.conductivity, self.ghost_map, column.interior,
                                       column.positions, column.volumes, column.neighbours.indices,
                                       column.neighbours.counts, column.smoothing_length, column.renormalisation,
                                       CooEntries(self.rows, self.columns, self.entries), self.constant)
        size = column.interior.size
        matrix = sparse.csr_matrix((self.entries[:written], (self.rows[:written], self.columns[:written])),
                                   shape=(size, size))
        return matrix, self.constant.copy()

    def _stored(self, head):
        column = self.column
        retention, _ = column.model.codes
        _water(head, column.interior, column.porosity, retention, column.model.parameters, column.unit_weight,
               column.bulk_modulus, self.water, self.capacity)
        return self.water.copy(), self.capacity.copy()

    def _linear_solve(self, matrix, right_hand_side):
        """The Picard correction: ``matrix`` (CSC) times it equals ``right_hand_side`` (module docstring)."""
        if self.linear_solver in _KRYLOV_SOLVES:
            change = _KRYLOV_SOLVES[self.linear_solver](matrix, right_hand_side)
            if change is not None:
                return change
            self.direct_fallbacks += 1
        return sparse_linalg.spsolve(matrix, right_hand_side, permc_spec=DIRECT_ORDERING)

    def _solve_step(self, head, history, alpha, step, source=None):
        """Picard iterations for one step from ``head`` (full array); returns (head, iterations) or (None, n).

        ``source``: a water volume rate per unit volume at the soil particles (1/s), e.g. the eroded solids
        turned into pore fluid, added to the right-hand side.
        """
        column = self.column
        interior = column.interior
        elevation = column.elevation[interior]
        trial = head.copy()
        for iteration in range(1, self.max_iterations + 1):
            matrix, constant = self.operator(trial)
            water, capacity = self._stored(trial)
            total = trial[interior] + elevation
            residual = (alpha * water - history) / step - (matrix @ total + constant)
            if source is not None:
                residual -= source
            jacobian = sparse.diags(alpha * capacity / step) - matrix
            change = self._linear_solve(jacobian.tocsc(), -residual)
            if not np.all(np.isfinite(change)):
                return None, iteration
            trial[interior] += change
            if np.max(np.abs(change)) <= self.tolerance and np.max(np.abs(residual)) * step <= self.tolerance:
                return trial, iteration
        return None, self.max_iterations

    def iterate(self, output_times, initial_step, progress=None):
        """Yield ``(time, head of the soil particles, steps taken)`` at each of ``output_times`` (s)."""
        column = self.column
        interior = column.interior
        output_times = np.asarray(output_times, dtype=np.float64)
        if output_times.size and (output_times[0] < 0.0 or np.any(np.diff(output_times) <= 0.0)):
            raise ValueError(f"output_times = {output_times.tolist()}: need non-negative, increasing times (s)")
        if not initial_step > 0.0:
            raise ValueError(f"initial_step = {initial_step!r}: must be positive (s)")
        head = column.head.copy()
        now, step, steps = 0.0, min(float(initial_step), self.max_step), 0
        previous_water, previous_step = None, None
        water, _ = self._stored(head)
        last = float(output_times[-1]) if output_times.size else 0.0
        face_flux = np.zeros(column.face_volume.shape[0])
        face_fines = np.zeros_like(face_flux)
        no_fines = np.zeros(head.shape[0])
        for target in output_times:
            while now < target * (1.0 - 1e-14) - 1e-300:
                length = min(step, target - now)
                if previous_water is None:
                    alpha, history = 1.0, water
                else:
                    ratio = length / previous_step
                    alpha = (1.0 + 2.0 * ratio) / (1.0 + ratio)
                    history = (1.0 + ratio) * water - ratio**2 / (1.0 + ratio) * previous_water
                solved, iterations = self._solve_step(head, history, alpha, length)
                if solved is None:
                    self.rejected += 1
                    step = 0.5 * length
                    if step < 1e-12 * max(last, 1.0):
                        raise FloatingPointError(f"Picard iteration does not converge at t = {now:.6g} s even "
                                                 f"with a step of {length:.3g} s{column.flux_face_diagnostic()}")
                    continue
                head = solved
                previous_water, previous_step = water, length
                water, _ = self._stored(head)
                now += length
                steps += 1
                self.iterations.append(iterations)
                # face exchange at the end of the step (the boundary terms of the implicit operator)
                self._state(head)
                boundary_exchange(column.total_head, column.conductivity, no_fines, column.face_of_particle,
                                   column.boundary_pairs, column.boundary_weights, face_flux, face_fines)
                column.face_volume += length * face_flux
                step = next_step(step, length, iterations, self.max_step)
                if progress is not None:
                    progress(now, last)
            column.head = head
            yield float(target), head[interior].copy(), steps

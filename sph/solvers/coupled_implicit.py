r"""Implicit pressure head for the deforming soil of :mod:`sph.solvers.coupled`: pressure and velocity
coupled in one solve.

The explicit coupled step is bound twice: by Eq. 84 (head diffusion) and by the undrained P-wave speed
:math:`\sqrt{(E_{oed} + S_r^2\gamma_f/C_r)/\rho}`, because the head answers each step's volume change with
the stiffness of the pore water (190 times the skeleton's in Sec. 4.2). Here both are taken implicitly and
only the skeleton's own stiffness, explicit, bounds the step (Eq. 83 at the drained wave speed
:math:`\sqrt{E_{oed}/\rho}`). One step, from :math:`\mathbf{x}^k, \mathbf{v}^{k-1/2}, h^{k-1}`:

1. predictor (:func:`sph.solvers.coupled_step.advance_in` with ``P_IMPLICIT_HEAD``): the stress, porosity and volume
   from :math:`\mathbf{v}^{k-1/2}` as in the explicit step; the explicit part of Eq. 80,
   :math:`F_i = \nabla\cdot(k\nabla H^{k-1})_i + \text{inertial}_i`; the momentum (Eq. 34 or 77) with
   :math:`h^{k-1}` and the kick to :math:`\mathbf{v}^*`;
2. the head change :math:`\delta = h^k - h^{k-1}` from Eq. 80 with the velocity that the new head will
   produce, :math:`\mathbf{v}^{k+1/2} = \mathbf{v}^* - \Delta t\,G\delta`:

   .. math:: \Big(\frac{C_r}{\Delta t} - A - \Delta t\, S_r D G\Big)\,\delta = F - S_r D\mathbf{v}^*,

   A the Laplacian of Eq. 73 (:func:`sph.solvers.implicit_head.assemble_head_matrix`), D the velocity divergence
   of Eq. 71 (the trace of the corrected velocity gradient over the kinematic support) and G the head's share of
   the momentum equation, :math:`-\partial\dot{\mathbf{v}}/\partial h`: the pressure part of the stress
   divergence of Eq. 72 and, for Eq. 77, the drag and buoyancy. D and G fold the ghosts into their
   mirrors (velocity parities, head scales; the traction ghosts carry a fixed total stress);
3. corrector: :math:`h^k = h^{k-1} + \delta`, :math:`\mathbf{v}^{k+1/2} = \mathbf{v}^* - \Delta t\,G\delta`,
   :math:`\mathbf{a}^k = \mathbf{a}^* - G\delta`, drift :math:`\mathbf{x}^{k+1} = \mathbf{x}^k +
   \Delta t\,\mathbf{v}^{k+1/2}`.

The explicit parts (F, the momentum, :math:`D\mathbf{v}^*`) are the explicit scheme's operators at the
current state. The implicit matrix :math:`M_f` is assembled and factorised every ``refresh_interval`` steps
(1000 by default), at each stage switch and at each neighbour rebuild, and reused in between, with its rows
rescaled to the current storage: each step solves :math:`\mathrm{diag}(C_r/C_{r,f})\,M_f\,\delta = F -
S_r D\mathbf{v}^*` (:math:`C_{r,f}` the storage at the factorisation), i.e. :math:`\delta =
M_f^{-1}\,[(C_{r,f}/C_r)\,(F - S_r D\mathbf{v}^*)]`, whose storage term :math:`C_r\delta/\Delta t` is the
current one. The other terms of the matrix carry only the increments and stay lagged (a lagged Jacobian:
the soil moves little between factorisations; its error is of the order of the strain since the
factorisation times the head change); Sec. 4.2 at dx = 0.01 m gives the same errors to three digits with 20,
1000 and 5000 steps between factorisations. The rescaling keeps the storage itself from lagging, which
the saturated columns would not feel (C_r changes only with the porosity there) but a wetting front does:
C_r changes by a factor of 2.6 as it passes (docs/findings.md F20). The coefficients C_r, k and S_r
of F and of the rescaling are those of the step's start (linearly implicit): exact for the saturated
columns, first order in time where the soil is unsaturated. The coupling is then unconditionally stable in
the model problem of a single mode (the pore water's stiffness is treated like backward Euler) and the
scheme is first order in time, as the explicit one.

A single-pass fixed-stress split (head first with the strain of the step before, then the mechanics) is
unstable with an inertial skeleton at any step size: its stabilisation term turns the head into a
second-order recurrence that the delayed coupling amplifies (docs/findings.md F16).
"""

import numpy as np
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg

from sph.core.boundaries import affine_ghost_maps
from sph.core.jit import serial
from sph.core.operators import apply_matrix, harmonic_ratio, pair_direction, separation
from sph.models.mechanics import SOLID
from sph.solvers.coupled_step import (C_DENSITY, C_MASS, P_CLOCK, P_FLUID_DENSITY, P_GRAVITY, implicit_correction,
                                      implicit_right_hand_side, storage_ratio_floor)
from sph.solvers.implicit_head import DIRECT_ORDERING, CooEntries, assemble_head_matrix

#: The factorised matrix serves while every soil particle's storage C_r is at least this fraction of its C_r,f
#: at the factorisation; below, the matrix is factorised again. The rescaled rows weaken the implicit terms by
#: C_r / C_r,f (module docstring): in the limit of an incompressible pore fluid the head then corrects the
#: velocity divergence by C_r,f / C_r times too much, so that it changes sign and grows below a ratio of 1/2
#: (an amplification 1 - C_r,f / C_r). At 2/3 the divergence left is at most half of it, the other sign.
#: The storage falls by orders of magnitude where the head turns positive: the Gardner curve's jumps from
#: about phi g_a to phi gamma_f / K_f at h = 0, so a head oscillating about zero after loading needs the
#: floor (docs/findings.md F24). Rises of the storage (a wetting front) weaken nothing and keep the
#: matrix.
STORAGE_RATIO_FLOOR = 2.0 / 3.0

#: Up to this many soil particles the implicit matrix is inverted densely and the steps between
#: factorisations run in compiled code (the dense inverse is cheap at this size).
DENSE_LIMIT = 400


def ghost_maps(column, codes):
    """The :class:`sph.core.boundaries.AffineGhostMap` of the soil slots and the affine ghost heads H_g = s H_m + t."""
    return affine_ghost_maps(column.positions.shape[0], column.interior, column.lattice.ghosts,
                             column.lattice.mirror, codes)


@serial
def _assemble_coupling(momentum, state, pairs, scratch, ghost_map, velocity_scale, traction_of, parameters,
                       d_coo, g_coo):
    """COO entries of D (n_soil x n_soil dim, 1/m) into ``d_coo`` and G (n_soil dim x n_soil, m/s^2 per m of
    head) into ``g_coo`` (:class:`sph.solvers.implicit_head.CooEntries`).

    Returns (entries of D, entries of G). ``state``, ``pairs``, ``scratch``: the step's groups
    (:class:`sph.solvers.coupled_step.StepFields`, ``StepPairs``, ``StepScratch``: the pair factors, the
    kinematic M^-1 and the carried state of the last step); ``ghost_map`` the
    :class:`sph.core.boundaries.AffineGhostMap`. ``velocity_scale[p, a]`` is the parity of a ghost's velocity
    component (1 for soil particles); ``traction_of[p]`` the traction axis of a ghost (-1 otherwise).
    """
    interior, positions, volumes = state.interior, state.positions, state.volumes
    kinematic_volumes, porosity, saturation, conductivity = (state.kinematic_volumes, state.porosity,
                                                             state.saturation, state.conductivity)
    indices, counts, factors = pairs.indices, pairs.counts, pairs.factors
    carried, kinematic = scratch.carried, scratch.kinematic_renormalisation
    correction = scratch.divergence_renormalisation
    slot_of, mirror_of, ghost_scale = ghost_map.slot_of, ghost_map.mirror_of, ghost_map.ghost_scale
    d_rows, d_columns, d_entries = d_coo.rows, d_coo.columns, d_coo.entries
    g_rows, g_columns, g_entries = g_coo.rows, g_coo.columns, g_coo.entries
    dim = positions.shape[1]
    unit_weight = parameters[P_FLUID_DENSITY] * parameters[P_GRAVITY]
    gravity = parameters[P_GRAVITY]
    solid = momentum == SOLID
    written_d = 0
    written_g = 0
    for slot in range(interior.shape[0]):
        i = interior[slot]
        density_i = carried[i, C_DENSITY]
        share_i = (1.0 - porosity[i]) * saturation[i] if solid else saturation[i]
        fluid_i = porosity[i] * saturation[i]
        drag = fluid_i * parameters[P_FLUID_DENSITY] * gravity / density_i
        self_x = self_y = self_z = 0.0  # G[(i, a), i]
        nx = ny = nz = 0.0
        for s in range(counts[i]):
            j = indices[i, s]
            rx, ry, rz, r2 = separation(positions, i, j, dim)
            # G takes the momentum pass's kernel gradient (M_i^-1 + M_j^-1) / 2 grad W; D the kinematic M_i^-1
            sx, sy, sz = pair_direction(correction, i, j, dim, rx, ry, rz)
            factor = factors[i, s]
            target = slot_of[j]
            scale = 1.0
            if target < 0:
                target = mirror_of[j]
                scale = ghost_scale[j]
            # D: sum_j V^k_j (v_j - v_i) . (M_k^-1 grad W)
            lx, ly, lz = apply_matrix(kinematic, i, dim, rx, ry, rz)
            w = kinematic_volumes[j] * factor
            if w != 0.0:
                for a in range(dim):
                    coefficient = w * (lx if a == 0 else (ly if a == 1 else lz))
                    d_rows[written_d] = slot
                    d_columns[written_d] = target * dim + a
                    d_entries[written_d] = coefficient * velocity_scale[j, a]
                    d_rows[written_d + 1] = slot
                    d_columns[written_d + 1] = slot * dim + a
                    d_entries[written_d + 1] = -coefficient
                    written_d += 2
            # G, stress part: -d/dh of m_j F (T_i/rho_i^2 + T_j/rho_j^2) s, T = sigma' - share p I
            density_j = carried[j, C_DENSITY]
            share_j = (1.0 - porosity[j]) * saturation[j] if solid else saturation[j]
            mass_factor = carried[j, C_MASS] * factor * unit_weight
            own = mass_factor * share_i / (density_i * density_i)
            self_x += own * sx
            self_y += own * sy
            self_z += own * sz
            for a in range(dim):
                carried_share = share_j
                if traction_of[j] == a:
                    # the traction ghost's normal total stress is the load: only S_r p - share p is left
                    carried_share = share_j - saturation[j]
                component = sx if a == 0 else (sy if a == 1 else sz)
                g_rows[written_g] = slot * dim + a
                g_columns[written_g] = target
                g_entries[written_g] = mass_factor * carried_share / (density_j * density_j) * component * scale
                written_g += 1
            if solid:
                # drag: + drag_i sum_j V_j (k_ij / k_i) (h_j - h_i) F s, with the corrected direction s of the
                # momentum pass (sph.solvers.coupled_step._momentum_at)
                ratio = harmonic_ratio(conductivity[i], conductivity[j])
                w = drag * volumes[j] * ratio * factor
                for a in range(dim):
                    component = sx if a == 0 else (sy if a == 1 else sz)
                    g_rows[written_g] = slot * dim + a
                    g_columns[written_g] = target
                    g_entries[written_g] = w * component * scale
                    written_g += 1
                self_x -= w * sx
                self_y -= w * sy
                self_z -= w * sz
                fluid_term = (porosity[j] * saturation[j] - fluid_i) * volumes[j] * factor
                nx += fluid_term * sx
                ny += fluid_term * sy
                nz += fluid_term * sz
        if solid:
            # buoyancy -p grad n_f / rho_s-bar: + gamma (sum_j V_j (n_f,j - n_f,i) grad W) / rho_s-bar
            self_x += unit_weight * nx / density_i
            self_y += unit_weight * ny / density_i
            self_z += unit_weight * nz / density_i
        for a in range(dim):
            g_rows[written_g] = slot * dim + a
            g_columns[written_g] = slot
            g_entries[written_g] = self_x if a == 0 else (self_y if a == 1 else self_z)
            written_g += 1
    return written_d, written_g


class CoupledImplicitHead:
    """The implicit head of the module docstring for a :class:`sph.solvers.coupled.CoupledColumn` (SI units).

    refresh_interval: steps between factorisations of the implicit matrix.
    """

    def __init__(self, column, refresh_interval=1000):
        if int(refresh_interval) < 1:
            raise ValueError(f"refresh_interval = {refresh_interval!r}: must be a positive number of steps")
        self.column = column
        self.refresh_interval = int(refresh_interval)
        self.factorisations = 0
        self._solve = None
        self._inverse = None
        self._coupling = None
        self._factorised_storage = None
        self._age = 0
        self._key = None
        dim = column.positions.shape[1]
        count = column.positions.shape[0]
        self._velocity_scale = np.ones((count, dim))
        self._velocity_scale[column.lattice.ghosts] = column.velocity_sign
        self._traction_of = np.full(count, -1, dtype=np.int64)
        self._traction_of[column.lattice.ghosts] = column.traction_axis

    def invalidate(self):
        """Factorise again before the next step (the neighbour list or the conditions changed)."""
        self._solve = None

    def operators(self, codes):
        """(A, D, G) at the current state as scipy CSR matrices (module docstring), ghosts folded."""
        column = self.column
        interior = column.interior
        soil = interior.size
        dim = column.positions.shape[1]
        ghost_map = ghost_maps(column, codes)
        width = column.neighbours.indices.shape[1]
        rows = np.empty(soil * (width + 1), dtype=np.int64)
        columns = np.empty_like(rows)
        entries = np.empty(soil * (width + 1))
        constant = np.empty(soil)
        written = assemble_head_matrix(column.total_head, column.conductivity, ghost_map, interior, column.positions,
                                       column.volumes, column.neighbours.indices, column.neighbours.counts,
                                       column.smoothing_length, column.full_renormalisation,
                                       CooEntries(rows, columns, entries), constant)
        laplacian = sparse.csr_matrix((entries[:written], (rows[:written], columns[:written])), shape=(soil, soil))
        size = soil * dim * (2 * width + 2)
        d_rows, d_columns = np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64)
        g_rows, g_columns = np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64)
        d_entries, g_entries = np.empty(size), np.empty(size)
        state, pairs, scratch, _ = column.step_arrays()
        written_d, written_g = _assemble_coupling(
            column.momentum, state, pairs, scratch, ghost_map, self._velocity_scale, self._traction_of,
            column.parameters, CooEntries(d_rows, d_columns, d_entries), CooEntries(g_rows, g_columns, g_entries))
        divergence = sparse.csr_matrix((d_entries[:written_d], (d_rows[:written_d], d_columns[:written_d])),
                                       shape=(soil, soil * dim))
        coupling = sparse.csr_matrix((g_entries[:written_g], (g_rows[:written_g], g_columns[:written_g])),
                                     shape=(soil * dim, soil))
        return laplacian, divergence, coupling

    def _factorise(self, time_step, codes):
        column = self.column
        interior = column.interior
        soil = interior.size
        laplacian, divergence, coupling = self.operators(codes)
        saturation = column.saturation[interior]
        matrix = (sparse.diags(column.storage[interior] / time_step) - laplacian
                  - time_step * sparse.diags(saturation) @ (divergence @ coupling))
        if soil <= DENSE_LIMIT:
            self._inverse = np.linalg.inv(matrix.toarray())
            self._solve = self._inverse.__matmul__
        else:
            self._inverse = None
            self._solve = sparse_linalg.splu(sparse.csc_matrix(matrix), permc_spec=DIRECT_ORDERING).solve
        self._coupling = sparse.csr_matrix(coupling)
        self._coupling.sort_indices()
        self._factorised_storage = column.storage[interior].copy()
        self._age = 0
        self.factorisations += 1

    def run(self, start, count, time_step, codes, values, acceleration_sign):
        """Steps start .. start + count - 1 (predictor, solve, corrector), factorising when due.

        Up to DENSE_LIMIT soil particles the steps between factorisations run in compiled code with the
        dense inverse (:func:`sph.solvers.coupled_step.advance_implicit_in`); above, each step solves with SuperLU.
        """
        column = self.column
        step, end = start, start + count
        key = (codes.tobytes(), float(time_step))
        while step < end:
            # the first step after a factorisation is taken here: its predictor provides the pair factors,
            # renormalisations and carried densities that the matrix is assembled from
            column._advance(step, 1, time_step, codes, values, acceleration_sign)
            if (self._solve is None or self._age >= self.refresh_interval or key != self._key
                    or self._storage_fell()):
                self._factorise(time_step, codes)
                self._key = key
            self._finish(step, time_step, codes, values, acceleration_sign,
                         column._load(column.parameters[P_CLOCK] + (step + 1) * time_step))
            step += 1
            self._age += 1
            todo = min(self.refresh_interval - self._age, end - step)
            if todo <= 0:
                continue
            if self._inverse is not None:
                coupling = self._coupling
                reached = column._advance(step, todo, time_step, codes, values, acceleration_sign,
                                          dense=(self._inverse, coupling.indptr, coupling.indices, coupling.data,
                                                 self._factorised_storage, STORAGE_RATIO_FLOOR))
                self._age += reached - step
                if reached < step + todo:
                    self.invalidate()
                step = reached
            else:
                for _ in range(todo):
                    if self._storage_fell():
                        self.invalidate()
                        break
                    column._advance(step, 1, time_step, codes, values, acceleration_sign)
                    self._finish(step, time_step, codes, values, acceleration_sign,
                                 column._load(column.parameters[P_CLOCK] + (step + 1) * time_step))
                    step += 1
                    self._age += 1

    def _storage_fell(self):
        """Whether some soil particle's storage fell below STORAGE_RATIO_FLOOR times the factorised one."""
        column = self.column
        return storage_ratio_floor(column.interior, column.storage, self._factorised_storage) < STORAGE_RATIO_FLOOR

    def _finish(self, step, time_step, codes, values, acceleration_sign, load):
        """After the predictor of ``step``: solve for the head change, correct, drift; then check the state of step
        + 1 against its bounds (:meth:`sph.solvers.coupled.CoupledColumn.check_bounds`)."""
        column = self.column
        interior = column.interior
        divergence = column.velocity_divergence(codes, values, acceleration_sign, load)
        # rows rescaled to the storage of the step's start (module docstring)
        right_hand_side = np.empty_like(divergence)
        implicit_right_hand_side(interior, column.head_rate, column.saturation, divergence,
                                 self._factorised_storage, column.storage, right_hand_side)
        change = self._solve(right_hand_side)
        if not np.all(np.isfinite(change)):
            column.check_bounds(step + 1, time_step)  # names the field of the predictor's state that is outside
            raise FloatingPointError(f"the implicit head change is not finite at step {step}")
        coupling = self._coupling
        state, _, _, material = column.step_arrays()
        implicit_correction(change, time_step, state, coupling.indptr, coupling.indices, coupling.data, material,
                            column.unit_weight, column.bulk_modulus)
        column.check_bounds(step + 1, time_step)

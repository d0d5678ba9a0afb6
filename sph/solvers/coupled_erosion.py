r"""Internal erosion, deposition and fines transport in the deforming soil of :mod:`sph.solvers.coupled`.

The rigid-soil equations of :mod:`sph.solvers.seepage_erosion`, written along the motion of the skeleton (paper
Secs. 2.3, 2.7; Eqs. 19, 20, 75, 76, 79, 80, 94). Per soil particle i, with the net exchange
:math:`\hat n^{ex} = \hat n_e - \hat n_d` of the laws of :mod:`sph.models.erosion`:

Porosity (Eq. 75 with its erosion term) and volume
    .. math:: \frac{d\phi_i}{dt} = (1 - \phi_i)\nabla\cdot\mathbf{v}_s + \hat n^{ex}_i, \qquad
              \frac{dV_i}{dt} = V_i\nabla\cdot\mathbf{v}_s;

    so the solid volume :math:`V(1-\phi)` of a particle changes only by :math:`-V\hat n^{ex}` and the volume
    of its coarse grains :math:`V_c = V(1-\phi)(1-f_c)`, which neither erode nor deform, stays constant. The
    fines content is read from it, :math:`f_{c,i} = 1 - V_{c,i}/(V_i(1-\phi_i))`: the exact solution of Eq. 20
    for the integrated porosity and volume (on rigid soil it is the invariant of :mod:`sph.solvers.seepage_erosion`).

Pressure head (Eq. 80 with the erosion source)
    .. math:: C_{r,i}\dot h_i = \nabla\cdot(k\nabla H)_i + \text{(inertial term)} - S_{r,i}\nabla\cdot\mathbf{v}_s
              + (\beta_i - S_{r,i})\,\hat n^{ex}_i,

    :math:`\beta` as in :mod:`sph.solvers.seepage_erosion` (``mixture_balance``: 1 by default, the paper's
    :math:`\rho_s/\rho_f` on request).

Concentration (Eq. 76, the relative velocity :math:`\mathbf{v}_f - \mathbf{v}_s = \mathbf{q}/(S_r\phi)`)
    .. math:: \frac{dC_i}{dt} = \frac{\hat n^{ex}_i (1 - \beta_i C_i)}{S_{r,i}\phi_i}
              - \frac{\mathbf{q}_i}{S_{r,i}\phi_i}\cdot\nabla C_i,

    along the skeleton's motion: written for the fines and the pore fluid, the terms in
    :math:`\nabla\cdot\mathbf{v}_s` of both balances cancel. The gradient by one of the schemes of
    :mod:`sph.solvers.transport`; the Shepard regularisation of Eq. 91 every ``regularisation_interval`` steps.

Darcy flux (Eq. 79) :math:`\mathbf{q} = -k(\nabla H + \mathbf{a}_s/g)` by the corrected gradient with the harmonic
mean of k (the acceleration term with ``inertial_seepage``), :math:`|\nabla H|` for the erosion gate; deposited
mass :math:`\dot m_{de} = \rho_s \hat n_d` (kg/m^3); k_sat from :math:`(\phi, C, m_{de})` by Eq. 94, Eq. 49 or
held constant, with the porosity of the whole state (deformation and erosion).

Time levels: the rates are those of the step's start (the head, the flux and the previous step's
acceleration), applied with the step's other rates in the leap-frog of :mod:`sph.solvers.coupled_step` (first order
in time for these fields, as the head). Not modelled here: the fluidised fines in the mixture density of the
momentum equation (the pore fluid counts as water), and the effect of the fines content on the skeleton's
stiffness (E and nu stay constant; with a Drucker-Prager skeleton the fines content lowers its strength,
Eqs. 57-58).
"""

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from sph.core.boundaries import inflow_ghosts, refresh_ghost_concentration
from sph.core.jit import inlined, parallel, prange, serial
from sph.core.neighbours import neighbour_at
from sph.core.operators import apply_matrix, shepard_all
from sph.models.erosion import (DEPOSITION_LAWS, EROSION_LAWS, R_CRITICAL_GRADIENT, R_DEPOSITION_COEFFICIENT,
                                R_EROSION_COEFFICIENT, R_SATURATION_THRESHOLD, R_SOLID_DENSITY, R_WATER_DENSITY,
                                RATE_PARAMETER_COUNT, ULTIMATE_FINES, ErosionLaw, exchange_rates, exchange_sources)
from sph.models.hydraulics import PERMEABILITY_MODELS, PERMEABILITY_PARAMETER_COUNT, saturated_conductivity_of
from sph.models.phases import fines_content, mixture_factor, pore_velocity_factor
from sph.solvers.erosion_settings import FRACTION_TOLERANCE, MIXTURE_BALANCES, PAPER_BALANCE, ErosionSettings
from sph.solvers.transport import SCHEMES, transport_rates

#: Rows of the packed per-particle erosion fields, (FIELD_COUNT, n).
(F_CONCENTRATION, F_DEPOSIT, F_COARSE, F_EROSION, F_DEPOSITION, F_CONCENTRATION_RATE,
 F_GRADIENT) = range(7)
FIELD_COUNT = 7
#: Rows of the packed vectors, (VECTOR_COUNT, n, dim): the Darcy flux q and the relative velocity q / (S_r phi).
V_FLUX, V_RELATIVE = range(2)
VECTOR_COUNT = 2
#: Entries of the integer codes.
(E_ACTIVE, E_EROSION_LAW, E_ULTIMATE, E_DEPOSITION_LAW, E_PERMEABILITY, E_MIXTURE, E_SCHEME,
 E_REGULARISATION) = range(8)
CODE_COUNT = 8
#: The code of the central transport scheme (Eq. 90), a compiled constant.
CENTRAL_SCHEME = SCHEMES["central"]


@inlined
def fines_content_at(fields, i, volumes, porosity):
    """f_c (-) of particle i from its coarse-grain volume, which neither deformation nor erosion changes:
    f_c = 1 - V_c / (V (1 - phi)) (Eq. 2)."""
    return fines_content(fields[F_COARSE, i], volumes[i], porosity[i])


#: The erosion arrays as the compiled step takes them (:meth:`ErosionState.arguments`): codes (the E_ rows),
#: rate_parameters (R_), ultimate_parameters, permeability_parameters, fields (F_ rows, n), vectors (V_ rows,
#: n, dim), ghost_concentration and ghost_prescribed (one per ghost).
ErosionArrays = namedtuple("ErosionArrays", [
    "codes", "rate_parameters", "ultimate_parameters", "permeability_parameters", "fields", "vectors",
    "ghost_concentration", "ghost_prescribed"])


@dataclass
class ErosionState:
    """The packed arrays of the erosion fields of a :class:`sph.solvers.coupled.CoupledColumn` (see the E_, R_, F_, V_
    constants); with ``codes[E_ACTIVE] == 0`` the arrays are empty and the step skips erosion."""

    codes: np.ndarray
    rate_parameters: np.ndarray
    ultimate_parameters: np.ndarray
    permeability_parameters: np.ndarray
    fields: np.ndarray
    vectors: np.ndarray
    ghost_concentration: np.ndarray
    ghost_prescribed: np.ndarray

    @property
    def active(self):
        return bool(self.codes[E_ACTIVE])

    def arguments(self):
        """The arrays as :class:`ErosionArrays`, for :func:`sph.solvers.coupled_step.advance_in`."""
        return ErosionArrays(self.codes, self.rate_parameters, self.ultimate_parameters, self.permeability_parameters,
                             self.fields, self.vectors, self.ghost_concentration, self.ghost_prescribed)


def no_erosion(dim):
    """The arrays of a column without erosion (nothing is allocated per particle)."""
    return ErosionState(np.zeros(CODE_COUNT, dtype=np.int64), np.zeros(RATE_PARAMETER_COUNT), np.zeros(1),
                        np.zeros(PERMEABILITY_PARAMETER_COUNT), np.zeros((FIELD_COUNT, 0)),
                        np.zeros((VECTOR_COUNT, 0, dim)), np.zeros(0), np.zeros(0, dtype=np.bool_))


def erosion_state(settings, lattice, interior, volumes, porosity, saturated_conductivity, initial_fines,
                  initial_concentration, solid_density):
    """The packed arrays for ``settings`` (an :class:`sph.solvers.erosion_settings.ErosionSettings`), validated.

    ``initial_fines`` f_c0 and ``initial_concentration`` C_0 (-): scalars or one value per soil particle;
    ``solid_density`` rho_s (kg/m^3) of the skeleton, which must equal ``settings.solid_density``.
    """
    if not isinstance(settings, ErosionSettings):
        raise TypeError(f"erosion = {settings!r}: give an sph.solvers.erosion_settings.ErosionSettings")
    if settings.flow != "transient":
        raise ValueError(f"erosion.flow = {settings.flow!r}: the coupled solver integrates the head ('transient')")
    if settings.solid_density != solid_density:
        raise ValueError(f"erosion.solid_density = {settings.solid_density!r} kg/m^3: the skeleton's grains have "
                         f"{solid_density!r}; give one value")
    count = lattice.positions.shape[0]
    dim = lattice.positions.shape[1]
    soil = interior.size
    fines = np.broadcast_to(np.asarray(initial_fines, dtype=np.float64), (soil,))
    concentration = np.broadcast_to(np.asarray(initial_concentration, dtype=np.float64), (soil,))
    for name, values in (("initial_fines", fines), ("initial_concentration", concentration)):
        bad = np.flatnonzero(~((values >= 0.0) & (values <= 1.0)))
        if bad.size:
            raise ValueError(f"{name} = {float(values[bad[0]])!r} at soil particle {bad[0]}: outside [0, 1]")
    phi = porosity[interior]
    if settings.permeability != "constant" and np.ptp(phi) > 0.0:
        raise ValueError("erosion.permeability: Eq. 49/94 need one initial porosity for the whole box")
    k_sat = saturated_conductivity[interior]
    if np.ptp(k_sat) > 0.0:
        raise ValueError("erosion: the initial k_sat must be uniform (Eq. 49/94 scale it from one value)")
    fields = np.zeros((FIELD_COUNT, count))
    fields[F_CONCENTRATION, interior] = concentration
    fields[F_COARSE, interior] = volumes[interior] * (1.0 - phi) * (1.0 - fines)
    ghost_prescribed, ghost_concentration = inflow_ghosts(lattice, interior, settings.inflow_concentration,
                                                          "erosion.inflow_concentration")
    codes = np.zeros(CODE_COUNT, dtype=np.int64)
    codes[E_ACTIVE] = 1
    codes[E_EROSION_LAW] = EROSION_LAWS[settings.erosion_law]
    codes[E_ULTIMATE] = ULTIMATE_FINES[settings.ultimate_fines]
    codes[E_DEPOSITION_LAW] = DEPOSITION_LAWS[settings.deposition_law]
    codes[E_PERMEABILITY] = PERMEABILITY_MODELS[settings.permeability]
    codes[E_MIXTURE] = MIXTURE_BALANCES[settings.mixture_balance]
    codes[E_SCHEME] = SCHEMES[settings.scheme]
    codes[E_REGULARISATION] = int(settings.regularisation_interval)
    rates = settings.rate_parameters()
    permeability = settings.permeability_parameters(float(phi.mean()), float(k_sat[0]))
    return ErosionState(codes, rates, np.asarray(settings.ultimate_parameters, dtype=np.float64), permeability,
                        fields, np.zeros((VECTOR_COUNT, count, dim)), ghost_concentration, ghost_prescribed)


@inlined
def _erosion_rates_at(dim, slot, i, time, positions, volumes, porosity, total_head, conductivity, saturation,
                      indices, counts, factors, renormalisation, seepage_flux, codes, rates, ultimate_parameters,
                      fields, vectors, inertial_factor, acceleration, gravity):
    """For soil particle i (``slot`` in ``interior``), in one loop over its neighbours with the pair factors F_ij
    of this step's first pass: the Darcy flux of Eq. 79 into vectors[V_FLUX, i], |grad H| into
    fields[F_GRADIENT, i], n_e and n_d (1/s), the relative velocity q / (S_r phi) and the central transport
    rate -v_r . grad C (Eq. 90) into fields[F_CONCENTRATION_RATE, i]. Each raw sum is renormalised once after
    the loop (Eq. 71, full support).

    The flux's -k grad H part is the first pass's (``seepage_flux[slot]``, the same sum with the same k_ij):
    summed here a second time it would take one more load, a division and three sums per pair.
    """
    head_i = total_head[i]
    k_i = conductivity[i]
    c_i = fields[F_CONCENTRATION, i]
    xi = positions[i, 0]
    yi = positions[i, 1] if dim > 1 else 0.0
    zi = positions[i, 2] if dim > 2 else 0.0
    gx = gy = gz = 0.0  # sum V_j (H_j - H_i) grad W
    cx = cy = cz = 0.0  # sum V_j (C_j - C_i) grad W
    for pair in range(counts[i]):
        j = neighbour_at(indices, i, pair)
        sx = xi - positions[j, 0]
        sy = yi - positions[j, 1] if dim > 1 else 0.0
        sz = zi - positions[j, 2] if dim > 2 else 0.0
        w = volumes[j] * factors[i, pair]
        dh = w * (total_head[j] - head_i)
        dc = w * (fields[F_CONCENTRATION, j] - c_i)
        # the components beyond the constant ``dim`` left out: their products with a zero are not folded away
        # (fast-math without nnan) and their sums took vector registers
        gx += dh * sx
        cx += dc * sx
        if dim > 1:
            gy += dh * sy
            cy += dc * sy
        if dim > 2:
            gz += dh * sz
            cz += dc * sz
    gx, gy, gz = apply_matrix(renormalisation, i, dim, gx, gy, gz)
    cx, cy, cz = apply_matrix(renormalisation, i, dim, cx, cy, cz)
    # q = -k (grad H + a_s / g), the acceleration the previous step's (as in the momentum pass)
    inertial = inertial_factor * k_i / gravity
    qx = seepage_flux[slot, 0] - inertial * acceleration[i, 0]
    qy = seepage_flux[slot, 1] - inertial * acceleration[i, 1] if dim > 1 else 0.0
    qz = seepage_flux[slot, 2] - inertial * acceleration[i, 2] if dim > 2 else 0.0
    vectors[V_FLUX, i, 0] = qx
    if dim > 1:
        vectors[V_FLUX, i, 1] = qy
    if dim > 2:
        vectors[V_FLUX, i, 2] = qz
    gradient = np.sqrt(gx * gx + gy * gy + gz * gz)
    fields[F_GRADIENT, i] = gradient
    speed = np.sqrt(qx * qx + qy * qy + qz * qz)
    phi = porosity[i]
    sr = saturation[i]
    fines = fines_content_at(fields, i, volumes, porosity)
    law = ErosionLaw(codes[E_EROSION_LAW], rates[R_EROSION_COEFFICIENT], codes[E_ULTIMATE], ultimate_parameters,
                     rates[R_CRITICAL_GRADIENT], rates[R_SATURATION_THRESHOLD])
    eroded, deposited = exchange_rates(time, phi, fines, c_i, speed, gradient, sr, law, codes[E_DEPOSITION_LAW],
                                       rates[R_DEPOSITION_COEFFICIENT])
    fields[F_EROSION, i] = eroded
    fields[F_DEPOSITION, i] = deposited
    inverse = pore_velocity_factor(sr, phi)
    vectors[V_RELATIVE, i, 0] = qx * inverse
    if dim > 1:
        vectors[V_RELATIVE, i, 1] = qy * inverse
    if dim > 2:
        vectors[V_RELATIVE, i, 2] = qz * inverse
    fields[F_CONCENTRATION_RATE, i] = -inverse * (qx * cx + qy * cy + qz * cz)


def _erosion_step_in(dim):
    """:func:`erosion_step` compiled for ``dim`` dimensions (a constant, as in :mod:`sph.solvers.coupled_step`)."""

    @parallel
    def erosion_step(time, time_step, implicit, inertial_factor, gravity, smoothing_length, state, pairs, scratch,
                     rules, erosion):
        interior, positions, volumes, porosity = state.interior, state.positions, state.volumes, state.porosity
        saturation, storage, saturated_conductivity = state.saturation, state.storage, state.saturated_conductivity
        indices, counts, renormalisation = pairs.indices, pairs.counts, scratch.full_renormalisation
        head_rate, is_ghost = scratch.head_rate, state.is_ghost
        codes, rates, permeability_parameters = erosion.codes, erosion.rate_parameters, erosion.permeability_parameters
        fields, vectors = erosion.fields, erosion.vectors
        soil_count = interior.shape[0]
        concentration = fields[F_CONCENTRATION]
        refresh_ghost_concentration(concentration, rules.ghosts, rules.mirror, erosion.ghost_concentration,
                                    erosion.ghost_prescribed)
        # the arrays, not the groups, inside the parallel loop (see sph.solvers.coupled_step._rate_arrays)
        total_head, conductivity, acceleration = state.total_head, state.conductivity, state.acceleration
        factors, seepage_flux, ultimate_parameters = pairs.factors, scratch.seepage_flux, erosion.ultimate_parameters
        for slot in prange(soil_count):
            _erosion_rates_at(dim, slot, interior[slot], time, positions, volumes, porosity, total_head,
                              conductivity, saturation, indices, counts, factors, renormalisation, seepage_flux,
                              codes, rates, ultimate_parameters, fields, vectors, inertial_factor, acceleration,
                              gravity)
        if codes[E_SCHEME] != CENTRAL_SCHEME:
            transport_rates(codes[E_SCHEME], concentration, vectors[V_RELATIVE], is_ghost, positions, volumes,
                             indices, counts, smoothing_length, renormalisation, fields[F_CONCENTRATION_RATE])
        solid_density = rates[R_SOLID_DENSITY]
        water_density = rates[R_WATER_DENSITY]
        paper_balance = codes[E_MIXTURE] == PAPER_BALANCE
        permeability_model = codes[E_PERMEABILITY]
        for slot in prange(soil_count):
            i = interior[slot]
            net = fields[F_EROSION, i] - fields[F_DEPOSITION, i]
            c = concentration[i]
            beta = mixture_factor(paper_balance, c, water_density, solid_density)
            source, concentration_source = exchange_sources(net, c, beta, saturation[i], porosity[i])
            head_rate[slot] += source if implicit else source / storage[i]
            rate = fields[F_CONCENTRATION_RATE, i] + concentration_source
            concentration[i] = c + time_step * rate
            fields[F_DEPOSIT, i] += time_step * solid_density * fields[F_DEPOSITION, i]
            porosity[i] += time_step * net
            saturated_conductivity[i] = saturated_conductivity_of(permeability_model, permeability_parameters,
                                                                  porosity[i], concentration[i],
                                                                  fields[F_DEPOSIT, i])

    return erosion_step


#: :func:`_erosion_step_in` for 1, 2 and 3 dimensions, indexed by the dimension (entry 0 unused).
EROSION_STEP = (None, _erosion_step_in(1), _erosion_step_in(2), _erosion_step_in(3))


def erosion_step(dim):
    """The erosion part of one coupled step for ``dim`` dimensions: ``erosion_step(dim)(time, time_step, implicit,
    inertial_factor, gravity, smoothing_length, state, pairs, scratch, rules, erosion)``, the groups those of
    :mod:`sph.solvers.coupled_step` (``StepFields``, ``StepPairs``, ``StepScratch``, ``GhostRules``) and
    :class:`ErosionArrays`; ``time``, ``time_step`` in s, ``gravity`` m/s^2, ``smoothing_length`` m.

    Called by :mod:`sph.solvers.coupled_step` after its first pass, at ``time`` (s), the step's start, before the state
    update. From the state of the step's start (ghosts refreshed; ``factors`` the pair factors F_ij and
    ``renormalisation`` the full-support M^-1 of this step's first pass, ``seepage_flux`` its -k grad H per
    soil particle, (n_soil, dim) m/s): the Darcy flux of Eq. 79, |grad H|,
    the exchange rates n_e and n_d (1/s), the relative velocity and the transport rate of C (the central
    Eq. 90 in the same neighbour loop; the other schemes by :mod:`sph.solvers.transport`); then per soil particle the
    erosion source of Eq. 80 into ``head_rate[slot]`` (divided by C_r unless ``implicit``, as the caller's
    rate is), and the porosity, concentration, deposited mass and k_sat advanced by ``time_step``. The
    deformation's part of the porosity follows in the caller's state update.
    """
    return EROSION_STEP[dim]


@serial
def regularise_concentration(positions, volumes, indices, counts, smoothing_length, interior, ghosts, mirror,
                             fields, ghost_concentration, ghost_prescribed):
    """Eq. 91 on the soil particles' concentration: the Shepard average over each support, ghosts set first."""
    concentration = fields[F_CONCENTRATION]
    refresh_ghost_concentration(concentration, ghosts, mirror, ghost_concentration, ghost_prescribed)
    smoothed = np.empty((concentration.shape[0], 1))
    shepard_all(concentration.reshape((-1, 1)), positions, volumes, indices, counts, smoothing_length, smoothed)
    for slot in range(interior.shape[0]):
        concentration[interior[slot]] = smoothed[interior[slot], 0]


@serial
def first_fraction_problem(interior, volumes, porosity, fields):
    """(code, slot) of the first soil particle whose fines content (code 0) or concentration (code 1) lies
    outside [0, 1] beyond :data:`FRACTION_TOLERANCE`; (-1, -1) if none. The porosity is checked by the caller."""
    low = -FRACTION_TOLERANCE
    high = 1.0 + FRACTION_TOLERANCE
    for slot in range(interior.shape[0]):
        i = interior[slot]
        fines = fines_content_at(fields, i, volumes, porosity)
        if not low <= fines <= high:
            return 0, slot
        if not low <= fields[F_CONCENTRATION, i] <= high:
            return 1, slot
    return -1, -1

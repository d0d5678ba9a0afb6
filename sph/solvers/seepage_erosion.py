r"""Transient seepage with internal erosion, deposition and transport of fluidised fines (rigid soil).

Paper Secs. 2.1, 2.3, 2.7, 3.2, 3.4.3; Eqs. 19, 20, 75, 76, 79, 80, 94. With
no solid velocity, per soil particle i:

Pressure head (Eq. 80, with the erosion source)
    .. math::
        C_{r,i}\,\frac{dh_i}{dt} = \nabla\cdot(k\nabla H)_i + (\beta_i - S_{r,i})\,\hat n^{ex}_i

Porosity (Eq. 75) and fines content (Eq. 20)
    .. math::
        \frac{d\phi_i}{dt} = \hat n^{ex}_i, \qquad f_{c,i} = 1 - \frac{n_{ss,i}}{1 - \phi_i},

    :math:`n_{ss} = (1 - f_c)(1 - \phi)` being the skeleton's volume fraction,
    constant on rigid soil: this :math:`f_c` is the exact solution of
    Eq. 20, :math:`\dot f_c = (f_c - 1)\hat n^{ex}/(1 - \phi)`, for the
    integrated porosity, so the skeleton is conserved to round-off.

Concentration (Eq. 76, :math:`\mathbf{v}_f - \mathbf{v}_s = \mathbf{q}/(S_r\phi)`, Darcy flux over water content)
    .. math::
        \frac{dC_i}{dt} = \frac{\hat n^{ex}_i (1 - \beta_i C_i)}{S_{r,i}\phi_i}
        - \frac{\mathbf{q}_i}{S_{r,i}\phi_i}\cdot\nabla C_i,

    the gradient by one of the schemes of :mod:`sph.solvers.transport` (the
    paper's central Eq. 90, or the upwind or limited ones), with the Shepard
    regularisation of Eq. 91 every ``regularisation_interval`` steps.

Deposited fines mass (kg/m^3) :math:`dm_{de}/dt = \rho_s \hat n_d`, and
:math:`k_{sat}` from :math:`(\phi, C, m_{de})` by Eq. 94, Eq. 49 or held
constant (:func:`sph.models.hydraulics.saturated_conductivity_of`).
Exchange :math:`\hat n^{ex} = \hat n_e - \hat n_d` by the laws of
:mod:`sph.models.erosion`, the erosion gated by :math:`|\nabla H| > i_c` and
:math:`S_r` above a threshold; :math:`|\mathbf{q}|` from Eq. 79 and
:math:`|\nabla H|` from the corrected gradient (Eq. 71).

The mixture factor :math:`\beta` (``mixture_balance``)
    ``"paper"``: :math:`\beta = \rho_s/\rho_f`, as printed in Eqs. 41, 46, 76
    and 80. Those follow from Eq. 21 with :math:`d\rho_f/dt` replaced by the
    compressibility term of Eq. 23 alone, dropping the change of
    :math:`\rho_f = (1 - C)\rho_w + C\rho_s` with the concentration. The
    resulting system conserves fines but creates pore water at the rate
    :math:`(\rho_s/\rho_f - 1)\hat n^{ex}` (1.66 times the eroded volume at
    C = 0). ``"volume"`` (the default): :math:`\beta = 1`, what Eqs. 16 and 17
    give when :math:`d\rho_f/dt` keeps its concentration part; water and fines
    volumes are then both conserved (``docs/errata.md`` E6).

Boundary conditions: the hydraulic ghosts of :mod:`sph.core.boundaries`; the
concentration of a ghost is the face's prescribed inflow concentration where
the case gives one (clear water entering: 0) and its mirror's value
otherwise (free outflow). Fines leaving through a face are counted with the
upwind concentration of the ghost pair fluxes
(:func:`sph.solvers.seepage.boundary_exchange`), for the solid-mass audit

.. math::
    M_s = \rho_s \sum_i V_i \big[(1 - \phi_i) + C_i S_{r,i}\phi_i\big] + \text{fines out} - \text{fines in}.

Every step checks that the head is finite, that :math:`\phi`, :math:`f_c` and :math:`C`
stay in [0, 1] and :math:`S_r` in :math:`[S_{res}, S_{sat}]`, to :data:`FRACTION_TOLERANCE`
(:class:`VolumeFractionError` otherwise, :class:`sph.core.integrate.OutOfBoundsError` for the head, naming
the field, particle, value, bounds and step); every check interval (1 % of the run) also
checks Eq. 84 and the advection bound.
"""

from collections import namedtuple

import numpy as np

from sph.core.boundaries import inflow_ghosts, refresh_ghost_concentration
from sph.core.integrate import (ADVECTION_COURANT, FLUID_COURANT, OutOfBoundsError, check_stable_step,
                                fluid_time_step, run_plan)
from sph.core.jit import python_function, serial
from sph.core.operators import shepard_all
from sph.models.erosion import (R_CRITICAL_GRADIENT, R_DEPOSITION_COEFFICIENT, R_EROSION_COEFFICIENT,
                                R_SATURATION_THRESHOLD, R_SOLID_DENSITY, R_WATER_DENSITY, ErosionLaw, exchange_rates,
                                exchange_sources)
from sph.models.hydraulics import pore_water_compression, saturated_conductivity_of, saturation_of
from sph.models.phases import fines_content, fluid_density, mixture_factor, pore_velocity_factor
from sph.solvers.erosion_settings import (FRACTION_TOLERANCE, L_DEPOSITION_LAW, L_EROSION_LAW, L_FLOW, L_MIXTURE,
                                         L_PERMEABILITY, L_SCHEME, L_ULTIMATE, PAPER_BALANCE, VolumeFractionError)
from sph.solvers.implicit_head import ImplicitHead, next_step
from sph.solvers.seepage import (SeepageNeighbours, boundary_exchange, darcy_flux_all, head_rates, hydraulic_state,
                                  update_ghosts)
from sph.solvers.transport import transport_rates

#: Rows of the packed field arrays.
HEAD, POROSITY, CONCENTRATION, DEPOSIT = range(4)
FIELD_NAMES = ("head", "porosity", "concentration", "deposited_mass")
#: Codes of the volume-fraction check (:func:`_fraction_problem`).
_FRACTION_CODES = ("porosity", "fines_content", "concentration", "saturation", "head")
HEAD_NOT_FINITE = _FRACTION_CODES.index("head")

# The state of the compiled loops, in named groups (namedtuples of arrays, as in sph.solvers.coupled_step:
# numba types them field by field, reads a field by its name at compile time and caches functions that take
# them; docs/decisions.md D55), with the neighbours of :class:`sph.solvers.seepage.SeepageNeighbours`. Rows are
# particles (soil and ghosts, index i) unless said otherwise; SI units.

#: Per-particle fields and work arrays. interior: the soil particles' indices (n_soil,); is_ghost (bool);
#: positions (n, dim) (m); volumes (m^dim per unit of the missing dimensions); elevation z (m); skeleton
#: n_ss = (1 - f_c)(1 - phi), the skeleton's volume fraction (-); saturated_conductivity k_sat (m/s);
#: total_head H (m); conductivity k (m/s); storage C_r (1/m); saturation S_r (-); flux, the Darcy flux q
#: (n, dim) (m/s); gradient_norm |grad H| (-); velocity q / (S_r phi) (n, dim) (m/s); exchange (2, n): n_e,
#: n_d (1/s); scratch (n, 1), the Shepard regularisation's work array.
RigidParticles = namedtuple("RigidParticles", [
    "interior", "is_ghost", "positions", "volumes", "elevation", "skeleton", "saturated_conductivity",
    "total_head", "conductivity", "storage", "saturation", "flux", "gradient_norm", "velocity", "exchange",
    "scratch"])

#: The ghosts and faces. ghosts, mirror (indices, one row per ghost); codes, values (ghost, axis): the
#: hydraulic codes of the faces (:mod:`sph.core.boundaries`) and their values (m for a head, m/s for a flux);
#: distances (ghost, axis) ghost-mirror (m); ghost_concentration, ghost_prescribed: a ghost's inflow
#: concentration C (-) and whether its face prescribes one (:func:`sph.core.boundaries.inflow_ghosts`);
#: boundary_pairs (n_pairs, 2), boundary_weights (n_pairs,) (m^(dim-1)) of the face exchange
#: (:func:`sph.solvers.seepage.boundary_pairs`); face_of_particle (n,), a ghost's face; face_volume,
#: face_fines (faces,): the water and fluidised-fines volumes that entered through each face
#: (m^dim per unit of the missing dimensions), accumulated.
RigidBoundary = namedtuple("RigidBoundary", [
    "ghosts", "mirror", "codes", "values", "distances", "ghost_concentration", "ghost_prescribed",
    "boundary_pairs", "boundary_weights", "face_of_particle", "face_volume", "face_fines"])

#: The hydraulic and erosion material: retention and conductivity_model, the codes of
#: :class:`sph.models.hydraulics.HydraulicModel`, and hydraulic_parameters, its parameter vector; unit_weight
#: gamma_w (N/m^3); bulk_modulus K_f (Pa); law_codes (erosion, ultimate, deposition, permeability, mixture,
#: scheme, steady flow) (:meth:`sph.solvers.erosion_settings.ErosionSettings.codes`); erosion_parameters by
#: the R_ rows of :mod:`sph.models.erosion` (lambda_e 1/m, i_c -, S_r threshold -, lambda_d 1/m or s/m^2,
#: rho_s and rho_w kg/m^3); ultimate_parameters of the ultimate fines content; permeability_parameters by the
#: K_ rows of :mod:`sph.models.hydraulics`; saturation_bounds (2,): [S_res, S_sat] widened by
#: FRACTION_TOLERANCE, the bounds of the per-step check (-).
RigidMaterial = namedtuple("RigidMaterial", [
    "retention", "conductivity_model", "hydraulic_parameters", "unit_weight", "bulk_modulus", "law_codes",
    "erosion_parameters", "ultimate_parameters", "permeability_parameters", "saturation_bounds"])


# --------------------------------------------------------------------------
# compiled kernels
# --------------------------------------------------------------------------
@serial
def _all_rates(time, fields, rates, particles, neighbours, boundary, material):
    """Rates (4, n) of (h, phi, C, m_de) from the fields (4, n) (rows HEAD, POROSITY, CONCENTRATION, DEPOSIT)
    at ``time`` (s); fills the hydraulic and exchange work arrays of ``particles`` (:class:`RigidParticles`)
    and, by the rules of ``boundary`` (:class:`RigidBoundary`), the ghosts' total head, conductivity and
    concentration.

    ``exchange[0, i]`` is n_e, ``exchange[1, i]`` n_d (1/s); the laws and their parameters from ``material``
    (:class:`RigidMaterial`), the neighbours from ``neighbours`` (:class:`SeepageNeighbours`).
    """
    (interior, is_ghost, positions, volumes, elevation, skeleton, saturated_conductivity, total_head, conductivity,
     storage, saturation, flux, gradient_norm, velocity, exchange, _scratch) = particles
    indices, counts, smoothing_length, renormalisation = neighbours
    ghosts, mirror, codes, values, distances = (boundary.ghosts, boundary.mirror, boundary.codes, boundary.values,
                                                boundary.distances)
    ghost_concentration, ghost_prescribed = boundary.ghost_concentration, boundary.ghost_prescribed
    (retention, conductivity_model, hydraulic_parameters, unit_weight, bulk_modulus, law_codes, erosion_parameters,
     ultimate_parameters, permeability_parameters, _saturation_bounds) = material
    erosion_law, ultimate_fines, deposition_law = (law_codes[L_EROSION_LAW], law_codes[L_ULTIMATE],
                                                   law_codes[L_DEPOSITION_LAW])
    permeability_model, mixture, scheme, steady = (law_codes[L_PERMEABILITY], law_codes[L_MIXTURE],
                                                   law_codes[L_SCHEME], law_codes[L_FLOW])
    erosion_coefficient = erosion_parameters[R_EROSION_COEFFICIENT]
    critical_gradient = erosion_parameters[R_CRITICAL_GRADIENT]
    threshold = erosion_parameters[R_SATURATION_THRESHOLD]
    deposition_coefficient = erosion_parameters[R_DEPOSITION_COEFFICIENT]
    erosion = ErosionLaw(erosion_law, erosion_coefficient, ultimate_fines, ultimate_parameters, critical_gradient,
                         threshold)
    solid_density, water_density = erosion_parameters[R_SOLID_DENSITY], erosion_parameters[R_WATER_DENSITY]
    head = fields[HEAD]
    porosity = fields[POROSITY]
    concentration = fields[CONCENTRATION]
    _saturated_conductivities(fields, interior, permeability_model, permeability_parameters, saturated_conductivity)
    hydraulic_state(head, elevation, interior, retention, conductivity_model, hydraulic_parameters,
                     saturated_conductivity, porosity, unit_weight, bulk_modulus, total_head, conductivity, storage)
    update_ghosts(total_head, conductivity, elevation, saturated_conductivity, ghosts, mirror, codes, values,
                   distances, retention, conductivity_model, hydraulic_parameters)
    refresh_ghost_concentration(concentration, ghosts, mirror, ghost_concentration, ghost_prescribed)
    darcy_flux_all(total_head, conductivity, interior, positions, volumes, indices, counts, smoothing_length,
                   renormalisation, flux, gradient_norm)
    dim = positions.shape[1]
    for slot in range(interior.shape[0]):
        i = interior[slot]
        sr = saturation_of(head[i], retention, hydraulic_parameters)
        saturation[i] = sr
        speed = 0.0
        for axis in range(dim):
            speed += flux[i, axis] ** 2
        speed = np.sqrt(speed)
        fines = fines_content(skeleton[i], 1.0, porosity[i])
        eroded, deposited = exchange_rates(time, porosity[i], fines, concentration[i], speed, gradient_norm[i], sr,
                                           erosion, deposition_law, deposition_coefficient)
        exchange[0, i] = eroded
        exchange[1, i] = deposited
        inverse = pore_velocity_factor(sr, porosity[i])
        for axis in range(dim):
            velocity[i, axis] = flux[i, axis] * inverse
    transport_rates(scheme, concentration, velocity, is_ghost, positions, volumes, indices, counts,
                     smoothing_length, renormalisation, rates[CONCENTRATION])
    head_rates(total_head, conductivity, storage, interior, positions, volumes, indices, counts, smoothing_length,
                renormalisation, rates[HEAD])
    for slot in range(interior.shape[0]):
        i = interior[slot]
        net = exchange[0, i] - exchange[1, i]
        c = concentration[i]
        beta = mixture_factor(mixture == PAPER_BALANCE, c, water_density, solid_density)
        head_source, concentration_source = exchange_sources(net, c, beta, saturation[i], porosity[i])
        if steady:
            rates[HEAD, i] = 0.0
        else:
            rates[HEAD, i] += head_source / storage[i]
        rates[POROSITY, i] = net
        rates[CONCENTRATION, i] += concentration_source
        rates[DEPOSIT, i] = solid_density * exchange[1, i]


@serial
def _fraction_problem(fields, skeleton, saturation, interior, saturation_bounds):
    """(code, slot) of the first soil particle with a head that is not finite (code HEAD_NOT_FINITE), a volume
    fraction outside [0, 1] or a saturation outside ``saturation_bounds`` (codes of _FRACTION_CODES); code -1
    when all are inside."""
    low = -FRACTION_TOLERANCE
    high = 1.0 + FRACTION_TOLERANCE
    saturation_low, saturation_high = saturation_bounds[0], saturation_bounds[1]
    for slot in range(interior.shape[0]):
        i = interior[slot]
        if not np.isfinite(fields[HEAD, i]):
            return HEAD_NOT_FINITE, slot
        phi = fields[POROSITY, i]
        if not (0.0 < phi < 1.0):
            return 0, slot
        fines = fines_content(skeleton[i], 1.0, phi)
        if not (low <= fines <= high):
            return 1, slot
        c = fields[CONCENTRATION, i]
        if not (low <= c <= high):
            return 2, slot
        if not (saturation_low <= saturation[i] <= saturation_high):
            return 3, slot
    return -1, -1


@serial
def _advance(start_time, first_step, step_count, time_step, regularisation_interval, half_step, whole_step, rates,
             particles, neighbours, boundary, material):
    """Leap-frog steps first_step+1 .. first_step+step_count of all four fields (sph.core.integrate's predictor);
    step s is at the time start_time + s time_step (s).

    ``half_step``, ``whole_step`` (4, n): the fields at the half and the whole steps, ``rates`` (4, n) theirs
    (:func:`_all_rates`); the Shepard regularisation of C every ``regularisation_interval`` steps (0: never);
    the groups as in :func:`_all_rates`, ``boundary.face_volume`` and ``boundary.face_fines`` accumulating the
    exchange through each face. Returns (-1, -1, step) on success, or (code, slot, step) at the first
    step whose whole-step state has a head that is not finite, a volume fraction outside [0, 1] or a
    saturation outside [S_res, S_sat] (:func:`_fraction_problem`); the arrays then hold that step's state.
    """
    interior, scratch = particles.interior, particles.scratch
    skeleton, saturation = particles.skeleton, particles.saturation
    total_head, conductivity = particles.total_head, particles.conductivity
    positions, volumes = particles.positions, particles.volumes
    indices, counts, smoothing_length, _renormalisation = neighbours
    ghosts, mirror = boundary.ghosts, boundary.mirror
    ghost_concentration, ghost_prescribed = boundary.ghost_concentration, boundary.ghost_prescribed
    pairs, weights, face_of_particle = boundary.boundary_pairs, boundary.boundary_weights, boundary.face_of_particle
    face_volume, face_fines = boundary.face_volume, boundary.face_fines
    rows = half_step.shape[0]
    step_flux = np.zeros(face_volume.shape[0])
    step_fines = np.zeros(face_volume.shape[0])
    for step in range(first_step + 1, first_step + step_count + 1):
        for slot in range(interior.shape[0]):
            i = interior[slot]
            for row in range(rows):
                whole_step[row, i] = half_step[row, i] + 0.5 * time_step * rates[row, i]
        _all_rates(start_time + step * time_step, whole_step, rates, particles, neighbours, boundary, material)
        code, slot = _fraction_problem(whole_step, skeleton, saturation, interior, material.saturation_bounds)
        if code >= 0:
            return code, slot, step
        boundary_exchange(total_head, conductivity, whole_step[CONCENTRATION], face_of_particle, pairs, weights,
                           step_flux, step_fines)
        for f in range(face_volume.shape[0]):
            face_volume[f] += time_step * step_flux[f]
            face_fines[f] += time_step * step_fines[f]
        for slot in range(interior.shape[0]):
            i = interior[slot]
            for row in range(rows):
                half_step[row, i] += time_step * rates[row, i]
        if regularisation_interval > 0 and step % regularisation_interval == 0:
            concentration = half_step[CONCENTRATION]
            refresh_ghost_concentration(concentration, ghosts, mirror, ghost_concentration, ghost_prescribed)
            shepard_all(concentration.reshape((-1, 1)), positions, volumes, indices, counts, smoothing_length,
                         scratch)
            for slot in range(interior.shape[0]):
                i = interior[slot]
                concentration[i] = scratch[i, 0]
    return -1, -1, first_step + step_count


@serial
def _saturated_conductivities(fields, interior, permeability_model, permeability_parameters, out):
    """k_sat of every soil particle from its porosity, concentration and deposited mass (Eq. 49 / 94)."""
    for slot in range(interior.shape[0]):
        i = interior[slot]
        out[i] = saturated_conductivity_of(permeability_model, permeability_parameters, fields[POROSITY, i],
                                           fields[CONCENTRATION, i], fields[DEPOSIT, i])


# --------------------------------------------------------------------------
# front end
# --------------------------------------------------------------------------
class SeepageErosion:
    """Seepage with erosion, deposition and fines transport on a rigid box (:class:`sph.solvers.seepage.SeepageColumn`).

    ``column`` gives the particles, ghosts, hydraulic model, initial head and
    porosity; ``settings`` an :class:`sph.solvers.erosion_settings.ErosionSettings`; ``initial_fines``
    f_c0 (-) and ``initial_concentration`` C_0 (-), scalars or per soil particle.
    """

    def __init__(self, column, settings, initial_fines, initial_concentration=0.0):
        self.column = column
        self.settings = settings
        #: the head's integrator of the last implicit run (:meth:`iterate_implicit`), None before one
        self.implicit_head = None
        lattice = column.lattice
        count = column.positions.shape[0]
        interior = column.interior
        fines = np.broadcast_to(np.asarray(initial_fines, dtype=np.float64), interior.shape)
        concentration = np.broadcast_to(np.asarray(initial_concentration, dtype=np.float64), interior.shape)
        for name, values in (("initial_fines", fines), ("initial_concentration", concentration)):
            bad = np.flatnonzero(~((values >= 0.0) & (values <= 1.0)))
            if bad.size:
                raise ValueError(f"{name} = {float(values[bad[0]])!r} at soil particle {bad[0]}: outside [0, 1]")
        self.fields = np.zeros((4, count))
        self.fields[HEAD] = column.head
        self.fields[POROSITY] = column.porosity
        self.fields[CONCENTRATION, interior] = concentration
        self.initial_porosity = column.porosity[interior].copy()
        self.skeleton = np.zeros(count)
        self.skeleton[interior] = (1.0 - fines) * (1.0 - self.initial_porosity)
        self.rates = np.zeros((4, count))
        dim = column.positions.shape[1]
        self.saturation = np.ones(count)
        self.flux = np.zeros((count, dim))
        self.gradient_norm = np.zeros(count)
        self.velocity = np.zeros((count, dim))
        self.exchange = np.zeros((2, count))
        self.face_fines = np.zeros(len(lattice.face_names))
        self.ghost_prescribed, self.ghost_concentration = inflow_ghosts(lattice, interior,
                                                                        settings.inflow_concentration)
        hydraulic = column.model
        k_sat0 = hydraulic.saturated_conductivity
        self._permeability_parameters = settings.permeability_parameters(float(self.initial_porosity.mean()), k_sat0)
        if settings.permeability != "constant" and np.ptp(self.initial_porosity) > 0.0:
            raise ValueError("permeability: Eq. 49/94 need one initial porosity for the whole box")
        self._law_codes = np.array(settings.codes(), dtype=np.int64)
        self._erosion_parameters = settings.rate_parameters()
        self._ultimate_parameters = np.asarray(settings.ultimate_parameters, dtype=np.float64)
        self._saturation_bounds = np.array([hydraulic.residual_saturation - FRACTION_TOLERANCE,
                                            hydraulic.saturated_saturation + FRACTION_TOLERANCE])
        self._scratch = np.zeros((count, 1))
        self.time = 0.0
        self._evaluate(self.fields, 0.0)
        self.initial_solids = self.solid_mass()
        self.initial_water = self.stored_water()

    # ------------------------------------------------------------------
    # the compiled loops' state as named groups (RigidParticles, SeepageNeighbours, RigidBoundary, RigidMaterial);
    # each holds the arrays themselves, so that the loops update this solver's and its column's arrays in place
    def _particles(self):
        column = self.column
        return RigidParticles(column.interior, column.lattice.is_ghost, column.positions, column.volumes,
                              column.elevation, self.skeleton, column.saturated_conductivity, column.total_head,
                              column.conductivity, column.storage, self.saturation, self.flux, self.gradient_norm,
                              self.velocity, self.exchange, self._scratch)

    def _neighbours(self):
        column = self.column
        return SeepageNeighbours(column.neighbours.indices, column.neighbours.counts, column.smoothing_length,
                               column.renormalisation)

    def _boundary(self):
        column = self.column
        lattice = column.lattice
        return RigidBoundary(lattice.ghosts, lattice.mirror, lattice.codes, lattice.values, lattice.distances,
                             self.ghost_concentration, self.ghost_prescribed, column.boundary_pairs,
                             column.boundary_weights, column.face_of_particle, column.face_volume, self.face_fines)

    def _material(self):
        column = self.column
        retention, conductivity_model = column.model.codes
        return RigidMaterial(retention, conductivity_model, column.model.parameters, column.unit_weight,
                             column.bulk_modulus, self._law_codes, self._erosion_parameters,
                             self._ultimate_parameters, self._permeability_parameters, self._saturation_bounds)

    def _bounds_error(self, code, slot, fields, when, step):
        """The error of code ``code`` of :func:`_fraction_problem` at soil particle ``slot`` of ``fields``:
        :class:`VolumeFractionError` for a volume fraction or saturation, OutOfBoundsError for the head;
        ``when`` names the step and time in the message."""
        column = self.column
        name = _FRACTION_CODES[code]
        value = float(self.snapshot(fields)[name][slot])
        if code == HEAD_NOT_FINITE:
            return OutOfBoundsError(f"head = {value!r} at soil particle {slot} is not finite {when}"
                                    f"{column.flux_face_diagnostic()}", "head", int(slot), value, (-np.inf, np.inf),
                                    int(step))
        if name == "saturation":
            bounds = (float(column.model.residual_saturation), float(column.model.saturated_saturation))
            interval = f"[S_res, S_sat] = [{bounds[0]:.6g}, {bounds[1]:.6g}]"
        else:
            bounds, interval = (0.0, 1.0), "[0, 1]"
        return VolumeFractionError(
            f"{name} = {value!r} at soil particle {slot} (z = {column.elevation[column.interior[slot]]:.6g} m) "
            f"left {interval} {when}", name, int(slot), value, int(step), bounds)

    def _evaluate(self, fields, time):
        _all_rates(float(time), fields, self.rates, self._particles(), self._neighbours(), self._boundary(),
                   self._material())

    def solid_mass(self, fields=None):
        """Skeleton + erodible fines + fluidised fines in the pores (kg per unit of the missing dimensions)."""
        fields = self.fields if fields is None else fields
        i = self.column.interior
        porosity = fields[POROSITY, i]
        solids = (1.0 - porosity) + fields[CONCENTRATION, i] * self.saturation[i] * porosity
        return float(self.settings.solid_density * np.sum(self.column.volumes[i] * solids))

    def stored_water(self, fields=None):
        """Pore fluid volume sum V phi Sr (1 + gamma h / K_f) (m^dim per unit of the missing dimensions)."""
        fields = self.fields if fields is None else fields
        column = self.column
        i = column.interior
        compression = python_function(pore_water_compression)(fields[HEAD, i], column.unit_weight, column.bulk_modulus)
        return float(np.sum(column.volumes[i] * fields[POROSITY, i] * self.saturation[i] * compression))

    def eroded_volume(self, fields=None):
        """Net volume of solids turned into fluidised fines, sum V (phi - phi_0) (m^dim per unit of the rest)."""
        fields = self.fields if fields is None else fields
        i = self.column.interior
        return float(np.sum(self.column.volumes[i] * (fields[POROSITY, i] - self.initial_porosity)))

    def water_balance_error(self, fields=None):
        """(stored pore fluid change - boundary exchange - eroded volume) / |boundary exchange| (-).

        With ``mixture_balance = "volume"`` the pore fluid gains exactly the eroded
        volume; with "paper" it gains rho_s / rho_f times as much, which shows here
        as an error of about 1.66 times the eroded volume.
        """
        exchanged = float(self.column.face_volume.sum())
        error = self.stored_water(fields) - self.initial_water - exchanged - self.eroded_volume(fields)
        return error / abs(exchanged) if exchanged else error

    def solid_audit(self, fields=None):
        """(solids in the box + fines out - fines in - initial solids) / initial solids (-)."""
        passed_in = float(self.face_fines.sum()) * self.settings.solid_density
        return (self.solid_mass(fields) - passed_in - self.initial_solids) / self.initial_solids

    def snapshot(self, fields=None):
        """The state at the soil particles: dict name -> array (SI units), from the last evaluation."""
        fields = self.fields if fields is None else fields
        column = self.column
        i = column.interior
        porosity = fields[POROSITY, i].copy()
        return {
            "head": fields[HEAD, i].copy(),
            "pressure": column.unit_weight * fields[HEAD, i],
            "saturation": self.saturation[i].copy(),
            "porosity": porosity,
            "fines_content": python_function(fines_content)(self.skeleton[i], 1.0, porosity),
            "concentration": fields[CONCENTRATION, i].copy(),
            "deposited_mass": fields[DEPOSIT, i].copy(),
            "conductivity": column.conductivity[i].copy(),
            "saturated_conductivity": column.saturated_conductivity[i].copy(),
            "erosion_rate": self.exchange[0, i].copy(),
            "deposition_rate": self.exchange[1, i].copy(),
            "net_exchange": self.exchange[0, i] - self.exchange[1, i],
            "darcy_flux": self.flux[i].copy(),
            "hydraulic_gradient": self.gradient_norm[i].copy(),
        }

    def stable_time_step(self, fields=None):
        """min(Eq. 84 with the current k and porosity, the advection bound 0.5 h / max |v_f - v_s|) (s)."""
        fields = self.fields if fields is None else fields
        column = self.column
        i = column.interior
        slope = column.model.saturation_slope(fields[HEAD, i])
        seepage = np.inf if self.settings.flow == "steady" else fluid_time_step(column.smoothing_length,
                                  fields[POROSITY, i], np.maximum(column.conductivity[i], 1e-300), slope,
                                  column.bulk_modulus, column.unit_weight, FLUID_COURANT)
        speed = np.max(np.linalg.norm(self.velocity[i], axis=1)) if i.size else 0.0
        advection = np.inf if speed == 0.0 else ADVECTION_COURANT * column.smoothing_length / speed
        return min(seepage, advection)

    def iterate_implicit(self, output_times, initial_step, max_step, tolerance=1.0e-8, progress=None,
                         linear_solver="auto"):
        """Yield ``(time, snapshot, steps)`` at each of ``output_times`` (s), the head integrated implicitly.

        Each step of length dt: the porosity, concentration and deposited mass advance by the rates of the
        current state (forward Euler; their time scales are hours); then the head solves the mixed form
        (W(h, phi_new) - W(h_old, phi_old)) / dt = div(k grad H) + beta n_ex at the new porosity and k_sat
        (backward Euler with Picard iterations, :class:`sph.solvers.implicit_head.ImplicitHead`), which keeps the
        water balance of the explicit scheme (d(phi S_r)/dt = -div q + beta n_ex, Eqs. 41/80). The step
        grows on the Picard count as in :mod:`sph.solvers.implicit_head`, up to ``max_step`` and the advection bound
        of the fines. Volume fractions are checked after every step as in :meth:`iterate`.
        ``linear_solver``: of the Picard iterations, one of :data:`sph.solvers.implicit_head.LINEAR_SOLVERS`.
        """
        column = self.column
        interior = column.interior
        lattice = column.lattice
        output_times = np.asarray(output_times, dtype=np.float64)
        if output_times.size and (output_times[0] < 0.0 or np.any(np.diff(output_times) <= 0.0)):
            raise ValueError(f"output_times = {output_times.tolist()}: need non-negative, increasing times (s)")
        integrator = ImplicitHead(column, max_step, tolerance, linear_solver=linear_solver)
        self.implicit_head = integrator
        steady = self.settings.flow == "steady"
        last = float(output_times[-1]) if output_times.size else 0.0
        now, step, steps = self.time, min(float(initial_step), float(max_step)), 0
        face_flux = np.zeros(column.face_volume.shape[0])
        face_fines = np.zeros_like(face_flux)
        mixture_paper = self._law_codes[L_MIXTURE] == PAPER_BALANCE
        interval = int(self.settings.regularisation_interval)
        self._evaluate(self.fields, now)
        for target in output_times:
            while now < target * (1.0 - 1e-14) - 1e-300:
                length = min(step, target - now)
                speed = np.max(np.linalg.norm(self.velocity[interior], axis=1)) if interior.size else 0.0
                if speed > 0.0:
                    length = min(length, ADVECTION_COURANT * column.smoothing_length / speed)
                old = self.fields
                column.porosity = old[POROSITY]
                history, _ = integrator._stored(old[HEAD])
                new = old.copy()
                for row in (POROSITY, CONCENTRATION, DEPOSIT):
                    new[row, interior] += length * self.rates[row, interior]
                net = self.exchange[0, interior] - self.exchange[1, interior]
                beta = np.ones(interior.size)
                if mixture_paper:
                    beta = self.settings.solid_density / python_function(fluid_density)(
                        old[CONCENTRATION, interior], self.settings.water_density, self.settings.solid_density)
                column.porosity = new[POROSITY]
                _saturated_conductivities(new, interior, self._law_codes[L_PERMEABILITY], self._permeability_parameters,
                                          column.saturated_conductivity)
                iterations = 0
                if not steady:
                    solved, iterations = integrator._solve_step(new[HEAD], history, 1.0, length, beta * net)
                    if solved is None:
                        step = 0.5 * length
                        column.porosity = old[POROSITY]
                        if step < 1e-12 * max(last, 1.0):
                            raise FloatingPointError(f"Picard iteration does not converge at t = {now:.6g} s"
                                                 f"{column.flux_face_diagnostic()}")
                        continue
                    new[HEAD] = solved
                self._evaluate(new, now + length)
                code, slot = _fraction_problem(new, self.skeleton, self.saturation, interior,
                                               self._saturation_bounds)
                if code >= 0:
                    raise self._bounds_error(code, slot, new, f"at t = {now + length:.6g} s (implicit step "
                                             f"{steps + 1})", steps + 1)
                boundary_exchange(column.total_head, column.conductivity, new[CONCENTRATION],
                                   column.face_of_particle, column.boundary_pairs, column.boundary_weights,
                                   face_flux, face_fines)
                column.face_volume += length * face_flux
                self.face_fines += length * face_fines
                self.fields = new
                now += length
                steps += 1
                if interval > 0 and steps % interval == 0:
                    concentration = new[CONCENTRATION]
                    refresh_ghost_concentration(concentration, lattice.ghosts, lattice.mirror,
                                                self.ghost_concentration, self.ghost_prescribed)
                    shepard_all(concentration.reshape((-1, 1)), column.positions, column.volumes,
                                 column.neighbours.indices, column.neighbours.counts, column.smoothing_length,
                                 self._scratch)
                    concentration[interior] = self._scratch[interior, 0]
                    self._evaluate(new, now)
                step = next_step(step, length, iterations, float(max_step))
                if progress is not None:
                    progress(now, last)
            self.time = now
            yield float(target), self.snapshot(), steps

    def iterate(self, time_step, output_steps, progress=None, check_every=None):
        """Yield ``(step, snapshot)`` at each of ``output_steps``.

        Stops with :class:`VolumeFractionError` at the first step where a volume
        fraction leaves [0, 1] or a saturation [S_res, S_sat], with :class:`sph.core.integrate.OutOfBoundsError`
        (a FloatingPointError) at the first where the head stops being finite, and with
        :class:`sph.core.integrate.StabilityError` when the step exceeds Eq. 84 or the advection bound at a
        check (every 1 % of the run).

        ``output_steps`` and the yielded steps count from this call's start; the clock, ``time`` (s), goes on
        from the call before (the time-dependent law of Sterpi sees the time since the start), and each call
        starts the leap-frog from the current fields.
        """
        column = self.column
        time_step = float(time_step)
        start_time = self.time
        self._evaluate(self.fields, start_time)
        half_step = self.fields.copy()
        half_step[:, column.interior] += 0.5 * time_step * self.rates[:, column.interior]
        whole_step = self.fields.copy()
        output_steps = np.asarray(output_steps, dtype=np.int64)
        last = int(output_steps[-1]) if output_steps.size else 0
        for step, todo in run_plan(output_steps, check_every):
            if todo == 0:
                if step > 0:
                    self.fields = whole_step  # shared: later steps keep advancing it
                self.time = start_time + step * time_step
                yield step, self.snapshot()
                continue
            check_stable_step(time_step, self.stable_time_step(whole_step), step, "Eq. 84 / advection")
            code, slot, reached = _advance(
                start_time, step, todo, time_step, int(self.settings.regularisation_interval), half_step,
                whole_step, self.rates, self._particles(), self._neighbours(), self._boundary(), self._material())
            if code >= 0:
                raise self._bounds_error(code, slot, whole_step, f"at step {reached} (t = "
                                         f"{start_time + reached * time_step:.6g} s)", reached)
            if progress is not None:
                progress(reached, last)

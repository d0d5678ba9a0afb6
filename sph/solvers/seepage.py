r"""Transient seepage in rigid soil: the pressure-head equation (paper Eqs. 46, 79, 80).

On rigid soil (no solid velocity, no erosion) Eq. 80 reduces to

.. math::
    C_{r,i} \frac{dh_i}{dt} = \nabla\cdot(k \nabla H)_i, \qquad H = h + z,

with the corrected Laplacian of :mod:`sph.core.operators` (Eq. 73) using the
harmonic mean :math:`k_{ij} = 2 k_i k_j / (k_i + k_j)`, and
:math:`C_r = S_r \phi \gamma_f / K_f + \phi\, dS_r/dh` from
:mod:`sph.models.hydraulics`. The Darcy velocity is Eq. 79 without the solid
acceleration: :math:`\mathbf{q}_i = -\sum_j V_j k_{ij} (H_j - H_i) \hat\nabla_i W_{ij}`.
Boundary conditions act through the ghost particles of :mod:`sph.core.boundaries`,
whose total head is reset from their mirrors at every step.

Time integration: the leap-frog of :mod:`sph.core.integrate`, the loop
between two checks (every 1 % of the run by default) compiled. Stability: Eq. 84 in the form
:math:`\Delta t \le C^f \phi \max(dS_r/dh, \gamma_f/K_f) h_{sml}^2 / k` (:func:`sph.core.integrate.fluid_time_step`),
with the particle's current :math:`k(h)`: Eq. 84 as printed uses :math:`k_{sat}` with the unsaturated
storage, which is far more restrictive than the diffusivity
:math:`k(h)/C_r` that governs stability (for Gardner's functions the two
differ by :math:`e^{g_a |h|}`); the saturated branch is the same.

Bounds, checked at every step (:func:`_advance`): the total head of every soil particle must be finite and,
where no face prescribes a flux, within the initial and face heads widened by their range (at least
:data:`HEAD_MARGIN_FLOOR`): :math:`C_r\,\partial H/\partial t = \nabla\cdot(k\nabla H)` with
:math:`C_r > 0` is parabolic in H (z is fixed on rigid soil), so H keeps to the range of its initial values
and of the heads prescribed on faces (the weak maximum principle; impervious faces add no extremum). The
margin is for the corrected Laplacian, whose weights are not all positive; a step above Eq. 84 grows a
checkerboard geometrically and leaves the range within a few steps. A flux face adds water without a
bound of this kind (an impervious box filled through its top rises without limit), so there only
finiteness is checked. A state outside stops the run with :class:`sph.core.integrate.OutOfBoundsError`.

Water balance: the stored water :math:`W = \sum_i V_i \phi S_r(h_i)(1 + \gamma_f h_i / K_f)`
against what entered through flux faces and the exchange with head faces,
accumulated every step.
"""

from collections import namedtuple

import numpy as np

from sph.core.boundaries import FLUX, HEAD, box_with_ghosts, head_face_ghost
from sph.core.integrate import (  # noqa: F401
    FLUID_COURANT,
    NO_BOUND,
    StabilityError,
    check_stable_step,
    fluid_time_step,
    out_of_bounds,
    run_plan,
)
from sph.core.jit import inlined, parallel, prange, serial
from sph.core.kernels import gradient_shape, normalisation
from sph.core.neighbours import build_neighbour_list, neighbour_at
from sph.core.operators import apply_matrix, diffusion_at, harmonic_mean, renormalisation_matrices, separation
from sph.models.hydraulics import conductivity_of, pore_water_compression, saturation_of, storage_of

GRAVITY = 9.81
WATER_DENSITY = 1000.0
#: Smallest margin (m) of the total-head bounds beyond the range of the initial and face heads (module
#: docstring): a millimetre of water, 10 Pa; a hydrostatic box has no range, and its round-off must pass.
HEAD_MARGIN_FLOOR = 1.0e-3

#: The neighbours of the rigid solvers' compiled loops (here and in :mod:`sph.solvers.seepage_erosion`; a
#: namedtuple, which numba types field by field and caches functions taking, docs/decisions.md D55): the
#: neighbour list (indices, counts of :class:`sph.core.neighbours.NeighbourList`), the smoothing length h (m)
#: and the renormalisation matrices M^-1 of Eq. 71 (n, dim, dim), fixed on rigid soil.
SeepageNeighbours = namedtuple("SeepageNeighbours", ["indices", "counts", "smoothing_length", "renormalisation"])

# The rest of the state of :func:`_advance`, in named groups as well. Rows are particles (soil and ghosts,
# index i) unless said otherwise; SI units.

#: Per-particle fields: interior, the soil particles' indices (n_soil,); is_ghost (bool); positions (n, dim)
#: (m); volumes (m^dim per unit of the missing dimensions); elevation z (m); porosity phi (-);
#: saturated_conductivity k_sat (m/s); total_head H (m), conductivity k (m/s) and storage C_r (1/m), set by
#: each step.
SeepageParticles = namedtuple("SeepageParticles", [
    "interior", "is_ghost", "positions", "volumes", "elevation", "porosity", "saturated_conductivity",
    "total_head", "conductivity", "storage"])

#: The ghosts and faces: ghosts, mirror (indices, one row per ghost); codes, values (ghost, axis): the
#: hydraulic codes of the faces (:mod:`sph.core.boundaries`) and their values (m for a head, m/s for a flux);
#: distances (ghost, axis) ghost-mirror (m); boundary_pairs (n_pairs, 2), boundary_weights (n_pairs,)
#: (m^(dim-1)) of the face exchange (:func:`boundary_pairs`); face_of_particle (n,), a ghost's face;
#: face_volume (faces,): the water volume that entered through each face (m^dim per unit of the missing
#: dimensions), accumulated.
SeepageBoundary = namedtuple("SeepageBoundary", [
    "ghosts", "mirror", "codes", "values", "distances", "boundary_pairs", "boundary_weights", "face_of_particle",
    "face_volume"])

#: The hydraulic material: retention and conductivity_model, the codes of
#: :class:`sph.models.hydraulics.HydraulicModel`, and parameters, its parameter vector; unit_weight gamma_w
#: (N/m^3); bulk_modulus K_f (Pa).
SeepageMaterial = namedtuple("SeepageMaterial", [
    "retention", "conductivity_model", "parameters", "unit_weight", "bulk_modulus"])


@inlined
def _jump_residual(size, sign, head_mirror, rise, target, k_sat, retention, conductivity_model, parameters):
    """|J| k(h_mid) - |q d| for a jump J = sign * size (m)."""
    return size * conductivity_of(head_mirror + 0.5 * (sign * size - rise), retention, conductivity_model,
                                  parameters, k_sat) - target


@serial
def flux_jump(head_mirror, rise, flux, distance, k_sat, retention, conductivity_model, parameters):
    """Total-head jump J (m) from mirror to ghost with J * k(h_mid) = flux * distance.

    h_mid = h_m + (J - rise) / 2 is the pressure head halfway, ``rise`` the
    ghost's elevation above its mirror (m). For an inflow (q d > 0)
    |J| k(h_mid) grows with |J| (k does not decrease with h), so the root is
    unique. For an outflow it grows only until the halfway head is dry enough
    for k to fall faster than 1/|J|, then falls: the root sought is the one on
    the rising branch, and an outflow above the largest value has none, for
    which the function returns NaN (a run then stops with a diagnostic).

    The bracket grows by doubling from J = q d / k(h_m). When the residual
    falls between two doublings, the bracket has passed the largest outflow;
    a golden-section search finds it (then NaN, or the rising branch up to
    it). Then false position with the Illinois modification (the end that
    stays put twice has its residual halved), which converges
    superlinearly; it stops when the residual is below 1e-14 of |q d| or the
    bracket below 1e-13 of J. A fixed-point iteration on k oscillates where
    the soil is dry and k changes by orders of magnitude over one spacing,
    and plain bisection takes more than twice as many evaluations of k
    (docs/decisions.md D43).
    """
    target = flux * distance
    if target == 0.0:
        return 0.0
    sign = 1.0 if target > 0.0 else -1.0
    target = abs(target)
    before = 0.0  # the point before low on the way up
    low = 0.0
    residual_low = -target
    high = target / max(conductivity_of(head_mirror, retention, conductivity_model, parameters, k_sat), 1e-300)
    residual_high = -target
    for _ in range(200):
        residual_high = _jump_residual(high, sign, head_mirror, rise, target, k_sat, retention,
                                       conductivity_model, parameters)
        if residual_high >= 0.0:
            break
        if residual_high < residual_low:
            # falling: the largest |J| k(h_mid) lies in (before, high)
            left, right = before, high
            golden = 0.3819660112501051
            first = left + golden * (right - left)
            second = right - golden * (right - left)
            value_first = _jump_residual(first, sign, head_mirror, rise, target, k_sat, retention,
                                         conductivity_model, parameters)
            value_second = _jump_residual(second, sign, head_mirror, rise, target, k_sat, retention,
                                          conductivity_model, parameters)
            for _ in range(80):
                if value_first >= 0.0 or value_second >= 0.0 or right - left <= 1e-13 * right:
                    break
                if value_first > value_second:
                    right, second, value_second = second, first, value_first
                    first = left + golden * (right - left)
                    value_first = _jump_residual(first, sign, head_mirror, rise, target, k_sat, retention,
                                                 conductivity_model, parameters)
                else:
                    left, first, value_first = first, second, value_second
                    second = right - golden * (right - left)
                    value_second = _jump_residual(second, sign, head_mirror, rise, target, k_sat, retention,
                                                  conductivity_model, parameters)
            if value_first >= 0.0:
                high, residual_high = first, value_first
            elif value_second >= 0.0:
                high, residual_high = second, value_second
            else:
                return np.nan  # the outflow exceeds the largest the soil at the face can carry
            if high < low:
                low = before
                residual_low = _jump_residual(low, sign, head_mirror, rise, target, k_sat, retention,
                                              conductivity_model, parameters)
            break
        before = low
        low = high
        residual_low = residual_high
        high *= 2.0
    if residual_high < 0.0:
        return np.nan
    if residual_high == 0.0:
        return sign * high
    kept = 0  # which end stayed put at the last step: -1 low, +1 high
    middle = high
    for _ in range(100):
        middle = (low * residual_high - high * residual_low) / (residual_high - residual_low)
        if not low < middle < high:  # round-off at a tight bracket
            middle = 0.5 * (low + high)
        residual = _jump_residual(middle, sign, head_mirror, rise, target, k_sat, retention, conductivity_model,
                                  parameters)
        if abs(residual) <= 1e-14 * target:
            break
        if residual < 0.0:
            low, residual_low = middle, residual
            if kept == 1:
                residual_high *= 0.5
            kept = 1
        else:
            high, residual_high = middle, residual
            if kept == -1:
                residual_low *= 0.5
            kept = -1
        if high - low <= 1e-13 * high:
            middle = 0.5 * (low + high)
            break
    return sign * middle


@serial
def update_ghosts(total_head, conductivity, elevation, saturated_conductivity, ghosts, mirror, codes, values,
                   distances, retention, conductivity_model, parameters):
    """Set the total head and conductivity of every ghost from its mirror.

    Flux faces: H_g = H_m + J with J k((h_m + h_g) / 2) = q d, the
    conductivity halfway between mirror and ghost (see :func:`flux_jump`;
    taking k_m instead makes the imposed flux, and the whole solution, only
    first-order accurate where k varies along the normal). Every ghost then
    gets the conductivity of its own pressure head h_g = H_g - z_g, so that
    the harmonic mean k_mg approximates k on the face. Ghosts of a head
    face are never drier than the face (a head face is a contact with free
    water); without that floor the linear extrapolation beyond a ponded
    top (h = 0) makes the ghosts unsaturated, and the kink of k(h) at
    saturation spoils the uniform flow of a saturated specimen (4e-4 relative).
    """
    dim = codes.shape[1]
    for g in range(ghosts.shape[0]):
        m = mirror[g]
        p = ghosts[g]
        value = total_head[m]
        rise = elevation[p] - elevation[m]
        k_sat = saturated_conductivity[m]
        floor_head = -np.inf
        for axis in range(dim):
            code = codes[g, axis]
            if code == FLUX:
                value += flux_jump(value - elevation[m], rise, values[g, axis], distances[g, axis], k_sat,
                                    retention, conductivity_model, parameters)
            elif code == HEAD:
                value = head_face_ghost(values[g, axis], value)
                # the face touches free water: its ghosts are no drier than the face itself
                face_head = values[g, axis] - 0.5 * (elevation[p] + elevation[m])
                if face_head > floor_head:
                    floor_head = face_head
        total_head[p] = value
        conductivity[p] = conductivity_of(max(value - elevation[p], floor_head), retention, conductivity_model,
                                          parameters, k_sat)


@parallel
def hydraulic_state(head, elevation, interior, retention, conductivity_model, parameters, saturated_conductivity,
                     porosity, unit_weight, bulk_modulus, total_head, conductivity, storage):
    for slot in prange(interior.shape[0]):
        i = interior[slot]
        total_head[i] = head[i] + elevation[i]
        conductivity[i] = conductivity_of(head[i], retention, conductivity_model, parameters, saturated_conductivity[i])
        storage[i] = storage_of(head[i], retention, parameters, porosity[i], unit_weight, bulk_modulus)


@parallel
def head_rates(total_head, conductivity, storage, interior, positions, volumes, indices, counts,
                smoothing_length, renormalisation, rate):
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    # one loop per dimension, the dimension a constant in each (as in sph.core.operators' drivers)
    if dim == 1:
        for slot in prange(interior.shape[0]):
            i = interior[slot]
            rate[i] = diffusion_at(1, i, total_head, conductivity, positions, volumes, indices, counts,
                                    smoothing_length, scale, renormalisation) / storage[i]
    elif dim == 2:
        for slot in prange(interior.shape[0]):
            i = interior[slot]
            rate[i] = diffusion_at(2, i, total_head, conductivity, positions, volumes, indices, counts,
                                    smoothing_length, scale, renormalisation) / storage[i]
    else:
        for slot in prange(interior.shape[0]):
            i = interior[slot]
            rate[i] = diffusion_at(3, i, total_head, conductivity, positions, volumes, indices, counts,
                                    smoothing_length, scale, renormalisation) / storage[i]


@serial
def boundary_pairs(is_ghost, positions, volumes, indices, counts, smoothing_length, next_to_ghosts):
    """The soil-ghost pairs of the face exchange and their weights, for a box whose particles do not move.

    Returns ``pairs`` (n_pairs, 2) int64, (soil particle i, ghost g), and ``weights`` (n_pairs,):
    -d / K_i * V_i V_g F_ig (m^(dim-1); times k_ig (H_g - H_i) it is the pair's inflow), with F_ig the pair
    factor of the gradient and K_i = -1/2 sum_j V_j r_ij^2 F_ij the normaliser of Eq. 73 (as in
    :func:`sph.core.operators.diffusion_at`). :func:`boundary_exchange` multiplies them by k_ig (H_g - H_i).
    Computed once: recomputing the normaliser over every neighbour of each particle next to a ghost would
    take about half of each step of a box whose particles are all next to ghosts (docs/decisions.md D44).
    """
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    inverse_h = 1.0 / smoothing_length
    total = 0
    for slot in range(next_to_ghosts.shape[0]):
        i = next_to_ghosts[slot]
        for s in range(counts[i]):
            if is_ghost[indices[i, s]]:
                total += 1
    pairs = np.zeros((total, 2), dtype=np.int64)
    weights = np.zeros(total)
    count = 0
    for slot in range(next_to_ghosts.shape[0]):
        i = next_to_ghosts[slot]
        normaliser = 0.0
        for s in range(counts[i]):
            j = indices[i, s]
            sx, sy, sz, r2 = separation(positions, i, j, dim)
            normaliser -= volumes[j] * r2 * scale * gradient_shape(np.sqrt(r2) * inverse_h)
        weight = volumes[i] * dim / (0.5 * normaliser) if normaliser > 0.0 else 0.0
        for s in range(counts[i]):
            j = indices[i, s]
            if is_ghost[j]:
                sx, sy, sz, r2 = separation(positions, i, j, dim)
                pairs[count, 0] = i
                pairs[count, 1] = j
                weights[count] = -weight * volumes[j] * scale * gradient_shape(np.sqrt(r2) * inverse_h)
                count += 1
    return pairs, weights


@serial
def boundary_exchange(total_head, conductivity, concentration, face_of_particle, pairs, weights, face_flux,
                       face_fines):
    """Volume rates (m^dim/s per unit of the missing dimensions) exchanged with each face's ghosts.

    The pair term of the Laplacian between soil particle i and ghost g,
    d / K_i * V_i V_g k_ig (H_g - H_i) F_ig, summed per face over the soil-ghost
    pairs of :func:`boundary_pairs`; the gradient correction of Eq. 73 is left
    out, so this is an estimate of the flux through each face.
    ``face_fines`` gets the same pair fluxes times the upwind concentration
    (the ghost's where water enters, the particle's where it leaves): the
    fluidised-fines volume carried in (pass zeros where there are no fines).
    """
    for f in range(face_flux.shape[0]):
        face_flux[f] = 0.0
        face_fines[f] = 0.0
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        k_ij = harmonic_mean(conductivity[i], conductivity[j])
        inflow = weights[p] * k_ij * (total_head[j] - total_head[i])
        face_flux[face_of_particle[j]] += inflow
        face_fines[face_of_particle[j]] += inflow * (concentration[j] if inflow > 0.0 else concentration[i])


@serial
def _stored_water(head, interior, volumes, porosity, retention, parameters, unit_weight, bulk_modulus):
    total = 0.0
    for slot in range(interior.shape[0]):
        i = interior[slot]
        total += volumes[i] * porosity[i] * saturation_of(head[i], retention, parameters) * pore_water_compression(
            head[i], unit_weight, bulk_modulus)
    return total


@serial
def first_head_outside(head, elevation, interior, low, high):
    """Slot of the first soil particle whose total head h + z (m) lies outside [low, high] or is not finite; -1
    if none."""
    for slot in range(interior.shape[0]):
        i = interior[slot]
        if not low <= head[i] + elevation[i] <= high:
            return slot
    return -1


@serial
def _advance(time_step, step_count, half_step, whole_step, rate, particles, neighbours, boundary, material, low,
             high):
    """step_count leap-frog steps of length time_step (s) of the pressure head h (m) at the half and the whole
    steps, ``half_step`` and ``whole_step`` (n,), ``rate`` (n,) its rate (m/s); the state in the groups
    :class:`SeepageParticles`, :class:`SeepageNeighbours`, :class:`SeepageBoundary` and
    :class:`SeepageMaterial`; ``boundary.face_volume`` accumulates the exchange with each face (m^dim per unit
    of the missing dimensions).

    Returns (steps, slot): step_count and -1, or, at the first step whose whole-step total head has a soil
    particle outside [low, high] (m) or not finite, that step's number within the call (1 .. step_count)
    and the particle's slot; the arrays then hold that step's predicted head."""
    (interior, _is_ghost, positions, volumes, elevation, porosity, saturated_conductivity, total_head, conductivity,
     storage) = particles
    indices, counts, smoothing_length, renormalisation = neighbours
    ghosts, mirror, codes, values, distances, pairs, weights, face_of_particle, face_volume = boundary
    retention, conductivity_model, parameters, unit_weight, bulk_modulus = material
    face_flux = np.zeros(face_volume.shape[0])
    face_fines = np.zeros(face_volume.shape[0])
    no_fines = np.zeros(total_head.shape[0])
    for done in range(step_count):
        for slot in range(interior.shape[0]):
            i = interior[slot]
            whole_step[i] = half_step[i] + 0.5 * time_step * rate[i]
        outside = first_head_outside(whole_step, elevation, interior, low, high)
        if outside >= 0:
            return done + 1, outside
        hydraulic_state(whole_step, elevation, interior, retention, conductivity_model, parameters,
                         saturated_conductivity, porosity, unit_weight, bulk_modulus, total_head, conductivity, storage)
        update_ghosts(total_head, conductivity, elevation, saturated_conductivity, ghosts, mirror, codes, values,
                       distances, retention, conductivity_model, parameters)
        head_rates(total_head, conductivity, storage, interior, positions, volumes, indices, counts,
                    smoothing_length, renormalisation, rate)
        boundary_exchange(total_head, conductivity, no_fines, face_of_particle, pairs, weights, face_flux,
                           face_fines)
        for f in range(face_volume.shape[0]):
            face_volume[f] += time_step * face_flux[f]
        for slot in range(interior.shape[0]):
            i = interior[slot]
            half_step[i] += time_step * rate[i]
    return step_count, -1


@parallel
def darcy_flux_all(total_head, conductivity, interior, positions, volumes, indices, counts, smoothing_length,
                   renormalisation, flux, gradient_norm):
    """Eq. 79 on rigid soil, q_i = -M_i^-1 sum_j k_ij V_j (H_j - H_i) grad_i W_ij (m/s), into flux[i], and
    |grad H|_i = |M_i^-1 sum_j V_j (H_j - H_i) grad_i W_ij| (-, the corrected gradient of Eq. 71) into
    gradient_norm[i], at the soil particles i = interior[slot]; k_ij the harmonic mean
    (:func:`sph.core.operators.harmonic_mean`). Per pair the gradient's weight w = V_j (H_j - H_i) F_ij is
    summed, and k_ij w for the flux. The one Darcy flux of the rigid solvers: the erosion's and
    :meth:`SeepageColumn.darcy_velocity`'s."""
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    inverse_h = 1.0 / smoothing_length
    for slot in prange(interior.shape[0]):
        i = interior[slot]
        qx = qy = qz = 0.0
        gx = gy = gz = 0.0
        for s in range(counts[i]):
            j = neighbour_at(indices, i, s)
            sx, sy, sz, r2 = separation(positions, i, j, dim)
            k_ij = harmonic_mean(conductivity[i], conductivity[j])
            w = volumes[j] * (total_head[j] - total_head[i]) * scale * gradient_shape(np.sqrt(r2) * inverse_h)
            gx += w * sx
            gy += w * sy
            gz += w * sz
            qx += k_ij * w * sx
            qy += k_ij * w * sy
            qz += k_ij * w * sz
        cx, cy, cz = apply_matrix(renormalisation, i, dim, qx, qy, qz)
        flux[i, 0] = -cx
        if dim > 1:
            flux[i, 1] = -cy
        if dim > 2:
            flux[i, 2] = -cz
        cx, cy, cz = apply_matrix(renormalisation, i, dim, gx, gy, gz)
        gradient_norm[i] = np.sqrt(cx * cx + cy * cy + cz * cz)


class SeepageColumn:
    """A rigid soil box with ghost boundaries, integrated by :meth:`iterate`.

    Parameters: ``lower``/``upper`` box corners (m), ``spacing`` dx (m),
    ``smoothing_length`` (m), ``model`` a :class:`sph.models.hydraulics.HydraulicModel`,
    ``porosity`` (-), ``fluid_bulk_modulus`` K_f (Pa), ``conditions`` a dict
    face -> :class:`sph.core.boundaries.FaceCondition`, ``initial_head`` a function
    of the positions ((n, dim) m) giving h (m); ``skin`` (m).
    """

    def __init__(self, lower, upper, spacing, smoothing_length, model, porosity, fluid_bulk_modulus, conditions,
                 initial_head, skin=0.0, fluid_density=WATER_DENSITY, gravity=GRAVITY):
        if not 0.0 < porosity < 1.0:
            raise ValueError(f"porosity = {porosity!r}: must lie in (0, 1)")
        if not fluid_bulk_modulus > 0.0:
            raise ValueError(f"fluid_bulk_modulus = {fluid_bulk_modulus!r}: must be positive (Pa)")
        lattice = box_with_ghosts(lower, upper, spacing, smoothing_length, skin, conditions)
        self.lattice = lattice
        self.smoothing_length = float(smoothing_length)
        self.model = model
        self.unit_weight = fluid_density * gravity
        self.bulk_modulus = float(fluid_bulk_modulus)
        positions = lattice.positions
        count, dim = positions.shape
        self.positions = positions
        self.volumes = lattice.volumes
        self.interior = np.flatnonzero(~lattice.is_ghost)
        self.elevation = positions[:, dim - 1].copy()
        self.porosity = np.full(count, float(porosity))
        self.saturated_conductivity = np.full(count, model.saturated_conductivity)
        self.neighbours = build_neighbour_list(positions, smoothing_length, skin)
        self.renormalisation = renormalisation_matrices(positions, self.volumes, self.neighbours, smoothing_length)
        indices, counts = self.neighbours.indices, self.neighbours.counts
        listed = np.arange(indices.shape[1])[None, :] < counts[:, None]
        has_ghost = (lattice.is_ghost[np.where(listed, indices, 0)] & listed).any(axis=1)
        self.next_to_ghosts = self.interior[has_ghost[self.interior]]
        self.boundary_pairs, self.boundary_weights = boundary_pairs(
            lattice.is_ghost, positions, self.volumes, indices, counts, smoothing_length, self.next_to_ghosts)
        self.face_of_particle = np.zeros(count, dtype=np.int64)
        self.face_of_particle[lattice.ghosts] = lattice.face_of_ghost
        self.head = np.zeros(count)
        self.head[self.interior] = np.asarray(initial_head(positions[self.interior]), dtype=np.float64)
        self.total_head = np.zeros(count)
        self.conductivity = np.zeros(count)
        self.storage = np.ones(count)
        self.rate = np.zeros(count)
        self.face_volume = np.zeros(len(lattice.face_names))
        self._state(self.head)
        self.initial_water = self.stored_water(self.head)
        #: (low, high) of the total head H (m) checked at every step (module docstring)
        self.total_head_bounds = self._total_head_bounds()

    # ------------------------------------------------------------------
    def _codes(self):
        return self.model.codes

    def _total_head_bounds(self):
        """The maximum principle's range of H (m) with its margin, or no bound with a flux face (module
        docstring)."""
        lattice = self.lattice
        if np.any(lattice.codes == FLUX):
            return -NO_BOUND, NO_BOUND
        heads = np.concatenate([self.total_head[self.interior], lattice.values[lattice.codes == HEAD]])
        low, high = float(heads.min()), float(heads.max())
        margin = max(high - low, HEAD_MARGIN_FLOOR)
        return low - margin, high + margin

    def total_head_bounds_reason(self):
        """Where :attr:`total_head_bounds` come from, for an error message."""
        if self.total_head_bounds[1] == NO_BOUND:
            return "a flux face: only finiteness"
        return "the maximum principle of Eq. 80 on rigid soil: the initial and face heads, widened by their range"

    # the state of the compiled loop as named groups; each holds the arrays themselves, so that the loop
    # updates this column's arrays in place
    def _particles(self):
        return SeepageParticles(self.interior, self.lattice.is_ghost, self.positions, self.volumes, self.elevation,
                                self.porosity, self.saturated_conductivity, self.total_head, self.conductivity,
                                self.storage)

    def _neighbours(self):
        return SeepageNeighbours(self.neighbours.indices, self.neighbours.counts, self.smoothing_length,
                                 self.renormalisation)

    def _boundary(self):
        lattice = self.lattice
        return SeepageBoundary(lattice.ghosts, lattice.mirror, lattice.codes, lattice.values, lattice.distances,
                               self.boundary_pairs, self.boundary_weights, self.face_of_particle, self.face_volume)

    def _material(self):
        retention, conductivity_model = self._codes()
        return SeepageMaterial(retention, conductivity_model, self.model.parameters, self.unit_weight,
                               self.bulk_modulus)

    def _state(self, head):
        retention, conductivity_model = self._codes()
        hydraulic_state(head, self.elevation, self.interior, retention, conductivity_model, self.model.parameters,
                         self.saturated_conductivity, self.porosity, self.unit_weight, self.bulk_modulus,
                         self.total_head, self.conductivity, self.storage)
        lattice = self.lattice
        update_ghosts(self.total_head, self.conductivity, self.elevation, self.saturated_conductivity,
                       lattice.ghosts, lattice.mirror, lattice.codes, lattice.values, lattice.distances,
                       retention, conductivity_model, self.model.parameters)

    def stored_water(self, head):
        """Water volume held by the soil particles (m^dim per unit of the missing dimensions)."""
        retention, _ = self._codes()
        return _stored_water(head, self.interior, self.volumes, self.porosity, retention, self.model.parameters,
                             self.unit_weight, self.bulk_modulus)

    def stable_time_step(self, head=None, courant=FLUID_COURANT):
        """Eq. 84 (sph.core.integrate.fluid_time_step) with the soil particles' current conductivity (s)."""
        head = self.head if head is None else head
        self._state(head)
        i = self.interior
        return fluid_time_step(self.smoothing_length, self.porosity[i], self.conductivity[i],
                               self.model.saturation_slope(head[i]), self.bulk_modulus, self.unit_weight, courant)

    def darcy_velocity(self, head):
        """Eq. 79 on rigid soil at the soil particles: (n_soil, dim) array (m/s)."""
        self._state(head)
        count, dim = self.positions.shape
        flux = np.zeros((count, dim))
        darcy_flux_all(self.total_head, self.conductivity, self.interior, self.positions, self.volumes,
                       self.neighbours.indices, self.neighbours.counts, self.smoothing_length,
                       self.renormalisation, flux, np.zeros(count))
        return flux[self.interior]

    def flux_face_mask(self):
        """(faces,) bool: the faces with a prescribed flux."""
        lattice = self.lattice
        mask = np.zeros(len(lattice.face_names), dtype=bool)
        faces = lattice.face_of_ghost
        is_flux = lattice.codes[np.arange(faces.size), faces // 2] == FLUX
        mask[faces[is_flux]] = True
        return mask

    def water_balance_error(self, duration):
        """(stored change - prescribed inflow - exchange through the other faces) / prescribed inflow.

        What entered through flux faces is taken as prescribed, so this also
        measures how well the ghost flux condition delivers it. Relative to the
        prescribed inflow, or absolute (m^dim) when nothing is prescribed.
        """
        stored = self.stored_water(self.head) - self.initial_water
        prescribed = self.prescribed_inflow(duration)
        others = float(self.face_volume[~self.flux_face_mask()].sum())
        error = stored - prescribed - others
        return error / prescribed if prescribed else error

    def prescribed_inflow(self, duration):
        """Volume that the flux faces prescribe over ``duration`` (s): sum of q * area * t (m^dim)."""
        total = 0.0
        lattice = self.lattice
        for axis in range(lattice.codes.shape[1]):
            for side in range(2):
                name = lattice.face_names[2 * axis + side]
                ghosts_of_face = (lattice.face_of_ghost == 2 * axis + side) & (lattice.codes[:, axis] == FLUX)
                if np.any(ghosts_of_face):
                    total += (lattice.values[ghosts_of_face, axis][0]
                              * lattice.face_area[lattice.face_names.index(name)] * duration)
        return total

    def flux_face_diagnostic(self):
        """For each flux face whose ghost heads are not finite (an outflow larger than the soil next to the
        face can conduct, see :func:`flux_jump`), a clause naming it, to append to an error; else ''."""
        clauses = ""
        lattice = self.lattice
        for axis in range(lattice.codes.shape[1]):
            for side in range(2):
                face = 2 * axis + side
                ghosts = (lattice.face_of_ghost == face) & (lattice.codes[:, axis] == FLUX)
                if np.any(ghosts & ~np.isfinite(self.total_head[lattice.ghosts])):
                    flux = float(lattice.values[ghosts, axis][0])
                    clauses += (f"; the flux {flux!r} m/s of face '{lattice.face_names[face]}' has no ghost head: "
                                f"an outflow larger than the soil next to the face can conduct")
        return clauses

    def iterate(self, time_step, output_steps, progress=None, check_every=None):
        """Yield ``(step, head)`` at each of ``output_steps`` (soil particles only; the array is reused).

        Stops with :class:`StabilityError` when ``time_step`` exceeds the bound
        of Eq. 84 at a check (every 1 % of the run), and with :class:`sph.core.integrate.OutOfBoundsError` (a
        FloatingPointError) at the first step whose total head leaves :attr:`total_head_bounds` or stops
        being finite.

        Each call counts its steps from 0 and starts the leap-frog from the
        current head. Nothing here depends on the time itself (the boundary
        conditions are constant), so a second call goes on from that state;
        only the leap-frog's start (a half step from the current rates) is
        repeated.
        """
        head = self.head
        self._state(head)
        head_rates(self.total_head, self.conductivity, self.storage, self.interior, self.positions, self.volumes,
                    self.neighbours.indices, self.neighbours.counts, self.smoothing_length, self.renormalisation,
                    self.rate)
        half_step = head + 0.5 * time_step * self.rate
        whole_step = head.copy()
        output_steps = np.asarray(output_steps, dtype=np.int64)
        last = int(output_steps[-1]) if output_steps.size else 0
        for step, todo in run_plan(output_steps, check_every):
            if todo == 0:
                current = head if step == 0 else whole_step
                self.head = current
                yield step, current[self.interior]
                continue
            check_stable_step(time_step, self.stable_time_step(whole_step), step)
            low, high = self.total_head_bounds
            done, outside = _advance(float(time_step), todo, half_step, whole_step, self.rate, self._particles(),
                                     self._neighbours(), self._boundary(), self._material(), low, high)
            if outside >= 0:
                i = self.interior[outside]
                raise out_of_bounds("total_head", outside, whole_step[i] + self.elevation[i], (low, high),
                                    step + done, (step + done) * time_step, "soil particle",
                                    self.total_head_bounds_reason(), self.flux_face_diagnostic())
            if progress is not None:
                progress(step + todo, last)

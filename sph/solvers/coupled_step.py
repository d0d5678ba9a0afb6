r"""The compiled time step of :mod:`sph.solvers.coupled`, in two neighbour passes per step.

One leap-frog step (Eqs. 81-82) of the equations listed in :mod:`sph.solvers.coupled`:

1. *rates*, per soil particle, from the positions and half-step velocities, in two loops over the
   neighbours (:func:`_rates_at`): the pair factors :math:`F_{ij} = \alpha_d/h^2\,(dW/dq)/q` (so that
   :math:`\nabla_i W_{ij} = F_{ij}(\mathbf{x}_i - \mathbf{x}_j)`), stored for the momentum pass; the
   renormalisation matrices :math:`M_i^{-1}` of Eq. 71 over the full support and over the kinematic support
   (traction ghosts left out); the velocity gradient (Eq. 71), the Laplacian :math:`\nabla\cdot(k\nabla H)`
   (Eq. 73) and the acceleration term of Eq. 80. Then, per particle, the Jaumann stress update (with a
   Drucker-Prager skeleton the trial stress of its corrector, :func:`_plastic_at`), porosity
   (Eq. 75), volume and head (Eq. 80), the hydraulic state and the carried stresses
   :math:`\mathbf{T}/\rho^2` of the momentum pass; the ghosts are refreshed. With erosion on, a pass of its
   own between the two (:mod:`sph.solvers.coupled_erosion`): Darcy flux, exchange rates, fines transport;
2. *momentum*, per soil particle: Eq. 34 or Eq. 77 with :math:`\mathbf{C}_{ij}`, drag, buoyancy and the
   damping of Eq. 86; then the kick and drift. In 1D and 2D, without artificial stress and with the damping on
   the absolute velocity, the pair loop has no branch and is vectorised (:func:`_plain_momentum_in`);
   otherwise :func:`_general_momentum_in` runs it.

Sums over a particle's neighbours are accumulated raw and the renormalisation applied once at the end
(:math:`\sum_j c_j \hat\nabla_i W_{ij} = M_i^{-1}\sum_j c_j\nabla_i W_{ij}`). Each particle writes only its
own entries, so the loops over particles run in parallel (``prange``); the ghosts, a few per cent of the
particles, are refreshed serially. Below :data:`PARALLEL_MINIMUM` soil particles the caller runs the step
on one thread, where thread launches would cost more than they save.

Memory: the pair factors add one float64 per stored neighbour slot (about 260 B per particle in 2D with
h = 1.3 dx), the carried stresses eight float64 per particle.
"""

from collections import namedtuple

import numpy as np

from sph.core.boundaries import HEAD, head_face_ghost
from sph.core.jit import inlined, parallel, prange, serial
from sph.core.kernels import gradient_shape, normalisation, value_shape
from sph.core.neighbours import neighbour_at
from sph.core.operators import (apply_matrix, corrected_laplacian, harmonic_mean, harmonic_ratio, pair_direction,
                                separation, store_inverse)
from sph.models.drucker_prager import INITIAL_FINES_ENTRY, MODEL_PARAMETER_COUNT, plastic_return
from sph.models.hydraulics import conductivity_of, saturation_of, storage_of
from sph.models.mechanics import (SOLID, artificial_stress_of, elastic_update, pair_viscosity, plane_elastic_update,
                                  stress_ratio_power)
from sph.solvers.coupled_erosion import (E_ACTIVE, E_REGULARISATION, EROSION_STEP, F_CONCENTRATION,
                                         fines_content_at, regularise_concentration)
from sph.solvers.erosion_settings import FRACTION_TOLERANCE

#: Below this many soil particles a step runs on one thread: parallel launches cost more than the work of a
#: 1D column of a few hundred particles (``python -m verification bench`` times the step per thread count).
PARALLEL_MINIMUM = 4000

#: Velocity components (m/s) and pressure heads (m) of smaller magnitude are set to zero where they are
#: updated. Ahead of a wave or seepage front the explicit scheme carries a numerical precursor whose
#: amplitude falls by a constant factor per neighbour spacing; without the cut its values reach subnormal
#: numbers, whose arithmetic is up to a hundred times slower (docs/decisions.md D38). 1e-150 keeps squares and
#: products of these fields normal.
NEGLIGIBLE_SPEED = 1.0e-150
NEGLIGIBLE_HEAD = 1.0e-150


@inlined
def _cut(value, negligible):
    """value, or zero where its magnitude is below ``negligible``; a NaN stays NaN.

    The test is ``abs(value) < negligible``, false for a NaN. Its converse, ``abs(value) >= negligible``, is
    false for a NaN too and would take a NaN head or velocity to zero, so that a run that had blown up went
    on with zeros past the finiteness check of :meth:`sph.solvers.coupled.CoupledColumn.iterate`.
    """
    return 0.0 if abs(value) < negligible else value


#: How a ghost's coordinate follows its mirror's: copied, reflected across a fixed face, or reflected across a
#: face that moves with the soil (a traction face, located from the two soil layers next to it).
COPY, REFLECT, MOVING_FACE = 0, 1, 2
#: Forms of the damping of Eq. 86: on the particle's velocity, or on its velocity relative to its neighbours.
ABSOLUTE_DAMPING, RELATIVE_DAMPING = 0, 1

# rows of the packed scalar parameters of the compiled loop
# (P_CLOCK: the time (s) at step 0 of the compiled loop's call, so that the load ramp and the erosion laws see
# the time since the column was built when a simulation runs in several calls)
# (P_SPEED_LIMIT (m/s), P_SATURATION_LOW, P_SATURATION_HIGH (-): the bounds of the per-step check,
# :func:`first_out_of_bounds`)
# (P_DIVERGENCE_LIMIT (-): 0 for the raw Eq. 72; else the largest eigenvalue of M^-1 with which a particle's
# kernel gradients are corrected, :func:`divergence_renormalisation_into`)
(P_LAMBDA, P_SHEAR, P_SOLID_DENSITY, P_FLUID_DENSITY, P_GRAVITY, P_BULK, P_DAMPING, P_LOAD, P_RAMP,
 P_VISCOSITY_ALPHA, P_VISCOSITY_BETA, P_SOUND, P_STRESS_EPSILON, P_STRESS_EXPONENT, P_SPACING, P_BODY,
 P_ELEVATION, P_INERTIAL, P_DAMPING_FORM, P_DAMPING_END, P_IMPLICIT_HEAD, P_CLOCK, P_PLASTIC, P_SPEED_LIMIT,
 P_SATURATION_LOW, P_SATURATION_HIGH, P_DIVERGENCE_LIMIT) = range(27)
#: From here on, with ``P_PLASTIC`` set, the Drucker-Prager parameters
#: (:attr:`sph.models.drucker_prager.DruckerPrager.vector`)
P_PLASTICITY = 27
PARAMETER_COUNT = P_PLASTICITY + MODEL_PARAMETER_COUNT

# columns of the per-particle carried state of the momentum pass
(C_XX, C_YY, C_XY, C_DENSITY, C_RXX, C_RYY, C_RXY, C_MASS) = range(8)
CARRIED_COUNT = 8

# The state of the compiled step, in named groups (namedtuples of arrays: numba types them field by field,
# reads a field by its name at compile time and caches functions that take them). Rows are particles
# (soil and ghosts, index i) unless said otherwise; SI units.

#: Per-particle fields. interior: the soil particles' indices (n_soil,); positions, velocity (m/s),
#: acceleration (m/s^2): (n, dim); stress: effective stress (n, 3, 3) (Pa, tension positive); head,
#: total_head (m); saturation (-), conductivity k (m/s), storage C_r (1/m), porosity (-), volumes (m^3),
#: kinematic_volumes (m^3, zero at traction ghosts), is_kinematic (bool), elevation (m),
#: saturated_conductivity k_sat (m/s), is_ghost (bool), plastic_strain (-).
StepFields = namedtuple("StepFields", [
    "interior", "positions", "velocity", "acceleration", "stress", "head", "total_head", "saturation",
    "conductivity", "storage", "porosity", "volumes", "kinematic_volumes", "is_kinematic", "elevation",
    "saturated_conductivity", "is_ghost", "plastic_strain"])

#: The neighbour list (indices, counts of :class:`sph.core.neighbours.NeighbourList`) and the pair factors
#: F_ij (1/m^(dim+2)) of the first pass, of the shape of ``indices``.
StepPairs = namedtuple("StepPairs", ["indices", "counts", "factors"])

#: Work arrays the passes hand to each other: carried (n, CARRIED_COUNT), the renormalisations M^-1 over
#: the full and the kinematic support (n, dim, dim), gradients (n_soil, 3, 3), head_rate (n_soil,) (1/s),
#: seepage_flux -k grad H (n_soil, dim) (m/s). divergence_renormalisation (n, dim, dim): the M^-1 of the
#: momentum pass's kernel gradient (M_i^-1 + M_j^-1) / 2 grad W (docs/decisions.md D68), either
#: ``full_renormalisation`` itself (its ghost rows filled from their mirrors, :func:`mirror_renormalisation`)
#: or identity matrices for the raw Eq. 72 the paper prints.
StepScratch = namedtuple("StepScratch", [
    "carried", "full_renormalisation", "kinematic_renormalisation", "gradients", "head_rate", "seepage_flux",
    "divergence_renormalisation"])

#: How each ghost follows its mirror (one row per ghost): ghosts, mirror (indices), position_mode,
#: position_value (m), anchors, the signs of velocity, acceleration and stress, traction_axis (-1: none),
#: the hydraulic codes and values of the faces (m for a head, m/s for a flux).
GhostRules = namedtuple("GhostRules", [
    "ghosts", "mirror", "position_mode", "position_value", "anchors", "velocity_sign", "acceleration_sign",
    "stress_sign", "traction_axis", "codes", "values"])

#: The material: parameters (the P_ rows above), the retention and conductivity model codes and the
#: hydraulic model's parameter vector (:class:`sph.models.hydraulics.HydraulicModel`).
StepMaterial = namedtuple("StepMaterial", ["parameters", "retention", "conductivity_model", "hydraulic"])

#: The dense implicit head of :mod:`sph.solvers.coupled_implicit`: the inverse of its matrix (n_soil, n_soil),
#: the coupling G in CSR form (n_soil dim rows), the storage C_r (1/m) at the factorisation, the smallest ratio
#: C_r / C_r,f the inverse may serve, and two (n_soil,) work arrays.
ImplicitMatrices = namedtuple("ImplicitMatrices", [
    "inverse", "coupling_pointers", "coupling_columns", "coupling_entries", "factorised_storage",
    "storage_floor", "divergence", "change"])


@serial
def refresh_ghosts(fields, rules, material, load):
    """Set every ghost from its mirror (:class:`GhostRules`): position, kinematics, head, hydraulic state and
    effective stress; ``load`` q (Pa) on the traction faces."""
    positions, velocity, acceleration, stress = fields.positions, fields.velocity, fields.acceleration, fields.stress
    head, total_head, saturation, conductivity = fields.head, fields.total_head, fields.saturation, fields.conductivity
    porosity, volumes, kinematic_volumes = fields.porosity, fields.volumes, fields.kinematic_volumes
    is_kinematic, elevation, saturated_conductivity = (fields.is_kinematic, fields.elevation,
                                                       fields.saturated_conductivity)
    ghosts, mirror, position_mode, position_value, anchors = (rules.ghosts, rules.mirror, rules.position_mode,
                                                              rules.position_value, rules.anchors)
    velocity_sign, acceleration_sign, stress_sign = rules.velocity_sign, rules.acceleration_sign, rules.stress_sign
    traction_axis, codes, values = rules.traction_axis, rules.codes, rules.values
    parameters, retention, conductivity_model, hydraulic = material
    unit_weight = parameters[P_FLUID_DENSITY] * parameters[P_GRAVITY]
    elevation_factor = parameters[P_ELEVATION]
    dim = positions.shape[1]
    for g in range(ghosts.shape[0]):
        p = ghosts[g]
        m = mirror[g]
        for a in range(dim):
            mode = position_mode[g, a]
            if mode == COPY:
                positions[p, a] = positions[m, a]
            elif mode == REFLECT:
                positions[p, a] = 2.0 * position_value[g, a] - positions[m, a]
            else:
                # a traction face moves with the soil: reflect about it, half the current spacing of the two
                # soil layers next to it beyond the outer one (a fixed offset from the mirror would keep the ghost
                # layer at the initial spacing, and a strained column's support would lose its symmetry there;
                # docs/findings.md F23)
                outer = positions[anchors[g, a, 0], a]
                face = outer + 0.5 * (outer - positions[anchors[g, a, 1], a])
                positions[p, a] = 2.0 * face - positions[m, a]
            velocity[p, a] = velocity_sign[g, a] * velocity[m, a]
            acceleration[p, a] = acceleration_sign[g, a] * acceleration[m, a]
        elevation[p] = elevation_factor * positions[p, dim - 1]
        value = total_head[m]
        for a in range(dim):
            if codes[g, a] == HEAD:
                value = head_face_ghost(values[g, a], value)
        total_head[p] = value
        head[p] = value - elevation[p]
        saturation[p] = saturation_of(head[p], retention, hydraulic)
        saturated_conductivity[p] = saturated_conductivity[m]
        conductivity[p] = conductivity_of(head[p], retention, conductivity_model, hydraulic,
                                          saturated_conductivity[p])
        porosity[p] = porosity[m]
        volumes[p] = volumes[m]
        kinematic_volumes[p] = volumes[p] if is_kinematic[p] else 0.0
        for a in range(3):
            for b in range(3):
                stress[p, a, b] = stress_sign[g, a, b] * stress[m, a, b]
        t = traction_axis[g]
        if t >= 0:
            # total normal stress -q: sigma' = sigma + S_r p (Eq. 11)
            stress[p, t, t] = -load + saturation[p] * unit_weight * head[p]


@serial
def mirror_renormalisation(rules, full):
    """full[g] <- the full-support M^-1 of each ghost g: its mirror's, reflected across the faces the ghost lies
    beyond (M^ab changes sign with each reflected axis among a, b). A ghost stands for its mirror's image, so
    that the pair (M_i^-1 + M_j^-1) / 2 across a face is the mirror image of the pair inside."""
    ghosts, mirror, position_mode = rules.ghosts, rules.mirror, rules.position_mode
    dim = full.shape[1]
    for g in range(ghosts.shape[0]):
        p = ghosts[g]
        m = mirror[g]
        for a in range(dim):
            sign_a = 1.0 if position_mode[g, a] == COPY else -1.0
            for b in range(dim):
                sign_b = 1.0 if position_mode[g, b] == COPY else -1.0
                full[p, a, b] = sign_a * sign_b * full[m, a, b]


@parallel
def divergence_renormalisation_into(full, limit, out):
    """out[p] <- the M^-1 of the momentum pass's kernel gradient for every particle p (soil and ghosts, after
    :func:`mirror_renormalisation`): full[p] where its largest eigenvalue is at most ``limit``, else the
    identity. A particle near a free surface, its support truncated, has an M^-1 far above 1 along the normal
    (about 2 in the outer layer); corrected there, the symmetric sum of a uniform stress is not zero
    (docs/findings.md F34) and a 2D free surface goes unstable. ``limit`` <= 0: out is left as it is (the
    identities of the raw Eq. 72). The largest eigenvalue: exact in 1D and 2D, Gershgorin's bound in 3D."""
    if limit <= 0.0:
        return
    dim = full.shape[1]
    for p in prange(full.shape[0]):
        if dim == 1:
            largest = full[p, 0, 0]
        elif dim == 2:
            half_trace = 0.5 * (full[p, 0, 0] + full[p, 1, 1])
            half_difference = 0.5 * (full[p, 0, 0] - full[p, 1, 1])
            largest = half_trace + np.sqrt(half_difference * half_difference + full[p, 0, 1] * full[p, 0, 1])
        else:
            largest = 0.0
            for a in range(dim):
                row = 0.0
                for b in range(dim):
                    row += abs(full[p, a, b])
                largest = max(largest, row)
        keep = largest <= limit
        for a in range(dim):
            for b in range(dim):
                out[p, a, b] = full[p, a, b] if keep else (1.0 if a == b else 0.0)


@inlined
def _store_row(matrices, slot, row, values, dim):
    for b in range(dim):
        matrices[slot, row, b] = values[b]


@inlined
def _row(values, i, dim):
    """values[i, :dim], padded with zeros to three components."""
    return values[i, 0], values[i, 1] if dim > 1 else 0.0, values[i, 2] if dim > 2 else 0.0


@inlined
def _rates_at(dim, i, positions, velocity, acceleration, total_head, conductivity, volumes, kinematic_volumes,
              indices, counts, inverse_h, scale, factors, full, kinematic, gravity, with_inertia, separate,
              gradients, flux, slot):
    """Pass 1 for particle i (``slot`` in ``interior``): returns (div(k grad H)_i, inertial term) in 1/s, and
    writes flux[slot, :dim] <- -k grad H (m/s), the Darcy flux of Eq. 79 without its inertial part (the
    gradient of Eq. 71 with the pair conductivities k_ij of the Laplacian), for the erosion pass.

    Two loops over the neighbours. The first, on the kinematics: the pair factors factors[i, pair] <- F_ij,
    the renormalisations full[i] <- M_i^-1 over the full support and kinematic[i] <- M_i^-1 over the
    kinematic support (traction ghosts have zero kinematic volume), and the raw sums of
    gradients[slot] (3, 3) <- L_i = M_k^-1-corrected sum_j V^k_j (v_j - v_i) (x) grad W (Eq. 71, kinematic
    support). The second, on the seepage, reads F_ij back: div(k grad H) by Eq. 73 as
    :func:`sph.core.operators.diffusion_at`, and the inertial term sum_j V_j k_ij / g (a_j - a_i) . grad-hat W_ij of
    Eq. 80 (zero unless ``with_inertia``). Each sum is linear in M^-1, so M^-1 is applied once after the loops:
    sum_j c_j (a_j - a_i) . M^-1 s_ij = sum_ab M^-1_ab sum_j c_j (a_j - a_i)_a s_ij_b.

    ``separate``: the kinematic support differs from the full one (a traction ghost among the neighbours).
    Without it the kinematic sums are the full ones and are not summed a second time.

    Two loops, so that the sums of each (9 and 7 in 2D) fit in the 16 vector registers; the second loads the
    neighbours' positions and volumes again, from the first level of cache (docs/decisions.md D50). A branch on
    ``separate`` inside the loop over particles keeps numba from vectorising the neighbour loop, so the caller
    runs one loop over particles per copy: the plain ones in the step, the ones next to a traction ghost in
    :func:`_near_rates_in` (with the inertial switch a variable there, docs/decisions.md D53).

    The gradient is written through (``gradients``, ``slot``), not a view ``gradients[slot]``: a view
    argument keeps numba from vectorising the neighbour loop.
    """
    m00 = m01 = m02 = m11 = m12 = m22 = 0.0  # M over the full support
    n00 = n01 = n02 = n11 = n12 = n22 = 0.0  # M over the kinematic support
    g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0
    mx = my = mz = 0.0
    # particle i's values are read once, before the loop: read inside it, next to the store of the factors,
    # they keep the loop from being vectorised
    xi, yi, zi = _row(positions, i, dim)
    vxi, vyi, vzi = _row(velocity, i, dim)
    for pair in range(counts[i]):
        j = neighbour_at(indices, i, pair)
        sx = xi - positions[j, 0]
        sy = yi - positions[j, 1] if dim > 1 else 0.0
        sz = zi - positions[j, 2] if dim > 2 else 0.0
        r2 = sx * sx + sy * sy + sz * sz
        factor = scale * gradient_shape(np.sqrt(r2) * inverse_h)
        factors[i, pair] = factor
        # grad_i W = F s and x_ji = -s: M^ab = -V F s^a s^b. The components beyond ``dim`` are left out by
        # tests on the constant ``dim``: their products with sz = 0 are not folded away (fast-math without
        # nnan), and their sums took vector registers of their own
        full_weight = volumes[j] * factor
        m00 -= full_weight * sx * sx
        mx += full_weight * sx
        if dim > 1:
            m01 -= full_weight * sx * sy
            m11 -= full_weight * sy * sy
            my += full_weight * sy
        if dim > 2:
            m02 -= full_weight * sx * sz
            m12 -= full_weight * sy * sz
            m22 -= full_weight * sz * sz
            mz += full_weight * sz
        w = full_weight
        if separate:
            w = kinematic_volumes[j] * factor
            n00 -= w * sx * sx
            if dim > 1:
                n01 -= w * sx * sy
                n11 -= w * sy * sy
            if dim > 2:
                n02 -= w * sx * sz
                n12 -= w * sy * sz
                n22 -= w * sz * sz
        # velocity gradient, raw
        dvx = velocity[j, 0] - vxi
        g00 += w * dvx * sx
        if dim > 1:
            dvy = velocity[j, 1] - vyi
            g01 += w * dvx * sy
            g10 += w * dvy * sx
            g11 += w * dvy * sy
        if dim > 2:
            dvz = velocity[j, 2] - vzi
            g02 += w * dvx * sz
            g12 += w * dvy * sz
            g20 += w * dvz * sx
            g21 += w * dvz * sy
            g22 += w * dvz * sz
    if not separate:
        n00, n01, n02, n11, n12, n22 = m00, m01, m02, m11, m12, m22
    pair_sum = 0.0
    dx = dy = dz = 0.0
    q00 = q01 = q02 = q10 = q11 = q12 = q20 = q21 = q22 = 0.0
    k_i = conductivity[i]
    head_i = total_head[i]
    axi, ayi, azi = _row(acceleration, i, dim)
    for pair in range(counts[i]):
        j = neighbour_at(indices, i, pair)
        sx = xi - positions[j, 0]
        sy = yi - positions[j, 1] if dim > 1 else 0.0
        sz = zi - positions[j, 2] if dim > 2 else 0.0
        k_ij = harmonic_mean(k_i, conductivity[j])
        # Laplacian of Eq. 73: x_ji . grad_i W / |x_ji|^2 = -F
        c = volumes[j] * factors[i, pair] * k_ij
        weighted = c * (total_head[j] - head_i)
        pair_sum -= weighted
        dx += weighted * sx
        if dim > 1:
            dy += weighted * sy
        if dim > 2:
            dz += weighted * sz
        if with_inertia:
            ax = c * (acceleration[j, 0] - axi)
            q00 += ax * sx
            if dim > 1:
                ay = c * (acceleration[j, 1] - ayi)
                q01 += ax * sy
                q10 += ay * sx
                q11 += ay * sy
            if dim > 2:
                az = c * (acceleration[j, 2] - azi)
                q02 += ax * sz
                q12 += ay * sz
                q20 += az * sx
                q21 += az * sy
                q22 += az * sz
    # -sum_j V_j F_ij |x_ij|^2 of Eq. 73 is the trace of M: not summed a second time
    normaliser = m00 + m11 + m22
    store_inverse(full, i, dim, m00, m01, m02, m11, m12, m22)
    store_inverse(kinematic, i, dim, n00, n01, n02, n11, n12, n22)
    for a in range(3):
        for b in range(3):
            gradients[slot, a, b] = 0.0
    _store_row(gradients, slot, 0, apply_matrix(kinematic, i, dim, g00, g01, g02), dim)
    if dim > 1:
        _store_row(gradients, slot, 1, apply_matrix(kinematic, i, dim, g10, g11, g12), dim)
    if dim > 2:
        _store_row(gradients, slot, 2, apply_matrix(kinematic, i, dim, g20, g21, g22), dim)
    # M^-1 sum_j V_j k_ij (H_j - H_i) grad W_ij, k grad H of Eq. 71 with the pair conductivities
    cx, cy, cz = apply_matrix(full, i, dim, dx, dy, dz)
    flux[slot, 0] = -cx
    if dim > 1:
        flux[slot, 1] = -cy
    if dim > 2:
        flux[slot, 2] = -cz
    seepage = corrected_laplacian(dim, pair_sum, cx * mx + cy * my + cz * mz, normaliser)
    inertial = 0.0
    if with_inertia:
        inertial = full[i, 0, 0] * q00
        if dim > 1:
            inertial += full[i, 0, 1] * q01 + full[i, 1, 0] * q10 + full[i, 1, 1] * q11
        if dim > 2:
            inertial += (full[i, 0, 2] * q02 + full[i, 1, 2] * q12 + full[i, 2, 0] * q20 + full[i, 2, 1] * q21
                         + full[i, 2, 2] * q22)
    return seepage, inertial / gravity


@inlined
def _store_head_rate(slot, i, seepage, inertial, inertial_factor, implicit, saturation, storage, gradients, head_rate):
    """head_rate[slot] <- dh/dt (m/s) of Eq. 80 from pass 1's sums, or with ``implicit`` its explicit part
    div(k grad H) + inertial term (1/s)."""
    if implicit:
        head_rate[slot] = seepage + inertial_factor * inertial
    else:
        divergence = gradients[slot, 0, 0] + gradients[slot, 1, 1] + gradients[slot, 2, 2]
        head_rate[slot] = (seepage + inertial_factor * inertial - saturation[i] * divergence) / storage[i]


@inlined
def _head_rate_into(dim, slot, interior, positions, velocity, acceleration, total_head, conductivity, saturation,
                    storage, volumes, kinematic_volumes, indices, counts, inverse_h, scale, factors, full, kinematic,
                    gravity, inertial_factor, implicit, with_inertia, gradients, head_rate, flux):
    """Pass 1 for soil particle ``slot`` whose kinematic support is its full support (:func:`_rates_at`), then
    its head rate (:func:`_store_head_rate`)."""
    i = interior[slot]
    # the inertial switch as a constant in each copy of the pass
    if with_inertia:
        seepage, inertial = _rates_at(dim, i, positions, velocity, acceleration, total_head, conductivity, volumes,
                                      kinematic_volumes, indices, counts, inverse_h, scale, factors, full, kinematic,
                                      gravity, True, False, gradients, flux, slot)
    else:
        seepage, inertial = _rates_at(dim, i, positions, velocity, acceleration, total_head, conductivity, volumes,
                                      kinematic_volumes, indices, counts, inverse_h, scale, factors, full, kinematic,
                                      gravity, False, False, gradients, flux, slot)
    _store_head_rate(slot, i, seepage, inertial, inertial_factor, implicit, saturation, storage, gradients, head_rate)


# Inside a parallel loop numba loses the writes into an array read from a namedtuple's attribute (numba issues
# 5872, 7135, 10338, open in 0.68.1; docs/findings.md F30): the per-particle kernels called in the step's
# parallel loops take the arrays themselves, unpacked from the groups before the loop.
@inlined
def _rate_arrays(state, pairs, scratch):
    """The arrays pass 1 reads and writes, from the :class:`StepFields`, :class:`StepPairs` and
    :class:`StepScratch`, in the order of :func:`_head_rate_into`: interior, positions, velocity, acceleration,
    total_head, conductivity, saturation, storage, volumes, kinematic_volumes, indices, counts, factors, full,
    kinematic, gradients, head_rate, flux."""
    return (state.interior, state.positions, state.velocity, state.acceleration, state.total_head, state.conductivity,
            state.saturation, state.storage, state.volumes, state.kinematic_volumes, pairs.indices, pairs.counts,
            pairs.factors, scratch.full_renormalisation, scratch.kinematic_renormalisation, scratch.gradients,
            scratch.head_rate, scratch.seepage_flux)


def _plain_rates_in(dim):
    """Pass 1 for the soil particles whose kinematic support is their full support (``slots`` of
    ``interior``), compiled for ``dim`` dimensions: one vectorised copy of :func:`_rates_at` per value of the
    inertial switch. The step runs the same loop inlined; this copy is for
    :func:`verification.bench.run_coupled_pass_benchmark`, which times the pass alone (numba compiles it only
    when it is first called)."""

    @parallel
    def plain_rates(slots, state, pairs, scratch, inverse_h, scale, gravity, inertial_factor, implicit):
        with_inertia = inertial_factor != 0.0
        (interior, positions, velocity, acceleration, total_head, conductivity, saturation, storage, volumes,
         kinematic_volumes, indices, counts, factors, full, kinematic, gradients, head_rate, flux) = _rate_arrays(
            state, pairs, scratch)
        for k in prange(slots.shape[0]):
            _head_rate_into(dim, slots[k], interior, positions, velocity, acceleration, total_head, conductivity,
                            saturation, storage, volumes, kinematic_volumes, indices, counts, inverse_h, scale,
                            factors, full, kinematic, gravity, inertial_factor, implicit, with_inertia, gradients,
                            head_rate, flux)

    return plain_rates


#: :func:`_plain_rates_in` for 1, 2 and 3 dimensions, indexed by the dimension (entry 0 unused).
PLAIN_RATES = (None, _plain_rates_in(1), _plain_rates_in(2), _plain_rates_in(3))


def _near_rates_in(dim):
    """Pass 1 for the soil particles next to a traction ghost, compiled for ``dim`` dimensions.

    A function of its own, not inlined into the step, with one copy of :func:`_rates_at` whose inertial switch
    is a variable: these particles are a layer along the loaded face (1 % of the 200 x 200 benchmark box),
    whose loop need not be vectorised, and two inlined copies would make the step's compilation longer
    (docs/decisions.md D53).
    """

    @serial
    def near_rates(near_slots, state, pairs, scratch, inverse_h, scale, gravity, inertial_factor, implicit):
        with_inertia = inertial_factor != 0.0
        (interior, positions, velocity, acceleration, total_head, conductivity, saturation, storage, volumes,
         kinematic_volumes, indices, counts, factors, full, kinematic, gradients, head_rate, flux) = _rate_arrays(
            state, pairs, scratch)
        for k in range(near_slots.shape[0]):
            slot = near_slots[k]
            i = interior[slot]
            seepage, inertial = _rates_at(dim, i, positions, velocity, acceleration, total_head, conductivity,
                                          volumes, kinematic_volumes, indices, counts, inverse_h, scale, factors,
                                          full, kinematic, gravity, with_inertia, True, gradients, flux, slot)
            _store_head_rate(slot, i, seepage, inertial, inertial_factor, implicit, saturation, storage, gradients,
                             head_rate)

    return near_rates


#: :func:`_near_rates_in` for 1, 2 and 3 dimensions, indexed by the dimension (entry 0 unused).
NEAR_RATES = (None, _near_rates_in(1), _near_rates_in(2), _near_rates_in(3))


@serial
def kinematic_support_split(interior, is_kinematic, indices, counts):
    """(plain, near): the slots of ``interior`` whose neighbours are all kinematic (their kinematic support is
    their full support), and the slots with a traction ghost (``is_kinematic`` false) among their neighbours;
    each in increasing order, int64."""
    near = np.zeros(interior.shape[0], dtype=np.bool_)
    for slot in range(interior.shape[0]):
        i = interior[slot]
        for pair in range(counts[i]):
            if not is_kinematic[neighbour_at(indices, i, pair)]:
                near[slot] = True
                break
    near_count = 0
    for slot in range(near.shape[0]):
        if near[slot]:
            near_count += 1
    plain_slots = np.empty(near.shape[0] - near_count, dtype=np.int64)
    near_slots = np.empty(near_count, dtype=np.int64)
    p = q = 0
    for slot in range(near.shape[0]):
        if near[slot]:
            near_slots[q] = slot
            q += 1
        else:
            plain_slots[p] = slot
            p += 1
    return plain_slots, near_slots


@inlined
def _state_update_at(slot, i, time_step, implicit, momentum, stress, head, total_head, saturation, conductivity,
                     storage, porosity, volumes, kinematic_volumes, elevation, gradients, head_rate, parameters,
                     retention, conductivity_model, hydraulic, saturated_conductivity, unit_weight, bulk, dim,
                     carried):
    """After the stress update of soil particle i: porosity (Eq. 75), volume, head (Eq. 80) and hydraulic state
    (unless ``implicit``), and the carried stresses of the momentum pass."""
    divergence = gradients[slot, 0, 0] + gradients[slot, 1, 1] + gradients[slot, 2, 2]
    # dV/dt = V div v and Eq. 75 in the form that keeps the solid volume (1 - phi) V of the step exactly:
    # phi += dt (1 - phi) div v / (1 + dt div v), Eq. 75 to first order (the plain update lost O(dt^2) a step)
    volume = volumes[i]
    volumes[i] = volume + time_step * volume * divergence
    porosity[i] = 1.0 - (1.0 - porosity[i]) * volume / volumes[i]
    kinematic_volumes[i] = volumes[i]
    if not implicit:
        head[i] = _cut(head[i] + time_step * head_rate[slot], NEGLIGIBLE_HEAD)
        total_head[i] = head[i] + elevation[i]
        saturation[i] = saturation_of(head[i], retention, hydraulic)
        conductivity[i] = conductivity_of(head[i], retention, conductivity_model, hydraulic,
                                          saturated_conductivity[i])
        storage[i] = storage_of(head[i], retention, hydraulic, porosity[i], unit_weight, bulk)
    _carried_at(i, momentum, stress, head, saturation, porosity, volumes, parameters, dim, carried)


@serial
def _plastic_at(i, stress, head, volumes, porosity, erosion_active, erosion_fields, unit_weight, parameters,
                plastic_strain):
    """The Drucker-Prager corrector of :func:`sph.models.drucker_prager.plastic_return` on the elastic trial stress[i]
    (Pa) of soil particle i, at the suction p_s = -gamma_f h (Pa, pore air at zero, Sec. 2.5) and the fines
    content of the particle (Eq. 2 from the coarse-grain volume with erosion; the model's f_c0 without, so
    the strength is the uneroded peak); ``plastic_strain[i]`` (-) accumulates."""
    model = parameters[P_PLASTICITY:]
    if erosion_active:
        fines = fines_content_at(erosion_fields, i, volumes, porosity)
    else:
        fines = model[INITIAL_FINES_ENTRY]
    _, accumulated = plastic_return(stress[i], plastic_strain[i], -unit_weight * head[i], fines, model)
    plastic_strain[i] = accumulated


@inlined
def _carried_at(p, momentum, stress, head, saturation, porosity, volumes, parameters, dim, carried):
    """Per particle p: density (kg/m^3) and mass (kg) of the momentum equation, carried stress T/rho^2, R of C_ij."""
    solid_density = parameters[P_SOLID_DENSITY]
    fluid_density = parameters[P_FLUID_DENSITY]
    pressure = fluid_density * parameters[P_GRAVITY] * head[p]
    if momentum == SOLID:
        density = (1.0 - porosity[p]) * solid_density
        share = (1.0 - porosity[p]) * saturation[p]
    else:
        density = (1.0 - porosity[p]) * solid_density + porosity[p] * saturation[p] * fluid_density
        share = saturation[p]
    inverse = 1.0 / (density * density)
    carried[p, C_DENSITY] = density
    carried[p, C_MASS] = density * volumes[p]
    carried[p, C_XX] = (stress[p, 0, 0] - share * pressure) * inverse
    carried[p, C_YY] = (stress[p, 1, 1] - share * pressure) * inverse
    carried[p, C_XY] = stress[p, 0, 1] * inverse
    rxx, ryy, rxy = artificial_stress_of(stress[p], density, dim, parameters[P_STRESS_EPSILON])
    carried[p, C_RXX] = rxx
    carried[p, C_RYY] = ryy
    carried[p, C_RXY] = rxy


@inlined
def _momentum_at(dim, solid, plain, i, positions, velocity, acceleration, head, total_head, saturation,
                 conductivity, porosity, volumes, is_kinematic, indices, counts, factors, carried, correction,
                 smoothing_length, parameters, gradients, slot):
    """Pass 2 for soil particle i: acceleration (m/s^2) into gradients[slot, 0, :dim] by Eq. 34 or 77, C_ij, damping.

    Every kernel gradient of the pass, in the stress divergence (Eq. 72), the drag and the buoyancy, is
    (correction[i] + correction[j]) / 2 grad W (:func:`sph.core.operators.pair_direction`), ``correction`` the
    ``divergence_renormalisation`` of :class:`StepScratch`.

    ``solid``: Eq. 77 (drag and buoyancy) instead of Eq. 34. ``plain``: no artificial stress and the damping on
    the absolute velocity, which leaves the pair loop without a branch, so numba vectorises it. With
    ``plain`` and ``solid`` constants (as in :func:`_step_in`) the pass takes the same time whatever the
    velocities, where a branched loop slows down as they turn random (docs/decisions.md D39). Otherwise
    (:func:`_general_momentum_in`) the artificial stress, the relative damping and the viscosity are computed
    only where they are switched on.
    (``gradients``, ``slot``) rather than a view, as in :func:`_rates_at`.
    """
    inverse_h = 1.0 / smoothing_length
    fluid_density = parameters[P_FLUID_DENSITY]
    gravity = parameters[P_GRAVITY]
    alpha = parameters[P_VISCOSITY_ALPHA]
    beta = parameters[P_VISCOSITY_BETA]
    # in the plain loop the viscosity is always evaluated: with alpha = beta = 0 it is zero
    with_viscosity = plain or alpha > 0.0 or beta > 0.0
    sound = parameters[P_SOUND]
    epsilon = parameters[P_STRESS_EPSILON]
    with_artificial_stress = not plain and epsilon > 0.0
    exponent = parameters[P_STRESS_EXPONENT]
    spacing = parameters[P_SPACING]
    relative = not plain and parameters[P_DAMPING] > 0.0 and parameters[P_DAMPING_FORM] == RELATIVE_DAMPING
    density_i = carried[i, C_DENSITY]
    txx_i = carried[i, C_XX]
    tyy_i = carried[i, C_YY]
    txy_i = carried[i, C_XY]
    rxx_i = carried[i, C_RXX]
    ryy_i = carried[i, C_RYY]
    rxy_i = carried[i, C_RXY]
    fluid_i = porosity[i] * saturation[i]
    k_i = conductivity[i]
    head_i = total_head[i]
    fx = fy = 0.0
    gx = gy = gz = 0.0  # sum V_j (k_ij / k_i) (H_j - H_i) grad W, for q_f of Eq. 79
    nx = ny = nz = 0.0  # sum V_j (n_f,j - n_f,i) grad W, the buoyancy
    weight_sum = volumes[i] * value_shape(0.0)
    mean_x = weight_sum * velocity[i, 0]
    mean_y = weight_sum * velocity[i, 1] if dim > 1 else 0.0
    for pair in range(counts[i]):
        j = neighbour_at(indices, i, pair)
        rx, ry, rz, r2 = separation(positions, i, j, dim)
        # the corrected direction of the pair's kernel gradient, grad W = F (sx, sy, sz)
        sx, sy, sz = pair_direction(correction, i, j, dim, rx, ry, rz)
        factor = factors[i, pair]
        mass_factor = carried[j, C_MASS] * factor
        viscous = 0.0
        if with_viscosity:
            density_j = carried[j, C_DENSITY]
            vx = velocity[i, 0] - velocity[j, 0]
            vy = velocity[i, 1] - velocity[j, 1] if dim > 1 else 0.0
            viscous = pair_viscosity(vx, vy, rx, ry, r2, smoothing_length, sound, 0.5 * (density_i + density_j),
                                     alpha, beta)
        # components of (T_i / rho_i^2 + T_j / rho_j^2 - Pi I + f^n (R_i + R_j)) . grad W, T the carried stress;
        # the R terms only with the artificial stress on (their loads skipped without it)
        txx = txx_i + carried[j, C_XX] - viscous
        tyy = tyy_i + carried[j, C_YY] - viscous if dim > 1 else 0.0
        txy = txy_i + carried[j, C_XY] if dim > 1 else 0.0
        if with_artificial_stress:
            power = stress_ratio_power(np.sqrt(r2), smoothing_length, spacing, exponent)
            txx += power * (rxx_i + carried[j, C_RXX])
            if dim > 1:
                tyy += power * (ryy_i + carried[j, C_RYY])
                txy += power * (rxy_i + carried[j, C_RXY])
        if dim == 1:
            fx += mass_factor * txx * sx
        else:
            fx += mass_factor * (txx * sx + txy * sy)
            fy += mass_factor * (txy * sx + tyy * sy)
        if solid:
            w = volumes[j] * factor
            ratio = harmonic_ratio(k_i, conductivity[j])  # k_ij / k_i
            head_term = ratio * (total_head[j] - head_i) * w
            fluid_term = (porosity[j] * saturation[j] - fluid_i) * w
            gx += head_term * sx
            nx += fluid_term * sx
            if dim > 1:
                gy += head_term * sy
                ny += fluid_term * sy
            if dim > 2:
                gz += head_term * sz
                nz += fluid_term * sz
        if relative and is_kinematic[j]:
            w = volumes[j] * value_shape(np.sqrt(r2) * inverse_h)
            weight_sum += w
            mean_x += w * velocity[j, 0]
            if dim > 1:
                mean_y += w * velocity[j, 1]
    gradients[slot, 0, 0] = fx
    if dim > 1:
        gradients[slot, 0, 1] = fy
    if dim > 2:
        gradients[slot, 0, 2] = 0.0
    if solid:
        # drag (rho_f-bar g / (rho_s-bar k)) q_f with q_f of Eq. 79, and the buoyancy -p grad n_f / rho_s-bar.
        # Their gradients take the kernel gradient of the stress divergence, (M_i^-1 + M_j^-1) / 2 grad W, not
        # M_i^-1 grad W as Eqs. 71, 77 and 79 print: on a lattice the two differ where M varies, at the faces,
        # and split between them a fraction phi of the pore-pressure gradient was left unbalanced (with the raw
        # divergence, phi eps at every spacing: the consolidation column's pore pressure stayed 0.4 % of the load
        # off Terzaghi's series, docs/findings.md F26)
        drag = fluid_i * fluid_density * gravity / density_i
        buoyancy = fluid_density * gravity * head[i] / density_i
        gradients[slot, 0, 0] += drag * (-gx - acceleration[i, 0] / gravity) - buoyancy * nx
        if dim > 1:
            gradients[slot, 0, 1] += drag * (-gy - acceleration[i, 1] / gravity) - buoyancy * ny
        if dim > 2:
            gradients[slot, 0, 2] += drag * (-gz - acceleration[i, 2] / gravity) - buoyancy * nz
    gradients[slot, 0, dim - 1] -= parameters[P_BODY] * gravity
    damping = parameters[P_DAMPING]
    if damping > 0.0:
        if relative:
            # -mu_d (v_i - <v>_i), <v>_i the Shepard average over the kinematic support (Eq. 86 with v_ij)
            gradients[slot, 0, 0] -= damping * (velocity[i, 0] - mean_x / weight_sum)
            if dim > 1:
                gradients[slot, 0, 1] -= damping * (velocity[i, 1] - mean_y / weight_sum)
        else:
            for a in range(dim):
                gradients[slot, 0, a] -= damping * velocity[i, a]


@inlined
def _momentum_fields(state):
    """The fields pass 2 reads, from the :class:`StepFields`, in the order of :func:`_momentum_at` (unpacked before
    the parallel loop, as :func:`_rate_arrays`)."""
    return (state.interior, state.positions, state.velocity, state.acceleration, state.head, state.total_head,
            state.saturation, state.conductivity, state.porosity, state.volumes, state.is_kinematic)


def _general_momentum_in(dim):
    """Pass 2 of the step with the artificial stress or the relative damping on, or in 3D, for ``dim``
    dimensions (a constant of the compiled code; see :func:`_step_in`).

    The switches are variables here: the pair loop branches on them and is not vectorised. It is a function
    of its own so that these copies cannot change how the plain ones of the step are compiled (docs/decisions.md D39).
    """

    @parallel
    def general_momentum(solid, state, pairs, carried, correction, smoothing_length, parameters, gradients):
        (interior, positions, velocity, acceleration, head, total_head, saturation, conductivity, porosity, volumes,
         is_kinematic) = _momentum_fields(state)
        indices, counts, factors = pairs
        for slot in prange(interior.shape[0]):
            _momentum_at(dim, solid, False, interior[slot], positions, velocity, acceleration, head, total_head,
                         saturation, conductivity, porosity, volumes, is_kinematic, indices, counts, factors,
                         carried, correction, smoothing_length, parameters, gradients, slot)

    return general_momentum


#: :func:`_general_momentum_in` for 1, 2 and 3 dimensions, indexed by the dimension (entry 0 unused).
_GENERAL_MOMENTUM = (None, _general_momentum_in(1), _general_momentum_in(2), _general_momentum_in(3))


def _plain_momentum_in(dim):
    """Pass 2 of the step without artificial stress and with the damping on the absolute velocity, in 1D and
    2D, for ``dim`` dimensions: one vectorised copy of :func:`_momentum_at` per momentum equation, ``solid`` a
    constant in each. A function of its own rather than inlined into the step: the same machine code, and
    the step's compilation shorter (docs/decisions.md D53)."""

    @parallel
    def plain_momentum(solid, state, pairs, carried, correction, smoothing_length, parameters, gradients):
        (interior, positions, velocity, acceleration, head, total_head, saturation, conductivity, porosity, volumes,
         is_kinematic) = _momentum_fields(state)
        indices, counts, factors = pairs
        for slot in prange(interior.shape[0]):
            if solid:
                _momentum_at(dim, True, True, interior[slot], positions, velocity, acceleration, head, total_head,
                             saturation, conductivity, porosity, volumes, is_kinematic, indices, counts, factors,
                             carried, correction, smoothing_length, parameters, gradients, slot)
            else:
                _momentum_at(dim, False, True, interior[slot], positions, velocity, acceleration, head, total_head,
                             saturation, conductivity, porosity, volumes, is_kinematic, indices, counts, factors,
                             carried, correction, smoothing_length, parameters, gradients, slot)

    return plain_momentum


#: :func:`_plain_momentum_in` for 1 and 2 dimensions, indexed by the dimension; 3D always runs the general pass,
#: which stands in entry 3 so that the 3D step compiles.
PLAIN_MOMENTUM = (None, _plain_momentum_in(1), _plain_momentum_in(2), _GENERAL_MOMENTUM[3])


def _step_in(dim):
    """One step of :func:`advance_in` compiled for ``dim`` dimensions (1, 2 or 3).

    ``dim`` is a constant of the closure, so numba compiles only the code of that dimension and passes the
    dimension to the pair kernels as a constant: their unused components drop out and the pair loops are
    vectorised (docs/decisions.md D36). The inertial switch and, for the plain momentum pass, the momentum
    equation are passed as constants too. One function for every dimension, with the dimension read from
    the arrays, would compile all three copies of each pass in every run (docs/performance.md P18).
    """

    @parallel
    def one_step(step, time_step, momentum, smoothing_length, chunks, plain_slots, near_slots, fields, pairs,
                 scratch, rules, material, erosion):
        (interior, positions, velocity, acceleration, stress, head, total_head, saturation, conductivity, storage,
         porosity, volumes, kinematic_volumes, _, elevation, saturated_conductivity, _, plastic_strain) = fields
        indices, counts, factors = pairs
        (carried, full_renormalisation, kinematic_renormalisation, gradients, head_rate, seepage_flux,
         correction) = scratch
        ghosts, mirror = rules.ghosts, rules.mirror
        parameters, retention, conductivity_model, hydraulic = material
        erosion_codes, erosion_fields = erosion.codes, erosion.fields
        ghost_concentration, ghost_prescribed = erosion.ghost_concentration, erosion.ghost_prescribed
        soil_count = interior.shape[0]
        scale = normalisation(smoothing_length, dim) / smoothing_length**2
        inverse_h = 1.0 / smoothing_length
        fluid_density = parameters[P_FLUID_DENSITY]
        gravity = parameters[P_GRAVITY]
        unit_weight = fluid_density * gravity
        bulk = parameters[P_BULK]
        lame = parameters[P_LAMBDA]
        shear = parameters[P_SHEAR]
        load_full = parameters[P_LOAD]
        ramp = parameters[P_RAMP]
        inertial_factor = parameters[P_INERTIAL]
        with_inertia = inertial_factor != 0.0
        implicit = parameters[P_IMPLICIT_HEAD] != 0.0
        plastic = parameters[P_PLASTIC] != 0.0
        erosion_active = erosion_codes[E_ACTIVE] != 0
        now = parameters[P_CLOCK] + (step + 1) * time_step
        load = load_full if ramp <= 0.0 or now >= ramp else load_full * now / ramp
        refresh_ghosts(fields, rules, material, load)
        # moments and rates from the positions and half-step velocities (Eq. 81); one loop over the particles
        # whose kinematic support is their full support, one over those next to a traction ghost, ``separate``
        # a constant in each (see _rates_at)
        # (inlined here rather than a call of PLAIN_RATES, which is not faster; docs/performance.md P4)
        for k in prange(plain_slots.shape[0]):
            _head_rate_into(dim, plain_slots[k], interior, positions, velocity, acceleration, total_head,
                            conductivity, saturation, storage, volumes, kinematic_volumes, indices, counts, inverse_h,
                            scale, factors, full_renormalisation, kinematic_renormalisation, gravity, inertial_factor,
                            implicit, with_inertia, gradients, head_rate, seepage_flux)
        # the particles next to a traction ghost, a layer along the loaded face (1 % of them in the 200 x 200
        # benchmark box, one in a 1D column), on one thread: a parallel loop costs more to start
        NEAR_RATES[dim](near_slots, fields, pairs, scratch, inverse_h, scale, gravity, inertial_factor, implicit)
        mirror_renormalisation(rules, full_renormalisation)
        divergence_renormalisation_into(full_renormalisation, parameters[P_DIVERGENCE_LIMIT], correction)
        if erosion_active:
            # a pass of its own (sph.solvers.coupled_erosion), so that the vectorised passes stay as they are
            EROSION_STEP[dim](parameters[P_CLOCK] + step * time_step, time_step, implicit, inertial_factor, gravity,
                              smoothing_length, fields, pairs, scratch, rules, erosion)
        # the stress update: in the plane (1D, 2D) per particle without scratch; in 3D in blocks with one each;
        # with plasticity the elastic update is the trial state of Table 2
        if dim < 3:
            for slot in prange(soil_count):
                plane_elastic_update(stress, interior[slot], gradients, slot, time_step, lame, shear)
                if plastic:
                    _plastic_at(interior[slot], stress, head, volumes, porosity, erosion_active, erosion_fields,
                                unit_weight, parameters, plastic_strain)
                _state_update_at(slot, interior[slot], time_step, implicit, momentum, stress, head, total_head,
                                 saturation, conductivity, storage, porosity, volumes, kinematic_volumes, elevation,
                                 gradients, head_rate, parameters, retention, conductivity_model, hydraulic,
                                 saturated_conductivity, unit_weight, bulk, dim, carried)
        else:
            for chunk in prange(chunks):
                work = np.empty((3, 3, 3))
                for slot in range(chunk * soil_count // chunks, (chunk + 1) * soil_count // chunks):
                    elastic_update(stress[interior[slot]], gradients[slot], time_step, lame, shear, work)
                    if plastic:
                        _plastic_at(interior[slot], stress, head, volumes, porosity, erosion_active,
                                    erosion_fields, unit_weight, parameters, plastic_strain)
                    _state_update_at(slot, interior[slot], time_step, implicit, momentum, stress, head,
                                     total_head, saturation, conductivity, storage, porosity, volumes,
                                     kinematic_volumes, elevation, gradients, head_rate, parameters, retention,
                                     conductivity_model, hydraulic, saturated_conductivity, unit_weight, bulk, dim,
                                     carried)
        refresh_ghosts(fields, rules, material, load)
        for g in prange(ghosts.shape[0]):
            _carried_at(ghosts[g], momentum, stress, head, saturation, porosity, volumes, parameters, dim, carried)
        # the acceleration into gradients[slot, 0], free again. Vectorised copies for the plain momentum
        # equations in 1D and 2D, the momentum equation a constant in each; the rest in a function of its own
        solid = momentum == SOLID
        plain = (dim < 3 and parameters[P_STRESS_EPSILON] <= 0.0
                 and not (parameters[P_DAMPING] > 0.0 and parameters[P_DAMPING_FORM] == RELATIVE_DAMPING))
        if plain:
            PLAIN_MOMENTUM[dim](solid, fields, pairs, carried, correction, smoothing_length, parameters, gradients)
        else:
            _GENERAL_MOMENTUM[dim](solid, fields, pairs, carried, correction, smoothing_length, parameters,
                                   gradients)
        for slot in prange(soil_count):
            i = interior[slot]
            for a in range(dim):
                acceleration[i, a] = gradients[slot, 0, a]
                velocity[i, a] = _cut(velocity[i, a] + time_step * acceleration[i, a], NEGLIGIBLE_SPEED)
                if not implicit:
                    positions[i, a] += time_step * velocity[i, a]
        interval = erosion_codes[E_REGULARISATION]
        if erosion_codes[E_ACTIVE] != 0 and interval > 0 and (step + 1) % interval == 0:
            regularise_concentration(positions, volumes, indices, counts, smoothing_length, interior, ghosts, mirror,
                                     erosion_fields, ghost_concentration, ghost_prescribed)

    return one_step


#: :func:`_step_in` for 1, 2 and 3 dimensions, indexed by the dimension (entry 0 unused). A tuple indexed by
#: a closure constant keeps the callers cacheable: a compiled function in a closure cell is not (its key in
#: numba's cache changes with every process).
_STEP = (None, _step_in(1), _step_in(2), _step_in(3))


def advance_in(dim):
    """The compiled time loop for ``dim`` dimensions: ``advance_in(dim)(first_step, step_count, ...)``.

    Arguments of the returned function: first_step, step_count, time_step (s), momentum, smoothing_length (m),
    chunks (the number of blocks of the 3D stress update, each with its own scratch, a few per thread), then
    the groups :class:`StepFields`, :class:`StepPairs`, :class:`StepScratch`, :class:`GhostRules`,
    :class:`StepMaterial` and :class:`sph.solvers.coupled_erosion.ErosionArrays` (built by
    :meth:`sph.solvers.coupled.CoupledColumn.step_state`); step_count steps of Eqs. 81-82, every array updated in
    place. With erosion on, each step runs :func:`sph.solvers.coupled_erosion.erosion_step` after the first pass
    (it reuses that pass's pair factors); ``plastic_strain`` (the accumulated equivalent plastic strain, -) is
    updated where ``parameters[P_PLASTIC]`` is set (the Drucker-Prager model's parameters from ``P_PLASTICITY``
    on).

    With ``parameters[P_IMPLICIT_HEAD]`` set (the predictor of :mod:`sph.solvers.coupled_implicit`), the head and the
    hydraulic state stay as they are, ``head_rate`` receives the explicit part of Eq. 80's right-hand side,
    div(k grad H) + inertial term (1/s), and the step ends after the kick with the head of the step before
    (v* of the predictor): no drift.

    Returns (code, slot, step): after every step but a predictor's the state is checked by
    :func:`first_out_of_bounds`, and the loop stops at the first step outside its bounds with that step's
    number (the steps count as first_step + 1 ..., the state is that step's); (IN_BOUNDS, -1,
    first_step + step_count) when every step stayed inside.
    """
    return _ADVANCE[_checked_dimension(dim)]


#: Codes of :func:`first_out_of_bounds`, the per-step check of the state.
(IN_BOUNDS, NOT_FINITE, POROSITY_OUTSIDE, TOO_FAST, SATURATION_OUTSIDE, STORAGE_NOT_POSITIVE,
 CONDUCTIVITY_NOT_POSITIVE, FINES_OUTSIDE, CONCENTRATION_OUTSIDE) = range(9)


@inlined
def _bounds_code_at(i, dim, fields, erosion_active, erosion_fields, speed_limit, saturation_low, saturation_high):
    """The first bound that soil particle i breaks (a code of :func:`first_out_of_bounds`), IN_BOUNDS if none;
    ``fields`` the :class:`StepFields`, ``erosion_fields`` the F_ rows, ``speed_limit`` in m/s."""
    head, velocity, stress, porosity = fields.head, fields.velocity, fields.stress, fields.porosity
    saturation, storage, conductivity, volumes = fields.saturation, fields.storage, fields.conductivity, fields.volumes
    finite = np.isfinite(head[i])
    speed_squared = 0.0
    for a in range(dim):
        finite = finite and np.isfinite(velocity[i, a])
        speed_squared += velocity[i, a] * velocity[i, a]
    for a in range(3):
        for b in range(3):
            finite = finite and np.isfinite(stress[i, a, b])
    if not finite:
        return NOT_FINITE
    if not 0.0 < porosity[i] < 1.0:
        return POROSITY_OUTSIDE
    if not speed_squared <= speed_limit * speed_limit:
        return TOO_FAST
    if not saturation_low <= saturation[i] <= saturation_high:
        return SATURATION_OUTSIDE
    if not storage[i] > 0.0:
        return STORAGE_NOT_POSITIVE
    if not conductivity[i] > 0.0:
        return CONDUCTIVITY_NOT_POSITIVE
    if erosion_active:
        if not -FRACTION_TOLERANCE <= fines_content_at(erosion_fields, i, volumes,
                                                       porosity) <= 1.0 + FRACTION_TOLERANCE:
            return FINES_OUTSIDE
        if not -FRACTION_TOLERANCE <= erosion_fields[F_CONCENTRATION, i] <= 1.0 + FRACTION_TOLERANCE:
            return CONCENTRATION_OUTSIDE
    return IN_BOUNDS


@serial
def _all_in_bounds(fields, erosion_active, erosion_fields, speed_limit, saturation_low, saturation_high):
    """Whether every soil particle is inside the bounds of :func:`_bounds_code_at`, in one pass without branches.

    A value x is finite if and only if 0 * x is 0 (0 * inf and 0 * NaN are NaN; the fast-math flags leave out
    ``nnan`` and ``ninf``, so the product is not folded away): the sum of 0 * x over the head, velocity and
    stress of every particle is 0 exactly when all are finite, and it cannot overflow. The other bounds are
    counted as comparisons. The per-particle scan with its branches costs about a fifth of a coupled step;
    it runs only where this pass finds a particle outside (docs/performance.md P23).
    """
    interior, head, velocity, stress = fields.interior, fields.head, fields.velocity, fields.stress
    porosity, saturation = fields.porosity, fields.saturation
    storage, conductivity = fields.storage, fields.conductivity
    volumes = fields.volumes
    dim = velocity.shape[1]
    speed_limit_squared = speed_limit * speed_limit
    nonfinite = 0.0
    outside = 0
    for slot in range(interior.shape[0]):
        i = interior[slot]
        products = 0.0 * head[i]
        speed_squared = 0.0
        for a in range(dim):
            products += 0.0 * velocity[i, a]
            speed_squared += velocity[i, a] * velocity[i, a]
        for a in range(3):
            for b in range(3):
                products += 0.0 * stress[i, a, b]
        nonfinite += products
        inside = ((0.0 < porosity[i]) & (porosity[i] < 1.0) & (speed_squared <= speed_limit_squared)
                  & (saturation_low <= saturation[i]) & (saturation[i] <= saturation_high) & (storage[i] > 0.0)
                  & (conductivity[i] > 0.0))
        if erosion_active:
            fines = fines_content_at(erosion_fields, i, volumes, porosity)
            concentration = erosion_fields[F_CONCENTRATION, i]
            inside = (inside & (-FRACTION_TOLERANCE <= fines) & (fines <= 1.0 + FRACTION_TOLERANCE)
                      & (-FRACTION_TOLERANCE <= concentration) & (concentration <= 1.0 + FRACTION_TOLERANCE))
        outside += 0 if inside else 1
    return nonfinite == 0.0 and outside == 0


@serial
def first_out_of_bounds(fields, erosion, parameters):
    """(code, slot) of the first soil particle outside its bounds: head, velocity or effective stress not finite
    (NOT_FINITE), porosity outside (0, 1) (POROSITY_OUTSIDE), speed |v_s| above ``parameters[P_SPEED_LIMIT]``
    (TOO_FAST), saturation outside [P_SATURATION_LOW, P_SATURATION_HIGH] (SATURATION_OUTSIDE), a storage C_r
    or a conductivity k that is not positive (STORAGE_NOT_POSITIVE, CONDUCTIVITY_NOT_POSITIVE: Eq. 80 divides
    by C_r, Eq. 84 by k; both underflow to zero where the head is far below any physical suction) and, with
    erosion, fines content or concentration outside [0, 1] by more than FRACTION_TOLERANCE (FINES_OUTSIDE,
    CONCENTRATION_OUTSIDE); (IN_BOUNDS, -1) if none. It only reads the state (:class:`StepFields`,
    :class:`sph.solvers.coupled_erosion.ErosionArrays`, the P_ rows)."""
    interior = fields.interior
    dim = fields.positions.shape[1]
    erosion_active = erosion.codes[E_ACTIVE] != 0
    speed_limit = parameters[P_SPEED_LIMIT]
    saturation_low, saturation_high = parameters[P_SATURATION_LOW], parameters[P_SATURATION_HIGH]
    if _all_in_bounds(fields, erosion_active, erosion.fields, speed_limit, saturation_low, saturation_high):
        return IN_BOUNDS, -1
    for slot in range(interior.shape[0]):
        code = _bounds_code_at(interior[slot], dim, fields, erosion_active, erosion.fields, speed_limit, saturation_low,
                               saturation_high)
        if code != IN_BOUNDS:
            return code, slot
    return IN_BOUNDS, -1


def _checked_dimension(dim):
    if dim not in (1, 2, 3):
        raise ValueError(f"dim = {dim!r}: the coupled step is compiled for 1, 2 or 3 dimensions")
    return dim


def _advance_in(dim):
    @serial
    def advance(first_step, step_count, time_step, momentum, smoothing_length, chunks, fields, pairs, scratch,
                rules, material, erosion):
        # the neighbour list is fixed within a call
        plain_slots, near_slots = kinematic_support_split(fields.interior, fields.is_kinematic, pairs.indices,
                                                          pairs.counts)
        parameters = material.parameters
        # the predictor of the implicit head leaves the state half done: its caller checks after the corrector
        checked = parameters[P_IMPLICIT_HEAD] == 0.0
        for step in range(first_step, first_step + step_count):
            _STEP[dim](step, time_step, momentum, smoothing_length, chunks, plain_slots, near_slots, fields, pairs,
                       scratch, rules, material, erosion)
            if checked:
                code, slot = first_out_of_bounds(fields, erosion, parameters)
                if code != IN_BOUNDS:
                    return code, slot, step + 1
        return IN_BOUNDS, -1, first_step + step_count

    return advance


_ADVANCE = (None, _advance_in(1), _advance_in(2), _advance_in(3))


@inlined
def _divergence_at(dim, i, positions, velocity, kinematic_volumes, indices, counts, factors, kinematic):
    """div v_s (1/s) at particle i by Eq. 71 over the kinematic support, with the pair factors F_ij of this
    step's first pass: the trace of M_k^-1-corrected sum_j V^k_j (v_j - v_i) (x) grad W_ij, as in
    :func:`_rates_at` (the positions have not moved since that pass)."""
    g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0
    xi, yi, zi = _row(positions, i, dim)
    vxi, vyi, vzi = _row(velocity, i, dim)
    for pair in range(counts[i]):
        j = neighbour_at(indices, i, pair)
        w = kinematic_volumes[j] * factors[i, pair]
        sx = xi - positions[j, 0]
        dvx = velocity[j, 0] - vxi
        g00 += w * dvx * sx
        if dim > 1:
            sy = yi - positions[j, 1]
            dvy = velocity[j, 1] - vyi
            g01 += w * dvx * sy
            g10 += w * dvy * sx
            g11 += w * dvy * sy
        if dim > 2:
            sz = zi - positions[j, 2]
            dvz = velocity[j, 2] - vzi
            g02 += w * dvx * sz
            g12 += w * dvy * sz
            g20 += w * dvz * sx
            g21 += w * dvz * sy
            g22 += w * dvz * sz
    divergence = apply_matrix(kinematic, i, dim, g00, g01, g02)[0]
    if dim > 1:
        divergence += apply_matrix(kinematic, i, dim, g10, g11, g12)[1]
    if dim > 2:
        divergence += apply_matrix(kinematic, i, dim, g20, g21, g22)[2]
    return divergence


def _divergence_in(dim):
    """:func:`divergence_into` compiled for ``dim`` dimensions (a constant, as in :func:`_step_in`)."""

    @parallel
    def divergence_into(fields, pairs, kinematic_renormalisation, rules, material, load, out):
        refresh_ghosts(fields, rules, material, load)
        interior, positions, velocity, kinematic_volumes = (fields.interior, fields.positions, fields.velocity,
                                                            fields.kinematic_volumes)
        indices, counts, factors = pairs
        for slot in prange(interior.shape[0]):
            out[slot] = _divergence_at(dim, interior[slot], positions, velocity, kinematic_volumes, indices, counts,
                                       factors, kinematic_renormalisation)

    return divergence_into


_DIVERGENCE = (None, _divergence_in(1), _divergence_in(2), _divergence_in(3))


def divergence_into(dim):
    """The compiled velocity divergence of the implicit head for ``dim`` dimensions:
    ``divergence_into(dim)(fields, pairs, kinematic_renormalisation, rules, material, load, out)``, out[slot] <-
    div v_s (1/s) of the current velocities by
    Eq. 71 over the kinematic support.

    The ghosts are refreshed first. ``factors`` and ``kinematic_renormalisation`` are those of the last step
    of :func:`advance_in` (the pair factors F_ij and M_k^-1 of its first pass); they hold because the
    predictor of the implicit head does not drift, so the kernel gradients are not computed again here
    (docs/decisions.md D52).
    """
    return _DIVERGENCE[_checked_dimension(dim)]


@serial
def implicit_right_hand_side(interior, head_rate, saturation, divergence, factorised_storage, storage, out):
    """out[slot] <- (F - S_r div v*) C_r,f / C_r: the right-hand side of the implicit head's solve with the rows
    of the factorised matrix rescaled to the current storage (:mod:`sph.solvers.coupled_implicit`), 1/s."""
    for slot in range(interior.shape[0]):
        i = interior[slot]
        out[slot] = (head_rate[slot] - saturation[i] * divergence[slot]) * factorised_storage[slot] / storage[i]


@serial
def storage_ratio_floor(interior, storage, factorised_storage):
    """min over the soil particles of C_r / C_r,f: how far the storage fell below the factorised matrix's (-)."""
    smallest = np.inf
    for slot in range(interior.shape[0]):
        smallest = min(smallest, storage[interior[slot]] / factorised_storage[slot])
    return smallest


@parallel
def implicit_correction(change, time_step, state, coupling_pointers, coupling_columns, coupling_entries, material,
                        unit_weight, bulk):
    """The corrector of the implicit head (:mod:`sph.solvers.coupled_implicit`) for the head change ``change`` (m) per
    soil slot: h += change and the hydraulic state; with G in CSR form (rows slot * dim + a),
    a -= G change, v -= dt G change, then the drift x += dt v. Each slot writes only its own particle.
    ``state``: the :class:`StepFields`; ``material``: the :class:`StepMaterial`; ``time_step`` in s,
    ``unit_weight`` gamma_f (N/m^3), ``bulk`` K_f (Pa)."""
    interior, positions, velocity, acceleration = state.interior, state.positions, state.velocity, state.acceleration
    head, total_head, elevation, saturation = state.head, state.total_head, state.elevation, state.saturation
    conductivity, storage, porosity = state.conductivity, state.storage, state.porosity
    saturated_conductivity = state.saturated_conductivity
    retention, conductivity_model, hydraulic = material.retention, material.conductivity_model, material.hydraulic
    dim = positions.shape[1]
    for slot in prange(interior.shape[0]):
        i = interior[slot]
        head[i] = _cut(head[i] + change[slot], NEGLIGIBLE_HEAD)
        total_head[i] = head[i] + elevation[i]
        saturation[i] = saturation_of(head[i], retention, hydraulic)
        conductivity[i] = conductivity_of(head[i], retention, conductivity_model, hydraulic,
                                          saturated_conductivity[i])
        storage[i] = storage_of(head[i], retention, hydraulic, porosity[i], unit_weight, bulk)
        for a in range(dim):
            row = slot * dim + a
            correction = 0.0
            for k in range(coupling_pointers[row], coupling_pointers[row + 1]):
                correction += coupling_entries[k] * change[coupling_columns[k]]
            acceleration[i, a] -= correction
            velocity[i, a] = _cut(velocity[i, a] - time_step * correction, NEGLIGIBLE_SPEED)
            positions[i, a] += time_step * velocity[i, a]


def _advance_implicit_in(dim):
    @serial
    def advance_implicit(first_step, step_count, time_step, momentum, smoothing_length, chunks, fields, pairs,
                         scratch, rules, material, erosion, dense):
        interior, saturation, storage = fields.interior, fields.saturation, fields.storage
        head_rate = scratch.head_rate
        parameters = material.parameters
        (inverse, coupling_pointers, coupling_columns, coupling_entries, factorised_storage, storage_floor,
         divergence, change) = dense
        soil_count = interior.shape[0]
        gravity = parameters[P_GRAVITY]
        unit_weight = parameters[P_FLUID_DENSITY] * gravity
        bulk = parameters[P_BULK]
        load_full = parameters[P_LOAD]
        ramp = parameters[P_RAMP]
        plain_slots, near_slots = kinematic_support_split(interior, fields.is_kinematic, pairs.indices,
                                                          pairs.counts)
        for step in range(first_step, first_step + step_count):
            if storage_ratio_floor(interior, storage, factorised_storage) < storage_floor:
                return step, IN_BOUNDS, -1
            _STEP[dim](step, time_step, momentum, smoothing_length, chunks, plain_slots, near_slots, fields, pairs,
                       scratch, rules, material, erosion)
            now = parameters[P_CLOCK] + (step + 1) * time_step
            load = load_full if ramp <= 0.0 or now >= ramp else load_full * now / ramp
            _DIVERGENCE[dim](fields, pairs, scratch.kinematic_renormalisation, rules, material, load, divergence)
            implicit_right_hand_side(interior, head_rate, saturation, divergence, factorised_storage, storage,
                                     divergence)
            for row in range(soil_count):
                total = 0.0
                for col in range(soil_count):
                    total += inverse[row, col] * divergence[col]
                change[row] = total
            implicit_correction(change, time_step, fields, coupling_pointers, coupling_columns, coupling_entries,
                                material, unit_weight, bulk)
            code, slot = first_out_of_bounds(fields, erosion, parameters)
            if code != IN_BOUNDS:
                return step + 1, code, slot
        return first_step + step_count, IN_BOUNDS, -1

    return advance_implicit


_ADVANCE_IMPLICIT = (None, _advance_implicit_in(1), _advance_implicit_in(2), _advance_implicit_in(3))


def advance_implicit_in(dim):
    """The compiled time loop of the implicit head with a dense inverse matrix, for ``dim`` dimensions.

    Arguments of the returned function: those of :func:`advance_in` (``parameters[P_IMPLICIT_HEAD]`` set),
    then the inverse of the implicit matrix (n_soil, n_soil), G in CSR form (n_soil dim rows), the storage
    C_r (1/m) of the soil particles when the matrix was factorised, the smallest ratio C_r / C_r,f the matrix
    may serve (:data:`sph.solvers.coupled_implicit.STORAGE_RATIO_FLOOR`) and two (n_soil,) scratch arrays; up to
    step_count steps of the implicit head of :mod:`sph.solvers.coupled_implicit`. Returns (step, code, slot): the step
    it stopped before, first_step + step_count, or an earlier step whose start found the storage below the floor
    (the caller factorises again), with (IN_BOUNDS, -1); or, at the first step whose corrected state is outside
    its bounds (:func:`first_out_of_bounds`), that step's number (first_step + 1 ...), code and slot.
    """
    return _ADVANCE_IMPLICIT[_checked_dimension(dim)]

r"""Coupled flow and deformation: a deforming soil skeleton with the pressure-head equation.

The state of every soil particle: position, velocity :math:`\mathbf{v}_s`, effective stress
:math:`\boldsymbol\sigma'` (3x3, tension positive), pressure head :math:`h` (pore pressure
:math:`p = \gamma_f h`), porosity :math:`\phi` and volume :math:`V`.

Momentum, one of (``momentum = "mixture"`` or ``"solid"``)
    Eq. 34 by Eq. 72, total stress :math:`\boldsymbol\sigma = \boldsymbol\sigma' - S_r p I` (Eq. 11, p_a = 0),
    :math:`\rho_t = (1-\phi)\rho_s + \phi S_r\rho_f`, :math:`m_j = \rho_{t,j} V_j`:

    .. math:: \dot{\mathbf{v}}_i = \sum_j m_j\Big(\frac{\boldsymbol\sigma_i}{\rho_{t,i}^2}
              + \frac{\boldsymbol\sigma_j}{\rho_{t,j}^2} + \mathbf{C}_{ij}\Big)\cdot\nabla_i W_{ij} + \mathbf{b};

    or Eq. 77 (the solid mixture, Eq. 36), :math:`\bar\rho_s = (1-\phi)\rho_s`, :math:`\bar m_s = \bar\rho_s V`,
    partial stress :math:`\boldsymbol\sigma' - (1-\phi) S_r p I`, the drag with the Darcy velocity of Eq. 79,
    :math:`\frac{\bar\rho_f g}{\bar\rho_s k} \mathbf{q}_f`, :math:`\bar\rho_f = \phi S_r \rho_f`, and the
    buoyancy :math:`-\frac{p_i}{\bar\rho_{s,i}}\sum_j V_j (n_{f,j} - n_{f,i})\hat\nabla_i W_{ij}`,
    :math:`n_f = \phi S_r`. The paper prints :math:`\bar m_{sj}` in that last sum, which has the wrong
    dimensions (kg instead of m^3) for a gradient of :math:`n_f`; :math:`V_j` is the corrected gradient
    of Eq. 71 (docs/decisions.md item 28). The solid acceleration inside Eq. 79 is the previous step's.
    Both add the damping of Eq. 86 and the stabilisation :math:`\mathbf{C}_{ij}` of :mod:`sph.mechanics`.

Pressure head, Eq. 80
    .. math:: C_{r,i}\dot h_i = \nabla\cdot(k\nabla H)_i + \sum_j V_j \frac{k_{ij}}{g}
              (\dot{\mathbf{v}}_j - \dot{\mathbf{v}}_i)\cdot\hat\nabla_i W_{ij}
              - S_{r,i}\sum_j V_j(\mathbf{v}_j - \mathbf{v}_i)\cdot\hat\nabla_i W_{ij},

    the Laplacian of Eq. 73, :math:`C_r = S_r\phi\gamma_f/K_f + \phi\, dS_r/dh`, H = h + z with self-weight
    (h alone without it: a linear problem without gravity is the excess over the geostatic state).

Skeleton
    Velocity gradient :math:`L_i = \sum_j V_j (\mathbf{v}_j - \mathbf{v}_i)\otimes\hat\nabla_i W_{ij}`
    (Eq. 71), the elastic update with the Jaumann rate of :mod:`sph.mechanics`, porosity by Eq. 75,
    :math:`\dot\phi = (1-\phi)\nabla\cdot\mathbf{v}_s`, and :math:`\dot V = V\nabla\cdot\mathbf{v}_s`
    (so the solid mass :math:`(1-\phi)\rho_s V` of each particle stays constant).

Boundaries: ghost particles, images of soil particles across the box faces (:mod:`sph.boundaries`)
    * ``fixed`` (no-slip): velocity odd (zero on the face), stress even;
    * ``slip`` (free-slip, roller): normal velocity odd, tangential even; shear stress odd, normal even;
    * ``traction``: the ghosts follow their mirror (they are not reflected across the moving face) and
      carry the total normal stress :math:`-q(t)` of the applied load, the shear stress odd; they are left
      out of the velocity gradient (the corrected gradient of Eq. 71 is consistent on the truncated
      support), so the load acts through the stress divergence of Eq. 72 rather than as a force on the
      top layer (docs/decisions.md item 29). The load ramps linearly from 0 to q over ``ramp_duration``.
    * hydraulic: ``impervious`` (head even) or ``head`` (:math:`H_g = 2H_D - H_m`), switched at the end
      of the undrained stage (``stage_time``) from the first set of conditions to the second.

Time integration: Eqs. 81-82 (symplectic leap-frog): from the velocities of the half step, the
rates of stress, head, porosity and volume; then the accelerations from the updated stress and head;
velocity kick and position drift. The whole loop between output times is compiled and serial
(the columns of the verification are 25-1000 particles, where parallel launches cost more than they
save). Stable step (Eq. 85): Eq. 83 with the undrained P-wave speed
:math:`\sqrt{(E_{oed} + \max S_r^2\gamma_f/C_r)/\rho}` (the skeleton's :math:`\sqrt{E/\rho_s}` of the paper
ignores the pore fluid's stiffness, 190 times larger here) and Eq. 84.
"""

from dataclasses import dataclass

import numpy as np

from sph._jit import serial
from sph.boundaries import FACES, HEAD, IMPERVIOUS, FaceCondition, box_with_ghosts
from sph.hydraulics import conductivity_of, saturation_of, storage_of
from sph.integrate import FLUID_COURANT, SOLID_COURANT, check_stable_step, fluid_time_step, run_plan
from sph.kernels import gradient_shape, normalisation, value_shape
from sph.mechanics import (MOMENTUM_EQUATIONS, SOLID, artificial_stress_of, damping_coefficient, elastic_update,
                           lame_constants, pair_viscosity, stress_ratio_power, velocity_gradient_at)
from sph.neighbours import build_neighbour_list, max_displacement, rebuild_neighbour_list
from sph.operators import _apply, _diffusion_at, _renormalisation_at, _separation, _shepard_all

#: Mechanical face conditions.
FIXED, SLIP, TRACTION = 0, 1, 2
MECHANICAL_CODES = {"fixed": FIXED, "slip": SLIP, "traction": TRACTION}
COPY, REFLECT, OFFSET = 0, 1, 2
#: Forms of the damping of Eq. 86: on the particle's velocity, or on its velocity relative to its neighbours.
ABSOLUTE_DAMPING, RELATIVE_DAMPING = 0, 1
DAMPING_FORMS = {"absolute": ABSOLUTE_DAMPING, "relative": RELATIVE_DAMPING}

# rows of the packed scalar parameters of the compiled loop
(_P_LAMBDA, _P_SHEAR, _P_SOLID_DENSITY, _P_FLUID_DENSITY, _P_GRAVITY, _P_BULK, _P_DAMPING, _P_LOAD, _P_RAMP,
 _P_VISCOSITY_ALPHA, _P_VISCOSITY_BETA, _P_SOUND, _P_STRESS_EPSILON, _P_STRESS_EXPONENT, _P_SPACING, _P_BODY,
 _P_ELEVATION, _P_INERTIAL, _P_DAMPING_FORM, _P_DAMPING_END) = range(20)


@dataclass(frozen=True)
class Skeleton:
    """Elastic soil skeleton and loading (SI units), validated.

    young_modulus E (Pa), poisson_ratio nu (-), solid_density rho_s of the grains (kg/m^3);
    momentum "mixture" (Eq. 34) or "solid" (Eq. 36/77); load q (Pa, compression positive) on the
    traction face, ramped over ramp_duration (s); damping theta of Eq. 86 (-); artificial viscosity
    (alpha, beta) and artificial stress (epsilon, exponent n) of C_ij; self_weight: gravity acts on the
    mixture and in H = h + z; inertial_seepage: the solid-acceleration terms of Eqs. 79-80; damping_form
    "absolute" (on v) or "relative" (on v minus its Shepard average); damping_duration (s): the damping
    acts until then (None: throughout), as the paper does for elastoplastic soil (Sec. 3.4.1).
    """

    young_modulus: float
    poisson_ratio: float
    solid_density: float
    momentum: str = "mixture"
    load: float = 0.0
    ramp_duration: float = 0.0
    damping: float = 0.0
    viscosity_alpha: float = 0.0
    viscosity_beta: float = 0.0
    stress_epsilon: float = 0.0
    stress_exponent: float = 2.55
    self_weight: bool = True
    inertial_seepage: bool = True
    damping_form: str = "absolute"
    damping_duration: float = None

    def __post_init__(self):
        if self.damping_duration is not None and not self.damping_duration >= 0.0:
            raise ValueError(f"damping_duration = {self.damping_duration!r}: must be non-negative (s) or None")
        if self.damping_form not in DAMPING_FORMS:
            raise ValueError(f"damping_form = {self.damping_form!r}: use one of {', '.join(DAMPING_FORMS)}")
        lame_constants(self.young_modulus, self.poisson_ratio)
        if not self.solid_density > 0.0:
            raise ValueError(f"solid_density = {self.solid_density!r}: must be positive (kg/m^3)")
        if self.momentum not in MOMENTUM_EQUATIONS:
            raise ValueError(f"momentum = {self.momentum!r}: use one of {', '.join(MOMENTUM_EQUATIONS)}")
        for name in ("ramp_duration", "damping", "viscosity_alpha", "viscosity_beta", "stress_epsilon",
                     "stress_exponent"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be non-negative")

    @property
    def constrained_modulus(self):
        """E_oed = E (1 - nu) / ((1 + nu)(1 - 2 nu)) (Pa)."""
        lame, shear = lame_constants(self.young_modulus, self.poisson_ratio)
        return lame + 2.0 * shear


@serial
def _refresh_ghosts(positions, velocity, acceleration, stress, head, total_head, saturation, conductivity, porosity,
                    volumes, kinematic_volumes, is_kinematic, elevation, ghosts, mirror, position_mode,
                    position_value, velocity_sign, acceleration_sign, stress_sign, traction_axis, codes, values, load,
                    unit_weight, elevation_factor, retention, conductivity_model, hydraulic, saturated_conductivity):
    """Set every ghost from its mirror: position, kinematics, head, hydraulic state and effective stress."""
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
                positions[p, a] = positions[m, a] + position_value[g, a]
            velocity[p, a] = velocity_sign[g, a] * velocity[m, a]
            acceleration[p, a] = acceleration_sign[g, a] * acceleration[m, a]
        elevation[p] = elevation_factor * positions[p, dim - 1]
        value = total_head[m]
        for a in range(dim):
            if codes[g, a] == HEAD:
                value = 2.0 * values[g, a] - value
        total_head[p] = value
        head[p] = value - elevation[p]
        saturation[p] = saturation_of(head[p], retention, hydraulic)
        conductivity[p] = conductivity_of(head[p], retention, conductivity_model, hydraulic,
                                          saturated_conductivity)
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
def _inertial_flux_divergence(i, acceleration, conductivity, positions, volumes, indices, counts,
                              smoothing_length, scale, renormalisation, gravity):
    """sum_j V_j k_ij / g (a_j - a_i) . grad-hat W_ij (m/s): the acceleration term of Eq. 80.

    Over every neighbour: the ghosts carry the acceleration with the parity that makes the
    inertial part of the Darcy flux, -k a / g, vanish on impervious faces (see :func:`_ghost_rules`).
    """
    dim = positions.shape[1]
    inverse_h = 1.0 / smoothing_length
    total = 0.0
    for slot in range(counts[i]):
        j = indices[i, slot]
        sx, sy, sz, r2 = _separation(positions, i, j, dim)
        factor = volumes[j] * scale * gradient_shape(np.sqrt(r2) * inverse_h)
        k_sum = conductivity[i] + conductivity[j]
        k_ij = 2.0 * conductivity[i] * conductivity[j] / k_sum if k_sum > 0.0 else 0.0
        ax = acceleration[j, 0] - acceleration[i, 0]
        ay = acceleration[j, 1] - acceleration[i, 1] if dim > 1 else 0.0
        az = acceleration[j, 2] - acceleration[i, 2] if dim > 2 else 0.0
        cx, cy, cz = _apply(renormalisation, i, dim, factor * sx, factor * sy, factor * sz)
        total += k_ij * (ax * cx + ay * cy + az * cz) / gravity
    return total


@serial
def _momentum_at(i, momentum, positions, velocity, acceleration, stress, head, total_head, saturation, conductivity,
                 porosity, volumes, is_kinematic, indices, counts, smoothing_length, scale, renormalisation, parameters,
                 out):
    """Acceleration of soil particle i (m/s^2) into out[:dim], by Eq. 34 or Eq. 77, with C_ij and damping."""
    dim = positions.shape[1]
    inverse_h = 1.0 / smoothing_length
    solid_density = parameters[_P_SOLID_DENSITY]
    fluid_density = parameters[_P_FLUID_DENSITY]
    gravity = parameters[_P_GRAVITY]
    unit_weight = fluid_density * gravity
    alpha = parameters[_P_VISCOSITY_ALPHA]
    beta = parameters[_P_VISCOSITY_BETA]
    sound = parameters[_P_SOUND]
    epsilon = parameters[_P_STRESS_EPSILON]
    exponent = parameters[_P_STRESS_EXPONENT]
    spacing = parameters[_P_SPACING]
    solid = momentum == SOLID
    # density and stress carried by the momentum equation
    if solid:
        density_i = (1.0 - porosity[i]) * solid_density
        pressure_share_i = (1.0 - porosity[i]) * saturation[i]
    else:
        density_i = (1.0 - porosity[i]) * solid_density + porosity[i] * saturation[i] * fluid_density
        pressure_share_i = saturation[i]
    pressure_i = unit_weight * head[i]
    inv_i = 1.0 / (density_i * density_i)
    rxx_i, ryy_i, rxy_i = artificial_stress_of(stress[i], density_i, dim, epsilon)
    fx = fy = fz = 0.0
    for slot in range(counts[i]):
        j = indices[i, slot]
        sx, sy, sz, r2 = _separation(positions, i, j, dim)
        r = np.sqrt(r2)
        factor = scale * gradient_shape(r * inverse_h)
        if solid:
            density_j = (1.0 - porosity[j]) * solid_density
            pressure_share_j = (1.0 - porosity[j]) * saturation[j]
        else:
            density_j = (1.0 - porosity[j]) * solid_density + porosity[j] * saturation[j] * fluid_density
            pressure_share_j = saturation[j]
        mass_j = density_j * volumes[j]
        inv_j = 1.0 / (density_j * density_j)
        pressure_j = unit_weight * head[j]
        viscous = 0.0
        if alpha > 0.0 or beta > 0.0:
            vx = velocity[i, 0] - velocity[j, 0]
            vy = velocity[i, 1] - velocity[j, 1] if dim > 1 else 0.0
            viscous = pair_viscosity(vx, vy, sx, sy, r2, smoothing_length, sound, 0.5 * (density_i + density_j),
                                     alpha, beta)
        power = 0.0
        rxx_j = ryy_j = rxy_j = 0.0
        if epsilon > 0.0:
            power = stress_ratio_power(r, smoothing_length, spacing, exponent)
            rxx_j, ryy_j, rxy_j = artificial_stress_of(stress[j], density_j, dim, epsilon)
        # components of (T_i / rho_i^2 + T_j / rho_j^2 - Pi I - f^n (R_i + R_j)) . grad W, T the carried stress
        txx = (stress[i, 0, 0] - pressure_share_i * pressure_i) * inv_i + (
            stress[j, 0, 0] - pressure_share_j * pressure_j) * inv_j - viscous + power * (rxx_i + rxx_j)
        if dim == 1:
            fx += mass_j * factor * txx * sx
            continue
        tyy = (stress[i, 1, 1] - pressure_share_i * pressure_i) * inv_i + (
            stress[j, 1, 1] - pressure_share_j * pressure_j) * inv_j - viscous + power * (ryy_i + ryy_j)
        txy = stress[i, 0, 1] * inv_i + stress[j, 0, 1] * inv_j + power * (rxy_i + rxy_j)
        fx += mass_j * factor * (txx * sx + txy * sy)
        fy += mass_j * factor * (txy * sx + tyy * sy)
    out[0] = fx
    if dim > 1:
        out[1] = fy
    if dim > 2:
        out[2] = fz
    if solid:
        # drag (rho_f-bar g / (rho_s-bar k)) q_f with q_f of Eq. 79, and the buoyancy -p grad n_f / rho_s-bar
        gx = gy = gz = 0.0
        nx = ny = nz = 0.0
        fluid_i = porosity[i] * saturation[i]
        k_i = conductivity[i]
        for slot in range(counts[i]):
            j = indices[i, slot]
            sx, sy, sz, r2 = _separation(positions, i, j, dim)
            factor = volumes[j] * scale * gradient_shape(np.sqrt(r2) * inverse_h)
            k_sum = k_i + conductivity[j]
            ratio = 2.0 * conductivity[j] / k_sum if k_sum > 0.0 else 0.0  # k_ij / k_i
            w = ratio * (total_head[j] - total_head[i]) * factor
            gx += w * sx
            gy += w * sy
            gz += w * sz
            dn = (porosity[j] * saturation[j] - fluid_i) * factor
            nx += dn * sx
            ny += dn * sy
            nz += dn * sz
        cx, cy, cz = _apply(renormalisation, i, dim, gx, gy, gz)
        ex, ey, ez = _apply(renormalisation, i, dim, nx, ny, nz)
        drag = fluid_i * fluid_density * gravity / density_i
        buoyancy = pressure_i / density_i
        out[0] += drag * (-cx - acceleration[i, 0] / gravity) - buoyancy * ex
        if dim > 1:
            out[1] += drag * (-cy - acceleration[i, 1] / gravity) - buoyancy * ey
        if dim > 2:
            out[2] += drag * (-cz - acceleration[i, 2] / gravity) - buoyancy * ez
    out[dim - 1] -= parameters[_P_BODY] * gravity
    damping = parameters[_P_DAMPING]
    if damping > 0.0:
        if parameters[_P_DAMPING_FORM] == RELATIVE_DAMPING:
            # -mu_d (v_i - <v>_i), <v>_i the Shepard average over the kinematic support (Eq. 86 with v_ij)
            weight_sum = volumes[i] * value_shape(0.0)
            mx = weight_sum * velocity[i, 0]
            my = weight_sum * velocity[i, 1] if dim > 1 else 0.0
            mz = weight_sum * velocity[i, 2] if dim > 2 else 0.0
            for slot in range(counts[i]):
                j = indices[i, slot]
                if not is_kinematic[j]:
                    continue
                sx, sy, sz, r2 = _separation(positions, i, j, dim)
                w = volumes[j] * value_shape(np.sqrt(r2) * inverse_h)
                weight_sum += w
                mx += w * velocity[j, 0]
                if dim > 1:
                    my += w * velocity[j, 1]
                if dim > 2:
                    mz += w * velocity[j, 2]
            out[0] -= damping * (velocity[i, 0] - mx / weight_sum)
            if dim > 1:
                out[1] -= damping * (velocity[i, 1] - my / weight_sum)
            if dim > 2:
                out[2] -= damping * (velocity[i, 2] - mz / weight_sum)
        else:
            for a in range(dim):
                out[a] -= damping * velocity[i, a]


@serial
def _advance(first_step, step_count, time_step, momentum, interior, positions, velocity, acceleration, stress,
             head, total_head, saturation, conductivity, storage, porosity, volumes, kinematic_volumes,
             is_kinematic, elevation, indices, counts, smoothing_length, full_renormalisation,
             kinematic_renormalisation, gradients, head_rate, ghosts, mirror, position_mode, position_value,
             velocity_sign, acceleration_sign, stress_sign, traction_axis, codes, values, parameters, retention,
             conductivity_model, hydraulic, saturated_conductivity):
    """step_count steps of Eqs. 81-82 from step ``first_step``; all arrays updated in place."""
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    fluid_density = parameters[_P_FLUID_DENSITY]
    gravity = parameters[_P_GRAVITY]
    unit_weight = fluid_density * gravity
    bulk = parameters[_P_BULK]
    lame = parameters[_P_LAMBDA]
    shear = parameters[_P_SHEAR]
    load_full = parameters[_P_LOAD]
    ramp = parameters[_P_RAMP]
    elevation_factor = parameters[_P_ELEVATION]
    inertial_factor = parameters[_P_INERTIAL]
    scratch = np.zeros((3, 3, 3))
    rate = np.zeros(3)
    for step in range(first_step, first_step + step_count):
        now = (step + 1) * time_step
        load = load_full if ramp <= 0.0 or now >= ramp else load_full * now / ramp
        _refresh_ghosts(positions, velocity, acceleration, stress, head, total_head, saturation, conductivity,
                        porosity, volumes, kinematic_volumes, is_kinematic, elevation, ghosts, mirror, position_mode,
                        position_value, velocity_sign, acceleration_sign, stress_sign, traction_axis, codes, values,
                        load, unit_weight, elevation_factor, retention, conductivity_model, hydraulic,
                        saturated_conductivity)
        for slot in range(interior.shape[0]):
            i = interior[slot]
            _renormalisation_at(i, positions, volumes, indices, counts, smoothing_length, scale,
                                full_renormalisation)
            _renormalisation_at(i, positions, kinematic_volumes, indices, counts, smoothing_length, scale,
                                kinematic_renormalisation)
        # rates from the half-step velocities (Eq. 81)
        for slot in range(interior.shape[0]):
            i = interior[slot]
            velocity_gradient_at(i, velocity, positions, kinematic_volumes, indices, counts, smoothing_length,
                                  scale, kinematic_renormalisation, gradients[slot])
            divergence = gradients[slot, 0, 0] + gradients[slot, 1, 1] + gradients[slot, 2, 2]
            seepage = _diffusion_at(i, total_head, conductivity, positions, volumes, indices, counts,
                                    smoothing_length, scale, full_renormalisation)
            inertial = 0.0
            if inertial_factor != 0.0:
                inertial = _inertial_flux_divergence(i, acceleration, conductivity, positions, volumes, indices,
                                                     counts, smoothing_length, scale, full_renormalisation,
                                                     gravity)
            head_rate[slot] = (seepage + inertial_factor * inertial - saturation[i] * divergence) / storage[i]
        for slot in range(interior.shape[0]):
            i = interior[slot]
            elastic_update(stress[i], gradients[slot], time_step, lame, shear, scratch)
            divergence = gradients[slot, 0, 0] + gradients[slot, 1, 1] + gradients[slot, 2, 2]
            porosity[i] += time_step * (1.0 - porosity[i]) * divergence
            volumes[i] += time_step * volumes[i] * divergence
            kinematic_volumes[i] = volumes[i]
            head[i] += time_step * head_rate[slot]
            total_head[i] = head[i] + elevation[i]
            saturation[i] = saturation_of(head[i], retention, hydraulic)
            conductivity[i] = conductivity_of(head[i], retention, conductivity_model, hydraulic,
                                              saturated_conductivity)
            storage[i] = storage_of(head[i], retention, hydraulic, porosity[i], unit_weight, bulk)
        _refresh_ghosts(positions, velocity, acceleration, stress, head, total_head, saturation, conductivity,
                        porosity, volumes, kinematic_volumes, is_kinematic, elevation, ghosts, mirror, position_mode,
                        position_value, velocity_sign, acceleration_sign, stress_sign, traction_axis, codes, values,
                        load, unit_weight, elevation_factor, retention, conductivity_model, hydraulic,
                        saturated_conductivity)
        for slot in range(interior.shape[0]):
            i = interior[slot]
            _momentum_at(i, momentum, positions, velocity, acceleration, stress, head, total_head, saturation,
                         conductivity, porosity, volumes, is_kinematic, indices, counts, smoothing_length, scale,
                         full_renormalisation, parameters, rate)
            gradients[slot, 0, 0] = rate[0]  # reuse as scratch for the new accelerations
            gradients[slot, 0, 1] = rate[1]
            gradients[slot, 0, 2] = rate[2]
        for slot in range(interior.shape[0]):
            i = interior[slot]
            for a in range(dim):
                acceleration[i, a] = gradients[slot, 0, a]
                velocity[i, a] += time_step * acceleration[i, a]
                positions[i, a] += time_step * velocity[i, a]


def _ghost_rules(lattice, lower, upper, mechanical, hydraulic_sets, elevation_factor):
    """Per-ghost position modes, parities, traction axes and the hydraulic codes/values of each stage."""
    positions = lattice.positions
    ghosts, mirror = lattice.ghosts, lattice.mirror
    dim = positions.shape[1]
    count = ghosts.size
    position_mode = np.zeros((count, dim), dtype=np.int64)
    position_value = np.zeros((count, dim))
    velocity_sign = np.ones((count, dim))
    stress_sign = np.ones((count, 3, 3))
    traction_axis = np.full(count, -1, dtype=np.int64)
    hydraulic = [(np.full((count, dim), IMPERVIOUS, dtype=np.int64), np.zeros((count, dim)), np.ones((count, dim)))
                 for _ in hydraulic_sets]
    for axis in range(dim):
        for side, beyond in enumerate((positions[ghosts, axis] < lower[axis], positions[ghosts, axis] > upper[axis])):
            if not beyond.any():
                continue
            face = FACES[dim][axis][side]
            plane = (lower, upper)[side][axis]
            kind = MECHANICAL_CODES[mechanical.get(face, "fixed")]
            if kind == TRACTION:
                position_mode[beyond, axis] = OFFSET
                position_value[beyond, axis] = positions[ghosts[beyond], axis] - positions[mirror[beyond], axis]
                traction_axis[beyond] = axis
            else:
                position_mode[beyond, axis] = REFLECT
                position_value[beyond, axis] = plane
            if kind == FIXED:
                velocity_sign[beyond, :] *= -1.0
                for _, _, signs in hydraulic:
                    signs[beyond, :] *= -1.0
            else:
                if kind == SLIP:
                    velocity_sign[beyond, axis] *= -1.0
                    for _, _, signs in hydraulic:
                        signs[beyond, axis] *= -1.0
                for b in range(3):
                    if b != axis:
                        stress_sign[beyond, axis, b] *= -1.0
                        stress_sign[beyond, b, axis] *= -1.0
            for (codes, values, signs), conditions in zip(hydraulic, hydraulic_sets):
                condition = conditions.get(face, FaceCondition("impervious"))
                if kind == TRACTION and condition.kind == "impervious":
                    # no inertial Darcy flux -k a_n / g through an impervious loaded face
                    signs[beyond, axis] *= -1.0
                if condition.kind == "head":
                    vertical = positions[ghosts[beyond], dim - 1].copy()
                    if axis == dim - 1:
                        vertical[:] = plane
                    codes[beyond, axis] = HEAD
                    values[beyond, axis] = condition.value + elevation_factor * vertical
                elif condition.kind != "impervious":
                    raise ValueError(f"boundaries.{face} = {condition.kind!r}: the coupled solver takes "
                                     "'impervious' or 'head' faces")
    return position_mode, position_value, velocity_sign, stress_sign, traction_axis, hydraulic


class CoupledColumn:
    """A soil box whose skeleton deforms with its pore pressure (module docstring), SI units.

    lower/upper: box corners (m); spacing dx (m); smoothing_length (m); skeleton: a :class:`Skeleton`;
    model: a :class:`sph.hydraulics.HydraulicModel`; porosity (-); fluid_bulk_modulus K_f (Pa);
    mechanical: face -> "fixed", "slip" or "traction" (faces not named are fixed);
    undrained / drained: face -> :class:`sph.boundaries.FaceCondition` before and after ``stage_time``
    (s; faces not named are impervious); initial_head: function of positions (n, dim) -> h (m);
    initial_stress: isotropic effective stress (Pa, tension positive).
    """

    def __init__(self, lower, upper, spacing, smoothing_length, skeleton, model, porosity, fluid_bulk_modulus,
                 mechanical, undrained, drained, stage_time, initial_head=None, initial_stress=0.0, skin=0.0,
                 fluid_density=1000.0, gravity=9.81, stress_regularisation_interval=0):
        if not 0.0 < porosity < 1.0:
            raise ValueError(f"porosity = {porosity!r}: must lie in (0, 1)")
        if not fluid_bulk_modulus > 0.0:
            raise ValueError(f"fluid_bulk_modulus = {fluid_bulk_modulus!r}: must be positive (Pa)")
        if not stage_time >= 0.0:
            raise ValueError(f"stage_time = {stage_time!r}: must be non-negative (s)")
        lower = np.asarray(lower, dtype=np.float64)
        upper = np.asarray(upper, dtype=np.float64)
        dim = lower.size
        names = [name for pair in FACES[dim] for name in pair]
        for face, kind in mechanical.items():
            if face not in names:
                raise ValueError(f"mechanical boundary {face!r}: a {dim}D box has {', '.join(names)}")
            if kind not in MECHANICAL_CODES:
                raise ValueError(f"mechanical boundary {face} = {kind!r}: use one of {', '.join(MECHANICAL_CODES)}")
        if skeleton.load != 0.0 and "traction" not in mechanical.values():
            raise ValueError(f"load = {skeleton.load!r} Pa: no face has a 'traction' condition to carry it")
        lattice = box_with_ghosts(lower, upper, spacing, smoothing_length, skin, undrained)
        box_with_ghosts(lower, upper, spacing, smoothing_length, skin, drained)  # validates the face names
        self.lattice = lattice
        self.skeleton = skeleton
        self.model = model
        self.spacing = float(spacing)
        self.smoothing_length = float(smoothing_length)
        self.fluid_density = float(fluid_density)
        self.gravity = float(gravity)
        self.unit_weight = self.fluid_density * self.gravity
        self.bulk_modulus = float(fluid_bulk_modulus)
        self.stage_time = float(stage_time)
        self.elevation_factor = 1.0 if skeleton.self_weight else 0.0
        (self.position_mode, self.position_value, self.velocity_sign, self.stress_sign, self.traction_axis,
         stages) = _ghost_rules(lattice, lower, upper, dict(mechanical), (dict(undrained), dict(drained)),
                                self.elevation_factor)
        self.stage_codes = stages
        positions = lattice.positions.copy()
        count = positions.shape[0]
        self.positions = positions
        self.interior = np.flatnonzero(~lattice.is_ghost)
        self.initial_positions = positions[self.interior].copy()
        self.volumes = lattice.volumes.copy()
        self.is_kinematic = np.ones(count, dtype=np.bool_)
        self.is_kinematic[lattice.ghosts[self.traction_axis >= 0]] = False
        self.kinematic_volumes = np.where(self.is_kinematic, self.volumes, 0.0)
        self.porosity = np.full(count, float(porosity))
        self.velocity = np.zeros((count, dim))
        self.acceleration = np.zeros((count, dim))
        self.stress = np.zeros((count, 3, 3))
        for a in range(3):
            self.stress[:, a, a] = initial_stress
        self.head = np.zeros(count)
        if initial_head is not None:
            self.head[self.interior] = np.asarray(initial_head(positions[self.interior]), dtype=np.float64)
        self.elevation = self.elevation_factor * positions[:, dim - 1]
        self.total_head = self.head + self.elevation
        self.saturated_conductivity = float(model.saturated_conductivity)
        self.saturation = np.zeros(count)
        self.conductivity = np.zeros(count)
        self.storage = np.ones(count)
        self._hydraulic_state()
        self.neighbours = build_neighbour_list(positions, smoothing_length, skin)
        self.full_renormalisation = np.zeros((count, dim, dim))
        self.kinematic_renormalisation = np.zeros((count, dim, dim))
        self.gradients = np.zeros((self.interior.size, 3, 3))
        self.head_rate = np.zeros(self.interior.size)
        lame, shear = lame_constants(skeleton.young_modulus, skeleton.poisson_ratio)
        self.parameters = np.zeros(20)
        self.parameters[[_P_LAMBDA, _P_SHEAR, _P_SOLID_DENSITY, _P_FLUID_DENSITY, _P_GRAVITY, _P_BULK]] = (
            lame, shear, skeleton.solid_density, self.fluid_density, self.gravity, self.bulk_modulus)
        self.parameters[_P_DAMPING] = damping_coefficient(skeleton.damping, skeleton.young_modulus,
                                                          skeleton.solid_density, smoothing_length)
        self.parameters[[_P_LOAD, _P_RAMP, _P_VISCOSITY_ALPHA, _P_VISCOSITY_BETA]] = (
            skeleton.load, skeleton.ramp_duration, skeleton.viscosity_alpha, skeleton.viscosity_beta)
        self.parameters[[_P_STRESS_EPSILON, _P_STRESS_EXPONENT, _P_SPACING]] = (
            skeleton.stress_epsilon, skeleton.stress_exponent, spacing)
        self.parameters[_P_BODY] = 1.0 if skeleton.self_weight else 0.0
        self.parameters[_P_ELEVATION] = self.elevation_factor
        self.parameters[_P_INERTIAL] = 1.0 if skeleton.inertial_seepage else 0.0
        self.parameters[_P_DAMPING_FORM] = DAMPING_FORMS[skeleton.damping_form]
        self.parameters[_P_DAMPING_END] = np.inf if skeleton.damping_duration is None else skeleton.damping_duration
        self._damping = self.parameters[_P_DAMPING]
        self.parameters[_P_SOUND] = self.wave_speed()
        self.momentum = MOMENTUM_EQUATIONS[skeleton.momentum]
        if int(stress_regularisation_interval) < 0:
            raise ValueError(f"stress_regularisation_interval = {stress_regularisation_interval!r}: must be >= 0")
        self.stress_regularisation_interval = int(stress_regularisation_interval)
        self.step = 0

    def regularise_stress(self):
        """Eq. 87 on the soil particles' effective stress: the Shepard average over each support."""
        count = self.positions.shape[0]
        values = np.ascontiguousarray(self.stress.reshape(count, 9))
        smoothed = np.empty_like(values)
        _shepard_all(values, self.positions, self.volumes, self.neighbours.indices, self.neighbours.counts,
                     self.smoothing_length, smoothed)
        self.stress[self.interior] = smoothed[self.interior].reshape(-1, 3, 3)

    def _hydraulic_state(self):
        retention, conductivity_model = self.model.codes
        parameters = self.model.parameters
        _hydraulic_fields(self.head, self.interior, retention, conductivity_model, parameters,
                          self.saturated_conductivity, self.porosity, self.unit_weight, self.bulk_modulus,
                          self.saturation, self.conductivity, self.storage)

    # ------------------------------------------------------------------
    def densities(self):
        """(solid-mixture density (1 - phi) rho_s, mixture density rho_t) of the soil particles (kg/m^3)."""
        phi = self.porosity[self.interior]
        solid = (1.0 - phi) * self.skeleton.solid_density
        return solid, solid + phi * self.saturation[self.interior] * self.fluid_density

    def fluid_stiffness(self):
        """Largest S_r^2 gamma_f / C_r over the soil particles (Pa): the pore fluid's share of the P-wave modulus."""
        interior = self.interior
        return float(np.max(self.saturation[interior] ** 2 * self.unit_weight / self.storage[interior]))

    def wave_speed(self):
        """Undrained P-wave speed sqrt((E_oed + S_r^2 gamma_f / C_r) / rho) (m/s), rho the momentum equation's."""
        solid, mixture = self.densities()
        density = solid if self.skeleton.momentum == "solid" else mixture
        return float(np.sqrt((self.skeleton.constrained_modulus + self.fluid_stiffness()) / np.min(density)))

    def stable_time_step(self):
        """Eq. 85: min of Eq. 83 (undrained P-wave speed) and Eq. 84 at the current state (s)."""
        solid = SOLID_COURANT * self.smoothing_length / self.wave_speed()
        interior = self.interior
        slope = self.model.saturation_slope(self.head[interior])
        fluid = fluid_time_step(self.smoothing_length, self.porosity[interior], self.conductivity[interior], slope,
                                self.bulk_modulus, self.unit_weight, FLUID_COURANT)
        return min(solid, fluid)

    def pore_pressure(self):
        """p = gamma_f h of the soil particles (Pa)."""
        return self.unit_weight * self.head[self.interior]

    def displacement(self):
        """Displacement of the soil particles since the start (m), (n, dim)."""
        return self.positions[self.interior] - self.initial_positions

    def surface_displacement(self, face="top"):
        """Mean displacement normal to ``face`` (m, positive outward), extrapolated from the two outer layers.

        The outer layer sits dx/2 inside the face; linear extrapolation from the two outer layers puts
        the value on the face to second order (the settlement of the paper's Fig. 5 is the surface's).
        """
        dim = self.positions.shape[1]
        axis = [a for a in range(dim) if face in FACES[dim][a]][0]
        side = FACES[dim][axis].index(face)
        start = self.initial_positions[:, axis]
        order = np.unique(np.round(start / self.spacing, 6))
        outer, inner = (order[-1], order[-2]) if side == 1 else (order[0], order[1])
        shift = self.displacement()[:, axis] * (1.0 if side == 1 else -1.0)
        layer = np.round(start / self.spacing, 6)
        u_outer = shift[layer == outer].mean()
        u_inner = shift[layer == inner].mean()
        return float(u_outer + 0.5 * (u_outer - u_inner))

    def snapshot(self):
        """Per-soil-particle fields (SI): pore pressure, head, stresses, displacement, velocity, porosity."""
        interior = self.interior
        dim = self.positions.shape[1]
        axes = ("z",) if dim == 1 else (("x", "z") if dim == 2 else ("x", "y", "z"))
        displacement = self.displacement()
        pressure = self.pore_pressure()
        saturation = self.saturation[interior]
        fields = {"pore_pressure": pressure, "head": self.head[interior].copy(),
                  "porosity": self.porosity[interior].copy(), "volume": self.volumes[interior].copy()}
        for a, name in enumerate(axes):
            fields[f"displacement_{name}"] = displacement[:, a].copy()
            fields[f"velocity_{name}"] = self.velocity[interior, a].copy()
            fields[f"effective_stress_{name}{name}"] = self.stress[interior, a, a].copy()
            fields[f"total_stress_{name}{name}"] = self.stress[interior, a, a] - saturation * pressure
        if dim > 1:
            fields["effective_stress_xz"] = self.stress[interior, 0, dim - 1].copy()
        return fields

    def _stage(self, step, time_step):
        """Hydraulic codes and values in force during ``step`` (the drained set from stage_time on)."""
        drained = (step + 1) * time_step > self.stage_time + 0.5 * time_step
        return self.stage_codes[1] if drained else self.stage_codes[0]

    def iterate(self, time_step, output_steps, progress=None, check_every=None):
        """Yield ``(step, snapshot)`` at each of ``output_steps`` (increasing ints).

        Raises StabilityError when ``time_step`` exceeds Eq. 85, FloatingPointError when a field stops being
        finite, ValueError when the porosity leaves (0, 1); the state of the last yield is the last good one.
        """
        time_step = float(time_step)
        output_steps = np.asarray(output_steps, dtype=np.int64)
        last = int(output_steps[-1]) if output_steps.size else 0
        stage_step = int(round(self.stage_time / time_step))
        retention, conductivity_model = self.model.codes
        hydraulic = self.model.parameters
        reference = self.positions.copy()
        interval = self.stress_regularisation_interval
        if interval > 0:
            check_every = interval if check_every is None else int(np.gcd(int(check_every), interval))
        for first, todo in run_plan(output_steps, check_every):
            if todo == 0:
                yield first, self.snapshot()
                continue
            check_stable_step(time_step, self.stable_time_step(), first, "Eqs. 83-85")
            # split the chunk at the stage switch so that each piece has one set of hydraulic conditions
            pieces = [(first, todo)]
            if first < stage_step < first + todo:
                pieces = [(first, stage_step - first), (stage_step, first + todo - stage_step)]
            damping_end = self.parameters[_P_DAMPING_END]
            if np.isfinite(damping_end):
                end_step = int(round(damping_end / time_step))
                pieces = [piece for start, count in pieces for piece in (
                    [(start, end_step - start), (end_step, start + count - end_step)]
                    if start < end_step < start + count else [(start, count)])]
            for start, count in pieces:
                self.parameters[_P_DAMPING] = self._damping if (start + 1) * time_step <= damping_end + 0.5 * time_step else 0.0
                codes, values, acceleration_sign = self._stage(start, time_step)
                _advance(start, count, time_step, self.momentum, self.interior, self.positions, self.velocity,
                         self.acceleration, self.stress, self.head, self.total_head, self.saturation,
                         self.conductivity, self.storage, self.porosity, self.volumes, self.kinematic_volumes,
                         self.is_kinematic, self.elevation, self.neighbours.indices, self.neighbours.counts,
                         self.smoothing_length, self.full_renormalisation, self.kinematic_renormalisation,
                         self.gradients, self.head_rate, self.lattice.ghosts, self.lattice.mirror,
                         self.position_mode, self.position_value, self.velocity_sign, acceleration_sign,
                         self.stress_sign, self.traction_axis, codes, values, self.parameters, retention, conductivity_model,
                         hydraulic, self.saturated_conductivity)
            self.step = first + todo
            if interval > 0 and self.step % interval == 0:
                self.regularise_stress()
            interior = self.interior
            if not (np.all(np.isfinite(self.head[interior])) and np.all(np.isfinite(self.stress[interior]))
                    and np.all(np.isfinite(self.velocity[interior]))):
                raise FloatingPointError(f"head, stress or velocity is not finite at step {self.step} "
                                         f"(t = {self.step * time_step:.6g} s)")
            porosity = self.porosity[interior]
            if np.any(porosity <= 0.0) or np.any(porosity >= 1.0):
                bad = int(np.flatnonzero((porosity <= 0.0) | (porosity >= 1.0))[0])
                raise ValueError(f"porosity = {porosity[bad]!r} outside (0, 1) at soil particle {bad}, step "
                                 f"{self.step}")
            if max_displacement(self.positions, reference) > 0.5 * self.neighbours.skin:
                self.neighbours = rebuild_neighbour_list(self.neighbours, self.positions, self.smoothing_length)
                reference = self.positions.copy()
            if progress is not None:
                progress(self.step, last)


@serial
def _hydraulic_fields(head, interior, retention, conductivity_model, parameters, saturated_conductivity, porosity,
                      unit_weight, bulk_modulus, saturation, conductivity, storage):
    for slot in range(interior.shape[0]):
        i = interior[slot]
        saturation[i] = saturation_of(head[i], retention, parameters)
        conductivity[i] = conductivity_of(head[i], retention, conductivity_model, parameters, saturated_conductivity)
        storage[i] = storage_of(head[i], retention, parameters, porosity[i], unit_weight, bulk_modulus)

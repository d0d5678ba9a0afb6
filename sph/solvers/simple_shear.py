r"""The SPH simple-shear test of the soil model (paper Sec. 4.1, Fig. 4a).

A square block of particles with the same soil; those in the outer ring
(beyond ``free_half_width`` in x or y) are driven with :math:`v_x = \vartheta y`,
:math:`v_y = 0`; those inside move freely under the dry-soil momentum
equation (Eq. 34 without pore fluid or gravity),

.. math:: \frac{d\mathbf{v}_i}{dt} = \frac{1}{\rho_i}(\nabla\cdot\boldsymbol\sigma)_i,

with the symmetric divergence of Eq. 72 as the paper prints it, on the raw kernel gradient. (The coupled
solver corrects it by :math:`(M_i^{-1} + M_j^{-1})/2` so that gravity balances it, docs/decisions.md D68. The
block has no body force, and at the driven ring's outer edge, within a support of the free particles,
:math:`M_j^{-1}` is far from the identity: there the corrected sum of a uniform stress is not zero, and
the block's end stress came out 12 % off the material point's, against 0.17 % raw; docs/findings.md F34.) Every particle's stress follows the
model of :mod:`sph.models.drucker_prager` (Table 2 with the Jaumann rate), driven by
the velocity gradient :math:`L_i = \sum_j V_j (\mathbf{v}_j - \mathbf{v}_i)\otimes\hat\nabla_i W_{ij}`
(the corrected gradient, Eq. 71, exact for the linear driven field on any
support). Plane strain: :math:`L_{zz} = 0` and :math:`\sigma_{zz}` evolves.

Time integration: kick-drift-kick leap-frog (Eqs. 81-82): half kick with
the old acceleration, drift, velocity gradient from the mid-step velocities,
stress update, acceleration, half kick. Neighbour lists are rebuilt when a
particle has moved half the skin; the renormalisation matrices are rebuilt
every step (the particles move). Density and volumes stay constant (the
driven ring fixes the volume of the block).

Output: the volume-averaged stress of the free particles against the
engineering shear strain :math:`\gamma = \vartheta t`.

Bounds. The test is quasi-static: the driven ring's largest speed, :math:`\vartheta` times half the box
height, must stay below :data:`DRIVEN_SPEED_FRACTION` of the P-wave speed
:math:`c_P = \sqrt{(K + 4G/3)/\rho}` (:meth:`SimpleShear.iterate` refuses a faster ring). The ring shears
the block by :math:`\vartheta L/c_P` = (driven speed / c_P) per wave crossing of the half box L, so the
free block follows it, in equilibrium, only where that strain increment is small; at a tenth of c_P
the block lags the ring by a shear strain of 0.1 per crossing, and at 1e8 1/s the free particles never
see the ring (the shear stress stays zero). Every step checks that every particle's speed stays below
:data:`SPEED_MULTIPLE` c_P (a strain of one in a wave, v = eps c) and its stress is finite, and stops at
the first step outside with :class:`sph.core.integrate.OutOfBoundsError`.
"""

from collections import namedtuple

import numpy as np

from sph.core.integrate import SOLID_COURANT, out_of_bounds
from sph.core.jit import parallel, prange, serial
from sph.core.kernels import gradient_shape, normalisation
from sph.core.neighbours import build_neighbour_list, max_displacement, neighbour_at, rebuild_neighbour_list
from sph.core.operators import divergence_all, renormalisation_all, separation
from sph.models.drucker_prager import update_stresses
from sph.models.mechanics import velocity_gradient_at

#: The largest driven speed, in units of the P-wave speed, of a quasi-static test (module docstring).
DRIVEN_SPEED_FRACTION = 0.1
#: The bound of every particle's speed checked at every step, in units of the P-wave speed (module docstring).
SPEED_MULTIPLE = 1.0

#: The state of the compiled loop (SI units): positions (m), velocity (m/s), acceleration (m/s^2), each (n, dim);
#: driven (bool, the ring), volumes (m^3), masses (kg), densities (kg/m^3), each (n,); stresses (n, 3, 3) (Pa)
#: and the Drucker-Prager states of :func:`sph.models.drucker_prager.update_stresses`.
ShearParticles = namedtuple("ShearParticles", [
    "positions", "velocity", "acceleration", "driven", "volumes", "masses", "densities", "stresses", "states"])

#: Work arrays of a step: M^-1 (n, dim, dim), velocity gradients (n, 3, 3), the in-plane stresses (n, dim, dim),
#: the stress divergence (n, dim) and identity matrices (n, dim, dim), which make the divergence the raw Eq. 72.
ShearScratch = namedtuple("ShearScratch", ["renormalisation", "gradients", "in_plane", "divergence", "identity"])

#: The drive and its controls: the ring's shear rate (1/s), Monaghan's alpha (-), the sound speed (m/s) of the
#: viscosity and the bound of every particle's speed (m/s).
ShearControls = namedtuple("ShearControls", ["shear_rate", "viscosity", "sound_speed", "speed_limit"])


@serial
def first_unbounded(velocity, stresses, speed_limit):
    """Index of the first particle whose speed |v| (m/s) exceeds ``speed_limit`` or whose velocity or stress
    is not finite; -1 if none."""
    for i in range(velocity.shape[0]):
        speed_squared = 0.0
        finite = True
        for a in range(velocity.shape[1]):
            speed_squared += velocity[i, a] * velocity[i, a]
        for a in range(3):
            for b in range(3):
                finite = finite and np.isfinite(stresses[i, a, b])
        if not (finite and speed_squared <= speed_limit * speed_limit):
            return i
    return -1


@parallel
def _velocity_gradients(velocity, positions, volumes, indices, counts, smoothing_length, renormalisation, out):
    """L_i^ab = sum_j V_j (v_j^a - v_i^a) grad-hat^b W_ij, into out (n, 3, 3) (1/s); out-of-plane zero."""
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    for i in prange(positions.shape[0]):
        velocity_gradient_at(i, velocity, positions, volumes, indices, counts, smoothing_length, scale,
                             renormalisation, out[i])


@parallel
def _artificial_viscosity(velocity, positions, masses, densities, indices, counts, smoothing_length, coefficient,
                          sound_speed, driven, divergence):
    """Subtract rho_i sum_j m_j Pi_ij grad W_ij from ``divergence`` (the viscous part of C_ij in Eq. 77).

    Monaghan's Pi_ij = -coefficient c h mu_ij / rho_ij for approaching pairs, mu_ij = v_ij . x_ij / (r^2 / h +
    0.01 h) (Bui et al. 2008); it vanishes for a homogeneous flow, whose pairs cancel symmetrically.
    """
    dim = positions.shape[1]
    scale = normalisation(smoothing_length, dim) / smoothing_length**2
    inverse_h = 1.0 / smoothing_length
    for i in prange(positions.shape[0]):
        if driven[i]:
            continue
        for slot in range(counts[i]):
            j = neighbour_at(indices, i, slot)
            sx, sy, sz, r2 = separation(positions, i, j, dim)
            approach = (velocity[i, 0] - velocity[j, 0]) * sx
            if dim > 1:
                approach += (velocity[i, 1] - velocity[j, 1]) * sy
            if approach >= 0.0:
                continue
            mu = smoothing_length * approach / (r2 + 0.01 * smoothing_length**2)
            pi = coefficient * sound_speed * mu / (0.5 * (densities[i] + densities[j]))
            factor = masses[j] * scale * gradient_shape(np.sqrt(r2) * inverse_h) * densities[i]
            divergence[i, 0] += factor * pi * sx
            if dim > 1:
                divergence[i, 1] += factor * pi * sy


@serial
def _advance(step_count, time_step, particles, indices, counts, smoothing_length, scratch, parameters, modes,
             controls):
    """step_count kick-drift-kick steps (module docstring) of ``time_step`` (s) on the :class:`ShearParticles`,
    with the :class:`ShearScratch` and :class:`ShearControls`; returns (steps, particle): step_count and -1, or
    the number of the first step (1 ..) after which a particle is faster than ``speed_limit`` (m/s) or has a
    stress that is not finite (:func:`first_unbounded`), and that particle; the arrays then hold that step's
    state."""
    positions, velocity, acceleration, driven = (particles.positions, particles.velocity, particles.acceleration,
                                                 particles.driven)
    volumes, masses, densities = particles.volumes, particles.masses, particles.densities
    stresses, states = particles.stresses, particles.states
    identity = scratch.identity
    renormalisation, gradients, in_plane, divergence = (scratch.renormalisation, scratch.gradients, scratch.in_plane,
                                                        scratch.divergence)
    shear_rate, viscosity = controls.shear_rate, controls.viscosity
    sound_speed, speed_limit = controls.sound_speed, controls.speed_limit
    dim = positions.shape[1]
    count = positions.shape[0]
    active = np.ones(count, dtype=np.bool_)
    for done in range(step_count):
        for i in range(count):
            if driven[i]:
                velocity[i, 0] = shear_rate * positions[i, 1]
                velocity[i, 1] = 0.0
            else:
                for a in range(dim):
                    velocity[i, a] += 0.5 * time_step * acceleration[i, a]
        for i in range(count):
            for a in range(dim):
                positions[i, a] += time_step * velocity[i, a]
        renormalisation_all(positions, volumes, indices, counts, smoothing_length, renormalisation)
        _velocity_gradients(velocity, positions, volumes, indices, counts, smoothing_length, renormalisation,
                            gradients)
        update_stresses(stresses, gradients, time_step, states, parameters, active, modes)
        for i in range(count):
            for a in range(dim):
                for b in range(dim):
                    in_plane[i, a, b] = stresses[i, a, b]
        divergence_all(in_plane, masses, densities, positions, indices, counts, smoothing_length, identity,
                       divergence)
        if viscosity > 0.0:
            _artificial_viscosity(velocity, positions, masses, densities, indices, counts, smoothing_length,
                                  viscosity, sound_speed, driven, divergence)
        for i in range(count):
            if driven[i]:
                continue
            for a in range(dim):
                acceleration[i, a] = divergence[i, a] / densities[i]
                velocity[i, a] += 0.5 * time_step * acceleration[i, a]
        outside = first_unbounded(velocity, stresses, speed_limit)
        if outside >= 0:
            return done + 1, outside
    return step_count, -1


class SimpleShear:
    """Simple shear of a block of ``model`` soil (a :class:`sph.models.drucker_prager.DruckerPrager`), SI units.

    lower, upper: corners of the block (m, 2D); ring_width: width of the
    driven ring (m, at least one kernel support); spacing dx (m);
    smoothing_ratio h/dx; density (kg/m^3); shear_rate theta (1/s), with
    v_x = theta (y - y_centre); suction (Pa); fines_content (-);
    initial_stress: isotropic effective stress (Pa, compression negative).
    """

    def __init__(self, model, lower, upper, ring_width, spacing, smoothing_ratio, density, shear_rate, suction,
                 fines_content, initial_stress, skin_ratio=0.2, artificial_viscosity=0.1):
        lower = np.asarray(lower, dtype=np.float64)
        upper = np.asarray(upper, dtype=np.float64)
        if lower.shape != (2,) or upper.shape != (2,) or np.any(upper <= lower):
            raise ValueError(f"lower = {lower.tolist()}, upper = {upper.tolist()}: need a 2D box, upper above lower")
        smoothing_length = smoothing_ratio * spacing
        if ring_width < 2.0 * smoothing_length:
            raise ValueError(f"ring_width = {ring_width!r} m: the driven ring must be at least one kernel support "
                             f"(2 h = {2 * smoothing_length:.6g} m) wide")
        if np.any(upper - lower <= 2.0 * ring_width + spacing):
            raise ValueError(f"ring_width = {ring_width!r} m: leaves no free particles in the box")
        if not density > 0.0:
            raise ValueError(f"density = {density!r}: must be positive (kg/m^3)")
        counts = np.rint((upper - lower) / spacing).astype(int)
        axes = [lower[a] + (np.arange(counts[a]) + 0.5) * spacing for a in range(2)]
        x, y = np.meshgrid(*axes, indexing="ij")
        self.centre = 0.5 * (lower + upper)
        self.positions = np.ascontiguousarray(np.stack([x.ravel(), y.ravel()], axis=1) - self.centre)
        n = self.positions.shape[0]
        half = 0.5 * (upper - lower) - ring_width
        self.driven = np.any(np.abs(self.positions) > half, axis=1)
        self.model = model
        self.parameters = model.vector
        self.smoothing_length = smoothing_length
        self.skin = skin_ratio * smoothing_length
        self.volumes = np.full(n, spacing**2)
        self.densities = np.full(n, float(density))
        self.masses = self.volumes * self.densities
        self.shear_rate = float(shear_rate)
        self.velocity = np.zeros((n, 2))
        self.velocity[:, 0] = self.shear_rate * self.positions[:, 1]
        self.acceleration = np.zeros((n, 2))
        self.stresses = np.zeros((n, 3, 3))
        for a in range(3):
            self.stresses[:, a, a] = initial_stress
        self.states = np.zeros((n, 3))
        self.states[:, 1] = suction
        self.states[:, 2] = fines_content
        self.modes = np.zeros(n, dtype=np.int64)
        self.gradients = np.zeros((n, 3, 3))
        self.in_plane = np.zeros((n, 2, 2))
        self.divergence = np.zeros((n, 2))
        self.neighbours = build_neighbour_list(self.positions, smoothing_length, self.skin)
        self.renormalisation = np.zeros((n, 2, 2))
        self.identity = np.ascontiguousarray(np.broadcast_to(np.eye(2), (n, 2, 2)))
        wave_speed = np.sqrt((model.bulk_modulus + 4.0 * model.shear_modulus / 3.0) / density)
        #: Eq. 83 with the P-wave speed (s)
        self.stable_time_step = SOLID_COURANT * smoothing_length / wave_speed
        self.sound_speed = float(wave_speed)
        #: the driven ring's largest speed, theta times half the box height (m/s)
        self.driven_speed = abs(self.shear_rate) * 0.5 * float(upper[1] - lower[1])
        #: the largest quasi-static driven speed, DRIVEN_SPEED_FRACTION c_P (m/s), and its shear rate (1/s)
        self.driven_speed_bound = DRIVEN_SPEED_FRACTION * self.sound_speed
        self.shear_rate_bound = self.driven_speed_bound / (0.5 * float(upper[1] - lower[1]))
        #: the bound of every particle's speed checked at every step, SPEED_MULTIPLE c_P (m/s)
        self.speed_limit = SPEED_MULTIPLE * self.sound_speed
        if not artificial_viscosity >= 0.0:
            raise ValueError(f"artificial_viscosity = {artificial_viscosity!r}: must be non-negative")
        self.artificial_viscosity = float(artificial_viscosity)

    def _bounds_error(self, particle, step, time_step):
        """The OutOfBoundsError of particle ``particle`` after ``step``: its stress not finite, or its speed."""
        time = step * time_step
        for a in range(3):
            for b in range(3):
                if not np.isfinite(self.stresses[particle, a, b]):
                    return out_of_bounds(f"stress_{'xyz'[a]}{'xyz'[b]}", particle, self.stresses[particle, a, b],
                                         (-np.inf, np.inf), step, time)
        largest = np.max(np.abs(self.velocity[particle]))
        speed = largest * np.linalg.norm(self.velocity[particle] / largest)  # no overflow of the squares
        return out_of_bounds("speed", particle, speed, (0.0, self.speed_limit), step, time,
                             reason=f"{SPEED_MULTIPLE:g} times the P-wave speed {self.sound_speed:.6g} m/s")

    def free_average(self):
        """Volume average of the free particles' stress (3x3, Pa) and plastic strain (-)."""
        free = ~self.driven
        weights = self.volumes[free] / self.volumes[free].sum()
        return np.tensordot(weights, self.stresses[free], axes=1), float(weights @ self.states[free, 0])

    def snapshot(self):
        """Per-particle fields (SI): stress components, accumulated plastic strain, driven flag, velocity."""
        return {
            "stress_xx": self.stresses[:, 0, 0].copy(), "stress_yy": self.stresses[:, 1, 1].copy(),
            "stress_zz": self.stresses[:, 2, 2].copy(), "stress_xy": self.stresses[:, 0, 1].copy(),
            "plastic_strain": self.states[:, 0].copy(), "driven": self.driven.astype(np.float64),
            "velocity_x": self.velocity[:, 0].copy(), "velocity_y": self.velocity[:, 1].copy(),
        }

    def iterate(self, time_step, output_steps, progress=None):
        """Yield ``(step, snapshot)`` at each of ``output_steps``; :class:`sph.core.integrate.OutOfBoundsError` (a
        FloatingPointError) at the first step with a particle faster than :attr:`speed_limit` or a stress that is
        not finite.

        ``time_step`` above the elastic bound of Eq. 83, or a driven ring faster than :attr:`driven_speed_bound`,
        raises ValueError.
        """
        time_step = float(time_step)
        if time_step > self.stable_time_step * (1.0 + 1e-12):
            raise ValueError(f"time_step = {time_step:.6g} s exceeds the stable bound of Eq. 83, "
                             f"{self.stable_time_step:.6g} s")
        if not self.driven_speed <= self.driven_speed_bound:
            raise ValueError(f"shear_rate = {self.shear_rate:.6g} 1/s drives the ring at {self.driven_speed:.6g} m/s, "
                             f"above {DRIVEN_SPEED_FRACTION:g} of the P-wave speed ({self.driven_speed_bound:.6g} m/s):"
                             f" not quasi-static")
        reference = self.positions.copy()
        speed = np.max(np.abs(self.velocity)) + 1e-300
        rebuild_every = max(1, int(0.5 * self.skin / (speed * time_step)))
        output_steps = np.asarray(output_steps, dtype=np.int64)
        last = int(output_steps[-1]) if output_steps.size else 0
        particles = ShearParticles(self.positions, self.velocity, self.acceleration, self.driven, self.volumes,
                                   self.masses, self.densities, self.stresses, self.states)
        scratch = ShearScratch(self.renormalisation, self.gradients, self.in_plane, self.divergence, self.identity)
        controls = ShearControls(float(self.shear_rate), float(self.artificial_viscosity), float(self.sound_speed),
                                 float(self.speed_limit))
        step = 0
        for target in output_steps:
            while step < target:
                todo = min(rebuild_every, int(target) - step)
                done, outside = _advance(todo, time_step, particles, self.neighbours.indices,
                                         self.neighbours.counts, self.smoothing_length, scratch, self.parameters,
                                         self.modes, controls)
                step += done
                if outside >= 0:
                    raise self._bounds_error(outside, step, time_step)
                if max_displacement(self.positions, reference) > 0.5 * self.skin:
                    self.neighbours = rebuild_neighbour_list(self.neighbours, self.positions, self.smoothing_length)
                    reference = self.positions.copy()
                if progress is not None:
                    progress(step, last)
            yield int(target), self.snapshot()

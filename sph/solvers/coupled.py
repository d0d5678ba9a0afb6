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
    buoyancy :math:`-\frac{p_i}{\bar\rho_{s,i}}\sum_j V_j (n_{f,j} - n_{f,i})\nabla_i W_{ij}`,
    :math:`n_f = \phi S_r`. The paper prints :math:`\bar m_{sj}` in that last sum, which has the wrong
    dimensions (kg instead of m^3) for a gradient of :math:`n_f`; it is :math:`V_j` here (docs/errata.md
    E18). The drag's head gradient and the buoyancy's gradient of :math:`n_f` are the raw sums
    :math:`\sum_j V_j (f_j - f_i)\nabla_i W_{ij}`, not the corrected gradient :math:`\hat\nabla` that
    Eqs. 77 and 79 print: the partial stress's divergence (Eq. 72) is not corrected either, and only raw
    sums on both sides balance the pore-pressure gradient at every spacing (docs/decisions.md D31). The solid
    acceleration inside Eq. 79 is the previous step's.
    Both add the damping of Eq. 86 and the stabilisation :math:`\mathbf{C}_{ij}` of :mod:`sph.models.mechanics`.

Pressure head, Eq. 80
    .. math:: C_{r,i}\dot h_i = \nabla\cdot(k\nabla H)_i + \sum_j V_j \frac{k_{ij}}{g}
              (\dot{\mathbf{v}}_j - \dot{\mathbf{v}}_i)\cdot\hat\nabla_i W_{ij}
              - S_{r,i}\sum_j V_j(\mathbf{v}_j - \mathbf{v}_i)\cdot\hat\nabla_i W_{ij},

    the Laplacian of Eq. 73, :math:`C_r = S_r\phi\gamma_f/K_f + \phi\, dS_r/dh`, H = h + z with self-weight
    (h alone without it: a linear problem without gravity is the excess over the geostatic state).

Skeleton
    Velocity gradient :math:`L_i = \sum_j V_j (\mathbf{v}_j - \mathbf{v}_i)\otimes\hat\nabla_i W_{ij}`
    (Eq. 71), the elastic update with the Jaumann rate of :mod:`sph.models.mechanics` (with a Drucker-Prager
    ``Skeleton.plasticity``, the trial stress of Table 2, returned by :func:`sph.models.drucker_prager.plastic_return`
    at the particle's suction :math:`-\gamma_f h` and fines content; docs/decisions.md D28), porosity by Eq. 75,
    :math:`\dot\phi = (1-\phi)\nabla\cdot\mathbf{v}_s`, and :math:`\dot V = V\nabla\cdot\mathbf{v}_s`,
    the porosity updated as :math:`1 - (1-\phi)V^n/V^{n+1}` so that deformation keeps the solid mass
    :math:`(1-\phi)\rho_s V` of each particle to round-off (docs/decisions.md D26; only erosion changes it).

Erosion (optional, ``erosion=``): porosity, fines content, fluidised fines and deposited mass of
:mod:`sph.solvers.coupled_erosion`, in one more neighbour pass per step; k_sat per particle.

Boundaries: ghost particles, images of soil particles across the box faces (:mod:`sph.core.boundaries`)
    * ``fixed`` (no-slip): velocity odd (zero on the face), stress even;
    * ``slip`` (free-slip, roller): normal velocity odd, tangential even; shear stress odd, normal even;
    * ``traction``: the ghosts are reflected across the moving face, located half the current spacing of
      the two soil layers next to it beyond the outer one (docs/findings.md F23: ghosts that kept their
      initial offset from the mirror left a strained column short of its load), and carry the total
      normal stress :math:`-q(t)` of the applied load, the shear stress odd; they are left
      out of the velocity gradient (the corrected gradient of Eq. 71 is consistent on the truncated
      support), so the load acts through the stress divergence of Eq. 72 rather than as a force on the
      top layer (docs/decisions.md D18). The load ramps linearly from 0 to q over ``ramp_duration``.
    * hydraulic: ``impervious`` (head even) or ``head`` (:math:`H_g = 2H_D - H_m`), switched at the end
      of the undrained stage (``stage_time``) from the first set of conditions to the second.

Time integration: Eqs. 81-82 (symplectic leap-frog): from the velocities of the half step, the
rates of stress, head, porosity and volume; then the accelerations from the updated stress and head;
velocity kick and position drift. The loop between two checks runs in compiled code
(:mod:`sph.solvers.coupled_step`), its loops over particles in parallel (``prange``); below
:data:`sph.solvers.coupled_step.PARALLEL_MINIMUM` soil particles it runs on one thread. Stable step
(Eq. 85): Eq. 83 with the undrained P-wave speed :math:`\sqrt{(E_{oed} + \max S_r^2\gamma_f/C_r)/\rho}`
(the skeleton's :math:`\sqrt{E/\rho_s}` of the paper ignores the pore fluid's stiffness, 190 times larger
here) and Eq. 84.
"""

import warnings
from dataclasses import dataclass

import numpy as np

from sph.core.boundaries import FACES, HEAD, IMPERVIOUS, FaceCondition, box_with_ghosts, keep_soil
from sph.core.integrate import (ADVECTION_COURANT, FLUID_COURANT, SOLID_COURANT, OutOfBoundsError, check_stable_step,
                                fluid_time_step, run_plan)
from sph.core.jit import python_function, serial, set_threads, thread_count
from sph.core.neighbours import build_neighbour_list, max_displacement, rebuild_neighbour_list
from sph.core.operators import shepard_all
from sph.models.drucker_prager import DruckerPrager
from sph.models.hydraulics import conductivity_of, saturation_of, storage_of
from sph.models.mechanics import MOMENTUM_EQUATIONS, damping_coefficient, lame_constants
from sph.models.phases import fines_content
from sph.solvers.coupled_erosion import (F_COARSE, F_CONCENTRATION, F_DEPOSIT, F_DEPOSITION, F_EROSION, F_GRADIENT,
                                         V_FLUX, V_RELATIVE, erosion_state, no_erosion)
from sph.solvers.coupled_implicit import CoupledImplicitHead
from sph.solvers.coupled_step import (ABSOLUTE_DAMPING, CARRIED_COUNT, CONCENTRATION_OUTSIDE, FINES_OUTSIDE,
                                      IN_BOUNDS, MOVING_FACE, NOT_FINITE, P_BODY, P_BULK, P_CLOCK, P_DAMPING,
                                      P_DAMPING_END, P_DAMPING_FORM, P_DIVERGENCE_LIMIT, P_ELEVATION, P_FLUID_DENSITY,
                                      P_GRAVITY, P_IMPLICIT_HEAD, P_INERTIAL, P_LAMBDA, P_LOAD, P_PLASTIC, P_PLASTICITY,
                                      P_RAMP,
                                      P_SATURATION_HIGH, P_SATURATION_LOW, P_SHEAR, P_SOLID_DENSITY, P_SOUND,
                                      P_SPACING, P_SPEED_LIMIT, P_STRESS_EPSILON, P_STRESS_EXPONENT,
                                      P_VISCOSITY_ALPHA, P_VISCOSITY_BETA, PARALLEL_MINIMUM, PARAMETER_COUNT,
                                      CONDUCTIVITY_NOT_POSITIVE, POROSITY_OUTSIDE, REFLECT, RELATIVE_DAMPING,
                                      SATURATION_OUTSIDE, STORAGE_NOT_POSITIVE, TOO_FAST,
                                      GhostRules, ImplicitMatrices, StepFields, StepMaterial, StepPairs, StepScratch,
                                      advance_implicit_in, advance_in, divergence_into, first_out_of_bounds)
from sph.solvers.inertial_seepage import InertialSeepageWarning, resolved_growth_rate, short_wave_growth_rate
from sph.solvers.erosion_settings import FRACTION_TOLERANCE, VolumeFractionError

#: Mechanical face conditions.
FIXED, SLIP, TRACTION, FREE = 0, 1, 2, 3
#: The bound of the soil particles' speed |v_s| checked at every step, in units of the largest undrained
#: P-wave speed the soil can have, at S_r = 1 (:meth:`CoupledColumn.speed_limit`). A wave carries the particle
#: speed v = eps c, eps its strain: v = c is a strain of one, which no small-strain skeleton reaches, while a
#: healthy run stays far below (1e-4 c in the shipped consolidation cases, 10 kPa on E_oed = 29 MPa); a
#: blow-up grows by a factor per step and passes it within a few steps.
SPEED_MULTIPLE = 1.0
MECHANICAL_CODES = {"fixed": FIXED, "slip": SLIP, "traction": TRACTION, "free": FREE}
DAMPING_FORMS = {"absolute": ABSOLUTE_DAMPING, "relative": RELATIVE_DAMPING}
#: Kernel gradients of the momentum pass: "corrected", (M_i^-1 + M_j^-1) / 2 grad W, so that gravity is in
#: balance with the stress divergence (docs/decisions.md D68); "raw", Eq. 72 as the paper prints it.
STRESS_DIVERGENCES = ("corrected", "raw")
#: The largest eigenvalue of M^-1 with which a particle's kernel gradients are corrected
#: (:func:`sph.solvers.coupled_step.divergence_renormalisation_into`): 1/(1 + eps) = 0.98 (1D) and 0.99 (2D) on a
#: full lattice support; about 2 in the outer layer of a free surface, 1.1-1.3 in the next ones.
DIVERGENCE_LIMIT = 1.05


@dataclass(frozen=True)
class Skeleton:
    """Soil skeleton (elastic, or elastoplastic with ``plasticity``) and loading (SI units), validated.

    young_modulus E (Pa), poisson_ratio nu (-), solid_density rho_s of the grains (kg/m^3);
    momentum "mixture" (Eq. 34) or "solid" (Eq. 36/77); load q (Pa, compression positive) on the
    traction face, ramped over ramp_duration (s); damping theta of Eq. 86 (-); artificial viscosity
    (alpha, beta) and artificial stress (epsilon, exponent n) of C_ij; self_weight: gravity acts on the
    mixture and in H = h + z; inertial_seepage: the solid-acceleration terms of Eqs. 79-80 (they make the
    equations themselves grow where M phi rho_w > K_f (rho_t - rho_w), a stiff skeleton in a soft pore fluid:
    :mod:`sph.solvers.inertial_seepage`, docs/errata.md E21, docs/findings.md F5; construction warns there);
    damping_form "absolute" (on v) or "relative" (on v minus its Shepard average); damping_duration (s): the damping
    acts until then (None: throughout), as the paper does for elastoplastic soil (Sec. 3.4.1). Eq. 86's
    mu_d = theta sqrt(E / rho_s) / h grows as 1/h: on a slow (quasi-static) motion its force rho mu_d v is a
    bias that grows at each finer spacing, so stop it once the transient it is there for has gone when the
    slow phase is what is measured (docs/findings.md F3);
    plasticity: a :class:`sph.models.drucker_prager.DruckerPrager` with the same young_modulus and poisson_ratio,
    for the suction- and erosion-dependent Drucker-Prager skeleton of Sec. 2.8 (Table 2's corrector on the elastic
    trial stress of each step); None: elastic; stress_divergence: "corrected" (the kernel gradient of the stress
    divergence, drag and buoyancy (M_i^-1 + M_j^-1) / 2 grad W, docs/decisions.md D68) or "raw" (Eq. 72 as the
    paper prints it; a column under its weight then settles with an effective stress 1/(1 + eps) of it,
    eps = 2.2 % in 1D and 1.1 % in 2D).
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
    plasticity: DruckerPrager = None
    stress_divergence: str = "corrected"

    def __post_init__(self):
        if self.stress_divergence not in STRESS_DIVERGENCES:
            raise ValueError(f"stress_divergence = {self.stress_divergence!r}: use one of "
                             f"{', '.join(STRESS_DIVERGENCES)}")
        if self.plasticity is not None:
            if not isinstance(self.plasticity, DruckerPrager):
                raise TypeError(f"plasticity = {self.plasticity!r}: give an "
                                f"sph.models.drucker_prager.DruckerPrager or None")
            for name in ("young_modulus", "poisson_ratio"):
                if getattr(self.plasticity, name) != getattr(self, name):
                    raise ValueError(f"plasticity.{name} = {getattr(self.plasticity, name)!r} differs from the "
                                     f"skeleton's {name} = {getattr(self, name)!r}: give one elastic law")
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


def _ghost_rules(lattice, lower, upper, mechanical, hydraulic_sets, elevation_factor):
    """Per-ghost position modes, parities, traction axes and the hydraulic codes/values of each stage.

    face_anchors (ghosts, dim, 2): for a ghost beyond a traction face along an axis, the soil particles of its
    mirror's lattice line next to that face (the outer one, then the one inside it), from which the moving face
    is found (:func:`sph.solvers.coupled_step.refresh_ghosts`); -1 elsewhere.
    """
    positions = lattice.positions
    ghosts, mirror = lattice.ghosts, lattice.mirror
    dim = positions.shape[1]
    count = ghosts.size
    position_mode = np.zeros((count, dim), dtype=np.int64)
    position_value = np.zeros((count, dim))
    face_anchors = np.full((count, dim, 2), -1, dtype=np.int64)
    soil = np.flatnonzero(~lattice.is_ghost)
    soil_positions = positions[soil]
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
                position_mode[beyond, axis] = MOVING_FACE
                traction_axis[beyond] = axis
                face_anchors[beyond, axis] = _face_line_ends(soil, soil_positions, positions[mirror[beyond]],
                                                             axis, side)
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
    return position_mode, position_value, face_anchors, velocity_sign, stress_sign, traction_axis, hydraulic


def _below_surface(lattice, lower, upper, mechanical, ground_surface):
    """The soil particles of the box below ``ground_surface`` ((k, 2) points (x, z), x increasing from lower[0] to
    upper[0], z within the box): a bool per soil particle. A 2D box with a free top only."""
    points = np.asarray(ground_surface, dtype=np.float64)
    if lower.size != 2:
        raise ValueError(f"ground_surface: a 2D box only, not {lower.size}D")
    if mechanical.get("top") != "free":
        raise ValueError(f"ground_surface: the top face must be 'free' (no ghosts), not {mechanical.get('top')!r}")
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 2:
        raise ValueError(f"ground_surface: give (x, z) points, at least two, got shape {points.shape}")
    if (np.any(np.diff(points[:, 0]) <= 0.0) or not np.isclose(points[0, 0], lower[0])
            or not np.isclose(points[-1, 0], upper[0])):
        raise ValueError(f"ground_surface: x must increase from {lower[0]:g} to {upper[0]:g} m, got "
                         f"{points[:, 0].tolist()}")
    if np.any(points[:, 1] <= lower[1]) or np.any(points[:, 1] > upper[1] * (1 + 1e-12)):
        raise ValueError(f"ground_surface: z must lie in ({lower[1]:g}, {upper[1]:g}] m, got {points[:, 1].tolist()}")
    soil = lattice.positions[~lattice.is_ghost]
    return soil[:, 1] < np.interp(soil[:, 0], points[:, 0], points[:, 1])


def _face_line_ends(soil, soil_positions, points, axis, side):
    """(n, 2) indices: for each of ``points`` (n, dim), the two soil particles of the lattice line along
    ``axis`` through it nearest the face ``side`` (0 lower, 1 upper): the outer one, then the next inside."""
    others = [b for b in range(soil_positions.shape[1]) if b != axis]
    tolerance = 1e-9 * (np.ptp(soil_positions) + 1.0)
    # a line is its other coordinates on the lattice, rounded; soil particles and points numbered together
    keys = np.round(np.concatenate((soil_positions, points))[:, others] / tolerance).astype(np.int64)
    line_of = np.unique(keys, axis=0, return_inverse=True)[1].ravel()
    soil_line, point_line = line_of[:soil.size], line_of[soil.size:]
    # soil particles by line, and within a line towards the face: the last two of a line are the face's
    order = np.lexsort((soil_positions[:, axis] * (1.0 if side == 1 else -1.0), soil_line))
    last = np.full(line_of.max() + 1, -1, dtype=np.int64)
    last[soil_line[order]] = np.arange(order.size)  # the last position of each line wins
    outer = last[point_line]
    if np.any(outer < 1) or np.any(soil_line[order[outer - 1]] != point_line):
        raise ValueError("a traction face needs at least two soil layers next to it")
    return np.column_stack([soil[order[outer]], soil[order[outer - 1]]])


class CoupledColumn:
    """A soil box whose skeleton deforms with its pore pressure (module docstring), SI units.

    lower/upper: box corners (m); spacing dx (m); smoothing_length (m); skeleton: a :class:`Skeleton`;
    model: a :class:`sph.models.hydraulics.HydraulicModel`; porosity (-); fluid_bulk_modulus K_f (Pa);
    mechanical: face -> "fixed", "slip", "traction" or "free" (no ghosts: a stress-free surface on a truncated
    support, impervious; faces not named are fixed);
    undrained / drained: face -> :class:`sph.core.boundaries.FaceCondition` before and after ``stage_time``
    (s; faces not named are impervious); initial_head: function of positions (n, dim) -> h (m);
    initial_stress: isotropic effective stress (Pa, tension positive), or a function of the soil particles'
    positions (n, dim) -> effective stress (n, 3, 3) (Pa), for instance a state in equilibrium with a steady
    seepage; skin (m) of the neighbour list; stress_regularisation_interval (steps, 0 = never) of Eq. 87;
    erosion: an :class:`sph.solvers.erosion_settings.ErosionSettings` to erode, deposit and transport fines
    (:mod:`sph.solvers.coupled_erosion`), with initial_fines f_c0 and initial_concentration C_0 (-, scalars or per
    soil particle); None: no erosion fields; ground_surface: (x, z) points (m) of a polyline over the box's width
    above which the soil particles are left out (2D, the top face "free": a body whose surface is free,
    docs/decisions.md D70); None: the whole box.
    """

    def __init__(self, lower, upper, spacing, smoothing_length, skeleton, model, porosity, fluid_bulk_modulus,
                 mechanical, undrained, drained, stage_time, initial_head=None, initial_stress=0.0, skin=0.0,
                 fluid_density=1000.0, gravity=9.81, stress_regularisation_interval=0, erosion=None,
                 initial_fines=0.0, initial_concentration=0.0, ground_surface=None):
        if not 0.0 < porosity < 1.0:
            raise ValueError(f"porosity = {porosity!r}: must lie in (0, 1)")
        if not fluid_bulk_modulus > 0.0:
            raise ValueError(f"fluid_bulk_modulus = {fluid_bulk_modulus!r}: must be positive (Pa)")
        if not stage_time >= 0.0:
            raise ValueError(f"stage_time = {stage_time!r}: must be non-negative (s)")
        lower = np.asarray(lower, dtype=np.float64)
        upper = np.asarray(upper, dtype=np.float64)
        dim = lower.size
        if dim not in (1, 2):
            # the momentum pass (sph.solvers.coupled_step._momentum_at) carries the in-plane stresses only: a 3D box
            # would run without the third momentum component (docs/decisions.md D29)
            raise ValueError(f"lower = {lower.tolist()!r}: the coupled solver runs 1D and 2D boxes (its momentum "
                             f"pass has no third component yet), not {dim}D")
        names = [name for pair in FACES[dim] for name in pair]
        for face, kind in mechanical.items():
            if face not in names:
                raise ValueError(f"mechanical boundary {face!r}: a {dim}D box has {', '.join(names)}")
            if kind not in MECHANICAL_CODES:
                raise ValueError(f"mechanical boundary {face} = {kind!r}: use one of {', '.join(MECHANICAL_CODES)}")
        if skeleton.load != 0.0 and "traction" not in mechanical.values():
            raise ValueError(f"load = {skeleton.load!r} Pa: no face has a 'traction' condition to carry it")
        # a free face has no ghosts: its particles see a truncated support (a stress-free surface, as in the paper)
        free = tuple(face for face, kind in mechanical.items() if kind == "free")
        lattice = box_with_ghosts(lower, upper, spacing, smoothing_length, skin, undrained, free)
        box_with_ghosts(lower, upper, spacing, smoothing_length, skin, drained, free)  # validates the face names
        if ground_surface is not None:
            lattice = keep_soil(lattice, _below_surface(lattice, lower, upper, mechanical, ground_surface))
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
        (self.position_mode, self.position_value, self.face_anchors, self.velocity_sign, self.stress_sign,
         self.traction_axis, stages) = _ghost_rules(lattice, lower, upper, dict(mechanical),
                                                     (dict(undrained), dict(drained)), self.elevation_factor)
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
        if callable(initial_stress):
            values = np.asarray(initial_stress(positions[self.interior]), dtype=np.float64)
            if values.shape != (self.interior.size, 3, 3) or not np.all(np.isfinite(values)):
                raise ValueError(f"initial_stress: the function must return finite values of shape "
                                 f"({self.interior.size}, 3, 3) (Pa), got shape {values.shape}")
            self.stress[self.interior] = values
        else:
            for a in range(3):
                self.stress[:, a, a] = initial_stress
        self.head = np.zeros(count)
        if initial_head is not None:
            self.head[self.interior] = np.asarray(initial_head(positions[self.interior]), dtype=np.float64)
        self.elevation = self.elevation_factor * positions[:, dim - 1]
        self.total_head = self.head + self.elevation
        #: k_sat per particle (m/s): the model's, or Eq. 49/94 of the porosity, fines and deposit with erosion
        self.saturated_conductivity = np.full(count, float(model.saturated_conductivity))
        self.saturation = np.zeros(count)
        self.conductivity = np.zeros(count)
        self.storage = np.ones(count)
        self._hydraulic_state()
        self.neighbours = build_neighbour_list(positions, smoothing_length, skin)
        self.full_renormalisation = np.zeros((count, dim, dim))
        self.kinematic_renormalisation = np.zeros((count, dim, dim))
        # the momentum pass's M^-1 (sph.solvers.coupled_step.StepScratch): identities for the raw Eq. 72, else
        # refreshed each step from the full-support ones (P_DIVERGENCE_LIMIT)
        self.divergence_renormalisation = np.ascontiguousarray(np.broadcast_to(np.eye(dim), (count, dim, dim)))
        self.gradients = np.zeros((self.interior.size, 3, 3))
        self.factors = np.zeros(self.neighbours.indices.shape)
        self.carried = np.zeros((count, CARRIED_COUNT))
        self.head_rate = np.zeros(self.interior.size)
        self.seepage_flux = np.zeros((self.interior.size, dim))  # -k grad H of the first pass (m/s)
        self._implicit = None
        lame, shear = lame_constants(skeleton.young_modulus, skeleton.poisson_ratio)
        self.parameters = np.zeros(PARAMETER_COUNT)
        self.parameters[[P_LAMBDA, P_SHEAR, P_SOLID_DENSITY, P_FLUID_DENSITY, P_GRAVITY, P_BULK]] = (
            lame, shear, skeleton.solid_density, self.fluid_density, self.gravity, self.bulk_modulus)
        self.parameters[P_DAMPING] = damping_coefficient(skeleton.damping, skeleton.young_modulus,
                                                          skeleton.solid_density, smoothing_length)
        self.parameters[[P_LOAD, P_RAMP, P_VISCOSITY_ALPHA, P_VISCOSITY_BETA]] = (
            skeleton.load, skeleton.ramp_duration, skeleton.viscosity_alpha, skeleton.viscosity_beta)
        self.parameters[[P_STRESS_EPSILON, P_STRESS_EXPONENT, P_SPACING]] = (
            skeleton.stress_epsilon, skeleton.stress_exponent, spacing)
        self.parameters[P_BODY] = 1.0 if skeleton.self_weight else 0.0
        self.parameters[P_ELEVATION] = self.elevation_factor
        self.parameters[P_INERTIAL] = 1.0 if skeleton.inertial_seepage else 0.0
        self.parameters[P_DAMPING_FORM] = DAMPING_FORMS[skeleton.damping_form]
        self.parameters[P_DAMPING_END] = np.inf if skeleton.damping_duration is None else skeleton.damping_duration
        if skeleton.plasticity is not None:
            self.parameters[P_PLASTIC] = 1.0
            self.parameters[P_PLASTICITY:] = skeleton.plasticity.vector
        #: accumulated equivalent plastic strain (-) per particle (zero for an elastic skeleton)
        self.plastic_strain = np.zeros(count)
        self._damping = self.parameters[P_DAMPING]
        self.parameters[P_SOUND] = self.wave_speed()
        self.parameters[P_SPEED_LIMIT] = self.speed_limit()
        self.parameters[[P_SATURATION_LOW, P_SATURATION_HIGH]] = (model.residual_saturation - FRACTION_TOLERANCE,
                                                                  model.saturated_saturation + FRACTION_TOLERANCE)
        self.parameters[P_DIVERGENCE_LIMIT] = DIVERGENCE_LIMIT if skeleton.stress_divergence == "corrected" else 0.0
        self.momentum = MOMENTUM_EQUATIONS[skeleton.momentum]
        if int(stress_regularisation_interval) < 0:
            raise ValueError(f"stress_regularisation_interval = {stress_regularisation_interval!r}: must be >= 0")
        self.stress_regularisation_interval = int(stress_regularisation_interval)
        if erosion is None:
            self.erosion = no_erosion(dim)
        else:
            self.erosion = erosion_state(erosion, lattice, self.interior, self.volumes, self.porosity,
                                         self.saturated_conductivity, initial_fines, initial_concentration,
                                         skeleton.solid_density)
        #: the erosion settings (:class:`sph.solvers.erosion_settings.ErosionSettings`), None without erosion
        self.erosion_settings = erosion
        #: steps of the last call of :meth:`iterate`; the time since the column was built (s)
        self.step = 0
        self.time = 0.0
        if skeleton.inertial_seepage and skeleton.momentum == "mixture":
            self._warn_if_inertially_unstable(spacing, np.max(np.asarray(upper) - np.asarray(lower)))

    def _warn_if_inertially_unstable(self, spacing, length):
        """InertialSeepageWarning where the saturated equations with the terms of Eqs. 79-80 let short waves
        grow (:mod:`sph.solvers.inertial_seepage`: M phi rho_w > K_f (rho_t - rho_w))."""
        porosity = float(np.mean(self.porosity[self.interior]))
        modulus = self.skeleton.constrained_modulus
        conductivity = float(self.model.saturated_conductivity)
        if short_wave_growth_rate(modulus, porosity, self.skeleton.solid_density, self.fluid_density,
                                  self.bulk_modulus, conductivity, self.gravity) <= 0.0:
            return
        rate, wavelength = resolved_growth_rate(spacing, length, modulus, porosity, self.skeleton.solid_density,
                                                self.fluid_density, self.bulk_modulus, conductivity, self.gravity)
        warnings.warn(
            f"inertial_seepage: with the solid-acceleration terms of Eqs. 79-80 the saturated equations let waves "
            f"grow here (M phi rho_w = {modulus * porosity * self.fluid_density:.3g} > K_f (rho_t - rho_w) = "
            f"{self.bulk_modulus * (1.0 - porosity) * (self.skeleton.solid_density - self.fluid_density):.3g}): "
            f"{rate:.3g} 1/s at a wavelength of {wavelength:.3g} m, against a damping of "
            f"{self._damping:.3g} 1/s. Set inertial_seepage = false, or a stiffer pore fluid "
            f"(docs/decisions.md D24, docs/findings.md F5).", InertialSeepageWarning, stacklevel=3)

    def regularise_stress(self):
        """Eq. 87 on the soil particles' effective stress: the Shepard average over each support."""
        count = self.positions.shape[0]
        values = np.ascontiguousarray(self.stress.reshape(count, 9))
        smoothed = np.empty_like(values)
        shepard_all(values, self.positions, self.volumes, self.neighbours.indices, self.neighbours.counts,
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

    def speed_limit(self):
        """The bound of |v_s| (m/s) of the per-step check: SPEED_MULTIPLE times the saturated undrained P-wave
        speed sqrt((E_oed + K_f / phi) / rho) (S_r = 1: C_r = phi gamma_f / K_f), the largest the soil can have,
        with the smallest porosity and density of the momentum equation's of the soil particles now."""
        solid, _ = self.densities()
        saturated = solid + self.porosity[self.interior] * self.fluid_density
        density = solid if self.skeleton.momentum == "solid" else saturated
        modulus = self.skeleton.constrained_modulus + self.bulk_modulus / float(np.min(self.porosity[self.interior]))
        return SPEED_MULTIPLE * float(np.sqrt(modulus / np.min(density)))

    def drained_wave_speed(self):
        """Drained P-wave speed sqrt(E_oed / rho) (m/s): the skeleton alone, the head held fixed."""
        solid, mixture = self.densities()
        density = solid if self.skeleton.momentum == "solid" else mixture
        return float(np.sqrt(self.skeleton.constrained_modulus / np.min(density)))

    def stable_time_step(self, implicit_head=False):
        """Eq. 85: min of Eq. 83 (undrained P-wave speed) and Eq. 84 at the current state (s).

        With ``implicit_head`` (the fixed-stress split of :mod:`sph.solvers.coupled_implicit`) only Eq. 83 at the
        drained wave speed binds: the head is held fixed during the mechanical steps. With erosion, the fines'
        advection bound ADVECTION_COURANT h / max |q / (S_r phi)| too, from the relative velocity of the last
        step (none before the first step).
        """
        advection = np.inf
        if self.erosion.active:
            # the fines' advection bound, from the relative velocity of the last step (zero before the first)
            speed = float(np.max(np.linalg.norm(self.erosion.vectors[V_RELATIVE, self.interior], axis=1)))
            advection = np.inf if speed == 0.0 else ADVECTION_COURANT * self.smoothing_length / speed
        if implicit_head:
            return min(SOLID_COURANT * self.smoothing_length / self.drained_wave_speed(), advection)
        solid = SOLID_COURANT * self.smoothing_length / self.wave_speed()
        interior = self.interior
        slope = self.model.saturation_slope(self.head[interior])
        fluid = fluid_time_step(self.smoothing_length, self.porosity[interior], self.conductivity[interior], slope,
                                self.bulk_modulus, self.unit_weight, FLUID_COURANT)
        return min(solid, fluid, advection)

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
        if self.skeleton.plasticity is not None:
            fields["plastic_strain"] = self.plastic_strain[interior].copy()
        if self.erosion.active:
            fields.update(self.erosion_snapshot())
        return fields

    def fines_content(self):
        """f_c (-) of the soil particles, from their constant coarse-grain volume
        (:mod:`sph.solvers.coupled_erosion`)."""
        interior = self.interior
        coarse = self.erosion.fields[F_COARSE, interior]
        return python_function(fines_content)(coarse, self.volumes[interior], self.porosity[interior])

    def erosion_snapshot(self):
        """The erosion fields of the soil particles (SI): fines content, concentration, deposited mass (kg/m^3),
        k_sat (m/s), rates n_e and n_d (1/s), |grad H| (-) and the Darcy flux (m/s) of the last step."""
        interior = self.interior
        fields = self.erosion.fields
        dim = self.positions.shape[1]
        axes = ("z",) if dim == 1 else (("x", "z") if dim == 2 else ("x", "y", "z"))
        out = {"fines_content": self.fines_content(),
               "concentration": fields[F_CONCENTRATION, interior].copy(),
               "deposited_mass": fields[F_DEPOSIT, interior].copy(),
               "saturated_conductivity": self.saturated_conductivity[interior].copy(),
               "erosion_rate": fields[F_EROSION, interior].copy(),
               "deposition_rate": fields[F_DEPOSITION, interior].copy(),
               "hydraulic_gradient": fields[F_GRADIENT, interior].copy()}
        for a, name in enumerate(axes):
            out[f"darcy_flux_{name}"] = self.erosion.vectors[V_FLUX, interior, a].copy()
        return out

    def solid_volume(self):
        """Solids in the box: grains and erodible fines plus the fluidised fines in the pores,
        sum V [(1 - phi) + S_r phi C] (m^dim per unit of the missing dimensions); 0 without erosion."""
        if not self.erosion.active:
            return 0.0
        i = self.interior
        phi = self.porosity[i]
        fluidised = self.saturation[i] * phi * self.erosion.fields[F_CONCENTRATION, i]
        return float(np.sum(self.volumes[i] * ((1.0 - phi) + fluidised)))

    def _stage(self, step, time_step):
        """Hydraulic codes and values in force during ``step`` (the drained set from stage_time on)."""
        drained = self.parameters[P_CLOCK] + (step + 1) * time_step > self.stage_time + 0.5 * time_step
        return self.stage_codes[1] if drained else self.stage_codes[0]

    def iterate(self, time_step, output_steps, progress=None, check_every=None, implicit_head=False,
                refresh_interval=1000):
        """Yield ``(step, snapshot)`` at each of ``output_steps`` (increasing ints).

        implicit_head False: the explicit head of Eq. 80 in every step (the paper's scheme), bound by Eqs.
        83-85. True: the head and its coupling to the velocity implicit (:mod:`sph.solvers.coupled_implicit`), the
        step bound by Eq. 83 at the drained wave speed; the implicit matrix is factorised every
        ``refresh_interval`` steps (``self.factorisations`` counts them).

        Raises StabilityError when ``time_step`` exceeds the bound (checked every chunk), and, at the first step
        whose state leaves its bounds, :class:`sph.core.integrate.OutOfBoundsError` (a FloatingPointError; head,
        velocity or stress not finite, speed above :meth:`speed_limit`, storage or conductivity not positive) or
        its subclass :class:`sph.solvers.erosion_settings.VolumeFractionError` (porosity outside (0, 1),
        saturation outside [S_res, S_sat], fines content or concentration outside [0, 1]); the state of the last
        yield is the last good one.

        ``output_steps`` count from this call's start, and so do the yielded steps and ``self.step``. The clock,
        ``self.time`` (s), goes on from the call before: the load ramp, the stage switch, the end of the
        damping and the erosion laws see the time since the column was built, so a simulation may run in
        several calls, with a different ``time_step`` in each.
        """
        time_step = float(time_step)
        implicit = bool(implicit_head)
        if implicit and (self._implicit is None or self._implicit.refresh_interval != int(refresh_interval)):
            self._implicit = CoupledImplicitHead(self, refresh_interval)
        output_steps = np.asarray(output_steps, dtype=np.int64)
        last = int(output_steps[-1]) if output_steps.size else 0
        start_time = self.time
        self.parameters[P_CLOCK] = start_time
        stage_step = int(round((self.stage_time - start_time) / time_step))
        reference = self.positions.copy()
        interval = self.stress_regularisation_interval
        if interval > 0:
            check_every = interval if check_every is None else int(np.gcd(int(check_every), interval))
        for first, todo in run_plan(output_steps, check_every):
            if todo == 0:
                yield first, self.snapshot()
                continue
            check_stable_step(time_step, self.stable_time_step(implicit), first,
                              "Eq. 83 at the drained wave speed" if implicit else "Eqs. 83-85")
            # split the chunk at the stage switch so that each piece has one set of hydraulic conditions
            pieces = [(first, todo)]
            if first < stage_step < first + todo:
                pieces = [(first, stage_step - first), (stage_step, first + todo - stage_step)]
            damping_end = self.parameters[P_DAMPING_END]
            if np.isfinite(damping_end):
                end_step = int(round((damping_end - start_time) / time_step))
                pieces = [piece for start, count in pieces for piece in (
                    [(start, end_step - start), (end_step, start + count - end_step)]
                    if start < end_step < start + count else [(start, count)])]
            for start, count in pieces:
                during = start_time + (start + 1) * time_step <= damping_end + 0.5 * time_step
                self.parameters[P_DAMPING] = self._damping if during else 0.0
                codes, values, acceleration_sign = self._stage(start, time_step)
                if not implicit:
                    self._advance(start, count, time_step, codes, values, acceleration_sign)
                    continue
                self.parameters[P_IMPLICIT_HEAD] = 1.0
                try:
                    self._implicit.run(start, count, time_step, codes, values, acceleration_sign)
                finally:
                    self.parameters[P_IMPLICIT_HEAD] = 0.0
            self.step = first + todo
            self.time = start_time + self.step * time_step
            if interval > 0 and self.step % interval == 0:
                self.regularise_stress()
            if max_displacement(self.positions, reference) > 0.5 * self.neighbours.skin:
                self.neighbours = rebuild_neighbour_list(self.neighbours, self.positions, self.smoothing_length)
                if self._implicit is not None:
                    self._implicit.invalidate()
                reference = self.positions.copy()
            if progress is not None:
                progress(self.step, last)

    def check_bounds(self, step, time_step):
        """Raise the error of :meth:`bounds_error` if the state after ``step`` (this call's count) is outside its
        bounds (:func:`sph.solvers.coupled_step.first_out_of_bounds`)."""
        code, slot = first_out_of_bounds(self._fields(), self.erosion.arguments(), self.parameters)
        if code != IN_BOUNDS:
            raise self.bounds_error(code, slot, step, time_step)

    def bounds_error(self, code, slot, step, time_step):
        """The error for code ``code`` of :func:`sph.solvers.coupled_step.first_out_of_bounds` at soil particle
        ``slot`` after ``step`` of this call: :class:`sph.core.integrate.OutOfBoundsError` naming the field, the
        particle, its value, the bound and the step and time; :class:`sph.solvers.erosion_settings.VolumeFractionError`
        (a subclass) for the porosity, saturation, fines content and concentration."""
        i = self.interior[slot]
        dim = self.positions.shape[1]
        axes = ("z",) if dim == 1 else ("x", "z") if dim == 2 else ("x", "y", "z")
        where = f"at soil particle {slot}, step {step} (t = {self.parameters[P_CLOCK] + step * time_step:.6g} s)"
        if code == NOT_FINITE:
            values = [("head", self.head[i])] + [(f"velocity_{axes[a]}", self.velocity[i, a]) for a in range(dim)]
            values += [(f"effective_stress_{'xyz'[a]}{'xyz'[b]}", self.stress[i, a, b]) for a in range(3)
                       for b in range(3)]
            name, value = next((name, float(value)) for name, value in values if not np.isfinite(value))
            return OutOfBoundsError(f"{name} = {value!r} is not finite {where}", name, int(slot), value,
                                    (-np.inf, np.inf), int(step))
        if code == TOO_FAST:
            largest = float(np.max(np.abs(self.velocity[i])))
            speed = largest * float(np.linalg.norm(self.velocity[i] / largest))  # no overflow of the squares
            limit = float(self.parameters[P_SPEED_LIMIT])
            return OutOfBoundsError(f"speed |v_s| = {speed!r} m/s above its bound {limit:.6g} m/s ({SPEED_MULTIPLE:g} "
                                    f"times the saturated undrained P-wave speed) {where}", "speed", int(slot), speed,
                                    (0.0, limit), int(step))
        if code in (STORAGE_NOT_POSITIVE, CONDUCTIVITY_NOT_POSITIVE):
            name, array, unit, use = (("storage", self.storage, "1/m", "Eq. 80 divides by it")
                                      if code == STORAGE_NOT_POSITIVE
                                      else ("conductivity", self.conductivity, "m/s", "Eqs. 80 and 84 need it"))
            value = float(array[i])
            return OutOfBoundsError(f"{name} = {value!r} {unit} is not positive ({use}; "
                                    f"head = {float(self.head[i])!r} m) {where}", name, int(slot), value,
                                    (0.0, np.inf), int(step))
        if code == POROSITY_OUTSIDE:
            name, value, bounds, interval = "porosity", float(self.porosity[i]), (0.0, 1.0), "(0, 1)"
        elif code == SATURATION_OUTSIDE:
            bounds = (float(self.model.residual_saturation), float(self.model.saturated_saturation))
            name, value = "saturation", float(self.saturation[i])
            interval = f"[S_res, S_sat] = [{bounds[0]:.6g}, {bounds[1]:.6g}]"
        elif code == FINES_OUTSIDE:
            name, value, bounds, interval = "fines_content", float(self.fines_content()[slot]), (0.0, 1.0), "[0, 1]"
        elif code == CONCENTRATION_OUTSIDE:
            name, value = "concentration", float(self.erosion.fields[F_CONCENTRATION, i])
            bounds, interval = (0.0, 1.0), "[0, 1]"
        else:
            raise ValueError(f"code = {code!r}: not a code of first_out_of_bounds")
        return VolumeFractionError(f"{name} = {value!r} outside {interval} {where}", name, int(slot), value,
                                   int(step), bounds)

    def _load(self, time):
        """The ramped load q(t) (Pa)."""
        ramp = self.skeleton.ramp_duration
        return self.skeleton.load * (1.0 if ramp <= 0.0 or time >= ramp else time / ramp)

    def velocity_divergence(self, codes, values, acceleration_sign, load):
        """div v_s (1/s) of the soil particles' current velocities (Eq. 71, kinematic support), ghosts refreshed.

        With the pair factors and kinematic renormalisation of the last compiled step: call it after a
        predictor step of the implicit head, which does not move the particles.
        """
        out = np.empty(self.interior.size)
        previous = set_threads(1) if self.interior.size < PARALLEL_MINIMUM else None
        try:
            divergence_into(self.positions.shape[1])(
                self._fields(), self._pairs(), self.kinematic_renormalisation,
                self._ghost_rules(codes, values, acceleration_sign), self._material(), load, out)
        finally:
            if previous is not None:
                set_threads(previous)
        return out

    def _advance(self, start, count, time_step, codes, values, acceleration_sign, dense=None):
        """``count`` compiled steps from step ``start`` under one set of hydraulic conditions.

        dense: (inverse, G pointers, G columns, G entries, storage at the factorisation, storage floor) of
        :mod:`sph.solvers.coupled_implicit`: the implicit head steps with that matrix (``P_IMPLICIT_HEAD`` set) and the
        step it stopped before is returned (see :func:`sph.solvers.coupled_step.advance_implicit_in`); None:
        :func:`sph.solvers.coupled_step.advance_in`, and ``start + count`` is returned. Every step but a predictor's
        is checked (:func:`sph.solvers.coupled_step.first_out_of_bounds`): at the first outside its bounds the
        error of :meth:`bounds_error` is raised, the state that step's.
        """
        if self.factors.shape != self.neighbours.indices.shape:
            self.factors = np.zeros(self.neighbours.indices.shape)
        chunks = max(1, min(self.interior.size, 4 * thread_count()))
        arguments = (start, count, time_step, self.momentum, self.smoothing_length, chunks, self._fields(),
                     self._pairs(), self._scratch(), self._ghost_rules(codes, values, acceleration_sign),
                     self._material(), self.erosion.arguments())
        dim = self.positions.shape[1]
        previous = set_threads(1) if self.interior.size < PARALLEL_MINIMUM else None
        try:
            if dense is None:
                code, slot, reached = advance_in(dim)(*arguments)
            else:
                matrices = ImplicitMatrices(*dense, np.empty(self.interior.size), np.empty(self.interior.size))
                reached, code, slot = advance_implicit_in(dim)(*arguments, matrices)
        finally:
            if previous is not None:
                set_threads(previous)
        if code != IN_BOUNDS:
            raise self.bounds_error(code, slot, reached, time_step)
        return reached

    def step_arrays(self):
        """The groups of the compiled step's state that do not depend on the stage: (``StepFields``,
        ``StepPairs``, ``StepScratch``, ``StepMaterial``) of :mod:`sph.solvers.coupled_step`, holding this
        column's arrays themselves."""
        return self._fields(), self._pairs(), self._scratch(), self._material()

    def step_state(self, step, time_step):
        """The compiled step's state at ``step`` (under the hydraulic conditions then in force; ``time_step`` in
        s): (``StepFields``, ``StepPairs``, ``StepScratch``, ``GhostRules``, ``StepMaterial``, ``ErosionArrays``)
        of :mod:`sph.solvers.coupled_step`, holding this column's arrays themselves (a pass called with them
        updates the column in place). For a caller that runs one pass alone, e.g.
        :func:`verification.bench.run_coupled_pass_benchmark`."""
        codes, values, acceleration_sign = self._stage(step, time_step)
        return (self._fields(), self._pairs(), self._scratch(), self._ghost_rules(codes, values, acceleration_sign),
                self._material(), self.erosion.arguments())

    # the compiled step's state as named groups (sph.solvers.coupled_step); each holds the arrays themselves,
    # so that the step updates this column's fields in place
    def _fields(self):
        return StepFields(self.interior, self.positions, self.velocity, self.acceleration, self.stress, self.head,
                          self.total_head, self.saturation, self.conductivity, self.storage, self.porosity,
                          self.volumes, self.kinematic_volumes, self.is_kinematic, self.elevation,
                          self.saturated_conductivity, self.lattice.is_ghost, self.plastic_strain)

    def _pairs(self):
        return StepPairs(self.neighbours.indices, self.neighbours.counts, self.factors)

    def _scratch(self):
        return StepScratch(self.carried, self.full_renormalisation, self.kinematic_renormalisation, self.gradients,
                           self.head_rate, self.seepage_flux, self.divergence_renormalisation)

    def _ghost_rules(self, codes, values, acceleration_sign):
        return GhostRules(self.lattice.ghosts, self.lattice.mirror, self.position_mode, self.position_value,
                          self.face_anchors, self.velocity_sign, acceleration_sign, self.stress_sign,
                          self.traction_axis, codes, values)

    def _material(self):
        retention, conductivity_model = self.model.codes
        return StepMaterial(self.parameters, retention, conductivity_model, self.model.parameters)


@serial
def _hydraulic_fields(head, interior, retention, conductivity_model, parameters, saturated_conductivity, porosity,
                      unit_weight, bulk_modulus, saturation, conductivity, storage):
    for slot in range(interior.shape[0]):
        i = interior[slot]
        saturation[i] = saturation_of(head[i], retention, parameters)
        conductivity[i] = conductivity_of(head[i], retention, conductivity_model, parameters,
                                          saturated_conductivity[i])
        storage[i] = storage_of(head[i], retention, parameters, porosity[i], unit_weight, bulk_modulus)

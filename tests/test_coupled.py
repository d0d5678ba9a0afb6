"""The coupled flow-deformation solver (sph.solvers.coupled, sph.models.mechanics) and the consolidation case files.

Exact solutions used: the elastic update of a uniaxial strain (lambda + 2G) and of a rigid rotation
(invariants kept); the undrained response of a loaded column, p_0 = q (K_f/phi) / (E_oed + K_f/phi)
(Skempton's B for incompressible grains) with the effective stress q - p_0; the x-independence of the 2D
column with free-slip sides. The consolidation against Terzaghi's series is the verification case
``consolidation`` (verification/cases/consolidation.py).
"""

import copy

import numpy as np
import pytest

import sph
from sph.core.boundaries import FaceCondition
from sph.core.integrate import OutOfBoundsError
from sph.core.operators import renormalisation_matrices
from sph.models.hydraulics import HydraulicModel
from sph.models.mechanics import (artificial_stress_of, damping_coefficient, elastic_update, lame_constants,
                                  pair_viscosity, plane_elastic_update)
from sph.solvers.coupled import CoupledColumn, Skeleton
from sph.solvers.coupled_step import P_DAMPING_END, kinematic_support_split
from sph.solvers.erosion_settings import VolumeFractionError

E, NU, RHO_S, PHI, LOAD = 2.0e7, 0.33, 2000.0, 0.36, 1.0e4


def _undrained(bulk_modulus):
    modulus = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU))
    fluid = bulk_modulus / PHI
    return LOAD * fluid / (modulus + fluid)


def _column(spacing, bulk_modulus, momentum="mixture", stage_time=10.0, inertial=True, dimension=1,
            stress_epsilon=0.0):
    skeleton = Skeleton(E, NU, RHO_S, momentum=momentum, load=LOAD, ramp_duration=0.01, damping=0.02,
                        viscosity_alpha=0.1, self_weight=False, inertial_seepage=inertial,
                        stress_epsilon=stress_epsilon)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
    if dimension == 1:
        lower, upper, mechanical = [0.0], [1.0], {"bottom": "fixed", "top": "traction"}
    else:
        lower, upper = [0.0, 0.0], [0.1, 1.0]
        mechanical = {"left": "slip", "right": "slip", "bottom": "fixed", "top": "traction"}
    return CoupledColumn(lower, upper, spacing, 1.3 * spacing, skeleton, model, PHI, bulk_modulus, mechanical, {},
                         {"top": FaceCondition("head", 0.0)}, stage_time, skin=0.13 * spacing)


def _run_to(column, times):
    step = 0.9 * column.stable_time_step()
    return [snapshot for _, snapshot in column.iterate(step, np.rint(np.asarray(times) / step).astype(int))]


def test_elastic_update_uniaxial_strain():
    stress = np.zeros((3, 3))
    gradient = np.zeros((3, 3))
    gradient[2, 2] = -1.0e-3  # 1/s
    elastic_update(stress, gradient, 0.5, *lame_constants(E, NU), np.zeros((3, 3, 3)))
    lame, shear = lame_constants(E, NU)
    assert stress[2, 2] == pytest.approx(-(lame + 2 * shear) * 5e-4, rel=1e-12)
    assert stress[0, 0] == pytest.approx(-lame * 5e-4, rel=1e-12)


def test_elastic_update_rigid_rotation_keeps_invariants():
    stress = np.diag([-3.0e4, -1.0e4, -2.0e4])
    stress[0, 1] = stress[1, 0] = 5.0e3
    before = np.sort(np.linalg.eigvalsh(stress))
    gradient = np.zeros((3, 3))
    gradient[0, 1], gradient[1, 0] = 2.0, -2.0  # pure spin
    scratch = np.zeros((3, 3, 3))
    for _ in range(100):
        elastic_update(stress, gradient, np.pi / 400, *lame_constants(E, NU), scratch)
    assert np.allclose(np.sort(np.linalg.eigvalsh(stress)), before, rtol=1e-12, atol=1e-8)


@pytest.mark.parametrize("time_step", [1.0e-3, 0.3])
def test_plane_elastic_update_equals_the_general_one(time_step):
    # sph.solvers.coupled_step updates 1D and 2D stresses with the in-plane form: the same numbers to rounding for
    # random in-plane gradients and stresses (1e4 Pa): with dt = 1e-3 s and gradients of 1e-2 1/s the rotation
    # angles lie below 0.01 rad (the Taylor series), with dt = 0.3 s and 3 1/s up to about 1 rad (sine, cosine).
    rng = np.random.default_rng(5)
    count = 200
    stresses = np.zeros((count, 3, 3))
    stresses[:, [0, 1, 2], [0, 1, 2]] = 1.0e4 * rng.standard_normal((count, 3))
    stresses[:, 0, 1] = stresses[:, 1, 0] = 1.0e4 * rng.standard_normal(count)
    gradients = np.zeros((count, 3, 3))
    gradients[:, :2, :2] = (1.0e-2 if time_step < 0.01 else 3.0) * rng.standard_normal((count, 2, 2))
    lame, shear = lame_constants(E, NU)
    general = stresses.copy()
    plane = stresses.copy()
    for i in range(count):
        elastic_update(general[i], gradients[i], time_step, lame, shear, np.zeros((3, 3, 3)))
        plane_elastic_update(plane, i, gradients, i, time_step, lame, shear)
    assert np.abs(plane - general).max() <= 1e-12 * np.abs(general).max()
    assert np.abs(plane - stresses).max() > 1e-3 * np.abs(stresses).max()  # the update did something


def test_artificial_stress_only_in_tension():
    compression = np.diag([-1.0e4, -2.0e4, -1.0e4])
    assert artificial_stress_of(compression, 2000.0, 2, 0.5) == (0.0, 0.0, 0.0)
    # uniaxial tension along 45 degrees: R = -eps sigma / rho^2 along that direction, rotated back
    tension = np.zeros((3, 3))
    tension[0, 0] = tension[1, 1] = tension[0, 1] = tension[1, 0] = 0.5e4
    rxx, ryy, rxy = artificial_stress_of(tension, 2000.0, 2, 0.5)
    expected = -0.5 * 1.0e4 / 2000.0**2
    assert (rxx, ryy, rxy) == pytest.approx((0.5 * expected, 0.5 * expected, 0.5 * expected), rel=1e-12)


def test_viscosity_only_for_approaching_pairs():
    assert pair_viscosity(1.0, 0.0, 1.0, 0.0, 1.0, 0.1, 100.0, 2000.0, 0.1, 0.0) == 0.0  # separating
    assert pair_viscosity(-1.0, 0.0, 1.0, 0.0, 1.0, 0.1, 100.0, 2000.0, 0.1, 0.0) > 0.0


def test_damping_coefficient_of_eq_86():
    assert damping_coefficient(0.02, E, RHO_S, 0.013) == pytest.approx(0.02 * np.sqrt(E / (RHO_S * 0.013**2)))
    with pytest.raises(ValueError, match="damping"):
        damping_coefficient(-0.1, E, RHO_S, 0.013)


@pytest.mark.parametrize("momentum", ["mixture", "solid"])
def test_undrained_loading_gives_skempton_pressure(momentum):
    # K_f/phi = 23 E_oed; 0.2 s lets the damping remove the ramp's oscillation
    column = _column(0.05, 2.5e8, momentum)
    snapshot = _run_to(column, [0.2])[-1]
    expected = _undrained(2.5e8)
    assert np.max(np.abs(snapshot["pore_pressure"] - expected)) < 0.02 * expected
    assert np.max(np.abs(snapshot["effective_stress_zz"] + (LOAD - expected))) < 0.01 * LOAD


def test_impervious_loaded_face_holds_water_with_stiff_fluid():
    # regression: with the acceleration term of Eq. 80, the loaded face must carry no inertial flux k a / g
    # (its ghosts mirror the normal acceleration); before that, K_f = 2e9 Pa drained the column in 0.01 s
    column = _column(0.04, 2.0e9)
    snapshot = _run_to(column, [0.01])[-1]
    assert np.max(np.abs(snapshot["pore_pressure"] - _undrained(2.0e9))) < 0.02 * LOAD


def test_drained_stage_lowers_the_top_pressure():
    column = _column(0.05, 2.5e8, stage_time=0.1)
    before, after = _run_to(column, [0.1, 0.2])
    assert after["pore_pressure"][-1] < 0.5 * before["pore_pressure"][-1]
    assert after["pore_pressure"][0] == pytest.approx(before["pore_pressure"][0], rel=0.05)
    assert column.surface_displacement() < 0.0  # settles


def test_two_dimensional_column_is_one_dimensional():
    one = _column(0.025, 2.5e8, stage_time=0.1)
    two = _column(0.025, 2.5e8, stage_time=0.1, dimension=2)
    step = 0.9 * min(one.stable_time_step(), two.stable_time_step())
    steps = [int(round(0.15 / step))]
    (_, first), = list(one.iterate(step, steps))
    (_, second), = list(two.iterate(step, steps))
    elevation = two.initial_positions[:, 1]
    rows = [np.isclose(elevation, z) for z in np.unique(elevation)]
    spread = max(np.ptp(second["pore_pressure"][row]) for row in rows)
    assert spread < 1e-8 * LOAD  # free-slip sides: no x-dependence
    row_mean = np.array([second["pore_pressure"][row].mean() for row in rows])
    difference = np.max(np.abs(row_mean - first["pore_pressure"])) / LOAD
    # the 2D and 1D kernels are different discretisations: measured 1.6e-3 of the load at dx = 0.025 m,
    # 0.05 s into stage 2 (T_v = 0.014), on 2026-12-13
    assert difference < 1.25 * 1.62e-3


@pytest.mark.parametrize("dimension", [1, 2])
def test_step_renormalisations_equal_the_operator_module(dimension):
    # The step computes M^-1 over the full and over the kinematic support (traction ghosts left out) for every
    # soil particle in its first pass; sph.core.operators computes both independently.
    column = _column(0.025, 2.5e8, dimension=dimension)
    step = 0.9 * column.stable_time_step()
    positions, volumes = column.positions.copy(), column.volumes.copy()
    kinematic_volumes = column.kinematic_volumes.copy()
    list(column.iterate(step, [1]))  # the moments of a step use the positions and volumes at its start
    interior = column.interior
    full = renormalisation_matrices(positions, volumes, column.neighbours, column.smoothing_length)
    kinematic = renormalisation_matrices(positions, kinematic_volumes, column.neighbours, column.smoothing_length)
    assert np.allclose(column.full_renormalisation[interior], full[interior], rtol=1e-12, atol=1e-12)
    assert np.allclose(column.kinematic_renormalisation[interior], kinematic[interior], rtol=1e-12, atol=1e-12)
    # the soil particles with a traction ghost (zero kinematic volume) among their neighbours
    indices, counts = column.neighbours.indices, column.neighbours.counts
    near = np.array([np.any(kinematic_volumes[indices[i, :counts[i]]] == 0.0) for i in interior])
    assert near.any() and not near.all()
    # away from the traction face both supports are the same (two sums over the same terms, to rounding);
    # next to it they differ
    assert np.allclose(column.kinematic_renormalisation[interior[~near]],
                       column.full_renormalisation[interior[~near]], rtol=1e-13, atol=0.0)
    assert np.all(np.abs(kinematic[interior[near]] - full[interior[near]]).max(axis=(1, 2)) > 1e-3)


def test_kinematic_support_split_names_the_particles_next_to_a_traction_ghost():
    # The first pass runs one loop over the soil particles whose neighbours are all kinematic and one over the
    # others (sph.solvers.coupled_step._rates_at): the split must be exact, or a particle next to the traction face
    # would take its velocity gradient over the full support.
    column = _column(0.025, 2.5e8, dimension=2)
    interior, indices, counts = column.interior, column.neighbours.indices, column.neighbours.counts
    plain, near = kinematic_support_split(interior, column.is_kinematic, indices, counts)
    expected = np.array([not column.is_kinematic[indices[i, :counts[i]]].all() for i in interior])
    assert np.array_equal(near, np.flatnonzero(expected))
    assert np.array_equal(plain, np.flatnonzero(~expected))
    assert near.size > 0 and plain.size > 0


def _cubic_spline_shape(q):
    """W / alpha_d of Eq. 69 and (dW/dq) / q / alpha_d, written out here independently of sph.core.kernels."""
    value = np.where(q < 1.0, 2.0 / 3.0 - q**2 + 0.5 * q**3, np.where(q < 2.0, (2.0 - q) ** 3 / 6.0, 0.0))
    slope = np.where(q < 1.0, -2.0 + 1.5 * q, np.where(q < 2.0, -0.5 * (2.0 - q) ** 2 / np.maximum(q, 1e-300), 0.0))
    return value, slope


def test_artificial_stress_term_of_the_momentum_pass():
    # Gray, Monaghan & Swift (2001): the acceleration gains sum_j m_j f_ij^n (R_i + R_j) . grad_i W_ij, with
    # R = -epsilon sigma_k / rho^2 on each tensile principal stress sigma_k. Two columns under isotropic tension,
    # with and without the artificial stress, take one step from rest; only their accelerations differ, by
    # that sum, evaluated here with numpy from the principal stresses (numpy.linalg.eigh), with the momentum
    # pass's kernel gradient (M_i^-1 + M_j^-1) / 2 grad W (docs/decisions.md D68; the column's step's M^-1).
    epsilon, exponent, tension = 0.3, 2.55, 1.0e3
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
    mechanical = {"left": "slip", "right": "slip", "bottom": "fixed", "top": "traction"}
    spacing = 0.025
    columns = []
    for coefficient in (epsilon, 0.0):
        skeleton = Skeleton(E, NU, RHO_S, self_weight=False, stress_epsilon=coefficient, stress_exponent=exponent)
        columns.append(CoupledColumn([0.0, 0.0], [0.1, 0.5], spacing, 1.3 * spacing, skeleton, model, PHI, 2.5e8,
                                     mechanical, {}, {"top": FaceCondition("head", 0.0)}, 1.0,
                                     initial_stress=tension, skin=0.13 * spacing))
    positions = columns[0].positions.copy()
    step = 0.9 * columns[0].stable_time_step()
    for column in columns:
        list(column.iterate(step, [1]))
    column = columns[0]
    smoothing_length = column.smoothing_length
    density = (1.0 - column.porosity) * RHO_S + column.porosity * column.saturation * 1000.0
    mass = density * column.volumes
    artificial = np.zeros((positions.shape[0], 2, 2))
    for p in range(positions.shape[0]):
        principal, axes = np.linalg.eigh(column.stress[p, :2, :2])
        for value, axis in zip(principal, axes.T):
            if value > 0.0:
                artificial[p] -= epsilon * value / density[p] ** 2 * np.outer(axis, axis)
    reference_value, _ = _cubic_spline_shape(np.array(spacing / smoothing_length))
    alpha = 15.0 / (7.0 * np.pi * smoothing_length**2)
    expected = np.zeros((column.interior.size, 2))
    for slot, i in enumerate(column.interior):
        neighbours = column.neighbours.indices[i, :column.neighbours.counts[i]]
        separation = positions[i] - positions[neighbours]
        q = np.linalg.norm(separation, axis=1) / smoothing_length
        value, slope = _cubic_spline_shape(q)
        correction = 0.5 * (column.divergence_renormalisation[i][None]
                            + column.divergence_renormalisation[neighbours])
        gradient = (alpha / smoothing_length**2 * slope)[:, None] * np.einsum("jab,jb->ja", correction, separation)
        pair = (value / reference_value) ** exponent
        stress = artificial[i][None] + artificial[neighbours]
        expected[slot] = np.einsum("j,j,jab,jb->a", mass[neighbours], pair, stress, gradient)
    difference = columns[0].acceleration[column.interior] - columns[1].acceleration[column.interior]
    scale = np.abs(expected).max()
    assert scale > 1e-6  # the traction ghosts carry no tension, so the rows below the top feel the term
    assert np.abs(difference - expected).max() < 1e-9 * scale


def _case_dict():
    return copy.deepcopy(sph.load_case(sph.case_path("consolidation_k4_mixture")).to_dict())


def test_shipped_case_files_load():
    for name in ("consolidation_k4_mixture", "consolidation_k4_solid", "consolidation_k6_mixture",
                 "consolidation_k6_solid"):
        case = sph.load_case(sph.case_path(name))
        assert case.consolidation.load == pytest.approx(1.0e4)
        assert case.seepage.fluid_bulk_modulus == pytest.approx(2.0e9)
        assert case.consolidation.boundaries["top"] == "traction"


@pytest.mark.parametrize("change, message", [
    (lambda d: d["consolidation"].update(boundaries={"bottom": "fixed"}), "consolidation.load"),
    (lambda d: d["consolidation"]["boundaries"].update(top="glued"), "mechanical boundary"),
    (lambda d: d["consolidation"]["drained_boundaries"].update(front={"type": "impervious"}), "front"),
    (lambda d: d["consolidation"]["drained_boundaries"].update(top={"type": "flux", "flux": 1e-6}), "flux"),
    (lambda d: d["consolidation"].update(poisson_ratio=0.5), "poisson_ratio"),
    (lambda d: d["consolidation"].update(momentum="fluid"), "momentum"),
    (lambda d: d["consolidation"].update(undrained_duration=100.0), "undrained_duration"),
])
def test_bad_case_input_names_the_key(change, message):
    data = _case_dict()
    change(data)
    with pytest.raises(sph.CaseError, match=message):
        sph.load_case(data)


def test_run_through_the_public_api_records_the_settlement(tmp_path):
    data = _case_dict()
    data["domain"].update(dimension=1, lower=[0.0], upper=[1.0], spacing=0.05)
    data["consolidation"]["boundaries"] = {"bottom": "fixed", "top": "traction"}
    data["seepage"]["fluid_bulk_modulus"] = 2.5e8
    data["time"].update(time_step=1.25e-5, end_time=0.25, output_times=[0.0, 0.2, 0.25], progress=False)
    result = sph.run(sph.load_case(data), out=tmp_path / "run")
    assert len(result.attrs["surface_displacement"]) == 3
    assert result.attrs["surface_displacement"][2] < result.attrs["surface_displacement"][1] < 0.0
    assert (tmp_path / "run" / "result.h5").exists()


def test_time_step_above_the_bound_is_refused():
    column = _column(0.05, 2.5e8)
    with pytest.raises(sph.core.integrate.StabilityError, match="Eqs. 83-85"):
        list(column.iterate(2.0 * column.stable_time_step(), [10]))


@pytest.mark.parametrize("field, value, error, message", [
    ("head", np.nan, OutOfBoundsError, r"(head|velocity_z) = nan is not finite at soil particle \d+, step 6 "),
    ("velocity", np.inf, OutOfBoundsError, r"velocity_z = (inf|nan) is not finite at soil particle \d+, step 6 "),
    # just above 1: the step bound depends on the porosity (it falls by a fifth)
    ("porosity", 1.0 + 1.0e-9, VolumeFractionError,
     r"porosity = 1\.0+\d* outside \(0, 1\) at soil particle 7, step 6"),
])
def test_a_state_that_blows_up_stops_the_run(field, value, error, message):
    # A head, stress or velocity that is not finite, or a porosity outside (0, 1), ends the run at the first
    # step after it appears (checked at every step, inside the compiled loop), naming the field, a soil
    # particle and the step. Soil particle 7 is spoilt after step 5; the chunk from 5 to 10 stops at step 6.
    # A NaN or inf spreads to its neighbours within the step; before sph.solvers.coupled_step._cut kept NaN,
    # the cut of small heads and velocities turned it into zeros and the run went on.
    column = _column(0.05, 2.5e8)
    step = 0.5 * column.stable_time_step()  # below the bound with the spoilt porosity too
    states = column.iterate(step, [5, 10], check_every=5)
    assert next(states)[0] == 5
    getattr(column, field)[column.interior[7]] = value
    with pytest.raises(error, match=message):
        next(states)


def test_no_subnormal_numbers_ahead_of_the_wave_front():
    # Ahead of the loading wave the explicit step carries a numerical precursor that falls by a constant
    # factor per neighbour spacing; sph.solvers.coupled_step cuts velocities and heads below 1e-150 to zero so that
    # its values never become subnormal (whose arithmetic is up to a hundred times slower). A 1D column of
    # 2000 particles, 400 steps: the front has crossed about a tenth of it, the precursor all of it.
    column = _column(0.0005, 2.5e8)
    step = 0.9 * column.stable_time_step()
    list(column.iterate(step, [400]))
    interior = column.interior
    smallest_normal = np.finfo(np.float64).tiny
    for name in ("velocity", "acceleration", "head", "stress", "carried"):
        values = np.abs(getattr(column, name)[interior]).ravel()
        assert not np.any((values > 0.0) & (values < smallest_normal)), name
    still = np.abs(column.velocity[interior, 0]) == 0.0
    assert still.any() and not still.all()  # the cut acts ahead of the front only


@pytest.mark.parametrize("dimension", [1, 2])
@pytest.mark.parametrize("momentum", ["mixture", "solid"])
def test_plain_and_general_momentum_passes_agree(momentum, dimension):
    # sph.solvers.coupled_step runs the momentum pass in one of two forms: a loop without branches, compiled with the
    # dimension and the momentum equation as constants, when there is no artificial stress and the damping
    # acts on the absolute velocity; a general loop otherwise. An artificial stress coefficient of 1e-200 sends
    # the second column through the general loop while its term stays some 1e-200 of the stress term. From
    # random velocities (so that the viscosity acts on about half of the pairs), ten steps must give the same
    # velocities and heads up to rounding (the plain loop sums in a different order).
    columns = [_column(0.02, 2.5e8, momentum, dimension=dimension, stress_epsilon=coefficient)
               for coefficient in (0.0, 1.0e-200)]
    noise = 1.0e-3 * np.random.default_rng(3).standard_normal((columns[0].interior.size, dimension))
    step = 0.5 * columns[0].stable_time_step()
    for column in columns:
        column.velocity[column.interior] += noise
        list(column.iterate(step, [10]))
    plain, general = columns
    interior = plain.interior
    for name in ("velocity", "head"):
        values = getattr(plain, name)[interior]
        scale = np.abs(values).max()
        assert scale > 0.0
        np.testing.assert_allclose(getattr(general, name)[interior], values, rtol=0.0, atol=1e-12 * scale,
                                   err_msg=name)


@pytest.mark.parametrize("implicit", [False, True])
def test_a_run_in_several_calls_equals_one_call(implicit):
    """The clock goes on between calls of iterate: the load ramp (0.01 s), the stage switch (0.012 s) and the
    end of the damping (0.015 s) fall in the second and third calls, the third with half the step. Until
    2026-12-18 each call restarted the clock, and the second call ramped the load up from zero again."""
    def column():
        built = _column(0.05, 2.5e8, stage_time=0.012)
        built.parameters[P_DAMPING_END] = 0.015
        return built

    one, several = column(), column()
    step = 0.5 * one.stable_time_step(implicit_head=implicit)
    count = int(round(0.008 / step))
    *_, (_, expected) = one.iterate(step, [count, 2 * count], implicit_head=implicit)
    *_, (_, expected) = one.iterate(0.5 * step, [2 * count], implicit_head=implicit)
    for _ in several.iterate(step, [count], implicit_head=implicit):
        pass
    for _ in several.iterate(step, [count], implicit_head=implicit):
        pass
    *_, (_, computed) = several.iterate(0.5 * step, [count, 2 * count], implicit_head=implicit)
    assert several.time == pytest.approx(one.time) and one.time == pytest.approx(3 * count * step)
    for name in ("pore_pressure", "effective_stress_zz", "displacement_z"):
        scale = np.abs(expected[name]).max()
        assert np.abs(computed[name] - expected[name]).max() <= 1e-9 * scale, name


@pytest.mark.parametrize("momentum", ["mixture", "solid"])
def test_a_column_in_equilibrium_with_a_pore_pressure_gradient_stays_at_rest(momentum):
    """sigma'_zz = -q + p(z) with p linear in z balances the load at every depth (the total stress is -q).

    On a lattice the stress divergence of Eq. 72 is the raw kernel sum, which carries the factor
    M = sum_j V_j (x_j - x_i) F_ij (x_i - x_j) = 1 + eps (eps = 2.2 % in 1D at h = 1.3 dx). The mixture form
    takes all of grad p through it, so eps cancels. The solid form (Eq. 77) takes (1 - phi) grad p through it
    and phi grad p through the drag; with the drag's gradient renormalised by M^-1, as Eqs. 77 and 79 print,
    phi eps grad p was left over: an acceleration of 0.062 m/s^2 per metre of head over a metre, which held
    the consolidation column's pore pressure 0.4 % of the load off Terzaghi's series at every spacing
    (docs/findings.md F26). Both forms must now stay at rest to round-off.
    """
    skeleton = Skeleton(E, NU, RHO_S, momentum=momentum, load=LOAD, ramp_duration=0.0, damping=0.02,
                        viscosity_alpha=0.1, self_weight=False)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
    column = CoupledColumn([0.0], [1.0], 0.02, 1.3 * 0.02, skeleton, model, PHI, 2.5e8,
                           {"bottom": "fixed", "top": "traction"}, {}, {"top": FaceCondition("head", 0.0)}, 0.0,
                           skin=0.13 * 0.02)
    interior = column.interior
    elevation = column.positions[interior, 0]
    head_gradient = 1.0  # m of head per m
    column.head[interior] = head_gradient * (1.0 - elevation)  # zero at the drained face
    column.total_head[interior] = column.head[interior]
    column.stress[interior, 0, 0] = -LOAD + column.unit_weight * column.head[interior]
    list(column.iterate(1.0e-12, [1]))
    middle = (elevation > 0.25) & (elevation < 0.75)
    scale = column.unit_weight * head_gradient / ((1.0 - PHI) * RHO_S)  # grad p / rho_s-bar, m/s^2
    assert np.max(np.abs(column.acceleration[interior[middle], 0])) < 1e-9 * scale


def _geostatic_case(dimension, spacing, stress_divergence, water_table=None):
    """A dry (or, with a water table at the top, saturated and hydrostatic) elastic column 1 m high under its
    own weight, started in equilibrium (sph.simulation.equilibrium_stress): sides free-slip, base fixed, top
    a traction face without load. Dry: a pressure head of -50 m, S_r = exp(-50)."""
    data = sph.load_case(sph.case_path("consolidation_k4_mixture")).to_dict()
    if dimension == 1:
        data["domain"].update(dimension=1, lower=[0.0], upper=[1.0], spacing=spacing)
        data["consolidation"]["boundaries"] = {"bottom": "fixed", "top": "traction"}
    else:
        data["domain"].update(spacing=spacing, upper=[0.1, 1.0])
    head = [-50.0, -50.0] if water_table is None else [water_table, water_table - 1.0]
    data["seepage"]["initial_profile"] = {"elevation": [0.0, 1.0], "head": head}
    data["consolidation"].update(self_weight=True, load=0.0, ramp_duration=0.0, initial_state="equilibrium",
                                 undrained_duration=0.0, stress_divergence=stress_divergence)
    data["consolidation"]["drained_boundaries"] = {}
    data["time"].update(time_step=1.0e-7, end_time=1.0e-6, output_times=[0.0, 1.0e-6], progress=False)
    return sph.load_case(data)


@pytest.mark.parametrize("dimension", [1, 2])
def test_a_column_in_geostatic_equilibrium_stays_at_rest_with_the_corrected_divergence(dimension):
    """The first step's acceleration of the particles two kernel supports or more from the faces, where the
    initial stress is linear and M uniform: zero to round-off with (M_i^-1 + M_j^-1) / 2 grad W
    (docs/decisions.md D68); eps g upwards with the raw Eq. 72 (eps = 2.24 % in 1D, 1.05 % in 2D at
    h = 1.3 dx, docs/findings.md F7), dry and saturated alike."""
    spacing, gravity = 0.02, 9.81
    eps = {1: 0.0224, 2: 0.0105}[dimension]
    for water_table in (None, 1.0):
        accelerations = {}
        for mode in ("corrected", "raw"):
            column = sph.simulation.coupled_column(_geostatic_case(dimension, spacing, mode, water_table))
            for _ in column.iterate(1.0e-7, [0, 1]):
                pass
            height = column.initial_positions[:, dimension - 1]
            inner = (height > 4 * 1.3 * spacing) & (height < 1.0 - 4 * 1.3 * spacing)
            accelerations[mode] = column.acceleration[column.interior][inner, dimension - 1]
        assert np.abs(accelerations["corrected"]).max() < 1e-9 * gravity
        # in the mixture equation the lattice factor acts on the total stress: (1 + eps) rho_t g - rho_t g
        assert np.allclose(accelerations["raw"] / gravity, eps, atol=1e-3)


def test_a_free_face_has_no_ghosts():
    """box_with_ghosts(..., free_faces=("top",)) (docs/decisions.md D69): no ghost lies above the box, the other
    faces keep their layers; a hydraulic condition on a free face and an unknown face name are refused."""
    from sph.core.boundaries import box_with_ghosts

    spacing, smoothing_length = 0.02, 0.026
    full = box_with_ghosts([0.0, 0.0], [0.1, 0.2], spacing, smoothing_length, 0.0026, {})
    free = box_with_ghosts([0.0, 0.0], [0.1, 0.2], spacing, smoothing_length, 0.0026, {}, ("top",))
    assert np.all(free.positions[:, 1] < 0.2)
    assert np.any(full.positions[:, 1] > 0.2)
    assert (~free.is_ghost).sum() == (~full.is_ghost).sum() == 50
    assert np.all(free.positions[free.ghosts, 1] < 0.2)
    with pytest.raises(ValueError, match="a free face is impervious"):
        box_with_ghosts([0.0, 0.0], [0.1, 0.2], spacing, smoothing_length, 0.0026,
                        {"top": FaceCondition("head", 0.0)}, ("top",))
    with pytest.raises(ValueError, match="free faces"):
        box_with_ghosts([0.0, 0.0], [0.1, 0.2], spacing, smoothing_length, 0.0026, {}, ("front",))


def test_the_surface_layers_of_a_free_face_take_the_raw_kernel_gradient():
    """The momentum pass's M^-1 (sph.solvers.coupled_step.divergence_renormalisation_into): the identity where
    M^-1 has an eigenvalue above DIVERGENCE_LIMIT (the outer layers under a free top), M^-1 itself elsewhere;
    identities throughout with the raw Eq. 72."""
    from sph.solvers.coupled import DIVERGENCE_LIMIT

    for mode in ("corrected", "raw"):
        case = _geostatic_case(2, 0.02, mode)
        data = case.to_dict()
        data["consolidation"]["boundaries"]["top"] = "free"
        column = sph.simulation.coupled_column(sph.load_case(data))
        for _ in column.iterate(1.0e-7, [0, 1]):
            pass
        soil = column.interior
        matrices = column.divergence_renormalisation[soil]
        height = column.initial_positions[:, 1]
        if mode == "raw":
            assert np.array_equal(matrices, np.broadcast_to(np.eye(2), matrices.shape))
            continue
        largest = np.linalg.eigvalsh(column.full_renormalisation[soil]).max(axis=1)
        limited = largest > DIVERGENCE_LIMIT
        assert np.all(limited[height > 0.99]) and not np.any(limited[height < 0.9])
        assert np.array_equal(matrices[limited], np.broadcast_to(np.eye(2), matrices[limited].shape))
        assert np.array_equal(matrices[~limited], column.full_renormalisation[soil][~limited])

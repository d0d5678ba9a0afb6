"""The Drucker-Prager skeleton of the coupled solver, the traction face under finite strain, and the implicit
head's storage floor (sph.solvers.coupled, sph.solvers.coupled_step, sph.solvers.coupled_implicit).

Exact properties used: a column in static equilibrium carries the load of its traction face whatever its
strain (sigma'_zz = -q with the head drained to zero); a stress returned by the corrector of Table 2 lies on
the yield surface, y = 0 (Eq. 59), to the corrector's tolerance; the SPH stress of each particle equals
Table 2 applied at one point along that particle's own strain path. The comparison with an independent
material point along the oedometric path is the verification case ``oedometer``
(verification/cases/oedometer.py).
"""

import copy

import numpy as np
import pytest

import sph
from sph.models.drucker_prager import RETURN_TOLERANCE, strength, yield_value
from sph.simulation import coupled_column
from sph.solvers.coupled_implicit import STORAGE_RATIO_FLOOR

LOAD = 5.0e4  # Pa, the shipped case's


def _case(elastic=False, ramp=1.0, spacing=0.05):
    data = copy.deepcopy(sph.load_case(sph.case_path("oedometer_drucker_prager_1d")).to_dict())
    if elastic:
        del data["soil"]
    data["domain"]["spacing"] = spacing
    data["consolidation"]["ramp_duration"] = ramp
    data["time"]["progress"] = False
    return sph.load_case(data)


def _run(column, time_step, end):
    for _ in column.iterate(time_step, [int(round(end / time_step))], implicit_head=True):
        pass


def test_a_strained_column_carries_the_whole_load_of_its_traction_face():
    # 2 % strain; the ghosts at a fixed offset from their mirrors left it carrying 94.35 % of the load
    case = _case(elastic=True, ramp=0.1)
    column = coupled_column(case)
    _run(column, case.time.time_step, 1.0)  # the ramp's vibration damped out (Eq. 86)
    soil = column.interior
    strain = np.log(column.volumes[soil] / case.domain.spacing)
    assert np.all(strain < -0.018)
    assert np.max(np.abs(column.stress[soil, 0, 0] + LOAD)) < 1.0e-4 * LOAD  # measured 5e-6 of q


def test_the_traction_ghosts_mirror_the_moving_face():
    case = _case(elastic=True, ramp=0.1)
    column = coupled_column(case)
    _run(column, case.time.time_step, 0.3)
    ghosts, mirror = column.lattice.ghosts, column.lattice.mirror
    top = column.traction_axis >= 0
    soil = column.interior
    outer, inner = column.positions[soil[-1], 0], column.positions[soil[-2], 0]
    face = outer + 0.5 * (outer - inner)
    # the ghosts are set at the start of each step, the soil has drifted once since: dt |v| apart at most
    drift = 2.0 * case.time.time_step * np.max(np.abs(column.velocity[soil]))
    offsets = column.positions[ghosts[top], 0] - face
    assert np.all(offsets > 0.0)
    assert np.allclose(offsets, face - column.positions[mirror[top], 0], rtol=0.0, atol=drift)
    assert drift < 1e-3 * case.domain.spacing


def test_returned_stresses_lie_on_the_yield_surface():
    case = _case(ramp=1.0)
    column = coupled_column(case)
    _run(column, case.time.time_step, 0.8)  # still loading, past the yield at about 0.25 s
    parameters = column.skeleton.plasticity.vector
    soil = column.interior
    plastic = column.plastic_strain[soil]
    assert np.all(plastic > 0.0)
    for i in soil:
        state = np.array([column.plastic_strain[i], 0.0, column.skeleton.plasticity.initial_fines])
        alpha, k_c, _, _, _ = strength(parameters, state[0], state[1], state[2])
        stress = column.stress[i].copy()
        scale = k_c + abs(alpha * np.trace(stress))
        # the last step may have been an elastic one (a particle unloading a little as the column vibrates)
        assert -1.0e-3 * scale < yield_value(stress, state, parameters) <= 10.0 * RETURN_TOLERANCE * scale


def test_the_elastic_skeleton_has_no_plastic_strain_and_the_same_stresses_below_yield():
    plastic, elastic = (coupled_column(_case(elastic=flag)) for flag in (False, True))
    time_step = _case().time.time_step
    for column in (plastic, elastic):
        _run(column, time_step, 0.15)  # 7.5 kPa: below the yield at about 12 kPa
    assert np.all(plastic.plastic_strain == 0.0)
    assert np.array_equal(plastic.stress, elastic.stress)


def test_the_implicit_head_factorises_again_when_the_storage_falls():
    case = _case(elastic=True)
    time_step = case.time.time_step
    counts = []
    for factor in (0.9, 0.5):
        column = coupled_column(case)
        _run(column, time_step, 10 * time_step)
        before = column._implicit.factorisations
        column.storage[column.interior] *= factor
        _run(column, time_step, 1 * time_step)
        counts.append(column._implicit.factorisations - before)
    assert 0.5 < STORAGE_RATIO_FLOOR < 0.9
    assert counts == [0, 1]


def test_a_soil_section_makes_the_skeleton_elastoplastic():
    case = _case()
    column = coupled_column(case)
    assert column.skeleton.plasticity is not None
    assert column.skeleton.plasticity.peak_friction_angle == pytest.approx(25.0)
    assert "plastic_strain" in column.snapshot()
    assert "plastic_strain" in sph.simulation.field_names(case)
    assert coupled_column(_case(elastic=True)).skeleton.plasticity is None


@pytest.mark.parametrize("section, key", [("soil", "young_modulus"), ("soil", "poisson_ratio")])
def test_the_soil_and_the_skeleton_must_share_their_elastic_constants(section, key):
    data = copy.deepcopy(sph.load_case(sph.case_path("oedometer_drucker_prager_1d")).to_dict())
    data[section][key] *= 0.9
    with pytest.raises(sph.CaseError, match=f"{section}.{key}.*consolidation.{key}"):
        sph.load_case(data)


def test_simple_shear_still_needs_the_soil_density():
    data = copy.deepcopy(sph.load_case(sph.case_path("simple_shear_s00_e00")).to_dict())
    del data["soil"]["density"]
    with pytest.raises(sph.CaseError, match="soil.density"):
        sph.load_case(data)


def test_an_equilibrium_start_under_a_ramped_load_carries_no_load_yet():
    data = copy.deepcopy(sph.load_case(sph.case_path("oedometer_drucker_prager_1d")).to_dict())
    data["consolidation"]["initial_state"] = "equilibrium"
    column = coupled_column(sph.load_case(data))
    assert np.all(column.stress[column.interior] == 0.0)  # saturated at h = 0, no weight: nothing to carry
    data["consolidation"]["ramp_duration"] = 0.0
    column = coupled_column(sph.load_case(data))
    assert np.allclose(column.stress[column.interior, 0, 0], -LOAD)


def test_a_plane_column_with_free_slip_sides_yields_as_the_line_of_particles():
    data = copy.deepcopy(sph.load_case(sph.case_path("oedometer_drucker_prager_1d")).to_dict())
    data["time"]["progress"] = False
    plane = copy.deepcopy(data)
    plane["domain"].update(dimension=2, lower=[0.0, 0.0], upper=[0.2, 1.0])
    plane["seepage"]["initial_profile"] = {"elevation": [0.0, 1.0], "head": [0.0, 0.0]}
    plane["consolidation"]["boundaries"] = {"left": "slip", "right": "slip", "bottom": "fixed", "top": "traction"}
    columns = [coupled_column(sph.load_case(d)) for d in (data, plane)]
    time_step = sph.load_case(data).time.time_step
    for column in columns:
        _run(column, time_step, 0.6)  # loading, past the yield at about 0.25 s
    line, two = columns
    elevation = two.initial_positions[:, 1]
    rows = [np.isclose(elevation, z) for z in np.unique(elevation)]
    plastic = two.plastic_strain[two.interior]
    assert max(np.ptp(plastic[row]) for row in rows) < 1e-9 * plastic.max()  # no x-dependence (measured 1e-13)
    row_mean = np.array([plastic[row].mean() for row in rows])
    difference = np.max(np.abs(row_mean - line.plastic_strain[line.interior])) / plastic.max()
    # the 2D and 1D kernels are different discretisations of the same column (their loading paths differ a
    # little while the load rises, and the plastic strain keeps that)
    assert 0.0 < difference < 1.25 * 5.54e-3  # measured 5.54e-3 of the largest plastic strain, 2026-12-18
    lateral = two.stress[two.interior, 0, 0]
    assert np.allclose(lateral, two.stress[two.interior, 2, 2], rtol=1e-9)  # in-plane and out-of-plane alike


def test_a_three_dimensional_box_is_refused_with_the_reason():
    # its momentum pass has no third component: a loaded 3D box used to stay at rest
    from sph.core.boundaries import FaceCondition
    from sph.models.hydraulics import HydraulicModel
    from sph.solvers.coupled import CoupledColumn, Skeleton

    skeleton = Skeleton(2.0e7, 0.33, 2000.0, load=1.0e4, self_weight=False)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
    with pytest.raises(ValueError, match="1D and 2D"):
        CoupledColumn([0.0, 0.0, 0.0], [0.4, 0.4, 1.0], 0.1, 0.13, skeleton, model, 0.36, 2.0e8,
                      {"top": "traction"}, {}, {"top": FaceCondition("head", 0.0)}, 0.0)


def test_a_three_dimensional_consolidation_case_is_refused_on_load():
    data = copy.deepcopy(sph.load_case(sph.case_path("oedometer_drucker_prager_1d")).to_dict())
    data["domain"].update(dimension=3, lower=[0.0, 0.0, 0.0], upper=[0.4, 0.4, 1.0], spacing=0.1)
    data["consolidation"]["boundaries"] = {"bottom": "fixed", "top": "traction"}
    with pytest.raises(sph.CaseError, match="domain.dimension"):
        sph.load_case(data)

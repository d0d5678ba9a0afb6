"""Seepage on rigid soil: ghost boundaries, steady states with closed forms, water balance, bad input."""

import numpy as np
import pytest

import sph
from sph.boundaries import FaceCondition, box_with_ghosts
from sph.hydraulics import HydraulicModel
from sph.seepage import SeepageColumn, StabilityError

DAY = 86400.0
GARDNER = HydraulicModel("gardner", "gardner", 0.23, 1.0, 2.0, 1.0 / DAY)


def test_ghost_mirrors_are_reflections():
    lattice = box_with_ghosts([0.0, 0.0], [0.1, 0.3], 0.02, 0.026, 0.0026, {})
    ghosts, mirrors = lattice.positions[lattice.ghosts], lattice.positions[lattice.mirror]
    assert not lattice.is_ghost[lattice.mirror].any()
    for axis, (low, high) in enumerate(((0.0, 0.1), (0.0, 0.3))):
        below, above = ghosts[:, axis] < low, ghosts[:, axis] > high
        assert np.allclose(mirrors[below, axis], 2 * low - ghosts[below, axis])
        assert np.allclose(mirrors[above, axis], 2 * high - ghosts[above, axis])
        inside = ~(below | above)
        assert np.allclose(mirrors[inside, axis], ghosts[inside, axis])


def test_hydrostatic_state_stays_put():
    """Water table at the base, impervious top: h = -z is a steady state (no flow)."""
    column = SeepageColumn([0.0], [1.0], 0.02, 0.026, GARDNER, 0.4, 2e9, {"bottom": FaceCondition("head", 0.0)},
                           lambda p: -p[:, 0])
    *_, (step, head) = column.iterate(0.864, [0, 20000])
    assert np.max(np.abs(head + column.positions[column.interior, 0])) < 1e-9
    assert np.max(np.abs(column.darcy_velocity(column.head))) < 1e-15


def test_steady_infiltration_matches_closed_form():
    """Gardner's steady infiltration q into a column over a water table:
    K(z) = q + (k_sat - q) exp(-g_a z), h = ln(K / k_sat) / g_a (exact).
    dx = 0.02 m; the tolerance 2e-3 m is 1.25 x the measured 1.6e-3 m after 6 days.
    """
    flux = 0.1 / DAY
    column = SeepageColumn([0.0], [1.0], 0.02, 0.026, GARDNER, 0.4, 2e9,
                           {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", flux)},
                           lambda p: -p[:, 0])
    steps = int(6 * DAY / 0.864)
    *_, (_, head) = column.iterate(0.864, [0, steps])
    z = column.positions[column.interior, 0]
    conductivity = flux + (GARDNER.saturated_conductivity - flux) * np.exp(-GARDNER.shape_a * z)
    exact = np.log(conductivity / GARDNER.saturated_conductivity) / GARDNER.shape_a
    assert np.max(np.abs(head - exact)) < 2e-3
    velocity = column.darcy_velocity(column.head)[:, 0]
    assert np.allclose(velocity, -flux, rtol=0.02)


def test_water_balance_of_infiltration():
    """Stored change = prescribed inflow + exchange at the base, to the accuracy of the ghost flux condition.

    Measured at 0.5 day: -4.9e-3 at dx = 0.05 m (and at 2 days -6.9e-4, -1.2e-4,
    -2.1e-5 at dx = 0.04, 0.02, 0.01 m: order 2.5). Tolerance 1.25 x measured.
    The exchange bookkeeping closes to the time-discretisation error (the
    exchange is summed with whole-step rates, the storage is of the state):
    measured 1.2e-5 of the stored change, bound 1e-4.
    """
    column = SeepageColumn([0.0], [3.0], 0.05, 0.065, GARDNER, 0.4, 2e9,
                           {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 0.1 / DAY)},
                           lambda p: -p[:, 0])
    *_, (_, head) = column.iterate(0.864, [0, 50000])
    stored = column.stored_water(column.head) - column.initial_water
    assert abs(stored - column.face_volume.sum()) < 1e-4 * abs(stored)
    assert abs(column.water_balance_error(50000 * 0.864)) < 1.25 * 4.9e-3


def test_too_large_a_step_stops_with_a_diagnostic():
    column = SeepageColumn([0.0], [1.0], 0.02, 0.026, GARDNER, 0.4, 2e9, {"bottom": FaceCondition("head", 0.0)},
                           lambda p: 0.5 - p[:, 0])  # saturated base: storage gamma/K_f, tiny bound
    with pytest.raises(StabilityError, match="exceeds the stable bound of Eq. 84"):
        list(column.iterate(0.864, [0, 10]))


BAD_SEEPAGE = [
    ({"residual_saturation": 1.0}, "seepage.residual_saturation = 1.0"),
    ({"residual_saturation": 0.5, "saturated_saturation": 0.4}, "seepage.residual_saturation"),
    ({"retention": "van_genuchten", "shape_n": 1.0}, "seepage.shape_n = 1.0"),
    ({"saturated_conductivity": -1.0}, "seepage.saturated_conductivity = -1.0"),
    ({"porosity": 1.2}, "seepage.porosity = 1.2"),
    ({"porosity": 0.0}, "seepage.porosity = 0.0"),
    ({"boundaries": {"top": {"type": "flux"}}}, "seepage.boundaries.top"),
    ({"boundaries": {"left": {"type": "impervious"}}}, "seepage.boundaries.left"),
]


@pytest.mark.parametrize("change, fragment", BAD_SEEPAGE)
def test_bad_seepage_input_is_named(change, fragment, tmp_path):
    data = sph.load_case(sph.case_path("seepage_infiltration_1d")).to_dict()
    data["seepage"].update(change)
    with pytest.raises(sph.CaseError, match=fragment.replace(".", r"\.").replace("[", r"\[")):
        sph.load_case(data)


def test_shipped_seepage_case_runs_and_saves(tmp_path):
    data = sph.load_case(sph.case_path("seepage_infiltration_1d")).to_dict()
    data["domain"]["spacing"] = 0.02
    data["time"]["end_time"] = 0.01 * DAY
    data["time"]["output_times"] = [0.0, 0.01 * DAY]
    data["time"]["progress"] = False
    result = sph.run(sph.load_case(data), out=tmp_path / "run")
    again = sph.open_result(tmp_path / "run")
    assert again.status == "completed"
    assert set(again.field_names) >= {"head", "total_head", "saturation", "conductivity", "darcy_velocity_z"}
    assert np.allclose(again.field("head", -1), result.field("head", -1))
    # the first 0.01 day into dry soil is the hardest for the ghost flux condition:
    # measured -9.0e-3 at dx = 0.02 m (-5.0e-2 at 0.05 m, -0.16 at 0.1 m); bound 1.25 x measured
    assert abs(again.attrs["water_balance_error"]) < 1.25 * 9.0e-3


def test_initial_profile_equals_the_water_table_it_describes():
    data = sph.load_case(sph.case_path("seepage_infiltration_1d")).to_dict()
    data["domain"]["spacing"] = 0.1
    data["time"].update(end_time=864.0, output_times=[0.0, 864.0], progress=False)
    profile = {key: (dict(value) if isinstance(value, dict) else value) for key, value in data.items()}
    profile["seepage"] = dict(data["seepage"])
    del profile["seepage"]["initial_water_table"]
    profile["seepage"]["initial_profile"] = {"elevation": [0.0, 3.0], "head": [0.0, -3.0]}
    first, second = sph.run(sph.load_case(data)), sph.run(sph.load_case(profile))
    assert np.array_equal(first.field("head", -1), second.field("head", -1))
    profile["seepage"]["initial_water_table"] = 0.0
    with pytest.raises(sph.CaseError, match="exactly one of initial_water_table and initial_profile"):
        sph.load_case(profile)
    del profile["seepage"]["initial_water_table"]
    profile["seepage"]["initial_profile"] = {"elevation": [3.0, 0.0], "head": [0.0, -3.0]}
    with pytest.raises(sph.CaseError, match="elevation must increase"):
        sph.load_case(profile)

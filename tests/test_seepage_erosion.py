"""Seepage with erosion, deposition and fines transport (sph.solvers.seepage_erosion) and its case files.

Physical checks on the Sec. 4.5 column at a coarse rung (dx = 0.24 m, K_f =
2e7 Pa so that the explicit step is 0.016 s; 0.2 h of flooding, under a
second each): the signs of erosion and deposition, the water balance of the
two mixture balances, the volume-fraction stop, and Sterpi's case file
against the exact ODE.
"""

import numpy as np
import pytest

import sph
from reference.erosion_ode import SterpiTest, solve_sterpi
from sph.io.case import CaseError, load_case
from sph.simulation import SimulationError
from sph.solvers.erosion_settings import ErosionSettings
from sph.solvers.seepage_erosion import SeepageErosion

HOUR = 3600.0


def column_case(**erosion):
    data = load_case(sph.case_path("erosion_column_1d")).to_dict()
    data["seepage"]["fluid_bulk_modulus"] = 2e7
    data["domain"]["spacing"] = 0.24
    data["time"].update(time_step=0.016, end_time=0.2 * HOUR, output_times=[0.0, 0.1 * HOUR, 0.2 * HOUR],
                        progress=False)
    data["erosion"].update(erosion)
    return load_case(data)


def final(result, name):
    return result.field(name, len(result) - 1)


@pytest.fixture(scope="module")
def erosion_only():
    return sph.run(column_case(deposition_law="none"))


@pytest.fixture(scope="module")
def with_deposition():
    return sph.run(column_case())


def test_erosion_raises_porosity_and_lowers_fines(erosion_only):
    porosity, fines = final(erosion_only, "porosity"), final(erosion_only, "fines_content")
    assert porosity.max() > 0.36 + 1e-3 and porosity.min() >= 0.36 - 1e-15
    assert fines.min() < 0.2 - 1e-3 and fines.max() <= 0.2 + 1e-15
    # the skeleton is conserved exactly: (1 - fc)(1 - phi) stays (1 - fc0)(1 - phi0)
    np.testing.assert_allclose((1 - fines) * (1 - porosity), 0.8 * 0.64, rtol=1e-13)
    assert final(erosion_only, "concentration").max() > 0.01
    np.testing.assert_array_equal(final(erosion_only, "deposited_mass"), 0.0)


def test_deposition_gives_back_porosity(erosion_only, with_deposition):
    eroded = final(erosion_only, "porosity") - 0.36
    net = final(with_deposition, "porosity") - 0.36
    assert net.sum() < eroded.sum()
    assert final(with_deposition, "deposited_mass").max() > 0.0
    assert np.all(final(with_deposition, "deposition_rate") >= 0.0)
    # the clogging of Eq. 94 lowers k_sat where fines were deposited and the porosity rose least
    assert final(with_deposition, "saturated_conductivity").min() < final(erosion_only, "saturated_conductivity").min()


def test_volume_balance_conserves_water_paper_balance_creates_it():
    volume = sph.run(column_case(deposition_law="none"))
    paper = sph.run(column_case(deposition_law="none", mixture_balance="paper"))
    # measured -1.1e-3 (the ghost exchange is an estimate without the gradient correction of Eq. 73)
    assert abs(volume.attrs["water_balance_error"]) < 5e-3
    # the paper's beta = rho_s / rho_f makes (rho_s / rho_f - 1) = 1.66 times the eroded volume of extra water
    extra = paper.attrs["water_balance_error"] * abs(paper.attrs["water_net_boundary_exchange"])
    assert extra == pytest.approx((2656.0 / 1000.0 - 1.0) * paper.attrs["eroded_volume"], rel=0.15)


def test_solid_audit_is_recorded(with_deposition):
    drift = with_deposition.attrs["solid_audit_drift"]
    # first order in dx (the non-conservative Eq. 76 across the wetting front): 6.7e-4 at dx = 0.24 m to 0.6 h
    assert 0.0 < abs(drift) < 2e-3


def test_volume_fraction_breach_stops_with_diagnostic(tmp_path):
    case = column_case(erosion_law="law3", erosion_coefficient=5e4, deposition_law="none")
    with pytest.raises(SimulationError, match=r"(porosity|fines_content|concentration) = .* left \[0, 1\] at step"):
        sph.run(case, out=tmp_path / "run")
    kept = sph.open_result(tmp_path / "run")
    assert len(kept) >= 1 and "failed" in kept.status


def test_settings_reject_bad_values():
    with pytest.raises(ValueError, match="erosion_law = 'law9'"):
        ErosionSettings(erosion_law="law9")
    with pytest.raises(ValueError, match="saturation_threshold = 2"):
        ErosionSettings(saturation_threshold=2)
    with pytest.raises(ValueError, match="flow = 'steady' needs permeability"):
        ErosionSettings(flow="steady", permeability="modified_kozeny_carman")
    with pytest.raises(ValueError, match="inflow_concentration.top = 1.5"):
        ErosionSettings(inflow_concentration={"top": 1.5})


@pytest.mark.parametrize(
    "change, fragment",
    [
        ({"erosion_law": "law4"}, "erosion.erosion_law = 'law4'"),
        ({"ultimate_fines": "sterpi"}, "needs the key 'sterpi'"),
        ({"inflow_concentration": {"side": 0.0}}, "erosion.inflow_concentration.side: unknown face"),
        ({"initial_fines": 1.2}, "erosion.initial_fines = 1.2"),
        ({"flow": "steady"}, "flow = 'steady' needs permeability = 'constant'"),
    ],
)
def test_case_errors_name_key(change, fragment):
    data = load_case(sph.case_path("erosion_column_1d")).to_dict()
    data["erosion"].update(change)
    with pytest.raises(CaseError) as error:
        load_case(data)
    assert fragment in str(error.value)


def test_erosion_needs_seepage_section():
    data = load_case(sph.case_path("erosion_column_1d")).to_dict()
    del data["seepage"]
    with pytest.raises(CaseError, match="seepage: missing required section for physics 'erosion'"):
        load_case(data)


def eroded_percent(result):
    fines = np.array([result.field("fines_content", k) for k in range(len(result))])
    porosity = np.array([result.field("porosity", k) for k in range(len(result))])
    mass = (fines * (1 - porosity)).sum(axis=1)
    return 100.0 * (1.0 - mass / mass[0])


def sterpi_reference(times, coefficient=0.25):
    test = SterpiTest(gradient=0.55, saturated_conductivity=0.36 / HOUR, initial_fines=0.2, initial_porosity=0.34,
                      erosion_coefficient=coefficient, sterpi_a=4.02, sterpi_b=0.5, sterpi_c=2.64,
                      critical_gradient=0.18)
    return solve_sterpi(test, times)[2]


@pytest.mark.parametrize("scaling, passes", [(1.0, True), (1.05, False)])
def test_sterpi_case_file_against_ode(scaling, passes):
    """The shipped i = 0.55 case, coarsened to dx = 1 cm and dt = 0.01 h: within the issue's 0.2 points.

    Measured 8e-5 points (the uniform flow is exact on the lattice; the
    leap-frog error of the local ODE is second order in dt). With lambda_e
    5 % high the curve moves by about 1 point, so the same bound fails.
    """
    data = load_case(sph.case_path("erosion_sterpi_i055")).to_dict()
    data["domain"]["spacing"] = 0.01
    data["time"].update(time_step=0.01 * HOUR, progress=False)
    data["erosion"]["erosion_coefficient"] *= scaling
    result = sph.run(load_case(data))
    difference = np.max(np.abs(eroded_percent(result) - sterpi_reference(result.times)))
    assert bool(difference <= 0.2) == passes, difference


def _column_case(integration, bulk_modulus=2.0e7):
    data = load_case(sph.case_path("erosion_column_1d")).to_dict()
    data["domain"]["spacing"] = 0.24
    data["seepage"]["fluid_bulk_modulus"] = bulk_modulus
    data["time"].update(end_time=720.0, output_times=[0.0, 720.0], progress=False)
    if integration == "implicit":
        data["time"].update(integration="implicit", time_step=1.0, max_time_step=10.0)
    else:
        data["time"]["time_step"] = 720.0 / 150000
    return load_case(data)


def test_implicit_head_follows_the_explicit_run_and_conserves_water():
    explicit = sph.run(_column_case("explicit"))
    implicit = sph.run(_column_case("implicit"))
    fines = 0.2
    difference = np.max(np.abs(implicit.field("fines_content", 1) - explicit.field("fines_content", 1))) / fines
    # measured 6e-4 of fc0 at 0.6 h at this spacing (the FiPy comparison allows 2 %)
    assert difference < 2e-3
    assert implicit.attrs["steps"] < explicit.attrs["steps"] / 100
    # the mixed form keeps the water balance to the Picard tolerance; the explicit one to about 1e-3
    assert abs(implicit.attrs["water_balance_error"]) < 1e-8
    # the solver that "auto" chose for this 1D column, recorded with the run
    assert (implicit.attrs["linear_solver"], implicit.attrs["direct_fallbacks"]) == ("direct", 0)


def test_implicit_head_takes_the_paper_fluid_bulk_modulus():
    # K_f = 2e9 Pa: Eq. 84 would need 6e-5 s steps here (1.2e7 of them); the implicit mode a few hundred
    result = sph.run(_column_case("implicit", bulk_modulus=2.0e9))
    assert result.attrs["steps"] < 1000
    assert abs(result.attrs["water_balance_error"]) < 1e-8


def test_a_run_in_several_calls_equals_one_call():
    """Sterpi's law of the shipped i = 0.55 case depends on the time since the start, and the clock goes on
    between calls of iterate. Two calls differ from one by the leap-frog's restart (each call starts it with a
    half step from the current rates): 1.9e-8 in f_c, measured, against a change of 3.9e-4 over the run.
    With the clock reset before the second call, as until 2026-12-18, they differed by 1.1e-4 (measured).
    The bound lies between the two."""
    from sph.simulation import _seepage_column, erosion_settings

    data = load_case(sph.case_path("erosion_sterpi_i055")).to_dict()
    data["domain"]["spacing"] = 0.01
    case = load_case(data)

    def soil():
        column, _ = _seepage_column(case)
        return SeepageErosion(column, erosion_settings(case), case.erosion.initial_fines,
                              case.erosion.initial_concentration)

    step, count = 0.01 * HOUR, 50
    one, several = soil(), soil()
    *_, (_, expected) = one.iterate(step, [2 * count])
    for _ in several.iterate(step, [count]):
        pass
    *_, (_, computed) = several.iterate(step, [count])
    assert several.time == pytest.approx(one.time) and one.time == pytest.approx(2 * count * step)
    assert np.abs(computed["fines_content"] - expected["fines_content"]).max() < 1e-6

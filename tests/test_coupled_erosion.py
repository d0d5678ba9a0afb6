"""Erosion fields in the coupled solver (sph.solvers.coupled_erosion).

Exact statements checked: deformation alone leaves the fines content at its initial value (the coarse-grain
volume is an invariant of the skeleton's motion); a 2D strip with free-slip sides equals the 1D column; the
dense and sparse paths of the implicit head give the same eroding run; the paper's mixture balance puts its
source (rho_s / rho_w - 1) n_ex into a saturated head, the volume balance none; a fines content pushed below
zero stops the run with the field, particle and value named. The comparison with the exact ODE is the
verification case ``coupled_erosion``.
"""

import copy

import numpy as np
import pytest

import sph
import sph.solvers.coupled_implicit as coupled_implicit
from sph.core.boundaries import FaceCondition
from sph.models.hydraulics import HydraulicModel
from sph.solvers.coupled import CoupledColumn, Skeleton
from sph.solvers.coupled_erosion import E_MIXTURE, E_REGULARISATION
from sph.solvers.erosion_settings import MIXTURE_BALANCES, ErosionSettings, VolumeFractionError
from verification.cases.coupled_erosion import _column, fines_volume, parameters

DATA = parameters("ci")


def _steps(column, count, implicit=False, fraction=0.9):
    step = fraction * column.stable_time_step(implicit_head=implicit)
    for _ in column.iterate(step, [count], implicit_head=implicit):
        pass
    return step


def test_deformation_alone_keeps_the_fines_content():
    """A loaded column whose gate never opens: the porosity follows the compression, f_c stays f_c0."""
    skeleton = Skeleton(2.0e7, 0.33, 2650.0, load=1.0e4, ramp_duration=0.01, damping=0.02, viscosity_alpha=0.1,
                        self_weight=False)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
    settings = ErosionSettings(erosion_law="law1", erosion_coefficient=1.0e5, critical_gradient=1.0e9,
                               solid_density=2650.0)
    column = CoupledColumn([0.0], [1.0], 0.04, 0.052, skeleton, model, 0.36, 2.5e8,
                           {"bottom": "fixed", "top": "traction"}, {}, {"top": FaceCondition("head", 0.0)}, 0.005,
                           erosion=settings, initial_fines=0.2)
    _steps(column, 3000)
    change = np.abs(column.porosity[column.interior] - 0.36).max()
    assert change > 1e-5
    assert np.abs(column.fines_content() - 0.2).max() < 1e-12
    assert np.abs(column.erosion.fields[0, column.interior]).max() == 0.0


def test_strip_with_slip_sides_is_uniform_and_follows_the_column():
    """The 2D strip is x-independent to round-off; it differs from the 1D column by the difference of the 1D
    and 2D kernels' discretisation errors (as the seepage strip, docs/findings.md F12), far below the
    erosion itself."""
    data = dict(DATA)
    column = _column(data, 0.01, {})
    step = _steps(column, 4000)
    strip = _strip(data, 0.01)
    for _ in strip.iterate(step, [4000]):
        pass
    rows = np.round(strip.initial_positions[:, 1] / 0.01 - 0.5).astype(int)
    eroded = np.abs(column.fines_content() - data["initial_fines"]).max()
    assert eroded > 5e-4  # the run did erode
    for name in ("fines_content", "concentration", "head"):
        two = strip.snapshot()[name]
        spread = max(np.ptp(two[rows == row]) for row in np.unique(rows))
        assert spread <= 1e-12 * np.abs(two).max(), name
        one = column.snapshot()[name]
        order = np.argsort(column.initial_positions[:, 0])
        by_row = np.array([two[rows == row].mean() for row in np.unique(rows)])
        difference = np.abs(by_row - one[order]).max()
        if name == "fines_content":
            assert difference < 0.02 * eroded, name  # measured 0.0053 of the erosion at dx = 0.01 m


def _strip(data, spacing):
    """The column of the case as a 2D strip of four particle columns with free-slip sides."""
    column = _column(data, spacing, {})
    height = data["height"]
    top_head = data["gradient"] * height
    unit_weight = data["fluid_density"] * data["gravity"]
    settings = column.erosion_settings
    faces = {"top": FaceCondition("head", top_head), "bottom": FaceCondition("head", 0.0)}

    def head(points):
        return top_head * points[:, 1] / height

    def stress(points):
        values = np.zeros((points.shape[0], 3, 3))
        values[:, 1, 1] = unit_weight * (head(points) - top_head)
        return values

    return CoupledColumn([0.0, 0.0], [4 * spacing, height], spacing, data["smoothing_ratio"] * spacing,
                         column.skeleton, column.model, data["porosity"], data["fluid_bulk_modulus"],
                         {"left": "slip", "right": "slip", "top": "traction", "bottom": "fixed"}, faces, faces, 0.0,
                         initial_head=head, initial_stress=stress, erosion=settings,
                         initial_fines=data["initial_fines"])


def test_dense_and_sparse_implicit_paths_agree_with_erosion(monkeypatch):
    dense = _column(DATA, 0.005, {})
    step = _steps(dense, 600, implicit=True)
    monkeypatch.setattr(coupled_implicit, "DENSE_LIMIT", 0)
    sparse = _column(DATA, 0.005, {})
    for _ in sparse.iterate(step, [600], implicit_head=True):
        pass
    assert sparse._implicit._inverse is None and dense._implicit._inverse is not None
    for name in ("head", "fines_content", "concentration", "porosity"):
        scale = np.abs(dense.snapshot()[name]).max()
        assert np.abs(dense.snapshot()[name] - sparse.snapshot()[name]).max() <= 1e-12 * scale, name
    assert fines_volume(dense) < fines_volume(_column(DATA, 0.005, {}))


def test_head_source_of_the_mixture_balance():
    """Saturated soil: the erosion source (beta - S_r) n_ex of the head is 0 with the volume balance and
    (rho_s / rho_w - 1) n_ex = 1.65 n_ex with the paper's (Eqs. 41, 80; docs/errata.md E6). In a stiff pore fluid the
    paper's source raises the head by centimetres in three steps, where the volume balance moves it by 1e-11 m
    (the porosity's change of C_r and of the density); run on, the paper's column blows up and the run stops."""
    rises = {}
    for balance in ("volume", "paper"):
        column = _column(DATA, 0.01, {})
        column.erosion.codes[E_MIXTURE] = MIXTURE_BALANCES[balance]
        reference = _column(DATA, 0.01, {"erosion_coefficient": 0.0})
        step = _steps(column, 3)
        for _ in reference.iterate(step, [3]):
            pass
        rises[balance] = column.head[column.interior] - reference.head[reference.interior]
    assert np.abs(rises["volume"]).max() < 1e-9
    assert rises["paper"].min() > 1e-3


def test_fines_content_below_zero_stops_the_run():
    data = dict(DATA, erosion_coefficient=1.0e12)
    column = _column(data, 0.01, {})
    with pytest.raises((VolumeFractionError, ValueError), match=r"(fines_content|porosity) = .* soil particle"):
        _steps(column, 2000)


@pytest.mark.parametrize("change, message", [
    ({"solid_density": 2000.0}, "erosion.solid_density = 2000.0"),
    ({"flow": "steady"}, "erosion.flow = 'steady'"),
    ({"inflow_concentration": {"left": 0.0}}, "inflow_concentration faces"),
])
def test_bad_erosion_settings_are_named(change, message):
    column = _column(DATA, 0.01, {})
    settings = copy.deepcopy(column.erosion_settings)
    fields = {**{name: getattr(settings, name) for name in settings.__dataclass_fields__}, **change}
    with pytest.raises(ValueError, match=message):
        CoupledColumn([0.0], [0.1], 0.01, 0.013, column.skeleton, column.model, 0.34, 2e8,
                      {"top": "traction", "bottom": "fixed"}, {}, {}, 0.0, erosion=ErosionSettings(**fields))


def test_bad_initial_fines_and_stress_are_named():
    column = _column(DATA, 0.01, {})
    arguments = ([0.0], [0.1], 0.01, 0.013, column.skeleton, column.model, 0.34, 2e8,
                 {"top": "traction", "bottom": "fixed"}, {}, {}, 0.0)
    with pytest.raises(ValueError, match="initial_fines = 1.5 at soil particle 0"):
        CoupledColumn(*arguments, erosion=column.erosion_settings, initial_fines=1.5)
    with pytest.raises(ValueError, match=r"initial_stress: .* shape \(10, 3, 3\)"):
        CoupledColumn(*arguments, initial_stress=lambda points: np.zeros((points.shape[0], 3)))


def test_case_file_gives_the_column_of_the_verification_case():
    """sph/cases/coupled_erosion_column_1d.toml through sph.run (the [erosion] section with consolidation,
    initial_state = "equilibrium") equals the column that verification/cases/coupled_erosion.py builds."""
    data = sph.load_case(sph.case_path("coupled_erosion_column_1d")).to_dict()
    data["time"].update(end_time=1e-3, output_times=[0.0, 1e-3], progress=False)
    result = sph.run(sph.load_case(data))
    column = _column(DATA, data["domain"]["spacing"], {})
    for _ in column.iterate(data["time"]["time_step"], [int(round(1e-3 / data["time"]["time_step"]))]):
        pass
    snapshot = column.snapshot()
    assert abs(column.fines_content() - DATA["initial_fines"]).max() > 1e-4
    for name in ("fines_content", "concentration", "head", "porosity", "effective_stress_zz", "darcy_flux_z"):
        scale = np.abs(snapshot[name]).max()
        assert np.abs(result.field(name, 1) - snapshot[name]).max() <= 1e-13 * scale, name


def test_case_file_refuses_a_second_grain_density():
    data = sph.load_case(sph.case_path("coupled_erosion_column_1d")).to_dict()
    data["erosion"]["solid_density"] = 2000.0
    with pytest.raises(sph.CaseError, match=r"erosion.solid_density = 2000.0: must equal consolidation"):
        sph.load_case(data)


def test_no_erosion_fields_without_erosion():
    skeleton = Skeleton(2.0e7, 0.33, 2650.0)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
    column = CoupledColumn([0.0], [0.1], 0.01, 0.013, skeleton, model, 0.34, 2e8,
                           {"top": "traction", "bottom": "fixed"}, {}, {}, 0.0)
    assert not column.erosion.active and column.erosion.fields.shape[1] == 0
    assert "fines_content" not in column.snapshot()


def test_fast_seepage_settles_without_the_inertial_terms():
    """The advice of docs/findings.md F5: at k = 1e-2 m/s, K_f = 2e7 Pa, dx = 5 mm the column with
    steady seepage is not finite after 0.02 s with the terms of Eqs. 79-80 on; with them off it settles at its
    equilibrium. With the corrected kernel gradient (docs/decisions.md D68) the equilibrium start is out of
    balance at the faces by their first-order closure (docs/findings.md F32): the column moves by 6.5e-8 m at
    most and the damping takes its speed down by a factor of 100 every 3000 steps (measured 1.9e-7, 2.0e-9,
    2.0e-11 m/s after 3000, 6000, 9000 steps; with the raw Eq. 72, 1e-17 m/s throughout)."""
    data = dict(DATA, saturated_conductivity=1.0e-2, fluid_bulk_modulus=2.0e7, erosion_coefficient=0.0)
    column = _column(data, 0.005, {})
    _steps(column, 9000, implicit=True)  # 0.042 s
    assert np.abs(column.velocity).max() < 1e-9
    assert np.abs(column.positions[column.interior, 0] - column.initial_positions[:, 0]).max() < 1e-6
    exact = data["gradient"] * column.positions[column.interior, 0]
    assert np.abs(column.head[column.interior] - exact).max() < 1e-4 * data["gradient"] * data["height"]


def test_shepard_regularisation_of_the_concentration():
    """Eq. 91 every 50 steps: the run goes on and C stays in [0, 1]. Away from the inflow face the regularised
    C stays within 10 % of the plain one (measured: 6 % at 2.5 ms, dx = 10 mm); at the inflow face, whose ghosts
    carry the clear water's C = 0 (as in sph.solvers.seepage_erosion), each average pulls C towards 0."""
    plain = _column(DATA, 0.01, {})
    smoothed = _column(DATA, 0.01, {})
    smoothed.erosion.codes[E_REGULARISATION] = 50
    step = _steps(plain, 1000)
    for _ in smoothed.iterate(step, [1000]):
        pass
    one, two = plain.erosion.fields[0, plain.interior], smoothed.erosion.fields[0, smoothed.interior]
    assert 0.0 <= two.min() and two.max() <= 1.0
    order = np.argsort(plain.initial_positions[:, 0])
    one, two = one[order], two[order]
    lower = slice(0, one.size // 2)
    assert 0.0 < np.abs(two[lower] - one[lower]).max() < 0.1 * one.max()
    assert two[-1] < 0.5 * one[-1]


def test_equilibrium_start_of_a_column_with_its_weight_and_a_water_table():
    """initial_state = "equilibrium" (sph.simulation.equilibrium_stress) in 2D with the weight, the load and a
    water table at 0.6 m (suction above): after 4 ms the largest velocity is 56 times smaller than from zero
    stress (measured 1.1e-3 against 6.4e-2 m/s); what is left is the SPH stress divergence's own error."""
    base = sph.load_case(sph.case_path("consolidation_k4_mixture")).to_dict()
    speeds = {}
    for state in ("uniform", "equilibrium"):
        data = copy.deepcopy(base)
        data["domain"].update(spacing=0.025, upper=[0.1, 1.0])
        data["seepage"]["initial_profile"] = {"elevation": [0.0, 1.0], "head": [0.6, -0.4]}
        data["consolidation"].update(self_weight=True, ramp_duration=0.0, initial_state=state, undrained_duration=0.0)
        data["time"].update(time_step=1.6e-6, end_time=0.004, output_times=[0.0, 0.004], progress=False)
        result = sph.run(sph.load_case(data))
        speeds[state] = np.abs(result.field("velocity_z", 1)).max()
    assert speeds["equilibrium"] < speeds["uniform"] / 20.0


def test_rigid_and_coupled_solvers_agree_on_a_nearly_rigid_column():
    """The column of the verification case ``coupled_erosion_column`` (the skeleton moves at most 6e-7 m) run
    by the rigid-soil solver (sph.solvers.seepage_erosion, implicit head) and by the coupled one: the same equations,
    two time loops. At 2 s and dx = 5 mm they differ by 4e-5 in C (measured), against the 4.6e-3 by which
    each differs from FiPy; the bound is a tenth of that FiPy difference. Until 2026-12-18 they differed by
    2.7e-3: the rigid solver's limited scheme extrapolated the inflow state from a ghost's own gradient
    (docs/findings.md F21), which the coupled solver, with no renormalisation at its ghosts, did not."""
    from sph.solvers.seepage import SeepageColumn
    from sph.solvers.seepage_erosion import SeepageErosion
    from verification.cases import coupled_erosion_column as case

    data = case.parameters("ci")
    spacing, end = 0.005, 2.0
    coupled = case._column(data, spacing, {})
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, data["saturated_conductivity"])
    faces = {"top": FaceCondition("head", data["head"]), "bottom": FaceCondition("head", data["head"])}
    rigid_column = SeepageColumn([0.0], [data["height"]], spacing, data["smoothing_ratio"] * spacing, model,
                                 data["porosity"], data["fluid_bulk_modulus"], faces,
                                 lambda points: np.full(points.shape[0], data["head"]))
    rigid = SeepageErosion(rigid_column, coupled.erosion_settings, data["initial_fines"])
    (_, rigid_state, _), = rigid.iterate_implicit([end], 1.0e-4, 0.005)
    step = end / np.ceil(end / (0.9 * coupled.stable_time_step(implicit_head=True)))
    *_, (_, coupled_state) = coupled.iterate(step, [0, int(round(end / step))], implicit_head=True)
    rigid_order = np.argsort(rigid_column.positions[rigid_column.interior, 0])
    coupled_order = np.argsort(coupled.initial_positions[:, 0])
    difference = np.abs(rigid_state["concentration"][rigid_order] - coupled_state["concentration"][coupled_order])
    assert difference.max() < 4.6e-4

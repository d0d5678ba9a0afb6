"""The implicit pressure-head integrator (sph.implicit_head).

Exact references: the explicit SPH operator of Eq. 73 (the assembled matrix must reproduce it to
round-off, with every ghost kind); the steady state of a saturated column between two head faces
(H linear in z, which the corrected Laplacian reproduces exactly); the time order of BDF2 against a
run with a sixteen times smaller step of the same scheme (the spatial operator is then identical).
"""

import numpy as np
import pytest

from sph.boundaries import FaceCondition
from sph.hydraulics import HydraulicModel
from sph.implicit_head import ImplicitHead
from sph.seepage import SeepageColumn, _head_rates

GARDNER = HydraulicModel("gardner", "gardner", 0.23, 1.0, 2.0, 1.0 / 86400.0)


def _column(dimension, conditions, bulk_modulus=2.0e9, initial=lambda p: -p[:, -1]):
    lower, upper = ([0.0], [1.0]) if dimension == 1 else ([0.0, 0.0], [0.4, 1.0])
    return SeepageColumn(lower, upper, 0.05, 0.065, GARDNER, 0.4, bulk_modulus, conditions, initial)


@pytest.mark.parametrize("dimension", [1, 2])
def test_operator_reproduces_the_explicit_laplacian(dimension):
    conditions = {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 1.0e-6)}
    column = _column(dimension, conditions, initial=lambda p: -0.8 * p[:, -1] + 0.1 * np.sin(7 * p[:, 0]))
    integrator = ImplicitHead(column, max_step=100.0)
    matrix, constant = integrator.operator(column.head)
    interior = column.interior
    _head_rates(column.total_head, column.conductivity, column.storage, interior, column.positions, column.volumes,
                column.neighbours.indices, column.neighbours.counts, column.smoothing_length, column.renormalisation,
                column.rate)
    explicit = column.rate[interior] * column.storage[interior]
    implicit = matrix @ column.total_head[interior] + constant
    assert np.max(np.abs(implicit - explicit)) <= 1e-12 * np.max(np.abs(explicit))


def test_saturated_column_reaches_the_linear_steady_state_with_large_steps():
    # K_f = 2e9 Pa: Eq. 84 would need steps of about 0.02 s here; the implicit mode takes 1000 s
    conditions = {"bottom": FaceCondition("head", 2.0), "top": FaceCondition("head", 0.5)}
    column = _column(1, conditions, initial=lambda p: np.full(p.shape[0], 1.0))
    integrator = ImplicitHead(column, max_step=1000.0, tolerance=1e-11)
    (_, head, steps), = list(integrator.iterate([2.0e5], 10.0))
    z = column.positions[column.interior, 0]
    exact_total = 2.0 + (0.5 + 1.0 - 2.0) * z / 1.0  # H = h + z linear from 2 at z = 0 to 1.5 at z = 1
    assert np.max(np.abs(head + z - exact_total)) < 1e-8
    assert steps < 400
    assert column.stable_time_step(column.head) < 0.1  # what the explicit scheme would need


def test_bdf2_is_second_order_in_time():
    conditions = {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 2.0e-6)}
    results = []
    for step in (1600.0, 800.0, 400.0, 100.0):
        column = _column(1, conditions)
        integrator = ImplicitHead(column, max_step=step, tolerance=1e-12)
        (_, head, _), = list(integrator.iterate([12800.0], step))
        results.append(head)
    errors = [np.max(np.abs(h - results[-1])) for h in results[:-1]]
    order = np.polyfit(np.log([1600.0, 800.0, 400.0]), np.log(errors), 1)[0]
    assert order == pytest.approx(2.0, abs=0.35)


@pytest.mark.parametrize("keyword, value, message", [("max_step", 0.0, "max_step"), ("tolerance", -1.0, "tolerance"),
                                                     ("max_iterations", 1, "max_iterations")])
def test_bad_settings_are_named(keyword, value, message):
    column = _column(1, {"bottom": FaceCondition("head", 0.0)})
    settings = {"max_step": 10.0, keyword: value}
    with pytest.raises(ValueError, match=message):
        ImplicitHead(column, **settings)


def test_output_times_must_increase():
    column = _column(1, {"bottom": FaceCondition("head", 0.0)})
    with pytest.raises(ValueError, match="output_times"):
        list(ImplicitHead(column, max_step=10.0).iterate([10.0, 5.0], 1.0))


def test_case_files_choose_the_mode():
    import copy

    import sph

    data = copy.deepcopy(sph.load_case(sph.case_path("seepage_infiltration_1d")).to_dict())
    data["domain"]["spacing"] = 0.1
    data["time"].update(integration="implicit", max_time_step=86400.0 * 2e-3, end_time=86400.0 * 0.1,
                        output_times=[0.0, 8640.0], progress=False)
    result = sph.run(sph.load_case(data))
    assert result.attrs["integration"] == "implicit"
    assert 0 < result.attrs["steps"] < 1000
    shear = copy.deepcopy(sph.load_case(sph.case_path("simple_shear_s00_e00")).to_dict())
    shear["time"]["integration"] = "implicit"
    with pytest.raises(sph.CaseError, match="time.integration"):
        sph.load_case(shear)
    data["time"]["max_time_step"] = 0.5  # below the first step, 0.864 s
    with pytest.raises(sph.CaseError, match="time.max_time_step"):
        sph.load_case(data)


def test_gmres_gives_the_direct_solvers_run():
    # the same 2D run with either linear solver: the Picard iteration converges to the same heads, to well
    # inside its tolerance (1e-10 m here), since GMRES reaches a relative residual of 1e-10 per solve
    conditions = {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 2.0e-6)}
    heads = {}
    for solver in ("direct", "gmres"):
        column = _column(2, conditions)
        integrator = ImplicitHead(column, max_step=400.0, tolerance=1e-10, linear_solver=solver)
        (_, heads[solver], _), = list(integrator.iterate([4000.0], 100.0))
        if solver == "gmres":
            assert integrator.direct_fallbacks == 0
    start = _column(2, conditions)
    change = np.max(np.abs(heads["direct"] - start.head[start.interior]))
    assert change > 1e-3  # the run does something, so the comparison below can fail
    assert np.max(np.abs(heads["gmres"] - heads["direct"])) <= 1e-9


def test_gmres_that_does_not_converge_falls_back_to_the_direct_solve(monkeypatch):
    import sph.implicit_head as implicit_head

    # a residual that GMRES cannot reach in one restart
    monkeypatch.setattr(implicit_head, "GMRES_RELATIVE_RESIDUAL", 1e-30)
    monkeypatch.setattr(implicit_head, "GMRES_MAX_ITERATIONS", 1)
    conditions = {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 2.0e-6)}
    reference = ImplicitHead(_column(2, conditions), max_step=400.0, tolerance=1e-10)
    (_, expected, _), = list(reference.iterate([800.0], 100.0))
    integrator = ImplicitHead(_column(2, conditions), max_step=400.0, tolerance=1e-10, linear_solver="gmres")
    (_, head, _), = list(integrator.iterate([800.0], 100.0))
    assert integrator.direct_fallbacks > 0
    assert np.array_equal(head, expected)


def test_an_unknown_linear_solver_is_named():
    column = _column(1, {"bottom": FaceCondition("head", 0.0)})
    with pytest.raises(ValueError, match="linear_solver = 'cg'"):
        ImplicitHead(column, max_step=10.0, linear_solver="cg")

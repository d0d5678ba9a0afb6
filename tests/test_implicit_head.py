"""The implicit pressure-head integrator (sph.solvers.implicit_head).

Exact references: the explicit SPH operator of Eq. 73 (the assembled matrix must reproduce it to
round-off, with every ghost kind); the steady state of a saturated column between two head faces
(H linear in z, which the corrected Laplacian reproduces exactly); the time order of BDF2 against a
run with a sixteen times smaller step of the same scheme (the spatial operator is then identical).
"""

import numpy as np
import pytest
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg

import sph
import sph.io.quantities
import sph.solvers.implicit_head as implicit_head
from sph.core.boundaries import FaceCondition
from sph.models.hydraulics import HydraulicModel
from sph.solvers.implicit_head import ImplicitHead
from sph.solvers.seepage import SeepageColumn, head_rates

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
    head_rates(column.total_head, column.conductivity, column.storage, interior, column.positions, column.volumes,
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

    data = copy.deepcopy(sph.load_case(sph.case_path("seepage_infiltration_1d")).to_dict())
    data["domain"]["spacing"] = 0.1
    data["time"].update(integration="implicit", max_time_step=86400.0 * 2e-3, end_time=86400.0 * 0.1,
                        output_times=[0.0, 8640.0], progress=False)
    result = sph.run(sph.load_case(data))
    assert result.attrs["integration"] == "implicit"
    assert 0 < result.attrs["steps"] < 1000
    # the case file's linear solver reaches the integrator: multigrid instead of the 1D default (SuperLU)
    # gives the same heads to well inside the Picard tolerance (1e-8 m); the head changes by metres
    multigrid = sph.run(sph.load_case({**data, "time": {**data["time"], "linear_solver": "amg"}}))
    assert (result.attrs["linear_solver"], multigrid.attrs["linear_solver"]) == ("direct", "amg")
    assert multigrid.attrs["direct_fallbacks"] == 0
    heads = result.field("head", 1), multigrid.field("head", 1)
    assert np.max(np.abs(heads[0] - result.field("head", 0))) > 0.1
    assert np.max(np.abs(heads[1] - heads[0])) <= 1e-7
    with pytest.raises(sph.CaseError, match="time.linear_solver"):
        sph.load_case({**data, "time": {**data["time"], "linear_solver": "cg"}})
    shear = copy.deepcopy(sph.load_case(sph.case_path("simple_shear_s00_e00")).to_dict())
    shear["time"]["integration"] = "implicit"
    with pytest.raises(sph.CaseError, match="time.integration"):
        sph.load_case(shear)
    data["time"]["max_time_step"] = 0.5  # below the first step, 0.864 s
    with pytest.raises(sph.CaseError, match="time.max_time_step"):
        sph.load_case(data)


@pytest.mark.parametrize("solver", ["gmres", "amg"])
def test_krylov_solver_gives_the_direct_solvers_run(solver):
    # the same 2D run with either linear solver: the Picard iteration converges to the same heads, to well
    # inside its tolerance (1e-10 m here), since GMRES reaches a relative residual of 1e-10 per solve
    conditions = {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 2.0e-6)}
    heads = {}
    for name in ("direct", solver):
        column = _column(2, conditions)
        integrator = ImplicitHead(column, max_step=400.0, tolerance=1e-10, linear_solver=name)
        assert integrator.linear_solver == name
        (_, heads[name], _), = list(integrator.iterate([4000.0], 100.0))
        if name == solver:
            assert integrator.direct_fallbacks == 0
    start = _column(2, conditions)
    change = np.max(np.abs(heads["direct"] - start.head[start.interior]))
    assert change > 1e-3  # the run does something, so the comparison below can fail
    assert np.max(np.abs(heads[solver] - heads["direct"])) <= 1e-9


def test_amg_solve_of_a_large_picard_matrix():
    # 2D, 4900 unknowns, one Picard matrix of a long step (1e5 s, where the storage term no longer makes the
    # matrix diagonally dominant and the incomplete LU needs hundreds of iterations): the multigrid solve
    # meets its relative residual of 1e-10 (measured 7-8 iterations up to 160k unknowns, docs/performance.md P11)
    conditions = {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 2.0e-6)}
    column = SeepageColumn([0.0, 0.0], [1.0, 1.0], 1.0 / 70, 1.3 / 70, GARDNER, 0.4, 2.0e9, conditions,
                           lambda p: -0.8 * p[:, -1] + 0.1 * np.sin(7 * p[:, 0]))
    integrator = ImplicitHead(column, max_step=1.0e5)
    assert integrator.linear_solver == "amg"  # "auto" above AMG_MINIMUM_UNKNOWNS in 2D
    matrix, _ = integrator.operator(column.head)
    _, capacity = integrator._stored(column.head)
    jacobian = sparse.diags(capacity / 1.0e5) - matrix
    right_hand_side = np.random.default_rng(3).standard_normal(matrix.shape[0])
    solution = implicit_head.amg_solve(jacobian, right_hand_side)
    residual = np.linalg.norm(jacobian @ solution - right_hand_side) / np.linalg.norm(right_hand_side)
    assert residual <= implicit_head.GMRES_RELATIVE_RESIDUAL
    assert np.allclose(solution, sparse_linalg.spsolve(jacobian.tocsc(), right_hand_side), rtol=0.0,
                       atol=1e-8 * np.max(np.abs(solution)))


def test_direct_ordering_gives_the_default_solution_with_less_fill():
    # the ordering for A^T + A (DIRECT_ORDERING) against SuperLU's default COLAMD, 2D Picard matrix of 1600
    # unknowns: the same solution to round-off, and less fill (here 176k against 191k entries; the speed is in
    # docs/performance.md P12 and `python -m verification bench`)
    conditions = {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 2.0e-6)}
    column = SeepageColumn([0.0, 0.0], [1.0, 1.0], 1.0 / 40, 1.3 / 40, GARDNER, 0.4, 2.0e9, conditions,
                           lambda p: -0.8 * p[:, -1] + 0.1 * np.sin(7 * p[:, 0]))
    integrator = ImplicitHead(column, max_step=1.0e3)
    matrix, _ = integrator.operator(column.head)
    _, capacity = integrator._stored(column.head)
    jacobian = (sparse.diags(capacity / 1.0e3) - matrix).tocsc()
    right_hand_side = np.random.default_rng(5).standard_normal(matrix.shape[0])
    ordered = sparse_linalg.splu(jacobian, permc_spec=implicit_head.DIRECT_ORDERING)
    default = sparse_linalg.splu(jacobian)
    assert ordered.L.nnz + ordered.U.nnz < default.L.nnz + default.U.nnz
    solution = ordered.solve(right_hand_side)
    # round-off (condition number 343): measured 2.1e-15 of the largest value
    assert np.max(np.abs(solution - default.solve(right_hand_side))) <= 1e-13 * np.max(np.abs(solution))
    assert np.array_equal(integrator._linear_solve(jacobian, right_hand_side), ordered.solve(right_hand_side))


@pytest.mark.parametrize("dimension, unknowns, expected", [(1, 10**6, "direct"), (2, 1999, "direct"),
                                                           (2, 2000, "amg"), (3, 5000, "amg")])
def test_auto_solver_choice(dimension, unknowns, expected):
    assert implicit_head.chosen_solver("auto", dimension, unknowns) == expected
    assert implicit_head.chosen_solver("gmres", dimension, unknowns) == "gmres"


def test_case_file_names_the_solvers_of_the_module():
    assert sph.io.quantities.LINEAR_SOLVERS == implicit_head.LINEAR_SOLVERS


@pytest.mark.parametrize("solver", ["gmres", "amg"])
def test_krylov_solve_that_does_not_converge_falls_back_to_the_direct_solve(monkeypatch, solver):
    # a residual that GMRES cannot reach in one restart
    monkeypatch.setattr(implicit_head, "GMRES_RELATIVE_RESIDUAL", 1e-30)
    monkeypatch.setattr(implicit_head, "GMRES_MAX_ITERATIONS", 1)
    conditions = {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 2.0e-6)}
    reference = ImplicitHead(_column(2, conditions), max_step=400.0, tolerance=1e-10, linear_solver="direct")
    (_, expected, _), = list(reference.iterate([800.0], 100.0))
    integrator = ImplicitHead(_column(2, conditions), max_step=400.0, tolerance=1e-10, linear_solver=solver)
    (_, head, _), = list(integrator.iterate([800.0], 100.0))
    assert integrator.direct_fallbacks > 0
    assert np.array_equal(head, expected)


def test_an_unknown_linear_solver_is_named():
    column = _column(1, {"bottom": FaceCondition("head", 0.0)})
    with pytest.raises(ValueError, match="linear_solver = 'cg'"):
        ImplicitHead(column, max_step=10.0, linear_solver="cg")

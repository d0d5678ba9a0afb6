"""Self-verification of the FiPy finite-volume erosion column (reference.erosion_fv).

1. transport alone: a Gaussian against its exact translated cell averages (order near 1 for
   upwind, clearly above 1 for van Leer, Richardson in time); a top hat stays in [0, 1];
2. uniform saturated seepage: porosity against the closed form of the erosion ODE (order 1 in
   dt, order 2 after Richardson);
3. the head equation without erosion against the scikit-fem Richards solver (paper Sec. 4.3);
4. the paper's Sec. 4.5 column: solid audit and the signs of erosion and deposition;
5. grid convergence of the paper column at 0.2 h;
6. bad input.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import erf

from reference.erosion_fv import (HOUR, ErosionColumnProblem, advect_profile, fines_content, richardson_in_time,
                                  solve_erosion_column)
from reference.hydraulics import Gardner
from reference.richards_fem import ColumnProblem, solve_richards

DAY = 86400.0  # s

# Paper column runs: largest step 40 s after a ramp from 0.1 s (x2), to keep the file fast.
PAPER_STEPS = dict(time_step=40.0, first_time_step=0.1, growth=2.0)
PAPER_TIME = 0.2 * HOUR


def fitted_order(sizes, errors):
    """Least-squares slope of log(error) against log(size)."""
    return float(np.polyfit(np.log(sizes), np.log(errors), 1)[0])


# --------------------------------------------------------------------------
# 1. Transport
# --------------------------------------------------------------------------
SIGMA, START, TRAVEL = 0.1, 0.7, 0.2  # m: Gaussian width and centre, downward travel


def gaussian(z):
    return np.exp(-0.5 * ((z - START) / SIGMA) ** 2)


def exact_cell_averages(centres, size, shift):
    """Cell averages of the Gaussian translated by ``shift`` (m)."""
    centre = START + shift
    scale = SIGMA * math.sqrt(2.0)
    upper, lower = (centres + size / 2 - centre) / scale, (centres - size / 2 - centre) / scale
    return (erf(upper) - erf(lower)) * SIGMA * math.sqrt(math.pi / 2.0) / size


def gaussian_l1_error(cell_count, advection):
    """L1 error (m) at t = TRAVEL / 1 m/s of 2 C(dt/2) - C(dt), Courant number 1, q = -1 m/s, w = 1.

    Limiter sweeps to 1e-10, far below the errors measured (>= 1e-3)."""
    time_step = 1.0 / cell_count
    runs = [
        advect_profile(
            gaussian, 1.0, cell_count, -1.0, [TRAVEL], time_step, advection, time_refinement=refinement,
            tolerance=1e-10, anderson_depth=6,
        )
        for refinement in (1, 2)
    ]
    extrapolated = 2.0 * runs[1].concentration[-1] - runs[0].concentration[-1]
    size = 1.0 / cell_count
    return float(np.sum(np.abs(extrapolated - exact_cell_averages(runs[0].centres, size, -TRAVEL))) * size)


def test_upwind_gaussian_first_order():
    """Upwind: first order. Margin 0.25: at sigma/dx = 5-40 the L1 error is still slightly
    pre-asymptotic (below 1 on the coarsest pair, tending to 1)."""
    counts = np.array([50, 100, 200, 400])
    errors = np.array([gaussian_l1_error(count, "upwind") for count in counts])
    order = fitted_order(1.0 / counts, errors)
    print(f"\nupwind Gaussian L1 errors {errors}, fitted order {order:.3f}")
    assert 0.75 < order < 1.25


def test_van_leer_gaussian_above_first_order():
    """van Leer: second order on smooth profiles except where the limiter clips the extremum
    (L1 order 1.7-2 expected); asserted > 1.5."""
    counts = np.array([25, 50, 100])
    errors = np.array([gaussian_l1_error(count, "van_leer") for count in counts])
    order = fitted_order(1.0 / counts, errors)
    print(f"\nvan Leer Gaussian L1 errors {errors}, fitted order {order:.3f}")
    assert order > 1.5
    assert errors[-1] < 0.25 * gaussian_l1_error(100, "upwind")


def test_van_leer_top_hat_bounded():
    """No new extrema: backward Euler with the limited face values (sweeps converged to 1e-12)
    keeps C in [0, 1] to round-off, here 1e-10."""

    def top_hat(z):
        return ((z > 0.55) & (z < 0.85)).astype(float)

    run = advect_profile(top_hat, 1.0, 40, -1.0, [0.1, 0.2], 0.5 / 40, "van_leer", anderson_depth=6)
    print(f"\ntop hat: min {run.concentration.min():.3e}, max - 1 {run.concentration.max() - 1:.3e}")
    assert run.concentration.min() > -1e-10
    assert run.concentration.max() < 1.0 + 1e-10
    assert run.concentration[-1].max() > 0.99  # still a plateau, not smeared to nothing


def test_transport_outflow_and_inflow_balance():
    """What leaves through the outflow face plus what stays equals what was there plus what entered."""
    run = advect_profile(
        gaussian, 1.0, 20, -1.0, [0.0, 0.6, 0.9], 0.05, "van_leer", inflow_concentration=0.25, tolerance=1e-8,
    )
    stored = run.concentration.sum(axis=1) / 20
    np.testing.assert_allclose(stored + run.outflow, stored[0], rtol=0, atol=1e-13)
    refilled = run.centres > 0.7  # well behind the (smeared) inflow front, 0.9 m from the top
    np.testing.assert_allclose(run.concentration[-1][refilled], 0.25, atol=1e-4)


# --------------------------------------------------------------------------
# 2. Erosion ODE under uniform seepage
# --------------------------------------------------------------------------
def uniform_flow_problem():
    """Saturated 1 m column, H = 2 m at the base and 4 m at the top: q = -2 k_sat, uniform."""
    return ErosionColumnProblem.paper(
        height=1.0, bottom_head=2.0, top_head=3.0, fluid_bulk_modulus=math.inf,
        saturated_conductivity_model="constant", saturated_conductivity=1e-3,
        erosion_coefficient=10.0, deposition_law="none",
    )


def exact_porosity(problem, speed, time):
    """1 - s with (s - s0) + n_ss ln((s - n_ss)/(s0 - n_ss)) = -lambda_e |q| t."""
    solid0, skeleton = 1.0 - problem.initial_porosity, problem.skeleton_fraction
    rate = problem.erosion_coefficient * speed

    def residual(solid):
        return (solid - solid0) + skeleton * math.log((solid - skeleton) / (solid0 - skeleton)) + rate * time

    return 1.0 - brentq(residual, skeleton * (1 + 1e-15) + 1e-300, solid0, xtol=1e-15, rtol=1e-15)


def test_erosion_ode_closed_form():
    """Backward Euler: error ~ dt (ratio 2 per halving, margin 0.1 in the order); Richardson
    2 u(dt/2) - u(dt) second order (margin 0.3) and 20 times smaller than u(dt/4)."""
    problem = uniform_flow_problem()
    times = [0.0, 20.0, 40.0]
    runs = [
        solve_erosion_column(problem, 4, times, time_step=10.0, first_time_step=10.0, time_refinement=r)
        for r in (1, 2, 4)
    ]
    speed = 2.0 * problem.saturated_conductivity
    np.testing.assert_allclose(runs[0].darcy_flux[-1], -speed, rtol=1e-12)
    exact = exact_porosity(problem, speed, times[-1])
    assert exact - problem.initial_porosity > 0.09  # a real change
    errors = np.array([abs(run.porosity[-1].mean() - exact) for run in runs])
    for run in runs:
        assert np.ptp(run.porosity[-1]) < 1e-11  # every cell the same ODE, to the sweep tolerance
        np.testing.assert_allclose(run.fines_content[-1], fines_content(problem, run.porosity[-1]))
        assert np.max(np.abs(run.solid_audit)) < 1e-12
    order = math.log2(errors[0] / errors[1])
    extrapolated = [richardson_in_time(runs[k], runs[k + 1]) for k in (0, 1)]
    richardson_errors = np.array([abs(run.porosity[-1].mean() - exact) for run in extrapolated])
    richardson_order = math.log2(richardson_errors[0] / richardson_errors[1])
    print(f"\nerosion ODE: phi exact {exact:.8f}; BE errors {errors}, order {order:.3f}; "
          f"Richardson errors {richardson_errors}, order {richardson_order:.3f}")
    assert abs(order - 1.0) < 0.1
    assert abs(math.log2(errors[1] / errors[2]) - 1.0) < 0.1
    assert abs(richardson_order - 2.0) < 0.3
    assert richardson_errors[1] < errors[2] / 20.0


# --------------------------------------------------------------------------
# 3. Richards part against scikit-fem
# --------------------------------------------------------------------------
def test_richards_against_fem():
    """Sec. 4.3 column (Gardner, 0.1 m/day on top, K_f = inf) at 0.5 day, same backward Euler step
    (0.02 day, no ramp) in both solvers, so their time errors nearly cancel.

    Tolerance: 1.25 x (FV grid error + FEM grid error), each bounded by the difference
    between two grids (the first-order bound |u_h - u_{h/2}|, no order assumed); FEM nodes
    at h/2 of the FV cells hold the FV centres exactly.
    """
    final, step = 0.5 * DAY, 0.02 * DAY
    fem_problem = ColumnProblem(
        height=3.0, porosity=0.4, model=Gardner(s_res=0.23, s_sat=1.0, g_a=2.0, k_sat=1.0 / DAY),
        initial_head=lambda z: -z, bottom=("head", 0.0), top=("flux", 0.1 / DAY),
    )
    fv_problem = ErosionColumnProblem.paper(
        height=3.0, initial_porosity=0.4, fluid_bulk_modulus=math.inf, top_kind="flux", top_inflow=0.1 / DAY,
        retention="gardner", retention_a=2.0, saturation_min=0.23, saturated_conductivity_model="constant",
        saturated_conductivity=1.0 / DAY, erosion_coefficient=0.0, deposition_law="none",
    )
    fem = [solve_richards(fem_problem, size, step, [final]) for size in (0.0125, 0.00625)]
    fv = [solve_erosion_column(fv_problem, count, [final], time_step=step, first_time_step=step) for count in (60, 120)]
    fine = fv[1]
    reference = fem[0].head_at(fine.centres, 0)
    error = float(np.max(np.abs(fine.head[-1] - reference)))
    fem_grid_error = float(np.max(np.abs(fem[0].heads[0] - fem[1].heads[0][::2])))
    fv_grid_error = float(np.max(np.abs(fv[0].head[-1] - np.interp(fv[0].centres, fine.centres, fine.head[-1]))))
    coarse_error = float(np.max(np.abs(fv[0].head[-1] - fem[0].head_at(fv[0].centres, 0))))
    tolerance = 1.25 * (fv_grid_error + fem_grid_error)
    print(f"\nRichards at 0.5 day: max|FV - FEM| {coarse_error:.3e} (60 cells), {error:.3e} (120 cells); "
          f"FV grid error {fv_grid_error:.3e}, FEM grid error {fem_grid_error:.3e}, tolerance {tolerance:.3e}; "
          f"water balance {fine.water_balance[-1]:.2e}")
    assert error < tolerance
    assert error < coarse_error / 2.0  # converging towards the FEM
    assert abs(fine.water_balance[-1]) < 1e-10
    assert np.all(fine.porosity == fv_problem.initial_porosity) and np.all(fine.concentration == 0.0)


# --------------------------------------------------------------------------
# 4, 5. Paper Sec. 4.5 column
# --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def paper_runs():
    """The paper column to 0.2 h on 25, 50, 100 cells; and on 25 cells without deposition."""
    problem = ErosionColumnProblem.paper()
    runs = {count: solve_erosion_column(problem, count, [0.0, PAPER_TIME], **PAPER_STEPS) for count in (25, 50, 100)}
    no_deposition = solve_erosion_column(
        ErosionColumnProblem.paper(deposition_law="none"), 25, [0.0, PAPER_TIME], **PAPER_STEPS
    )
    return problem, runs, no_deposition


def test_paper_solid_audit_and_signs(paper_runs):
    """Audit drift <= 1e-6 (measured: round-off, ~1e-16); water balance to the sweep tolerance
    (1e-10); erosion raises phi and lowers f_c; deposition takes some of that back."""
    problem, runs, no_deposition = paper_runs
    run = runs[25]
    print(f"\npaper, 25 cells: solid drift {run.solid_audit}, water balance {run.water_balance}")
    for result in runs.values():
        assert np.max(np.abs(result.solid_audit)) <= 1e-6
        assert np.max(np.abs(result.water_balance)) < 1e-10
    assert np.max(np.abs(no_deposition.solid_audit)) <= 1e-6
    phi0, fc0 = problem.initial_porosity, problem.initial_fines
    porosity, fines = no_deposition.porosity[-1], no_deposition.fines_content[-1]
    assert np.all(porosity >= phi0) and porosity.max() > phi0 + 1e-3
    assert np.all(fines <= fc0) and fines.min() < fc0 - 1e-3
    assert np.all(no_deposition.deposited_mass == 0.0)
    gain_with, gain_without = np.sum(run.porosity[-1] - phi0), np.sum(porosity - phi0)
    assert 0.0 < gain_with < gain_without
    assert np.all(run.porosity[-1] <= porosity + 1e-12)
    assert np.all(run.deposited_mass[-1] >= 0.0) and run.deposited_mass[-1].max() > 0.0
    assert np.all(run.concentration[-1] >= -1e-12)
    np.testing.assert_allclose(run.pressure, problem.unit_weight * run.head)


def restrict(values, factor):
    """Cell averages of ``factor`` consecutive cells."""
    return values.reshape(-1, factor).mean(axis=1)


def test_paper_grid_convergence(paper_runs):
    """Porosity and fines content at 0.2 h: L1 differences between successive grids (restricted to
    the 25 cells), observed order asserted > 0.5 (positive with margin; a sharp wetting front)."""
    problem, runs, _ = paper_runs
    size = problem.height / 25
    orders = {}
    for name in ("porosity", "fines_content"):
        fields = [restrict(getattr(runs[count], name)[-1], count // 25) for count in (25, 50, 100)]
        first, second = (np.sum(np.abs(fields[k + 1] - fields[k])) * size for k in (0, 1))
        orders[name] = math.log2(first / second)
        print(f"\n{name} at 0.2 h: L1 differences {first:.3e}, {second:.3e}, observed order {orders[name]:.2f}")
    for name, order in orders.items():
        assert order > 0.5, name


# --------------------------------------------------------------------------
# 6. Bad input
# --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "field, value",
    [
        ("saturated_conductivity", -5e-5),
        ("initial_porosity", 1.2),
        ("initial_porosity", 0.0),
        ("retention", "brooks_corey"),
        ("erosion_coefficient", -0.4),
    ],
)
def test_bad_input_names_field_and_value(field, value):
    with pytest.raises(ValueError, match=rf"{field} = {value!r}"):
        ErosionColumnProblem.paper(**{field: value})


def test_bad_solver_arguments():
    problem = ErosionColumnProblem.paper()
    with pytest.raises(ValueError, match="cell_count"):
        solve_erosion_column(problem, 1, [1.0])
    with pytest.raises(ValueError, match="output_times"):
        solve_erosion_column(problem, 10, [2.0, 1.0])
    with pytest.raises(ValueError, match="advection"):
        solve_erosion_column(problem, 10, [1.0], advection="central")

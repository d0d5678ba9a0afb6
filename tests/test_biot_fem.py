"""Self-verification of the scikit-fem Biot (u-p) consolidation reference (reference.biot_fem).

Exact solution: Terzaghi's series for the excess pore pressure and the degree of consolidation,
which the 1D Biot equations reproduce exactly for a load held on an elastic column (compressible
fluid included through c_v). Checks: the undrained state, the pressure against the series at the
time factors of the harness, and the observed orders in space (P1 pressure: 2) and time (backward
Euler: 1; with Richardson extrapolation: 2).
"""

import numpy as np
import pytest

from reference.biot_fem import ConsolidationProblem, solve_consolidation, terzaghi_degree, terzaghi_pressure

PROBLEM = ConsolidationProblem(1.0, 2.0e7, 0.33, 0.36, 2.0e9, 1.0e-4, 1.0e4)
FACTORS = np.array([0.005, 0.01, 0.05, 0.1, 0.2, 0.5, 1.0])


def _pressure_error(solution, factors):
    depth = (PROBLEM.height - solution.elevations) / PROBLEM.height
    return max(float(np.max(np.abs(solution.pressure[k] - terzaghi_pressure(depth, t, PROBLEM.undrained_pressure))))
               for k, t in enumerate(factors)) / PROBLEM.load


def test_series_checks():
    # the classical values of the series, docs/decisions.md D15
    assert terzaghi_degree(0.19673) == pytest.approx(0.5, abs=1e-4)
    assert terzaghi_degree(0.84809) == pytest.approx(0.9, abs=1e-4)
    assert terzaghi_pressure(0.5, 0.1) == pytest.approx(0.73565, abs=1e-4)


def test_undrained_state_is_uniform_skempton_pressure():
    solution = solve_consolidation(PROBLEM, PROBLEM.time_of([0.1]), elements=50, steps_per_output=10)
    assert np.allclose(solution.undrained_pressure, PROBLEM.undrained_pressure, rtol=1e-10)
    fluid = PROBLEM.fluid_bulk_modulus / PROBLEM.porosity
    assert PROBLEM.undrained_pressure == pytest.approx(PROBLEM.load * fluid / (PROBLEM.constrained_modulus + fluid))


def test_against_series_within_issue_figure():
    # issue figure 0.5 % of the load; measured 1.7e-5 at 400 elements, 200 steps per output, Richardson
    solution = solve_consolidation(PROBLEM, PROBLEM.time_of(FACTORS), elements=200, steps_per_output=100)
    error = _pressure_error(solution, FACTORS)
    assert error < 1.25 * 6.75e-5  # measured at these settings on 2026-12-13
    assert np.max(np.abs(solution.degree - terzaghi_degree(FACTORS))) < 1.25 * 7.9e-6


def test_space_order_is_two():
    factors = np.array([0.1, 0.2])
    errors = [_pressure_error(solve_consolidation(PROBLEM, PROBLEM.time_of(factors), elements=n,
                                                  steps_per_output=400), factors) for n in (10, 20, 40)]
    order = np.polyfit(np.log([1 / 10, 1 / 20, 1 / 40]), np.log(errors), 1)[0]
    assert order == pytest.approx(2.0, abs=0.3)  # P1 pressure, P2 displacement: second order in the pressure


@pytest.mark.parametrize("richardson, expected", [(False, 1.0), (True, 2.0)])
def test_time_order(richardson, expected):
    factors = np.array([0.05, 0.1])
    errors = [_pressure_error(solve_consolidation(PROBLEM, PROBLEM.time_of(factors), elements=400,
                                                  steps_per_output=n, richardson=richardson), factors)
              for n in (5, 10, 20)]
    order = np.polyfit(np.log([1 / 5, 1 / 10, 1 / 20]), np.log(errors), 1)[0]
    assert order == pytest.approx(expected, abs=0.35)


def test_wrong_parameter_is_seen():
    # 5 % stiffer soil: the series of the true problem is missed by far more than the FEM error
    stiff = ConsolidationProblem(1.0, 2.1e7, 0.33, 0.36, 2.0e9, 1.0e-4, 1.0e4)
    solution = solve_consolidation(stiff, PROBLEM.time_of(FACTORS), elements=200, steps_per_output=100)
    assert _pressure_error(solution, FACTORS) > 10 * 6.75e-5


@pytest.mark.parametrize("field, value", [("height", 0.0), ("poisson_ratio", 0.5), ("porosity", 1.0),
                                          ("permeability", -1.0), ("fluid_bulk_modulus", 0.0)])
def test_bad_input_names_field(field, value):
    values = dict(height=1.0, young_modulus=2e7, poisson_ratio=0.33, porosity=0.36, fluid_bulk_modulus=2e9,
                  permeability=1e-4, load=1e4)
    values[field] = value
    with pytest.raises(ValueError, match=field):
        ConsolidationProblem(**values)


def test_output_times_must_increase():
    with pytest.raises(ValueError, match="output_times"):
        solve_consolidation(PROBLEM, [1.0, 0.5])

"""Self-verification of the 1D Richards reference solver (reference.richards_fem) and its
hydraulic models (reference.hydraulics).

* hydraulic functions: bounds, monotonicity, saturated limits, analytical slope against
  central differences, the cancellation-free Mualem formula against the literal one;
* manufactured solution head = -1 - 0.5 cos(pi z / L) exp(-t / T) (both ends Dirichlet,
  source derived from the exact solution): L2 order in space (dt ~ dz^2) and in time;
* steady Gardner infiltration, closed form K(z) = q + (k_sat - q) exp(-g_a z);
* mass balance of the paper's Sec. 4.3 infiltration column.
"""

import math

import numpy as np
import pytest
from skfem import Basis, ElementLineP1, Functional, MeshLine, asm

from reference.hydraulics import Gardner, VanGenuchten
from reference.richards_fem import ColumnProblem, solve_richards

DAY = 86400.0  # s

MODELS = {
    "gardner": Gardner(s_res=0.23, s_sat=1.0, g_a=2.0, k_sat=1.0 / DAY),
    "van_genuchten_n1.5": VanGenuchten(s_res=0.1, s_sat=0.95, g_a=1.5, g_n=1.5, k_sat=1e-5),
    "van_genuchten_n3": VanGenuchten(s_res=0.05, s_sat=1.0, g_a=0.8, g_n=3.0, k_sat=2e-4, g_l=1.0),
}


# --------------------------------------------------------------------------
# Hydraulic functions
# --------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(MODELS))
def test_bounds_and_monotone_in_suction(name):
    model = MODELS[name]
    head = np.linspace(-50.0, 5.0, 4001)
    saturation = model.saturation(head)
    conductivity = model.conductivity(head)
    assert np.all(saturation >= model.s_res) and np.all(saturation <= model.s_sat)
    assert np.all(conductivity >= 0.0) and np.all(conductivity <= model.k_sat)
    # head increasing = suction decreasing: both non-decreasing in head
    assert np.all(np.diff(saturation) >= 0.0)
    assert np.all(np.diff(conductivity) >= 0.0)
    assert np.all(model.saturation_slope(head) >= 0.0)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_saturated_limits(name):
    model = MODELS[name]
    head = np.array([0.0, 1e-12, 0.3, 10.0])
    np.testing.assert_array_equal(model.saturation(head), model.s_sat)
    np.testing.assert_array_equal(model.conductivity(head), model.k_sat)
    np.testing.assert_array_equal(model.saturation_slope(head), 0.0)
    # continuous at head = 0 from the unsaturated side
    assert model.saturation(-1e-12) == pytest.approx(model.s_sat, rel=1e-9)
    assert model.conductivity(-1e-12) == pytest.approx(model.k_sat, rel=1e-5)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_saturation_slope_against_central_differences(name):
    model = MODELS[name]
    head = -np.geomspace(0.1, 4.0, 200) / model.g_a
    step = 1e-5 * np.abs(head)
    difference = (model.saturation(head + step) - model.saturation(head - step)) / (2.0 * step)
    np.testing.assert_allclose(model.saturation_slope(head), difference, rtol=1e-6)


def test_vectorised_shapes():
    for model in MODELS.values():
        head = -np.ones((3, 4))
        for method in (model.saturation, model.saturation_slope, model.conductivity):
            assert method(head).shape == (3, 4)
        assert np.ndim(model.saturation(-1.0)) == 0


@pytest.mark.parametrize("name", ["van_genuchten_n1.5", "van_genuchten_n3"])
def test_mualem_against_literal_formula(name):
    model = MODELS[name]
    head = -np.geomspace(0.05, 5.0, 50) / model.g_a
    effective = (1.0 + (model.g_a * np.abs(head)) ** model.g_n) ** (-model.g_m)
    literal = model.k_sat * effective**model.g_l * (1.0 - (1.0 - effective ** (1.0 / model.g_m)) ** model.g_m) ** 2
    np.testing.assert_allclose(model.conductivity(head), literal, rtol=1e-8)


@pytest.mark.parametrize(
    "factory, keyword, value",
    [
        (Gardner, "s_res", 1.0),
        (Gardner, "s_sat", 0.1),
        (Gardner, "k_sat", -1.0),
        (Gardner, "g_a", 0.0),
        (VanGenuchten, "g_n", 1.0),
        (VanGenuchten, "k_sat", -1e-5),
        (VanGenuchten, "s_sat", 1.2),
    ],
)
def test_invalid_hydraulic_parameters(factory, keyword, value):
    parameters = {"s_res": 0.2, "s_sat": 1.0, "g_a": 1.0, "k_sat": 1e-5}
    if factory is VanGenuchten:
        parameters["g_n"] = 2.0
    parameters[keyword] = value
    with pytest.raises(ValueError, match=keyword):
        factory(**parameters)


@pytest.mark.parametrize(
    "keyword, value",
    [("porosity", 1.2), ("porosity", 0.0), ("height", -1.0), ("top", ("flux",)), ("bottom", ("suction", 1.0))],
)
def test_invalid_column(keyword, value):
    parameters = {"height": 1.0, "porosity": 0.4, "model": MODELS["gardner"], "initial_head": lambda z: -z}
    parameters[keyword] = value
    with pytest.raises(ValueError, match=keyword):
        ColumnProblem(**parameters)


def test_invalid_solver_arguments():
    problem = ColumnProblem(height=1.0, porosity=0.4, model=MODELS["gardner"], initial_head=lambda z: -z)
    with pytest.raises(ValueError, match="element_size"):
        solve_richards(problem, 0.0, 1.0, [1.0])
    with pytest.raises(ValueError, match="time_step"):
        solve_richards(problem, 0.1, -1.0, [1.0])
    with pytest.raises(ValueError, match="output_times"):
        solve_richards(problem, 0.1, 1.0, [2.0, 1.0])


# --------------------------------------------------------------------------
# Manufactured solution
# --------------------------------------------------------------------------
LENGTH = 1.0  # m
DECAY_TIME = 0.5  # s
END_TIME = 0.25  # s
POROSITY = 0.4
# diffusivity k_sat / (n dSr/dhead) ~ 1-3 m^2/s: the column relaxes on ~0.3 s
MMS_MODELS = {
    "gardner": Gardner(s_res=0.23, s_sat=1.0, g_a=1.0, k_sat=1.0),
    "van_genuchten": VanGenuchten(s_res=0.1, s_sat=1.0, g_a=1.0, g_n=2.0, k_sat=1.0),
}


def exact_head(z, time):
    return -1.0 - 0.5 * np.cos(np.pi * z / LENGTH) * np.exp(-time / DECAY_TIME)


def manufactured_problem(model):
    """Column with Dirichlet heads from the exact solution and the matching source (m^3/m^3/s)."""
    wavenumber = np.pi / LENGTH

    def source(z, time):
        decay = 0.5 * np.exp(-time / DECAY_TIME)
        head = exact_head(z, time)
        head_rate = decay * np.cos(wavenumber * z) / DECAY_TIME
        gradient = decay * wavenumber * np.sin(wavenumber * z)
        curvature = decay * wavenumber**2 * np.cos(wavenumber * z)
        increment = 1e-6  # m; central difference for dK/dhead, truncation ~1e-12 relative
        conductivity_slope = (model.conductivity(head + increment) - model.conductivity(head - increment)) / (
            2.0 * increment
        )
        divergence = conductivity_slope * gradient * (gradient + 1.0) + model.conductivity(head) * curvature
        return POROSITY * model.saturation_slope(head) * head_rate - divergence

    problem = ColumnProblem(
        height=LENGTH,
        porosity=POROSITY,
        model=model,
        initial_head=lambda z: exact_head(z, 0.0),
        bottom=("head", lambda time: exact_head(0.0, time)),
        top=("head", lambda time: exact_head(LENGTH, time)),
    )
    return problem, source


def l2_error(solution, time_index, time):
    """sqrt(int (head_h - head_exact)^2 dz) (m^1.5) with a 6th-order quadrature."""
    basis = Basis(MeshLine(solution.z), ElementLineP1(), intorder=6)
    squared = Functional(lambda w: (w["head"] - exact_head(w.x[0], time)) ** 2)
    return math.sqrt(asm(squared, basis, head=basis.interpolate(solution.heads[time_index])))


def observed_orders(errors):
    errors = np.asarray(errors)
    return np.log2(errors[:-1] / errors[1:])


@pytest.mark.parametrize("name", sorted(MMS_MODELS))
def test_manufactured_space_order(name):
    problem, source = manufactured_problem(MMS_MODELS[name])
    errors = []
    for level in range(4):
        element_size = LENGTH / (8 * 2**level)
        time_step = END_TIME / (4 * 4**level)  # dt ~ dz^2: both error terms O(dz^2)
        solution = solve_richards(problem, element_size, time_step, [END_TIME], source=source)
        errors.append(l2_error(solution, -1, END_TIME))
    orders = observed_orders(errors)
    print(f"\n{name}: space L2 errors {np.array(errors)} orders {orders}")
    assert np.all(orders >= 1.8), orders


@pytest.mark.parametrize("name", sorted(MMS_MODELS))
def test_manufactured_time_order(name):
    problem, source = manufactured_problem(MMS_MODELS[name])
    errors = []
    for level in range(4):
        time_step = END_TIME / (4 * 2**level)
        solution = solve_richards(problem, LENGTH / 256, time_step, [END_TIME], source=source)
        errors.append(l2_error(solution, -1, END_TIME))
    orders = observed_orders(errors)
    print(f"\n{name}: time L2 errors {np.array(errors)} orders {orders}")
    assert np.all(orders >= 0.9), orders


def test_consistent_mass_matrix_converges_too():
    problem, source = manufactured_problem(MMS_MODELS["gardner"])
    errors = []
    for level in range(3):
        element_size = LENGTH / (8 * 2**level)
        time_step = END_TIME / (4 * 4**level)
        solution = solve_richards(problem, element_size, time_step, [END_TIME], source=source, lumped=False)
        errors.append(l2_error(solution, -1, END_TIME))
    orders = observed_orders(errors)
    assert np.all(orders >= 1.8), orders


# --------------------------------------------------------------------------
# Steady Gardner infiltration (closed form)
# --------------------------------------------------------------------------
def steady_gardner_head(model, inflow, z):
    """Steady head (m) for downward inflow (m/s) over a water table at z = 0:
    K (d head/dz + 1) = inflow gives K(z) = inflow + (k_sat - inflow) exp(-g_a z)."""
    conductivity = inflow + (model.k_sat - inflow) * np.exp(-model.g_a * z)
    return np.log(conductivity / model.k_sat) / model.g_a


def test_steady_gardner_infiltration():
    model = MODELS["gardner"]
    inflow = 0.1 / DAY
    problem = ColumnProblem(
        height=3.0,
        porosity=0.4,
        model=model,
        initial_head=lambda z: -z,
        bottom=("head", 0.0),
        top=("flux", inflow),
        fluid_bulk_modulus=2e9,
    )
    # geometric steps from 1e-3 day to 40 days (Picard needs small first steps into dry soil)
    output_times = np.geomspace(1e-3 * DAY, 40.0 * DAY, 40)
    errors = []
    for element_size in (0.1, 0.05):
        solution = solve_richards(problem, element_size, 40.0 * DAY, output_times, max_picard=100)
        errors.append(np.max(np.abs(solution.heads[-1] - steady_gardner_head(model, inflow, solution.z))))
        assert solution.bottom_inflow[-1] == pytest.approx(-inflow, rel=1e-8)
        assert solution.top_inflow[-1] == pytest.approx(inflow, rel=1e-12)
    assert math.log2(errors[0] / errors[1]) >= 1.8, errors


# --------------------------------------------------------------------------
# Sec. 4.3 infiltration column: mass balance
# --------------------------------------------------------------------------
def infiltration_problem():
    """Paper Sec. 4.3: 3 m Gardner column, water table at the base, 0.1 m/day on top."""
    return ColumnProblem(
        height=3.0,
        porosity=0.4,
        model=MODELS["gardner"],
        initial_head=lambda z: -z,
        bottom=("head", 0.0),
        top=("flux", 0.1 / DAY),
        fluid_bulk_modulus=2e9,
    )


def test_infiltration_mass_balance():
    problem = infiltration_problem()
    solution = solve_richards(problem, 0.02, 1e-3 * DAY, [0.0, 0.25 * DAY, 0.5 * DAY])
    assert solution.step_times.size == 500
    assert np.max(solution.mass_balance) < 1e-6
    assert np.max(solution.cumulative_mass_balance) < 1e-6
    # independent check of the bookkeeping: stored change = integrated net boundary inflow
    net_inflow = np.sum((solution.top_inflow + solution.bottom_inflow) * np.diff(np.r_[0.0, solution.step_times]))
    stored_change = solution.stored_water[-1] - solution.stored_water[0]
    assert stored_change == pytest.approx(net_inflow, rel=1e-9)
    assert solution.top_inflow == pytest.approx(0.1 / DAY, rel=1e-12)
    # hydrostatic start: no flow through the base in the first step
    assert abs(solution.bottom_inflow[0]) < 1e-9 * (0.1 / DAY)
    # wetting from the top
    assert solution.head_at(3.0, 2) > solution.head_at(3.0, 0) + 1.0

    heights = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 2.8, 3.0]
    print("\nSec. 4.3 infiltration, head (m):")
    print("  z (m)   t = 0    0.25 day  0.5 day")
    for z in heights:
        print(f"  {z:4.2f}  " + "  ".join(f"{solution.head_at(z, index):8.4f}" for index in range(3)))
    print(
        f"  stored change {stored_change:.6e} m, top inflow {0.05:.6e} m, "
        f"base outflow {-np.sum(solution.bottom_inflow) * 1e-3 * DAY:.6e} m; "
        f"max step mass error {np.max(solution.mass_balance):.2e}, "
        f"Picard iterations {solution.iterations.min()}-{solution.iterations.max()}"
    )


def test_infiltration_consistent_mass_balance():
    solution = solve_richards(infiltration_problem(), 0.05, 1e-3 * DAY, [0.05 * DAY], lumped=False)
    assert np.max(solution.mass_balance) < 1e-6
    assert np.max(solution.cumulative_mass_balance) < 1e-6

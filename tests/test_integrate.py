"""Leap-frog order in time, CFL bounds, and the advection loop's inflow condition and failure report."""

import numpy as np
import pytest

from sph.core.integrate import advection_time_step, combined_time_step, fluid_time_step, solid_time_step
from sph.core.particles import lattice
from sph.solvers.transport import NonFiniteError, advect, inflow_particles


def test_leap_frog_is_second_order_in_time():
    """Advect a Gaussian on a fixed fine lattice with shrinking dt; the time error falls as dt^2.

    The reference is the same spatial scheme at a 16 times smaller step, so
    only the temporal error is measured. Theory 2; margin 0.2.
    """
    positions, volumes = lattice([0.0], [1.0], 0.01)
    initial = np.exp(-0.5 * ((positions[:, 0] - 0.3) / 0.05) ** 2)
    smoothing_length, speed, duration = 0.013, 0.5, 0.4

    def final(step):
        count = int(round(duration / step))
        return advect(positions, volumes, smoothing_length, [speed], initial, step, [count])[-1]

    steps = np.array([0.008, 0.004, 0.002])
    fine = final(steps[-1] / 16)
    errors = [np.sqrt(np.mean((final(s) - fine) ** 2)) for s in steps]
    order = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert order == pytest.approx(2.0, abs=0.2)


def test_inflow_condition_keeps_the_top_hat_bounded():
    positions, volumes = lattice([0.0], [1.5], 0.01)
    top_hat = np.where(np.abs(positions[:, 0] - 0.3) <= 0.1, 1.0, 0.0)
    fixed = inflow_particles(positions, [0.0085], [0.0], [1.5], 0.026)
    final = advect(positions, volumes, 0.013, [0.0085], top_hat, 0.0005, [100000], fixed=fixed)[-1]
    assert np.abs(final).max() < 1.5


def test_non_finite_solution_is_reported():
    positions, volumes = lattice([0.0], [1.0], 0.01)
    initial = np.zeros(len(positions))
    initial[50] = np.nan
    with pytest.raises(NonFiniteError, match="not finite at step"):
        advect(positions, volumes, 0.013, [0.1], initial, 0.001, [10])


def test_time_step_bounds():
    assert solid_time_step(0.013, 2e7, 2000.0) == pytest.approx(0.2 * 0.013 / 100.0)
    saturated = fluid_time_step(0.026, 0.4, 1e-5, 0.0, 2e9)
    assert saturated == pytest.approx(0.1 * 0.4 * 9810 * 0.026**2 / (2e9 * 1e-5))
    unsaturated = fluid_time_step(0.026, 0.4, 1e-5, 0.5, 2e9)
    assert unsaturated == pytest.approx(0.1 * 0.4 * 0.5 * 0.026**2 / 1e-5)
    assert advection_time_step(0.01, [[0.0085]]) == pytest.approx(0.5 * 0.01 / 0.0085)
    assert combined_time_step(1.0, 0.5, 2.0) == 0.5
    with pytest.raises(ValueError, match="youngs_modulus = -1"):
        solid_time_step(0.01, -1, 2000)


def test_leap_frog_with_positions_is_second_order_for_an_oscillator():
    """Kick with Eq. 81 and drift with Eq. 82 on x'' = -x: the staggered scheme is second order."""
    from sph.core.integrate import advance_half_step, drift_positions

    def final_error(step):
        position = np.array([[1.0]])
        velocity = np.array([0.5 * step * -1.0])  # v_{1/2} = v_0 + dt/2 a_0, v_0 = 0
        for _ in range(int(round(2.0 / step))):
            drift_positions(position, velocity.reshape(1, 1), step)
            advance_half_step(velocity, -position[:, 0].copy(), step)
        return abs(position[0, 0] - np.cos(2.0))

    steps = np.array([0.02, 0.01, 0.005])
    errors = [final_error(s) for s in steps]
    assert np.polyfit(np.log(steps), np.log(errors), 1)[0] == pytest.approx(2.0, abs=0.1)


@pytest.mark.parametrize("scheme", ["upwind", "limited"])
def test_wiggle_free_schemes_make_no_large_new_extrema(scheme):
    """Without regularisation the top hat stays in [0, 1] up to 3 %: measured overshoot 0 (upwind) and
    2.3 % (limited: minmod on pair states is not strictly TVD on a 2.6 dx stencil); central overshoots by 28 %."""
    positions, volumes = lattice([0.0], [1.5], 0.01)
    top_hat = np.where(np.abs(positions[:, 0] - 0.3) <= 0.1, 1.0, 0.0)
    fixed = inflow_particles(positions, [0.0085], [0.0], [1.5], 0.026)
    final = advect(positions, volumes, 0.013, [0.0085], top_hat, 0.0005, [60000], fixed=fixed, scheme=scheme)[-1]
    assert final.max() < 1.03 and final.min() > -0.03
    with pytest.raises(ValueError, match="scheme = 'quick'"):
        advect(positions, volumes, 0.013, [0.0085], top_hat, 0.0005, [10], scheme="quick")

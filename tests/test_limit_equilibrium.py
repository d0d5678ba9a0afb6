"""The limit-equilibrium reference (reference.limit_equilibrium) against exact sums and published solutions.

- The slice sums converge at second order (the midpoint rule) to the integrals they approximate.
- For phi = 0, Bishop's factor is the exact moment balance of a rigid circular block, c R^2 theta / M.
- Taylor's (1937) stability numbers for phi = 0 and toe circles, c / (gamma H F) = 0.261 (vertical cut, the
  critical height 3.83 c / gamma), 0.219 (75 deg) and 0.191 (60 deg): F = 1 within 1 %. Taylor gives them to
  three digits (0.3 % at 0.191); the rest is the search's own tolerance.
- Griffiths and Lane (1999, Geotechnique 49, 387-403), Example 1: H = 10 m, 2:1, gamma = 20 kN/m^3,
  phi' = 20 deg, c' = 10 kPa, no foundation layer; F = 1.4 from Bishop and Morgenstern's charts (read to two
  digits, hence 0.05).
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from reference.limit_equilibrium import Slope, bishop_factor, critical_circle, slices, slip_interval

UNIT_WEIGHT = 20e3  # N/m^3
HEIGHT = 10.0  # m
TAYLOR = {90: 0.261, 75: 0.219, 60: 0.191}
TAYLOR_TOLERANCE = 0.01
GRIFFITHS_LANE = 1.4
CHART_TOLERANCE = 0.05


def _taylor_slope(angle_degrees, cohesion_factor=1.0):
    cohesion = cohesion_factor * TAYLOR[angle_degrees] * UNIT_WEIGHT * HEIGHT
    return Slope.simple(HEIGHT, math.radians(angle_degrees), UNIT_WEIGHT, cohesion, 0.0)


def test_slice_sums_converge_at_second_order_to_the_driving_moment():
    slope = Slope.simple(HEIGHT, math.atan(0.5), UNIT_WEIGHT, 10e3, math.radians(20), depth_factor=2.0)
    xc, yc, radius = 8.0, 22.0, 24.0
    entry, exit_ = slip_interval(slope, xc, yc, radius)

    def moment_density(x):
        height = slope.surface(x) - (yc - math.sqrt(radius**2 - (x - xc) ** 2))
        return UNIT_WEIGHT * height * (x - xc) / radius

    exact = quad(moment_density, entry, exit_, points=[0.0, 20.0], epsabs=0, epsrel=1e-13, limit=200)[0]
    errors = []
    for count in (50, 100, 200, 400):
        x, width, height, sine = slices(slope, xc, yc, radius, count)
        errors.append(abs(float(np.sum(UNIT_WEIGHT * width * height * sine)) - exact) / abs(exact))
    # the kinks of the surface fall at different places within their slices, so the error per halving
    # scatters (measured 2.8, 1.5, 2.2): the order is fitted over the ladder
    order = np.polyfit(np.log([50, 100, 200, 400]), np.log(errors), 1)[0]
    assert -order > 1.8, (errors, order)


def test_without_friction_bishop_is_the_rigid_block_moment_balance():
    slope = _taylor_slope(60)
    circle = critical_circle(slope)
    xc, yc, radius = circle.centre_x, circle.centre_y, circle.radius
    entry, exit_ = slip_interval(slope, xc, yc, radius)
    angle = math.asin((exit_ - xc) / radius) - math.asin((entry - xc) / radius)
    x, width, height, sine = slices(slope, xc, yc, radius, 4000)
    moment = float(np.sum(UNIT_WEIGHT * width * height * sine))
    exact = slope.cohesion * radius * angle / moment
    assert bishop_factor(slope, xc, yc, radius, 4000) == pytest.approx(exact, rel=1e-6)


@pytest.mark.parametrize("angle", sorted(TAYLOR))
def test_taylor_stability_numbers(angle):
    assert critical_circle(_taylor_slope(angle)).factor == pytest.approx(1.0, abs=TAYLOR_TOLERANCE)


def test_vertical_cut_critical_height():
    cohesion = 20e3
    slope = Slope.simple(3.83 * cohesion / UNIT_WEIGHT, math.pi / 2, UNIT_WEIGHT, cohesion, 0.0)
    assert critical_circle(slope).factor == pytest.approx(1.0, abs=TAYLOR_TOLERANCE)


def test_a_cohesion_five_percent_high_misses_taylor():
    assert critical_circle(_taylor_slope(90, 1.05)).factor - 1.0 > TAYLOR_TOLERANCE


def test_griffiths_and_lane_example_one():
    slope = Slope.simple(HEIGHT, math.atan(0.5), UNIT_WEIGHT, 10e3, math.radians(20))
    assert critical_circle(slope).factor == pytest.approx(GRIFFITHS_LANE, abs=CHART_TOLERANCE)


def test_a_circle_that_misses_the_ground_has_no_factor():
    slope = _taylor_slope(60)
    assert bishop_factor(slope, 0.0, 100.0, 10.0) == math.inf


def test_bad_geometry_is_refused():
    with pytest.raises(ValueError, match="height"):
        Slope.simple(-1.0, 0.5, UNIT_WEIGHT, 1e4, 0.3)

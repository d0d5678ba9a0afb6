"""The growth of waves under the solid-acceleration terms of Eqs. 79-80 (sph.solvers.inertial_seepage).

Checked: the dispersion relation's roots against the eigenvalues of the linear first-order system they come
from (a second route to the same numbers); its short-wave limit against the closed form gamma_inf; that
some wave grows exactly when gamma_inf > 0 (sampled over five decades of every parameter); that a coupled
SPH column on the unstable side is warned about and grows while one on the stable side decays; that no shipped
case lies on the unstable side.
"""

import warnings

import numpy as np
import pytest

import sph
from sph.solvers.coupled_step import P_INERTIAL
from sph.solvers.inertial_seepage import (InertialSeepageWarning, resolved_growth_rate, short_wave_growth_rate,
                                          wave_growth_rates)
from verification.cases.coupled_erosion import _column, parameters

WATER, GRAVITY = 1000.0, 9.81


def _system_growth(kappa, modulus, porosity, solid_density, bulk_modulus, conductivity):
    """Largest Re of the eigenvalues of d/dt (v, sigma', h) = A (v, sigma', h) for one plane wave."""
    total = (1.0 - porosity) * solid_density + porosity * WATER
    storage = porosity * WATER * GRAVITY / bulk_modulus
    # v' = (i kappa sigma' - i kappa rho_w g h) / rho_t; sigma' ' = M i kappa v;
    # C_r h' = -k kappa^2 h + (k / g) i kappa v' - i kappa v, with v' substituted
    matrix = np.array([
        [0.0, 1j * kappa / total, -1j * kappa * WATER * GRAVITY / total],
        [1j * modulus * kappa, 0.0, 0.0],
        [-1j * kappa / storage, -conductivity * kappa**2 / (GRAVITY * total) / storage,
         -conductivity * kappa**2 * (1.0 - WATER / total) / storage],
    ])
    return np.linalg.eigvals(matrix).real.max()


@pytest.mark.parametrize("modulus, bulk_modulus, conductivity", [(1.35e8, 2e7, 1e-2), (1.35e8, 2e7, 1e-4),
                                                                 (4.0e7, 2e7, 1e-2), (1.35e8, 2e9, 1e-3)])
def test_roots_are_the_eigenvalues_of_the_linear_system(modulus, bulk_modulus, conductivity):
    kappa = np.geomspace(1.0, 1.0e4, 9)
    rates = wave_growth_rates(kappa, modulus, 0.34, 2650.0, WATER, bulk_modulus, conductivity)
    direct = [_system_growth(value, modulus, 0.34, 2650.0, bulk_modulus, conductivity) for value in kappa]
    assert np.allclose(rates, direct, rtol=1e-8, atol=1e-8 * np.abs(direct).max())


@pytest.mark.parametrize("modulus, bulk_modulus", [(1.35e8, 2e7), (4.0e7, 2e7), (1.35e8, 2e8)])
def test_short_waves_grow_at_the_closed_form_rate(modulus, bulk_modulus):
    limit = short_wave_growth_rate(modulus, 0.34, 2650.0, WATER, bulk_modulus, 1e-2)
    rate = wave_growth_rates([1.0e7], modulus, 0.34, 2650.0, WATER, bulk_modulus, 1e-2)[0]
    assert rate == pytest.approx(limit, rel=1e-6)


def test_some_wave_grows_exactly_when_the_short_wave_rate_is_positive():
    rng = np.random.default_rng(3)
    kappa = np.geomspace(1e-3, 1e7, 300)
    for _ in range(200):
        modulus, bulk_modulus = 10 ** rng.uniform(5, 10), 10 ** rng.uniform(4, 10)
        conductivity, porosity, solid_density = 10 ** rng.uniform(-7, -1), rng.uniform(0.1, 0.6), rng.uniform(1500, 3000)
        limit = short_wave_growth_rate(modulus, porosity, solid_density, WATER, bulk_modulus, conductivity)
        fastest = wave_growth_rates(kappa, modulus, porosity, solid_density, WATER, bulk_modulus, conductivity).max()
        assert (fastest > 1e-9 * abs(limit)) == (limit > 0.0)


def _inertial_column(young_modulus):
    """The steady-seepage column of docs/findings.md F5 (k = 1e-2 m/s, K_f = 2e7 Pa, dx = 5 mm) with the
    terms on, and the InertialSeepageWarnings its construction gave."""
    data = dict(parameters("ci"), saturated_conductivity=1.0e-2, fluid_bulk_modulus=2.0e7, erosion_coefficient=0.0,
                young_modulus=young_modulus)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        column = _column(data, 0.005, {}, inertial_seepage=True)
    return column, [w for w in caught if issubclass(w.category, InertialSeepageWarning)]


def _largest_speed_after(column, duration):
    step = 0.3 * column.stable_time_step(implicit_head=True)
    for _ in column.iterate(step, [int(duration / step)], implicit_head=True):
        pass
    return np.abs(column.velocity[column.interior]).max()


def test_column_on_the_unstable_side_is_warned_about_and_grows():
    """E = 1e8 Pa: M phi rho_w = 4.6e10 > K_f (rho_t - rho_w) = 2.2e10. Measured: 4e-4 m/s after 0.012 s, from
    the 1e-17 m/s of the same column without the terms (test_coupled_erosion); the bound is a hundredth."""
    column, caught = _inertial_column(1.0e8)
    assert len(caught) == 1 and "M phi rho_w" in str(caught[0].message)
    assert column.parameters[P_INERTIAL] == 1.0
    assert _largest_speed_after(column, 0.012) > 4e-6


def test_column_on_the_stable_side_is_not_warned_about_and_settles():
    """E = 3e7 Pa: M phi rho_w = 1.4e10 < 2.2e10. Measured: 2e-10 m/s after 0.05 s and falling (2.5e-5 m/s
    at 5 ms, the start-up). The bounded column's drained faces add a growth of their own (16 1/s in a
    finite-difference solution of the linear equations, docs/findings.md F5), which the damping of 330
    1/s exceeds."""
    column, caught = _inertial_column(3.0e7)
    assert caught == []
    assert _largest_speed_after(column, 0.03) < 1e-6


@pytest.mark.parametrize("name", [name for name in sph.available_cases() if name.startswith(("consolidation",
                                                                                              "coupled"))])
def test_no_shipped_case_is_on_the_unstable_side(name):
    """Measured gamma_inf: -7.6e4 and -7.6e6 1/s (consolidation), -3.6e4 (coupled_erosion_column_1d, which has
    the terms off anyway), -13 1/s (coupled_infiltration_1d, saturated state: its E = 2e9 Pa is the stiffest)."""
    case = sph.load_case(sph.case_path(name))
    skeleton = case.consolidation
    modulus = skeleton.young_modulus * (1 - skeleton.poisson_ratio) / ((1 + skeleton.poisson_ratio)
                                                                        * (1 - 2 * skeleton.poisson_ratio))
    rate = short_wave_growth_rate(modulus, case.seepage.porosity, skeleton.solid_density, case.seepage.fluid_density,
                                  case.seepage.fluid_bulk_modulus, case.seepage.saturated_conductivity,
                                  case.seepage.gravity)
    assert rate < 0.0


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="conductivity"):
        wave_growth_rates([1.0], 1e8, 0.3, 2650.0, WATER, 2e7, 0.0)
    with pytest.raises(ValueError, match="porosity"):
        short_wave_growth_rate(1e8, 1.2, 2650.0, WATER, 2e7, 1e-3)
    with pytest.raises(ValueError, match="spacing"):
        resolved_growth_rate(-1.0, 1.0, 1e8, 0.3, 2650.0, WATER, 2e7, 1e-3)

"""The plane-strain elastic reference (reference.elastic_fem) verifies itself.

Exact solution: a flat layer, sigma_zz = -gamma (H - z) and sigma_xx = nu/(1 - nu) sigma_zz, linear, which
quadratic triangles reproduce to round-off. Discrete equilibrium: the base's reactions carry the whole weight
gamma A. Convergence on a slope (the body of the verification case ``geostatic_slope``): the stress at four
points moves by less at each halving of the mesh, and by less than 1e-3 of gamma H between the two finest.
"""

import numpy as np
import pytest

from reference.elastic_fem import SoilBody, solve_at_rest

GAMMA = 12556.8  # (1 - 0.36) 2000 kg/m^3 x 9.81 m/s^2
SLOPE = ((0.0, 1.2), (0.8, 1.2), (2.0, 0.6), (2.8, 0.6))


def test_flat_layer_is_exact():
    solution = solve_at_rest(SoilBody(2.0, ((0.0, 1.2), (2.0, 1.2)), 2.0e7, 0.33, GAMMA), 20, 10)
    points = np.array([[0.3, 0.1], [1.0, 0.6], [1.7, 1.1]])
    stress = solution.stress_at(points)
    vertical = -GAMMA * (1.2 - points[:, 1])
    assert np.abs(stress["zz"] - vertical).max() < 1e-9 * GAMMA
    assert np.abs(stress["xx"] - 0.33 / 0.67 * vertical).max() < 1e-9 * GAMMA
    assert np.abs(stress["xz"]).max() < 1e-9 * GAMMA


def test_the_base_carries_the_weight():
    body = SoilBody(2.8, SLOPE, 2.0e7, 0.33, GAMMA)
    solution = solve_at_rest(body, 28, 12)
    basis = solution.basis
    from skfem import LinearForm, asm
    from skfem.models.elasticity import linear_elasticity

    nu = body.poisson_ratio
    lame = body.young_modulus * nu / ((1 + nu) * (1 - 2 * nu))
    shear = body.young_modulus / (2 * (1 + nu))

    @LinearForm
    def weight(v, w):
        return -GAMMA * v[1]

    residual = asm(linear_elasticity(lame, shear), basis) @ solution.displacement - asm(weight, basis)
    base = basis.get_dofs(lambda x: np.isclose(x[1], 0.0)).all("u^2")
    area = np.trapezoid(body.height(np.linspace(0, 2.8, 2801)), np.linspace(0, 2.8, 2801))
    assert residual[base].sum() == pytest.approx(GAMMA * area, rel=1e-9)


def test_slope_converges_with_the_mesh():
    body = SoilBody(2.8, SLOPE, 2.0e7, 0.33, GAMMA)
    points = np.array([[0.4, 0.3], [1.4, 0.3], [2.4, 0.3], [1.4, 0.85]])
    values = []
    for columns in (35, 70, 140):
        stress = solve_at_rest(body, columns, columns // 2).stress_at(points)
        values.append(np.concatenate([stress["xx"], stress["zz"], stress["xz"]]))
    coarse, fine = np.abs(values[1] - values[0]).max(), np.abs(values[2] - values[1]).max()
    assert fine < coarse
    assert fine < 1e-3 * GAMMA * 1.2


def test_a_surface_outside_the_body_is_refused():
    with pytest.raises(ValueError, match="surface: must run from x = 0"):
        SoilBody(2.0, ((0.0, 1.0), (1.5, 1.0)), 2.0e7, 0.3, GAMMA)
    with pytest.raises(ValueError, match="poisson_ratio"):
        SoilBody(2.0, ((0.0, 1.0), (2.0, 1.0)), 2.0e7, 0.5, GAMMA)

"""The implicit head of the coupled solver (sph.solvers.coupled_implicit).

Exact statements checked: the assembled velocity divergence D equals the compiled one of the explicit
step to round-off (ghost parities folded), and so does the divergence with the kernel gradients computed
again (the compiled one reuses the predictor's pair factors); the assembled G is the exact head derivative of the momentum
equation (the predictor's velocities for two heads differ by -dt G delta, Eq. 34 and Eq. 77, 1D and 2D);
the dense (compiled) and sparse (SuperLU) paths give the same run. Against Terzaghi's series: the
implicit column's pore-pressure error is within 25 % of the explicit column's, with fewer steps by the
ratio of the undrained to the drained wave speed (the full comparison at the paper's K_f is the
verification case ``consolidation``).
"""

import copy

import numpy as np
import pytest

import sph.solvers.coupled_implicit as coupled_implicit
from reference.biot_fem import ConsolidationProblem, terzaghi_pressure
from sph.core.boundaries import FaceCondition
from sph.core.integrate import StabilityError
from sph.core.kernels import normalisation
from sph.models.hydraulics import HydraulicModel
from sph.models.mechanics import velocity_gradient_at
from sph.solvers.coupled import CoupledColumn, Skeleton
from sph.solvers.coupled_implicit import CoupledImplicitHead
from sph.solvers.coupled_step import P_IMPLICIT_HEAD

E, NU, RHO_S, PHI, LOAD, K_F, K = 2.0e7, 0.33, 2000.0, 0.36, 1.0e4, 2.5e8, 1.0e-4


def _column(momentum="mixture", dimension=1, spacing=0.04, stage_time=0.05):
    skeleton = Skeleton(E, NU, RHO_S, momentum=momentum, load=LOAD, ramp_duration=0.01, damping=0.02,
                        viscosity_alpha=0.1, self_weight=False)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, K)
    if dimension == 1:
        lower, upper, mechanical = [0.0], [1.0], {"bottom": "fixed", "top": "traction"}
    else:
        lower, upper = [0.0, 0.0], [0.2, 0.6]
        mechanical = {"left": "slip", "right": "fixed", "bottom": "fixed", "top": "traction"}
    return CoupledColumn(lower, upper, spacing, 1.3 * spacing, skeleton, model, PHI, K_F, mechanical, {},
                         {"top": FaceCondition("head", 0.0)}, stage_time, skin=0.13 * spacing)


def _loaded(momentum, dimension):
    """A column 4 ms into its undrained loading: nonzero velocities, a varying head, S_r = 1 everywhere.

    (Across a drained face the ghosts' heads are negative and their S_r(h) below 1, which G takes as
    fixed: there it is the derivative only up to p dS_r/dh of those ghosts.)
    """
    column = _column(momentum, dimension, stage_time=10.0)
    step = 0.5 * column.stable_time_step()
    for _ in column.iterate(step, [int(0.004 / step)]):
        pass
    return column, step


def _predict(column, step):
    """Run the predictor of the next step on ``column``; return the stage's conditions."""
    codes, values, signs = column._stage(column.step, step)
    column.parameters[P_IMPLICIT_HEAD] = 1.0
    column._advance(column.step, 1, step, codes, values, signs)
    return codes, values, signs


@pytest.mark.parametrize("dimension", [1, 2])
def test_assembled_divergence_equals_the_compiled_one(dimension):
    column, step = _loaded("mixture", dimension)
    codes, values, signs = _predict(column, step)
    _, divergence, _ = CoupledImplicitHead(column).operators(codes)
    compiled = column.velocity_divergence(codes, values, signs, LOAD)
    assembled = divergence @ column.velocity[column.interior].ravel()
    assert np.max(np.abs(compiled)) > 0.0
    assert np.max(np.abs(assembled - compiled)) <= 1e-12 * np.max(np.abs(compiled))


@pytest.mark.parametrize("dimension", [1, 2])
def test_divergence_from_the_pair_factors_equals_the_one_from_new_kernel_gradients(dimension):
    """The compiled divergence reuses the predictor's pair factors F_ij and M_k^-1 (the predictor does not
    drift); computed again from the positions (sph.models.mechanics.velocity_gradient_at) it is the same."""
    column, step = _loaded("mixture", dimension)
    codes, values, signs = _predict(column, step)
    compiled = column.velocity_divergence(codes, values, signs, LOAD)
    h = column.smoothing_length
    scale = normalisation(h, dimension) / h**2
    gradient = np.empty((3, 3))
    again = np.empty(column.interior.size)
    for slot, i in enumerate(column.interior):
        velocity_gradient_at(i, column.velocity, column.positions, column.kinematic_volumes,
                             column.neighbours.indices, column.neighbours.counts, h, scale,
                             column.kinematic_renormalisation, gradient)
        again[slot] = np.trace(gradient)
    assert np.max(np.abs(compiled)) > 0.0
    assert np.max(np.abs(compiled - again)) <= 1e-12 * np.max(np.abs(compiled))


@pytest.mark.parametrize("momentum", ["mixture", "solid"])
@pytest.mark.parametrize("dimension", [1, 2])
def test_assembled_coupling_is_the_head_derivative_of_the_momentum(momentum, dimension):
    column, step = _loaded(momentum, dimension)
    twin = copy.deepcopy(column)
    codes, _, _ = _predict(column, step)
    _, _, coupling = CoupledImplicitHead(column).operators(codes)
    change = 1e-3 * np.cos(3.0 * column.positions[column.interior, -1])  # m of head
    twin.head[twin.interior] += change
    twin._hydraulic_state()
    twin.total_head[twin.interior] = twin.head[twin.interior] + twin.elevation[twin.interior]
    _predict(twin, step)
    difference = (twin.velocity[twin.interior] - column.velocity[column.interior]).ravel()
    expected = -step * (coupling @ change)
    assert np.max(np.abs(expected)) > 0.0
    assert np.max(np.abs(difference - expected)) <= 1e-9 * np.max(np.abs(expected))


def _run(implicit, momentum="mixture", time_factor=0.2):
    column = _column(momentum, stage_time=0.05)
    step = 0.9 * column.stable_time_step(implicit_head=implicit)
    problem = ConsolidationProblem(1.0, E, NU, PHI, K_F, K, LOAD, 9810.0)
    end = 0.05 + problem.time_of(np.array([time_factor]))[0]
    snapshots = list(column.iterate(step, [int(round(end / step))], implicit_head=implicit))
    step_count, fields = snapshots[-1]
    actual = (step_count * step - 0.05) * problem.consolidation_coefficient
    depth = 1.0 - column.initial_positions[:, 0]
    series = terzaghi_pressure(depth, actual, problem.undrained_pressure, terms=400)
    return np.max(np.abs(fields["pore_pressure"] - series)) / LOAD, step_count


@pytest.mark.parametrize("momentum", ["mixture", "solid"])
def test_implicit_column_is_as_accurate_as_the_explicit_one_in_fewer_steps(momentum):
    explicit_error, explicit_steps = _run(False, momentum)
    implicit_error, implicit_steps = _run(True, momentum)
    # measured (dx = 0.04 m, K_f = 2.5e8 Pa, T_v = 0.2): Eq. 34 8.9e-4 / 9.1e-4 of the load in 52,557 / 10,632
    # steps; Eq. 77 4.1e-3 / 4.2e-3 in 59,491 / 12,035. The margin 1.25 is the one the verification case uses

    assert implicit_error <= 1.25 * explicit_error
    # the steps shrink by the ratio of the undrained to the drained wave speed (both bounds are Eq. 83 here)
    modulus = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU))
    assert implicit_steps * np.sqrt(1.0 + K_F / PHI / modulus) <= 1.02 * explicit_steps


def test_wrong_coupling_is_caught():
    """A 5 % error in G breaks the exact derivative test: the test above can fail."""
    column, step = _loaded("mixture", 1)
    twin = copy.deepcopy(column)
    codes, _, _ = _predict(column, step)
    _, _, coupling = CoupledImplicitHead(column).operators(codes)
    change = np.full(column.interior.size, 1e-3)
    twin.head[twin.interior] += change
    twin._hydraulic_state()
    twin.total_head[twin.interior] = twin.head[twin.interior] + twin.elevation[twin.interior]
    _predict(twin, step)
    difference = (twin.velocity[twin.interior] - column.velocity[column.interior]).ravel()
    expected = -step * (1.05 * coupling @ change)
    assert np.max(np.abs(difference - expected)) > 1e-3 * np.max(np.abs(expected))


def test_dense_and_sparse_paths_agree(monkeypatch):
    dense = _column()
    step = 0.9 * dense.stable_time_step(implicit_head=True)
    outputs = [int(0.08 / step)]
    *_, (_, reference) = dense.iterate(step, outputs, implicit_head=True, refresh_interval=50)
    monkeypatch.setattr(coupled_implicit, "DENSE_LIMIT", 0)
    sparse = _column()
    *_, (_, result) = sparse.iterate(step, outputs, implicit_head=True, refresh_interval=50)
    assert sparse._implicit._inverse is None and dense._implicit._inverse is not None
    scale = np.max(np.abs(reference["pore_pressure"]))
    assert np.max(np.abs(result["pore_pressure"] - reference["pore_pressure"])) <= 1e-9 * scale


def test_step_bounds_of_both_modes():
    column = _column()
    drained = column.stable_time_step(implicit_head=True)
    assert drained > 4.5 * column.stable_time_step()  # K_f / phi = 23 E_oed: a ratio of sqrt(24)
    with pytest.raises(StabilityError):
        list(column.iterate(drained, [1]))
    with pytest.raises(StabilityError):
        list(column.iterate(1.01 * drained, [1], implicit_head=True))


def _unsaturated_column():
    """The column of the verification case ``coupled_infiltration`` at dx = 0.04 m: a wetting front in suction."""
    skeleton = Skeleton(2.0e9, NU, RHO_S, load=0.0, damping=0.02, viscosity_alpha=0.1, self_weight=True)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 0.1)
    return CoupledColumn([0.0], [1.0], 0.04, 1.3 * 0.04, skeleton, model, PHI, 2.0e9,
                         {"bottom": "fixed", "top": "traction"}, {}, {"top": FaceCondition("head", -0.05)}, 0.0,
                         initial_head=lambda x: np.full(x.shape[0], -1.0), skin=0.13 * 0.04)


def test_unsaturated_implicit_head_follows_the_explicit_one(monkeypatch):
    """Where C_r changes (here by up to 2.6 times as the front passes), the reused factorisation is rescaled to
    the current storage: the implicit head then differs from the explicit one by their time-discretisation
    error, in the dense (compiled) and the sparse (SuperLU) path alike."""
    step = 0.9 * _unsaturated_column().stable_time_step(implicit_head=True)
    outputs = [int(0.02 / step)]
    heads = {}
    for name, implicit, dense_limit in (("explicit", False, 400), ("dense", True, 400), ("sparse", True, 0)):
        monkeypatch.setattr(coupled_implicit, "DENSE_LIMIT", dense_limit)
        column = _unsaturated_column()
        *_, (_, fields) = column.iterate(step, outputs, implicit_head=implicit)
        heads[name] = fields["head"]
    assert np.max(np.abs(heads["sparse"] - heads["dense"])) <= 1e-9
    # measured 1.59e-4 m at 0.02 s (the explicit head's own error against the FEM at this spacing: 8.4e-3 m at
    # 0.05 s); with the storage of the factorisation instead (the code before 2026-12-18) 3.5e-2 m, in both paths
    assert np.max(np.abs(heads["dense"] - heads["explicit"])) <= 1.25 * 1.59e-4

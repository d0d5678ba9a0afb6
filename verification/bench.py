"""Benchmarks of the SPH kernels: figures printed, never asserted.

For 2D lattices jittered by +-20 % of dx (h = 1.3 dx, skin 0.1 h), sorted by
cell, it times a neighbour-list rebuild, a renormalisation-matrix pass, a
corrected-gradient pass and a Laplacian pass, on each thread count, and prints
the time per pass, the pair evaluations per second and the memory per
particle (positions, volumes, the renormalisation matrices, one field, its
gradient and the neighbour list). It also times the soil model's stress update
(Table 2 with the Jaumann rotation, every particle yielding under simple
shear) per particle per step, the coupled 2D step with and without its erosion fields
(run_coupled_benchmark) and its passes one by one (run_coupled_pass_benchmark), the implicit coupled step (run_coupled_implicit_benchmark), the rigid seepage loop
(run_seepage_benchmark) and one
linear solve of the implicit head by each of its solvers (run_implicit_solver_benchmark).
"""

import time

import numpy as np


def _best_time(function, repeats):
    function()  # warm-up (compilation is cached after the first run)
    best = np.inf
    for _ in range(repeats):
        started = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - started)
    return best


def run_benchmarks(sizes, threads, repeats=20):
    """Print the kernel timings for each particle count in ``sizes`` and thread count in ``threads``."""
    from sph.core.jit import set_threads
    from sph.core.neighbours import build_neighbour_list, cell_sort_order, rebuild_neighbour_list
    from sph.core.operators import corrected_gradient, laplacian, renormalisation_matrices
    from sph.core.particles import apply_order, lattice

    header = f"{'particles':>10} {'threads':>7} {'rebuild ms':>10} {'renorm ms':>10} {'gradient ms':>11} {'laplacian ms':>12} {'Mpairs/s grad':>13} {'B/particle':>10}"
    print(header)
    print("-" * len(header))
    previous = set_threads(None)
    try:
        for size in sizes:
            side = int(round(np.sqrt(size)))
            spacing = 1.0 / side
            positions, volumes = lattice([0.0, 0.0], [1.0, 1.0], spacing, jitter=0.2, seed=0)
            smoothing_length = 1.3 * spacing
            order = cell_sort_order(positions, 2.0 * smoothing_length)
            positions, volumes = apply_order(order, positions, volumes)
            field = np.sin(3.0 * positions[:, 0]) * np.cos(2.0 * positions[:, 1])
            neighbours = build_neighbour_list(positions, smoothing_length, 0.1 * smoothing_length)
            renormalisation = renormalisation_matrices(positions, volumes, neighbours, smoothing_length)
            gradient = corrected_gradient(field, positions, volumes, neighbours, smoothing_length, renormalisation)
            memory = (
                positions.nbytes + volumes.nbytes + renormalisation.nbytes + field.nbytes + gradient.nbytes
                + neighbours.nbytes
            ) / len(positions)
            for count in threads:
                set_threads(count)
                rebuild = _best_time(lambda: rebuild_neighbour_list(neighbours, positions, smoothing_length), repeats)
                renorm = _best_time(lambda: renormalisation_matrices(positions, volumes, neighbours, smoothing_length), repeats)
                grad = _best_time(
                    lambda: corrected_gradient(field, positions, volumes, neighbours, smoothing_length, renormalisation),
                    repeats,
                )
                lap = _best_time(
                    lambda: laplacian(field, positions, volumes, neighbours, smoothing_length, renormalisation), repeats
                )
                pairs = neighbours.pair_count
                print(
                    f"{len(positions):>10} {count:>7} {1e3 * rebuild:>10.2f} {1e3 * renorm:>10.2f} {1e3 * grad:>11.2f} "
                    f"{1e3 * lap:>12.2f} {pairs / grad / 1e6:>13.0f} {memory:>10.0f}"
                )
    finally:
        set_threads(previous)


def run_stress_benchmark(sizes, threads, repeats=20):
    """Print the cost of the Drucker-Prager stress update (sph.models.drucker_prager) per particle per step."""
    from sph.core.jit import set_threads
    from sph.models.drucker_prager import DruckerPrager, update_stresses

    model = DruckerPrager(2e6, 0.3, 35.0, 25.0, 1000.0, 0.0, suction_cohesion=500.0, suction_cohesion_rate=10.0,
                          softening_rate=2.0, dilatancy_decay=25.0, initial_dilatancy_angle=5.0, initial_fines=0.1)
    parameters = model.vector
    header = f"{'particles':>10} {'threads':>7} {'stress update ms':>16} {'ns/particle':>11} {'plastic':>8}"
    print()
    print(header)
    print("-" * len(header))
    previous = set_threads(None)
    try:
        for size in sizes:
            gradients = np.zeros((size, 3, 3))
            gradients[:, 0, 1] = 1.0
            active = np.ones(size, dtype=np.bool_)
            modes = np.zeros(size, dtype=np.int64)
            for count in threads:
                set_threads(count)
                stresses = np.zeros((size, 3, 3))
                stresses[:, [0, 1, 2], [0, 1, 2]] = -50e3
                states = np.zeros((size, 3))
                states[:, 2] = 0.1
                # shear onto the yield surface first, so that every timed update is plastic
                for _ in range(300):
                    update_stresses(stresses, gradients, 1e-3, states, parameters, active, modes)
                seconds = _best_time(lambda: update_stresses(stresses, gradients, 1e-3, states, parameters, active,
                                                             modes), repeats)
                print(f"{size:>10} {count:>7} {1e3 * seconds:>16.3f} {1e9 * seconds / size:>11.1f} "
                      f"{np.mean(modes > 0):>8.2f}")
    finally:
        set_threads(previous)


#: Erosion settings of the benchmark's "erosion" state: every law evaluated at every particle (the gate open,
#: i_c = 0), deposition, Eq. 94 for k_sat and the central transport scheme of the paper.
BENCH_EROSION = {"erosion_law": "law1", "erosion_coefficient": 1.0, "ultimate_fines": "constant",
                 "ultimate_parameters": (0.05,), "deposition_law": "law1", "deposition_coefficient": 0.1,
                 "permeability": "modified_kozeny_carman", "clogging_coefficient": 1e-3, "residual_permeability": 0.5,
                 "solid_density": 2000.0, "inflow_concentration": {"top": 0.0}}


def _coupled_box(size, fluid_bulk_modulus, stage_time, erosion=False):
    """The coupled benchmarks' box of about ``size`` soil particles (2D, 1 m square, h = 1.3 dx): free-slip
    sides, fixed base, 10 kPa on the top ramped over 0.01 s, k = 1e-4 m/s, damping and artificial viscosity on;
    the top drained (h = 0) from ``stage_time`` (s) on. With ``erosion``, the erosion fields of
    :data:`BENCH_EROSION` (fines content 0.2)."""
    from sph.core.boundaries import FaceCondition
    from sph.models.hydraulics import HydraulicModel
    from sph.solvers.coupled import CoupledColumn, Skeleton
    from sph.solvers.erosion_settings import ErosionSettings

    settings = ErosionSettings(**BENCH_EROSION) if erosion else None
    spacing = 1.0 / int(round(np.sqrt(size)))
    skeleton = Skeleton(2.0e7, 0.33, 2000.0, load=1.0e4, ramp_duration=0.01, damping=0.02, viscosity_alpha=0.1,
                        self_weight=False)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-4)
    return CoupledColumn([0.0, 0.0], [1.0, 1.0], spacing, 1.3 * spacing, skeleton, model, 0.36, fluid_bulk_modulus,
                         {"left": "slip", "right": "slip", "bottom": "fixed", "top": "traction"}, {},
                         {"top": FaceCondition("head", 0.0)}, stage_time, skin=0.13 * spacing, erosion=settings,
                         initial_fines=0.2)


def run_coupled_benchmark(sizes, threads, repeats=5, steps=50, check_every=10):
    """Print the cost of one coupled step of sph.solvers.coupled (head, stress, momentum) on 2D saturated boxes.

    A square box of about ``size`` soil particles (plus ghosts), free-slip sides, fixed base, a loaded top,
    K_f = 2e8 Pa, k = 1e-4 m/s, damping and artificial viscosity on. Each timing runs ``steps`` steps through
    ``CoupledColumn.iterate``, as a simulation does: compiled chunks of ``check_every`` steps, each followed by
    the checks of the state and of the neighbour list, and one snapshot at the end (the neighbour list is
    built once, the soil moves far less than the skin). The step runs in two neighbour passes
    (sph.solvers.coupled_step), in parallel above sph.solvers.coupled_step.PARALLEL_MINIMUM soil particles. The
    one snapshot (a copy of the fields) is spread over ``steps`` steps, enough that it barely adds to a step.

    Each size is timed in two states: ``at rest``, a few steps after the load is applied, when the soil
    below the loading front has not moved yet; and ``moving``, the same box with a random velocity of
    1e-6 m/s (fixed seed) added at every soil particle, as behind the front, where pairs approach and
    separate in no particular order. The second is the one to quote: a pair loop that branches on the
    data runs faster at rest than it ever does in a simulation. A third state, ``erosion``, is the moving
    box with the erosion fields of :mod:`sph.solvers.coupled_erosion` (:data:`BENCH_EROSION`): the full coupled step
    of head, stress, momentum and erosion, with the erosion's memory in the bytes per particle.
    """
    from sph.core.jit import set_threads

    header = (f"{'particles':>10} {'with ghosts':>11} {'state':>7} {'threads':>7} {'coupled step ms':>15} "
              f"{'particle-steps/s':>16} {'bytes/particle':>14}")
    print()
    print(header)
    print("-" * len(header))
    previous = set_threads(None)
    try:
        for size in sizes:
            for states, erosion in ((("at rest", "moving"), False), (("erosion",), True)):
                column = _coupled_box(size, 2.0e8, 1.0, erosion)
                time_step = 0.9 * column.stable_time_step()

                def advance():
                    # ``steps`` steps of the compiled loop from the current state (the clock goes on: full load)
                    for _ in column.iterate(time_step, [steps], check_every=check_every):
                        pass

                arrays = [value for value in vars(column).values() if isinstance(value, np.ndarray)]
                arrays += [value for value in vars(column.erosion).values() if isinstance(value, np.ndarray)]
                memory = sum(a.nbytes for a in arrays) + column.neighbours.nbytes
                count_all = column.positions.shape[0]
                at_rest = column.velocity.copy()
                noise = 1.0e-6 * np.random.default_rng(7).standard_normal((column.interior.size, 2))
                for state in states:
                    for count in threads:
                        column.velocity[:] = at_rest
                        if state != "at rest":
                            column.velocity[column.interior] += noise
                        set_threads(count)
                        seconds = _best_time(advance, repeats) / steps
                        print(f"{column.interior.size:>10} {count_all:>11} {state:>7} {count:>7} "
                              f"{1e3 * seconds:>15.3f} {column.interior.size / seconds:>16.3e} "
                              f"{memory / count_all:>14.0f}")
    finally:
        set_threads(previous)


def run_coupled_pass_benchmark(sizes, threads, repeats=10, steps=50, check_every=10):
    """Print where the time of the full coupled 2D step goes: each of its neighbour passes timed alone.

    The ``erosion`` state of :func:`run_coupled_benchmark` (the moving box with the erosion fields), after
    ``steps`` steps. Timed, each the best of ``repeats`` on its own: the whole step (through ``iterate``, as
    there); the first pass over the particles whose kinematic support is their full support
    (sph.solvers.coupled_step.PLAIN_RATES, a compiled copy of the step's inlined loop: pair factors, M^-1 twice,
    velocity gradient, Laplacian and inertial term, the head rate) and over those next to a traction ghost (NEAR_RATES); the erosion pass
    (sph.solvers.coupled_erosion.erosion_step); the momentum pass (PLAIN_MOMENTUM). "rest" is the step minus the
    passes: ghost refreshes, the stress and state update, the carried stresses, the kick and drift, the
    checks after every ``check_every`` steps. The passes are timed on a copy of the box, whose erosion
    fields they advance by one step per call.
    """
    import copy

    from sph.core.jit import set_threads
    from sph.core.kernels import normalisation
    from sph.models.mechanics import SOLID
    from sph.solvers.coupled_erosion import erosion_step
    from sph.solvers.coupled_step import (NEAR_RATES, P_CLOCK, P_GRAVITY, P_INERTIAL, PLAIN_MOMENTUM, PLAIN_RATES,
                                          kinematic_support_split)

    names = ("step", "first pass", "near face", "erosion", "momentum", "rest")
    header = f"{'particles':>10} {'threads':>7} " + " ".join(f"{name:>10}" for name in names) + "   (ms)"
    print()
    print("full coupled 2D step (moving, with erosion) by pass")
    print(header)
    print("-" * len(header))
    previous = set_threads(None)
    try:
        for size in sizes:
            column = _coupled_box(size, 2.0e8, 1.0, erosion=True)
            time_step = 0.9 * column.stable_time_step()
            column.velocity[column.interior] += 1.0e-6 * np.random.default_rng(7).standard_normal(
                (column.interior.size, 2))
            for _ in column.iterate(time_step, [steps], check_every=check_every):
                pass
            box = copy.deepcopy(column)
            h = box.smoothing_length
            scale = normalisation(h, 2) / h**2
            indices, counts = box.neighbours.indices, box.neighbours.counts
            plain_slots, near_slots = kinematic_support_split(box.interior, box.is_kinematic, indices, counts)
            gravity, inertial_factor = box.parameters[P_GRAVITY], box.parameters[P_INERTIAL]
            state, pairs, scratch, rules, _, erosion_arrays = box.step_state(0, time_step)
            rates_arguments = (state, pairs, scratch, 1.0 / h, scale, gravity, inertial_factor, False)
            momentum_gradients = np.empty_like(box.gradients)

            def first_pass():
                PLAIN_RATES[2](plain_slots, *rates_arguments)

            def near_face():
                NEAR_RATES[2](near_slots, *rates_arguments)

            def erosion():
                erosion_step(2)(box.parameters[P_CLOCK], time_step, False, inertial_factor, gravity, h, state, pairs,
                                scratch, rules, erosion_arrays)

            def momentum():
                PLAIN_MOMENTUM[2](box.momentum == SOLID, state, pairs, box.carried, box.divergence_renormalisation, h,
                                  box.parameters, momentum_gradients)

            def step():
                for _ in column.iterate(time_step, [steps], check_every=check_every):
                    pass

            for count in threads:
                set_threads(count)
                times = [_best_time(step, max(1, repeats // 2)) / steps]
                times += [_best_time(function, repeats) for function in (first_pass, near_face, erosion, momentum)]
                times.append(times[0] - sum(times[1:]))
                print(f"{column.interior.size:>10} {count:>7} " + " ".join(f"{1e3 * t:>10.3f}" for t in times))
    finally:
        set_threads(previous)


def run_seepage_benchmark(sizes, threads, repeats=5, steps=200):
    """Print the cost of one explicit step of the rigid-soil seepage loop (sph.solvers.seepage) on 2D unit squares.

    About ``size`` soil particles (h = 1.3 dx), Gardner's soil (k_sat = 1e-6 m/s, a = 1 1/m), K_f = 2e9 Pa, a
    hydrostatic suction h = -z, a drained base and a flux of 1e-6 m/s through the top; ``steps`` steps at 0.9 of
    the bound of Eq. 84, the best of ``repeats``.
    """
    from sph.core.boundaries import FaceCondition
    from sph.core.jit import set_threads
    from sph.models.hydraulics import HydraulicModel
    from sph.solvers.seepage import SeepageColumn

    header = f"{'particles':>10} {'threads':>7} {'seepage step ms':>15} {'particle-steps/s':>16}"
    print()
    print("rigid seepage loop, explicit head (2D)")
    print(header)
    print("-" * len(header))
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, 1.0e-6)
    previous = set_threads(None)
    try:
        for size in sizes:
            spacing = 1.0 / int(round(np.sqrt(size)))
            column = SeepageColumn([0.0, 0.0], [1.0, 1.0], spacing, 1.3 * spacing, model, 0.4, 2.0e9,
                                   {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 1.0e-6)},
                                   lambda points: -points[:, 1])
            time_step = 0.9 * column.stable_time_step()

            def advance():
                for _ in column.iterate(time_step, [0, steps]):
                    pass

            for count in threads:
                set_threads(count)
                seconds = _best_time(advance, repeats) / steps
                print(f"{column.interior.size:>10} {count:>7} {1e3 * seconds:>15.4f} "
                      f"{column.interior.size / seconds:>16.3e}")
    finally:
        set_threads(previous)


def run_coupled_implicit_benchmark(sizes, repeats=3, steps=50, largest=40_000):
    """Print the cost of one step of the coupled solver with the explicit and with the implicit head
    (sph.solvers.coupled_implicit), and the simulated time each advances per second of wall time, on 2D boxes.

    The box of :func:`run_coupled_benchmark` at the paper's K_f = 2e9 Pa, on the default thread count; each
    mode at 0.9 of its own bound (Eqs. 83-85 explicit, Eq. 83 at the drained wave speed implicit). The
    implicit matrix is factorised once before the timing (its cost is printed separately: at the default
    ``refresh_interval`` it recurs every 1000 steps). Sizes above ``largest`` are skipped (the factors of
    160k soil particles would take about 1.5 GB).
    """
    header = (f"{'particles':>10} {'mode':>9} {'step s':>9} {'ms/step':>9} {'sim s per wall s':>16} "
              f"{'factorisation s':>15}")
    print()
    print("coupled step, explicit and implicit head, K_f = 2e9 Pa")
    print(header)
    print("-" * len(header))
    for size in sizes:
        if size > largest:
            continue
        for implicit in (False, True):
            column = _coupled_box(size, 2.0e9, 0.0)
            time_step = 0.9 * column.stable_time_step(implicit)
            started = time.perf_counter()
            for _ in column.iterate(time_step, [1], implicit_head=implicit):
                pass
            first = time.perf_counter() - started  # one step, and the factorisation in implicit mode

            def advance():
                # ``steps`` steps from the current state, as in run_coupled_benchmark (the step count restarts)
                for _ in column.iterate(time_step, [steps], check_every=10, implicit_head=implicit):
                    pass

            seconds = _best_time(advance, repeats) / steps
            factorisation = f"{first:>15.2f}" if implicit else f"{'-':>15}"
            print(f"{column.interior.size:>10} {'implicit' if implicit else 'explicit':>9} {time_step:>9.2e} "
                  f"{1e3 * seconds:>9.3f} {time_step / seconds:>16.2e} {factorisation}")


def run_implicit_solver_benchmark(sizes, repeats=3, steps=(10.0, 1.0e3, 1.0e5), factorised_limit=50_000):
    """Print the cost of one linear solve of the implicit head's Picard iteration (sph.solvers.implicit_head) by each
    linear solver, on 2D unsaturated boxes of about ``size`` soil particles and for each step in ``steps``.

    The box: 1 m square, Gardner soil (k_sat = 1/86400 m/s), K_f = 2e9 Pa, head -0.8 z + 0.1 sin(7 x), base
    held at h = 0, a small inflow at the top. The matrix is the Picard matrix alpha C / dt - A at that state
    (alpha = 1), the right-hand side random (fixed seed). Each solve is timed from the matrix to the
    solution, the incomplete LU or the multigrid hierarchy built anew as in the iteration. Printed: the best
    time (s) and, for the Krylov solves, the relative residual reached (the target is 1e-10). The direct
    and incomplete-LU solves are left out above ``factorised_limit`` unknowns, where each takes far longer
    than the multigrid solve (docs/performance.md P11).
    """
    import scipy.sparse as sparse
    import scipy.sparse.linalg as sparse_linalg

    from sph.core.boundaries import FaceCondition
    from sph.models.hydraulics import HydraulicModel
    from sph.solvers.implicit_head import DIRECT_ORDERING, ImplicitHead, amg_solve, gmres_solve
    from sph.solvers.seepage import SeepageColumn

    solves = {"direct": lambda matrix, rhs: sparse_linalg.spsolve(matrix.tocsc(), rhs,
                                                                  permc_spec=DIRECT_ORDERING),
              "gmres": lambda matrix, rhs: gmres_solve(matrix.tocsc(), rhs), "amg": amg_solve}
    header = f"{'unknowns':>10} {'step s':>8} " + " ".join(f"{name + ' s':>10} {'residual':>9}" for name in solves)
    print()
    print("implicit head, one Picard solve")
    print(header)
    print("-" * len(header))
    model = HydraulicModel("gardner", "gardner", 0.23, 1.0, 2.0, 1.0 / 86400.0)
    conditions = {"bottom": FaceCondition("head", 0.0), "top": FaceCondition("flux", 2.0e-6)}
    for size in sizes:
        across = int(round(np.sqrt(size)))
        column = SeepageColumn([0.0, 0.0], [1.0, 1.0], 1.0 / across, 1.3 / across, model, 0.4, 2.0e9, conditions,
                               lambda p: -0.8 * p[:, -1] + 0.1 * np.sin(7 * p[:, 0]))
        integrator = ImplicitHead(column, max_step=max(steps))
        operator, _ = integrator.operator(column.head)
        _, capacity = integrator._stored(column.head)
        rhs = np.random.default_rng(1).standard_normal(operator.shape[0])
        for step in steps:
            matrix = (sparse.diags(capacity / step) - operator).tocsr()
            cells = []
            for name, solve in solves.items():
                if name != "amg" and operator.shape[0] > factorised_limit:
                    cells.append(f"{'-':>10} {'-':>9}")
                    continue
                seconds = np.inf
                for _ in range(repeats):  # the solve is timed whole (setup included); no warm-up to compile
                    started = time.perf_counter()
                    solution = solve(matrix, rhs)
                    seconds = min(seconds, time.perf_counter() - started)
                if solution is None:
                    cells.append(f"{seconds:>10.3f} {'failed':>9}")
                else:
                    residual = np.linalg.norm(matrix @ solution - rhs) / np.linalg.norm(rhs)
                    cells.append(f"{seconds:>10.3f} {residual:>9.1e}")
            print(f"{operator.shape[0]:>10} {step:>8.0e} " + " ".join(cells))

"""Transient infiltration into unsaturated rigid soil (paper Sec. 4.3, Fig. 6):
SPH (Eq. 80 on rigid soil, ghost boundaries) against a scikit-fem Richards
solver (reference.richards_fem: mixed form, modified Picard, lumped mass).

Problem: a 3 m column, water table held at its base (h = 0), initial head
h = -z, 0.1 m/day into the top, Gardner's functions (S_res = 0.23, S_sat = 1,
g_a = 2 1/m, k_sat = 1 m/day), porosity 0.4, K_f = 2e9 Pa; the shipped case
sph/cases/seepage_infiltration_1d.toml, run through sph.load_case and sph.run.
SPH keeps the paper's dt = 1e-5 day on every rung. Each rung also runs the implicit head
(sph.solvers.implicit_head: the same SPH operator as a sparse matrix, BDF2 in mixed form, Picard, steps up
to 2e-3 day chosen on the iteration count), compared with the same FEM; the speed issue asks for its
error within 10 % of the explicit one with at least 100 times fewer steps.

Reference: P1 elements of 0.01 m; backward Euler is first order in time, so
the reference is the Richardson extrapolation 2 u(dt/2) - u(dt) of two runs
(ci: dt = 2e-3 and 1e-3 day; full: 1e-3 and 5e-4 day). Its own error,
measured by one more halving, is 2.4e-5 m (ci) and 6e-6 m (full) at 0.1 day,
far below the SPH errors compared here. The reference verifies itself in
tests/test_richards_fem.py (manufactured solution: order 2.0 in space, 1.0
in time; mass balance to 1e-12 per step).

Compared: the head at every soil particle at 0.1, 0.5, 1 and 2 days (FEM
interpolated linearly to the particles), the largest and the root-mean-square
difference divided by the head range of the FEM profile at that time; the
suction history at z = 0.5, 1, 1.5, 2, 2.5 and 2.9 m; the SPH water balance
(stored change against the exchange through the faces, over the prescribed
inflow). Accuracy claims: the acceptance figure of the seepage issue, at
most 1 % of the head range (a 5 % error in k_sat exceeds it from 0.5 day
on), the implicit head within 10 % of the explicit error, and 100 times
fewer implicit steps. Regression baselines: 1.25 times the measured value
at the compared rung.
"""

import copy
import functools

import numpy as np

import sph
from reference.hydraulics import Gardner
from reference.richards_fem import ColumnProblem, solve_richards
from verification.metrics import error_norms
from verification.registry import (
    OrderCheck,
    RungOutput,
    VerificationCase,
    accuracy_claim,
    plain_text,
    register,
    regression_baseline,
)

#: The regression baselines of this module: measured on 2026-12-13, recorded by commit d4dc4ef.
_baseline = functools.partial(regression_baseline, date="2026-12-13", commit="d4dc4ef")

DAY = 86400.0
COMPARED_DAYS = (0.1, 0.5, 1.0, 2.0)
HISTORY_ELEVATIONS = (0.5, 1.0, 1.5, 2.0, 2.5, 2.9)
HISTORY_DAYS = tuple(np.round(np.linspace(0.0, 2.0, 41), 6))
LADDER = {"ci": [0.1, 0.05, 0.025], "full": [0.04, 0.02, 0.01]}
REFERENCE_STEPS = {"ci": (2e-3, 1e-3), "full": (1e-3, 5e-4)}  # day
REFERENCE_ELEMENT = 0.01  # m
IMPLICIT_MAX_STEP_DAY = 2.0e-3  # largest step of the implicit mode (sph.solvers.implicit_head), 200 explicit steps


def parameters(level):
    data = sph.load_case(sph.case_path("seepage_infiltration_1d")).to_dict()
    data["time"]["output_times"] = sorted(set(d * DAY for d in HISTORY_DAYS) | set(d * DAY for d in COMPARED_DAYS))
    data["time"]["progress"] = False
    data["reference"] = {"element_size": REFERENCE_ELEMENT, "time_steps_day": list(REFERENCE_STEPS[level])}
    return data


@functools.lru_cache(maxsize=4)
def _reference(seepage_items, height, output_times, element_size, time_steps_day):
    """Richardson-extrapolated FEM heads at ``output_times`` (s): (z nodes, heads)."""
    seepage = dict(seepage_items)
    model = Gardner(
        seepage["residual_saturation"], seepage["saturated_saturation"], seepage["shape_a"],
        seepage["saturated_conductivity"],
    )
    boundaries = dict(seepage["boundaries"])
    problem = ColumnProblem(
        height,
        seepage["porosity"],
        model,
        lambda z: seepage["initial_water_table"] - z,
        bottom=("head", dict(boundaries["bottom"])["head"]),
        top=("flux", dict(boundaries["top"])["flux"]),
        fluid_bulk_modulus=seepage["fluid_bulk_modulus"],
        water_density=seepage["fluid_density"],
        gravity=seepage["gravity"],
    )
    times = [t for t in output_times if t > 0]
    coarse, fine = (solve_richards(problem, element_size, step * DAY, times) for step in time_steps_day)
    heads = 2.0 * fine.heads - coarse.heads
    initial = seepage["initial_water_table"] - fine.z
    return fine.z, np.vstack([initial, heads]) if output_times[0] == 0 else heads


def _frozen(value):
    if isinstance(value, dict):
        return tuple(sorted((k, _frozen(v)) for k, v in value.items()))
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


def reference_heads(data):
    seepage = data["seepage"]
    height = data["domain"]["upper"][-1] - data["domain"]["lower"][-1]
    reference = data["reference"]
    return _reference(
        _frozen(seepage), height, tuple(data["time"]["output_times"]), reference["element_size"],
        tuple(reference["time_steps_day"]),
    )


def run_rung(spacing, data, sph_scaling):
    case = {key: (dict(value) if isinstance(value, dict) else value) for key, value in data.items() if key != "reference"}
    case["domain"]["spacing"] = spacing
    case["seepage"] = dict(case["seepage"])
    case["seepage"]["saturated_conductivity"] *= sph_scaling.get("saturated_conductivity", 1.0)
    result = sph.run(sph.load_case(case))
    implicit_case = copy.deepcopy(case)
    implicit_case["time"].update(integration="implicit", max_time_step=IMPLICIT_MAX_STEP_DAY * DAY)
    implicit = sph.run(sph.load_case(implicit_case))
    nodes, heads = reference_heads(data)
    times = np.asarray(result.times)
    errors, arrays = {}, {}
    z = result.positions(0)[:, 0]
    order = np.argsort(z)
    arrays["z"] = z[order]
    for day in COMPARED_DAYS:
        k = int(np.argmin(np.abs(times - day * DAY)))
        computed = result.field("head", k)[order]
        exact = np.interp(z[order], nodes, heads[k])
        head_range = float(heads[k].max() - heads[k].min())
        errors[f"head at {day:g} day"] = error_norms(computed, exact, head_range)
        implicit_head = implicit.field("head", int(np.argmin(np.abs(np.asarray(implicit.times) - day * DAY))))[order]
        errors[f"implicit head at {day:g} day"] = error_norms(implicit_head, exact, head_range)
        explicit_error = errors[f"head at {day:g} day"]["Linf"]
        errors[f"implicit excess error at {day:g} day"] = {
            "relative": (errors[f"implicit head at {day:g} day"]["Linf"] - explicit_error) / explicit_error}
        arrays[f"implicit_{day:g}"] = implicit_head
        arrays[f"sph_{day:g}"] = computed
        arrays[f"fem_{day:g}"] = exact
    history_sph, history_fem = [], []
    for elevation in HISTORY_ELEVATIONS:
        nearest = order[np.argmin(np.abs(z[order] - elevation))]
        history_sph.append([-result.field("head", k)[nearest] for k in range(len(times))])
        history_fem.append([-np.interp(z[nearest], nodes, heads[k]) for k in range(len(times))])
    history_sph, history_fem = np.array(history_sph), np.array(history_fem)
    errors["suction history"] = error_norms(history_sph, history_fem, float(np.ptp(history_fem)))
    errors["water balance"] = {"relative": abs(float(result.attrs["water_balance_error"]))}
    arrays["history_days"] = times / DAY
    for index, elevation in enumerate(HISTORY_ELEVATIONS):
        arrays[f"history_sph_{elevation:g}"] = history_sph[index]
        arrays[f"history_fem_{elevation:g}"] = history_fem[index]
    errors["implicit steps over explicit steps"] = {"ratio": int(implicit.attrs["steps"]) / int(result.attrs["steps"])}
    extra = {
        "implicit_steps": int(implicit.attrs["steps"]),
        "implicit_wall_time_s": float(implicit.attrs["wall_time_s"]),
        "implicit_water_balance": float(implicit.attrs["water_balance_error"]),
        "particles": int(z.size),
        "steps": int(result.attrs["steps"]),
        "wall_time_s": float(result.attrs["wall_time_s"]),
        "water_prescribed_inflow_m": float(result.attrs["water_prescribed_inflow"]),
        "water_stored_change_m": float(result.attrs["water_stored_change"]),
        "water_exchange_bottom_m": float(result.attrs["water_exchange_bottom"]),
        "water_exchange_top_m": float(result.attrs["water_exchange_top"]),
    }
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    profile = {
        "kind": "overlay",
        "title": f"Pressure head profiles, SPH (dx = {spacings[finest]:g} m) and FEM (paper Fig. 6a)",
        "xlabel": "z (m)",
        "ylabel": "pressure head h (m)",
        "series": [],
    }
    for day in COMPARED_DAYS:
        profile["series"].append({"label": f"SPH {day:g} day", "x": f"rung{finest}/z", "y": f"rung{finest}/sph_{day:g}", "style": "sph"})
        profile["series"].append({"label": f"FEM {day:g} day", "x": f"rung{finest}/z", "y": f"rung{finest}/fem_{day:g}", "style": "reference"})
        profile["series"].append({"label": f"SPH implicit {day:g} day", "x": f"rung{finest}/z", "y": f"rung{finest}/implicit_{day:g}", "style": "sph"})
    history = {
        "kind": "overlay",
        "title": "Suction head against time at several elevations (paper Fig. 6b)",
        "xlabel": "t (day)",
        "ylabel": "suction head -h (m)",
        "series": [],
    }
    for elevation in HISTORY_ELEVATIONS:
        history["series"].append({"label": f"SPH z = {elevation:g} m", "x": f"rung{finest}/history_days", "y": f"rung{finest}/history_sph_{elevation:g}", "style": "sph"})
        history["series"].append({"label": f"FEM z = {elevation:g} m", "x": f"rung{finest}/history_days", "y": f"rung{finest}/history_fem_{elevation:g}", "style": "reference"})
    return [profile, history] + [
        {"kind": "convergence", "title": f"Head error at {day:g} day against spacing", "quantity": f"head at {day:g} day", "norm": "L2"}
        for day in COMPARED_DAYS
    ]


def tables(rungs, spacings):
    rows = [
        [
            spacing,
            rung.extra["water_prescribed_inflow_m"],
            rung.extra["water_exchange_top_m"],
            rung.extra["water_exchange_bottom_m"],
            rung.extra["water_stored_change_m"],
            rung.errors["water balance"]["relative"],
            rung.extra["steps"],
            rung.extra["wall_time_s"],
        ]
        for spacing, rung in zip(spacings, rungs)
    ]
    modes = []
    for spacing, rung in zip(spacings, rungs):
        for mode, steps, wall, prefix in (("explicit", rung.extra["steps"], rung.extra["wall_time_s"], "head"),
                                          ("implicit", rung.extra["implicit_steps"], rung.extra["implicit_wall_time_s"],
                                           "implicit head")):
            modes.append([spacing, mode, steps, wall] + [rung.errors[f"{prefix} at {day:g} day"]["Linf"]
                                                         for day in COMPARED_DAYS])
    return [
        {
            "title": "SPH water balance at 2 days (m^3 per m^2 of column cross-section)",
            "columns": ["dx (m)", "prescribed inflow", "entered at the top", "left at the base", "stored change",
                        "relative balance error", "steps", "wall time (s)"],
            "rows": rows,
        },
        {
            "title": "Explicit (Eq. 84 step, dt = 1e-5 day) and implicit (BDF2, Picard, adaptive step) head side by "
                     "side: steps, wall time, Linf error over the head range",
            "columns": ["dx (m)", "mode", "steps", "wall time (s)"] + [f"{day:g} day" for day in COMPARED_DAYS],
            "rows": modes,
        },
    ]


#: Where the errors behind the tolerances were measured: the finest rung of each level.
WHERE = {"ci": "dx = 0.025 m", "full": "dx = 0.01 m"}

#: Errors measured on 2026-12-13 at the finest rung: quantity -> (norm, ci at dx = 0.025 m, full at dx = 0.01 m).
MEASURED = {
    "head at 0.1 day": ("L2", 2.6449e-04, 5.0277e-05),
    "head at 0.5 day": ("L2", 7.0772e-05, 1.4778e-05),
    "head at 1 day": ("L2", 1.8232e-05, 3.2225e-06),
    "head at 2 day": ("L2", 1.0586e-05, 1.9720e-06),
    "suction history": ("L2", 7.5048e-05, 1.3891e-05),
    "water balance": ("relative", 9.7096e-05, 1.5927e-05),
}


def _comparisons():
    comparisons = []
    for day in COMPARED_DAYS:
        quantity = f"head at {day:g} day"
        comparisons.append(
            accuracy_claim(quantity, "Linf", 0.01, "physical scale",
                           "acceptance figure of the seepage issue: 1 % of the head range",
                           "head range of the FEM profile")
        )
        norm, ci, full = MEASURED[quantity]
        comparisons.append(_baseline(quantity, norm, {"ci": ci, "full": full}, WHERE, "head range of the FEM profile"))
        comparisons.append(
            accuracy_claim(f"implicit excess error at {day:g} day", "relative", 0.1, "consistency",
                       "figure of the speed issue: the implicit head error against the FEM within 10 % of the "
                       "explicit error (Linf; negative when smaller)", "explicit Linf error"))
    comparisons.append(
        accuracy_claim("implicit steps over explicit steps", "ratio", 0.01, "specification",
                   "figure of the speed issue: at least 100 times fewer steps", "explicit steps (dt = 1e-5 day)"))
    for quantity, scale in (("suction history", "range of the FEM suction histories"), ("water balance", "prescribed inflow")):
        norm, ci, full = MEASURED[quantity]
        comparisons.append(_baseline(quantity, norm, {"ci": ci, "full": full}, WHERE, scale))
    return tuple(comparisons)


INFILTRATION = register(
    VerificationCase(
        name="seepage_infiltration_1d",
        title="Transient infiltration, 1D column, SPH against scikit-fem (Sec. 4.3, Fig. 6)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=tuple(
            OrderCheck(f"head at {day:g} day", "L2", expected=2.0, minimum=1.5,
                       reason="corrected Laplacian on a regular lattice and ghost boundaries with the face "
                              "conductivity at the midpoint: second order; measured 1.9-2.0 (ci), 1.8-1.9 (full)")
            for day in COMPARED_DAYS
        ),
        parameters=parameters,
        paper_section="4.3",
        reference="scikit-fem Richards FEM",
        run_rung=run_rung,
        wrong_input={"saturated_conductivity": 1.05},
        wrong_input_caught_by=tuple(f"accuracy: head at {day:g} day (Linf)" for day in (0.5, 1, 2)) + tuple(
            f"order: head at {day:g} day (L2)" for day in COMPARED_DAYS),
        headline="accuracy: head at 2 day (Linf)",
        figures=figures,
        tables=tables,
    )
)

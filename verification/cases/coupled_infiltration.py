"""Infiltration into an unsaturated, deforming column: the coupled solver (sph.solvers.coupled) in suction, with the
explicit head of the paper and the implicit head of sph.solvers.coupled_implicit, against a rigid-soil Richards
solution (reference.richards_fem).

Why: the consolidation cases are saturated, so S_r, C_r and k are constant there and neither head mode is
tested where they vary. This case is not in the paper.

Problem: the shipped case sph/cases/coupled_infiltration_1d.toml: a column 1 m high at a uniform pressure
head of -1 m, the top held at -0.05 m from t = 0, the base impervious and fixed, the top a free surface;
Gardner's functions (S_res = 0, S_sat = 1, g_a = 1 1/m, k_sat = 0.1 m/s), porosity 0.36, K_f = 2e9 Pa;
an elastic skeleton (E = 2e9 Pa, nu = 0.33, rho_s = 2000 kg/m^3, mixture momentum, damping 0.02,
artificial viscosity 0.1) under its own weight, so H = h + z. The skeleton's largest displacement is
3.4-3.7e-6 m and its porosity changes by at most 4e-6 (recorded per run): the soil is rigid to that order,
which is what makes the rigid-soil reference valid. Both head modes take the same step, 0.9 of Eq. 83 at the
drained wave speed with the lightest mixture density (the undrained speed is higher by 1e-5 here, as the
soil is nowhere saturated), shortened so that the output times fall on steps.

Reference: P1 elements of 1/800 m with backward Euler in time, Richardson-extrapolated from steps of 2e-4 and
1e-4 s (2 u(dt/2) - u(dt)). Its own error, against 1/1600 m and 5e-5 s without extrapolation, is given in
REFERENCE_ERROR: at most 4 % of the smallest SPH error compared. The reference verifies itself in
tests/test_richards_fem.py (manufactured solution, mass balance).

Compared, for each mode and rung: the pressure head at every soil particle at 0.05, 0.1 and 0.2 s (FEM
interpolated linearly), Linf and L2 over the head range of the problem (0.95 m): accuracy claims, the Linf error
within the seepage issue's 1 % of the head range and the L2 error at 0.2 s within the band the ladder supports
plus the FEM's own error; regression baselines, 1.25 times the error measured at the finest rung of each
level; the observed order of the L2 head error at 0.2 s
(second order expected: Eq. 73 on a lattice). And the difference between the two modes, which is their
time-discretisation error: both are first order in time, and the step follows the spacing (Eq. 83), so the
difference must fall at first order with dx (measured at fixed dx = 0.02 m: halving the step halves it,
2.2e-5, 1.08e-5, 5.2e-6 of the range at 0.1 s). As the spatial error falls at second order, the implicit
run's excess error over the explicit one grows on the ladder (0.8 %, 1.8 %, 4.6 %, 11.5 % at 0.2 s from
dx = 0.04 to 0.005 m); it is reported, not compared. Wrong input: k_sat 5 % high on the SPH side.

The case checks the implicit head's rescaling of its factorised matrix to the current storage: the matrix is
reused for 1000 steps, and C_r changes by a factor of up to 2.6 at a particle as the wetting front passes
(docs/findings.md F20).
"""

import copy
import functools

import numpy as np

import sph
from reference.hydraulics import Gardner
from reference.richards_fem import ColumnProblem, solve_richards
from verification.metrics import error_norms
from verification.registry import (OrderCheck, RungOutput, VerificationCase, accuracy_claim, ladder_claim, plain_text,
                                   register, regression_baseline)

#: The regression baselines of this module: measured on 2026-12-18, recorded by commit 4e712c2.
_baseline = functools.partial(regression_baseline, date="2026-12-18", commit="4e712c2")

CASE_FILE = "coupled_infiltration_1d"
LADDER = {"ci": [0.04, 0.02, 0.01], "full": [0.04, 0.02, 0.01, 0.005]}
COMPARED_TIMES = (0.05, 0.1, 0.2)  # s
MODES = ("explicit", "implicit")
COURANT_MARGIN = 0.9
REFERENCE_ELEMENT = 1.0 / 800  # m
REFERENCE_STEPS = (2.0e-4, 1.0e-4)  # s, Richardson pair


def parameters(level):
    data = sph.load_case(sph.case_path(CASE_FILE)).to_dict()
    data["time"]["progress"] = False
    return data


def _time_step(data, spacing):
    """0.9 of Eq. 83 at the drained P-wave speed sqrt(E_oed / rho), rho the solid part (1 - phi) rho_s, the
    lightest mixture density; shortened so that every compared time is a whole number of steps."""
    skeleton, seepage = data["consolidation"], data["seepage"]
    nu = skeleton["poisson_ratio"]
    modulus = skeleton["young_modulus"] * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    density = (1.0 - seepage["porosity"]) * skeleton["solid_density"]
    bound = COURANT_MARGIN * 0.2 * data["domain"]["smoothing_ratio"] * spacing / np.sqrt(modulus / density)
    unit = COMPARED_TIMES[0]
    return unit / np.ceil(unit / bound)


def _run(data, spacing, sph_scaling, implicit):
    case = copy.deepcopy(data)
    case["domain"]["spacing"] = spacing
    case["seepage"]["saturated_conductivity"] *= sph_scaling.get("saturated_conductivity", 1.0)
    case["consolidation"]["young_modulus"] *= sph_scaling.get("young_modulus", 1.0)
    time_step = _time_step(case, spacing)
    case["time"].update(time_step=time_step, output_times=[0.0, *COMPARED_TIMES], end_time=COMPARED_TIMES[-1],
                        integration="implicit" if implicit else "explicit")
    return sph.run(sph.load_case(case))


@functools.lru_cache(maxsize=4)
def _reference(height, porosity, residual, saturated, shape_a, conductivity, initial_head, top_head, bulk_modulus,
               density, gravity):
    """(nodes, heads at COMPARED_TIMES) of the FEM, Richardson-extrapolated in time."""
    problem = ColumnProblem(height, porosity, Gardner(residual, saturated, shape_a, conductivity),
                            lambda z: np.full_like(z, initial_head), bottom=("impervious",),
                            top=("head", top_head), fluid_bulk_modulus=bulk_modulus, water_density=density,
                            gravity=gravity)
    coarse, fine = (solve_richards(problem, REFERENCE_ELEMENT, step, list(COMPARED_TIMES))
                    for step in REFERENCE_STEPS)
    return fine.z, 2.0 * fine.heads - coarse.heads


def reference_heads(data):
    seepage = data["seepage"]
    profile = seepage["initial_profile"]
    if len(set(profile["head"])) != 1:
        raise ValueError(f"seepage.initial_profile = {profile!r}: this case expects a uniform initial head")
    for name in ("retention", "conductivity"):
        if seepage[name] != "gardner":
            raise ValueError(f"seepage.{name} = {seepage[name]!r}: the reference of this case is Gardner's")
    height = data["domain"]["upper"][-1] - data["domain"]["lower"][-1]
    top = data["consolidation"]["drained_boundaries"]["top"]
    return _reference(height, seepage["porosity"], seepage["residual_saturation"], seepage["saturated_saturation"],
                      seepage["shape_a"], seepage["saturated_conductivity"], profile["head"][0], top["head"],
                      seepage["fluid_bulk_modulus"], seepage["fluid_density"], seepage["gravity"])


def head_range(data):
    """The scale of the errors: initial head minus the top's held head, in absolute value (m)."""
    top = data["consolidation"]["drained_boundaries"]["top"]["head"]
    return abs(top - data["seepage"]["initial_profile"]["head"][0])


def run_rung(spacing, data, sph_scaling):
    nodes, heads = reference_heads(data)
    scale = head_range(data)
    errors, arrays, extra = {}, {}, {}
    for mode in MODES:
        result = _run(data, spacing, sph_scaling, mode == "implicit")
        prefix = "" if mode == "explicit" else "implicit "
        z = result.positions(0)[:, 0]
        order = np.argsort(z)
        arrays["z"] = z[order]
        times = np.asarray(result.times)
        for k, wanted in enumerate(COMPARED_TIMES):
            index = int(np.argmin(np.abs(times - wanted)))
            if not np.isclose(times[index], wanted, rtol=1e-9, atol=0.0):
                raise RuntimeError(f"output at {times[index]!r} s, wanted {wanted!r} s: the step does not divide it")
            computed = result.field("head", index)[order]
            exact = np.interp(z[order], nodes, heads[k])
            errors[f"{prefix}head at {wanted:g} s"] = error_norms(computed, exact, scale)
            arrays[f"{mode}_{wanted:g}"] = computed
            arrays[f"fem_{wanted:g}"] = exact
        last = len(times) - 1
        porosity = result.field("porosity", last)
        extra.update({
            f"{mode}_steps": int(result.attrs["steps"]),
            f"{mode}_wall_time_s": float(result.attrs["wall_time_s"]),
            f"{mode}_time_step_s": float(result.case["time"]["time_step"]),
            f"{mode}_largest_displacement_m": float(np.max(np.abs(result.field("displacement_z", last)))),
            f"{mode}_largest_porosity_change": float(np.max(np.abs(porosity - result.field("porosity", 0)))),
        })
        if mode == "implicit":
            extra["implicit_factorisations"] = int(result.attrs.get("factorisations", 0))
    for wanted in COMPARED_TIMES:
        explicit_error = errors[f"head at {wanted:g} s"]["Linf"]
        errors[f"implicit excess error at {wanted:g} s"] = {
            "relative": (errors[f"implicit head at {wanted:g} s"]["Linf"] - explicit_error) / explicit_error}
        errors[f"difference between the modes at {wanted:g} s"] = error_norms(
            arrays[f"implicit_{wanted:g}"], arrays[f"explicit_{wanted:g}"], scale)
    extra["particles"] = int(arrays["z"].size)
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    profile = {"kind": "overlay",
               "title": f"Pressure head, coupled SPH (dx = {spacings[finest]:g} m) in both head modes and the FEM",
               "xlabel": "z (m)", "ylabel": "pressure head h (m)", "series": []}
    for wanted in COMPARED_TIMES:
        for mode in MODES:
            profile["series"].append({"label": f"SPH {mode} {wanted:g} s", "x": f"rung{finest}/z",
                                      "y": f"rung{finest}/{mode}_{wanted:g}", "style": "sph"})
        profile["series"].append({"label": f"FEM {wanted:g} s", "x": f"rung{finest}/z",
                                  "y": f"rung{finest}/fem_{wanted:g}", "style": "reference"})
    return [profile] + [
        {"kind": "convergence", "title": f"Head error at {wanted:g} s against spacing ({mode} head)",
         "quantity": f"{'' if mode == 'explicit' else 'implicit '}head at {wanted:g} s", "norm": "L2"}
        for wanted in (COMPARED_TIMES[-1],) for mode in MODES]


def tables(rungs, spacings):
    rows = []
    for spacing, rung in zip(spacings, rungs):
        for mode in MODES:
            prefix = "" if mode == "explicit" else "implicit "
            rows.append([spacing, mode, rung.extra[f"{mode}_time_step_s"], rung.extra[f"{mode}_steps"],
                         rung.extra[f"{mode}_wall_time_s"]]
                        + [rung.errors[f"{prefix}head at {wanted:g} s"]["Linf"] for wanted in COMPARED_TIMES]
                        + [rung.extra[f"{mode}_largest_displacement_m"], rung.extra[f"{mode}_largest_porosity_change"]])
    return [{"title": "Explicit (Eqs. 83-85) and implicit (sph.solvers.coupled_implicit) head side by side: step, steps, "
                      "wall time, Linf head error over the head range, and how far the skeleton moved",
             "columns": ["dx (m)", "mode", "dt (s)", "steps", "wall time (s)"]
                        + [f"{wanted:g} s" for wanted in COMPARED_TIMES]
                        + ["largest |u_z| (m)", "largest porosity change"],
             "rows": rows}]


#: The reference's own error (Linf over the head range, at 0.05, 0.1, 0.2 s), measured on 2026-12-18: its
#: extrapolation against steps of 1e-4 and 5e-5 s differs by 8.9e-7, 2.9e-7, 1.1e-7, and 1/800 m elements
#: against 1/1600 m by 3.5e-6, 1.9e-6, 9.4e-7 (second order in space: the 1/800 m error is 4/3 of that).
#: At most 4 % of the smallest SPH error compared (1.3e-4 at 0.05 s, full level).
REFERENCE_ERROR = (5.6e-6, 2.8e-6, 1.4e-6)
WHERE = {"ci": "dx = 0.01 m", "full": "dx = 0.005 m"}
#: Errors measured on 2026-12-18 at the finest rung of each level: (quantity, norm) -> (ci, full).
MEASURED = {
    ("head at 0.05 s", "Linf"): (5.3054e-04, 1.2678e-04),
    ("head at 0.05 s", "L2"): (2.0666e-04, 5.0826e-05),
    ("head at 0.1 s", "Linf"): (2.7085e-04, 6.3191e-05),
    ("head at 0.1 s", "L2"): (1.2656e-04, 3.1688e-05),
    ("head at 0.2 s", "Linf"): (1.3368e-04, 2.8837e-05),
    ("head at 0.2 s", "L2"): (7.4231e-05, 1.8689e-05),
    ("implicit head at 0.05 s", "Linf"): (5.5198e-04, 1.3853e-04),
    ("implicit head at 0.05 s", "L2"): (2.1524e-04, 5.5400e-05),
    ("implicit head at 0.1 s", "Linf"): (2.8240e-04, 6.9497e-05),
    ("implicit head at 0.1 s", "L2"): (1.3199e-04, 3.4405e-05),
    ("implicit head at 0.2 s", "Linf"): (1.3983e-04, 3.2163e-05),
    ("implicit head at 0.2 s", "L2"): (7.7525e-05, 2.0058e-05),
    ("difference between the modes at 0.05 s", "Linf"): (2.1440e-05, 1.1740e-05),
    ("difference between the modes at 0.05 s", "L2"): (8.8910e-06, 4.9070e-06),
    ("difference between the modes at 0.1 s", "Linf"): (1.1550e-05, 6.3110e-06),
    ("difference between the modes at 0.1 s", "L2"): (5.7270e-06, 3.1480e-06),
    ("difference between the modes at 0.2 s", "Linf"): (6.1480e-06, 3.3510e-06),
    ("difference between the modes at 0.2 s", "L2"): (3.6550e-06, 2.0060e-06),
}


#: Accuracy target on the head, Linf over the head range: the seepage issue's 1 % of the head range.
HEAD_TARGET = 0.01


def _comparisons():
    claims = tuple(accuracy_claim(f"{prefix}head at {time:g} s", "Linf", HEAD_TARGET, "physical scale",
                                  "acceptance figure of the seepage issue: 1 % of the head range",
                                  "head range (0.95 m)")
                   for prefix in ("", "implicit ") for time in (0.05, 0.1, 0.2))
    # the finest L2 error within the band the ladder supports, plus the FEM's own error at 0.2 s
    claims += tuple(ladder_claim(order.quantity, order.norm, REFERENCE_ERROR[-1], order.minimum,
                                 f"the order check's minimum; plus the FEM's own error ({REFERENCE_ERROR[-1]:.2g})",
                                 "head range (0.95 m)")
                    for order in ORDERS[:2])
    return claims + tuple(_baseline(quantity, norm, {"ci": ci, "full": full}, WHERE, "head range (0.95 m)")
                          for (quantity, norm), (ci, full) in MEASURED.items())


ORDERS = (
    OrderCheck("head at 0.2 s", "L2", expected=2.0, minimum=1.7,
               reason="second order expected (Eq. 73 on a lattice, smooth solution); measured 2.03-2.06 per "
                      "halving at ci, 1.99 from 0.01 to 0.005 m; margin 0.3"),
    OrderCheck("implicit head at 0.2 s", "L2", expected=2.0, minimum=1.7,
               reason="as the explicit head; measured 2.01-2.02 at ci, 1.95 from 0.01 to 0.005 m; margin 0.3"),
    OrderCheck("difference between the modes at 0.2 s", "L2", expected=1.0, minimum=0.7,
               reason="first order expected: both modes are first order in time and the step is proportional to "
                      "dx; measured 0.81-0.87 per halving, rising towards 1; margin 0.3"),
)


COUPLED_INFILTRATION = register(
    VerificationCase(
        name="coupled_infiltration",
        title="Infiltration into an unsaturated deforming column, coupled SPH in both head modes against a "
              "Richards FEM",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=ORDERS,
        parameters=parameters,
        paper_section="4.3 (coupled)",
        reference="scikit-fem Richards, rigid soil",
        run_rung=run_rung,
        wrong_input={"saturated_conductivity": 1.05},
        wrong_input_caught_by=("accuracy: head at 0.2 s (Linf)", "accuracy: implicit head at 0.2 s (Linf)",
                               "accuracy: head at 0.2 s (L2)", "accuracy: implicit head at 0.2 s (L2)",
                               "order: head at 0.2 s (L2)", "order: implicit head at 0.2 s (L2)"),
        headline="accuracy: head at 0.2 s (L2)",
        figures=figures,
        tables=tables,
    )
)

"""Drained one-dimensional compression of a Drucker-Prager skeleton in the coupled solver (sph.solvers.coupled with the
model of sph.models.drucker_prager in its stress update), against a material point driven along the oedometric path
(reference.drucker_prager_point.oedometer: a fully implicit return of its own).

Why: the simple-shear cases check the model on a block whose kinematics are prescribed and that has no pore
water; the consolidation cases check the coupled step with an elastic skeleton. Here the model sits inside
the coupled step, with the suction of the pore water in its strength. This case is not in the paper.

Problem: the shipped case sph/cases/oedometer_drucker_prager_1d.toml: a column 1 m high without self-weight,
saturated (h = 0), the top loaded through a ramp to q = 50 kPa and held, the top drained and the base fixed
and impervious, k_sat = 1 m/s (drained), the implicit head (time step 0.79 of Eq. 83 at the drained wave
speed); Table 5's soil with phi' = 25 degrees peak and 20 residual (with 35 degrees the oedometric path of
nu = 0.3 stays elastic), c' = 1 kPa, softening, dilatancy and Eq. 54's suction cohesion. A second run,
"suction", starts at a uniform h = -0.5 m (Gardner, g_a = 1 1/m: S_r = 0.61, p_s = 4.9 kPa, c_s = 193 Pa)
in equilibrium with it (initial_state = "equilibrium") and holds the top at that head. A third, "eroded",
is saturated with a fines content of 0.05 against the soil's f_c0 = 0.1 (erosion fields with lambda_e = 0, so
Eqs. 57-58 give r = 0.5: phi'_peak 22.5 degrees, c'_peak 500 Pa, and nothing erodes). The column yields at
a vertical effective stress of about 12 kPa and ends at about 2 % strain and eps_p = 2.7e-3.

Reference: Eqs. 51-62 integrated at one point along eps_xx with the lateral strains zero, from the run's
initial effective stress (zero, or the K0 state of the suction) at the run's suction and fines content, in
steps of 1e-6 of strain; read where its axial stress equals the SPH particle's own. Its own error: at most
1.5e-7 of the plastic strain and 4e-8 of the axial strain against steps of 4e-7 (first order; Table 2's
corrector in the SPH update agrees with it to 1e-8 along this path at strain steps of 1e-6 to 1.5e-5).

Compared, per run, at the end of the hold, over the soil particles: the axial effective stress against the
load it must carry (-q + S_r gamma_f h at the drained head, Eq. 11), over q: this checks how the traction
face carries the load (it catches the fault of docs/findings.md F23); and, at each particle's own axial
stress, the lateral stress against the reference over q, the accumulated plastic strain over the
reference's at the end, and the axial strain ln(V/V0) over the reference's at the end; the settlement of the
surface against the reference's H (exp(eps) - 1). All Linf. Accuracy claims: the axial stress within 0.1 % of q
(equilibrium), the lateral stress within 1 % of q, the plastic strain within the band the ladder supports at
the order check's minimum; regression baselines: 1.25 times the values measured at the finest rung of each level.

What the ladder refines: the model is rate independent and the fields are uniform, so the spacing itself
changes little (the corrected gradient is exact for the linear displacement). What separates the run from
the reference is the loading rate: inertia and the damping of Eq. 86 overstress the column while the load
rises, and the plastic strain keeps the largest stress reached. Each rung halves the spacing and the time
step and doubles the ramp's duration (1 s at dx = 0.05 m), so the errors of the path fall at first order
(OrderCheck), and the equilibrium error with them. Wrong input: the peak friction angle 5 % high on the SPH
side.
"""

import copy
import functools
import time

import numpy as np

import sph
from reference.drucker_prager_point import oedometer
from reference.hydraulics import Gardner
from sph.simulation import coupled_column
from verification.cases.simple_shear import reference_parameters
from verification.metrics import error_norms
from verification.registry import (OrderCheck, RungOutput, VerificationCase, accuracy_claim, ladder_claim, plain_text,
                                   register, regression_baseline)

#: The regression baselines of this module: measured on 2026-12-18, recorded by commit 7ec1ef2.
_baseline = functools.partial(regression_baseline, date="2026-12-18", commit="7ec1ef2")

CASE_FILE = "oedometer_drucker_prager_1d"
LADDER = {"ci": [0.05, 0.025, 0.0125], "full": [0.05, 0.025, 0.0125, 0.00625]}
#: The ramp's duration (s) and the time step (s) at BASE_SPACING (m); both scale with the spacing.
BASE_SPACING = 0.05
BASE_RAMP = 1.0
BASE_TIME_STEP = 2.5e-4  # 0.79 of Eq. 83 at the drained wave speed (3.17e-4 s at dx = 0.05 m)
HOLD = 0.5  # s at the full load
#: Runs: the shipped (saturated) file, the same with a uniform suction (its head, m), and saturated with
#: part of the fines gone (the erosion fields at ERODED_FINES with lambda_e = 0: the strength of Eqs. 57-58
#: at r = 0.5 without erosion during the run).
SUCTION_HEAD = -0.5
ERODED_FINES = 0.05
RUNS = ("saturated", "suction", "eroded")
REFERENCE_STRAIN = -0.03
REFERENCE_STEPS = 30000


def parameters(level):
    data = sph.load_case(sph.case_path(CASE_FILE)).to_dict()
    data["time"]["progress"] = False
    suction = copy.deepcopy(data)
    suction["seepage"]["initial_profile"] = {"elevation": [0.0, 1.0], "head": [SUCTION_HEAD, SUCTION_HEAD]}
    suction["seepage"]["boundaries"] = {"top": {"type": "head", "head": SUCTION_HEAD}}
    suction["consolidation"]["drained_boundaries"] = {"top": {"type": "head", "head": SUCTION_HEAD}}
    suction["consolidation"]["initial_state"] = "equilibrium"
    eroded = copy.deepcopy(data)
    eroded["erosion"] = {"initial_fines": ERODED_FINES, "solid_density": data["consolidation"]["solid_density"],
                         "erosion_coefficient": 0.0}
    return {"saturated": data, "suction": suction, "eroded": eroded}


def _held_head(data):
    return data["consolidation"]["drained_boundaries"]["top"]["head"]


def _saturation(data, head):
    seepage = data["seepage"]
    if seepage["retention"] != "gardner":
        raise ValueError(f"seepage.retention = {seepage['retention']!r}: this case's reference is Gardner's")
    model = Gardner(seepage["residual_saturation"], seepage["saturated_saturation"], seepage["shape_a"],
                    seepage["saturated_conductivity"])
    return float(model.saturation(np.array([head]))[0])


def _states(data):
    """(initial effective stress 3x3, suction (Pa), fines content (-), final axial effective stress (Pa)) of the
    reference, from the case's own numbers: Eq. 11 at the held head, K0 = nu / (1 - nu) for the initial state,
    the erosion section's initial fines (the soil's f_c0 without one)."""
    seepage, skeleton = data["seepage"], data["consolidation"]
    unit_weight = seepage["fluid_density"] * seepage["gravity"]
    head = _held_head(data)
    bishop = _saturation(data, head) * unit_weight * head  # S_r p_f (Pa), negative in suction
    initial = np.zeros((3, 3))
    if skeleton["initial_state"] == "equilibrium":
        lateral = skeleton["poisson_ratio"] / (1.0 - skeleton["poisson_ratio"])
        initial[0, 0] = bishop
        initial[1, 1] = initial[2, 2] = lateral * bishop
    fines = data["erosion"]["initial_fines"] if data.get("erosion") else data["soil"]["initial_fines"]
    return initial, max(-unit_weight * head, 0.0), fines, -skeleton["load"] + bishop


@functools.lru_cache(maxsize=8)
def _reference(soil_items, initial_items, suction, fines):
    soil = dict(soil_items)
    initial = np.array(initial_items).reshape(3, 3)
    return oedometer(reference_parameters({"soil": soil}), REFERENCE_STRAIN, REFERENCE_STEPS, suction, fines,
                     initial_stress=initial)


def reference_path(data):
    initial, suction, fines, final = _states(data)
    path = _reference(tuple(sorted(data["soil"].items())), tuple(initial.ravel()), suction, fines)
    return path, final


def _run(data, spacing, sph_scaling):
    case = copy.deepcopy(data)
    scale = spacing / BASE_SPACING
    ramp = BASE_RAMP / scale
    time_step = BASE_TIME_STEP * scale
    end = ramp + HOLD
    case["domain"]["spacing"] = spacing
    case["consolidation"]["ramp_duration"] = ramp
    case["time"].update(time_step=time_step, end_time=end, output_times=[0.0, end])
    for key, factor in sph_scaling.items():
        case["soil"][key] *= factor
    loaded = sph.load_case(case)
    column = coupled_column(loaded)
    steps = int(round(end / time_step))
    started = time.perf_counter()
    for _ in column.iterate(time_step, [steps], implicit_head=True):
        pass
    return column, steps, time.perf_counter() - started


def run_rung(spacing, data, sph_scaling):
    errors, arrays, extra = {}, {}, {}
    for run in RUNS:
        column, steps, wall = _run(data[run], spacing, sph_scaling)
        path, final = reference_path(data[run])
        load = data[run]["consolidation"]["load"]
        soil = column.interior
        axial = column.stress[soil, 0, 0]
        lateral = column.stress[soil, 1, 1]
        plastic = column.plastic_strain[soil]
        strain = np.log(column.volumes[soil] / spacing)
        at_own = np.array([path.at_axial_stress(value) for value in axial])
        end_strain, end_lateral, end_plastic = path.at_axial_stress(final)
        height = data[run]["domain"]["upper"][0] - data[run]["domain"]["lower"][0]
        errors[f"axial stress, {run}"] = error_norms(axial, np.full_like(axial, final), load)
        errors[f"lateral stress, {run}"] = error_norms(lateral, at_own[:, 1], load)
        errors[f"plastic strain, {run}"] = error_norms(plastic, at_own[:, 2], end_plastic)
        errors[f"axial strain, {run}"] = error_norms(strain, at_own[:, 0], abs(end_strain))
        settlement = column.surface_displacement("top")
        expected = height * np.expm1(end_strain)
        errors[f"settlement, {run}"] = {"relative": abs(settlement - expected) / abs(expected)}
        z = column.initial_positions[:, 0]
        arrays["z"] = z
        arrays[f"{run}_lateral"] = lateral
        arrays[f"{run}_plastic"] = plastic
        arrays[f"{run}_reference_lateral"] = np.full_like(z, end_lateral)
        arrays[f"{run}_reference_plastic"] = np.full_like(z, end_plastic)
        arrays[f"{run}_path_axial"] = -path.axial_stress
        arrays[f"{run}_path_lateral"] = -path.lateral_stress
        arrays[f"{run}_sph_axial"] = -axial
        arrays[f"{run}_sph_lateral"] = -lateral
        extra.update({f"{run}_steps": steps, f"{run}_wall_time_s": wall,
                      f"{run}_time_step_s": BASE_TIME_STEP * spacing / BASE_SPACING,
                      f"{run}_settlement_m": float(settlement), f"{run}_reference_settlement_m": float(expected),
                      f"{run}_plastic_strain": float(np.mean(plastic)),
                      f"{run}_reference_plastic_strain": end_plastic,
                      f"{run}_lateral_stress_pa": float(np.mean(lateral)),
                      f"{run}_reference_lateral_stress_pa": end_lateral,
                      f"{run}_factorisations": int(column._implicit.factorisations)})
    extra["particles"] = int(soil.size)
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    paths = {"kind": "overlay", "title": "Stress path: lateral against axial effective stress (compression "
                                         f"positive), SPH particles at dx = {spacings[finest]:g} m and the "
                                         "material point",
             "xlabel": "axial effective stress (Pa)", "ylabel": "lateral effective stress (Pa)", "series": []}
    for run in RUNS:
        paths["series"].append({"label": f"reference, {run}", "x": f"rung{finest}/{run}_path_axial",
                                "y": f"rung{finest}/{run}_path_lateral", "style": "reference"})
        paths["series"].append({"label": f"SPH at the end, {run}", "x": f"rung{finest}/{run}_sph_axial",
                                "y": f"rung{finest}/{run}_sph_lateral", "style": "sph"})
    profile = {"kind": "overlay", "title": f"Accumulated plastic strain along the column, dx = {spacings[finest]:g} m",
               "xlabel": "initial elevation z (m)", "ylabel": "plastic strain (-)", "series": []}
    for run in RUNS:
        profile["series"].append({"label": f"SPH, {run}", "x": f"rung{finest}/z",
                                  "y": f"rung{finest}/{run}_plastic", "style": "sph"})
        profile["series"].append({"label": f"reference, {run}", "x": f"rung{finest}/z",
                                  "y": f"rung{finest}/{run}_reference_plastic", "style": "reference"})
    return [paths, profile] + [{"kind": "convergence", "title": f"Plastic strain error against spacing ({run})",
                                "quantity": f"plastic strain, {run}", "norm": "Linf"} for run in RUNS]


def tables(rungs, spacings):
    rows = []
    for spacing, rung in zip(spacings, rungs):
        for run in RUNS:
            rows.append([spacing, run, spacing / BASE_SPACING * BASE_TIME_STEP, BASE_RAMP * BASE_SPACING / spacing,
                         rung.extra[f"{run}_steps"], rung.extra[f"{run}_wall_time_s"],
                         rung.extra[f"{run}_lateral_stress_pa"], rung.extra[f"{run}_reference_lateral_stress_pa"],
                         rung.extra[f"{run}_plastic_strain"], rung.extra[f"{run}_reference_plastic_strain"],
                         rung.extra[f"{run}_settlement_m"], rung.extra[f"{run}_reference_settlement_m"]])
    return [{"title": "Drained oedometer with the Drucker-Prager skeleton: means over the column at the end of "
                      "the hold, against the material point at the final axial stress",
             "columns": ["dx (m)", "run", "dt (s)", "ramp (s)", "steps", "wall time (s)", "lateral stress (Pa)",
                         "reference (Pa)", "plastic strain", "reference", "settlement (m)", "reference (m)"],
             "rows": rows}]


WHERE = {"ci": "dx = 0.0125 m", "full": "dx = 0.00625 m"}
#: Errors measured on 2026-12-18 at the finest rung of each level: (quantity, norm) -> (ci, full).
MEASURED = {
    ("axial stress, saturated", "Linf"): (3.4318e-07, 1.8845e-07),
    ("lateral stress, saturated", "Linf"): (2.0638e-04, 2.5698e-05),
    ("plastic strain, saturated", "Linf"): (3.0116e-03, 3.7483e-04),
    ("axial strain, saturated", "Linf"): (1.6298e-04, 2.0284e-05),
    ("settlement, saturated", "relative"): (1.0022e-04, 1.3884e-05),
    ("axial stress, suction", "Linf"): (5.4956e-06, 3.4117e-06),
    ("lateral stress, suction", "Linf"): (2.8374e-04, 4.1044e-05),
    ("plastic strain, suction", "Linf"): (4.0616e-03, 5.8736e-04),
    ("axial strain, suction", "Linf"): (2.2388e-04, 3.2371e-05),
    ("settlement, suction", "relative"): (1.2631e-04, 2.1327e-05),
    ("axial stress, eroded", "Linf"): (3.9046e-07, 2.0347e-07),
    ("lateral stress, eroded", "Linf"): (2.7445e-04, 3.3005e-05),
    ("plastic strain, eroded", "Linf"): (2.5352e-03, 3.0464e-04),
    ("axial strain, eroded", "Linf"): (2.1216e-04, 2.5474e-05),
    ("settlement, eroded", "relative"): (1.3088e-04, 1.7333e-05),
}


#: Accuracy targets over the load q: the lateral stress within 1 % of q (a 5 % error in the friction angle
#: moves it by 0.8-1.4 %), the axial stress, which equilibrium fixes, within 0.1 %.
LATERAL_TARGET = 0.01
AXIAL_TARGET = 1e-3


def _claims():
    claims = []
    for run in RUNS:
        claims.append(accuracy_claim(f"axial stress, {run}", "Linf", AXIAL_TARGET, "physical scale",
                                     "equilibrium: the axial stress carries the load to 0.1 % of q", "load q"))
        claims.append(accuracy_claim(f"lateral stress, {run}", "Linf", LATERAL_TARGET, "physical scale",
                                     "1 % of the load q", "load q"))
        claims.append(ladder_claim(f"plastic strain, {run}", "Linf", 0.0, ORDERS[0].minimum,
                                   "the order check's minimum; the point's own error, 1.5e-7 of the plastic "
                                   "strain, is negligible",
                                   "reference plastic strain at the end"))
    return tuple(claims)


def _comparisons():
    comparisons = list(_claims())
    for (quantity, norm), (ci, full) in MEASURED.items():
        scale = {"axial stress": "load q", "lateral stress": "load q",
                 "plastic strain": "reference plastic strain at the end",
                 "axial strain": "reference axial strain at the end",
                 "settlement": "reference settlement"}[quantity.split(",")[0]]
        comparisons.append(_baseline(quantity, norm, {"ci": ci, "full": full}, WHERE, scale))
    return tuple(comparisons)


ORDERS = tuple(
    OrderCheck(f"{quantity}, {run}", "Linf", expected=1.0, minimum=0.7,
               reason="first order in the loading rate expected (the overstress of inertia and damping is "
                      "proportional to it), which each rung halves with the spacing. The residual vibration of a "
                      "linear ramp also goes with |sin(omega T / 2)| / (omega T / 2), omega the column's first "
                      "mode (64 1/s), so the order per halving scatters about the trend: measured 0.94, 1.44 and "
                      "3.0 (fits 1.20-1.27 at ci, 1.75-1.79 at full); margin 0.3 below first order")
    for run in RUNS for quantity in ("lateral stress", "plastic strain"))


OEDOMETER = register(
    VerificationCase(
        name="oedometer",
        title="Drained oedometer of a Drucker-Prager skeleton in the coupled solver against a material point",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=ORDERS,
        parameters=parameters,
        paper_section="2.8 (model)",
        reference="material point, implicit return",
        run_rung=run_rung,
        wrong_input={"peak_friction_angle": 1.05},
        wrong_input_caught_by=tuple(f"accuracy: plastic strain, {run} (Linf)" for run in RUNS) + (
            "accuracy: lateral stress, saturated (Linf)", "accuracy: lateral stress, suction (Linf)") + tuple(
            check.label for check in ORDERS),
        headline="accuracy: plastic strain, saturated (Linf)",
        figures=figures,
        tables=tables,
    )
)

"""A dry elastic column settling under its own weight, against the closed-form geostatic stress.

Why: gravity is not a kernel sum, and the raw kernel sums of the stress divergence (Eq. 72) carry the lattice
factor 1 + eps (eps = 2.24 % in 1D at h = 1.3 dx), so that a column settled under its weight with an effective
stress 1/(1 + eps) of it at every spacing (docs/findings.md F7). The kernel gradient of the momentum
equation is now corrected by (M_i^-1 + M_j^-1) / 2 (docs/decisions.md D68); this case shows that the column
settles to its weight and that the error left converges. It is the first case of issue 30; not in the paper.

Problem: the shipped case sph/cases/geostatic_column_1d.toml: a column 1 m high of dry soil (porosity 0.36,
grains 2000 kg/m^3: gamma_d = (1 - phi) rho_s g = 12.56 kN/m^3; E = 20 MPa, nu = 0.33), base fixed, top a
traction face without load, every face impervious, pressure head -50 m (S_r = exp(-50)). It starts from zero
stress and settles for 0.5 s under gravity with the damping of Eq. 86 (theta = 0.1), at 0.9 of the stable step
of the run's own bound; the fundamental mode (period 26 ms) is then damped below 1e-10 m/s.

Reference: sigma'_v = -gamma_d d at each particle's initial depth d (reference.analytical.geostatic_stress).

Compared, over the soil particles, over gamma_d H: the vertical effective stress (L2), and at the base particle
(relative). Accuracy claims: the L2 error within the band the ladder supports at order 0.8 (the order check's
minimum; the reference is exact), capped at eps = 2.24 %, the defect the correction removes; the base stress
within eps of gamma_d H. Order check: the L2 error at first order (minimum 0.8): the interior is exact for the
linear geostatic stress (tests/test_operators.py), so what is left comes from the faces, whose ghosts carry
the mirror's stress (base) and zero normal stress (top) rather than the stress's linear continuation, a
first-order closure; the settled stress carries an odd-even pattern (a few per cent at dx = 0.02 m) that
this closure excites and that falls with dx. The raw Eq. 72 ("before" in the table and the figure) stops
converging at about eps (L2 1.5e-2 to 1.7e-2 from dx = 0.01 m on), and its base stress drifts towards
-eps. Wrong input: the grains' density 5 % high on the SPH side (the weight 5 % high).
"""

import time

import numpy as np

import sph
from reference.analytical import geostatic_stress
from sph.simulation import coupled_column
from verification.metrics import error_norms
from verification.registry import (OrderCheck, RungOutput, VerificationCase, accuracy_claim, ladder_claim, plain_text,
                                   register)

LADDER = {"ci": [0.04, 0.02, 0.01, 0.005], "full": [0.04, 0.02, 0.01, 0.005, 0.0025]}
#: The lattice factor of the raw Eq. 72 in 1D at h = 1.3 dx (docs/findings.md F7): the defect that the corrected
#: kernel gradient removes, and so the scale the error left must stay below.
LATTICE_DEFECT = 0.0224
CASE_FILE = "geostatic_column_1d"


def parameters(level):
    data = sph.load_case(sph.case_path(CASE_FILE)).to_dict()
    return {"case": data, "settle_time": data["time"]["end_time"], "step_fraction": 0.9}


def _settle(data, spacing, sph_scaling, stress_divergence):
    case = dict(data["case"])
    case["domain"] = dict(case["domain"], spacing=spacing)
    consolidation = dict(case["consolidation"], stress_divergence=stress_divergence)
    consolidation["solid_density"] *= sph_scaling.get("solid_density", 1.0)
    case["consolidation"] = consolidation
    case["time"] = dict(case["time"], progress=False)
    column = coupled_column(sph.load_case(case))
    end = data["settle_time"]
    steps = int(np.ceil(end / (data["step_fraction"] * column.stable_time_step())))
    started = time.perf_counter()
    for _ in column.iterate(end / steps, [0, steps]):
        pass
    return column, steps, time.perf_counter() - started


def _unit_weight(data):
    seepage, consolidation = data["case"]["seepage"], data["case"]["consolidation"]
    return (1.0 - seepage["porosity"]) * consolidation["solid_density"] * 9.81


def run_rung(spacing, data, sph_scaling):
    errors, arrays, extra = {}, {}, {}
    height = data["case"]["domain"]["upper"][0] - data["case"]["domain"]["lower"][0]
    unit_weight = _unit_weight(data)
    scale = unit_weight * height
    nu = data["case"]["consolidation"]["poisson_ratio"]
    for mode, label in (("corrected", ""), ("raw", "raw_")):
        column, steps, wall = _settle(data, spacing, sph_scaling, mode)
        z = column.initial_positions[:, 0]
        vertical = column.stress[column.interior, 0, 0]
        exact, _ = geostatic_stress(height - z, unit_weight, nu)
        base = int(np.argmin(z))
        norms = error_norms(vertical, exact, scale)
        base_error = abs(vertical[base] - exact[base]) / scale
        if mode == "corrected":
            errors["vertical effective stress"] = {"L2": norms["L2"]}
            errors["vertical effective stress at the base"] = {"relative": base_error}
            arrays["z"] = z
            arrays["reference"] = -exact / 1e3
            extra.update(steps=steps, wall_time_s=wall, particles=int(z.size),
                         largest_speed_m_per_s=float(np.abs(column.velocity[column.interior]).max()))
        arrays[f"{label}sph"] = -vertical / 1e3
        arrays[f"{label}ratio"] = vertical / exact
        extra[f"{label}l2"] = norms["L2"]
        extra[f"{label}base_signed"] = float((vertical[base] - exact[base]) / exact[base])
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    profile = {"kind": "overlay", "title": f"Vertical effective stress (compression positive), dx = {spacings[finest]:g} m",
               "xlabel": "initial elevation z (m)", "ylabel": "-sigma'_v (kPa)", "series": [
                   {"label": "SPH, corrected", "x": f"rung{finest}/z", "y": f"rung{finest}/sph", "style": "sph"},
                   {"label": "closed form", "x": f"rung{finest}/z", "y": f"rung{finest}/reference",
                    "style": "reference"}]}
    ratio = {"kind": "overlay", "title": "sigma'_v over the closed form: corrected and raw Eq. 72 (before D68)",
             "xlabel": "initial elevation z (m)", "ylabel": "sigma'_v / (-gamma_d d) (-)", "series": []}
    for rung in (max(finest - 2, 0), finest):
        ratio["series"].append({"label": f"corrected, dx = {spacings[rung]:g} m", "x": f"rung{rung}/z",
                                "y": f"rung{rung}/ratio", "style": "sph"})
        ratio["series"].append({"label": f"raw, dx = {spacings[rung]:g} m", "x": f"rung{rung}/z",
                                "y": f"rung{rung}/raw_ratio", "style": "reference"})
    return [profile, ratio, {"kind": "convergence", "title": "Vertical effective stress error against spacing",
                             "quantity": "vertical effective stress", "norm": "L2"}]


def tables(rungs, spacings):
    rows = [[spacing, rung.extra["particles"], rung.extra["steps"], rung.extra["wall_time_s"],
             rung.extra["raw_base_signed"], rung.extra["base_signed"], rung.extra["raw_l2"], rung.extra["l2"]]
            for spacing, rung in zip(spacings, rungs)]
    return [{"title": "Settled column: sigma'_v at the base (signed, relative to the closed form there) and L2 over "
                      "gamma_d H, with the raw Eq. 72 (before) and the corrected kernel gradient (after)",
             "columns": ["dx (m)", "particles", "steps", "wall time (s)", "base, raw", "base, corrected",
                         "L2, raw", "L2, corrected"], "rows": rows}]


ORDERS = (OrderCheck("vertical effective stress", "L2", 1.0, 0.8,
                     "first-order closure at the faces; the interior is exact for a linear stress"),)

GEOSTATIC = register(
    VerificationCase(
        name="geostatic_column",
        title="A dry column settling under its own weight against the closed-form geostatic stress",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=(
            ladder_claim("vertical effective stress", "L2", 0.0, 0.8,
                         f"the order check's minimum; at most eps = {LATTICE_DEFECT:g}, the defect of the raw Eq. 72; "
                         "the reference is exact", "gamma_d H", at_most=LATTICE_DEFECT),
            accuracy_claim("vertical effective stress at the base", "relative", LATTICE_DEFECT, "physical scale",
                           f"within eps = {LATTICE_DEFECT:g} of the weight, the defect of the raw Eq. 72",
                           "gamma_d H"),
        ),
        orders=ORDERS,
        parameters=parameters,
        paper_section="-",
        reference="closed-form geostatic stress",
        headline="accuracy: vertical effective stress (L2)",
        run_rung=run_rung,
        wrong_input={"solid_density": 1.05},
        wrong_input_caught_by=("accuracy: vertical effective stress (L2)",
                               "accuracy: vertical effective stress at the base (relative)",
                               "order: vertical effective stress (L2)"),
        figures=figures,
        tables=tables,
    )
)

"""A dry elastic column settling under its own weight, against the closed-form geostatic stress.

Why: gravity is not a kernel sum, and the raw kernel sums of the stress divergence (Eq. 72) carry the lattice
factor 1 + eps (eps = 2.24 % in 1D at h = 1.3 dx), so that a column settled under its weight with an effective
stress 1/(1 + eps) of it at every spacing (docs/findings.md F7). The kernel gradient of the momentum
equation is now corrected by (M_i^-1 + M_j^-1) / 2 (docs/decisions.md D68); this case shows that the column
settles to its weight and that the error left converges. It is the first case of issue 30; not in the paper.

Problem: the shipped case sph/cases/geostatic_column_1d.toml: a column 1 m high of dry soil (porosity 0.36,
grains 2000 kg/m^3: gamma_d = (1 - phi) rho_s g = 12.56 kN/m^3; E = 20 MPa, nu = 0.33), base fixed, top a free
surface (no ghosts: its particles see a truncated support, as in the paper), every face impervious, pressure
head -50 m (S_r = exp(-50)); and the same column in 2D, 0.16 m wide with free-slip sides. Each starts from zero
stress and settles for 0.5 s under gravity with the damping of Eq. 86 (theta = 0.1), at 0.9 of the stable
step of the run's own bound; the fundamental mode (period 26 ms) is then damped below 1e-10 m/s.

Reference: sigma'_v = -gamma_d d at each particle's initial depth d, sigma'_h = K0 sigma'_v
(reference.analytical.geostatic_stress).

Compared, per column, over the soil particles, over gamma_d H: the vertical effective stress (L2), and the
mean of the base layer (relative). Accuracy claims: the L2 error within the band the ladder supports at order
0.8 (the order check's minimum; the reference is exact), capped at eps (2.24 % in 1D, 1.05 % in 2D), the defect
the correction removes; the base stress within eps of gamma_d H. Order checks: the L2 error at first order at
least (minimum 0.8; measured 1.6): the interior is exact for the linear geostatic stress
(tests/test_operators.py), so what is left comes from the faces, the base ghosts carrying their mirror's
stress rather than its linear continuation and the free surface its truncated support (docs/findings.md F32).
The raw Eq. 72 ("before" in the table and the figures) stops converging near eps (1D: L2 1.3e-2 at dx = 0.01
and 0.005 m) and its base stress drifts towards -eps. Wrong input: the grains' density 5 % high on the SPH side
(the weight 5 % high).
"""

import time

import numpy as np

import sph
from reference.analytical import geostatic_stress
from sph.simulation import coupled_column
from verification.metrics import error_norms
from verification.registry import (OrderCheck, RungOutput, VerificationCase, accuracy_claim, ladder_claim, plain_text,
                                   register)

LADDER = {"ci": [0.04, 0.02, 0.01], "full": [0.04, 0.02, 0.01, 0.005]}
#: The lattice factor of the raw Eq. 72 at h = 1.3 dx (docs/findings.md F7), by dimension: the defect that the
#: corrected kernel gradient removes, and so the scale the error left must stay below.
LATTICE_DEFECT = {1: 0.0224, 2: 0.0105}
DIMENSIONS = (1, 2)
#: Width of the 2D column (m): four particles across at the coarsest spacing, the fewest a case file takes.
WIDTH = 0.16
CASE_FILE = "geostatic_column_1d"


def parameters(level):
    data = sph.load_case(sph.case_path(CASE_FILE)).to_dict()
    return {"case": data, "settle_time": data["time"]["end_time"], "step_fraction": 0.9, "width_2d": WIDTH}


def settle(case, spacing, sph_scaling, settle_time, step_fraction, **consolidation_changes):
    """Run the case dict ``case`` at ``spacing`` from rest for ``settle_time`` (s) at ``step_fraction`` of its
    stable step, the grains' density scaled by ``sph_scaling``; returns (column, steps, wall time in s)."""
    case = dict(case, domain=dict(case["domain"], spacing=spacing), time=dict(case["time"], progress=False))
    consolidation = dict(case["consolidation"], **consolidation_changes)
    consolidation["solid_density"] *= sph_scaling.get("solid_density", 1.0)
    case["consolidation"] = consolidation
    column = coupled_column(sph.load_case(case))
    steps = int(np.ceil(settle_time / (step_fraction * column.stable_time_step())))
    started = time.perf_counter()
    for _ in column.iterate(settle_time / steps, [0, steps]):
        pass
    return column, steps, time.perf_counter() - started


def _settle(data, dimension, spacing, sph_scaling, stress_divergence):
    case = dict(data["case"])
    changes = {"stress_divergence": stress_divergence}
    if dimension == 2:
        case["domain"] = dict(case["domain"], dimension=2, lower=[0.0, case["domain"]["lower"][0]],
                              upper=[data["width_2d"], case["domain"]["upper"][0]])
        changes["boundaries"] = dict(case["consolidation"]["boundaries"], left="slip", right="slip")
    return settle(case, spacing, sph_scaling, data["settle_time"], data["step_fraction"], **changes)


def _unit_weight(data):
    seepage, consolidation = data["case"]["seepage"], data["case"]["consolidation"]
    return (1.0 - seepage["porosity"]) * consolidation["solid_density"] * 9.81


def run_rung(spacing, data, sph_scaling):
    errors, arrays, extra = {}, {}, {}
    height = data["case"]["domain"]["upper"][0] - data["case"]["domain"]["lower"][0]
    unit_weight = _unit_weight(data)
    scale = unit_weight * height
    nu = data["case"]["consolidation"]["poisson_ratio"]
    # the raw Eq. 72 only for the table and figures of the unscaled run: a wrong input's run is not reported
    modes = ("corrected", "raw") if not sph_scaling else ("corrected",)
    for dimension in DIMENSIONS:
        for mode in modes:
            column, steps, wall = _settle(data, dimension, spacing, sph_scaling, mode)
            z = column.initial_positions[:, dimension - 1]
            vertical = column.stress[column.interior, dimension - 1, dimension - 1]
            exact, lateral_exact = geostatic_stress(height - z, unit_weight, nu)
            base = np.flatnonzero(np.isclose(z, z.min()))
            norms = error_norms(vertical, exact, scale)
            base_error = abs(vertical[base].mean() - exact[base].mean()) / scale
            tag = f"{dimension}d_{'' if mode == 'corrected' else 'raw_'}"
            if mode == "corrected":
                errors[f"vertical effective stress, {dimension}D"] = {"L2": norms["L2"]}
                errors[f"vertical effective stress at the base, {dimension}D"] = {"relative": base_error}
                arrays[f"{dimension}d_z"] = z
                arrays[f"{dimension}d_reference"] = -exact / 1e3
                extra.update({f"{tag}steps": steps, f"{tag}wall_time_s": wall, f"{tag}particles": int(z.size),
                              f"{tag}largest_speed_m_per_s":
                                  float(np.abs(column.velocity[column.interior]).max())})
                if dimension == 2:
                    lateral = column.stress[column.interior, 0, 0]
                    extra[f"{tag}lateral_l2"] = error_norms(lateral, lateral_exact, scale)["L2"]
            arrays[f"{tag}sph"] = -vertical / 1e3
            arrays[f"{tag}ratio"] = vertical / exact
            extra[f"{tag}l2"] = norms["L2"]
            extra[f"{tag}base_signed"] = float((vertical[base].mean() - exact[base].mean()) / exact[base].mean())
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    out = []
    for dimension in DIMENSIONS:
        ratio = {"kind": "overlay", "title": f"{dimension}D: sigma'_v over the closed form, corrected and raw Eq. 72 "
                                             "(before D68)",
                 "xlabel": "initial elevation z (m)", "ylabel": "sigma'_v / (-gamma_d d) (-)", "series": []}
        for rung in (max(finest - 1, 0), finest):
            ratio["series"].append({"label": f"corrected, dx = {spacings[rung]:g} m", "x": f"rung{rung}/{dimension}d_z",
                                    "y": f"rung{rung}/{dimension}d_ratio", "style": "sph"})
            if f"{dimension}d_raw_ratio" in rungs[rung].arrays:  # not in a wrong input's run (run_rung)
                ratio["series"].append({"label": f"raw, dx = {spacings[rung]:g} m", "x": f"rung{rung}/{dimension}d_z",
                                        "y": f"rung{rung}/{dimension}d_raw_ratio", "style": "reference"})
        out.append(ratio)
        out.append({"kind": "convergence", "title": f"{dimension}D: vertical effective stress error against spacing",
                    "quantity": f"vertical effective stress, {dimension}D", "norm": "L2"})
    return out


def tables(rungs, spacings):
    rows = []
    for dimension in DIMENSIONS:
        tag = f"{dimension}d_"
        for spacing, rung in zip(spacings, rungs):
            # a wrong input's run has no raw rows (run_rung)
            rows.append([f"{dimension}D", spacing, rung.extra[f"{tag}particles"], rung.extra[f"{tag}steps"],
                         rung.extra[f"{tag}wall_time_s"], rung.extra.get(f"{tag}raw_base_signed", float("nan")),
                         rung.extra[f"{tag}base_signed"], rung.extra.get(f"{tag}raw_l2", float("nan")),
                         rung.extra[f"{tag}l2"]])
    return [{"title": "Settled column: sigma'_v at the base (signed, relative to the closed form there) and L2 over "
                      "gamma_d H, with the raw Eq. 72 (before) and the corrected kernel gradient (after)",
             "columns": ["column", "dx (m)", "particles", "steps", "wall time (s)", "base, raw", "base, corrected",
                         "L2, raw", "L2, corrected"], "rows": rows}]


ORDERS = tuple(OrderCheck(f"vertical effective stress, {d}D", "L2", 1.0, 0.8,
                          "first-order closure at the faces; the interior is exact for a linear stress")
               for d in DIMENSIONS)


def _claims(dimension):
    defect = LATTICE_DEFECT[dimension]
    return (
        ladder_claim(f"vertical effective stress, {dimension}D", "L2", 0.0, 0.8,
                     f"the order check's minimum; at most eps = {defect:g}, the defect of the raw Eq. 72; the "
                     "reference is exact", "gamma_d H", at_most=defect),
        accuracy_claim(f"vertical effective stress at the base, {dimension}D", "relative", defect, "physical scale",
                       f"within eps = {defect:g} of the weight, the defect of the raw Eq. 72", "gamma_d H"),
    )


CLAIMS = _claims(1) + _claims(2)

GEOSTATIC = register(
    VerificationCase(
        name="geostatic_column",
        title="A dry column settling under its own weight against the closed-form geostatic stress, 1D and 2D",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=CLAIMS,
        orders=ORDERS,
        parameters=parameters,
        paper_section="-",
        reference="closed-form geostatic stress",
        headline="accuracy: vertical effective stress, 2D (L2)",
        run_rung=run_rung,
        wrong_input={"solid_density": 1.05},
        wrong_input_caught_by=tuple(claim.label for claim in CLAIMS) + tuple(order.label for order in ORDERS),
        figures=figures,
        tables=tables,
    )
)

"""The infiltration test of Sec. 4.3 run as a 2D strip with impervious sides,
against the same SPH run in 1D (spec: the strip must reproduce the 1D answer).

The strip is 4 dx wide (sph/cases/seepage_infiltration_2d_strip.toml with
the width set per rung), impervious left and right, the same base and top
conditions. Two things are measured at 0.1, 0.5, 1 and 2 days:

1. lateral uniformity: the largest spread of the head across a row of
   particles, divided by the head range. With uniform lateral conditions the
   mirrored ghosts make the problem exactly x-independent, so this is
   round-off (tolerance 1e-10, a bound on the accumulated round-off of
   2e5 steps, not a measured ladder);
2. the difference between the strip and the 1D column at the same dx,
   divided by the head range. It is not round-off: the 2D cubic spline summed
   over a row of particles is not the 1D cubic spline, so the two are
   different second-order discretisations of the same equation and their
   difference must vanish at second order as dx falls. Accuracy claim: the
   finest difference within the band the ladder supports at order 1.5 (it
   extrapolates to zero); order asserted at least 1.5; regression baseline
   1.25 x measured.

Both are measured twice: with the explicit head (dt = 1e-5 day) and with the
implicit head (sph.solvers.implicit_head, steps up to 2e-3 day), strip and column in
the same mode. The implicit strip and column take the same steps (the step
control sees the same Picard counts), so the same two statements hold.
"""

import numpy as np

import sph
from verification.metrics import error_norms
from verification.registry import (
    OrderCheck,
    RungOutput,
    VerificationCase,
    accuracy_claim,
    ladder_claim,
    plain_text,
    register,
    regression_baseline,
)

#: Where the baselines were recorded: the explicit head's on 2026-12-13 (d4dc4ef), the implicit's on 2026-12-15.
BASELINE_RECORDS = {"": {"date": "2026-12-13", "commit": "d4dc4ef"},
                    "implicit ": {"date": "2026-12-15", "commit": "5b18f8a"}}

DAY = 86400.0
#: Largest step of the implicit runs (s), as in the 1D infiltration case.
IMPLICIT_MAX_STEP = 2.0e-3 * DAY
COMPARED_DAYS = (0.1, 0.5, 1.0, 2.0)
LADDER = {"ci": [0.1, 0.05, 0.025], "full": [0.04, 0.02, 0.01]}
STRIP_COLUMNS = 4


def parameters(level):
    data = sph.load_case(sph.case_path("seepage_infiltration_2d_strip")).to_dict()
    data["time"]["output_times"] = [0.0] + [d * DAY for d in COMPARED_DAYS]
    data["time"]["progress"] = False
    return data


def _column_case(strip, spacing):
    column = {key: (dict(value) if isinstance(value, dict) else value) for key, value in strip.items()}
    column["case"]["name"] = "seepage_infiltration_1d"
    column["domain"].update(dimension=1, lower=[strip["domain"]["lower"][1]], upper=[strip["domain"]["upper"][1]], spacing=spacing)
    column["seepage"] = dict(column["seepage"])
    column["seepage"]["boundaries"] = {k: v for k, v in strip["seepage"]["boundaries"].items() if k in ("bottom", "top")}
    return column


def run_rung(spacing, data, sph_scaling):
    strip = {key: (dict(value) if isinstance(value, dict) else value) for key, value in data.items()}
    lower = strip["domain"]["lower"]
    strip["domain"]["upper"] = [lower[0] + STRIP_COLUMNS * spacing, strip["domain"]["upper"][1]]
    strip["domain"]["spacing"] = spacing
    strip["seepage"] = dict(strip["seepage"])
    strip["seepage"]["saturated_conductivity"] *= sph_scaling.get("strip_saturated_conductivity", 1.0)
    column = _column_case(data, spacing)
    errors, arrays, extra = {}, {}, {}
    for mode in ("explicit", "implicit"):
        prefix = "" if mode == "explicit" else "implicit "  # of the error names
        tag = prefix.replace(" ", "_")  # of the array and extra keys
        cases = [dict(strip), dict(column)]
        for case in cases:
            case["time"] = dict(case["time"])
            if mode == "implicit":
                case["time"].update(integration="implicit", max_time_step=IMPLICIT_MAX_STEP)
        two = sph.run(sph.load_case(cases[0]))
        one = sph.run(sph.load_case(cases[1]))
        z1 = one.positions(0)[:, 0]
        order = np.argsort(z1)
        z2 = two.positions(0)[:, 1]
        rows = np.rint((z2 - z1.min()) / spacing).astype(int)
        arrays["z"] = z1[order]
        for k, day in enumerate(COMPARED_DAYS, start=1):
            head_two, head_one = two.field("head", k), one.field("head", k)[order]
            head_range = float(np.ptp(head_one))
            row_max = np.full(len(z1), -np.inf)
            row_min = np.full(len(z1), np.inf)
            np.maximum.at(row_max, rows, head_two)
            np.minimum.at(row_min, rows, head_two)
            errors[f"{prefix}lateral spread at {day:g} day"] = {"Linf": float((row_max - row_min).max() / head_range)}
            errors[f"{prefix}strip - column at {day:g} day"] = error_norms(row_max, head_one, head_range)
            arrays[f"{tag}strip_{day:g}"] = row_max
            arrays[f"{tag}column_{day:g}"] = head_one
        extra.update({f"{tag}particles_2d": int(len(z2)), f"{tag}wall_time_2d_s": float(two.attrs["wall_time_s"]),
                      f"{tag}steps_2d": int(two.attrs["steps"]), f"{tag}steps_1d": int(one.attrs["steps"])})
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    z = f"rung{finest}/z"
    series = []
    for day in COMPARED_DAYS:
        series.append({"label": f"2D strip {day:g} day", "x": z, "y": f"rung{finest}/strip_{day:g}", "style": "sph"})
        series.append({"label": f"1D column {day:g} day", "x": z, "y": f"rung{finest}/column_{day:g}",
                       "style": "reference"})
        series.append({"label": f"2D strip, implicit, {day:g} day", "x": z,
                       "y": f"rung{finest}/implicit_strip_{day:g}", "style": "sph"})
    return [
        {"kind": "overlay", "title": f"Head profiles, strip and column, dx = {spacings[finest]:g} m", "xlabel": "z (m)",
         "ylabel": "pressure head h (m)", "series": series},
        {"kind": "convergence", "title": "Strip - column difference at 0.1 day",
         "quantity": "strip - column at 0.1 day", "norm": "Linf"},
        {"kind": "convergence", "title": "Strip - column difference at 0.1 day, implicit head",
         "quantity": "implicit strip - column at 0.1 day", "norm": "Linf"},
    ]


def tables(rungs, spacings):
    rows = []
    for spacing, rung in zip(spacings, rungs):
        for mode, tag, prefix in (("explicit", "", ""), ("implicit", "implicit_", "implicit ")):
            rows.append([spacing, mode, rung.extra[f"{tag}steps_2d"], rung.extra[f"{tag}steps_1d"],
                         rung.extra[f"{tag}wall_time_2d_s"]]
                        + [rung.errors[f"{prefix}strip - column at {day:g} day"]["Linf"] for day in COMPARED_DAYS])
    return [{"title": "Explicit and implicit head side by side: steps (strip, column), wall time of the strip, "
                      "Linf of strip - column over the head range",
             "columns": ["dx (m)", "mode", "steps 2D", "steps 1D", "wall time 2D (s)"]
                        + [f"{day:g} day" for day in COMPARED_DAYS],
             "rows": rows}]


#: Linf of strip - column over the head range at the finest rung, measured 2026-12-13: day -> (ci, full),
#: explicit and implicit head.
MEASURED = {
    0.1: (2.4918e-05, 4.1038e-06),
    0.5: (4.3827e-06, 7.1664e-07),
    1.0: (1.2638e-06, 2.0434e-07),
    2.0: (8.2380e-07, 1.3190e-07),
}
MEASURED_IMPLICIT = {
    0.1: (2.49e-05, 4.12e-06),
    0.5: (4.39e-06, 7.18e-07),
    1.0: (1.27e-06, 2.05e-07),
    2.0: (8.24e-07, 1.32e-07),
}


#: Smallest order asserted for strip - column (theory 2).
ORDER_MINIMUM = 1.5


def _comparisons():
    comparisons = []
    for prefix, measured in (("", MEASURED), ("implicit ", MEASURED_IMPLICIT)):
        for day in COMPARED_DAYS:
            comparisons.append(
                accuracy_claim(f"{prefix}lateral spread at {day:g} day", "Linf", 1e-10, "round-off",
                               "round-off bound: the strip is exactly x-independent", "head range")
            )
            ci, full = measured[day]
            comparisons.append(
                regression_baseline(f"{prefix}strip - column at {day:g} day", "Linf", {"ci": ci, "full": full},
                                    {"ci": "dx = 0.025 m", "full": "dx = 0.01 m"}, "head range",
                                    **BASELINE_RECORDS[prefix])
            )
            comparisons.append(ladder_claim(
                f"{prefix}strip - column at {day:g} day", "Linf", 0.0, ORDER_MINIMUM,
                "the order check's minimum; the strip and the column discretise one equation, so their difference "
                "extrapolates to zero", "head range"))
    return tuple(comparisons)


STRIP = register(
    VerificationCase(
        name="seepage_strip_2d",
        title="Infiltration in a 2D strip with impervious sides against the 1D column (Sec. 4.3)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=tuple(
            OrderCheck(f"{prefix}strip - column at {day:g} day", "Linf", 2.0, ORDER_MINIMUM,
                       "two second-order discretisations of one equation differ at second order; "
                       "measured 1.9-2.0 (ci and full, both modes)")
            for prefix in ("", "implicit ") for day in COMPARED_DAYS
        ),
        parameters=parameters,
        paper_section="4.3 (2D)",
        reference="the 1D SPH column",
        run_rung=run_rung,
        wrong_input={"strip_saturated_conductivity": 1.05},
        wrong_input_caught_by=tuple(f"{kind}: {prefix}strip - column at {day:g} day (Linf)"
                                    for kind in ("accuracy", "order") for prefix in ("", "implicit ")
                                    for day in COMPARED_DAYS),
        figures=figures,
        tables=tables,
    )
)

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
   difference must vanish at second order as dx falls. Tolerance 1.25 x
   measured; order asserted at least 1.5.
"""

import numpy as np

import sph
from verification.metrics import error_norms
from verification.registry import Comparison, OrderCheck, RungOutput, VerificationCase, measured_comparison, plain_text, register

DAY = 86400.0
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
    two = sph.run(sph.load_case(strip))
    one = sph.run(sph.load_case(_column_case(data, spacing)))
    z1 = one.positions(0)[:, 0]
    order = np.argsort(z1)
    z2 = two.positions(0)[:, 1]
    rows = np.rint((z2 - z1.min()) / spacing).astype(int)
    errors, arrays = {}, {"z": z1[order]}
    for k, day in enumerate(COMPARED_DAYS, start=1):
        head_two, head_one = two.field("head", k), one.field("head", k)[order]
        head_range = float(np.ptp(head_one))
        row_max = np.full(len(z1), -np.inf)
        row_min = np.full(len(z1), np.inf)
        np.maximum.at(row_max, rows, head_two)
        np.minimum.at(row_min, rows, head_two)
        errors[f"lateral spread at {day:g} day"] = {"Linf": float((row_max - row_min).max() / head_range)}
        errors[f"strip - column at {day:g} day"] = error_norms(row_max, head_one, head_range)
        arrays[f"strip_{day:g}"] = row_max
        arrays[f"column_{day:g}"] = head_one
    return RungOutput(errors, arrays, {"particles_2d": int(len(z2)), "wall_time_2d_s": float(two.attrs["wall_time_s"])})


def figures(rungs, spacings):
    finest = len(spacings) - 1
    series = []
    for day in COMPARED_DAYS:
        series.append({"label": f"2D strip {day:g} day", "x": f"rung{finest}/z", "y": f"rung{finest}/strip_{day:g}", "style": "sph"})
        series.append({"label": f"1D column {day:g} day", "x": f"rung{finest}/z", "y": f"rung{finest}/column_{day:g}", "style": "reference"})
    return [
        {"kind": "overlay", "title": f"Head profiles, strip and column, dx = {spacings[finest]:g} m", "xlabel": "z (m)",
         "ylabel": "pressure head h (m)", "series": series},
        {"kind": "convergence", "title": "Strip - column difference at 0.1 day", "quantity": "strip - column at 0.1 day", "norm": "Linf"},
    ]


#: Linf of strip - column over the head range at the finest rung, measured 2026-12-13: day -> (ci, full).
MEASURED = {
    0.1: (2.4918e-05, 4.1038e-06),
    0.5: (4.3827e-06, 7.1664e-07),
    1.0: (1.2638e-06, 2.0434e-07),
    2.0: (8.2380e-07, 1.3190e-07),
}


def _comparisons():
    comparisons = []
    for day in COMPARED_DAYS:
        comparisons.append(
            Comparison(f"lateral spread at {day:g} day", "Linf", {"ci": 1e-10, "full": 1e-10},
                       "round-off bound: the strip is exactly x-independent", "head range")
        )
        ci, full = MEASURED[day]
        comparisons.append(
            measured_comparison(f"strip - column at {day:g} day", "Linf", {"ci": ci, "full": full},
                                {"ci": "dx = 0.025 m", "full": "dx = 0.01 m"}, "head range")
        )
    return tuple(comparisons)


STRIP = register(
    VerificationCase(
        name="seepage_strip_2d",
        title="Infiltration in a 2D strip with impervious sides against the 1D column (Sec. 4.3)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=tuple(
            OrderCheck(f"strip - column at {day:g} day", "Linf", 2.0, 1.5,
                       "two second-order discretisations of one equation differ at second order; "
                       "measured 1.9-2.0 (ci and full)")
            for day in COMPARED_DAYS
        ),
        parameters=parameters,
        run_rung=run_rung,
        wrong_input={"strip_saturated_conductivity": 1.05},
        figures=figures,
    )
)

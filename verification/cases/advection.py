r"""Pure advection (paper Sec. 3.4.3, Eqs. 89-91) against the exact C0(x - v t).

SPH: Eq. 90 on a fixed 1D lattice (the shipped case files
``sph/cases/advection_gaussian.toml`` and ``advection_top_hat.toml``, run
through ``sph.load_case`` and ``sph.run`` as a user would), the inflow-boundary
particles held at their initial concentration, with and without the Shepard
regularisation of Eq. 91. Reference: :mod:`reference.analytical`.

Compared: the concentration at the end of 0.5 m of travel (t = 58.82 s,
v = 0.0085 m/s, dt = 0.0005 s as in the paper) at every particle, norms
divided by the profile amplitude (1); and the centroid of C (its first
moment), whose error divided by the distance travelled measures the
transport speed: a 5 % error in v moves it by 5 % of the travel, which the
profile norms of a smeared or wiggling profile may not resolve. The time step is the paper's at every
rung: its error (v dt / dx < 1e-3) is far below the spatial error, so the
ladder measures the spatial order.

Accuracy claims: the centroid within one kernel support radius (2h at the
finest rung) of its exact position, the claim a 5 % error in v fails; the
profile error within the band the ladder supports (the exact reference has
no error, so the finest error must be what the two finest rungs extrapolate
to at the order check's minimum, times Roache's 1.25); for the limited
scheme also the total variation within 5 % of the exact one. Regression
baselines: 1.25 times the errors measured on 2026-12-13 (commit a1e556f).
Orders: the smooth profile must show the corrected gradient's second order
(at least 1.5 over the ladder). A discontinuous profile converges slower in
any linear scheme (at most p/(p+1) in L1 for dissipative schemes of order p);
the minimum asserted there is a floor below the measured order, so the check
says "converges", no more.
"""

import functools

import numpy as np

import sph
from reference.analytical import advected_profile, total_variation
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

#: The regression baselines of this module: measured on 2026-12-13, recorded by commit a1e556f.
_baseline = functools.partial(regression_baseline, date="2026-12-13", commit="a1e556f")

TRAVEL_TIME = 58.8235294  # s, 0.5 m at 0.0085 m/s
LADDER = {"ci": [0.02, 0.01, 0.005], "full": [0.02, 0.01, 0.005, 0.0025]}
PAPER_INTERVAL = 160  # steps between regularisations (paper Sec. 3.4.3)
TRAVEL = 0.5  # m: distance the profile travels
#: smoothing length / dx of the shipped advection case files
SMOOTHING_RATIO = 1.3

#: Accuracy claim on the centroid: within one kernel support radius (2h at the finest rung) of its exact
#: position. SPH cannot place a feature more finely than its support, and a 5 % error in the speed moves
#: the centroid by 5 % of the travel, twice the target at the ci level and four times at the full level.
CENTROID_TARGET = {level: 2.0 * SMOOTHING_RATIO * min(spacings) / TRAVEL for level, spacings in LADDER.items()}


def _centroid_claim():
    return accuracy_claim(
        "centroid", "relative", CENTROID_TARGET, "physical scale",
        "the centroid within one kernel support radius 2h = 2.6 dx of its exact position at the finest rung "
        f"(ci {CENTROID_TARGET['ci']:.3g}, full {CENTROID_TARGET['full']:.3g} of the travel)",
        "distance travelled (0.5 m)")


def _profile_claim(norm, order):
    return ladder_claim(
        "concentration", norm, 0.0, order,
        "the order check's minimum; the reference is exact",
        "amplitude of C0 (1)")


#: What the advection cases are: where the paper has them and what they are compared with.
SECTION = "3.4.3"
REFERENCE = "exact C0(x - v t)"


def _parameters(case_name, regularisation_interval, scheme="central"):
    def parameters(level):
        data = sph.load_case(sph.case_path(case_name)).to_dict()
        data["advection"]["regularisation_interval"] = regularisation_interval
        data["advection"]["scheme"] = scheme
        data["time"]["end_time"] = TRAVEL_TIME
        data["time"]["output_times"] = [0.0, TRAVEL_TIME]
        data["time"]["progress"] = False
        return data

    return parameters


def _scaled(parameters, spacing, sph_scaling):
    data = {section: dict(values) if isinstance(values, dict) else values for section, values in parameters.items()}
    data["domain"]["spacing"] = spacing
    factor = sph_scaling.get("velocity", 1.0)
    data["advection"]["velocity"] = [v * factor for v in data["advection"]["velocity"]]
    return data


def _exact(parameters, points, time):
    advection = parameters["advection"]
    return advected_profile(
        points, time, advection["velocity"], advection["profile"], advection["centre"], advection["width"],
        advection["amplitude"],
    )


def _centroid(points, concentration, volumes):
    """First moment of C (m): where the transported mass is."""
    mass = volumes * concentration
    return (mass[:, None] * points).sum(axis=0) / mass.sum()


def _run_sph(data):
    result = sph.run(sph.load_case(data))
    last = len(result.times) - 1
    return result, result.positions(last), result.field("concentration", last), result.times[last]


def run_rung(spacing, parameters, sph_scaling):
    result, points, computed, time = _run_sph(_scaled(parameters, spacing, sph_scaling))
    exact = _exact(parameters, points, time)
    order = np.argsort(points[:, 0])
    scale = parameters["advection"]["amplitude"]
    volumes = result.field("volume", len(result.times) - 1)
    travel = float(np.linalg.norm(np.asarray(parameters["advection"]["velocity"]) * time))
    centroid_error = np.linalg.norm(_centroid(points, computed, volumes) - _centroid(points, exact, volumes))
    errors = {
        "concentration": error_norms(computed, exact, scale),
        "centroid": {"relative": float(centroid_error / travel)},
        "total variation": {"relative": abs(total_variation(computed[order]) / total_variation(exact[order]) - 1.0)},
    }
    return RungOutput(
        errors,
        arrays={"x": points[order, 0], "sph": computed[order], "exact": exact[order]},
        extra={"particles": int(points.shape[0]), "time": float(time), "steps": int(round(time / parameters["time"]["time_step"])), "total_variation": total_variation(computed[order])},
    )


def _figures(label, norm):
    def figures(rungs, spacings):
        finest = len(spacings) - 1
        return [
            {
                "kind": "overlay",
                "title": f"{label}: concentration after 0.5 m of travel, dx = {spacings[finest]:g} m",
                "xlabel": "x (m)",
                "ylabel": "C (-)",
                "series": [
                    {"label": f"SPH, dx = {spacings[k]:g} m", "x": f"rung{k}/x", "y": f"rung{k}/sph", "style": "sph"}
                    for k in range(len(spacings))
                ]
                + [{"label": "exact", "x": f"rung{finest}/x", "y": f"rung{finest}/exact", "style": "reference"}],
            },
            {"kind": "convergence", "title": f"{label}: {norm} error against spacing", "quantity": "concentration", "norm": norm},
        ]

    return figures


def _interval_study(parameters, level, sph_scaling):
    """Error and total variation against the regularisation interval at the paper's dx = 0.01 m."""
    intervals = [0, 20, 40, 80, 160, 320, 640, 1280, 2560]
    rows, l1, l2, tv = [], [], [], []
    arrays = {}
    exact_tv = None
    for interval in intervals:
        data = _scaled(parameters, 0.01, sph_scaling)
        data["advection"]["regularisation_interval"] = interval
        _, points, computed, time = _run_sph(data)
        order = np.argsort(points[:, 0])
        exact = _exact(parameters, points, time)
        norms = error_norms(computed, exact, parameters["advection"]["amplitude"])
        exact_tv = total_variation(exact[order])
        rows.append([interval or "never", norms["L1"], norms["L2"], total_variation(computed[order]), exact_tv])
        l1.append(norms["L1"])
        l2.append(norms["L2"])
        tv.append(total_variation(computed[order]))
        if interval in (0, PAPER_INTERVAL):
            key = "none" if interval == 0 else "paper"
            arrays[f"study/{key}"] = computed[order]
            arrays["study/x"] = points[order, 0]
            arrays["study/exact"] = exact[order]
    regularised = np.array(intervals[1:], dtype=float)
    arrays["study/interval"] = regularised
    arrays["study/l1"] = np.array(l1[1:])
    arrays["study/l2"] = np.array(l2[1:])
    arrays["study/tv"] = np.array(tv[1:])
    best = int(np.argmin(l2))
    notes = [
        f"At dx = 0.01 m (the paper's) without regularisation: L2 = {l2[0]:.3g}, total variation {tv[0]:.3g} "
        f"against the exact {exact_tv:.3g} (the wiggles of the paper's Fig. 3(b)).",
        f"With regularisation every {PAPER_INTERVAL} steps: L2 = {l2[intervals.index(PAPER_INTERVAL)]:.3g}, "
        f"total variation {tv[intervals.index(PAPER_INTERVAL)]:.3g}: the wiggles are gone but the profile is smeared; "
        f"the smallest L2 error of the sweep is at interval {intervals[best] or 'never'} ({l2[best]:.3g}).",
        "Each Shepard pass diffuses the profile by a fixed fraction of h^2, and 0.5 m of travel at dt = 0.0005 s "
        f"takes {int(round(TRAVEL_TIME / 0.0005))} steps, so a fixed interval means a fixed number of passes "
        "whatever the travel: the regularised error is dominated by this smoothing at the paper's resolution.",
    ]
    figures = [
        {
            "kind": "overlay",
            "title": "Wiggles and their removal at dx = 0.01 m (paper Fig. 3 b, c)",
            "xlabel": "x (m)",
            "ylabel": "C (-)",
            "series": [
                {"label": "SPH, no regularisation", "x": "study/x", "y": "study/none", "style": "sph"},
                {"label": f"SPH, Eq. 91 every {PAPER_INTERVAL} steps", "x": "study/x", "y": "study/paper", "style": "marker"},
                {"label": "exact", "x": "study/x", "y": "study/exact", "style": "reference"},
            ],
        },
        {
            "kind": "line",
            "title": "Error and total variation against the regularisation interval (dx = 0.01 m)",
            "xlabel": "steps between regularisations",
            "ylabel": "normalised error / total variation",
            "logx": True,
            "logy": True,
            "series": [
                {"label": "L1", "x": "study/interval", "y": "study/l1", "style": "marker"},
                {"label": "L2", "x": "study/interval", "y": "study/l2", "style": "marker"},
                {"label": "total variation", "x": "study/interval", "y": "study/tv", "style": "marker"},
            ],
        },
    ]
    table = {
        "title": "Regularisation interval study, dx = 0.01 m, 0.5 m of travel",
        "columns": ["interval (steps)", "L1", "L2", "total variation", "exact total variation"],
        "rows": rows,
    }
    return {"tables": [table], "figures": figures, "arrays": arrays, "notes": notes}


#: Where the errors behind the tolerances were measured: the finest rung of each level.
WHERE = {"ci": "dx = 0.005 m", "full": "dx = 0.0025 m"}


_SMOOTH_ORDER = OrderCheck(
    "concentration", "L2", expected=2.0, minimum=1.5,
    reason="corrected gradient (Eq. 71) is second order on a regular lattice; the profile is smooth",
)

GAUSSIAN = register(
    VerificationCase(
        name="advection_gaussian",
        title="Pure advection of a Gaussian, no regularisation (Sec. 3.4.3, Eq. 90)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=(
            _profile_claim("L2", _SMOOTH_ORDER.minimum),
            _centroid_claim(),
            _baseline("centroid", "relative", {"ci": 2.691e-07, "full": 1.343e-07}, WHERE,
                      "distance travelled (0.5 m)"),
            _baseline("concentration", "L2", {"ci": 0.00958, "full": 0.00241}, WHERE, "amplitude of C0 (1)"),
            _baseline("concentration", "Linf", {"ci": 0.0410, "full": 0.0103}, WHERE, "amplitude of C0 (1)"),
        ),
        orders=(_SMOOTH_ORDER,),
        parameters=_parameters("advection_gaussian", 0),
        run_rung=run_rung,
        wrong_input={"velocity": 1.05},
        wrong_input_caught_by=("accuracy: concentration (L2)", "accuracy: centroid (relative)",
                               "order: concentration (L2)"),
        paper_section=SECTION,
        reference=REFERENCE,
        figures=_figures("Gaussian", "L2"),
    )
)

GAUSSIAN_REGULARISED = register(
    VerificationCase(
        name="advection_gaussian_regularised",
        title="Pure advection of a Gaussian, Eq. 91 every 160 steps (the paper's remedy)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=(
            _profile_claim("L2", 0.3),
            _centroid_claim(),
            _baseline("centroid", "relative", {"ci": 2.411e-07, "full": 1.361e-07}, WHERE,
                      "distance travelled (0.5 m)"),
            _baseline("concentration", "L2", {"ci": 0.1331, "full": 0.0677}, WHERE, "amplitude of C0 (1)"),
        ),
        orders=(
            OrderCheck("concentration", "L2", expected=2.0, minimum=0.3,
                       reason="a Shepard pass adds a variance proportional to h^2, so the scheme converges at second "
                              "order asymptotically; measured 0.35 (ci) and 0.56 (full): far from asymptotic. "
                              "The floor only asserts convergence"),
        ),
        parameters=_parameters("advection_gaussian", PAPER_INTERVAL),
        run_rung=run_rung,
        wrong_input={"velocity": 1.05},
        wrong_input_caught_by=("accuracy: centroid (relative)",),
        paper_section=SECTION,
        reference=REFERENCE,
        figures=_figures("Gaussian, regularised", "L2"),
    )
)

TOP_HAT = register(
    VerificationCase(
        name="advection_top_hat",
        title="Pure advection of a top hat, without and with regularisation (Sec. 3.4.3, Fig. 3)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=(
            _profile_claim("L1", 0.25),
            _centroid_claim(),
            _baseline("centroid", "relative", {"ci": 0.02177, "full": 0.01184}, WHERE,
                      "distance travelled (0.5 m)"),
            _baseline("concentration", "L1", {"ci": 0.0700, "full": 0.0520}, WHERE, "amplitude of C0 (1)"),
        ),
        orders=(
            OrderCheck("concentration", "L1", expected=2.0 / 3.0, minimum=0.25,
                       reason="discontinuous data: at most p/(p+1) = 2/3 in L1 for a dissipative 2nd-order scheme, less "
                              "for a non-dissipative one; measured 0.34 (ci), 0.37 (full)"),
        ),
        parameters=_parameters("advection_top_hat", 0),
        run_rung=run_rung,
        wrong_input={"velocity": 1.05},
        wrong_input_caught_by=("accuracy: centroid (relative)",),
        paper_section=SECTION,
        reference=REFERENCE,
        figures=_figures("Top hat", "L1"),
        study=_interval_study,
    )
)

TOP_HAT_REGULARISED = register(
    VerificationCase(
        name="advection_top_hat_regularised",
        title="Pure advection of a top hat, Eq. 91 every 160 steps",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=(
            _profile_claim("L1", 0.3),
            _centroid_claim(),
            _baseline("centroid", "relative", {"ci": 5.002e-07, "full": 5e-07}, WHERE,
                      "distance travelled (0.5 m)"),
            _baseline("concentration", "L1", {"ci": 0.1058, "full": 0.0542}, WHERE, "amplitude of C0 (1)"),
        ),
        orders=(
            OrderCheck("concentration", "L1", expected=2.0 / 3.0, minimum=0.3,
                       reason="discontinuous data smeared by the Shepard passes; measured 0.42 (ci), 0.60 (full)"),
        ),
        parameters=_parameters("advection_top_hat", PAPER_INTERVAL),
        run_rung=run_rung,
        wrong_input={"velocity": 1.05},
        wrong_input_caught_by=("accuracy: centroid (relative)",),
        paper_section=SECTION,
        reference=REFERENCE,
        figures=_figures("Top hat, regularised", "L1"),
    )
)


TOP_HAT_LIMITED = register(
    VerificationCase(
        name="advection_top_hat_limited",
        title="Beyond the paper: wiggle-free transport of a top hat (pairwise MUSCL, no regularisation)",
        description=plain_text(__doc__) + (
            "\n\nThe limited scheme replaces each pair difference C_j - C_i of Eq. 90 by twice the difference "
            "between the upwind MUSCL state at the pair midpoint (minmod-limited extrapolation from the "
            "upstream particle of the pair) and C_i: the central scheme where the field is smooth, the "
            "upstream value at extrema and jumps. No periodic regularisation is needed."
        ),
        ladder=LADDER,
        comparisons=(
            _profile_claim("L1", 0.5),
            accuracy_claim("total variation", "relative", 0.05, "physical scale",
                           "within 5 % of the exact total variation (2): no wiggles (acceptance figure of the "
                           "erosion issue)", "exact total variation"),
            _centroid_claim(),
            _baseline("concentration", "L1", {"ci": 0.0203, "full": 0.0127}, WHERE, "amplitude of C0 (1)"),
            _baseline("centroid", "relative", {"ci": 4.527e-07, "full": 4.999e-07}, WHERE,
                      "distance travelled (0.5 m)"),
        ),
        orders=(
            OrderCheck("concentration", "L1", expected=2.0 / 3.0, minimum=0.5,
                       reason="discontinuous data with a second-order dissipative scheme: p/(p+1) = 2/3 in L1; "
                              "measured 0.64 (ci), 0.66 (full)"),
        ),
        parameters=_parameters("advection_top_hat", 0, "limited"),
        run_rung=run_rung,
        wrong_input={"velocity": 1.05},
        wrong_input_caught_by=("accuracy: concentration (L1)", "accuracy: centroid (relative)",
                               "order: concentration (L1)"),
        paper_section="beyond 3.4.3",
        reference=REFERENCE,
        figures=_figures("Top hat, limited scheme", "L1"),
    )
)

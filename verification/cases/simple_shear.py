"""Simple shear of the suction/erosion-dependent Drucker-Prager model (paper Sec. 4.1, Fig. 4):
SPH (sph.solvers.simple_shear with sph.models.drucker_prager, Table 2's semi-implicit return) and the single-element
semi-implicit update, against an independent material-point reference (reference.drucker_prager_point:
fully implicit backward-Euler return solved by Newton iteration, its own implementation of Eqs. 51-62).

Problem: the shipped case files sph/cases/simple_shear_s*_e*.toml: a 10 cm
block, the outer ring (three spacings) driven with v_x = theta y, v_y = 0,
theta = 5 1/s, to an engineering shear strain of 1; isotropic initial stress
-5 kPa; Table 5's strength set with c_s0 = 500 Pa and B_s = 10 (the case
files say why). Suctions 0, 10 and 20 kPa without erosion (Fig. 4c) and
degrees of erosion 25 % and 50 % without suction (Fig. 4d); the case
without suction or erosion belongs to both, so five runs make the six curves.

Compared, for each run: the peak shear stress and the shear stress at the
end of the path (gamma = 1, past the peak; the residual strength needs
gamma of about 4, where the SPH block no longer deforms homogeneously, see
the case files), relative to the reference; and the whole curve, L2 over
gamma divided by the reference peak. The SPH value is the volume average of
the free particles. Accuracy targets: the material point's figures of the
soil-model issue (1 %, 1 %, 2 %) for both the point and the SPH block (the
issue allowed the block 3 %, 3 %, 5 %, which a 5 % error in the peak
friction angle passes); regression baselines: 1.25 times the measured value.
The reference is first order in its step: run at d gamma = 1e-4 and
Richardson-extrapolated from d gamma = 2e-4, its own error is about 1e-5 of
the peak (tests/test_drucker_prager_point.py shows its order). No spatial
order is asserted: the driven field is linear, which the corrected gradient
reproduces exactly on any support, so the block deforms homogeneously and
the SPH answer does not depend on dx.
"""

import functools

import numpy as np

import sph
from reference.drucker_prager_point import DruckerPragerParameters, simple_shear
from sph.models.drucker_prager import material_point_simple_shear
from sph.simulation import soil_model
from verification.registry import (
    RungOutput,
    VerificationCase,
    accuracy_claim,
    plain_text,
    register,
    regression_baseline,
)

#: The regression baselines of this module: measured on 2026-12-22 at commit 03e022d (see MEASURED).
_baseline = functools.partial(regression_baseline, date="2026-12-22", commit="03e022d")

RUNS = ("simple_shear_s00_e00", "simple_shear_s10_e00", "simple_shear_s20_e00", "simple_shear_s00_e25",
        "simple_shear_s00_e50")
LADDER = {"ci": [0.01], "full": [0.01, 0.005]}
REFERENCE_STRAIN_STEP = 1.0e-4
POINT_STRAIN_STEP = 5.0e-4  # the single-element semi-implicit update: a typical explicit step


def _label(name):
    suction, erosion = name.split("_")[2:]
    return f"suction {int(suction[1:])} kPa, erosion {int(erosion[1:])} %"


def parameters(level):
    return {name: sph.load_case(sph.case_path(name)).to_dict() for name in RUNS}


def reference_parameters(data):
    """The reference's DruckerPragerParameters from a case dictionary's [soil] section."""
    soil = data["soil"]
    return DruckerPragerParameters(
        young_modulus=soil["young_modulus"], poisson_ratio=soil["poisson_ratio"],
        peak_friction_angle=soil["peak_friction_angle"], residual_friction_angle=soil["residual_friction_angle"],
        peak_cohesion=soil["peak_cohesion"], residual_cohesion=soil["residual_cohesion"],
        suction_friction_angle=soil["suction_friction_angle"], suction_cohesion=soil["suction_cohesion"],
        suction_cohesion_rate=soil["suction_cohesion_rate"], softening_rate=soil["softening_rate"],
        dilatancy_decay=soil["dilatancy_decay"], initial_dilatancy_angle=soil["initial_dilatancy_angle"],
        initial_fines=soil["initial_fines"], ultimate_fines=soil["ultimate_fines"],
        atmospheric_pressure=soil["atmospheric_pressure"], friction_cap=soil["friction_cap"],
    )


@functools.lru_cache(maxsize=16)
def _reference(name):
    data = sph.load_case(sph.case_path(name)).to_dict()
    shear = data["shear"]
    rate = shear["shear_rate"]
    duration = data["time"]["end_time"]
    strain = rate * duration
    fines = data["soil"]["initial_fines"] * (1.0 - shear["erosion_degree"])
    runs = []
    for step in (2.0 * REFERENCE_STRAIN_STEP, REFERENCE_STRAIN_STEP):
        result = simple_shear(reference_parameters(data), shear["suction"], fines, shear_strain_rate=rate,
                              duration=duration, steps=int(round(strain / step)),
                              initial_stress=shear["initial_stress"], jaumann=True)
        runs.append((np.asarray(result.shear_strain), np.asarray(result.shear_stress)))
    (coarse_strain, coarse), (fine_strain, fine) = runs
    # Richardson for a first-order scheme on the fine points that the coarse run shares
    return fine_strain[::2], 2.0 * fine[::2] - coarse


def _curve_errors(strain, stress, reference_strain, reference_stress):
    exact = np.interp(strain, reference_strain, reference_stress)
    peak = float(np.max(reference_stress))
    return {
        "peak": abs(float(np.max(stress)) - peak) / peak,
        "end": abs(float(stress[-1]) - float(reference_stress[-1])) / abs(float(reference_stress[-1])),
        "curve": float(np.sqrt(np.mean((stress - exact) ** 2))) / peak,
    }


def run_rung(spacing, data, sph_scaling):
    errors, arrays, extra = {}, {}, {}
    for name in RUNS:
        case = {key: (dict(value) if isinstance(value, dict) else value) for key, value in data[name].items()}
        case["domain"]["spacing"] = spacing
        case["shear"]["ring_width"] = 3.0 * spacing
        case["time"]["progress"] = False
        for key, factor in sph_scaling.items():
            case["soil"][key] *= factor
        loaded = sph.load_case(case)
        # the elastic bound of Eq. 83 scales with dx; keep the outputs on whole steps
        bound = 0.2 * loaded.smoothing_length / np.sqrt(
            case["soil"]["young_modulus"] * (1 - case["soil"]["poisson_ratio"])
            / ((1 + case["soil"]["poisson_ratio"]) * (1 - 2 * case["soil"]["poisson_ratio"])) / case["soil"]["density"])
        interval = case["time"]["output_times"][1] - case["time"]["output_times"][0]
        case["time"]["time_step"] = interval / int(np.ceil(interval / (0.95 * bound)))
        result = sph.run(sph.load_case(case))
        strain = np.asarray(result.times) * case["shear"]["shear_rate"]
        free = result.field("driven", 0) == 0.0
        stress = np.array([result.field("stress_xy", k)[free].mean() for k in range(len(result))])
        reference_strain, reference_stress = _reference(name)
        label = _label(name)
        for key, value in _curve_errors(strain, stress, reference_strain, reference_stress).items():
            errors[f"SPH {key}, {label}"] = {"relative": value}
        model = soil_model(loaded.soil)
        shear = case["shear"]
        total = strain[-1]
        point_strain, point_stress, _ = material_point_simple_shear(
            model, shear["suction"], case["soil"]["initial_fines"] * (1 - shear["erosion_degree"]),
            shear["shear_rate"], total / shear["shear_rate"], int(round(total / POINT_STRAIN_STEP)),
            initial_stress=shear["initial_stress"], jaumann=True)
        for key, value in _curve_errors(point_strain, point_stress, reference_strain, reference_stress).items():
            errors[f"point {key}, {label}"] = {"relative": value}
        tag = name.replace("simple_shear_", "")
        arrays[f"strain_{tag}"] = strain
        arrays[f"sph_{tag}"] = stress
        arrays[f"reference_strain_{tag}"] = reference_strain
        arrays[f"reference_{tag}"] = reference_stress
        extra[f"steps_{tag}"] = int(result.attrs["steps"])
        extra[f"wall_time_s_{tag}"] = float(result.attrs["wall_time_s"])
        extra[f"peak_{tag}"] = float(np.max(stress))
        extra[f"reference_peak_{tag}"] = float(np.max(reference_stress))
        extra[f"end_{tag}"] = float(stress[-1])
        extra[f"reference_end_{tag}"] = float(reference_stress[-1])
    extra["particles"] = int(free.size)
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    out = []
    for title, names in (("suction (paper Fig. 4c)", RUNS[:3]), ("erosion (paper Fig. 4d)", (RUNS[0],) + RUNS[3:])):
        series = []
        for name in names:
            tag = name.replace("simple_shear_", "")
            series.append({"label": f"SPH, {_label(name)}", "x": f"rung{finest}/strain_{tag}",
                           "y": f"rung{finest}/sph_{tag}", "style": "sph"})
            series.append({"label": f"reference, {_label(name)}", "x": f"rung{finest}/reference_strain_{tag}",
                           "y": f"rung{finest}/reference_{tag}", "style": "reference"})
        out.append({"kind": "overlay", "title": f"Shear stress against shear strain: {title}",
                    "xlabel": "engineering shear strain (-)", "ylabel": "shear stress sigma_xy (Pa)", "series": series})
    return out


def tables(rungs, spacings):
    rung = rungs[-1]
    rows = []
    for name in RUNS:
        tag = name.replace("simple_shear_", "")
        rows.append([_label(name), rung.extra[f"peak_{tag}"], rung.extra[f"reference_peak_{tag}"],
                     rung.extra[f"end_{tag}"], rung.extra[f"reference_end_{tag}"], rung.extra[f"steps_{tag}"],
                     rung.extra[f"wall_time_s_{tag}"]])
    return [{"title": f"Peak and end-of-path (gamma = 1) shear stress, SPH at dx = {spacings[-1]:g} m",
             "columns": ["run", "SPH peak (Pa)", "reference peak (Pa)", "SPH at gamma = 1 (Pa)",
                         "reference at gamma = 1 (Pa)", "steps", "wall time (s)"], "rows": rows}]


#: Accuracy targets, relative to the reference: the material point's are the soil-model issue's (1 %, 1 %, 2 %);
#: the SPH block deforms homogeneously (the corrected gradient reproduces the linear driven field exactly), so it
#: is held to the same figures, not to the issue's looser 3 %, 3 %, 5 %, which a 5 % error in the peak friction
#: angle (SPH peak 1.9-3.0 % off) passes.
TARGETS = {"SPH": {"peak": 0.01, "end": 0.01, "curve": 0.02}, "point": {"peak": 0.01, "end": 0.01, "curve": 0.02}}
WHERE = {"ci": "dx = 0.01 m", "full": "dx = 0.005 m"}
#: Per run, measured on 2026-12-22 at commit 03e022d (ci: this project's ci level; full: `--level full`):
#: quantity -> (ci, full). The baselines of 2026-12-13 were the largest value over the five runs, so that the
#: other runs read as "changed" below their band.
MEASURED = {
    "SPH peak, suction 0 kPa, erosion 0 %": (1.5497e-03, 7.7466e-04),
    "SPH end, suction 0 kPa, erosion 0 %": (1.6618e-03, 1.0740e-03),
    "SPH curve, suction 0 kPa, erosion 0 %": (1.4216e-03, 1.0181e-03),
    "point peak, suction 0 kPa, erosion 0 %": (2.3646e-03, 2.3646e-03),
    "point end, suction 0 kPa, erosion 0 %": (2.5347e-03, 2.5347e-03),
    "point curve, suction 0 kPa, erosion 0 %": (2.1798e-03, 2.1798e-03),
    "SPH peak, suction 10 kPa, erosion 0 %": (1.4910e-03, 7.4233e-04),
    "SPH end, suction 10 kPa, erosion 0 %": (1.5914e-03, 1.6983e-03),
    "SPH curve, suction 10 kPa, erosion 0 %": (1.3735e-03, 1.1857e-03),
    "point peak, suction 10 kPa, erosion 0 %": (2.2840e-03, 2.2840e-03),
    "point end, suction 10 kPa, erosion 0 %": (2.4255e-03, 2.4255e-03),
    "point curve, suction 10 kPa, erosion 0 %": (2.1039e-03, 2.1039e-03),
    "SPH peak, suction 20 kPa, erosion 0 %": (1.4676e-03, 7.2840e-04),
    "SPH end, suction 20 kPa, erosion 0 %": (1.5661e-03, 1.7256e-03),
    "SPH curve, suction 20 kPa, erosion 0 %": (1.3559e-03, 1.1612e-03),
    "point peak, suction 20 kPa, erosion 0 %": (2.2588e-03, 2.2588e-03),
    "point end, suction 20 kPa, erosion 0 %": (2.3906e-03, 2.3906e-03),
    "point curve, suction 20 kPa, erosion 0 %": (2.0803e-03, 2.0803e-03),
    "SPH peak, suction 0 kPa, erosion 25 %": (1.4155e-03, 6.2176e-04),
    "SPH end, suction 0 kPa, erosion 25 %": (1.6771e-03, 8.4097e-04),
    "SPH curve, suction 0 kPa, erosion 25 %": (1.4663e-03, 7.3378e-04),
    "point peak, suction 0 kPa, erosion 25 %": (2.4168e-03, 2.4168e-03),
    "point end, suction 0 kPa, erosion 25 %": (2.5579e-03, 2.5579e-03),
    "point curve, suction 0 kPa, erosion 25 %": (2.2472e-03, 2.2472e-03),
    "SPH peak, suction 0 kPa, erosion 50 %": (1.4514e-03, 6.3969e-04),
    "SPH end, suction 0 kPa, erosion 50 %": (1.6951e-03, 8.4763e-04),
    "SPH curve, suction 0 kPa, erosion 50 %": (1.5202e-03, 7.6020e-04),
    "point peak, suction 0 kPa, erosion 50 %": (2.4803e-03, 2.4803e-03),
    "point end, suction 0 kPa, erosion 50 %": (2.5833e-03, 2.5833e-03),
    "point curve, suction 0 kPa, erosion 50 %": (2.3277e-03, 2.3277e-03),
}


def _comparisons():
    comparisons = []
    for name in RUNS:
        label = _label(name)
        for solver, figures_of in TARGETS.items():
            for key, figure in figures_of.items():
                quantity = f"{solver} {key}, {label}"
                scale = "reference peak" if key == "curve" else f"reference {key} shear stress"
                source = ("figure of the soil-model issue" if solver == "point" else
                          "the material point's figure of the soil-model issue: the block deforms homogeneously")
                comparisons.append(accuracy_claim(quantity, "relative", figure, "physical scale", source, scale))
                if quantity in MEASURED:
                    ci, full = MEASURED[quantity]
                    comparisons.append(_baseline(quantity, "relative", {"ci": ci, "full": full}, WHERE, scale))
    return tuple(comparisons)


SIMPLE_SHEAR = register(
    VerificationCase(
        name="simple_shear",
        title="Simple shear of the suction/erosion-dependent Drucker-Prager model (Sec. 4.1, Fig. 4)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=(),
        parameters=parameters,
        paper_section="4.1",
        reference="material point, implicit return",
        run_rung=run_rung,
        wrong_input={"peak_friction_angle": 1.05},
        wrong_input_caught_by=tuple(f"accuracy: {solver} peak, {_label(name)} (relative)" for solver in ("SPH", "point")
                                    for name in RUNS),
        figures=figures,
        tables=tables,
    )
)

"""One-dimensional transient seepage erosion with deposition (paper Sec. 4.5, Figs. 8-10, Table 4):
SPH (sph.solvers.seepage_erosion) against a FiPy finite-volume solution of the same system (reference.erosion_fv).

Problem: the shipped case sph/cases/erosion_column_1d.toml. A 6 m column,
hydrostatic with the water table at the base (h = -z, base held at h = 0),
flooded from the top by a 4 m pressure head of clear water; van Genuchten
retention (g_a = 0.5 1/m, g_n = 1.8), Gardner conductivity with k_sat from
Eq. 94 (k_sat0 = 0.18 m/h, n_r = 3, k_a = 0, k_r = 0.012 m^3/kg); erosion law
1 with f_c_inf = 0 (lambda_e = 0.4 1/m), deposition law 1 (lambda_d = 0.2
1/m); f_c0 = 0.2, phi_0 = 0.36, C_0 = 0, rho_s = 2656 kg/m^3; the paper's
transport scheme (Eq. 90, central) without regularisation; to 0.6 h.

One deliberate change: K_f = 2e7 Pa instead of 2e9 Pa, on both sides. The
explicit bound of Eq. 84 scales with 1/K_f: at 2e9 Pa it is 3.8e-5 s at dx =
0.08 m (the paper's 1e-8 h), 6e7 steps to 0.6 h, hours of wall time. At
2e7 Pa the step is 100 times longer and the time the saturated zone takes to
equilibrate its pressure (L^2 phi gamma_w / (K_f k_sat), about 60 s over 4 m)
is still short against 0.2 h; the FiPy solution at both moduli measures what
the change does (table "effect of K_f"). The implicit head of the speed
issue removes the need for it.

Reference: FiPy cells of 0.06 m (ci) or 0.02 m (full), backward Euler with
sweeps to 1e-10 m (full: Richardson-extrapolated in time); van Leer
advection of the fluidised fines in conservative form. It verifies itself in
tests/test_erosion_fv.py (advection orders, the closed-form erosion ODE, the
Richards part against scikit-fem, grid convergence, solid audit to 1e-6).

Compared at 0.2, 0.4 and 0.6 h (FiPy interpolated linearly to the
particles): the largest difference of fines content and of porosity over
their initial values (the issue's figure: at most 2 % at the finest rung);
the concentration in L1 over the peak FiPy concentration; the pressure head
in Linf over the head range. Accuracy claims: the issue's figure (2 % of the
initial value) at 0.2 and 0.4 h; at 0.6 h, where the order checks are, the
band the ladder supports at first order plus FiPy's own error, which is
tighter and fails under a 5 % error in lambda_e (the 2 % does not); the head
modes within 10 % of the explicit error of each other. Regression
baselines: 1.25 times the value measured at the compared rung. The
observed order of the differences over the ladder is reported and checked
to be positive with a margin (first order is expected: the wetting front is
a near-discontinuity in S_r that Eq. 76's non-conservative form carries).
The SPH solid-mass audit (solids in the column + fines out - fines in,
against the initial solids) is reported per rung.

Study (the report's Figs. 8-10; at the finest rung of the full level, at the
coarsest of the ci level, where it carries no comparison and only shows that
the study runs): pure infiltration, erosion only, erosion with deposition,
erosion laws 1, 2 and 3, and the three SPH transport schemes (central, upwind,
limited) against FiPy on the concentration. The effect-of-K_f table needs a
second FiPy run (50 s at the ci grid), so it is made at the full level only.
"""

import functools
import json

import numpy as np

import sph
from reference.erosion_fv import ErosionColumnProblem, solve_erosion_column, solve_erosion_column_richardson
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

#: The regression baselines of this module: measured on 2026-12-13, recorded by commit fb1781e.
_baseline = functools.partial(regression_baseline, date="2026-12-13", commit="fb1781e")

HOUR = 3600.0
COMPARED_HOURS = (0.2, 0.4, 0.6)
LADDER = {"ci": [0.24, 0.12], "full": [0.24, 0.12, 0.06]}
#: Bulk modulus of the pore water in this verification case (Pa); see the module docstring.
BULK_MODULUS = 2.0e7
#: SPH step as a fraction of the saturated bound of Eq. 84 with k_sat0; k_sat grows by up to 1.3 in 0.6 h.
STEP_FRACTION = 0.5
#: FiPy reference per level: cell size (m), largest backward Euler step (s), Richardson in time or not.
#: ci: 100 cells, plain backward Euler (its fc and phi differ from the 300-cell Richardson solution by
#: about 1e-4, a tenth of the SPH difference at dx = 0.12 m; its time error in C is 1.4 % at the front).
REFERENCE = {"ci": (0.06, 10.0, False), "full": (0.02, 5.0, True)}
FIELDS = ("fines_content", "porosity", "concentration", "head", "saturation", "conductivity", "deposited_mass",
          "net_exchange", "pressure")


def parameters(level):
    data = sph.load_case(sph.case_path("erosion_column_1d")).to_dict()
    data["seepage"]["fluid_bulk_modulus"] = BULK_MODULUS
    data["time"]["end_time"] = max(COMPARED_HOURS) * HOUR
    data["time"]["output_times"] = [0.0] + [t * HOUR for t in COMPARED_HOURS]
    data["time"]["progress"] = False
    cell_size, time_step, richardson = REFERENCE[level]
    data["reference"] = {"cell_size": cell_size, "time_step": time_step, "richardson": richardson}
    return data


def _stable_step(data, spacing):
    seepage = data["seepage"]
    unit_weight = seepage["fluid_density"] * seepage["gravity"]
    smoothing_length = data["domain"]["smoothing_ratio"] * spacing
    bound = 0.1 * seepage["porosity"] * unit_weight / seepage["fluid_bulk_modulus"] * smoothing_length**2 / seepage[
        "saturated_conductivity"]
    return STEP_FRACTION * bound


#: Implicit mode (sph.solvers.seepage_erosion.SeepageErosion.iterate_implicit): first and largest step (s).
IMPLICIT_FIRST_STEP = 1.0
IMPLICIT_MAX_STEP = 10.0


def _case(data, spacing, erosion=None, scaling=None):
    case = {key: dict(value) for key, value in data.items() if key != "reference"}
    case["domain"]["spacing"] = spacing
    case["seepage"] = dict(case["seepage"])
    case["erosion"] = dict(case["erosion"], **(erosion or {}))
    for key, factor in (scaling or {}).items():
        section = "seepage" if key in case["seepage"] else "erosion"
        case[section][key] = case[section][key] * factor
    step = _stable_step(data, spacing)
    end = case["time"]["end_time"]
    # a step that divides every output time
    count = int(np.ceil(end / step))
    case["time"] = dict(case["time"], time_step=end / count)
    return sph.load_case(case)


def _problem(data, erosion=None, bulk_modulus=None):
    """The FiPy problem with the case's values (only parameter data is shared)."""
    seepage, section = data["seepage"], dict(data["erosion"], **(erosion or {}))
    boundaries = seepage["boundaries"]
    return ErosionColumnProblem.paper(
        height=data["domain"]["upper"][0] - data["domain"]["lower"][0],
        initial_fines=section["initial_fines"],
        initial_porosity=seepage["porosity"],
        fluid_bulk_modulus=bulk_modulus or seepage["fluid_bulk_modulus"],
        top_head=boundaries["top"]["head"],
        bottom_head=boundaries["bottom"]["head"],
        top_concentration=section["inflow_concentration"].get("top", 0.0),
        retention_a=seepage["shape_a"],
        retention_n=seepage["shape_n"],
        saturation_min=seepage["residual_saturation"],
        saturation_max=seepage["saturated_saturation"],
        saturated_conductivity_model="constant" if section["permeability"] == "constant" else "modified_kozeny_carman",
        saturated_conductivity=seepage["saturated_conductivity"],
        kozeny_exponent=section["permeability_exponent"],
        kozeny_ka=section["residual_permeability"],
        kozeny_kr=section["clogging_coefficient"],
        erosion_law=section["erosion_law"],
        erosion_coefficient=section["erosion_coefficient"],
        ultimate_fines=section["ultimate_fines_content"],
        critical_gradient=section["critical_gradient"],
        gate_saturation=section["saturation_threshold"],
        deposition_law=section["deposition_law"],
        deposition_coefficient=section["deposition_coefficient"],
        grain_density=section["solid_density"],
        mixture_balance=section["mixture_balance"],
        water_density=seepage["fluid_density"],
        gravity=seepage["gravity"],
    )


@functools.lru_cache(maxsize=16)
def _reference(data_json, erosion_json, bulk_modulus):
    data = json.loads(data_json)
    problem = _problem(data, json.loads(erosion_json) or None, bulk_modulus)
    settings = data["reference"]
    cells = int(round(problem.height / settings["cell_size"]))
    solver = solve_erosion_column_richardson if settings["richardson"] else solve_erosion_column
    return solver(problem, cells, data["time"]["output_times"], time_step=settings["time_step"], advection="van_leer")


def reference(data, erosion=None, bulk_modulus=None):
    """The FiPy solution for the case data (cached per parameter set)."""
    return _reference(json.dumps(data, sort_keys=True), json.dumps(erosion or {}, sort_keys=True), bulk_modulus)


def _sph_fields(result):
    z = result.positions(0)[:, 0]
    order = np.argsort(z)
    fields = {name: np.array([result.field(name, k)[order] for k in range(len(result))]) for name in FIELDS}
    return z[order], fields


def _reference_fields(solution, z):
    out = {}
    for name in ("fines_content", "porosity", "concentration", "head", "saturation", "conductivity",
                 "deposited_mass", "pressure"):
        out[name] = np.array([solution.at(name, z, k) for k in range(len(solution.times))])
    out["net_exchange"] = np.array([np.interp(z, solution.centres, solution.erosion_rate[k] - solution.deposition_rate[k])
                                    for k in range(len(solution.times))])
    return out


def _implicit_case(case):
    data = case.to_dict()
    data["time"].update(integration="implicit", time_step=IMPLICIT_FIRST_STEP, max_time_step=IMPLICIT_MAX_STEP)
    return sph.load_case(data)


def run_rung(spacing, data, sph_scaling):
    explicit_case = _case(data, spacing, scaling=sph_scaling)
    result = sph.run(explicit_case)
    implicit = sph.run(_implicit_case(explicit_case))
    z, computed = _sph_fields(result)
    _, implicit_fields = _sph_fields(implicit)
    exact = _reference_fields(reference(data), z)
    errors, arrays = {}, {"z": z}
    initial_fines = data["erosion"]["initial_fines"]
    initial_porosity = data["seepage"]["porosity"]
    for k, hours in enumerate(COMPARED_HOURS, start=1):
        label = f"{hours:g} h"
        errors[f"fines content at {label}"] = error_norms(computed["fines_content"][k], exact["fines_content"][k],
                                                          initial_fines)
        errors[f"porosity at {label}"] = error_norms(computed["porosity"][k], exact["porosity"][k], initial_porosity)
        peak = float(np.max(exact["concentration"][k]))
        errors[f"concentration at {label}"] = error_norms(computed["concentration"][k], exact["concentration"][k], peak)
        head_range = float(np.ptp(exact["head"][k]))
        errors[f"head at {label}"] = error_norms(computed["head"][k], exact["head"][k], head_range)
        errors[f"implicit fines content at {label}"] = error_norms(implicit_fields["fines_content"][k],
                                                                   exact["fines_content"][k], initial_fines)
        errors[f"implicit porosity at {label}"] = error_norms(implicit_fields["porosity"][k], exact["porosity"][k],
                                                              initial_porosity)
        errors[f"implicit minus explicit fines content at {label}"] = error_norms(
            implicit_fields["fines_content"][k], computed["fines_content"][k], initial_fines)
        errors[f"implicit minus explicit porosity at {label}"] = error_norms(
            implicit_fields["porosity"][k], computed["porosity"][k], initial_porosity)
        for field in ("fines content", "porosity"):
            explicit_error = errors[f"{field} at {label}"]["Linf"]
            difference = errors[f"implicit minus explicit {field} at {label}"]["Linf"]
            errors[f"mode difference over explicit error, {field} at {label}"] = {
                "ratio": difference / explicit_error if explicit_error > 0 else np.inf}
        for name in FIELDS:
            arrays[f"sph_{name}_{hours:g}"] = computed[name][k]
            arrays[f"fv_{name}_{hours:g}"] = exact[name][k]
    extra = {
        "particles": int(z.size),
        "steps": int(result.attrs["steps"]),
        "time_step_s": float(result.case["time"]["time_step"]),
        "wall_time_s": float(result.attrs["wall_time_s"]),
        "solid_audit_drift": float(result.attrs["solid_audit_drift"]),
        "water_balance_error": float(result.attrs["water_balance_error"]),
        "minimum_concentration": float(computed["concentration"].min()),
        "implicit_steps": int(implicit.attrs["steps"]),
        "implicit_wall_time_s": float(implicit.attrs["wall_time_s"]),
        "implicit_water_balance_error": float(implicit.attrs["water_balance_error"]),
        "implicit_solid_audit_drift": float(implicit.attrs["solid_audit_drift"]),
    }
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    titles = {
        "fines_content": ("fines content f_c (-)", "Fig. 8a"),
        "porosity": ("porosity (-)", "Fig. 8b"),
        "concentration": ("concentration C (-)", "Fig. 8c"),
        "saturation": ("degree of saturation S_r (-)", "Fig. 8d"),
        "conductivity": ("permeability k (m/s)", "Fig. 8e"),
        "pressure": ("pore fluid pressure p_f (Pa)", "Fig. 8f"),
        "deposited_mass": ("deposited fines mass m_de (kg/m^3)", "Fig. 9a"),
        "net_exchange": ("net erosion rate n_e - n_d (1/s)", "Fig. 9b"),
    }
    out = []
    for name, (label, paper) in titles.items():
        series = []
        for hours in COMPARED_HOURS:
            series.append({"label": f"SPH {hours:g} h", "x": f"rung{finest}/z", "y": f"rung{finest}/sph_{name}_{hours:g}",
                           "style": "sph"})
            series.append({"label": f"FiPy {hours:g} h", "x": f"rung{finest}/z", "y": f"rung{finest}/fv_{name}_{hours:g}",
                           "style": "reference"})
        out.append({"kind": "overlay", "title": f"{label} against z, SPH (dx = {spacings[finest]:g} m) and FiPy "
                                                f"(paper {paper})", "xlabel": "z (m)", "ylabel": label, "series": series})
    for quantity in ("fines content at 0.6 h", "porosity at 0.6 h", "concentration at 0.6 h"):
        out.append({"kind": "convergence", "title": f"{quantity}: difference against spacing", "quantity": quantity,
                    "norm": "Linf" if "concentration" not in quantity else "L1"})
    return out


def tables(rungs, spacings):
    rows = [[spacing, rung.extra["particles"], rung.extra["time_step_s"], rung.extra["steps"],
             rung.extra["wall_time_s"], rung.extra["solid_audit_drift"], rung.extra["water_balance_error"],
             rung.extra["minimum_concentration"]] for spacing, rung in zip(spacings, rungs)]
    return [{
        "title": "SPH runs at 0.6 h: steps, wall time, solid-mass audit and water balance",
        "columns": ["dx (m)", "particles", "dt (s)", "steps", "wall time (s)", "solid audit drift (-)",
                    "water balance error (-)", "min C (-)"],
        "rows": rows,
    }, {
        "title": "Explicit (Eq. 84 step) and implicit head (backward Euler in mixed form, Picard, steps up to "
                 f"{IMPLICIT_MAX_STEP:g} s) side by side: steps, wall time, Linf difference from FiPy over the "
                 "initial value at 0.6 h",
        "columns": ["dx (m)", "mode", "steps", "wall time (s)", "fc", "phi", "water balance", "solid audit"],
        "rows": [row for spacing, rung in zip(spacings, rungs) for row in (
            [spacing, "explicit", rung.extra["steps"], rung.extra["wall_time_s"],
             rung.errors["fines content at 0.6 h"]["Linf"], rung.errors["porosity at 0.6 h"]["Linf"],
             rung.extra["water_balance_error"], rung.extra["solid_audit_drift"]],
            [spacing, "implicit", rung.extra["implicit_steps"], rung.extra["implicit_wall_time_s"],
             rung.errors["implicit fines content at 0.6 h"]["Linf"], rung.errors["implicit porosity at 0.6 h"]["Linf"],
             rung.extra["implicit_water_balance_error"], rung.extra["implicit_solid_audit_drift"]])],
    }]


#: Runs of the study: name -> changes to the erosion section.
STUDY_RUNS = {
    "pure infiltration": {"erosion_coefficient": 0.0, "deposition_law": "none"},
    "erosion only": {"deposition_law": "none"},
    "erosion and deposition": {},
    "erosion law 2": {"erosion_law": "law2", "deposition_law": "none"},
    "erosion law 3": {"erosion_law": "law3", "deposition_law": "none"},
}
SCHEMES = ("central", "upwind", "limited")
#: Spacing of the study's eight SPH runs per level (m): at ci the coarse rung, 2.8 s a run against 13 s.
STUDY_SPACING = {"ci": LADDER["ci"][0], "full": LADDER["full"][-1]}
#: Levels at which the study makes the effect-of-K_f table (a FiPy run at K_f = 2e9 Pa).
BULK_MODULUS_TABLE_LEVELS = ("full",)


def study(data, level, sph_scaling):
    spacing = STUDY_SPACING[level]
    arrays, notes, rows, figures_out = {}, [], [], []
    last = len(COMPARED_HOURS)
    for name, change in STUDY_RUNS.items():
        result = sph.run(_case(data, spacing, change))
        z, computed = _sph_fields(result)
        arrays["study/z"] = z
        key = name.replace(" ", "_")
        for field in ("fines_content", "porosity", "concentration", "conductivity", "pressure"):
            arrays[f"study/{key}_{field}"] = computed[field][last]
    for field, label in (("fines_content", "fines content f_c (-)"), ("porosity", "porosity (-)"),
                         ("concentration", "concentration C (-)"), ("conductivity", "permeability k (m/s)"),
                         ("pressure", "pore fluid pressure p_f (Pa)")):
        figures_out.append({
            "kind": "overlay", "title": f"{label} at 0.6 h: infiltration, erosion, deposition, erosion laws "
                                        f"(paper Figs. 8 and 10), SPH dx = {spacing:g} m",
            "xlabel": "z (m)", "ylabel": label,
            "series": [{"label": name, "x": "study/z", "y": f"study/{name.replace(' ', '_')}_{field}", "style": "sph"}
                       for name in STUDY_RUNS],
        })
    exact = reference(data)
    for scheme in SCHEMES:
        result = sph.run(_case(data, spacing, {"scheme": scheme}))
        z, computed = _sph_fields(result)
        fv = _reference_fields(exact, z)
        c_sph, c_fv = computed["concentration"][last], fv["concentration"][last]
        l1 = error_norms(c_sph, c_fv, float(c_fv.max()))["L1"]
        total_variation = float(np.abs(np.diff(c_sph)).sum())
        rows.append([scheme, l1, float(computed["concentration"].min()), total_variation,
                     float(np.abs(np.diff(c_fv)).sum()), float(result.attrs["solid_audit_drift"]),
                     float(result.attrs["wall_time_s"])])
        arrays[f"study/scheme_{scheme}"] = c_sph
    arrays["study/scheme_fv"] = fv["concentration"][last]
    figures_out.append({
        "kind": "overlay", "title": f"Concentration at 0.6 h by transport scheme, dx = {spacing:g} m",
        "xlabel": "z (m)", "ylabel": "C (-)",
        "series": [{"label": f"SPH {s}", "x": "study/z", "y": f"study/scheme_{s}", "style": "sph"} for s in SCHEMES]
        + [{"label": "FiPy (van Leer)", "x": "study/z", "y": "study/scheme_fv", "style": "reference"}],
    })
    tables_out = [{
        "title": f"Transport schemes on the erosion column at 0.6 h, dx = {spacing:g} m",
        "columns": ["scheme", "C: L1 vs FiPy / peak", "min C over the run", "total variation of C",
                    "FiPy total variation", "solid audit drift", "wall time (s)"],
        "rows": rows,
    }]
    if level in BULK_MODULUS_TABLE_LEVELS:
        # what K_f = 2e7 Pa instead of the paper's 2e9 Pa changes, measured on the reference
        paper_modulus = reference(data, bulk_modulus=2.0e9)
        k_rows = []
        for k, hours in enumerate(COMPARED_HOURS, start=1):
            k_rows.append([hours,
                           float(np.max(np.abs(paper_modulus.fines_content[k] - exact.fines_content[k]))) / 0.2,
                           float(np.max(np.abs(paper_modulus.porosity[k] - exact.porosity[k]))) / 0.36,
                           float(np.max(np.abs(paper_modulus.head[k] - exact.head[k])))])
        tables_out.append({
            "title": "Effect of K_f = 2e7 Pa instead of 2e9 Pa (FiPy at both)",
            "columns": ["t (h)", "max |d fc| / fc0", "max |d phi| / phi0", "max |d h| (m)"],
            "rows": k_rows,
        })
    else:
        notes.append(f"The effect-of-K_f table (FiPy at K_f = 2e9 Pa against {BULK_MODULUS:g} Pa) is made at the "
                     f"{', '.join(BULK_MODULUS_TABLE_LEVELS)} level only.")
    return {"arrays": arrays, "figures": figures_out, "tables": tables_out, "notes": notes}


#: Where the values behind the measured tolerances were found.
WHERE = {"ci": "dx = 0.12 m", "full": "dx = 0.06 m"}

#: Values measured on 2026-12-13 at the finest rung: quantity -> (norm, ci at dx = 0.12 m, full at dx = 0.06 m).
MEASURED = {
    "fines content at 0.2 h": ("Linf", 7.0432e-03, 3.0404e-03),
    "porosity at 0.2 h": ("Linf", 2.9451e-03, 1.2633e-03),
    "concentration at 0.2 h": ("L1", 3.2205e-02, 1.3823e-02),
    "head at 0.2 h": ("Linf", 5.1234e-02, 1.9703e-02),
    "fines content at 0.4 h": ("Linf", 6.7500e-03, 3.1784e-03),
    "porosity at 0.4 h": ("Linf", 2.7450e-03, 1.2843e-03),
    "concentration at 0.4 h": ("L1", 2.9870e-02, 1.3072e-02),
    "head at 0.4 h": ("Linf", 3.1300e-02, 1.3265e-02),
    "fines content at 0.6 h": ("Linf", 7.0236e-03, 3.3890e-03),
    "porosity at 0.6 h": ("Linf", 2.7997e-03, 1.3424e-03),
    "concentration at 0.6 h": ("L1", 2.8980e-02, 1.2875e-02),
    "head at 0.6 h": ("Linf", 2.5214e-02, 1.1706e-02),
}


#: Order at which the two finest rungs are extrapolated (first order expected, measured 1.28-1.30 at ci and
#: 1.2 at the full level, so the band at order 1 is the wider one).
ORDER_THEORY = 1.0
#: FiPy's own error in f_c and phi, over their initial values: the ci grid differs from the 300-cell
#: Richardson solution by about 1e-4 in both (module docstring), 5e-4 of f_c0 = 0.2 and 2.8e-4 of phi_0 =
#: 0.36; used at both levels (an upper bound at the full level, whose grid is finer).
REFERENCE_ERROR = {"fines content": 5e-4, "porosity": 2.8e-4}
#: Largest difference between the head modes, as a fraction of the explicit error (the speed issue's 10 %).
MODE_DIFFERENCE = 0.1


def _comparisons():
    comparisons = []
    for hours in COMPARED_HOURS:
        for field, scale in (("fines content", "initial fines content"), ("porosity", "initial porosity")):
            quantity = f"{field} at {hours:g} h"
            if hours == max(COMPARED_HOURS):
                comparisons.append(ladder_claim(
                    quantity, "Linf", REFERENCE_ERROR[field], ORDER_THEORY,
                    f"theory's order; plus FiPy's own error ({REFERENCE_ERROR[field]:.2g}); tighter than the "
                    "erosion issue's 2 % of the initial value, which a 5 % error in lambda_e does not reach", scale))
            else:
                comparisons.append(accuracy_claim(quantity, "Linf", 0.02, "physical scale",
                                                  "figure of the erosion issue: at most 2 % of the initial value",
                                                  scale))
        for quantity, scale in ((f"fines content at {hours:g} h", "initial fines content"),
                                (f"porosity at {hours:g} h", "initial porosity"),
                                (f"concentration at {hours:g} h", "peak FiPy concentration"),
                                (f"head at {hours:g} h", "head range")):
            norm, ci, full = MEASURED[quantity]
            comparisons.append(_baseline(quantity, norm, {"ci": ci, "full": full}, WHERE, scale))
        for field, scale in (("fines content", "initial fines content"), ("porosity", "initial porosity")):
            comparisons.append(accuracy_claim(f"implicit {field} at {hours:g} h", "Linf", 0.02, "physical scale",
                                              "figure of the erosion issue: at most 2 % of the initial value", scale))
            comparisons.append(accuracy_claim(
                f"mode difference over explicit error, {field} at {hours:g} h", "ratio", MODE_DIFFERENCE,
                "consistency", "the implicit and explicit head modes differ (Linf) by at most 10 % of the explicit "
                "run's error against FiPy, the margin the speed issue set for the two modes", "explicit Linf error"))
    return tuple(comparisons)


EROSION_COLUMN = register(
    VerificationCase(
        name="erosion_column_1d",
        title="1D transient seepage erosion with deposition, SPH against FiPy (Sec. 4.5, Figs. 8-10)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=tuple(
            OrderCheck(f"{quantity} at 0.6 h", "Linf", expected=1.0, minimum=0.5,
                       reason="first order expected: Eq. 76 in non-conservative form carries a near-discontinuous "
                              "wetting front; margin 0.5")
            for quantity in ("fines content", "porosity")
        ),
        parameters=parameters,
        paper_section="4.5",
        reference="FiPy finite volumes",
        run_rung=run_rung,
        # lambda_e 5 % low. 5 % high is not caught at the ci rung: SPH at dx = 0.12 m erodes a little less than
        # FiPy (fc 0.7 % of fc0 above it near the top), and a higher lambda_e cancels that (measured: the fc
        # difference halves); 5 % low doubles it (1.7e-2 of fc0 at 0.6 h, against the ladder band of 1.2e-2).
        wrong_input={"erosion_coefficient": 0.95},
        wrong_input_caught_by=("accuracy: fines content at 0.6 h (Linf)", "accuracy: porosity at 0.6 h (Linf)"),
        headline="accuracy: fines content at 0.6 h (Linf)",
        figures=figures,
        tables=tables,
        study=study,
    )
)

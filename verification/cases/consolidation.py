"""One-dimensional consolidation (paper Sec. 4.2, Fig. 5): the coupled SPH column (sph.solvers.coupled) against
Terzaghi's series and a scikit-fem Biot (u-p) solution (reference.biot_fem).

Problem: the shipped case files sph/cases/consolidation_k4_mixture, _k4_solid, _k6_mixture and _k6_solid
(k = 1e-4 and 1e-6 m/s, momentum equation 34 or 36/77): a saturated elastic column 1 m high, E = 2e7 Pa,
nu = 0.33, rho_s = 2000 kg/m^3, phi = 0.36, base fixed and impervious, sides free-slip, 10 kPa on the top
ramped over 0.01 s with every face impervious (stage 1, held to 0.2 s), then the top drained (stage 2);
damping theta = 0.02 (Eq. 86), artificial viscosity alpha = 0.1. The free-slip sides make the column
one-dimensional, so the harness runs it as a 1D line of particles (the 2D case files give the same
profiles, tests/test_coupled.py). Time factor T_v = c_v t / H^2 from the start of stage 2 with
c_v = k / (gamma_w (1/E_oed + phi/K_f)); the series starts from the undrained pressure
p_0 = q (K_f/phi) / (E_oed + K_f/phi).

Levels: full runs the paper's K_f = 2e9 Pa on dx = 0.04, 0.02, 0.01 m for k = 1e-4 m/s and dx = 0.04 m for
k = 1e-6 m/s (whose explicit run, bound by the undrained wave speed, takes 6e7 steps at that spacing); ci
runs K_f = 2.5e8 Pa (K_f/phi = 23 E_oed, the issue asks for at least 20) on dx = 0.04, 0.02 m, and k = 1e-6
m/s at 0.04 m to T_v = 0.05 only. The time step is 0.9 of Eq. 85 (Eq. 83 with the undrained P-wave speed).

Compared, for each run: at the end of stage 1 the pore pressure against p_0 and the largest vertical
effective stress, both over the load; in stage 2 the largest pore-pressure difference from the series
over the load at T_v = 0.005, 0.01 and (the issue's figure, 3 %) at T_v >= 0.05; the degree of
consolidation from the settlement of the surface (extrapolated from the two top layers) against the
series over 0.01 <= T_v <= 1 (issue: 0.02). The FEM is checked against the series at the same times
(issue: 0.5 % of the load). Accuracy claims: the issue's figures, fractions of the load (the degree of
consolidation, which a 5 % error in E moves by 0.039, fails its 0.02); regression baselines: 1.25 times the
measured values.

Every run is made twice: with the paper's explicit head, and with the implicit head of
sph.solvers.coupled_implicit (head and its coupling to the velocity solved together each step, the step 0.9 of
Eq. 83 at the drained wave speed sqrt(E_oed / rho)). The implicit run meets the same figures; its errors
at T_v >= 0.05 and in U may exceed the explicit run's by at most 10 %, and its step count is compared
with the explicit one (full: at most a tenth, the issue's figure; ci: 1.02 x the measured 0.2023).

The k = 1e-4 m/s columns run a third time, implicit with the damping of Eq. 86 stopped at the end of stage 1,
for the order of the scheme itself: the damping's mu_d grows as 1/h and biases the slow settlement, so that
the damped runs' error stops converging below dx = 0.02 m (docs/findings.md F3); undamped, the error at
T_v = 0.1 falls at second order.
"""

import copy
import functools

import numpy as np

import sph
from reference.biot_fem import ConsolidationProblem, solve_consolidation, terzaghi_degree, terzaghi_pressure
from verification.registry import (
    OrderCheck,
    RungOutput,
    VerificationCase,
    accuracy_claim,
    plain_text,
    register,
    regression_baseline,
)

#: Where the regression baselines were measured: the ci values on 2026-12-22 at commit 19ef90a, with the
#: corrected kernel gradient of the momentum pass (docs/decisions.md D68). The full values are older (WHERE); the
#: full level run with D68 (2026-12-22, 4999f06) kept all 56 within their band, two moved down: the pore
#: pressure at T_v = 0.005, k = 1e-4 m/s, 0.020 -> 0.0048 of the load (mixture) and 0.032 -> 0.0052 (solid).
BASELINE_RECORDS = {False: {"date": "2026-12-22", "commit": "19ef90a"},
                    True: {"date": "2026-12-22", "commit": "19ef90a"}}

RUNS = ("consolidation_k4_mixture", "consolidation_k4_solid", "consolidation_k6_mixture", "consolidation_k6_solid")
LADDER = {"ci": [0.04, 0.02], "full": [0.04, 0.02, 0.01]}
FLUID_BULK_MODULUS = {"ci": 2.5e8, "full": 2.0e9}
#: Largest time factor of the k = 1e-6 m/s runs per level (their cost is the wave bound: see the docstring).
#: 0.05 at ci keeps these runs, made twice in the test suite, within the CI's time budget; the largest errors
#: fall at T_v <= 0.05.
SLOW_TIME_FACTOR = {"ci": 0.05, "full": 1.0}
#: Spacings at which the k = 1e-6 m/s runs are made.
SLOW_SPACINGS = (0.04,)
PROFILE_TIME_FACTORS = (0.005, 0.01, 0.05, 0.1, 0.2, 0.5)
COURANT_MARGIN = 0.9
#: Pressure-head modes each run is made in: the paper's explicit head and sph.solvers.coupled_implicit.
MODES = ("explicit", "implicit")
#: Runs with k = 1e-4 m/s made a third time: implicit head, the damping of Eq. 86 stopped at the end of stage 1
#: (docs/decisions.md D32). Eq. 86's mu_d = theta sqrt(E / rho_s) / h grows as 1/h, and on the slow
#: consolidation motion its body force rho mu_d v biases the pore pressure by about 0.1 % of the load at
#: dx = 0.01 m and twice that at 0.005 m, so that with it the error stops converging below dx = 0.02 m (the
#: finding of docs/findings.md F3). Without it the implicit runs converge at second order (L2 at T_v = 0.1, K_f = 2e9 Pa,
#: dx = 0.04 to 0.005 m: 2.4e-3, 6.0e-4, 1.3e-4, 9.4e-6 of the load, mixture). The explicit runs cannot drop
#: it: the fast (undrained) wave that the drainage starts then rings on (1.2 % of the load at T_v >= 0.05 at
#: the ci level), where the implicit head damps it by itself. The comparisons and the figures of the issue
#: stay on the damped runs of both modes, as the paper runs them.
UNDAMPED_PREFIX = "undamped implicit "


def _label(name):
    permeability = {"k4": "k = 1e-4 m/s", "k6": "k = 1e-6 m/s"}[name.split("_")[1]]
    return f"{permeability}, {name.split('_')[2]}"


def parameters(level):
    return {"cases": {name: sph.load_case(sph.case_path(name)).to_dict() for name in RUNS},
            "fluid_bulk_modulus": FLUID_BULK_MODULUS[level], "slow_time_factor": SLOW_TIME_FACTOR[level]}


def _problem(case):
    seepage, skeleton = case["seepage"], case["consolidation"]
    height = case["domain"]["upper"][-1] - case["domain"]["lower"][-1]
    return ConsolidationProblem(height, skeleton["young_modulus"], skeleton["poisson_ratio"], seepage["porosity"],
                                seepage["fluid_bulk_modulus"], seepage["saturated_conductivity"], skeleton["load"],
                                seepage["fluid_density"] * seepage["gravity"])


def _time_factors(largest):
    dense = np.geomspace(1e-3, largest, 25)
    return np.unique(np.concatenate([dense, [t for t in PROFILE_TIME_FACTORS if t <= largest], [largest]]))


def _stable_step(case, spacing, implicit=False):
    """0.9 of Eq. 85 for the saturated column: Eq. 83 with the undrained P-wave speed, and Eq. 84.

    implicit: 0.9 of Eq. 83 at the drained wave speed sqrt(E_oed / rho), the bound of sph.solvers.coupled_implicit.
    """
    seepage, skeleton = case["seepage"], case["consolidation"]
    nu, phi = skeleton["poisson_ratio"], seepage["porosity"]
    modulus = skeleton["young_modulus"] * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    solid = (1 - phi) * skeleton["solid_density"]
    density = solid if skeleton["momentum"] == "solid" else solid + phi * seepage["fluid_density"]
    smoothing = case["domain"]["smoothing_ratio"] * spacing
    if implicit:
        return COURANT_MARGIN * 0.2 * smoothing / np.sqrt(modulus / density)
    speed = np.sqrt((modulus + seepage["fluid_bulk_modulus"] / phi) / density)
    unit_weight = seepage["fluid_density"] * seepage["gravity"]
    fluid = 0.1 * phi * unit_weight * smoothing**2 / (seepage["fluid_bulk_modulus"] * seepage["saturated_conductivity"])
    return COURANT_MARGIN * min(0.2 * smoothing / speed, fluid)


def _reference_key(problem, largest):
    """The hashable key of :func:`_reference`: the problem's fields and the largest time factor."""
    return (problem.height, problem.young_modulus, problem.poisson_ratio, problem.porosity,
            problem.fluid_bulk_modulus, problem.permeability, problem.load, problem.unit_weight, largest)


@functools.lru_cache(maxsize=8)
def _reference(key):
    """FEM (Richardson in time, 400 elements) at the time factors of ``key`` = (problem fields..., largest T_v)."""
    *fields, largest = key
    problem = ConsolidationProblem(*fields)
    factors = _time_factors(largest)
    return factors, solve_consolidation(problem, problem.time_of(factors), elements=400, steps_per_output=100)


def _run(name, data, spacing, sph_scaling, largest, implicit=False, damped_drainage=True):
    """The SPH run of case ``name`` as a 1D line at ``spacing`` (m); ``damped_drainage`` False stops the damping
    of Eq. 86 at the end of stage 1 (see UNDAMPED_PREFIX)."""
    case = copy.deepcopy(data["cases"][name])
    height = case["domain"]["upper"][-1]
    case["domain"].update(dimension=1, lower=[case["domain"]["lower"][-1]], upper=[height], spacing=spacing)
    case["consolidation"]["boundaries"] = {"bottom": "fixed", "top": "traction"}
    case["seepage"]["fluid_bulk_modulus"] = data["fluid_bulk_modulus"]
    case["time"]["progress"] = False
    problem = _problem(case)  # the reference sees the unperturbed parameters
    for key, factor in sph_scaling.items():
        section = "consolidation" if key in case["consolidation"] else "seepage"
        case[section][key] *= factor
    stage = case["consolidation"]["undrained_duration"]
    ramp = case["consolidation"]["ramp_duration"]
    if not damped_drainage:
        case["consolidation"]["damping_duration"] = stage
    factors = _time_factors(largest)
    time_step = _stable_step(case, spacing, implicit)
    times = [0.0, ramp, stage] + list(stage + problem.time_of(factors))
    case["time"].update(time_step=time_step, output_times=times, end_time=times[-1],
                        integration="implicit" if implicit else "explicit")
    result = sph.run(sph.load_case(case))
    return problem, factors, result


def _errors(name, problem, factors, result, reference):
    label = _label(name)
    load = problem.load
    p0 = problem.undrained_pressure
    errors, arrays, extra = {}, {}, {}
    elevation = result.positions(0)[:, 0]
    depth = (problem.height - elevation) / problem.height
    stage_index = 2
    errors[f"stage 1 pore pressure, {label}"] = {
        "Linf": float(np.max(np.abs(result.field("pore_pressure", stage_index) - p0)) / load)}
    errors[f"stage 1 effective stress, {label}"] = {
        "Linf": float(np.max(np.abs(result.field("effective_stress_zz", stage_index))) / load)}
    stage_time = result.times[stage_index]
    actual = (np.asarray(result.times[3:]) - stage_time) * problem.consolidation_coefficient / problem.height**2
    surface = np.asarray(result.attrs["surface_displacement"])
    degree = (surface[stage_index] - surface[3:]) / problem.consolidation_settlement
    late = 0.0
    for k, factor in enumerate(actual):
        pressure = result.field("pore_pressure", 3 + k)
        series = terzaghi_pressure(depth, factor, p0, terms=400)
        error = float(np.max(np.abs(pressure - series)) / load)
        nominal = factors[k]
        for wanted in PROFILE_TIME_FACTORS:
            if np.isclose(nominal, wanted):
                tag = f"{wanted:g}"
                arrays[f"pressure_{tag}"] = pressure / load
                arrays[f"series_{tag}"] = series / load
                if wanted < 0.05:
                    errors[f"pore pressure at T_v = {tag}, {label}"] = {"Linf": error}
                else:
                    late = max(late, error)
                if np.isclose(wanted, 0.1) or np.isclose(wanted, 0.5):
                    errors[f"pore pressure at T_v = {tag}, {label}"] = {
                        "Linf": error, "L2": float(np.sqrt(np.mean((pressure - series) ** 2)) / load)}
    errors[f"pore pressure, T_v >= 0.05, {label}"] = {"Linf": late}
    window = (factors >= 0.01 - 1e-12) & (factors <= 1.0 + 1e-12)
    errors[f"degree of consolidation, {label}"] = {
        "Linf": float(np.max(np.abs(degree[window] - terzaghi_degree(actual[window]))))}
    reference_factors, fem = reference
    fem_late = 0.0
    for k, factor in enumerate(reference_factors):
        series = terzaghi_pressure((problem.height - fem.elevations) / problem.height, factor, p0, terms=400)
        error = float(np.max(np.abs(fem.pressure[k] - series)) / load)
        if factor >= 0.005 - 1e-12:
            fem_late = max(fem_late, error)
    errors[f"FEM pore pressure, T_v >= 0.005, {label}"] = {"Linf": fem_late}
    errors[f"FEM degree of consolidation, {label}"] = {
        "Linf": float(np.max(np.abs(fem.degree - terzaghi_degree(reference_factors))))}
    arrays["elevation"] = elevation
    arrays["time_factor"] = actual
    arrays["degree"] = degree
    arrays["series_degree"] = terzaghi_degree(actual)
    arrays["fem_time_factor"] = reference_factors
    arrays["fem_degree"] = fem.degree
    arrays["fem_elevation"] = fem.elevations
    for wanted in PROFILE_TIME_FACTORS:
        matches = np.flatnonzero(np.isclose(reference_factors, wanted))
        if matches.size:
            arrays[f"fem_{wanted:g}"] = fem.pressure[matches[0]] / load
    extra.update(steps=int(result.attrs["steps"]), wall_time_s=float(result.attrs["wall_time_s"]),
                 time_step_s=float(result.case["time"]["time_step"]), particles=int(result.attrs["particles"]),
                 stage_1_pore_pressure_min=float(result.field("pore_pressure", stage_index).min()),
                 stage_1_pore_pressure_max=float(result.field("pore_pressure", stage_index).max()),
                 undrained_pressure=p0)
    return errors, arrays, extra


def run_rung(spacing, data, sph_scaling):
    errors, arrays, extra = {}, {}, {}
    for name in RUNS:
        slow = name.split("_")[1] == "k6"
        if slow and not any(np.isclose(spacing, s) for s in SLOW_SPACINGS):
            continue
        largest = data["slow_time_factor"] if slow else 1.0
        tag = name.replace("consolidation_", "")
        for mode in MODES:
            problem, factors, result = _run(name, data, spacing, sph_scaling, largest, mode == "implicit")
            run_errors, run_arrays, run_extra = _errors(name, problem, factors, result,
                                                        _reference(_reference_key(problem, largest)))
            prefix = "" if mode == "explicit" else "implicit "
            if mode == "implicit":
                run_errors = {key: value for key, value in run_errors.items() if not key.startswith("FEM")}
            errors.update({f"{prefix}{key}": value for key, value in run_errors.items()})
            tag_mode = tag if mode == "explicit" else f"{tag}_implicit"
            arrays.update({f"{tag_mode}_{key}": value for key, value in run_arrays.items()})
            extra.update({f"{tag_mode}_{key}": value for key, value in run_extra.items()})
        label = _label(name)
        if not slow:
            problem, factors, result = _run(name, data, spacing, sph_scaling, largest, True, damped_drainage=False)
            run_errors, _, run_extra = _errors(name, problem, factors, result,
                                               _reference(_reference_key(problem, largest)))
            for quantity in (f"pore pressure at T_v = 0.1, {label}", f"pore pressure, T_v >= 0.05, {label}"):
                errors[UNDAMPED_PREFIX + quantity] = run_errors[quantity]
            extra.update({f"{tag}_undamped_{field}": run_extra[field] for field in ("steps", "wall_time_s")})
        for prefix in ("pore pressure, T_v >= 0.05", "degree of consolidation"):
            explicit_error = errors[f"{prefix}, {label}"]["Linf"]
            errors[f"implicit excess error, {prefix}, {label}"] = {
                "relative": (errors[f"implicit {prefix}, {label}"]["Linf"] - explicit_error) / explicit_error}
        errors[f"implicit steps over explicit steps, {label}"] = {
            "ratio": extra[f"{tag}_implicit_steps"] / extra[f"{tag}_steps"]}
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    out = []
    for permeability, rung in (("k4", len(spacings) - 1), ("k6", 0)):
        label = {"k4": "k = 1e-4 m/s", "k6": "k = 1e-6 m/s"}[permeability]
        # one figure per head mode, so that each legend stays readable; the FEM lies on the series (1.7e-5)
        for mode, suffix in (("explicit", ""), ("implicit", "_implicit")):
            series = []
            for wanted in PROFILE_TIME_FACTORS:
                for momentum in ("mixture", "solid"):
                    tag = f"{permeability}_{momentum}"
                    key = f"{tag}{suffix}_pressure_{wanted:g}"
                    if key not in rungs[rung].arrays:
                        continue
                    series.append({"label": f"SPH {momentum}, T_v = {wanted:g}", "x": f"rung{rung}/{key}",
                                   "y": f"rung{rung}/{tag}{suffix}_elevation", "style": "sph"})
                    if momentum == "mixture":
                        series.append({"label": f"series, T_v = {wanted:g}",
                                       "x": f"rung{rung}/{tag}_series_{wanted:g}",
                                       "y": f"rung{rung}/{tag}_elevation", "style": "reference"})
            if series:
                out.append({"kind": "overlay", "title": f"Excess pore pressure, {mode} head, {label}, "
                                                        f"dx = {spacings[rung]:g} m (paper Fig. 5a/c)",
                            "xlabel": "excess pore pressure / load (-)", "ylabel": "elevation z (m)",
                            "series": series})
        series = []
        for momentum in ("mixture", "solid"):
            tag = f"{permeability}_{momentum}"
            if f"{tag}_time_factor" not in rungs[rung].arrays:
                continue
            series.append({"label": f"SPH {momentum}", "x": f"rung{rung}/{tag}_time_factor",
                           "y": f"rung{rung}/{tag}_degree", "style": "sph"})
            if f"{tag}_implicit_degree" in rungs[rung].arrays:
                series.append({"label": f"SPH implicit {momentum}", "x": f"rung{rung}/{tag}_implicit_time_factor",
                               "y": f"rung{rung}/{tag}_implicit_degree", "style": "sph"})
            if momentum == "mixture":
                series.append({"label": "series", "x": f"rung{rung}/{tag}_time_factor",
                               "y": f"rung{rung}/{tag}_series_degree", "style": "reference"})
                series.append({"label": "FEM", "x": f"rung{rung}/{tag}_fem_time_factor",
                               "y": f"rung{rung}/{tag}_fem_degree", "style": "reference"})
        if series:
            out.append({"kind": "overlay", "title": f"Degree of consolidation, {label} (paper Fig. 5b/d)",
                        "xlabel": "time factor T_v (-)", "ylabel": "U (-)", "logx": True, "series": series})
    return out


def tables(rungs, spacings):
    rows = []
    for rung, spacing in zip(rungs, spacings):
        for name in RUNS:
            label = _label(name)
            for mode in MODES:
                tag = name.replace("consolidation_", "") + ("" if mode == "explicit" else "_implicit")
                if f"{tag}_steps" not in rung.extra:
                    continue
                prefix = "" if mode == "explicit" else "implicit "
                rows.append([label, mode, spacing, rung.extra[f"{tag}_time_step_s"], rung.extra[f"{tag}_steps"],
                             rung.extra[f"{tag}_wall_time_s"],
                             rung.errors[f"{prefix}stage 1 pore pressure, {label}"]["Linf"],
                             rung.errors[f"{prefix}pore pressure, T_v >= 0.05, {label}"]["Linf"],
                             rung.errors[f"{prefix}degree of consolidation, {label}"]["Linf"],
                             rung.extra[f"{tag}_stage_1_pore_pressure_min"],
                             rung.extra[f"{tag}_stage_1_pore_pressure_max"], rung.extra[f"{tag}_undrained_pressure"]])
    return [{"title": "Explicit (Eqs. 83-85 step) and implicit (sph.solvers.coupled_implicit, drained wave bound) head side by "
                      "side: time step, steps, wall time, errors against Terzaghi's series (Linf over the load; U "
                      "absolute), pore pressure at the end of stage 1",
             "columns": ["run", "mode", "dx (m)", "dt (s)", "steps", "wall time (s)", "stage 1 p vs p_0",
                         "p, T_v >= 0.05", "U", "stage 1 p min (Pa)", "stage 1 p max (Pa)", "undrained p_0 (Pa)"],
             "rows": rows}]


ISSUE = {"stage 1 pore pressure": 0.02, "stage 1 effective stress": 0.05, "pore pressure, T_v >= 0.05": 0.03,
         "degree of consolidation": 0.02, "FEM pore pressure, T_v >= 0.005": 0.005}
ISSUE_SOURCE = {"stage 1 pore pressure": "issue figure: within 2 % (of p_0 here; 10 kPa at the full level)",
                "stage 1 effective stress": "issue figure: below 0.5 kPa = 5 % of the load",
                "pore pressure, T_v >= 0.05": "issue figure: 3 % of the load",
                "degree of consolidation": "issue figure: 0.02",
                "FEM pore pressure, T_v >= 0.005": "issue figure: 0.5 % of the load"}
WHERE = {"ci": "K_f = 2.5e8 Pa, dx = 0.02 m (k = 1e-6: 0.04 m, T_v <= 0.05)",
         "full": "K_f = 2e9 Pa, dx = 0.01 m (k = 1e-6: 0.04 m), measured before D68: the mixture form's on "
                 "2026-12-18 (e52ca0c), the solid form's on 2026-12-20 (dab066b); all within the band with D68 "
                 "(2026-12-22, 4999f06)"}
#: Measured (quantity prefix, run) -> (ci, full): the finest rung for k = 1e-4, 0.04 m for 1e-6; ci with the
#: corrected kernel gradient of D68 (2026-12-22), full before it (WHERE). D68 moved the ci values by up to
#: 2.1 x (the implicit stage-1 pore pressure of k = 1e-6 m/s, solid: 4.1e-6 -> 8.6e-6 of the load) and the
#: stage-1 pore pressures of k = 1e-6 m/s by 1.33-1.36 x; the accuracy claims hold.
MEASURED = {
    ("stage 1 pore pressure", "consolidation_k4_mixture"): (1.2621e-04, 2.9551e-05),
    ("stage 1 effective stress", "consolidation_k4_mixture"): (4.1054e-02, 5.3352e-03),
    ("pore pressure, T_v >= 0.05", "consolidation_k4_mixture"): (1.1362e-03, 2.5028e-03),
    ("degree of consolidation", "consolidation_k4_mixture"): (1.1008e-03, 8.4947e-04),
    ("FEM pore pressure, T_v >= 0.005", "consolidation_k4_mixture"): (1.6227e-05, 1.6829e-05),
    ("pore pressure at T_v = 0.005", "consolidation_k4_mixture"): (3.8691e-02, 2.0060e-02),
    ("pore pressure at T_v = 0.01", "consolidation_k4_mixture"): (9.1043e-03, 8.3298e-03),
    ("stage 1 pore pressure", "consolidation_k4_solid"): (3.1047e-04, 2.8896e-05),
    ("stage 1 effective stress", "consolidation_k4_solid"): (4.1094e-02, 5.3345e-03),
    ("pore pressure, T_v >= 0.05", "consolidation_k4_solid"): (1.5643e-03, 2.0604e-03),
    ("degree of consolidation", "consolidation_k4_solid"): (2.2172e-03, 8.3423e-04),
    ("FEM pore pressure, T_v >= 0.005", "consolidation_k4_solid"): (1.6227e-05, 1.6829e-05),
    ("pore pressure at T_v = 0.005", "consolidation_k4_solid"): (1.0807e-01, 3.2424e-02),
    ("pore pressure at T_v = 0.01", "consolidation_k4_solid"): (1.2326e-02, 1.7232e-02),
    ("stage 1 pore pressure", "consolidation_k6_mixture"): (4.4845e-03, 1.1957e-03),
    ("stage 1 effective stress", "consolidation_k6_mixture"): (4.0918e-02, 5.3124e-03),
    ("pore pressure, T_v >= 0.05", "consolidation_k6_mixture"): (5.8012e-03, 6.2307e-03),
    ("degree of consolidation", "consolidation_k6_mixture"): (3.1239e-03, 3.4979e-03),
    ("FEM pore pressure, T_v >= 0.005", "consolidation_k6_mixture"): (1.6210e-05, 1.6829e-05),
    ("pore pressure at T_v = 0.005", "consolidation_k6_mixture"): (5.6427e-02, 6.1050e-02),
    ("pore pressure at T_v = 0.01", "consolidation_k6_mixture"): (2.8015e-02, 3.0186e-02),
    ("stage 1 pore pressure", "consolidation_k6_solid"): (7.9933e-03, 1.3244e-03),
    ("stage 1 effective stress", "consolidation_k6_solid"): (4.0908e-02, 5.3131e-03),
    ("pore pressure, T_v >= 0.05", "consolidation_k6_solid"): (6.4486e-03, 6.9281e-03),
    ("degree of consolidation", "consolidation_k6_solid"): (5.2110e-03, 5.4827e-03),
    ("FEM pore pressure, T_v >= 0.005", "consolidation_k6_solid"): (1.6210e-05, 1.6829e-05),
    ("pore pressure at T_v = 0.005", "consolidation_k6_solid"): (5.4320e-02, 5.8302e-02),
    ("pore pressure at T_v = 0.01", "consolidation_k6_solid"): (2.8264e-02, 3.0319e-02),
    # the implicit head (sph.solvers.coupled_implicit), measured on 2026-12-18 with its storage rescaling (docs/decisions.md
    # D23)
    ("implicit stage 1 pore pressure", "consolidation_k4_mixture"): (6.6011e-05, 1.7431e-05),
    ("implicit stage 1 effective stress", "consolidation_k4_mixture"): (4.0991e-02, 5.3230e-03),
    ("implicit pore pressure, T_v >= 0.05", "consolidation_k4_mixture"): (1.1823e-03, 2.4967e-03),
    ("implicit degree of consolidation", "consolidation_k4_mixture"): (1.0476e-03, 8.4310e-04),
    ("implicit pore pressure at T_v = 0.005", "consolidation_k4_mixture"): (2.3867e-02, 5.0432e-03),
    ("implicit pore pressure at T_v = 0.01", "consolidation_k4_mixture"): (7.8246e-03, 3.0138e-03),
    ("implicit stage 1 pore pressure", "consolidation_k4_solid"): (5.1303e-05, 1.3573e-05),
    ("implicit stage 1 effective stress", "consolidation_k4_solid"): (4.0977e-02, 5.3192e-03),
    ("implicit pore pressure, T_v >= 0.05", "consolidation_k4_solid"): (1.5672e-03, 2.0543e-03),
    ("implicit degree of consolidation", "consolidation_k4_solid"): (1.8866e-03, 7.7937e-04),
    ("implicit pore pressure at T_v = 0.005", "consolidation_k4_solid"): (6.3963e-02, 6.1505e-03),
    ("implicit pore pressure at T_v = 0.01", "consolidation_k4_solid"): (8.7852e-03, 3.6185e-03),
    ("implicit stage 1 pore pressure", "consolidation_k6_mixture"): (6.8755e-06, 3.5761e-07),
    ("implicit stage 1 effective stress", "consolidation_k6_mixture"): (4.0929e-02, 5.3060e-03),
    ("implicit pore pressure, T_v >= 0.05", "consolidation_k6_mixture"): (5.8020e-03, 6.2315e-03),
    ("implicit degree of consolidation", "consolidation_k6_mixture"): (3.2567e-03, 3.4940e-03),
    ("implicit pore pressure at T_v = 0.005", "consolidation_k6_mixture"): (5.6436e-02, 6.1061e-02),
    ("implicit pore pressure at T_v = 0.01", "consolidation_k6_mixture"): (2.8019e-02, 3.0190e-02),
    ("implicit stage 1 pore pressure", "consolidation_k6_solid"): (8.5937e-06, 2.5226e-07),
    ("implicit stage 1 effective stress", "consolidation_k6_solid"): (4.0928e-02, 5.3059e-03),
    ("implicit pore pressure, T_v >= 0.05", "consolidation_k6_solid"): (6.4494e-03, 6.9290e-03),
    ("implicit degree of consolidation", "consolidation_k6_solid"): (5.4429e-03, 5.4786e-03),
    ("implicit pore pressure at T_v = 0.005", "consolidation_k6_solid"): (5.4329e-02, 5.8312e-02),
    ("implicit pore pressure at T_v = 0.01", "consolidation_k6_solid"): (2.8268e-02, 3.0324e-02),
}


#: Implicit steps over explicit steps, measured on 2026-12-15 (ci, full): deterministic, the ratio of the
#: two stable steps (Eq. 83 at the drained wave speed over Eqs. 83-85).
MEASURED_STEP_RATIO = {
    "consolidation_k4_mixture": (0.2023, 0.0154),
    "consolidation_k4_solid": (0.2023, 0.0175),
    "consolidation_k6_mixture": (0.2023, 0.0728),
    "consolidation_k6_solid": (0.2023, 0.0728),
}
#: The implicit run's error may exceed the explicit run's by this fraction (the issue asks for the same accuracy
#: figures; 10 % is the margin of the Sec. 4.3 comparison of the two modes).
EXCESS_ERROR = 0.1


def _comparisons():
    comparisons = []
    for name in RUNS:
        label = _label(name)
        rung = 0 if name.split("_")[1] == "k6" else -1
        for mode in MODES:
            head = "" if mode == "explicit" else "implicit "
            for prefix, figure in ISSUE.items():
                if mode == "implicit" and prefix.startswith("FEM"):
                    continue
                comparisons.append(accuracy_claim(f"{head}{prefix}, {label}", "Linf", figure, "physical scale",
                                                  ISSUE_SOURCE[prefix],
                                                  "load (10 kPa)" if "degree" not in prefix else "-", rung))
            for prefix in list(ISSUE) + ["pore pressure at T_v = 0.005", "pore pressure at T_v = 0.01"]:
                if (head + prefix, name) in MEASURED:
                    ci, full = MEASURED[(head + prefix, name)]
                    comparisons.append(regression_baseline(
                        f"{head}{prefix}, {label}", "Linf", {"ci": ci, "full": full}, WHERE,
                        "load (10 kPa)" if "degree" not in prefix else "-", rung,
                        **BASELINE_RECORDS[name.endswith("solid")]))
        for prefix in ("pore pressure, T_v >= 0.05", "degree of consolidation"):
            comparisons.append(accuracy_claim(
                f"implicit excess error, {prefix}, {label}", "relative", EXCESS_ERROR, "consistency",
                "the implicit run's error within 10 % of the explicit run's (negative when smaller)",
                "explicit Linf error", rung))
        if name in MEASURED_STEP_RATIO:
            ci, full = MEASURED_STEP_RATIO[name]
            comparisons.append(regression_baseline(f"implicit steps over explicit steps, {label}", "ratio",
                                                   {"ci": ci, "full": full}, WHERE, "explicit steps", rung,
                                                   date="2026-12-15", commit="e1cac3e"))
    return tuple(comparisons)


#: A 5 % error in E changes c_v by 5 %: the degree of consolidation then misses the issue's 0.02 (by 0.039 at
#: k = 1e-4 m/s, ci), and the pore-pressure error stops converging on the ladder.
CAUGHT_BY = tuple(f"accuracy: {head}degree of consolidation, k = 1e-4 m/s, {form} (Linf)"
                  for head in ("", "implicit ") for form in ("mixture", "solid")) + tuple(
    f"order: {head}pore pressure at T_v = 0.1, k = 1e-4 m/s, {form} (L2)"
    for head in ("", "implicit ", "undamped implicit ") for form in ("mixture", "solid"))

CONSOLIDATION = register(
    VerificationCase(
        name="consolidation",
        title="One-dimensional consolidation, SPH against Terzaghi and a Biot FEM (Sec. 4.2, Fig. 5)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=tuple(
            OrderCheck(f"{head}pore pressure at T_v = 0.1, k = 1e-4 m/s, {momentum}", "L2", expected=1.0, minimum=0.5,
                       reason="first order expected (the kinematics at the loaded face use a one-sided support; the "
                              "drainage starts with a jump); margin 0.5. Measured on 2026-12-20 (docs/findings.md "
                              "F3): at ci 2.24 and 2.28 (mixture, explicit and implicit), 2.33 and 2.32 (solid; "
                              "0.54 before its drag and buoyancy gradients became raw sums); at full 0.36 and 0.39 "
                              "(mixture: the error rises from dx = 0.02 to 0.01 m), 0.68 and 0.71 (solid). The "
                              "damping of Eq. 86, whose mu_d grows as 1/h, biases the slow settlement more at each "
                              "finer spacing: the full level fails the mixture's checks, a finding of the paper's "
                              "scheme (docs/findings.md F3); the undamped implicit runs below converge at second order")
            for momentum in ("mixture", "solid") for head in ("", "implicit "))
        + tuple(
            OrderCheck(f"{UNDAMPED_PREFIX}pore pressure at T_v = 0.1, k = 1e-4 m/s, {momentum}", "L2", expected=2.0,
                       minimum=1.5,
                       reason="second order measured without the damping in stage 2 (docs/decisions.md D32): "
                              "K_f = 2e9 Pa, dx = 0.04/0.02/0.01/0.005 m, 1.98/2.27/3.7 (mixture) and "
                              "1.87/2.08/3.6 (solid) per halving, fitted over the full ladder 2.13 and 1.98; ci 2.07 "
                              "and 1.95; margin 0.5. Before the drag and buoyancy "
                              "gradients of Eq. 77 were left unrenormalised, the solid form stalled at 0.4 % of "
                              "the load (order 0.15 from 0.02 to 0.01 m)")
            for momentum in ("mixture", "solid")),
        parameters=parameters,
        paper_section="4.2",
        reference="Terzaghi series; scikit-fem Biot u-p FEM",
        run_rung=run_rung,
        wrong_input={"young_modulus": 1.05},
        wrong_input_caught_by=CAUGHT_BY,
        headline="accuracy: pore pressure, T_v >= 0.05, k = 1e-4 m/s, mixture (Linf)",
        figures=figures,
        tables=tables,
    )
)

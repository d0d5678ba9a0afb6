"""Erosion, deposition and fines transport in a deforming column: the coupled solver with its erosion fields
(sph.solvers.coupled_erosion, implicit head) against the rigid-soil finite-volume solution of FiPy
(reference.erosion_fv).

Why: coupled_erosion checks the erosion laws inside the coupled step under uniform flow, where neither the
transport of the fluidised fines, nor deposition, nor the change of k_sat matters. Here all of them do: clear
water enters at the top and carries the eroded fines down, they deposit again on the way, and Eq. 94 lowers
k_sat where they clog, so the head redistributes. Not in the paper.

Problem: a column 0.05 m high, saturated (Gardner, g_a = 1 1/m), porosity 0.34, fines content 0.2,
K_f = 2e8 Pa, its own weight on, both faces held at h = 0.02 m, so water seeps down at i = 1 through
k_sat0 = 2e-3 m/s. Erosion law 1, lambda_e = 30 1/m, f_c_inf = 0.05; deposition law 1, lambda_d = 30 1/m;
Eq. 94 with n_r = 3, k_r = 0.005 m^3/kg, k_a = 0.5; mixture balance "volume"; the limited transport scheme
(FiPy's van Leer counterpart). In 4 s the water crosses half the column and a fifth of the erodible fines go.
The skeleton (E = 1e7 Pa, nu = 0.3, rho_s = 2650 kg/m^3, mixture momentum, damping 0.02, artificial viscosity
0.1) starts in equilibrium with the flow, its load and its weight (K0 laterally); it moves at most 6e-7 m
(recorded per rung), so the rigid-soil reference holds to that order. The inertial terms of Eqs. 79-80 are off: the reference has none,
and at this k they are near the instability of docs/findings.md F5.

Only the implicit head runs: the explicit step (Eq. 84 at k = 2e-3 m/s, K_f = 2e8 Pa) would be 3.5e-8 s at
dx = 5 mm, 1.1e8 steps to 4 s. The explicit head's erosion coupling is compared in coupled_erosion.

Reference: FiPy finite volumes, 100 cells, backward Euler with steps up to 0.02 and 0.01 s (ci) or 0.01 and
0.005 s (full), ramped from 1e-4 s, Richardson-extrapolated in time; van Leer fines transport, the mixed-form
head. Its own error is given in REFERENCE_ERROR: at most 6 % (ci) and 5 % (full) of the smallest SPH error
compared, the concentration's; below 1 % for the other fields. (Without the extrapolation, backward Euler at
0.01 s is 5e-4 off in C, 40 % of the SPH error at 1.25 mm.) The reference verifies itself in
tests/test_erosion_fv.py.

Compared at 2 s and 4 s: concentration, fines content, porosity and pressure head at every soil particle
(FiPy interpolated linearly), Linf. Accuracy claims: the head and the fines content at 4 s within the band the
ladder supports at the order check's minimum plus FiPy's own error; regression baselines: 1.25 times the value
measured at the finest rung of each level.
Order checks: the head, expected 2 (smooth; Eq. 73 on a lattice), the fines content, expected 1 (the limited
scheme falls to first order at the inflow face and the concentration front). Wrong input: lambda_e 5 % high
on the SPH side.
"""

import functools
import time

import numpy as np

from reference.erosion_fv import ErosionColumnProblem, solve_erosion_column
from sph.core.boundaries import FaceCondition
from sph.models.hydraulics import HydraulicModel
from sph.solvers.coupled import CoupledColumn, Skeleton
from sph.solvers.erosion_settings import ErosionSettings
from verification.metrics import error_norms
from verification.registry import (OrderCheck, RungOutput, VerificationCase, ladder_claim, plain_text, register,
                                   regression_baseline)

#: The regression baselines of this module: measured on 2026-12-18, recorded by commit 8943009.
_baseline = functools.partial(regression_baseline, date="2026-12-18", commit="8943009")

LADDER = {"ci": [0.005, 0.0025], "full": [0.005, 0.0025, 0.00125]}
COMPARED_TIMES = (2.0, 4.0)  # s
FIELDS = ("concentration", "fines_content", "porosity", "head")
COURANT_MARGIN = 0.9
REFERENCE_CELLS = 100
#: Largest backward Euler steps (s) of the two FiPy runs extrapolated in time, per level.
REFERENCE_STEPS = {"ci": (0.02, 0.01), "full": (0.01, 0.005)}


def parameters(level):
    return {"reference_steps": REFERENCE_STEPS[level],
        "height": 0.05, "smoothing_ratio": 1.3, "head": 0.02, "saturated_conductivity": 2.0e-3, "porosity": 0.34,
        "initial_fines": 0.2, "fluid_bulk_modulus": 2.0e8, "young_modulus": 1.0e7, "poisson_ratio": 0.3,
        "solid_density": 2650.0, "damping": 0.02, "artificial_viscosity": 0.1, "erosion_coefficient": 30.0,
        "ultimate_fines": 0.05, "deposition_coefficient": 30.0, "permeability_exponent": 3.0,
        "clogging_coefficient": 0.005, "residual_permeability": 0.5, "fluid_density": 1000.0, "gravity": 9.81,
    }


def _column(data, spacing, scaling):
    height, head = data["height"], data["head"]
    phi = data["porosity"]
    nu = data["poisson_ratio"]
    unit_weight = data["fluid_density"] * data["gravity"]
    skeleton = Skeleton(data["young_modulus"], nu, data["solid_density"], load=unit_weight * head,
                        damping=data["damping"], viscosity_alpha=data["artificial_viscosity"], self_weight=True,
                        inertial_seepage=False)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, data["saturated_conductivity"])
    settings = ErosionSettings(
        erosion_law="law1", erosion_coefficient=data["erosion_coefficient"] * scaling.get("erosion_coefficient", 1.0),
        ultimate_fines="constant", ultimate_parameters=(data["ultimate_fines"],), deposition_law="law1",
        deposition_coefficient=data["deposition_coefficient"], permeability="modified_kozeny_carman",
        permeability_exponent=data["permeability_exponent"], clogging_coefficient=data["clogging_coefficient"],
        residual_permeability=data["residual_permeability"], solid_density=data["solid_density"],
        water_density=data["fluid_density"], scheme="limited", inflow_concentration={"top": 0.0})
    faces = {"top": FaceCondition("head", head), "bottom": FaceCondition("head", head)}
    density = (1.0 - phi) * data["solid_density"] + phi * data["fluid_density"]

    def stress(points):
        # h is uniform, so sigma'_zz = -q - g rho_t (L - z) + gamma_w h = -g rho_t (L - z); K0 laterally
        vertical = -data["gravity"] * density * (height - points[:, 0])
        values = np.zeros((points.shape[0], 3, 3))
        values[:, 1, 1] = values[:, 2, 2] = nu / (1.0 - nu) * vertical
        values[:, 0, 0] = vertical
        return values

    return CoupledColumn([0.0], [height], spacing, data["smoothing_ratio"] * spacing, skeleton, model, phi,
                         data["fluid_bulk_modulus"], {"top": "traction", "bottom": "fixed"}, faces, faces, 0.0,
                         initial_head=lambda points: np.full(points.shape[0], head), initial_stress=stress,
                         erosion=settings, initial_fines=data["initial_fines"], fluid_density=data["fluid_density"],
                         gravity=data["gravity"])


def _problem(data):
    return ErosionColumnProblem(
        height=data["height"], initial_fines=data["initial_fines"], initial_porosity=data["porosity"],
        fluid_bulk_modulus=data["fluid_bulk_modulus"], top_kind="head", top_head=data["head"], bottom_kind="head",
        bottom_head=data["head"], top_concentration=0.0, retention="gardner", retention_a=1.0, retention_n=2.0,
        saturation_min=0.0, saturation_max=1.0, saturated_conductivity_model="modified_kozeny_carman",
        saturated_conductivity=data["saturated_conductivity"], kozeny_exponent=data["permeability_exponent"],
        kozeny_ka=data["residual_permeability"], kozeny_kr=data["clogging_coefficient"], erosion_law="law1",
        erosion_coefficient=data["erosion_coefficient"], ultimate_fines=data["ultimate_fines"],
        critical_gradient=0.0, gate_saturation=0.0, deposition_law="law1",
        deposition_coefficient=data["deposition_coefficient"], grain_density=data["solid_density"],
        water_density=data["fluid_density"], gravity=data["gravity"],
        initial_head=lambda z: np.full_like(z, data["head"]))


@functools.lru_cache(maxsize=2)
def _reference(key):
    data = dict(key)
    coarse, fine = (solve_erosion_column(_problem(data), REFERENCE_CELLS, [0.0, *COMPARED_TIMES], time_step=step,
                                         first_time_step=1.0e-4) for step in data["reference_steps"])
    # Richardson in time (backward Euler): 2 u(dt / 2) - u(dt), per field, (times, cells)
    return fine.centres, {name: 2.0 * getattr(fine, name) - getattr(coarse, name) for name in FIELDS}


def reference(data):
    """(cell centres (m), {field: (len(COMPARED_TIMES) + 1, cells)}) of FiPy, extrapolated in time."""
    return _reference(tuple(sorted(data.items())))


def run_rung(spacing, data, sph_scaling):
    centres, solution = reference(data)
    column = _column(data, spacing, sph_scaling)
    bound = COURANT_MARGIN * column.stable_time_step(implicit_head=True)
    unit = COMPARED_TIMES[0]
    time_step = unit / np.ceil(unit / bound)
    steps = [0] + [int(round(t / time_step)) for t in COMPARED_TIMES]
    started = time.perf_counter()
    snapshots = [snapshot for _, snapshot in column.iterate(time_step, steps, implicit_head=True)]
    wall = time.perf_counter() - started
    order = np.argsort(column.initial_positions[:, 0])
    z = column.initial_positions[order, 0]
    errors, arrays = {}, {"z": z, "fipy_z": centres}
    for index, wanted in enumerate(COMPARED_TIMES, start=1):
        for name in FIELDS:
            computed = snapshots[index][name][order]
            exact = np.interp(z, centres, solution[name][index])
            errors[f"{name} at {wanted:g} s"] = {"Linf": error_norms(computed, exact, 1.0)["Linf"]}
            arrays[f"sph_{name}_{wanted:g}"] = computed
            arrays[f"fipy_{name}_{wanted:g}"] = solution[name][index]
    extra = {"steps": int(steps[-1]), "wall_time_s": wall, "time_step_s": float(time_step),
             "largest_displacement_m": float(np.max(np.abs(snapshots[-1]["displacement_z"]))),
             "particles": int(z.size), "factorisations": int(column._implicit.factorisations)}
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    profiles = []
    for name, label in (("concentration", "concentration C (-)"), ("fines_content", "fines content (-)"),
                        ("head", "pressure head h (m)")):
        series = []
        for wanted in COMPARED_TIMES:
            series.append({"label": f"SPH {wanted:g} s", "x": f"rung{finest}/z",
                           "y": f"rung{finest}/sph_{name}_{wanted:g}", "style": "sph"})
            series.append({"label": f"FiPy {wanted:g} s", "x": f"rung{finest}/fipy_z",
                           "y": f"rung{finest}/fipy_{name}_{wanted:g}", "style": "reference"})
        profiles.append({"kind": "overlay", "title": f"{label.split(' (')[0].capitalize()} along the column, "
                                                     f"coupled SPH (dx = {spacings[finest]:g} m) and FiPy",
                         "xlabel": "z (m)", "ylabel": label, "series": series})
    return profiles + [
        {"kind": "convergence", "title": f"{name.replace('_', ' ').capitalize()} error at 4 s against spacing",
         "quantity": f"{name} at 4 s", "norm": "Linf"} for name in ("fines_content", "head")]


def tables(rungs, spacings):
    rows = [[spacing, rung.extra["time_step_s"], rung.extra["steps"], rung.extra["wall_time_s"],
             rung.extra["factorisations"], rung.extra["largest_displacement_m"]]
            + [rung.errors[f"{name} at 4 s"]["Linf"] for name in FIELDS]
            for spacing, rung in zip(spacings, rungs)]
    return [{"title": "Implicit head (sph.solvers.coupled_implicit) with erosion: step, steps, wall time, factorisations, "
                      "how far the skeleton moved, and the Linf errors at 4 s",
             "columns": ["dx (m)", "dt (s)", "steps", "wall time (s)", "factorisations", "largest |u_z| (m)"]
                        + [f"{name} at 4 s" for name in FIELDS],
             "rows": rows}]


#: The reference's own error (Linf at 2 and 4 s), measured on 2026-12-18: in time, the extrapolation against
#: that of the next pair of halved steps (ci: (0.02, 0.01) against (0.01, 0.005) s; full: (0.01, 0.005) against
#: (0.005, 0.0025) s; the concentration's extrapolation converges at first order, its limiter being
#: non-smooth); in space, 100 cells against 200, 6.2e-5 (C), 1.9e-6, 1.4e-6, 1.1e-6 (f_c, phi, h) at steps of
#: 0.01 s. Field -> (ci, full).
REFERENCE_ERROR = {"concentration": (1.4e-4, 6.6e-5), "fines_content": (2.3e-6, 7.0e-7),
                   "porosity": (1.8e-6, 5.4e-7), "head": (4.2e-7, 1.2e-7)}
WHERE = {"ci": "dx = 0.0025 m", "full": "dx = 0.00125 m"}
SCALES = {"concentration": "C (-)", "fines_content": "f_c (-)", "porosity": "phi (-)", "head": "m"}
#: Errors measured on 2026-12-18 at the finest rung of each level: quantity -> (ci, full).
MEASURED = {
    "concentration at 2 s": (2.6454e-3, 1.6231e-3),
    "fines_content at 2 s": (2.4743e-4, 1.4008e-4),
    "porosity at 2 s": (1.9206e-4, 1.0901e-4),
    "head at 2 s": (4.9121e-5, 1.5636e-5),
    "concentration at 4 s": (2.2508e-3, 1.3777e-3),
    "fines_content at 4 s": (4.7104e-4, 2.5449e-4),
    "porosity at 4 s": (3.5244e-4, 1.9037e-4),
    "head at 4 s": (6.2399e-5, 1.7608e-5),
}


#: Caps on the ladder targets, fractions of a physical scale: the head within 1 % of the head drop across
#: the column (0.05 m), f_c within the erosion issue's 2 % of f_c0 = 0.2.
CAPS = {"head": (5e-4, "1 % of the head drop (5e-4 m)"), "fines_content": (4e-3, "2 % of f_c0 (4e-3)")}


def _comparisons():
    # accuracy: the finest error within the band the ladder supports at the order check's minimum, plus
    # FiPy's own error in that field
    claims = []
    for order in ORDERS:
        field = order.quantity.split(" at ")[0]
        ci, full = REFERENCE_ERROR[field]
        claims.append(ladder_claim(order.quantity, order.norm, {"ci": ci, "full": full}, order.minimum,
                                   f"the order check's minimum; plus FiPy's own error ({ci:.2g} ci, {full:.2g} "
                                   f"full), at most {CAPS[field][1]}", SCALES[field], at_most=CAPS[field][0]))
    return tuple(claims) + tuple(_baseline(quantity, "Linf", {"ci": ci, "full": full}, WHERE,
                                           SCALES[quantity.split(" at ")[0]])
                                 for quantity, (ci, full) in MEASURED.items())


ORDERS = (
    OrderCheck("head at 4 s", "Linf", expected=2.0, minimum=1.5,
               reason="second order expected (a smooth head; Eq. 73 on a lattice); measured 1.80 and 1.83 per "
                      "halving (dx = 5, 2.5, 1.25 mm); margin 0.5"),
    OrderCheck("fines_content at 4 s", "Linf", expected=1.0, minimum=0.6,
               reason="first order expected (the limited scheme is first order at the inflow face and at the "
                      "front); measured 0.80 and 0.89 per halving (dx = 5, 2.5, 1.25 mm; at 10 mm, 5 particles, "
                      "the error is not yet in its asymptotic range: 0.35 from 10 to 5 mm); margin 0.4"),
)


COUPLED_EROSION_COLUMN = register(
    VerificationCase(
        name="coupled_erosion_column",
        title="Erosion, deposition and fines transport in a deforming column, coupled SPH (implicit head) "
              "against FiPy",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=ORDERS,
        parameters=parameters,
        paper_section="4.5 (coupled)",
        reference="FiPy finite volumes, rigid soil",
        run_rung=run_rung,
        wrong_input={"erosion_coefficient": 1.05},
        wrong_input_caught_by=("accuracy: fines_content at 4 s (Linf)", "order: fines_content at 4 s (Linf)"),
        figures=figures,
        tables=tables,
    )
)

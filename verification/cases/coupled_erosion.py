"""Erosion in a deforming column under uniform seepage: the coupled solver with its erosion fields
(sph.solvers.coupled_erosion), in both head modes, against the exact per-point ODE of Sterpi's test
(reference.erosion_ode).

Why: the erosion laws, the fines invariant and the head's erosion source are verified on rigid soil by
erosion_sterpi and erosion_column; this case checks them inside the coupled step, where the skeleton moves, its
porosity also follows the velocity divergence (Eq. 75) and the Darcy flux comes from the coupled head. Not in
the paper.

Problem: a column 0.1 m high, saturated (Gardner, g_a = 1 1/m, k_sat = 1e-4 m/s), porosity 0.34, fines
content 0.2, K_f = 2e8 Pa, an elastic skeleton (E = 1e8 Pa, nu = 0.3, rho_s = 2650 kg/m^3, mixture momentum,
damping 0.02, artificial viscosity 0.1, no self weight), base fixed, top loaded. Downward seepage at i = 1:
the top face held at h = 0.1 m, the base at 0; the top carries the weight of the water above it (q = gamma_w
0.1 m), so the effective stress is compressive everywhere. The column starts in equilibrium with that flow
(h linear, sigma'_zz = gamma_w (h - 0.1 m)); started from zero stress, its consolidation transient (the
undrained pore pressure of the first compression) raises the hydraulic gradient next to the faces for a
while, and the column would erode visibly more than the ODE. Clear water enters at the top (C = 0 there).

Erosion law 1 with Sterpi's ultimate fines content fc_inf = fc0 exp(-t^b i^c / a), t in hours, b = 0.5,
c = 2.64 (Sec. 4.4), but a = 1e-3 and lambda_e = 1e5 1/m instead of 4.02 and 0.25: the same ODE on a time
scale of 0.01-0.1 s, so that the explicit coupled step (Eq. 84) reaches it in 1e5-1e6 steps. No deposition,
mixture balance "volume" (beta = 1: in saturated soil the head has no erosion source), constant k_sat, i_c =
0.18. The inertial term of Eq. 79 is off: the reference has a skeleton at rest, and the column's elastic
motion (1e-6 m/s) would add its own, rectified, part to |q|.

Reference: the state of every point obeys the ODEs of reference.erosion_ode (phi' = n_e, fc' = (fc - 1) n_e /
(1 - phi)), integrated by DOP853 at rtol 1e-10: exact to the precision compared.

Compared, for each mode and rung: the eroded fines (percent of the initial fines volume of the column,
sum V fc (1 - phi)) every 5 ms to 0.05 s, largest difference in percentage points; the fines content of every
particle at 0.05 s, Linf relative to fc0. Accuracy claims: the eroded fines within the band the ladder supports
at the order check's minimum (the ODE is exact), the fines content within the erosion issue's 2 % of fc0;
regression baselines: 1.25 times the value measured at the finest rung of each level.
Order checks: explicit head, expected 2 (its step follows Eq. 84, dt ~ dx^2, and the operators are of
second order), implicit head, expected 1 (its step follows Eq. 83, dt ~ dx, and it is first order in time).
Wrong input: lambda_e 5 % high on the SPH side.
"""

import functools
import time

import numpy as np

from reference.erosion_ode import SterpiTest, solve_sterpi
from sph.core.boundaries import FaceCondition
from sph.models.hydraulics import HydraulicModel
from sph.solvers.coupled import CoupledColumn, Skeleton
from sph.solvers.erosion_settings import ErosionSettings
from verification.registry import (OrderCheck, RungOutput, VerificationCase, accuracy_claim, ladder_claim, plain_text,
                                   register, regression_baseline)

#: The regression baselines of this module: measured on 2026-12-18, recorded by commit 43634b3.
_baseline = functools.partial(regression_baseline, date="2026-12-18", commit="43634b3")

LADDER = {"ci": [0.01, 0.005], "full": [0.01, 0.005, 0.0025]}
MODES = ("explicit", "implicit")
COURANT_MARGIN = 0.9
OUTPUT_COUNT = 10  # intervals between the compared times


def parameters(level):
    return {
        "height": 0.1, "smoothing_ratio": 1.3, "gradient": 1.0, "saturated_conductivity": 1.0e-4,
        "porosity": 0.34, "initial_fines": 0.2, "fluid_bulk_modulus": 2.0e8, "young_modulus": 1.0e8,
        "poisson_ratio": 0.3, "solid_density": 2650.0, "damping": 0.02, "artificial_viscosity": 0.1,
        "erosion_coefficient": 1.0e5, "sterpi": [1.0e-3, 0.5, 2.64], "critical_gradient": 0.18,
        "end_time": 0.05, "fluid_density": 1000.0, "gravity": 9.81,
    }


def _column(data, spacing, scaling, inertial_seepage=False):
    """The column at ``spacing`` (m); ``inertial_seepage`` for the tests of docs/findings.md F5."""
    height = data["height"]
    top_head = data["gradient"] * height
    unit_weight = data["fluid_density"] * data["gravity"]
    skeleton = Skeleton(data["young_modulus"], data["poisson_ratio"], data["solid_density"],
                        load=unit_weight * top_head, damping=data["damping"],
                        viscosity_alpha=data["artificial_viscosity"], self_weight=False, inertial_seepage=inertial_seepage)
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, data["saturated_conductivity"])
    settings = ErosionSettings(
        erosion_law="law1", erosion_coefficient=data["erosion_coefficient"] * scaling.get("erosion_coefficient", 1.0),
        ultimate_fines="sterpi", ultimate_parameters=(data["initial_fines"], *data["sterpi"]),
        critical_gradient=data["critical_gradient"], saturation_threshold=0.999,
        solid_density=data["solid_density"], water_density=data["fluid_density"],
        inflow_concentration={"top": 0.0})
    faces = {"top": FaceCondition("head", top_head), "bottom": FaceCondition("head", 0.0)}

    def head(points):
        return top_head * points[:, 0] / height

    def stress(points):
        # sigma'_zz = -q + gamma_w h, the lateral stresses K0 = nu / (1 - nu) times it (as initial_state =
        # "equilibrium" of a case file, sph.simulation.equilibrium_stress)
        vertical = unit_weight * (head(points) - top_head)
        values = np.zeros((points.shape[0], 3, 3))
        values[:, 1, 1] = values[:, 2, 2] = data["poisson_ratio"] / (1.0 - data["poisson_ratio"]) * vertical
        values[:, 0, 0] = vertical
        return values

    return CoupledColumn([0.0], [height], spacing, data["smoothing_ratio"] * spacing, skeleton, model,
                         data["porosity"], data["fluid_bulk_modulus"], {"top": "traction", "bottom": "fixed"},
                         faces, faces, 0.0, initial_head=head, initial_stress=stress, erosion=settings,
                         initial_fines=data["initial_fines"], fluid_density=data["fluid_density"],
                         gravity=data["gravity"])


def fines_volume(column):
    """sum V fc (1 - phi) over the soil particles (m per unit area)."""
    interior = column.interior
    return float(np.sum(column.volumes[interior] * column.fines_content() * (1.0 - column.porosity[interior])))


def _run(data, spacing, scaling, implicit):
    column = _column(data, spacing, scaling)
    bound = COURANT_MARGIN * column.stable_time_step(implicit_head=implicit)
    interval = data["end_time"] / OUTPUT_COUNT
    time_step = interval / np.ceil(interval / bound)
    steps = np.round(np.arange(OUTPUT_COUNT + 1) * interval / time_step).astype(np.int64)
    initial = fines_volume(column)
    eroded = []
    started = time.perf_counter()
    for _, _ in column.iterate(time_step, steps, implicit_head=implicit):
        eroded.append(100.0 * (1.0 - fines_volume(column) / initial))
    wall = time.perf_counter() - started
    return column, steps * time_step, np.array(eroded), {"steps": int(steps[-1]), "wall_time_s": wall,
                                                         "time_step_s": float(time_step)}


def reference(data, times):
    test = SterpiTest(gradient=data["gradient"], saturated_conductivity=data["saturated_conductivity"],
                      initial_fines=data["initial_fines"], initial_porosity=data["porosity"],
                      erosion_coefficient=data["erosion_coefficient"], sterpi_a=data["sterpi"][0],
                      sterpi_b=data["sterpi"][1], sterpi_c=data["sterpi"][2],
                      critical_gradient=data["critical_gradient"])
    return solve_sterpi(test, times)


def run_rung(spacing, data, sph_scaling):
    errors, arrays, extra = {}, {}, {}
    for mode in MODES:
        column, times, eroded, facts = _run(data, spacing, sph_scaling, mode == "implicit")
        _, fines, exact = reference(data, times)
        prefix = "" if mode == "explicit" else "implicit "
        errors[f"{prefix}eroded fines"] = {"Linf": float(np.max(np.abs(eroded - exact)))}
        final = column.fines_content()
        errors[f"{prefix}fines content at {times[-1]:g} s"] = {
            "Linf": float(np.max(np.abs(final - fines[-1])) / data["initial_fines"])}
        arrays["ms"] = 1e3 * times
        arrays[f"{mode}_eroded"] = eroded
        arrays["ode_eroded"] = exact
        order = np.argsort(column.positions[column.interior, 0])
        arrays["z"] = column.initial_positions[order, 0]
        arrays[f"{mode}_fines"] = final[order]
        arrays["ode_fines"] = np.full(order.size, fines[-1])
        snapshot = column.snapshot()
        extra.update({f"{mode}_{key}": value for key, value in facts.items()})
        extra[f"{mode}_largest_displacement_m"] = float(np.max(np.abs(snapshot["displacement_z"])))
        extra[f"{mode}_gradient_range"] = [float(snapshot["hydraulic_gradient"].min()),
                                           float(snapshot["hydraulic_gradient"].max())]
    extra["particles"] = int(arrays["z"].size)
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    eroded = {"kind": "overlay", "title": f"Eroded fines against time, coupled SPH (dx = {spacings[finest]:g} m) "
                                          "and the ODE", "xlabel": "t (ms)",
              "ylabel": "eroded fines (% of the initial fines volume)", "series": []}
    profile = {"kind": "overlay", "title": "Fines content along the column at the last time",
               "xlabel": "z (m)", "ylabel": "fines content (-)", "series": []}
    for mode in MODES:
        eroded["series"].append({"label": f"SPH {mode}", "x": f"rung{finest}/ms",
                                 "y": f"rung{finest}/{mode}_eroded", "style": "sph"})
        profile["series"].append({"label": f"SPH {mode}", "x": f"rung{finest}/z",
                                  "y": f"rung{finest}/{mode}_fines", "style": "sph"})
    eroded["series"].append({"label": "ODE", "x": f"rung{finest}/ms", "y": f"rung{finest}/ode_eroded",
                             "style": "reference"})
    profile["series"].append({"label": "ODE", "x": f"rung{finest}/z", "y": f"rung{finest}/ode_fines",
                              "style": "reference"})
    return [eroded, profile] + [
        {"kind": "convergence", "title": f"Eroded-fines error against spacing ({mode} head)",
         "quantity": f"{'' if mode == 'explicit' else 'implicit '}eroded fines", "norm": "Linf"}
        for mode in MODES]


def tables(rungs, spacings):
    rows = []
    for spacing, rung in zip(spacings, rungs):
        for mode in MODES:
            prefix = "" if mode == "explicit" else "implicit "
            rows.append([spacing, mode, rung.extra[f"{mode}_time_step_s"], rung.extra[f"{mode}_steps"],
                         rung.extra[f"{mode}_wall_time_s"], rung.errors[f"{prefix}eroded fines"]["Linf"],
                         rung.extra[f"{mode}_largest_displacement_m"]])
    return [{"title": "Explicit (Eqs. 83-85) and implicit (sph.solvers.coupled_implicit) head with erosion, side by side",
             "columns": ["dx (m)", "mode", "dt (s)", "steps", "wall time (s)",
                         "eroded fines, largest difference (points)", "largest |u_z| (m)"],
             "rows": rows}]


WHERE = {"ci": "dx = 0.005 m", "full": "dx = 0.0025 m"}
#: Errors measured on 2026-12-18 at the finest rung of each level: (quantity, norm) -> (ci, full).
MEASURED = {
    ("eroded fines", "Linf"): (1.713e-3, 5.014e-4),
    ("implicit eroded fines", "Linf"): (2.605e-3, 1.287e-3),
    ("fines content at 0.05 s", "Linf"): (1.436e-3, 7.727e-4),
    ("implicit fines content at 0.05 s", "Linf"): (1.429e-3, 7.691e-4),
}
#: The scale of each compared quantity.
SCALES = {"eroded fines": "percentage points", "fines content at 0.05 s": "initial fines content (0.2)"}


#: The reference's own error: DOP853 at rtol 1e-10, far below the SPH errors (1e-3 points).
REFERENCE_ERROR = 0.0


def _comparisons():
    # accuracy: the eroded fines of each mode within the band its ladder supports at its order check's
    # minimum; the fines content within the erosion issue's 2 % of its initial value
    claims = tuple(ladder_claim(order.quantity, order.norm, REFERENCE_ERROR, order.minimum,
                                "the order check's minimum; the ODE reference is exact to 1e-10",
                                SCALES["eroded fines"])
                   for order in ORDERS)
    claims += tuple(accuracy_claim(f"{prefix}fines content at 0.05 s", "Linf", 0.02, "physical scale",
                                   "figure of the erosion issue: at most 2 % of the initial value",
                                   SCALES["fines content at 0.05 s"]) for prefix in ("", "implicit "))
    return claims + tuple(_baseline(quantity, norm, {"ci": ci, "full": full}, WHERE,
                                    SCALES[quantity.removeprefix("implicit ")])
                          for (quantity, norm), (ci, full) in MEASURED.items())


ORDERS = (
    OrderCheck("eroded fines", "Linf", expected=2.0, minimum=1.3,
               reason="second order expected (Eq. 84 makes dt ~ dx^2; second-order operators on a lattice); "
                      "measured 1.46 from 0.01 to 0.005 m and 1.77 from 0.005 to 0.0025 m; margin 0.7"),
    OrderCheck("implicit eroded fines", "Linf", expected=1.0, minimum=0.8,
               reason="first order expected (backward Euler with dt ~ dx); measured 1.15 and 1.02 per halving; "
                      "margin 0.2"),
)


COUPLED_EROSION = register(
    VerificationCase(
        name="coupled_erosion",
        title="Erosion in a deforming column under uniform seepage, coupled SPH in both head modes against "
              "the exact ODE",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=_comparisons(),
        orders=ORDERS,
        parameters=parameters,
        paper_section="4.4 (coupled)",
        reference="exact erosion ODE (scipy)",
        run_rung=run_rung,
        wrong_input={"erosion_coefficient": 1.05},
        wrong_input_caught_by=("accuracy: eroded fines (Linf)", "accuracy: implicit eroded fines (Linf)",
                               "order: eroded fines (Linf)", "order: implicit eroded fines (Linf)"),
        figures=figures,
        tables=tables,
    )
)

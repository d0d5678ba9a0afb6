"""Sterpi's erosion test (paper Sec. 4.4, Fig. 7) against the exact ODE reference.

A saturated rigid specimen 7 cm by 14 cm with upward flow at a constant
hydraulic gradient i and zero pressure head on top (ghost head faces top and
bottom, impervious sides). SPH computes the total head field's Darcy
velocity by Eq. 79 from the SPH gradient, boundaries included, then
integrates Eqs. 19-20 with erosion law 1 and Sterpi's ultimate fines content
fc_inf = fc0 exp(-t^b i^c / a) (t in hours; a = 4.02, b = 0.5, c = 2.64),
lambda_e = 0.25 1/m, i_c = 0.18, k_sat = 0.36 m/h, fc0 = 0.2, phi0 = 0.34,
dt = 1e-3 h, to 50 h, at every particle (sph.models.erosion.integrate_local_erosion).
Since the flow is uniform, the per-point ODE (reference.erosion_ode, DOP853
at rtol 1e-10, its own implementation of the laws) is exact.

Compared: the eroded fines in percent of the initial fines mass, every hour,
largest difference in percentage points, for i = 0.18, 0.3, 0.55, 0.65 and
0.75 (tolerance 0.2 points, the figure of the erosion issue); the Darcy
velocity's departure from k_sat i, relative (tolerance 1e-6, the same).
There is no spatial convergence to measure: a uniform flow is exact on any
lattice, so no order is asserted.
"""

import numpy as np

from reference.erosion_ode import SterpiTest, solve_sterpi
from sph.core.boundaries import FaceCondition
from sph.models.erosion import integrate_local_erosion
from sph.models.hydraulics import HydraulicModel
from sph.solvers.seepage import SeepageColumn
from verification.registry import RungOutput, VerificationCase, accuracy_claim, plain_text, register

HOUR = 3600.0
GRADIENTS = (0.18, 0.3, 0.55, 0.65, 0.75)
LADDER = {"ci": [0.005], "full": [0.005, 0.002]}


def parameters(level):
    return {
        "width": 0.07, "height": 0.14, "smoothing_ratio": 1.3, "saturated_conductivity": 0.36 / HOUR,
        "initial_fines": 0.2, "initial_porosity": 0.34, "erosion_coefficient": 0.25,
        "sterpi": [4.02, 0.5, 2.64], "critical_gradient": 0.18, "time_step": 1e-3 * HOUR,
        "end_time": 50 * HOUR, "output_interval": 1 * HOUR, "gradients": list(GRADIENTS),
    }


def _sph(data, spacing, gradient, scaling):
    top = data["height"]
    k_sat = data["saturated_conductivity"]
    model = HydraulicModel("gardner", "gardner", 0.0, 1.0, 1.0, k_sat)

    def total_head(z):
        return top + gradient * (top - z)

    column = SeepageColumn(
        [0.0, 0.0], [data["width"], top], spacing, data["smoothing_ratio"] * spacing, model,
        data["initial_porosity"], 2e9,
        {"top": FaceCondition("head", 0.0), "bottom": FaceCondition("head", total_head(0.0))},
        lambda points: total_head(points[:, 1]) - points[:, 1],
    )
    velocity = column.darcy_velocity(column.head)
    speed = np.linalg.norm(velocity, axis=1)
    count = speed.size
    steps = np.arange(0, int(round(data["end_time"] / data["time_step"])) + 1,
                      int(round(data["output_interval"] / data["time_step"])))
    porosity, fines = integrate_local_erosion(
        np.full(count, data["initial_porosity"]), np.full(count, data["initial_fines"]), speed, speed / k_sat,
        np.ones(count), erosion_law="law1",
        erosion_coefficient=data["erosion_coefficient"] * scaling.get("erosion_coefficient", 1.0),
        ultimate_fines="sterpi", ultimate_parameters=[data["initial_fines"], *data["sterpi"]],
        critical_gradient=data["critical_gradient"], saturation_threshold=0.999, time_step=data["time_step"],
        output_steps=steps,
    )
    volumes = column.volumes[column.interior]
    mass = (fines * (1.0 - porosity) * volumes).sum(axis=1)
    uniformity = float(np.max(np.linalg.norm(velocity - [0.0, k_sat * gradient], axis=1)) / (k_sat * gradient))
    return steps * data["time_step"], 100.0 * (1.0 - mass / mass[0]), uniformity


def run_rung(spacing, data, sph_scaling):
    errors, arrays = {}, {}
    for gradient in data["gradients"]:
        times, eroded, uniformity = _sph(data, spacing, gradient, sph_scaling)
        test = SterpiTest(
            gradient=gradient, saturated_conductivity=data["saturated_conductivity"],
            initial_fines=data["initial_fines"], initial_porosity=data["initial_porosity"],
            erosion_coefficient=data["erosion_coefficient"], sterpi_a=data["sterpi"][0],
            sterpi_b=data["sterpi"][1], sterpi_c=data["sterpi"][2], critical_gradient=data["critical_gradient"],
        )
        reference = solve_sterpi(test, times)[2]
        errors[f"eroded fines, i = {gradient:g}"] = {"Linf": float(np.max(np.abs(eroded - reference)))}
        errors[f"Darcy velocity, i = {gradient:g}"] = {"relative": uniformity}
        arrays["hours"] = times / HOUR
        arrays[f"sph_{gradient:g}"] = eroded
        arrays[f"ode_{gradient:g}"] = reference
    return RungOutput(errors, arrays)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    series = []
    for gradient in GRADIENTS:
        series.append({"label": f"SPH i = {gradient:g}", "x": f"rung{finest}/hours", "y": f"rung{finest}/sph_{gradient:g}", "style": "sph"})
        series.append({"label": f"ODE i = {gradient:g}", "x": f"rung{finest}/hours", "y": f"rung{finest}/ode_{gradient:g}", "style": "reference"})
    return [{"kind": "overlay", "title": "Eroded fines against time (paper Fig. 7b)", "xlabel": "t (h)",
             "ylabel": "eroded fines (% of the initial fines mass)", "series": series}]


STERPI = register(
    VerificationCase(
        name="erosion_sterpi",
        title="Sterpi's erosion test, SPH against the exact ODE (Sec. 4.4, Fig. 7)",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=tuple(
            accuracy_claim(f"eroded fines, i = {g:g}", "Linf", 0.2, "physical scale",
                           "figure of the erosion issue: within 0.2 percentage points of the ODE", "percentage points")
            for g in GRADIENTS
        ) + tuple(
            accuracy_claim(f"Darcy velocity, i = {g:g}", "relative", 1e-6, "physical scale",
                           "figure of the erosion issue: uniform to 1e-6 relative", "k_sat i")
            for g in GRADIENTS
        ),
        orders=(),
        parameters=parameters,
        paper_section="4.4",
        reference="exact erosion ODE (scipy)",
        run_rung=run_rung,
        wrong_input={"erosion_coefficient": 1.05},
        wrong_input_caught_by=tuple(f"accuracy: eroded fines, i = {g:g} (Linf)" for g in (0.55, 0.65, 0.75)),
        figures=figures,
    )
)

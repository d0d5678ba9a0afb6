"""A dry elastic slope settling under its own weight, against a plane-strain elastic FEM of the same body.

Why: the first two-dimensional body of issue 30 that is not a laterally uniform column: a free ground surface
with a slope, on a fixed base between rollers, with a shear stress that the column does not have. It checks
the corrected kernel gradient of the momentum pass (docs/decisions.md D68) at a free surface (D69) cut out of
the box (D70). Not in the paper.

Problem: the shipped case sph/cases/geostatic_slope_2d.toml: dry soil (porosity 0.36, grains 2000 kg/m^3:
gamma_d = 12.56 kN/m^3; E = 20 MPa, nu = 0.33) between the base z = 0 and a ground surface at H = 1.2 m for
x <= 0.8 m, falling at 1:2 to 0.6 m at x = 2.0 m and level to x = 2.8 m; base fixed, sides on rollers, the
surface free. It starts from zero stress and settles for 0.2 s under gravity with the damping of Eq. 86
(theta = 0.1), at 0.9 of the stable step of the run's own bound (at dx = 0.04 m the errors are those of 0.5 s
to 0.5 %).

Reference: reference.elastic_fem: plane-strain linear elasticity on the same body (quadratic triangles,
140 x 70 cells), the stress read at each particle's initial position. Its own error: the stress at four points
moves by less than 1e-3 of gamma_d H from 70 x 35 to 140 x 70 cells (tests/test_elastic_fem.py), and it is
exact for a flat layer.

Compared, over the soil particles, over gamma_d H (L2): the vertical, horizontal and shear effective stresses.
Accuracy claims: each within the band the ladder supports at order 0.8 (the order check's minimum) plus the
reference's 1e-3, capped at 5 % of gamma_d H. Order checks: first order (minimum 0.8): the faces' closure
(the base's mirrored stress, the surface's truncated support) is first order (docs/findings.md F32).
Measured while the case was built, dx = 0.08, 0.04, 0.02 m: sigma_zz 5.3e-2, 2.3e-2, 8.4e-3; sigma_xx 2.6e-2,
1.2e-2, 4.7e-3; sigma_xz 6.3e-3, 2.5e-3, 1.0e-3. Wrong input: the grains' density 5 % high on the SPH side (at
ci, dx = 0.04 and 0.025 m: sigma_zz 2.7e-2 against a target of 2.1e-2, sigma_xx 1.3e-2 against 1.1e-2, orders
0.50, 0.53, 0.65; unscaled 1.2e-2, 6.2e-3, 1.4e-3 at 0.025 m, orders 1.40, 1.30, 1.28).
"""

import functools

import numpy as np

import sph
from reference.elastic_fem import SoilBody, solve_at_rest
from verification.cases.geostatic import settle
from verification.metrics import error_norms
from verification.registry import OrderCheck, RungOutput, VerificationCase, ladder_claim, plain_text, register

LADDER = {"ci": [0.04, 0.025], "full": [0.08, 0.04, 0.02, 0.01]}
CASE_FILE = "geostatic_slope_2d"
#: The FEM mesh (columns, layers) and the bound of its own error over gamma_d H (tests/test_elastic_fem.py).
FEM_MESH = (140, 70)
FEM_ERROR = 1e-3
#: Cap of the ladder targets over gamma_d H: beyond it a rung is too coarse for the two finest to extrapolate.
CAP = 0.05
COMPONENTS = {"vertical": ("zz", 1, 1), "horizontal": ("xx", 0, 0), "shear": ("xz", 0, 1)}


def parameters(level):
    data = sph.load_case(sph.case_path(CASE_FILE)).to_dict()
    return {"case": data, "settle_time": data["time"]["end_time"], "step_fraction": 0.9, "fem_mesh": list(FEM_MESH)}


def _unit_weight(data):
    return (1.0 - data["case"]["seepage"]["porosity"]) * data["case"]["consolidation"]["solid_density"] * 9.81


@functools.lru_cache(maxsize=2)
def _reference(surface, young_modulus, poisson_ratio, unit_weight, length, mesh):
    return solve_at_rest(SoilBody(length, surface, young_modulus, poisson_ratio, unit_weight), *mesh)


def run_rung(spacing, data, sph_scaling):
    column, steps, wall = settle(data["case"], spacing, sph_scaling, data["settle_time"], data["step_fraction"])
    domain = data["case"]["domain"]
    surface = tuple(zip(domain["ground_surface"]["x"], domain["ground_surface"]["z"]))
    unit_weight = _unit_weight(data)
    reference = _reference(surface, data["case"]["consolidation"]["young_modulus"],
                           data["case"]["consolidation"]["poisson_ratio"], unit_weight,
                           domain["upper"][0] - domain["lower"][0], tuple(data["fem_mesh"]))
    points = column.initial_positions
    expected = reference.stress_at(points)
    scale = unit_weight * max(domain["ground_surface"]["z"])
    stress = column.stress[column.interior]
    errors, arrays = {}, {"x": points[:, 0], "z": points[:, 1]}
    for name, (key, a, b) in COMPONENTS.items():
        errors[f"{name} effective stress"] = {"L2": error_norms(stress[:, a, b], expected[key], scale)["L2"]}
        arrays[f"sph_{key}"] = stress[:, a, b] / 1e3
        arrays[f"fem_{key}"] = expected[key] / 1e3
    # a vertical section through the middle of the slope, x = 1.4 m: the particles of the nearest column
    section = np.isclose(points[:, 0], points[np.argmin(np.abs(points[:, 0] - 1.4)), 0])
    order = np.argsort(points[section, 1])
    arrays["section_z"] = points[section, 1][order]
    for key in ("zz", "xx", "xz"):
        arrays[f"section_sph_{key}"] = arrays[f"sph_{key}"][section][order]
        arrays[f"section_fem_{key}"] = arrays[f"fem_{key}"][section][order]
    extra = {"steps": steps, "wall_time_s": wall, "particles": int(points.shape[0]),
             "largest_speed_m_per_s": float(np.abs(column.velocity[column.interior]).max())}
    return RungOutput(errors, arrays, extra)


def figures(rungs, spacings):
    finest = len(spacings) - 1
    section = {"kind": "overlay", "title": f"Stresses on the section x = 1.4 m (mid-slope), dx = {spacings[finest]:g} m",
               "xlabel": "z (m)", "ylabel": "effective stress (kPa, tension positive)", "series": []}
    for key, label in (("zz", "sigma'_zz"), ("xx", "sigma'_xx"), ("xz", "sigma'_xz")):
        section["series"].append({"label": f"SPH {label}", "x": f"rung{finest}/section_z",
                                  "y": f"rung{finest}/section_sph_{key}", "style": "sph"})
        section["series"].append({"label": f"FEM {label}", "x": f"rung{finest}/section_z",
                                  "y": f"rung{finest}/section_fem_{key}", "style": "reference"})
    return [section] + [{"kind": "convergence", "title": f"{name.capitalize()} effective stress error against spacing",
                         "quantity": f"{name} effective stress", "norm": "L2"} for name in COMPONENTS]


def tables(rungs, spacings):
    rows = [[spacing, rung.extra["particles"], rung.extra["steps"], rung.extra["wall_time_s"],
             rung.extra["largest_speed_m_per_s"]] + [rung.errors[f"{name} effective stress"]["L2"]
                                                     for name in COMPONENTS]
            for spacing, rung in zip(spacings, rungs)]
    return [{"title": "Settled slope against the plane-strain FEM: L2 over gamma_d H",
             "columns": ["dx (m)", "particles", "steps", "wall time (s)", "largest speed (m/s)", "sigma'_zz",
                         "sigma'_xx", "sigma'_xz"], "rows": rows}]


ORDERS = tuple(OrderCheck(f"{name} effective stress", "L2", 1.0, 0.8,
                          "first-order closure at the faces; second order in the interior of a lattice")
               for name in COMPONENTS)
CLAIMS = tuple(ladder_claim(f"{name} effective stress", "L2", FEM_ERROR, 0.8,
                            f"the order check's minimum; the FEM's own error {FEM_ERROR:g}; at most {CAP:g}",
                            "gamma_d H", at_most=CAP)
               for name in COMPONENTS)

GEOSTATIC_SLOPE = register(
    VerificationCase(
        name="geostatic_slope",
        title="A dry slope settling under its own weight against a plane-strain elastic FEM",
        description=plain_text(__doc__),
        ladder=LADDER,
        comparisons=CLAIMS,
        orders=ORDERS,
        parameters=parameters,
        paper_section="-",
        reference="plane-strain elastic FEM (scikit-fem)",
        headline="accuracy: vertical effective stress (L2)",
        run_rung=run_rung,
        wrong_input={"solid_density": 1.05},
        # the shear stress hardly feels a 5 % heavier body (0.0024 against 0.0034 at ci), its order does
        wrong_input_caught_by=tuple(claim.label for claim in CLAIMS[:2]) + tuple(order.label for order in ORDERS),
        figures=figures,
        tables=tables,
    )
)

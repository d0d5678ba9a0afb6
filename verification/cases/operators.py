"""SPH operators on manufactured fields: the corrected gradient (Eq. 71) and
the corrected Laplacian (Eq. 73) of a smooth field against its exact
derivatives, on regular and jittered lattices in 1D and 2D.

Field: f = prod_a sin(k_a x_a + c_a) on the unit box, k = (3, 2),
c = (1, -0.5) (:mod:`reference.analytical`). Particles at cell centres,
h = 1.3 dx; jittered sets move every coordinate by a uniform random amount
within +-20 % of dx (seed 0). Errors are taken over the particles with every
coordinate in [0.2, 0.8], a region fixed in space and more than 2h from the
boundary on every rung, so the ladder measures the interior order; the
truncated kernel support at the boundary is reported apart (``whole set``).
Gradient errors are the length of the error vector, divided by the bound
|k| of |grad f|; Laplacian errors are divided by |k|^2, the bound of
|Laplacian f|.

Theory: on a regular lattice both operators are second order (the lattice
symmetry cancels the odd moments). On a jittered set the corrected gradient
stays first-order consistent (exact for linear fields), so its error falls
like dx. The Laplacian of Eq. 73 has no such guarantee on a disordered set:
its order there is reported as measured, not asserted.

Accuracy claims: on a regular lattice the finest error within the band the
ladder supports at the order check's minimum (the reference is exact); on a
jittered set the gradient within 1 % of |k|. Regression baselines: 1.25
times the error measured on 2026-12-13 at the rung compared.
"""

import functools

import numpy as np

from reference.analytical import (
    manufactured_field,
    manufactured_gradient,
    manufactured_gradient_scale,
    manufactured_laplacian,
    manufactured_laplacian_scale,
)
from sph.core.neighbours import build_neighbour_list, cell_sort_order
from sph.core.operators import corrected_gradient, laplacian, renormalisation_matrices
from sph.core.particles import apply_order, lattice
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

#: The regression baselines of this module: measured on 2026-12-13, recorded by commit 6ce4ea5.
_baseline = functools.partial(regression_baseline, date="2026-12-13", commit="6ce4ea5")

LADDER = {"ci": [1 / 20, 1 / 40, 1 / 80, 1 / 160], "full": [1 / 20, 1 / 40, 1 / 80, 1 / 160, 1 / 320]}
INTERIOR = (0.2, 0.8)


def _parameters(dim, jitter):
    def parameters(level):
        return {
            "dimension": dim,
            "box": [[0.0] * dim, [1.0] * dim],
            "smoothing_ratio": 1.3,
            "jitter": jitter,
            "seed": 0,
            "interior": list(INTERIOR),
            "field": "prod_a sin(k_a x_a + c_a), k = (3, 2), c = (1, -0.5)",
        }

    return parameters


def run_rung(spacing, parameters, sph_scaling):
    dim = parameters["dimension"]
    positions, volumes = lattice(*parameters["box"], spacing, parameters["jitter"], parameters["seed"])
    smoothing_length = parameters["smoothing_ratio"] * spacing * sph_scaling.get("smoothing_length", 1.0)
    order = cell_sort_order(positions, 2.0 * smoothing_length)
    positions, volumes = apply_order(order, positions, volumes)
    neighbours = build_neighbour_list(positions, smoothing_length)
    renormalisation = renormalisation_matrices(positions, volumes, neighbours, smoothing_length)
    field = manufactured_field(positions) * sph_scaling.get("field", 1.0)

    gradient = corrected_gradient(field, positions, volumes, neighbours, smoothing_length, renormalisation)
    second = laplacian(field, positions, volumes, neighbours, smoothing_length, renormalisation)
    exact_gradient = manufactured_gradient(positions)
    exact_second = manufactured_laplacian(positions)
    low, high = parameters["interior"]
    inside = np.all((positions >= low) & (positions <= high), axis=1)
    gradient_error = np.linalg.norm(gradient - exact_gradient, axis=1)
    zeros = np.zeros_like(gradient_error)
    gradient_scale = manufactured_gradient_scale(dim)
    laplacian_scale = manufactured_laplacian_scale(dim)
    errors = {
        "gradient": error_norms(gradient_error[inside], zeros[inside], gradient_scale),
        "gradient, whole set": error_norms(gradient_error, zeros, gradient_scale),
        "laplacian": error_norms(second[inside], exact_second[inside], laplacian_scale),
    }
    # a line of particles near the box's mid-height, for the figures
    line = np.abs(positions[:, 1] - 0.5) <= 0.5 * spacing if dim > 1 else np.ones(len(positions), dtype=bool)
    along = np.argsort(positions[line, 0])
    arrays = {
        "x": positions[line, 0][along],
        "gradient_sph": gradient[line, 0][along],
        "gradient_exact": exact_gradient[line, 0][along],
        "laplacian_sph": second[line][along],
        "laplacian_exact": exact_second[line][along],
    }
    return RungOutput(errors, arrays, {"particles": int(len(positions)), "mean_neighbours": float(neighbours.counts.mean())})


def _figures_for(orders):
    """The figures of a case with these order checks (a convergence plot only where an order is fitted)."""

    def figures(rungs, spacings):
        finest = len(spacings) - 1
        entries = []
        for name, label in (("gradient", "df/dx"), ("laplacian", "Laplacian of f")):
            entries.append(
                {
                    "kind": "overlay",
                    "title": f"{label} along the mid-line, dx = {spacings[finest]:.4g} m",
                    "xlabel": "x (m)",
                    "ylabel": label,
                    "series": [
                        {"label": "SPH", "x": f"rung{finest}/x", "y": f"rung{finest}/{name}_sph", "style": "sph"},
                        {"label": "exact", "x": f"rung{finest}/x", "y": f"rung{finest}/{name}_exact",
                         "style": "reference"},
                    ],
                }
            )
        entries.append({"kind": "convergence", "title": "Gradient error (interior) against spacing",
                        "quantity": "gradient", "norm": "L2"})
        if any(check.quantity == "laplacian" for check in orders):
            entries.append({"kind": "convergence", "title": "Laplacian error (interior) against spacing",
                            "quantity": "laplacian", "norm": "L2"})
        return entries

    return figures


#: Errors measured on 2026-12-13 at the finest rung of each level: (ci, full).
MEASURED = {
    ("gradient", 1, 0.0): (7.7411e-05, 1.9353e-05),
    ("laplacian", 1, 0.0): (3.3158e-05, 8.2898e-06),
    ("gradient", 2, 0.0): (6.2856e-05, 1.5715e-05),
    ("laplacian", 2, 0.0): (2.4171e-05, 6.0430e-06),
    ("gradient", 1, 0.2): (8.3990e-04, 4.9545e-04),
    ("laplacian", 1, 0.2): (7.1204e-03, 9.7364e-03),
    ("gradient", 2, 0.2): (5.3557e-04, 2.6541e-04),
    ("laplacian", 2, 0.2): (3.1693e-02, 3.1498e-02),
}


def _comparison(quantity, dim, jitter):
    ci, full = MEASURED[(quantity, dim, jitter)]
    return _baseline(
        quantity, "L2", {"ci": ci, "full": full}, {"ci": "dx = 1/160 m", "full": "dx = 1/320 m"},
        "|k| for the gradient, |k|^2 for the Laplacian",
    )


#: Cap on the ladder targets on a regular lattice (L2 over |k| or |k|^2): measured 2.4e-5 to 7.7e-5 at ci.
REGULAR_CAP = 0.01
#: Accuracy target of the gradient on a jittered set (L2 over |k|): measured 8.4e-4 (1D) and 5.4e-4 (2D) at ci.
JITTERED_GRADIENT_TARGET = 0.01


def _register(dim, jitter):
    kind = "jittered" if jitter else "regular"
    if jitter:
        orders = (
            OrderCheck("gradient", "L2", 1.0, 0.8, "first-order consistent on any particle set (exact for linear fields)"),
        )
        reported = (
            "The Laplacian's order on a jittered set is reported, not asserted. Measured (L2, interior): "
            "1D about 0.3-0.6 and erratic, 2D no convergence (error about 3 % of |k|^2 at every rung): "
            "Eq. 73 removes the first-derivative error but not the second-moment error of a disordered set. "
            "Its comparison guards the measured level only"
        )
    else:
        orders = (
            OrderCheck("gradient", "L2", 2.0, 1.8, "second order on a regular lattice (odd moments cancel)"),
            OrderCheck("laplacian", "L2", 2.0, 1.8, "second order on a regular lattice (exact for quadratics)"),
        )
        reported = ""
    if jitter:
        # a disordered set converges erratically, so the two finest rungs do not extrapolate reliably: the
        # claim is a fraction of the physical scale, which a 5 % error in the field (2-4 %) exceeds
        claims = (accuracy_claim("gradient", "L2", JITTERED_GRADIENT_TARGET, "physical scale",
                                 "1 % of the gradient's amplitude |k|", "|k| for the gradient"),)
    else:
        # the finest error within the band the ladder supports at the order check's minimum (the reference
        # is exact); a wrong field leaves an error that does not shrink with dx and fails it
        claims = tuple(ladder_claim(check.quantity, check.norm, 0.0, check.minimum,
                                    "the order check's minimum; at most 1 % of the scale; the reference is exact",
                                    "|k| for the gradient, |k|^2 for the Laplacian", at_most=REGULAR_CAP)
                       for check in orders)
    comparisons = claims + tuple(_comparison(q, dim, jitter) for q in ("gradient", "laplacian"))
    description = plain_text(__doc__) + (f"\n\n{reported}." if reported else "")
    return register(
        VerificationCase(
            name=f"operators_{dim}d_{kind}",
            title=f"Corrected gradient and Laplacian, {dim}D {kind} lattice",
            description=description,
            ladder=LADDER,
            comparisons=comparisons,
            orders=orders,
            parameters=_parameters(dim, jitter),
            paper_section="Eqs. 71, 73",
            reference="exact derivatives",
            wrong_input_caught_by=tuple(claim.label for claim in claims) + tuple(check.label for check in orders),
            run_rung=run_rung,
            wrong_input={"field": 1.05},
            figures=_figures_for(orders),
        )
    )


CASES = [_register(dim, jitter) for dim in (1, 2) for jitter in (0.0, 0.2)]

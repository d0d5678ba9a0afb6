r"""Error norms, observed order of accuracy and Roache's grid-convergence index.

Norms of an error :math:`e_i = u^{SPH}_i - u^{ref}_i` over particles with
volumes :math:`V_i`, each divided by a stated scale :math:`s`:

.. math::
    L_1 = \frac{\sum_i V_i |e_i|}{s \sum_i V_i}, \quad
    L_2 = \frac{1}{s}\sqrt{\frac{\sum_i V_i e_i^2}{\sum_i V_i}}, \quad
    L_\infty = \frac{\max_i |e_i|}{s}.

Observed order: the least-squares slope of :math:`\log E` against
:math:`\log \Delta x` over the whole ladder.

GCI (Roache 1994, J. Fluids Eng. 116, 405-413) on the three finest rungs
:math:`\Delta x_1 < \Delta x_2 < \Delta x_3` with a constant ratio
:math:`r`, for a quantity :math:`E_k`:
:math:`p = \ln|(E_3 - E_2)/(E_2 - E_1)| / \ln r`,
:math:`GCI_{fine} = F_s |E_2 - E_1| / (r^p - 1)`, :math:`F_s = 1.25`, and the
asymptotic-range indicator :math:`GCI_{23} / (r^p\, GCI_{12})`, close to 1 in
the asymptotic range. The harness applies it to the error norm itself, whose
converged value is zero, so the GCI is a band on the finest error that can be
set beside the error measured against the reference.
"""

import math

import numpy as np

NORMS = ("L1", "L2", "Linf")

#: Roache's safety factor for three-grid studies.
GCI_SAFETY_FACTOR = 1.25


def error_norms(computed, reference, scale, weights=None):
    """Normalised L1, L2 and Linf norms of ``computed - reference`` (dict by norm name).

    ``scale`` (same units as the fields, > 0) normalises the errors;
    ``weights`` are particle volumes (uniform when omitted).
    """
    computed = np.asarray(computed, dtype=np.float64).ravel()
    reference = np.asarray(reference, dtype=np.float64).ravel()
    if computed.shape != reference.shape:
        raise ValueError(f"computed and reference differ in shape: {computed.shape} and {reference.shape}")
    if not scale > 0:
        raise ValueError(f"scale = {scale!r}: must be positive")
    weights = np.ones_like(computed) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    error = np.abs(computed - reference)
    total = weights.sum()
    return {
        "L1": float(np.sum(weights * error) / total / scale),
        "L2": float(np.sqrt(np.sum(weights * error**2) / total) / scale),
        "Linf": float(error.max() / scale),
    }


def observed_order(spacings, errors):
    """Least-squares slope of log(error) against log(spacing); NaN if under two usable rungs."""
    spacings = np.asarray(spacings, dtype=np.float64)
    errors = np.asarray(errors, dtype=np.float64)
    usable = (spacings > 0) & (errors > 0) & np.isfinite(errors)
    if usable.sum() < 2:
        return math.nan
    slope, _ = np.polyfit(np.log(spacings[usable]), np.log(errors[usable]), 1)
    return float(slope)


def grid_convergence_index(spacings, values, safety_factor=GCI_SAFETY_FACTOR):
    """Roache's GCI on the three finest rungs.

    Returns a dict with ``order`` (three-grid p), ``ratio`` r, ``gci_fine``,
    ``gci_coarse`` and ``asymptotic_ratio``; entries are NaN where the three
    values do not converge monotonically or fewer than three rungs exist.
    """
    nan = {"order": math.nan, "ratio": math.nan, "gci_fine": math.nan, "gci_coarse": math.nan, "asymptotic_ratio": math.nan}
    spacings = np.asarray(spacings, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if spacings.size < 3:
        return nan
    order = np.argsort(spacings)[:3]
    (h1, h2, h3), (f1, f2, f3) = spacings[order], values[order]
    ratio = h2 / h1
    if not np.isclose(h3 / h2, ratio, rtol=1e-6):
        raise ValueError(f"spacings {spacings.tolist()}: the three finest need a constant ratio for the GCI")
    d21, d32 = f2 - f1, f3 - f2
    if d21 == 0 or d32 == 0 or d32 / d21 <= 0:
        return nan
    p = math.log(abs(d32 / d21)) / math.log(ratio)
    if p <= 0:
        return nan
    gci_fine = safety_factor * abs(d21) / (ratio**p - 1)
    gci_coarse = safety_factor * abs(d32) / (ratio**p - 1)
    return {
        "order": p,
        "ratio": float(ratio),
        "gci_fine": float(gci_fine),
        "gci_coarse": float(gci_coarse),
        "asymptotic_ratio": float(gci_coarse / (ratio**p * gci_fine)),
    }

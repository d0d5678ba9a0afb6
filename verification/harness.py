"""Run verification cases: SPH and reference side by side on a ladder.

For each rung of the level's ladder the case's ``run_rung`` returns normalised
errors and arrays. The harness then

* checks every :class:`~verification.registry.Comparison` against its tolerance: an accuracy
  claim against its fixed target (for a "ladder" claim, the reference's error plus the discretisation
  error extrapolated from the two finest rungs), a regression baseline against its band (failed above
  it, "moved" outside it on either side),
* fits the observed order of every :class:`~verification.registry.OrderCheck`
  by least squares over the ladder and computes the GCI on the three finest rungs,
* stores ``metrics.json`` and ``arrays.npz`` in ``OUT/<case>/`` and a
  ``summary.json`` with provenance in ``OUT/``.

Cases run in separate processes with ``jobs > 1`` (spawned, so that numba's
thread pool is never forked).
"""

import datetime
import hashlib
import json
import math
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from importlib import metadata
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from verification import registry
from verification.metrics import GCI_SAFETY_FACTOR, grid_convergence_index, observed_order

PACKAGES = ("numpy", "numba", "llvmlite", "scipy", "scikit-fem", "fipy", "matplotlib", "h5py", "jinja2", "weasyprint")


def parameter_hash(parameters):
    """sha256 of the canonical JSON of a parameter dict."""
    return hashlib.sha256(json.dumps(parameters, sort_keys=True, default=float).encode()).hexdigest()


def run_case(case, level="ci", out_dir=None, sph_scaling=None, progress=None, study=True):
    """Run one case at ``level``; return its metrics dict (and store it under ``out_dir``).

    ``sph_scaling`` ({parameter: factor}) perturbs the SPH side only.
    ``progress`` is an optional callable ``progress(case_name, message)``.
    ``study=False`` skips the case's extra study (sweeps that carry no
    comparison of their own are only worth running for the report).
    """
    if isinstance(case, str):
        case = registry.get(case)
    parameters = case.parameters(level)
    spacings = case.spacings(level)
    started = time.perf_counter()
    rungs = []
    arrays = {}
    for k, spacing in enumerate(spacings):
        if progress is not None:
            progress(case.name, f"rung {k + 1}/{len(spacings)}, dx = {spacing:g}")
        output = case.run_rung(spacing, parameters, dict(sph_scaling or {}))
        rungs.append(output)
        for key, value in output.arrays.items():
            arrays[f"rung{k}/{key}"] = np.asarray(value)
    comparisons = [_compare(c, rungs, spacings, level) for c in case.comparisons]
    orders = [_order(o, rungs, spacings) for o in case.orders]
    figures = case.figures(rungs, spacings) if case.figures else []
    tables = case.tables(rungs, spacings) if case.tables else []
    notes = []
    if study and case.study is not None:
        if progress is not None:
            progress(case.name, "study")
        extra = case.study(parameters, level, dict(sph_scaling or {}))
        tables = tables + extra.get("tables", [])
        notes = extra.get("notes", [])
        figures = figures + extra.get("figures", [])
        for key, value in extra.get("arrays", {}).items():
            arrays[key] = np.asarray(value)
    metrics = {
        "name": case.name,
        "title": case.title,
        "description": case.description,
        "level": level,
        "parameters": parameters,
        "parameter_hash": parameter_hash(parameters),
        "sph_scaling": dict(sph_scaling or {}),
        "ladder": spacings,
        "rungs": [{"spacing": s, "errors": r.errors, **r.extra} for s, r in zip(spacings, rungs)],
        "comparisons": comparisons,
        "orders": orders,
        "figures": figures,
        "tables": tables,
        "notes": notes,
        "wall_time_s": time.perf_counter() - started,
    }
    metrics.update(verdicts(comparisons, orders))
    metrics["paper_section"] = case.paper_section
    metrics["reference"] = case.reference
    metrics["headline"] = case.headline_label()
    if out_dir is not None:
        _store(Path(out_dir) / case.name, metrics, arrays)
    return metrics


def verdicts(comparisons, orders):
    """The verdicts of a case by kind of check, and overall (``passed``: every check passed)."""
    accuracy = [c for c in comparisons if c["kind"] == registry.ACCURACY]
    baselines = [c for c in comparisons if c["kind"] == registry.REGRESSION]
    return {
        "accuracy_passed": all(c["passed"] for c in accuracy),
        "orders_passed": all(o["passed"] for o in orders),
        "regression_passed": all(c["passed"] for c in baselines),
        "regression_moved": sum(1 for c in baselines if c["moved"]),
        "counts": {"accuracy": len(accuracy), "order": len(orders), "regression": len(baselines)},
        "passed": all(c["passed"] for c in comparisons) and all(o["passed"] for o in orders),
    }


def _compare(comparison, rungs, spacings, level):
    rung = comparison.rung % len(spacings)
    value = rungs[rung].errors[comparison.quantity][comparison.norm]
    record = {
        "label": comparison.label,
        "kind": comparison.kind,
        "quantity": comparison.quantity,
        "norm": comparison.norm,
        "rung": rung,
        "spacing": spacings[rung],
        "value": value,
        "scale": comparison.scale,
        "tolerance_source": comparison.source,
    }
    if comparison.kind == registry.REGRESSION:
        record.update(_baseline_verdict(comparison, value, level))
        return record
    record["basis"] = comparison.basis
    if comparison.basis == "ladder":
        record.update(_ladder_target(comparison, rungs, spacings, level))
    else:
        record["tolerance"] = comparison.tolerance[level]
    record["passed"] = bool(math.isfinite(value) and math.isfinite(record["tolerance"])
                            and value <= record["tolerance"])
    return record


def _baseline_verdict(comparison, value, level):
    """A regression baseline's verdict: failed above the band, "moved" outside it on either side."""
    baseline = comparison.baseline
    measured = baseline.measured[level]
    tolerance = comparison.tolerance[level]
    finite = math.isfinite(value)
    return {
        "tolerance": tolerance,
        "measured": measured,
        "measured_where": baseline.where[level],
        "baseline_date": baseline.date,
        "baseline_commit": baseline.commit,
        "band": registry.REGRESSION_BAND,
        "moved": bool(not finite or value > tolerance or value < measured / registry.REGRESSION_BAND),
        "passed": bool(finite and value <= tolerance),
    }


def _ladder_target(comparison, rungs, spacings, level):
    """The target of a "ladder" claim: reference error + F_s (E_c - E_f) / (r^p - 1) on the two finest rungs."""
    reference_error = comparison.reference_error[level]
    fine_rung = comparison.rung % len(spacings)  # the compared rung; ladders run from coarse to fine
    if fine_rung == 0:
        return {"tolerance": math.nan, "reference_error": reference_error, "extrapolated_discretisation": math.nan}
    fine = rungs[fine_rung].errors[comparison.quantity][comparison.norm]
    coarse = rungs[fine_rung - 1].errors[comparison.quantity][comparison.norm]
    ratio = spacings[fine_rung - 1] / spacings[fine_rung]
    discretisation = max(coarse - fine, 0.0) / (ratio**comparison.order - 1.0)
    target = reference_error + GCI_SAFETY_FACTOR * discretisation
    if comparison.at_most is not None:
        target = min(target, comparison.at_most[level])
    return {
        "tolerance": target,
        "reference_error": reference_error,
        "extrapolated_discretisation": discretisation,
        "extrapolation_order": comparison.order,
    }


def _order(check, rungs, spacings):
    errors = [r.errors[check.quantity][check.norm] for r in rungs]
    observed = observed_order(spacings, errors)
    gci = grid_convergence_index(spacings, errors)
    return {
        "label": check.label,
        "kind": "order",
        "quantity": check.quantity,
        "norm": check.norm,
        "observed": observed,
        "expected": check.expected,
        "minimum": check.minimum,
        "reason": check.reason,
        "passed": bool(math.isfinite(observed) and observed >= check.minimum),
        "spacings": list(spacings),
        "errors": errors,
        "gci_fine": gci["gci_fine"],
        "gci_order": gci["order"],
        "gci_asymptotic_ratio": gci["asymptotic_ratio"],
        "gci_safety_factor": GCI_SAFETY_FACTOR,
    }


def _json_safe(value):
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def _store(directory, metrics, arrays):
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "metrics.json").write_text(json.dumps(_json_safe(metrics), indent=1))
    np.savez_compressed(directory / "arrays.npz", **arrays)


def provenance(command=None):
    """Git commit, package versions and machine, as a JSON-able dict."""
    root = Path(__file__).resolve().parents[1]

    def git(*args):
        try:
            return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""

    packages = {}
    for name in PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = "not installed"
    return {
        "git_commit": git("rev-parse", "HEAD") or "unknown",
        "git_dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "packages": packages,
        "command": command or " ".join(sys.argv),
    }


def _run_in_child(name, level, out_dir, threads):
    if threads:
        import numba

        numba.set_num_threads(threads)
    metrics = run_case(name, level, out_dir)
    return {"name": name, "passed": metrics["passed"], "wall_time_s": metrics["wall_time_s"]}


def run_cases(names, level="ci", out_dir="reports/latest", jobs=1, progress=True, command=None):
    """Run the named cases (all when empty) and write ``summary.json``; return the summary."""
    names = list(names) or registry.names()
    for name in names:
        registry.get(name)  # unknown names fail before anything runs
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    outcomes = {}
    bar = _progress_bar(len(names), progress)
    if jobs <= 1:
        for name in names:
            metrics = run_case(name, level, out_dir, progress=lambda case, msg: bar.set_postfix_str(f"{case}: {msg}"))
            outcomes[name] = {"name": name, "passed": metrics["passed"], "wall_time_s": metrics["wall_time_s"]}
            bar.update(1)
    else:
        threads = max(1, (os.cpu_count() or 1) // jobs)
        with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(_run_in_child, name, level, str(out_dir), threads): name for name in names}
            for future in as_completed(futures):
                outcome = future.result()
                outcomes[outcome["name"]] = outcome
                bar.set_postfix_str(f"{outcome['name']}: {'pass' if outcome['passed'] else 'FAIL'}")
                bar.update(1)
    bar.close()
    summary = {
        "level": level,
        "started": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "wall_time_s": time.perf_counter() - started,
        "passed": all(o["passed"] for o in outcomes.values()),
        "provenance": provenance(command),
        "cases": names,
        "outcomes": [outcomes[n] for n in names],
    }
    (out_dir / "summary.json").write_text(json.dumps(_json_safe(summary), indent=1))
    return summary


def _progress_bar(total, enabled):
    from tqdm import tqdm

    return tqdm(total=total, desc="verification", unit="case", disable=not enabled, file=sys.stderr)

"""What a change did to the verification: two stored runs compared metric by metric and verdict by verdict.

::

    python -m verification compare OLD_DIR NEW_DIR [--tolerance 1e-10] [--cases NAME ...]

(exit status 1 when a comparison, an order check or a case that passed in OLD_DIR fails in NEW_DIR; 2 on bad
arguments)

Each directory is the ``--out`` of ``python -m verification run``: a ``metrics.json`` per case (and an
``arrays.npz`` beside it). For each case found in either run it lists

* every check whose verdict changed: a comparison (matched on its quantity, norm and rung), an order check
  (quantity and norm) or the case itself, with the old and the new value;
* every number of ``metrics.json`` that moved by more than ``tolerance`` relative to the larger of its two
  values (wall times left out: they move with the machine), and every array of ``arrays.npz`` that did,
  with its largest relative change;
* cases, checks and numbers present in one run only.

:func:`compare_runs` returns the same as a :class:`RunComparison` for a caller that wants to test it.
"""

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from verification.registry import stored_kind

#: A key of ``metrics.json`` holding a time of the machine, not a result, contains this (``wall_time_s``,
#: ``k4_mixture_wall_time_s``, ``wall_time_s_s20_e00``, ...); so does the header of a table's timing column.
TIMING_MARK = "wall_time"


def _is_timing(key):
    return TIMING_MARK in str(key)

#: Relative change below which a number counts as unchanged when none is given (-): round-off of a reordered
#: sum in float64 is about 1e-16 per operation; 1e-10 leaves room for a long chain of them.
DEFAULT_TOLERANCE = 1e-10


@dataclass
class CaseComparison:
    """What changed in one case: verdicts (check, old, new), numbers (path, old, new, relative change),
    arrays (name, largest relative change or a reason) and what one run alone holds."""

    name: str
    verdicts: list = field(default_factory=list)
    numbers: list = field(default_factory=list)
    arrays: list = field(default_factory=list)
    only_old: list = field(default_factory=list)
    only_new: list = field(default_factory=list)

    @property
    def changed(self):
        return bool(self.verdicts or self.numbers or self.arrays or self.only_old or self.only_new)

    @property
    def newly_failing(self):
        """The checks that passed in the old run and fail in the new one."""
        return [check for check, old, new in self.verdicts if old is True and new is False]


@dataclass
class RunComparison:
    """The comparison of two runs: per case, and the cases one run alone has."""

    old: Path
    new: Path
    tolerance: float
    cases: list = field(default_factory=list)
    only_old: list = field(default_factory=list)
    only_new: list = field(default_factory=list)

    #: cases that passed in the old run and have no result in the new one
    vanished: list = field(default_factory=list)

    @property
    def newly_failing(self):
        """(case, check) of every check that passed before and fails now; a case that passed and has no
        result in the new run counts as (case, "case")."""
        return ([(case.name, check) for case in self.cases for check in case.newly_failing]
                + [(name, "case") for name in self.vanished])


def _case_names(directory):
    return {path.parent.name for path in Path(directory).glob("*/metrics.json")}


def _relative_change(old, new):
    scale = max(abs(old), abs(new))
    return 0.0 if scale == 0.0 else abs(new - old) / scale


def _without_timing_columns(table):
    """A table of ``metrics.json`` without its wall-time columns."""
    keep = [k for k, column in enumerate(table.get("columns", []))
            if "wall time" not in str(column).lower() and not _is_timing(column)]
    return dict(table, columns=[table["columns"][k] for k in keep],
                rows=[[row[k] for k in keep if k < len(row)] for row in table.get("rows", [])])


def _labelled(entries):
    """A list of checks (dicts with a "quantity") keyed by :func:`_check_label`, repeats numbered."""
    keyed = {}
    for entry in entries:
        label = _check_label(entry)
        count = sum(1 for key in keyed if key == label or key.startswith(label + " #"))
        keyed[label if count == 0 else f"{label} #{count + 1}"] = entry
    return keyed


def _is_check_list(values):
    return bool(values) and all(isinstance(value, dict) and "quantity" in value for value in values)


def _numbers(old, new, path, tolerance, out, only_old, only_new):
    """Walk two JSON values side by side; record moved numbers and keys one of them lacks. Lists of checks
    are matched by their labels, not by position, so that a check added or removed shows as such."""
    if isinstance(old, list) and isinstance(new, list) and (_is_check_list(old) or _is_check_list(new)):
        old, new = _labelled(old), _labelled(new)
    if isinstance(old, dict) and isinstance(new, dict):
        if "columns" in old and "rows" in old and "columns" in new and "rows" in new:
            old, new = _without_timing_columns(old), _without_timing_columns(new)
        for key in old:
            if _is_timing(key):
                continue
            if key not in new:
                only_old.append(f"{path}/{key}")
            elif key == "passed":
                continue  # a verdict, listed as such (_checks)
            else:
                _numbers(old[key], new[key], f"{path}/{key}", tolerance, out, only_old, only_new)
        only_new.extend(f"{path}/{key}" for key in new if key not in old and not _is_timing(key))
    elif isinstance(old, list) and isinstance(new, list):
        for index, (a, b) in enumerate(zip(old, new)):
            _numbers(a, b, f"{path}[{index}]", tolerance, out, only_old, only_new)
        only_old.extend(f"{path}[{index}]" for index in range(len(new), len(old)))
        only_new.extend(f"{path}[{index}]" for index in range(len(old), len(new)))
    elif _is_number(old) and _is_number(new):
        if math.isnan(old) and math.isnan(new):
            return
        change = math.inf if math.isnan(old) or math.isnan(new) else _relative_change(old, new)
        if change > tolerance:
            out.append((path, old, new, change))
    elif old != new:
        out.append((path, old, new, None))  # a text, a switch or a type that changed


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_label(entry):
    """How a check is named: a comparison by kind, quantity, norm and rung, an order check by quantity and norm."""
    if "rung" in entry:
        return f"{stored_kind(entry)} {entry.get('quantity')} ({entry.get('norm')}, rung {entry.get('rung')})"
    return f"order {entry.get('quantity')} ({entry.get('norm')})"


def _checks(metrics):
    """The verdicts of a case: check label -> passed; a label that repeats is numbered (#2, #3, ...)."""
    checks = {"case": metrics.get("passed")}
    for entries in (metrics.get("comparisons", []), metrics.get("orders", [])):
        checks.update({label: entry.get("passed") for label, entry in _labelled(entries).items()})
    return checks


def _array_change(a, b):
    """The largest relative change between two float arrays: 0 where both are NaN or both the same infinity,
    inf where one side alone is NaN or infinite (a blow-up shows), else |b - a| / max(|a|, |b|)."""
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    finite = np.isfinite(a) & np.isfinite(b)
    scale = np.where(finite, np.maximum(np.abs(a), np.abs(b)), 1.0)
    with np.errstate(invalid="ignore"):
        relative = np.where(finite, np.abs(b - a) / np.where(scale > 0.0, scale, 1.0), np.inf)
    relative = np.where(same, 0.0, relative)
    return float(relative.max()) if relative.size else 0.0


def _arrays(old_path, new_path, tolerance):
    if old_path.exists() != new_path.exists():
        return [("arrays.npz", "in one run only")]
    if not old_path.exists():
        return []
    changes = []
    with np.load(old_path) as old, np.load(new_path) as new:
        for name in sorted(set(old.files) | set(new.files)):
            if name not in old.files or name not in new.files:
                changes.append((name, "in one run only"))
                continue
            a, b = old[name], new[name]
            if a.shape != b.shape:
                changes.append((name, f"shape {a.shape} -> {b.shape}"))
            elif a.dtype.kind in "fc":
                largest = _array_change(a, b)
                if largest > tolerance:
                    changes.append((name, largest))
            elif not np.array_equal(a, b):
                changes.append((name, "values differ"))
    return changes


def compare_runs(old, new, tolerance=DEFAULT_TOLERANCE, cases=None):
    """Compare the stored runs in directories ``old`` and ``new`` (see the module docstring); ``cases``
    limits the comparison to those names. Raises ValueError when a directory holds no case."""
    old, new = Path(old), Path(new)
    if not tolerance >= 0.0:
        raise ValueError(f"tolerance = {tolerance!r}: must be a non-negative relative change")
    names_old, names_new = _case_names(old), _case_names(new)
    for directory, names in ((old, names_old), (new, names_new)):
        if not names:
            raise ValueError(f"{directory}: no */metrics.json (expected the --out of python -m verification run)")
    if cases:
        unknown = [name for name in cases if name not in names_old | names_new]
        if unknown:
            raise ValueError(f"cases {', '.join(unknown)}: in neither run")
        names_old &= set(cases)
        names_new &= set(cases)
    result = RunComparison(old, new, tolerance, only_old=sorted(names_old - names_new),
                           only_new=sorted(names_new - names_old))
    for name in result.only_old:
        if json.loads((old / name / "metrics.json").read_text()).get("passed") is True:
            result.vanished.append(name)
    for name in sorted(names_old & names_new):
        metrics_old = json.loads((old / name / "metrics.json").read_text())
        metrics_new = json.loads((new / name / "metrics.json").read_text())
        case = CaseComparison(name)
        checks_old, checks_new = _checks(metrics_old), _checks(metrics_new)
        for check in checks_old:
            if check in checks_new and checks_old[check] != checks_new[check]:
                case.verdicts.append((check, checks_old[check], checks_new[check]))
        _numbers(metrics_old, metrics_new, "", tolerance, case.numbers, case.only_old, case.only_new)
        case.arrays = _arrays(old / name / "arrays.npz", new / name / "arrays.npz", tolerance)
        result.cases.append(case)
    return result


def _verdict(passed):
    return {True: "pass", False: "FAIL", None: "-"}.get(passed, str(passed))


def format_comparison(result, most=20):
    """The comparison as text, at most ``most`` moved numbers per case."""
    lines = [f"{result.old} -> {result.new} (numbers compared at {result.tolerance:g} relative, wall times left out)"]
    for name in result.only_old:
        lines.append(f"{name}: in {result.old} only")
    for name in result.only_new:
        lines.append(f"{name}: in {result.new} only")
    unchanged = [case.name for case in result.cases if not case.changed]
    for case in result.cases:
        if not case.changed:
            continue
        lines.append(f"{case.name}:")
        for check, old, new in case.verdicts:
            lines.append(f"  verdict  {check}: {_verdict(old)} -> {_verdict(new)}")
        for path, old, new, change in case.numbers[:most]:
            how = "changed" if change is None else f"{change:.3g} relative"
            lines.append(f"  moved    {path}: {old!r} -> {new!r} ({how})")
        if len(case.numbers) > most:
            lines.append(f"  ... {len(case.numbers) - most} more numbers moved")
        for name, change in case.arrays:
            text = f"{change:.3g} relative at most" if isinstance(change, float) else change
            lines.append(f"  array    {name}: {text}")
        for path in case.only_old:
            lines.append(f"  only old {path}")
        for path in case.only_new:
            lines.append(f"  only new {path}")
    if unchanged:
        lines.append(f"unchanged ({len(unchanged)}): {', '.join(unchanged)}")
    failing = result.newly_failing
    lines.append(f"{len(failing)} check(s) passed before and fail now" if failing else "no check fails that passed")
    return "\n".join(lines)

"""``python -m verification compare``: two stored runs, what moved and which verdicts changed."""

import json

import numpy as np
import pytest

from verification.__main__ import main
from verification.compare import compare_runs, format_comparison


def _metrics(error=1.0e-3, passed=True, order=2.0, wall=1.0, note="as before"):
    return {
        "name": "case_a", "passed": passed, "wall_time_s": wall,
        "comparisons": [{"quantity": "head", "norm": "L2", "rung": 0, "value": error, "tolerance": 2.0e-3,
                         "passed": passed}],
        "orders": [{"quantity": "head", "norm": "L2", "observed": order, "expected": 2.0, "passed": True}],
        "rungs": [{"spacing": 0.1, "errors": {"head": {"L2": error}}, "k4_wall_time_s": wall}],
        "tables": [{"title": "t", "columns": ["spacing", "error", "wall time (s)"], "rows": [[0.1, error, wall]]}],
        "notes": [note],
    }


def _run(directory, cases):
    for name, (metrics, arrays) in cases.items():
        (directory / name).mkdir(parents=True)
        (directory / name / "metrics.json").write_text(json.dumps(metrics))
        np.savez(directory / name / "arrays.npz", **arrays)
    return directory


def test_identical_runs_but_for_wall_times_are_unchanged(tmp_path):
    old = _run(tmp_path / "old", {"case_a": (_metrics(wall=1.0), {"x": np.arange(3.0)})})
    new = _run(tmp_path / "new", {"case_a": (_metrics(wall=7.0), {"x": np.arange(3.0)})})
    result = compare_runs(old, new, tolerance=0.0)
    assert not result.cases[0].changed and not result.newly_failing
    assert "unchanged (1): case_a" in format_comparison(result)


def test_moved_numbers_arrays_and_verdicts_are_listed(tmp_path):
    old = _run(tmp_path / "old", {"case_a": (_metrics(), {"x": np.arange(3.0)}),
                                  "gone": (_metrics(), {})})
    new = _run(tmp_path / "new", {"case_a": (_metrics(error=3.0e-3, passed=False, note="new"),
                                             {"x": np.arange(3.0) + [0.0, 0.0, 1e-6]}),
                                  "added": (_metrics(), {})})
    result = compare_runs(old, new)
    assert result.only_old == ["gone"] and result.only_new == ["added"]
    case = result.cases[0]
    assert ("case", True, False) in case.verdicts
    assert ("comparison head (L2, rung 0)", True, False) in case.verdicts
    paths = {path for path, *_ in case.numbers}
    assert {"/comparisons[0]/value", "/rungs[0]/errors/head/L2", "/tables[0]/rows[0][1]", "/notes[0]"} <= paths
    moved = {path: change for path, _, _, change in case.numbers}
    assert moved["/comparisons[0]/value"] == pytest.approx(2.0 / 3.0)
    assert [name for name, _ in case.arrays] == ["x"] and case.arrays[0][1] == pytest.approx(1e-6 / 2.000001)
    assert result.newly_failing == [("case_a", "case"), ("case_a", "comparison head (L2, rung 0)")]
    text = format_comparison(result)
    assert "verdict  comparison head (L2, rung 0): pass -> FAIL" in text
    assert "2 check(s) passed before and fail now" in text


def test_a_change_below_the_tolerance_is_unchanged(tmp_path):
    old = _run(tmp_path / "old", {"case_a": (_metrics(error=1.0e-3), {})})
    new = _run(tmp_path / "new", {"case_a": (_metrics(error=1.0e-3 * (1 + 1e-12)), {})})
    assert not compare_runs(old, new, tolerance=1e-10).cases[0].changed
    assert compare_runs(old, new, tolerance=0.0).cases[0].changed


def test_the_command_exits_1_on_a_newly_failing_check_and_2_on_a_bad_directory(tmp_path, capsys):
    old = _run(tmp_path / "old", {"case_a": (_metrics(), {})})
    new = _run(tmp_path / "new", {"case_a": (_metrics(passed=False), {})})
    assert main(["compare", str(old), str(old)]) == 0
    assert main(["compare", str(old), str(new)]) == 1
    assert "pass -> FAIL" in capsys.readouterr().out
    assert main(["compare", str(old), str(tmp_path / "empty")]) == 2
    assert "no */metrics.json" in capsys.readouterr().err
    assert main(["compare", str(old), str(new), "--cases", "nonsense"]) == 2

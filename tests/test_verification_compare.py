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
    assert ("accuracy head (L2, rung 0)", True, False) in case.verdicts
    paths = {path for path, *_ in case.numbers}
    value = "/comparisons/accuracy head (L2, rung 0)/value"
    assert {value, "/rungs[0]/errors/head/L2", "/tables[0]/rows[0][1]", "/notes[0]"} <= paths
    moved = {path: change for path, _, _, change in case.numbers}
    assert moved[value] == pytest.approx(2.0 / 3.0)
    assert [name for name, _ in case.arrays] == ["x"] and case.arrays[0][1] == pytest.approx(1e-6 / 2.000001)
    # a case that passed and has no result now counts as failing
    assert result.newly_failing == [("case_a", "case"), ("case_a", "accuracy head (L2, rung 0)"), ("gone", "case")]
    text = format_comparison(result)
    assert "verdict  accuracy head (L2, rung 0): pass -> FAIL" in text
    assert "3 check(s) passed before and fail now" in text


def test_an_array_that_turns_nan_or_infinite_has_moved_and_equal_infinities_have_not(tmp_path):
    before = {"x": np.array([1.0, 2.0, np.inf, np.nan])}
    old = _run(tmp_path / "old", {"case_a": (_metrics(), before)})
    for changed in ([1.0, np.nan, np.inf, np.nan], [1.0, 2.0, -np.inf, np.nan], [np.inf, 2.0, np.inf, np.nan]):
        new = _run(tmp_path / f"new{len(list(tmp_path.iterdir()))}", {"case_a": (_metrics(), {"x": np.array(changed)})})
        assert compare_runs(old, new).cases[0].arrays == [("x", np.inf)]
    same = _run(tmp_path / "same", {"case_a": (_metrics(), before)})
    assert not compare_runs(old, same, tolerance=0.0).cases[0].changed


def test_checks_are_matched_by_their_labels(tmp_path):
    twice = _metrics()
    twice["comparisons"].append(dict(twice["comparisons"][0], tolerance=1.0e-4, passed=False))
    old = _run(tmp_path / "old", {"case_a": (twice, {})})
    # the loose one of the two like-named checks fails now too, and a check is inserted in front of them
    changed = _metrics()
    changed["comparisons"] = ([{"quantity": "flux", "norm": "L2", "rung": 0, "value": 1.0, "passed": True}]
                              + [dict(twice["comparisons"][0], passed=False), twice["comparisons"][1]])
    new = _run(tmp_path / "new", {"case_a": (changed, {})})
    case = compare_runs(old, new).cases[0]
    assert case.verdicts == [("accuracy head (L2, rung 0)", True, False)]
    assert case.only_new == ["/comparisons/accuracy flux (L2, rung 0)"]
    assert not case.numbers  # nothing moved: the checks were matched by label, not by position
    assert ("accuracy head (L2, rung 0)", True, False) in case.verdicts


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


def test_a_missing_array_file_and_a_changed_switch_are_listed(tmp_path):
    old = _run(tmp_path / "old", {"case_a": (dict(_metrics(), parameters={"self_weight": True}), {"x": np.ones(2)})})
    new = tmp_path / "new" / "case_a"
    new.mkdir(parents=True)
    (new / "metrics.json").write_text(json.dumps(dict(_metrics(), parameters={"self_weight": False})))
    case = compare_runs(old, tmp_path / "new").cases[0]
    assert case.arrays == [("arrays.npz", "in one run only")]
    assert ("/parameters/self_weight", True, False, None) in case.numbers

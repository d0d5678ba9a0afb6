"""The harness command line: list, run (exit status gates a pipeline), report."""

import json

import pytest

from verification import __main__ as cli
from verification import harness


def test_list_names_every_case(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert "advection_gaussian" in out and "seepage_infiltration_1d" in out


def test_unknown_case_is_refused(capsys, tmp_path):
    assert cli.main(["run", "no_such_case", "--out", str(tmp_path / "out")]) == 2
    assert "unknown case" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_run_writes_metrics_summary_and_report(tmp_path):
    out = tmp_path / "out"
    assert cli.main(["run", "operators_1d_regular", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["passed"] and summary["provenance"]["packages"]["numba"]
    metrics = json.loads((out / "operators_1d_regular" / "metrics.json").read_text())
    assert metrics["orders"][0]["observed"] > 1.8
    assert (out / "report.html").exists() and (out / "report.pdf").exists()


def test_a_failing_comparison_gives_exit_status_one(tmp_path, monkeypatch):
    real = harness.run_cases

    def failing(*arguments, **options):
        summary = real(*arguments, **options)
        summary["passed"] = False
        summary["outcomes"][0]["passed"] = False
        return summary

    monkeypatch.setattr(harness, "run_cases", failing)
    assert cli.main(["run", "operators_1d_regular", "--out", str(tmp_path / "out"), "--quiet", "--no-report"]) == 1


def test_jobs_run_cases_in_processes(tmp_path):
    summary = harness.run_cases(["operators_1d_regular", "operators_2d_regular"], "ci", tmp_path, jobs=2, progress=False)
    assert summary["passed"]
    assert {o["name"] for o in summary["outcomes"]} == {"operators_1d_regular", "operators_2d_regular"}


def test_implicit_solver_benchmark_prints_every_solver(capsys):
    from verification.bench import run_implicit_solver_benchmark

    run_implicit_solver_benchmark([400], repeats=1, steps=(10.0,))
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("400")]
    assert len(rows) == 1
    residuals = [float(value) for value in rows[0][3::2]]  # direct, gmres and amg
    assert len(residuals) == 3 and max(residuals) <= 1e-10


def test_coupled_implicit_benchmark_prints_both_modes(capsys):
    from verification.bench import run_coupled_implicit_benchmark

    run_coupled_implicit_benchmark([400, 10**6], repeats=1, steps=5)
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("400")]
    assert [row[1] for row in rows] == ["explicit", "implicit"]  # and the size above ``largest`` is skipped
    # the implicit step is the longer one (Eq. 83 at the drained wave speed against Eqs. 83-85)
    assert float(rows[1][2]) > float(rows[0][2])


def test_coupled_benchmark_times_the_step_with_erosion(capsys):
    from verification.bench import run_coupled_benchmark

    run_coupled_benchmark([400], [1], repeats=1, steps=5, check_every=5)
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("400")]
    states = [" ".join(row[2:-4]) for row in rows]
    assert states == ["at rest", "moving", "erosion"]
    plain, eroding = int(rows[1][-1]), int(rows[2][-1])
    # the erosion fields: 7 scalars and 2 vectors per particle; the 1 kB per particle holds
    assert plain < eroding <= 1024


def test_coupled_pass_benchmark_prints_each_pass(capsys):
    from verification.bench import run_coupled_pass_benchmark

    run_coupled_pass_benchmark([400], [1], repeats=2, steps=5, check_every=5)
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("400")]
    assert len(rows) == 1
    step, *passes, rest = (float(value) for value in rows[0][2:])
    # each pass takes time. Whether the passes, timed alone, sum to less than the step is a timing claim, which
    # belongs to the benchmark's figures, not to a test (house rule 3): at 400 particles it failed once in CI,
    # 0.271 ms for the passes against 0.241 ms for a step timed once
    assert step > 0.0 and all(value > 0.0 for value in passes)
    # six printed values, each rounded to 0.001 ms: their sum may be off by 6 x 0.0005 ms (2e-3 failed once
    # on a busy machine: 0.086 against 0.088)
    assert rest == pytest.approx(step - sum(passes), abs=3.0e-3 + 1e-9)


def test_seepage_benchmark_prints_the_rigid_loop(capsys):
    from verification.bench import run_seepage_benchmark

    run_seepage_benchmark([400], [1], repeats=1, steps=5)
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("rigid seepage loop")
    assert len(lines[-1].split()) == 4 and int(lines[-1].split()[0]) == 400

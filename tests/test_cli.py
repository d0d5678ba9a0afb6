"""Tests of the command line (``sph run``, ``sph cases``, ``sph show``)."""

import subprocess
import sys
import types

import numpy as np
import pytest

from sph.cli import main
from sph.io.case import case_path, load_case
from sph.io.results import ResultWriter, open_result

BAD_CASE = """
[case]
name = "bad"
physics = "advection"

[domain]
dimension = 1
lower = [0.0]
upper = [1.0]
spacing = 0.01
jitter = 0.6

[time]
time_step = 0.001
end_time = 1.0

[advection]
velocity = [0.1]
profile = "gaussian"
centre = [0.5]
width = 0.05
"""


class FakeSimulationError(RuntimeError):
    """Stands in for sph.simulation.SimulationError."""


@pytest.fixture
def fake_simulation(monkeypatch):
    """Replace sph.simulation by a stub that records its call and writes a one-snapshot result."""
    calls = []
    module = types.ModuleType("sph.simulation")
    module.SimulationError = FakeSimulationError

    def run(case, out=None, overwrite=False, progress=False):
        calls.append({"case": case, "out": out, "overwrite": overwrite, "progress": progress})
        if case.advection.amplitude == 2.0:
            raise FakeSimulationError("concentration is not finite at step 12")
        with ResultWriter(out, case, ["concentration"], case.domain.dimension, overwrite=overwrite) as writer:
            writer.write_snapshot(0.0, np.array([[0.1], [0.2]]), {"concentration": np.array([1.0, 0.5])})
        return open_result(out)

    module.run = run
    monkeypatch.setitem(sys.modules, "sph.simulation", module)
    return calls


def write_result(directory):
    """A small completed result with two snapshots."""
    case = load_case(case_path("advection_gaussian"))
    with ResultWriter(directory, case, ["concentration"], 1) as writer:
        for k, time in enumerate((0.0, 29.41176)):
            writer.write_snapshot(time, np.array([[0.1], [0.2], [0.3]]), {"concentration": np.array([0.0, 1.0, k])})
        writer.finish(wall_time_s=0.25, steps=58824)


def test_cases_lists_shipped(capsys):
    assert main(["cases"]) == 0
    output = capsys.readouterr().out
    assert "advection_gaussian" in output and "advection_top_hat" in output


def test_bad_case_file_returns_2_and_creates_nothing(tmp_path, capsys, fake_simulation):
    path = tmp_path / "bad.toml"
    path.write_text(BAD_CASE, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "error:" in captured.err
    assert "domain.jitter = 0.6" in captured.err
    assert "Traceback" not in captured.err
    assert not out.exists()
    assert fake_simulation == []


def test_unknown_case_name_returns_2(tmp_path, capsys):
    assert main(["run", "no_such_case", "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert "no_such_case" in error and "advection_gaussian" in error
    assert not (tmp_path / "out").exists()


def test_missing_case_file_returns_2(tmp_path, capsys):
    assert main(["run", str(tmp_path / "absent.toml"), "--out", str(tmp_path / "out")]) == 2
    assert "absent.toml" in capsys.readouterr().err


def test_existing_result_returns_2(tmp_path, capsys, fake_simulation):
    write_result(tmp_path)
    before = (tmp_path / "result.h5").read_bytes()
    assert main(["run", "advection_gaussian", "--out", str(tmp_path)]) == 2
    assert "result.h5" in capsys.readouterr().err
    assert (tmp_path / "result.h5").read_bytes() == before
    assert fake_simulation == []


def test_run_calls_simulation(tmp_path, capsys, fake_simulation):
    out = tmp_path / "out"
    assert main(["run", "advection_gaussian", "--out", str(out)]) == 0
    (call,) = fake_simulation
    assert call["case"].case.name == "advection_gaussian"
    assert str(call["out"]) == str(out)
    assert call["overwrite"] is False and call["progress"] is True
    assert open_result(out).status == "completed"
    assert "advection_gaussian" in capsys.readouterr().out


def test_run_overwrite_quiet_and_case_path(tmp_path, capsys, fake_simulation):
    out = tmp_path / "out"
    write_result(out)
    path = str(case_path("advection_top_hat"))
    assert main(["run", path, "--out", str(out), "--overwrite", "--quiet"]) == 0
    (call,) = fake_simulation
    assert call["overwrite"] is True and call["progress"] is False
    assert call["case"].case.name == "advection_top_hat"
    assert capsys.readouterr().out == ""


def test_run_threads(tmp_path, monkeypatch, fake_simulation):
    import sph.core.jit

    requested = []
    monkeypatch.setattr(sph.core.jit, "set_threads", lambda count: requested.append(count) or 1)
    assert main(["run", "advection_gaussian", "--out", str(tmp_path / "out"), "--threads", "2", "--quiet"]) == 0
    assert requested == [2]


def test_run_bad_threads_returns_2(tmp_path, capsys, fake_simulation):
    assert main(["run", "advection_gaussian", "--out", str(tmp_path / "out"), "--threads", "0"]) == 2
    assert "--threads" in capsys.readouterr().err
    assert fake_simulation == []


def test_simulation_failure_returns_3(tmp_path, capsys, fake_simulation):
    lines = [
        '[case]\nname = "unstable"\nphysics = "advection"',
        "[domain]\ndimension = 1\nlower = [0.0]\nupper = [1.5]\nspacing = 0.01",
        "[time]\ntime_step = 0.0005\nend_time = 1.0",
        "[advection]\nvelocity = [0.0085]\nprofile = \"gaussian\"\ncentre = [0.3]\nwidth = 0.05\namplitude = 2.0",
    ]
    path = tmp_path / "unstable.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 3
    assert "error: concentration is not finite at step 12" in capsys.readouterr().err


def test_show_summarises(tmp_path, capsys):
    write_result(tmp_path)
    assert main(["show", str(tmp_path)]) == 0
    output = capsys.readouterr().out
    assert "advection_gaussian" in output
    assert "completed" in output
    assert "29.4118" in output
    assert "concentration" in output
    assert "wall_time_s" in output


def test_show_missing_returns_2(tmp_path, capsys):
    assert main(["show", str(tmp_path)]) == 2
    assert "result.h5" in capsys.readouterr().err


def test_usage_error_returns_2(capsys):
    assert main([]) == 2
    assert main(["run", "advection_gaussian"]) == 2  # --out is required


def test_python_dash_m():
    completed = subprocess.run(
        [sys.executable, "-m", "sph", "cases"], capture_output=True, text=True, timeout=120, check=False
    )
    assert completed.returncode == 0, completed.stderr
    assert "advection_gaussian" in completed.stdout

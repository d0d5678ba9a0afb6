"""Tests of the command line (``sph run``, ``sph cases``, ``sph show``)."""

import errno
import os
import re
import signal
import subprocess
import sys
import types
from time import sleep

import h5py
import numpy as np
import pytest

from sph.cli import main
from sph.io.case import case_path, load_case
from sph.io.results import LOCK_FILE, ResultWriter, open_result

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


#: amplitude of the fake run's case -> what stops it after its first snapshot
FAKE_STOPS = {
    3.0: lambda out: OSError(errno.ENOSPC, "No space left on device", str(out / "vtk" / "snapshot_00001.vtu")),
    4.0: lambda out: KeyboardInterrupt(),
    5.0: "sigterm",
    6.0: lambda out: MemoryError(),
}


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
        if case.advection.amplitude == 7.0:  # the writer cannot create the directory (e.g. in /proc)
            raise FileNotFoundError(errno.ENOENT, "No such file or directory", str(out))
        with ResultWriter(out, case, ["concentration"], case.domain.dimension, overwrite=overwrite) as writer:
            writer.write_snapshot(0.0, np.array([[0.1], [0.2]]), {"concentration": np.array([1.0, 0.5])})
            # other amplitudes stand for what can stop a run after its first snapshot
            stop = FAKE_STOPS.get(case.advection.amplitude)
            if stop == "sigterm":
                os.kill(os.getpid(), signal.SIGTERM)  # the handler of `sph run` raises at the next bytecode
                sleep(5.0)
            elif stop is not None:
                raise stop(out)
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


def case_file(directory, amplitude):
    """A small advection case file whose amplitude picks what the fake run does."""
    lines = [
        '[case]\nname = "stopped"\nphysics = "advection"',
        "[domain]\ndimension = 1\nlower = [0.0]\nupper = [1.5]\nspacing = 0.01",
        "[time]\ntime_step = 0.0005\nend_time = 1.0",
        '[advection]\nvelocity = [0.0085]\nprofile = "gaussian"\ncentre = [0.3]\nwidth = 0.05',
        f"amplitude = {amplitude}",
    ]
    path = directory / f"case_{amplitude}.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


def one_error_line(captured):
    """The single ``error: ...`` line on stderr (no traceback, nothing else)."""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
    return lines[0]


# --- the output directory: refused with a one-line message before anything is written ----------------------------


def test_out_below_a_file_returns_2(tmp_path, capsys, fake_simulation):
    (tmp_path / "plain").write_text("a file")
    assert main(["run", "advection_gaussian", "--out", str(tmp_path / "plain" / "run")]) == 2
    line = one_error_line(capsys.readouterr())
    assert line.startswith("error: --out: ") and "plain/run' cannot be created" in line and "is a file" in line
    assert fake_simulation == []


@pytest.mark.parametrize("overwrite", [[], ["--overwrite"]])
def test_stray_files_in_out_return_2(tmp_path, capsys, fake_simulation, overwrite):
    write_result(tmp_path)
    (tmp_path / "thesis.tex").write_text("mine")
    assert main(["run", "advection_gaussian", "--out", str(tmp_path), *overwrite]) == 2
    line = one_error_line(capsys.readouterr())
    assert "not part of an sph result: thesis.tex" in line
    assert (tmp_path / "thesis.tex").read_text() == "mine" and len(open_result(tmp_path)) == 2
    assert fake_simulation == []


def test_permission_denied_and_read_only_return_2(tmp_path, capsys, monkeypatch, fake_simulation):
    monkeypatch.setattr(os, "access", lambda path, mode: False)  # the tests run as root, who may write anywhere
    assert main(["run", "advection_gaussian", "--out", str(tmp_path / "run")]) == 2
    assert "no permission to write in" in one_error_line(capsys.readouterr())
    monkeypatch.setattr(os, "statvfs", lambda path: types.SimpleNamespace(f_flag=os.ST_RDONLY))
    assert main(["run", "advection_gaussian", "--out", str(tmp_path / "run")]) == 2
    assert "is on a read-only file system" in one_error_line(capsys.readouterr())
    assert fake_simulation == [] and not (tmp_path / "run").exists()


# --- what stops a run: one line, the exit code, and the status the result records --------------------------------


@pytest.mark.parametrize(
    "amplitude, code, message, status",
    [
        (3.0, 4, "writing the result in", "failed: [Errno 28] No space left on device"),
        (4.0, 130, "error: interrupted by Ctrl-C", "interrupted: KeyboardInterrupt"),
        (5.0, 143, "error: interrupted by SIGTERM", "interrupted: SIGTERM"),
        (6.0, 3, "out of memory (MemoryError)", "failed: MemoryError"),
    ],
)
def test_stopped_run_exit_code_and_status(tmp_path, capsys, fake_simulation, amplitude, code, message, status):
    out = tmp_path / "out"
    previous = signal.getsignal(signal.SIGTERM)
    assert main(["run", case_file(tmp_path, amplitude), "--out", str(out)]) == code
    assert signal.getsignal(signal.SIGTERM) is previous  # the handler of `sph run` is removed again
    line = one_error_line(capsys.readouterr())
    assert message in line
    if amplitude == 3.0:
        assert "snapshot_00001.vtu': No space left on device" in line
    result = open_result(out)
    assert result.status.startswith(status) and len(result) == 1
    assert not (out / LOCK_FILE).exists()


# --- sph show: unreadable and unfinished results -----------------------------------------------------------------


def test_show_corrupt_foreign_and_absent_return_2(tmp_path, capsys):
    (tmp_path / "corrupt").mkdir()
    (tmp_path / "corrupt" / "result.h5").write_bytes(b"\x89HDF\r\n" + b"\x00" * 100)
    assert main(["show", str(tmp_path / "corrupt")]) == 2
    line = one_error_line(capsys.readouterr())
    assert "corrupt/result.h5' is not a readable HDF5 file" in line
    with h5py.File(tmp_path / "foreign.h5", "w") as file:
        file["x"] = np.arange(4)
    assert main(["show", str(tmp_path / "foreign.h5")]) == 2
    assert "foreign.h5' is an HDF5 file but not an sph result (no attribute 'case_toml_json')" in one_error_line(
        capsys.readouterr())
    assert main(["show", str(tmp_path / "nowhere")]) == 2
    assert "nowhere' holds no result: no result file" in one_error_line(capsys.readouterr())


def test_show_reports_a_dead_writer_as_interrupted(tmp_path, capsys):
    write_result(tmp_path)
    with h5py.File(tmp_path / "result.h5", "a") as file:
        file.attrs["status"] = "running"  # as a process killed before it could write its status leaves it
    assert main(["show", str(tmp_path)]) == 0
    (status,) = [line for line in capsys.readouterr().out.splitlines() if line.startswith("status ")]
    assert status.split(None, 1)[1].startswith("interrupted: the writer ended without closing the file")


@pytest.mark.parametrize("command", ["cases", "show"])
def test_closed_stdout_exits_quietly(tmp_path, command):
    write_result(tmp_path)
    reader, writer = os.pipe()
    os.close(reader)  # as `sph show DIR | head` after head has exited
    arguments = [command] + ([str(tmp_path)] if command == "show" else [])
    try:
        completed = subprocess.run([sys.executable, "-m", "sph", *arguments], stdout=writer, stderr=subprocess.PIPE,
                                   text=True, timeout=120, check=False)
    finally:
        os.close(writer)
    assert completed.returncode == 141
    assert completed.stderr == ""


def test_tiny_real_run_and_overwrite(tmp_path, capsys):
    text = case_path("advection_gaussian").read_text(encoding="utf-8")
    text = re.sub(r"(?m)^end_time = .*$", "end_time = 0.05", text)
    text = re.sub(r"(?m)^output_times = .*$", "output_times = [0.0, 0.025, 0.05]", text)
    path = tmp_path / "short.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    assert main(["run", str(path), "--out", str(out), "--quiet", "--overwrite"]) == 0
    result = open_result(out)
    assert result.status == "completed" and len(result) == 3
    assert sorted(entry.name for entry in tmp_path.iterdir()) == ["out", "short.toml"]
    assert sorted(entry.name for entry in out.iterdir()) == ["result.h5", "vtk"]
    assert capsys.readouterr().err == ""


def test_writer_that_cannot_start_returns_2(tmp_path, capsys, fake_simulation):
    assert main(["run", case_file(tmp_path, 7.0), "--out", str(tmp_path / "out")]) == 2
    line = one_error_line(capsys.readouterr())
    assert line.startswith("error: --out: '") and "out': No such file or directory; nothing was written" in line

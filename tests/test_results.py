"""Tests of result files: HDF5 snapshots, VTK output, reading back."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import types
import xml.etree.ElementTree as ElementTree

import h5py
import meshio
import numpy as np
import pytest

from sph.io.case import case_path, load_case
from sph.io.results import (
    LOCK_FILE,
    Result,
    ResultData,
    ResultFileError,
    ResultWriter,
    RunInterrupted,
    check_output_directory,
    exception_status,
    open_result,
)

TIMES = (0.0, 0.5, 1.25)


@pytest.fixture(scope="module")
def case():
    return load_case(case_path("advection_gaussian"))


def snapshot(k, count=6, dimension=2):
    """Positions and fields of a made-up snapshot ``k``."""
    rng = np.random.default_rng(k)
    positions = rng.uniform(0.0, 1.0, size=(count, dimension))
    fields = {"concentration": rng.uniform(size=count), "volume": np.full(count, 1.0e-4 * (k + 1))}
    return positions, fields


def write_three(directory, case, **options):
    """Write three snapshots and finish; return what was written."""
    written = []
    with ResultWriter(directory, case, ["concentration", "volume"], 2, **options) as writer:
        for k, time in enumerate(TIMES):
            positions, fields = snapshot(k)
            assert writer.write_snapshot(time, positions, fields) == k
            written.append((positions, fields))
        writer.finish(wall_time_s=1.5, steps=2500)
    return written


def test_three_snapshots_read_back_equal(tmp_path, case):
    written = write_three(tmp_path / "out", case)
    result = open_result(tmp_path / "out")
    assert isinstance(result, Result) and isinstance(result, ResultData)
    np.testing.assert_array_equal(result.times, TIMES)
    assert len(result) == 3
    assert result.field_names == ("concentration", "volume")
    assert result.dimension == 2 and result.particle_count == 6
    for k, (positions, fields) in enumerate(written):
        np.testing.assert_array_equal(result.positions(k), positions)
        for name, values in fields.items():
            np.testing.assert_array_equal(result.field(name, k), values)
    np.testing.assert_array_equal(result.positions(-1), written[-1][0])
    assert result.status == "completed"
    assert result.case == case.to_dict()
    assert result.attrs["parameter_hash"] == case.parameter_hash()
    assert result.attrs["wall_time_s"] == 1.5 and result.attrs["steps"] == 2500
    assert result.attrs["sph_version"]
    assert "advection_gaussian" in repr(result) and "completed" in repr(result)


def test_layout_of_hdf5_file(tmp_path, case):
    write_three(tmp_path, case)
    with h5py.File(tmp_path / "result.h5", "r") as file:
        assert file["times"].shape == (3,) and file["times"].maxshape == (None,)
        assert file["positions"].shape == (3, 6, 2) and file["positions"].maxshape[0] is None
        assert file["fields/concentration"].shape == (3, 6)
        for key in ("case_toml_json", "parameter_hash", "status", "sph_version"):
            assert key in file.attrs


def test_snapshot_index_is_nearest(tmp_path, case):
    write_three(tmp_path, case)
    result = open_result(tmp_path)
    assert result.snapshot_index(-3.0) == 0
    assert result.snapshot_index(0.7) == 1
    assert result.snapshot_index(1.0) == 2
    assert result.snapshot_index(99.0) == 2


def test_unknown_field_and_index(tmp_path, case):
    write_three(tmp_path, case)
    result = open_result(tmp_path)
    with pytest.raises(KeyError, match="concentration, volume"):
        result.field("pressure", 0)
    with pytest.raises(IndexError, match="3 snapshot"):
        result.positions(3)


def test_refuses_to_overwrite(tmp_path, case):
    write_three(tmp_path, case)
    before = (tmp_path / "result.h5").read_bytes()
    with pytest.raises(FileExistsError, match="result.h5"):
        ResultWriter(tmp_path, case, ["concentration"], 2)
    assert (tmp_path / "result.h5").read_bytes() == before
    assert len(open_result(tmp_path)) == 3


def test_refusal_creates_nothing(tmp_path, case):
    target = tmp_path / "new"
    target.mkdir()
    (target / "result.h5").write_bytes(b"not really hdf5")
    with pytest.raises(FileExistsError):
        ResultWriter(target, case, ["concentration"], 2)
    assert sorted(path.name for path in target.iterdir()) == ["result.h5"]


def test_overwrite_replaces(tmp_path, case):
    write_three(tmp_path, case)
    with ResultWriter(tmp_path, case, ["concentration"], 2, overwrite=True) as writer:
        positions, fields = snapshot(0)
        writer.write_snapshot(0.0, positions, {"concentration": fields["concentration"]})
    result = open_result(tmp_path)
    assert len(result) == 1 and result.field_names == ("concentration",)
    assert sorted(path.name for path in (tmp_path / "vtk").glob("*.vtu")) == ["snapshot_00000.vtu"]


def test_failure_sets_status_and_keeps_snapshots(tmp_path, case):
    with pytest.raises(RuntimeError, match="blew up"):
        with ResultWriter(tmp_path, case, ["concentration", "volume"], 2) as writer:
            for k in range(2):
                positions, fields = snapshot(k)
                writer.write_snapshot(TIMES[k], positions, fields)
            raise RuntimeError("concentration blew up at step 7")
    assert writer.closed
    result = open_result(tmp_path)
    assert result.status == "failed: concentration blew up at step 7"
    assert len(result) == 2
    np.testing.assert_array_equal(result.positions(1), snapshot(1)[0])


def test_leaving_block_without_finish_completes(tmp_path, case):
    with ResultWriter(tmp_path, case, ["concentration", "volume"], 2) as writer:
        positions, fields = snapshot(0)
        writer.write_snapshot(0.0, positions, fields)
    assert open_result(tmp_path).status == "completed"


def test_snapshot_is_on_disk_before_finish(tmp_path, case):
    with ResultWriter(tmp_path, case, ["concentration", "volume"], 2) as writer:
        positions, fields = snapshot(0)
        writer.write_snapshot(0.0, positions, fields)
        # A copy of the file as it is on disk now, as a crash would leave it.
        shutil.copyfile(tmp_path / "result.h5", tmp_path / "copy.h5")
        with h5py.File(tmp_path / "copy.h5", "r") as file:
            assert file["times"].shape == (1,)
            assert file.attrs["status"] == "running"


def test_bad_snapshots_rejected(tmp_path, case):
    with ResultWriter(tmp_path, case, ["concentration", "volume"], 2) as writer:
        positions, fields = snapshot(0)
        with pytest.raises(ValueError, match="missing"):
            writer.write_snapshot(0.0, positions, {"concentration": fields["concentration"]})
        with pytest.raises(ValueError, match="shape"):
            writer.write_snapshot(0.0, positions[:, :1], fields)
        writer.write_snapshot(0.0, positions, fields)
        with pytest.raises(ValueError, match="later"):
            writer.write_snapshot(0.0, positions, fields)
        with pytest.raises(ValueError, match="particles"):
            writer.write_snapshot(1.0, positions[:3], {name: values[:3] for name, values in fields.items()})


def test_vtu_files_and_collection(tmp_path, case):
    written = write_three(tmp_path, case)
    vtk = tmp_path / "vtk"
    names = [f"snapshot_{k:05d}.vtu" for k in range(3)]
    for name in names:
        assert (vtk / name).is_file()
    root = ElementTree.parse(vtk / "result.pvd").getroot()
    assert root.get("type") == "Collection"
    datasets = root.findall("./Collection/DataSet")
    assert [item.get("file") for item in datasets] == names
    assert [float(item.get("timestep")) for item in datasets] == list(TIMES)

    mesh = meshio.read(vtk / names[2])
    positions, fields = written[2]
    assert mesh.points.shape == (6, 3)
    np.testing.assert_allclose(mesh.points[:, :2], positions)
    np.testing.assert_array_equal(mesh.points[:, 2], 0.0)
    np.testing.assert_allclose(mesh.point_data["concentration"], fields["concentration"])
    assert mesh.cells[0].type == "vertex" and len(mesh.cells[0].data) == 6


def test_in_memory_result_and_save(tmp_path, case):
    positions = [snapshot(k)[0] for k in range(3)]
    concentration = [snapshot(k)[1]["concentration"] for k in range(3)]
    result = Result(TIMES, positions, {"concentration": concentration}, case.to_dict(), "completed", {"steps": 9})
    assert result.positions(1).shape == (6, 2)
    with pytest.raises(ValueError):
        result.positions(0)[0, 0] = 5.0  # read-only
    result.save(tmp_path / "saved")
    again = open_result(tmp_path / "saved")
    np.testing.assert_array_equal(again.field("concentration", 2), concentration[2])
    assert again.attrs["steps"] == 9 and again.status == "completed"


def test_result_shape_checks():
    with pytest.raises(ValueError, match="positions"):
        Result([0.0, 1.0], np.zeros((1, 4, 2)), {})
    with pytest.raises(ValueError, match="fields"):
        Result([0.0], np.zeros((1, 4, 2)), {"c": np.zeros((1, 3))})


def test_open_missing_result(tmp_path):
    with pytest.raises(FileNotFoundError, match="result.h5"):
        open_result(tmp_path)


# --- status, liveness lock and heartbeat -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "error, status",
    [
        (KeyboardInterrupt(), "interrupted: KeyboardInterrupt"),
        (RunInterrupted("SIGTERM"), "interrupted: SIGTERM"),
        (SystemExit(1), "interrupted: SystemExit(1)"),
        (MemoryError(), "failed: MemoryError"),
    ],
)
def test_interrupt_and_failure_statuses(tmp_path, case, error, status):
    with pytest.raises(type(error)):
        with ResultWriter(tmp_path, case, ["concentration", "volume"], 2) as writer:
            positions, fields = snapshot(0)
            writer.write_snapshot(0.0, positions, fields)
            raise error
    result = open_result(tmp_path)
    assert result.status == status
    assert len(result) == 1
    assert not (tmp_path / LOCK_FILE).exists()


def test_exception_status_names_type():
    assert exception_status(RuntimeError("boom")) == "failed: RuntimeError: boom"
    assert exception_status(RuntimeError("boom"), name_type=False) == "failed: boom"
    assert exception_status(KeyboardInterrupt()) == "interrupted: KeyboardInterrupt"


def test_lock_and_heartbeat_while_running(tmp_path, case):
    with ResultWriter(tmp_path, case, ["concentration", "volume"], 2) as writer:
        lock = json.loads((tmp_path / LOCK_FILE).read_text())
        assert lock["pid"] == os.getpid() and lock["host"] == socket.gethostname() and lock["started"]
        positions, fields = snapshot(0)
        writer.write_snapshot(0.0, positions, fields)
        # the lock is held by this process's writer: a reader sees a live run
        running = open_result(tmp_path)
        assert running.status == "running" and len(running) == 1
        assert running.attrs["heartbeat"] and running.attrs["snapshot_count"] == 1
    assert not (tmp_path / LOCK_FILE).exists()  # removed on a clean finish
    result = open_result(tmp_path)
    assert result.status == "completed" and result.attrs["heartbeat"] >= result.attrs["created"]


KILLED_WRITER = """
import os, signal, sys
import numpy as np
from sph.io.results import ResultWriter
writer = ResultWriter(sys.argv[1], {"case": {"name": "killed"}}, ["concentration"], 1)
for k in range(2):
    writer.write_snapshot(0.5 * k, np.array([[0.1], [0.2]]), {"concentration": np.array([1.0, float(k)])})
os.kill(os.getpid(), signal.SIGKILL)
"""


def kill_a_writer(directory):
    """A child process that writes two snapshots and kills itself with SIGKILL, holding the writer open."""
    completed = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(directory)], capture_output=True,
                               text=True, timeout=60, check=False)
    assert completed.returncode == -signal.SIGKILL, completed.stderr


def test_sigkilled_writer_reported_interrupted(tmp_path):
    kill_a_writer(tmp_path / "run")
    with h5py.File(tmp_path / "run" / "result.h5", "r") as file:
        assert file.attrs["status"] == "running"  # the file itself could not be told
    result = open_result(tmp_path / "run")
    assert result.status.startswith("interrupted: the writer (pid ")
    assert "ended without closing the file" in result.status and "2 snapshot(s)" in result.status
    assert result.attrs["status"] == "running"
    np.testing.assert_array_equal(result.times, [0.0, 0.5])
    np.testing.assert_array_equal(result.field("concentration", 1), [1.0, 1.0])
    # the dead writer's directory is a result: refused without overwrite, replaced with it
    with pytest.raises(FileExistsError, match="already exists"):
        ResultWriter(tmp_path / "run", {}, ["concentration"], 1)
    with ResultWriter(tmp_path / "run", {}, ["concentration"], 1, overwrite=True) as writer:
        writer.write_snapshot(0.0, np.array([[0.3]]), {"concentration": np.array([2.0])})
    assert open_result(tmp_path / "run").status == "completed"


def test_writer_on_another_host_is_unknown(tmp_path):
    kill_a_writer(tmp_path)
    lock = json.loads((tmp_path / LOCK_FILE).read_text())
    (tmp_path / LOCK_FILE).write_text(json.dumps({**lock, "host": "elsewhere.example"}))
    status = open_result(tmp_path).status
    assert status.startswith("unknown: written by pid") and "elsewhere.example" in status and "per host" in status


def test_torn_snapshot_not_read(tmp_path, case):
    write_three(tmp_path, case)
    with h5py.File(tmp_path / "result.h5", "a") as file:
        # as a kill between appending the times and counting the snapshot leaves it
        file["times"].resize(4, axis=0)
        file["times"][3] = 2.0
        file.attrs["snapshot_count"] = 3
        file.attrs["status"] = "running"
    result = open_result(tmp_path)
    assert len(result) == 3 and list(result.times) == list(TIMES)
    assert result.status.startswith("interrupted: the writer ended without closing the file and left no lock file")


def test_corrupt_and_foreign_files_named(tmp_path):
    (tmp_path / "result.h5").write_bytes(b"\x00" * 64)
    with pytest.raises(ResultFileError, match=r"result\.h5' is not a readable HDF5 file: file signature not found"):
        open_result(tmp_path)
    foreign = tmp_path / "other.h5"
    with h5py.File(foreign, "w") as file:
        file["data"] = np.arange(3)
    with pytest.raises(ResultFileError, match="other.h5' is an HDF5 file but not an sph result"):
        open_result(foreign)
    assert issubclass(ResultFileError, OSError)


# --- overwrite: the old result is kept until the first snapshot, then replaced whole -----------------------------


def listing(directory):
    """Relative paths and bytes of every file below ``directory``."""
    return {str(path.relative_to(directory)): path.read_bytes() for path in sorted(directory.rglob("*"))
            if path.is_file()}


@pytest.mark.parametrize("error", [RuntimeError("case check failed"), KeyboardInterrupt()])
def test_overwrite_keeps_old_result_when_new_run_stops_before_first_snapshot(tmp_path, case, error):
    target = tmp_path / "out"
    write_three(target, case)
    before = listing(target)
    with pytest.raises(type(error)):
        with ResultWriter(target, case, ["concentration"], 2, overwrite=True) as writer:
            assert writer.staging and target not in writer.path.parents
            assert listing(target) == before
            raise error
    assert listing(target) == before
    assert sorted(path.name for path in tmp_path.iterdir()) == ["out"]  # staging directory removed
    assert open_result(target).status == "completed" and len(open_result(target)) == 3


def test_overwrite_replaces_whole_at_first_snapshot(tmp_path, case):
    target = tmp_path / "out"
    write_three(target, case)
    with ResultWriter(target, case, ["concentration"], 2, overwrite=True) as writer:
        assert len(open_result(target)) == 3  # still the old result
        positions, fields = snapshot(7)
        writer.write_snapshot(0.0, positions, {"concentration": fields["concentration"]})
        assert not writer.staging and writer.path == target.resolve() / "result.h5"
        assert sorted(path.name for path in tmp_path.iterdir()) == ["out"]  # old result deleted
        assert sorted(path.name for path in (target / "vtk").iterdir()) == ["result.pvd", "snapshot_00000.vtu"]
        assert open_result(target).status == "running"
        writer.write_snapshot(1.0, positions, {"concentration": fields["concentration"]})  # keeps the moved file
    result = open_result(target)
    assert result.status == "completed" and len(result) == 2 and result.field_names == ("concentration",)
    np.testing.assert_array_equal(result.positions(0), positions)
    assert sorted(path.name for path in target.iterdir()) == ["result.h5", "vtk"]


def test_overwrite_failing_after_first_snapshot_has_replaced(tmp_path, case):
    target = tmp_path / "out"
    write_three(target, case)
    with pytest.raises(RuntimeError):
        with ResultWriter(target, case, ["concentration", "volume"], 2, overwrite=True) as writer:
            writer.write_snapshot(0.0, *snapshot(5))
            raise RuntimeError("diverged at step 9")
    result = open_result(target)
    assert result.status == "failed: diverged at step 9" and len(result) == 1
    assert sorted(path.name for path in tmp_path.iterdir()) == ["out"]


def test_save_overwrite_replaces_with_empty_completed_result(tmp_path, case):
    write_three(tmp_path / "out", case)
    Result([], np.zeros((0, 4, 2)), {"concentration": np.zeros((0, 4))}, case.to_dict()).save(
        tmp_path / "out", overwrite=True)
    result = open_result(tmp_path / "out")
    assert len(result) == 0 and result.status == "completed"
    assert not list((tmp_path / "out" / "vtk").glob("*.vtu"))


# --- refusals before anything is written ------------------------------------------------------------------------


@pytest.mark.parametrize("overwrite", [False, True])
def test_stray_files_refused(tmp_path, case, overwrite):
    write_three(tmp_path, case)
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "vtk" / "figure.png").write_bytes(b"png")
    before = listing(tmp_path)
    with pytest.raises(FileExistsError, match=r"not part of an sph result: notes\.txt, vtk/figure\.png; nothing"):
        ResultWriter(tmp_path, case, ["concentration"], 2, overwrite=overwrite)
    assert listing(tmp_path) == before


def test_many_strays_listed_first_few(tmp_path, case):
    for k in range(8):
        (tmp_path / f"file{k}.dat").write_text("x")
    with pytest.raises(FileExistsError, match=r"file0\.dat, file1\.dat, file2\.dat, file3\.dat, file4\.dat and 3 more"):
        check_output_directory(tmp_path, overwrite=True)


def test_foreign_hdf5_refused_even_with_overwrite(tmp_path, case):
    with h5py.File(tmp_path / "result.h5", "w") as file:
        file["data"] = np.arange(3)
    with pytest.raises(FileExistsError, match=r"result\.h5 \(HDF5, but without the attribute 'case_toml_json'"):
        ResultWriter(tmp_path, case, ["concentration"], 2, overwrite=True)
    assert sorted(path.name for path in tmp_path.iterdir()) == ["result.h5"]


def test_empty_directory_accepted(tmp_path, case):
    check_output_directory(tmp_path)
    write_three(tmp_path, case)
    assert open_result(tmp_path).status == "completed"


def test_live_writer_refused_even_with_overwrite(tmp_path, case):
    with ResultWriter(tmp_path / "out", case, ["concentration", "volume"], 2) as writer:
        writer.write_snapshot(0.0, *snapshot(0))
        with pytest.raises(FileExistsError, match=rf"still going \(pid {os.getpid()} on "):
            ResultWriter(tmp_path / "out", case, ["concentration"], 2, overwrite=True)
    # and an overwriting run that has not yet written its first snapshot (then interrupted: nothing replaced)
    with pytest.raises(KeyboardInterrupt):
        with ResultWriter(tmp_path / "out", case, ["concentration"], 2, overwrite=True):
            with pytest.raises(FileExistsError, match="is being replaced by a run that is still going"):
                check_output_directory(tmp_path / "out", overwrite=True)
            raise KeyboardInterrupt
    assert open_result(tmp_path / "out").field_names == ("concentration", "volume")


def test_output_below_a_file_refused(tmp_path, case):
    (tmp_path / "plain").write_text("a file")
    with pytest.raises(NotADirectoryError, match=r"'.*plain/run' cannot be created: '.*plain' is a file"):
        ResultWriter(tmp_path / "plain" / "run", case, ["concentration"], 2)


def test_unwritable_and_read_only_places_refused(tmp_path, case, monkeypatch):
    monkeypatch.setattr(os, "access", lambda path, mode: False)  # the tests run as root, who may write anywhere
    with pytest.raises(PermissionError, match=r"'.*new' cannot be created: no permission to write in"):
        check_output_directory(tmp_path / "new")
    monkeypatch.setattr(os, "statvfs", lambda path: types.SimpleNamespace(f_flag=os.ST_RDONLY))
    with pytest.raises(PermissionError, match="is on a read-only file system"):
        ResultWriter(tmp_path / "new", case, ["concentration"], 2)
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize(
    "error, status",
    [
        (KeyboardInterrupt(), "interrupted: KeyboardInterrupt"),
        (RuntimeError("boom"), "failed: RuntimeError: boom"),
        (MemoryError(), "failed: MemoryError"),
    ],
)
def test_run_records_interrupt_and_failure(tmp_path, case, monkeypatch, error, status):
    import sph.simulation

    def snapshots(progress, summary):
        yield 0.0, np.array([[0.1], [0.2]]), {"concentration": np.ones(2), "volume": np.ones(2)}
        raise error

    monkeypatch.setitem(sph.simulation.SETUPS, "advection", lambda case: sph.simulation.PreparedRun([], snapshots))
    with pytest.raises(type(error)):
        sph.simulation.run(case, out=tmp_path / "out")
    result = open_result(tmp_path / "out")
    assert result.status == status and len(result) == 1


def test_remains_of_a_writer_killed_early_need_no_overwrite(tmp_path, case):
    (tmp_path / "vtk").mkdir()
    (tmp_path / LOCK_FILE).write_text("{}")
    write_three(tmp_path, case)
    assert open_result(tmp_path).status == "completed"

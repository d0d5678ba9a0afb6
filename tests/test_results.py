"""Tests of result files: HDF5 snapshots, VTK output, reading back."""

import shutil
import xml.etree.ElementTree as ElementTree

import h5py
import meshio
import numpy as np
import pytest

from sph.io.case import case_path, load_case
from sph.io.results import Result, ResultData, ResultWriter, open_result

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

"""Results of a run: written to HDF5 and VTK as the run goes, and read back.

A result directory holds::

    DIR/result.h5          snapshots and metadata (h5py)
    DIR/vtk/snapshot_00000.vtu, ...   one VTK unstructured grid per snapshot (meshio)
    DIR/vtk/result.pvd     ParaView collection of the .vtu files with their times

Layout of ``result.h5`` (SI units throughout):

* attributes ``case_toml_json`` (JSON of :meth:`sph.io.case.Case.to_dict`),
  ``parameter_hash``, ``status`` ("running", then "completed" or
  "failed: <message>"), ``sph_version``, ``dimension``, ``field_names`` (JSON
  list), ``created`` (UTC, ISO 8601) and whatever the run adds when it
  finishes (e.g. ``wall_time_s``, ``steps``);
* ``times``: (k,) snapshot times (s);
* ``positions``: (k, n, dim) particle positions (m), created with the first snapshot;
* ``fields/<name>``: (k, n) per-particle values, one dataset per field.

:class:`ResultWriter` appends snapshots and flushes the file after each, so a
run that fails later keeps everything written before. :func:`open_result`
reads a directory back into a :class:`Result`; a solver can return a
:class:`Result` built from arrays in memory, so both share the read API of
:class:`ResultData`.
"""

import abc
import datetime
import importlib.metadata
import json
import math
import os
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping
from pathlib import Path

import h5py
import meshio
import numpy as np

from sph.io.case import parameter_hash

__all__ = [
    "RESULT_FILE",
    "VTK_DIRECTORY",
    "Result",
    "ResultData",
    "ResultWriter",
    "check_output_directory",
    "open_result",
]

#: Name of the HDF5 file in a result directory.
RESULT_FILE = "result.h5"

#: Name of the directory of VTK files in a result directory.
VTK_DIRECTORY = "vtk"

#: Name of the ParaView collection file inside the VTK directory.
COLLECTION_FILE = "result.pvd"

#: Attributes that the writer owns and :meth:`ResultWriter.finish` may not replace.
_RESERVED_ATTRIBUTES = ("case_toml_json", "parameter_hash", "status", "dimension", "field_names")


class ResultData(abc.ABC):
    """Read API shared by results on disk and in memory.

    Snapshots are numbered ``k = 0 .. len(self) - 1`` in time order; negative
    ``k`` counts from the end as for Python sequences.
    """

    @property
    @abc.abstractmethod
    def times(self):
        """(k,) array of snapshot times (s)."""

    @property
    @abc.abstractmethod
    def field_names(self):
        """Tuple of the stored per-particle field names."""

    @abc.abstractmethod
    def positions(self, k):
        """(n, dim) array of particle positions (m) at snapshot ``k``."""

    @abc.abstractmethod
    def field(self, name, k):
        """(n,) array of field ``name`` at snapshot ``k`` (units of that field)."""

    def __len__(self):
        """Number of snapshots."""
        return len(self.times)

    def snapshot_index(self, time):
        """Index of the snapshot nearest to ``time`` (s); the earlier one on a tie."""
        times = np.asarray(self.times)
        if times.size == 0:
            raise IndexError("the result holds no snapshots")
        return int(np.argmin(np.abs(times - float(time))))


class Result(ResultData):
    """A result held in memory as arrays (what :func:`open_result` returns).

    Parameters
    ----------
    times : (k,) snapshot times (s).
    positions : (k, n, dim) array or list of k (n, dim) arrays, particle positions (m).
    fields : mapping name -> (k, n) array or list of k (n,) arrays.
    case : the case as a plain dict (:meth:`sph.io.case.Case.to_dict`), or None.
    status : "completed", "running" or "failed: <message>".
    attrs : further metadata (e.g. ``wall_time_s``, ``steps``), or None.

    The arrays are copied and made read-only.
    """

    def __init__(self, times, positions, fields, case=None, status="completed", attrs=None):
        times = np.array(times, dtype=np.float64).reshape(-1)
        count = times.size
        positions = np.array(positions, dtype=np.float64)
        if count == 0 and positions.ndim != 3:
            positions = positions.reshape(0, 0, 0)
        if positions.ndim != 3 or positions.shape[0] != count:
            raise ValueError(
                f"positions: expected shape ({count}, n, dim) for {count} snapshot times, got {positions.shape}"
            )
        particle_count = positions.shape[1]
        stored = {}
        for name, values in dict(fields).items():
            values = np.array(values, dtype=np.float64)
            if count == 0:
                values = values.reshape(0, particle_count)
            if values.shape != (count, particle_count):
                raise ValueError(
                    f"fields[{name!r}]: expected shape ({count}, {particle_count}), got {values.shape}"
                )
            values.flags.writeable = False
            stored[str(name)] = values
        times.flags.writeable = False
        positions.flags.writeable = False
        self._times = times
        self._positions = positions
        self._fields = stored
        self.case = dict(case) if case is not None else {}
        self.status = str(status)
        self.attrs = dict(attrs) if attrs is not None else {}

    @property
    def times(self):
        """(k,) array of snapshot times (s), read-only."""
        return self._times

    @property
    def field_names(self):
        """Tuple of the stored field names, in the order they were written."""
        return tuple(self._fields)

    @property
    def dimension(self):
        """Number of space dimensions of the positions."""
        return self._positions.shape[2]

    @property
    def particle_count(self):
        """Number of particles in every snapshot."""
        return self._positions.shape[1]

    def positions(self, k):
        """(n, dim) read-only array of particle positions (m) at snapshot ``k``."""
        return self._positions[self._index(k)]

    def field(self, name, k):
        """(n,) read-only array of field ``name`` at snapshot ``k``; KeyError naming the fields if unknown."""
        if name not in self._fields:
            raise KeyError(f"no field {name!r} in the result (available: {', '.join(self._fields) or 'none'})")
        return self._fields[name][self._index(k)]

    def save(self, directory, overwrite=False):
        """Write this result to ``directory`` (result.h5 and vtk/) with :class:`ResultWriter`."""
        extra = {key: value for key, value in self.attrs.items() if key not in _RESERVED_ATTRIBUTES}
        writer = ResultWriter(directory, self.case, self.field_names, self.dimension, overwrite=overwrite)
        with writer:
            for k, time in enumerate(self._times):
                writer.write_snapshot(time, self._positions[k], {name: self._fields[name][k] for name in self._fields})
            writer.finish(self.status, **extra)

    def _index(self, k):
        """Check a snapshot index; negative counts from the end."""
        count = len(self._times)
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
            raise TypeError(f"snapshot index must be an integer, got {k!r}")
        if not -count <= k < count:
            raise IndexError(f"snapshot {k} out of range: the result holds {count} snapshot(s)")
        return int(k)

    def __repr__(self):
        info = self.case.get("case")
        name = info.get("name", "?") if isinstance(info, Mapping) else "?"
        times = ", ".join(f"{time:.6g}" for time in self._times)
        return (
            f"Result(case={name!r}, status={self.status!r}, snapshots={len(self._times)}, "
            f"times=[{times}] s, particles={self.particle_count}, dimension={self.dimension}, "
            f"fields={list(self._fields)})"
        )


def check_output_directory(directory, overwrite=False):
    """Raise FileExistsError if ``directory`` already holds a result and ``overwrite`` is False.

    Touches nothing. Also raises FileExistsError if ``directory`` is an existing file.
    """
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise FileExistsError(f"{str(directory)!r} exists and is not a directory")
    if overwrite:
        return
    for path in (directory / RESULT_FILE, directory / VTK_DIRECTORY / COLLECTION_FILE):
        if path.exists():
            raise FileExistsError(f"{str(path)!r} already exists (pass --overwrite, or overwrite=True, to replace it)")


class ResultWriter:
    """Write the snapshots of a run to ``directory`` as they are produced.

    Parameters
    ----------
    directory : str or Path; created if needed, with ``result.h5`` and ``vtk/`` inside.
    case : :class:`sph.io.case.Case` (or its ``to_dict()`` dictionary).
    field_names : names of the per-particle fields each snapshot carries.
    dimension : number of space dimensions of the positions (1, 2 or 3).
    overwrite : replace an existing result in ``directory``; otherwise raise
        FileExistsError naming it, before creating anything.

    Use it as a context manager: when the block exits by an exception the
    status becomes ``"failed: <message>"``, and when it exits normally without
    :meth:`finish` the status becomes ``"completed"``; the file is closed
    either way and keeps the snapshots written so far.
    """

    def __init__(self, directory, case, field_names, dimension, overwrite=False):
        if isinstance(field_names, str):
            raise TypeError("field_names: expected a sequence of names, got a single string")
        field_names = tuple(field_names)
        for name in field_names:
            if not isinstance(name, str) or not name or "/" in name or name == ".":
                raise ValueError(f"field name {name!r}: must be a non-empty string without '/'")
        if len(set(field_names)) != len(field_names):
            raise ValueError(f"field_names = {list(field_names)}: names must be unique")
        if isinstance(dimension, bool) or dimension not in (1, 2, 3):
            raise ValueError(f"dimension = {dimension!r}: must be 1, 2 or 3")
        case_dict = _case_dictionary(case)
        case_json = json.dumps(case_dict, sort_keys=True)

        self.directory = Path(directory)
        self.field_names = field_names
        self.dimension = int(dimension)
        self._count = 0
        self._particle_count = None
        self._collection = []
        self._last_time = None

        check_output_directory(self.directory, overwrite)
        self.vtk_directory.mkdir(parents=True, exist_ok=True)
        if overwrite:
            for stale in self.vtk_directory.glob("snapshot_*.vtu"):
                stale.unlink()
            (self.vtk_directory / COLLECTION_FILE).unlink(missing_ok=True)

        self._file = h5py.File(self.path, "w")
        attributes = self._file.attrs
        attributes["case_toml_json"] = case_json
        attributes["parameter_hash"] = parameter_hash(case_dict)
        attributes["status"] = "running"
        attributes["sph_version"] = _sph_version()
        attributes["dimension"] = self.dimension
        attributes["field_names"] = json.dumps(list(field_names))
        attributes["created"] = _now()
        self._file.create_dataset("times", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(256,))
        self._file.create_group("fields")
        self._file.flush()

    @property
    def path(self):
        """Path of ``result.h5``."""
        return self.directory / RESULT_FILE

    @property
    def vtk_directory(self):
        """Directory of the .vtu files and the .pvd collection."""
        return self.directory / VTK_DIRECTORY

    @property
    def snapshot_count(self):
        """Number of snapshots written so far."""
        return self._count

    @property
    def closed(self):
        """True once :meth:`finish` has run."""
        return self._file is None

    def write_snapshot(self, time, positions, fields):
        """Append one snapshot, flush result.h5, write its .vtu and rewrite the .pvd; return its index.

        Parameters
        ----------
        time : float, snapshot time (s), later than the previous snapshot.
        positions : (n, dim) array of particle positions (m); (n,) is accepted in 1D.
            n must be the same in every snapshot.
        fields : mapping with exactly the writer's ``field_names``, each an (n,) array.
        """
        self._require_open()
        time = float(time)
        if not math.isfinite(time):
            raise ValueError(f"time = {time!r}: must be finite (s)")
        if self._last_time is not None and not time > self._last_time:
            raise ValueError(f"time = {time!r}: must be later than the previous snapshot at {self._last_time!r} s")
        positions = np.asarray(positions, dtype=np.float64)
        if positions.ndim == 1 and self.dimension == 1:
            positions = positions.reshape(-1, 1)
        if positions.ndim != 2 or positions.shape[1] != self.dimension or positions.shape[0] == 0:
            raise ValueError(f"positions: expected shape (n, {self.dimension}) with n >= 1, got {positions.shape}")
        count = positions.shape[0]
        if self._particle_count is not None and count != self._particle_count:
            raise ValueError(f"positions: {count} particles, but earlier snapshots have {self._particle_count}")
        values = self._check_fields(fields, count)

        if self._particle_count is None:
            self._create_datasets(count)
        k = self._count
        self._append(self._file["times"], time)
        self._append(self._file["positions"], positions)
        for name in self.field_names:
            self._append(self._file["fields"][name], values[name])
        self._file.flush()
        self._count += 1
        self._last_time = time

        file_name = f"snapshot_{k:05d}.vtu"
        self._write_vtu(self.vtk_directory / file_name, positions, values)
        self._collection.append((time, file_name))
        self._write_collection()
        return k

    def finish(self, status="completed", **attrs):
        """Store ``status`` and extra attributes (numbers, strings, lists; dicts as JSON), then close."""
        self._require_open()
        reserved = sorted(set(attrs) & set(_RESERVED_ATTRIBUTES))
        if reserved:
            raise ValueError(f"finish: attribute(s) {reserved} are written by the writer itself")
        try:
            for key, value in attrs.items():
                if value is None:
                    continue
                self._file.attrs[key] = json.dumps(value) if isinstance(value, Mapping) else value
            self._file.attrs["status"] = str(status)
            self._file.attrs["finished"] = _now()
        finally:
            self._close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, traceback):
        if self._file is not None:
            if exc is None:
                self.finish()
            else:
                message = str(exc) or exc_type.__name__
                try:
                    self._file.attrs["status"] = f"failed: {message}"
                    self._file.attrs["finished"] = _now()
                finally:
                    self._close()
        return False

    def __repr__(self):
        state = "closed" if self.closed else "open"
        return f"ResultWriter({str(self.directory)!r}, snapshots={self._count}, {state})"

    def _require_open(self):
        if self._file is None:
            raise ValueError(f"result file {str(self.path)!r} is already closed")

    def _close(self):
        file, self._file = self._file, None
        file.close()

    def _check_fields(self, fields, count):
        """The fields as float arrays of shape (count,), exactly the declared names."""
        missing = [name for name in self.field_names if name not in fields]
        unknown = [name for name in fields if name not in self.field_names]
        if missing or unknown:
            raise ValueError(
                f"fields: expected exactly {list(self.field_names)}"
                + (f"; missing {missing}" if missing else "")
                + (f"; unknown {unknown}" if unknown else "")
            )
        values = {}
        for name in self.field_names:
            array = np.asarray(fields[name], dtype=np.float64)
            if array.shape != (count,):
                raise ValueError(f"fields[{name!r}]: expected shape ({count},), got {array.shape}")
            values[name] = array
        return values

    def _create_datasets(self, count):
        """Datasets whose shape needs the particle count, created with the first snapshot."""
        self._particle_count = count
        self._file.create_dataset(
            "positions", shape=(0, count, self.dimension), maxshape=(None, count, self.dimension),
            dtype=np.float64, chunks=(1, count, self.dimension),
        )
        for name in self.field_names:
            self._file["fields"].create_dataset(
                name, shape=(0, count), maxshape=(None, count), dtype=np.float64, chunks=(1, count)
            )

    @staticmethod
    def _append(dataset, value):
        """Grow ``dataset`` by one entry along its first axis and store ``value`` there."""
        size = dataset.shape[0]
        dataset.resize(size + 1, axis=0)
        dataset[size] = value

    def _write_vtu(self, path, positions, values):
        """One snapshot as a VTK unstructured grid of vertex cells, points padded to 3D."""
        count = positions.shape[0]
        points = np.zeros((count, 3))
        points[:, : self.dimension] = positions
        cells = [("vertex", np.arange(count, dtype=np.int64).reshape(-1, 1))]
        meshio.write(path, meshio.Mesh(points, cells, point_data=dict(values)), file_format="vtu")

    def _write_collection(self):
        """Rewrite vtk/result.pvd listing every snapshot file with its time (via a temporary file)."""
        root = ElementTree.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
        collection = ElementTree.SubElement(root, "Collection")
        for time, file_name in self._collection:
            ElementTree.SubElement(collection, "DataSet", timestep=repr(time), group="", part="0", file=file_name)
        ElementTree.indent(root)
        target = self.vtk_directory / COLLECTION_FILE
        temporary = target.with_suffix(".pvd.tmp")
        ElementTree.ElementTree(root).write(temporary, encoding="utf-8", xml_declaration=True)
        os.replace(temporary, target)


def open_result(directory):
    """Read ``directory/result.h5`` (or a path to the .h5 file itself) into a :class:`Result`.

    Raises FileNotFoundError naming the file if it does not exist.
    """
    path = Path(directory)
    if path.is_dir() or path.suffix != ".h5":
        path = path / RESULT_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no result file {str(path)!r}")
    with h5py.File(path, "r") as file:
        attrs = {key: _plain(value) for key, value in file.attrs.items()}
        times = file["times"][...] if "times" in file else np.empty(0)
        dimension = int(attrs.get("dimension", 0))
        if "positions" in file:
            positions = file["positions"][...]
        else:
            positions = np.empty((0, 0, dimension))
        group = file["fields"] if "fields" in file else {}
        names = json.loads(attrs["field_names"]) if "field_names" in attrs else sorted(group)
        count = positions.shape[1]
        fields = {name: group[name][...] if name in group else np.empty((0, count)) for name in names}
    case = json.loads(attrs["case_toml_json"]) if "case_toml_json" in attrs else {}
    return Result(times, positions, fields, case=case, status=attrs.get("status", "unknown"), attrs=attrs)


def _plain(value):
    """An HDF5 attribute as a plain Python value (str, int, float, bool or list)."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray):
        return [_plain(item) for item in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _case_dictionary(case):
    """The case as a plain dict: a Case's to_dict(), a mapping copied, or {} for None."""
    if case is None:
        return {}
    if hasattr(case, "to_dict"):
        return case.to_dict()
    if isinstance(case, Mapping):
        return json.loads(json.dumps(dict(case)))
    raise TypeError(f"case: expected an sph.io.case.Case or a dict, got {type(case).__name__}")


def _sph_version():
    """Installed version of the package, or "unknown" when running from a plain source tree."""
    try:
        return importlib.metadata.version("sph-erosion")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _now():
    """Current UTC time, ISO 8601, to the second."""
    return datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()

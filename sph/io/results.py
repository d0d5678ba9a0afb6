"""Results of a run: written to HDF5 and VTK as the run goes, and read back.

A result directory holds::

    DIR/result.h5          snapshots and metadata (h5py)
    DIR/vtk/snapshot_00000.vtu, ...   one VTK unstructured grid per snapshot (meshio)
    DIR/vtk/result.pvd     ParaView collection of the .vtu files with their times
    DIR/.sph-run.lock      only while a writer is alive: JSON {pid, host, started, directory}

Layout of ``result.h5`` (SI units throughout):

* attributes ``case_toml_json`` (JSON of :meth:`sph.io.case.Case.to_dict`),
  ``parameter_hash``, ``status``, ``sph_version``, ``dimension``,
  ``field_names`` (JSON list), ``created`` (UTC, ISO 8601), ``heartbeat``
  (UTC, ISO 8601, rewritten at each snapshot), ``snapshot_count`` (snapshots
  completely written), ``finished`` (UTC) and whatever the run adds when it
  finishes (e.g. ``wall_time_s``, ``steps``);
* ``times``: (k,) snapshot times (s);
* ``positions``: (k, n, dim) particle positions (m), created with the first snapshot;
* ``fields/<name>``: (k, n) per-particle values, one dataset per field.

``status`` is "running" while the writer works, then "completed",
"failed: <why>" or "interrupted: <why>" (KeyboardInterrupt, SystemExit, or the
signal named by :class:`RunInterrupted`, e.g. "interrupted: SIGTERM"). A process
that dies without closing the file (SIGKILL, a segfault, the out-of-memory
killer) leaves "running" in the file; the writer holds an exclusive
``fcntl.flock`` on ``.sph-run.lock`` for its whole life, which the operating
system releases however the process ends, so :func:`open_result` reports such a
result as "interrupted: the writer ... ended without closing the file". flock is
tested on the host that reads: a result written on another host (a shared file
system) whose lock this host can take is reported as "unknown: ..." with the
writer's host and last heartbeat. Readers trust ``snapshot_count`` over the
datasets' lengths, so a snapshot torn by a kill is not read.

:class:`ResultWriter` appends snapshots and flushes the file after each, so a
run that fails later keeps everything written before. An existing output
directory may hold nothing, or exactly what a result holds (result.h5 with this
package's attributes; vtk/ with snapshot_*.vtu, result.pvd and their .tmp files;
the lock file); anything else is refused, with or without ``overwrite``, as is a
directory whose writer is still alive. ``overwrite`` writes the new run into
``<parent>/.<name>.sph-staging-<pid>`` and swaps it into place after its first
snapshot (or when it completes without snapshots), then deletes the old result:
until then the old result is untouched, and a run that fails or is interrupted
before its first snapshot leaves it so and removes the staging directory.
:func:`open_result` reads a directory back into a :class:`Result`; a solver can
return a :class:`Result` built from arrays in memory, so both share the read API
of :class:`ResultData`.
"""

import abc
import ctypes
import datetime
import errno
import glob
import importlib.metadata
import json
import math
import os
import re
import shutil
import socket
import time as clock
import warnings
from collections.abc import Mapping
from pathlib import Path
from xml.etree import ElementTree

import h5py
import meshio
import numpy as np

from sph.io.case import parameter_hash

try:
    import fcntl
except ImportError:  # not POSIX: no liveness lock, a "running" status is reported as found
    fcntl = None

__all__ = [
    "LOCK_FILE",
    "RESULT_FILE",
    "VTK_DIRECTORY",
    "Result",
    "ResultData",
    "ResultFileError",
    "ResultWriter",
    "RunInterrupted",
    "check_output_directory",
    "exception_status",
    "open_result",
]

#: Name of the HDF5 file in a result directory.
RESULT_FILE = "result.h5"

#: Name of the directory of VTK files in a result directory.
VTK_DIRECTORY = "vtk"

#: Name of the ParaView collection file inside the VTK directory.
COLLECTION_FILE = "result.pvd"

#: Name of the lock file a live writer holds (flock) in its result directory.
LOCK_FILE = ".sph-run.lock"

#: Marker in the name of the directory an overwriting run writes into first.
_STAGING_MARK = ".sph-staging-"

#: Files allowed inside vtk/ (the .tmp files are what a killed writer can leave).
_VTK_ENTRY = re.compile(r"snapshot_\d+\.vtu(\.tmp)?|result\.pvd(\.tmp)?")

#: Stray entries named in a refusal before "and N more".
_STRAY_SHOWN = 5

#: Attempts (20 ms apart) to take the writer's lock, which a reader holds shared for an instant.
_LOCK_ATTEMPTS = 10

#: Attributes that the writer owns and :meth:`ResultWriter.finish` may not replace.
_RESERVED_ATTRIBUTES = ("case_toml_json", "parameter_hash", "status", "dimension", "field_names", "heartbeat",
                        "snapshot_count")


class RunInterrupted(KeyboardInterrupt):
    """Raised by a signal handler to stop a run (``sph run`` raises it on SIGTERM); ``str()`` is the signal name.

    A KeyboardInterrupt, so code that cleans up after Ctrl-C cleans up after it too; the writer records
    ``"interrupted: <signal name>"``.
    """


class ResultFileError(OSError):
    """A file that cannot be read as a result: not HDF5, HDF5 without this package's attributes, or damaged."""


def exception_status(error, name_type=True):
    """The status a run stopped by ``error`` records.

    "interrupted: <why>" for KeyboardInterrupt (``RunInterrupted``: the signal name) and SystemExit,
    "failed: <Type>: <message>" for anything else (without the type name when ``name_type`` is False
    and the message is not empty).
    """
    if isinstance(error, RunInterrupted):
        return f"interrupted: {error}" if str(error) else "interrupted: RunInterrupted"
    if isinstance(error, KeyboardInterrupt):
        return "interrupted: KeyboardInterrupt"
    if isinstance(error, SystemExit):
        return f"interrupted: SystemExit({error.code!r})"
    name, message = type(error).__name__, str(error)
    if not message:
        return f"failed: {name}"
    return f"failed: {name}: {message}" if name_type else f"failed: {message}"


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
    """Raise if ``directory`` cannot take a new result; touch nothing.

    FileExistsError: ``directory`` is a file; it holds anything but a result of this package (the
    message names the stray entries); its writer (or a run replacing it) is still alive; or it holds
    a result and ``overwrite`` is False. NotADirectoryError: a parent is a file. PermissionError: the
    place is not writable or on a read-only file system.
    """
    _inspect_output(Path(directory), overwrite)


def _inspect_output(directory, overwrite):
    """Check ``directory`` as check_output_directory does; return "absent", "empty" or "result"."""
    if directory.exists() and not directory.is_dir():
        raise FileExistsError(f"{str(directory)!r} exists and is not a directory")
    real = Path(os.path.realpath(directory))
    if not directory.exists():
        ancestor = next(path for path in (real, *real.parents) if path.exists())
        if not ancestor.is_dir():
            raise NotADirectoryError(f"{str(directory)!r} cannot be created: {str(ancestor)!r} is a file, "
                                     "not a directory")
        _require_writable(ancestor, f"{str(directory)!r} cannot be created")
        return "absent"
    state, info = _lock_state(directory / LOCK_FILE)
    if state == "held":
        raise FileExistsError(f"{str(directory)!r} is being written by a run that is still going "
                              f"({_describe_writer(info)}); wait for it to end or stop it first")
    for staging in _staging_directories(real):
        state, info = _lock_state(staging / LOCK_FILE)
        if state == "held":
            raise FileExistsError(f"{str(directory)!r} is being replaced by a run that is still going "
                                  f"({_describe_writer(info)}, writing into {str(staging)!r})")
    stray = _stray_entries(directory)
    if stray:
        shown = ", ".join(stray[:_STRAY_SHOWN]) + (f" and {len(stray) - _STRAY_SHOWN} more"
                                                   if len(stray) > _STRAY_SHOWN else "")
        raise FileExistsError(f"{str(directory)!r} holds entries that are not part of an sph result: {shown}; "
                              "nothing was written (choose a new or empty directory)")
    present = [path for path in (directory / RESULT_FILE,) if path.exists()]
    vtk = directory / VTK_DIRECTORY
    if vtk.is_dir() and any(vtk.iterdir()):  # an empty vtk/ (a writer killed early) holds no result
        present.append(vtk)
    if not present:
        _require_writable(directory, f"{str(directory)!r} cannot be written")
        return "empty"
    if not overwrite:
        raise FileExistsError(f"{str(present[0])!r} already exists "
                              "(pass --overwrite, or overwrite=True, to replace it)")
    # the new run is written next to the old one and renamed into place
    _require_writable(real.parent, f"{str(directory)!r} cannot be replaced")
    return "result"


def _require_writable(path, what):
    """PermissionError starting with ``what`` unless new entries can be made in the directory ``path``."""
    try:
        read_only = bool(os.statvfs(path).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):
        read_only = False
    if read_only:
        raise PermissionError(f"{what}: {str(path)!r} is on a read-only file system")
    if not os.access(path, os.W_OK | os.X_OK):
        raise PermissionError(f"{what}: no permission to write in {str(path)!r}")


def _stray_entries(directory):
    """Names of the entries of ``directory`` that a result does not hold (directories end in '/')."""
    stray = []
    for entry in sorted(os.scandir(directory), key=lambda item: item.name):
        name = entry.name
        if name == RESULT_FILE and entry.is_file(follow_symlinks=False):
            reason = _foreign_reason(Path(entry.path))
            if reason:
                stray.append(f"{name} ({reason})")
        elif name == LOCK_FILE and entry.is_file(follow_symlinks=False):
            continue
        elif name == VTK_DIRECTORY and entry.is_dir(follow_symlinks=False):
            for inner in sorted(os.scandir(entry.path), key=lambda item: item.name):
                if not (_VTK_ENTRY.fullmatch(inner.name) and inner.is_file(follow_symlinks=False)):
                    stray.append(f"{name}/{inner.name}" + ("/" if inner.is_dir() else ""))
        else:
            stray.append(name + ("/" if entry.is_dir() else ""))
    return stray


def _foreign_reason(path):
    """Why ``path`` is not a result file of this package, or None if it is one."""
    try:
        with _open_hdf5(path) as file:
            if "case_toml_json" not in file.attrs:
                return "HDF5, but without the attribute 'case_toml_json' of an sph result"
    except OSError as error:
        return f"not a readable HDF5 file: {_hdf5_reason(error)}"
    return None


def _open_hdf5(path):
    """``path`` opened read-only; without HDF5's own file lock if a live writer in another process holds it."""
    try:
        return h5py.File(path, "r")
    except OSError as error:
        if "lock" not in str(error):
            raise
    return h5py.File(path, "r", locking=False)


def _hdf5_reason(error):
    """The reason in an h5py OSError ("Unable to ... (file signature not found)" -> "file signature not found")."""
    text = str(error)
    match = re.search(r"\(([^()]*)\)\s*$", text)
    return match.group(1) if match else text


def _staging_directories(real):
    """Staging directories of overwriting runs of the result directory ``real`` (an absolute path)."""
    pattern = glob.escape("." + real.name) + glob.escape(_STAGING_MARK) + "*"
    try:
        return sorted(path for path in real.parent.glob(pattern) if path.is_dir())
    except OSError:
        return []


def _lock_state(path):
    """("held" | "free" | "absent", writer info dict) of the lock file ``path``, tested without blocking."""
    try:
        descriptor = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return "absent", {}
    except OSError:
        return "absent", {}
    try:
        try:
            info = json.loads(os.read(descriptor, 65536).decode("utf-8") or "{}")
        except (ValueError, UnicodeDecodeError):
            info = {}
        if not isinstance(info, dict):
            info = {}
        if fcntl is None:
            return "absent", info
        try:
            fcntl.flock(descriptor, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return "held", info
        return "free", info
    finally:
        os.close(descriptor)  # releases the shared lock if it was taken


def _describe_writer(info):
    """"pid 123 on host, started 2026-...": the writer named by the lock file's JSON."""
    if not info:
        return "writer unknown"
    return f"pid {info.get('pid', '?')} on {info.get('host', '?')}, started {info.get('started', '?')}"


def _acquire_lock(path):
    """Take the writer's exclusive lock on ``path`` and write who holds it; return the open descriptor."""
    descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        if fcntl is not None:
            for attempt in range(_LOCK_ATTEMPTS):
                try:
                    fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if attempt == _LOCK_ATTEMPTS - 1:
                        _, info = _lock_state(path)
                        raise FileExistsError(f"{str(path.parent)!r} is being written by a run that is still going "
                                              f"({_describe_writer(info)})") from None
                    clock.sleep(0.02)
        info = {"pid": os.getpid(), "host": socket.gethostname(), "started": _now(), "directory": str(path.parent)}
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, json.dumps(info).encode("utf-8"), 0)
    except BaseException:
        os.close(descriptor)
        raise
    return descriptor


def _remove_tree(path):
    """Delete the directory ``path``; warn naming it if that fails (the run itself is fine)."""
    try:
        shutil.rmtree(path)
    except FileNotFoundError:
        pass
    except OSError as error:
        warnings.warn(f"could not remove {str(path)!r}: {error}", stacklevel=3)


_LIBC = None


def _exchange(first, second):
    """Swap the directories ``first`` and ``second`` atomically (Linux renameat2); False where unsupported."""
    global _LIBC
    if _LIBC is None:
        try:
            _LIBC = ctypes.CDLL(None, use_errno=True)
        except OSError:
            _LIBC = False
    function = getattr(_LIBC, "renameat2", None) if _LIBC else None
    if function is None:
        return False
    function.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    at_cwd, rename_exchange = -100, 2  # AT_FDCWD, RENAME_EXCHANGE
    if function(at_cwd, os.fsencode(first), at_cwd, os.fsencode(second), rename_exchange) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(first), None, str(second))


class ResultWriter:
    """Write the snapshots of a run to ``directory`` as they are produced.

    Parameters
    ----------
    directory : str or Path; created if needed, with ``result.h5`` and ``vtk/`` inside.
    case : :class:`sph.io.case.Case` (or its ``to_dict()`` dictionary).
    field_names : names of the per-particle fields each snapshot carries.
    dimension : number of space dimensions of the positions (1, 2 or 3).
    overwrite : replace an existing result in ``directory``; otherwise raise
        FileExistsError naming it, before creating anything. The old result stays
        untouched until the first snapshot is written (see the module docstring).

    Raises (before writing anything) what :func:`check_output_directory` raises.

    Use it as a context manager: when the block exits by an exception the status
    becomes ``"failed: <message>"`` (``"interrupted: ..."`` for KeyboardInterrupt,
    SystemExit and :class:`RunInterrupted`), and when it exits normally without
    :meth:`finish` the status becomes ``"completed"``; the file is closed either
    way and keeps the snapshots written so far.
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
        self._file = None
        self._lock = None

        state = _inspect_output(self.directory, overwrite)
        self._target = Path(os.path.realpath(self.directory))
        self._staging = None
        if state == "result":
            for stale in _staging_directories(self._target):
                # left by a run that died (its lock is free, or _inspect_output would have refused)
                if _lock_state(stale / LOCK_FILE)[0] != "held" and not _stray_entries(stale):
                    _remove_tree(stale)
            self._staging = self._target.parent / f".{self._target.name}{_STAGING_MARK}{os.getpid()}"
        self._root = self._staging or self._target
        try:
            self.vtk_directory.mkdir(parents=True, exist_ok=True)
            self._lock = _acquire_lock(self._root / LOCK_FILE)
            self._file = h5py.File(self.path, "w-")
            attributes = self._file.attrs
            attributes["case_toml_json"] = case_json
            attributes["parameter_hash"] = parameter_hash(case_dict)
            attributes["status"] = "running"
            attributes["sph_version"] = _sph_version()
            attributes["dimension"] = self.dimension
            attributes["field_names"] = json.dumps(list(field_names))
            attributes["created"] = attributes["heartbeat"] = _now()
            attributes["snapshot_count"] = 0
            self._file.create_dataset("times", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(256,))
            self._file.create_group("fields")
            self._file.flush()
        except BaseException:
            self._close()
            raise

    @property
    def path(self):
        """Path of ``result.h5`` (in the staging directory until an overwriting run's first snapshot)."""
        return self._root / RESULT_FILE

    @property
    def vtk_directory(self):
        """Directory of the .vtu files and the .pvd collection."""
        return self._root / VTK_DIRECTORY

    @property
    def staging(self):
        """True while an overwriting run writes beside the old result, which is still in place."""
        return self._staging is not None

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

        The first snapshot of an overwriting writer then replaces the old result.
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
        # counted only once the data are flushed: a reader ignores a snapshot torn by a kill
        self._file.attrs["snapshot_count"] = k + 1
        self._file.attrs["heartbeat"] = _now()
        self._file.flush()
        self._count += 1
        self._last_time = time

        file_name = f"snapshot_{k:05d}.vtu"
        self._write_vtu(self.vtk_directory / file_name, positions, values)
        self._collection.append((time, file_name))
        self._write_collection()
        if self._staging is not None:
            self._promote()
        return k

    def finish(self, status="completed", **attrs):
        """Store ``status`` and extra attributes (numbers, strings, lists; dicts as JSON), then close.

        An overwriting writer that has written no snapshot replaces the old result only if ``status``
        is "completed"; otherwise it leaves the old result and removes its staging directory.
        """
        self._require_open()
        reserved = sorted(set(attrs) & set(_RESERVED_ATTRIBUTES))
        if reserved:
            raise ValueError(f"finish: attribute(s) {reserved} are written by the writer itself")
        self._end(str(status), attrs)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, traceback):
        if self._file is not None:
            self._end("completed" if exc is None else exception_status(exc, name_type=False), {})
        return False

    def __repr__(self):
        state = "closed" if self.closed else "open"
        return f"ResultWriter({str(self.directory)!r}, snapshots={self._count}, {state})"

    def _require_open(self):
        if self._file is None:
            raise ValueError(f"result file {str(self.path)!r} is already closed")

    def _end(self, status, attrs):
        """Write the final status and attributes, replace the old result if due, close and unlock."""
        try:
            for key, value in attrs.items():
                if value is None:
                    continue
                self._file.attrs[key] = json.dumps(value) if isinstance(value, Mapping) else value
            self._file.attrs["status"] = status
            self._file.attrs["finished"] = self._file.attrs["heartbeat"] = _now()
            self._file.flush()
            if self._staging is not None and status == "completed":
                self._promote()
        finally:
            self._close()

    def _promote(self):
        """Put the staging directory in place of the old result and delete the old result.

        The open HDF5 file and the lock follow the directory (they are open descriptors).
        """
        staging, target = self._staging, self._target
        if _exchange(staging, target):
            old = staging  # the old result now has the staging name
        else:
            old = target.parent / f".{target.name}{_STAGING_MARK}{os.getpid()}-old"
            os.rename(target, old)
            try:
                os.rename(staging, target)
            except BaseException:
                os.rename(old, target)
                raise
        self._root, self._staging = target, None
        _remove_tree(old)

    def _close(self):
        """Close result.h5; then remove the lock file (or the unused staging directory) and release the lock."""
        file, self._file = self._file, None
        lock, self._lock = self._lock, None
        try:
            if file is not None:
                file.close()
        finally:
            try:
                if self._staging is not None:
                    # ended before its first snapshot: the old result stays as it was
                    _remove_tree(self._staging)
                elif lock is not None:
                    (self._root / LOCK_FILE).unlink(missing_ok=True)
            finally:
                if lock is not None:
                    os.close(lock)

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
        """One snapshot as a VTK unstructured grid of vertex cells, points padded to 3D (via a temporary file)."""
        count = positions.shape[0]
        points = np.zeros((count, 3))
        points[:, : self.dimension] = positions
        cells = [("vertex", np.arange(count, dtype=np.int64).reshape(-1, 1))]
        temporary = path.with_name(path.name + ".tmp")
        meshio.write(temporary, meshio.Mesh(points, cells, point_data=dict(values)), file_format="vtu")
        os.replace(temporary, path)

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

    Raises FileNotFoundError naming the file if it does not exist, and :class:`ResultFileError`
    (an OSError) naming it if it is not HDF5, not a result of this package, or damaged. A file
    whose status says "running" is checked against its writer's lock (see the module docstring):
    the returned status is then "running", "interrupted: the writer ... ended without closing the
    file ..." or, for a writer on another host, "unknown: ...". ``attrs["status"]`` keeps the
    file's own value.
    """
    path = Path(directory)
    if path.is_dir() or (not path.exists() and path.suffix != ".h5"):
        path = path / RESULT_FILE
    if not path.is_file():
        raise FileNotFoundError(f"no result file {str(path)!r}")
    try:
        file = _open_hdf5(path)
    except OSError as error:
        if error.errno in (errno.EACCES, errno.EPERM):
            raise PermissionError(error.errno, os.strerror(error.errno), str(path)) from None
        raise ResultFileError(f"{str(path)!r} is not a readable HDF5 file: {_hdf5_reason(error)}") from None
    with file:
        attrs = {key: _plain(value) for key, value in file.attrs.items()}
        if "case_toml_json" not in attrs:
            raise ResultFileError(f"{str(path)!r} is an HDF5 file but not an sph result "
                                  "(no attribute 'case_toml_json')")
        try:
            times = file["times"][...] if "times" in file else np.empty(0)
            dimension = int(attrs.get("dimension", 0))
            positions = file["positions"][...] if "positions" in file else np.empty((0, 0, dimension))
            group = file.get("fields", {})
            names = json.loads(attrs["field_names"]) if "field_names" in attrs else sorted(group)
            particles = positions.shape[1]
            fields = {name: group[name][...] if name in group else np.empty((0, particles)) for name in names}
            case = json.loads(attrs["case_toml_json"])
        except (KeyError, ValueError, TypeError, IndexError, OSError, RuntimeError) as error:
            raise ResultFileError(f"{str(path)!r} is a damaged sph result: {error}") from None
    # snapshots completely written: a kill can leave one dataset a snapshot longer than the others
    count = min([len(times), positions.shape[0], *(len(values) for values in fields.values())])
    if "snapshot_count" in attrs:
        count = min(count, int(attrs["snapshot_count"]))
    status = attrs.get("status", "unknown")
    if status == "running":
        status = _running_status(path, attrs, count)
    fields = {name: values[:count] for name, values in fields.items()}
    return Result(times[:count], positions[:count], fields, case=case, status=status, attrs=attrs)


def _running_status(path, attrs, count):
    """What became of the writer of a file whose status attribute says "running"."""
    state, info = _lock_state(path.parent / LOCK_FILE)
    if state == "held" or fcntl is None:
        return "running"
    # the writer may have finished between our reading the file and testing its lock
    try:
        with _open_hdf5(path) as file:
            again = _plain(file.attrs.get("status", "running"))
    except OSError:
        again = "running"
    if again != "running":
        return str(again)
    heartbeat = attrs.get("heartbeat", attrs.get("created", "?"))
    host = info.get("host")
    if state == "free" and host is not None and host != socket.gethostname():
        return (f"unknown: written by {_describe_writer(info)}, whose lock cannot be tested from "
                f"{socket.gethostname()} (flock is per host); last heartbeat {heartbeat}, {count} snapshot(s)")
    lost = "" if state == "free" else f" and left no lock file {LOCK_FILE}"
    writer = f"writer ({_describe_writer(info)})" if info else "writer"
    return (f"interrupted: the {writer} ended without closing the file{lost}; "
            f"last heartbeat {heartbeat}, {count} snapshot(s) kept")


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

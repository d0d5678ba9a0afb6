"""Read the files a harness run leaves in its results directory.

Only stored files are read; nothing here imports or runs a solver. The layout
is::

    results_dir/summary.json
    results_dir/<case_name>/metrics.json
    results_dir/<case_name>/arrays.npz
"""

import json
import pathlib
from dataclasses import dataclass, field

import numpy as np

SUMMARY_FILE = "summary.json"
METRICS_FILE = "metrics.json"
ARRAYS_FILE = "arrays.npz"


class MissingArrayError(LookupError):
    """A figure refers to an array that the case did not store."""


@dataclass
class CaseArrays:
    """Lazy access to the arrays of one case, keyed as in ``arrays.npz``."""

    path: pathlib.Path
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    def get(self, key):
        """Return the stored array ``key`` as a float array; raise MissingArrayError if absent."""
        if key not in self._cache:
            self._cache[key] = self._read(key)
        return self._cache[key]

    def _read(self, key):
        """Load one array from disk without unpickling anything."""
        if not self.path.is_file():
            raise MissingArrayError(f"no array file {self.path} (needed for {key!r})")
        with np.load(self.path, allow_pickle=False) as archive:
            if key not in archive.files:
                raise MissingArrayError(f"array {key!r} not found in {self.path}")
            return np.asarray(archive[key], dtype=float)


@dataclass
class CaseResult:
    """Stored outcome of one verification case."""

    name: str
    directory: pathlib.Path
    metrics: dict
    arrays: CaseArrays
    metrics_found: bool = True


@dataclass
class RunResults:
    """Everything a harness run wrote: its summary and one entry per case."""

    directory: pathlib.Path
    summary: dict
    cases: list


def read_json(path):
    """Parse a JSON file, accepting the bare ``NaN``/``Infinity`` tokens Python writes."""
    with open(path, encoding="utf-8") as handle:
        return json.load(handle)


def case_names(summary, results_dir):
    """Case names in the order the summary lists them, else every subdirectory holding metrics."""
    listed = summary.get("cases")
    if listed:
        return [str(name) for name in listed]
    return sorted(path.parent.name for path in results_dir.glob(f"*/{METRICS_FILE}"))


def load_case(results_dir, name):
    """Load one case; a missing ``metrics.json`` gives a placeholder flagged as not found."""
    directory = results_dir / name
    metrics_path = directory / METRICS_FILE
    arrays = CaseArrays(directory / ARRAYS_FILE)
    if not metrics_path.is_file():
        placeholder = {"name": name, "title": name, "passed": None}
        return CaseResult(name, directory, placeholder, arrays, metrics_found=False)
    metrics = read_json(metrics_path)
    return CaseResult(name, directory, metrics, arrays)


def load_results(results_dir):
    """Load ``summary.json`` and every case it lists from ``results_dir``.

    Raises FileNotFoundError naming the expected path when the summary is absent.
    """
    results_dir = pathlib.Path(results_dir)
    summary_path = results_dir / SUMMARY_FILE
    if not summary_path.is_file():
        raise FileNotFoundError(
            f"no harness summary at {summary_path}; is {results_dir} a results directory?"
        )
    summary = read_json(summary_path)
    cases = [load_case(results_dir, name) for name in case_names(summary, results_dir)]
    return RunResults(results_dir, summary, cases)

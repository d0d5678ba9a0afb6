"""Mutation sweep: every shipped case with one key set to an extreme but well-typed (or plainly wrong) value.

::

    python -m verification sweep [CASE ...] [--timeout 60] [--jobs 2] [--out sweep.jsonl]

(exit status 1 when any mutation ends in a traceback, a signal or a completed run outside the bounds)

Each shipped case is first shortened to :data:`SHORT_STEPS` time steps (its own step, SI numbers), then one
key at a time (every key the file gives, every entry of its lists, and every numeric key of its sections that
the file leaves at its default) is replaced by each value of :data:`VALUES`. Each mutated file is run as
``sph run FILE --out DIR --quiet`` inside a worker process (in-process, so the compiled code is loaded once)
and classified:

* ``rejected``: exit code 2 with an ``error:`` line (the case or its options were refused by name);
* ``stopped``: exit code 3 (the run started and stopped with a diagnostic) or 4 (an OSError while writing);
* ``completed``: exit code 0 and the result within the bounds of :func:`result_problems`;
* ``nonsense``: exit code 0 but a stored field outside its physical bounds;
* ``traceback``: an exception escaped the command, or a traceback was printed;
* ``signal``: the worker died (a segmentation fault, the out-of-memory killer, ...);
* ``timed out``: the run did not end within ``--timeout`` seconds.

Workers run under an address-space limit (:data:`MEMORY_LIMIT_BYTES`) so that a runaway allocation fails in
the worker instead of calling the machine's out-of-memory killer. A signal or a timeout restarts the worker
at the next mutation. This is a measurement (issue notes quote its table), not a test; the property-based
test ``tests/test_fuzz_cases.py`` draws from the same keys and values on a fixed budget.
"""

import contextlib
import copy
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

#: Time steps of the shortened base case (its own time step): enough for every solver's start-up and checks.
SHORT_STEPS = 4

#: Replacement values: zero, negative, tiny, large and absurd numbers, NaN and infinity (valid TOML), a
#: boolean and a number written as a string.
VALUES = (0, -1, 1e-300, 1e8, 1e300, -1e300, math.nan, math.inf, True, "4.02")

#: Replacements of a string value.
TEXT_VALUES = ("", "nonsense", 1.0)

#: Address-space limit of a worker (bytes): a runaway allocation becomes a MemoryError in the worker.
MEMORY_LIMIT_BYTES = 8 * 1024**3

#: Extra seconds a worker's first (unmutated) run of a case may take: it may compile the solver from cold.
COMPILE_ALLOWANCE_S = 900.0

#: Classes of outcome, in table order.
CLASSES = ("rejected", "stopped", "completed", "nonsense", "traceback", "signal", "timed out")

#: Keys left alone: the limits a user raises to allow a larger run (drawing them only makes runs long).
LIMIT_KEYS = (("domain", "max_particles"), ("time", "max_steps"))

#: Fields stored as volume fractions or saturations, bounded by [0, 1] (round-off allowed).
FRACTION_FIELDS = ("porosity", "saturation", "fines_content", "concentration")

#: Round-off allowed on a bound of [0, 1] in :func:`result_problems` (-).
FRACTION_SLACK = 1e-6


# --------------------------------------------------------------------------
# The mutated case files
# --------------------------------------------------------------------------


def shipped_case(name):
    """The shipped case ``name`` as the dictionary its TOML file holds."""
    from sph.io.case import case_path

    return tomllib.loads(case_path(name).read_text(encoding="utf-8"))


def shorten(data, steps=SHORT_STEPS):
    """``data`` with its run cut to ``steps`` of its own time step: end_time and output times in s."""
    import warnings

    from sph.io.case import load_case

    with warnings.catch_warnings():  # the shipped output times moved to whole steps: not this function's news
        warnings.simplefilter("ignore")
        case = load_case(data)
    time_step = case.time.time_step
    short = copy.deepcopy(data)
    short["time"]["time_step"] = time_step
    short["time"]["end_time"] = steps * time_step
    short["time"]["output_times"] = [0.0, (steps // 2) * time_step, steps * time_step]
    short["time"]["progress"] = False
    if case.time.integration == "implicit":
        short["time"]["max_time_step"] = time_step
    if case.consolidation is not None:  # stage 1 may not outlast the run
        short["consolidation"]["undrained_duration"] = min(case.consolidation.undrained_duration, steps * time_step)
    return short


def key_paths(data):
    """Every mutable location of ``data``: each scalar, each list entry, each list as a whole, and each
    numeric field of a present section that the file leaves at its default. Paths are tuples of keys and
    list indices, e.g. ``("domain", "upper", 1)``."""
    from sph.io.case import Case

    paths = []

    def walk(value, path):
        if isinstance(value, dict):
            for key, item in value.items():
                walk(item, path + (key,))
        elif isinstance(value, list):
            paths.append(path)
            for index, item in enumerate(value):
                walk(item, path + (index,))
        else:
            paths.append(path)

    walk(data, ())
    for section, field in Case.model_fields.items():
        if section not in data:
            continue
        model = _section_model(field.annotation)
        for name, info in model.model_fields.items():
            if name not in data[section] and _is_numeric(info.annotation):
                paths.append((section, name))
    return [path for path in paths if path[:2] not in LIMIT_KEYS and path != ("case", "physics")]


def _section_model(annotation):
    """The pydantic model of an optional section annotation."""
    from typing import get_args

    for candidate in (annotation, *get_args(annotation)):
        if hasattr(candidate, "model_fields"):
            return candidate
    raise TypeError(f"no section model in {annotation!r}")


def _is_numeric(annotation):
    """Whether a field annotation holds a number (float or int, optional or not)."""
    from typing import get_args

    if annotation in (float, int):
        return True
    return any(_is_numeric(argument) for argument in get_args(annotation) if argument is not type(None))


def replacement_values(original):
    """The values that replace ``original`` at one location."""
    if isinstance(original, str):
        return TEXT_VALUES + VALUES[:5]
    if isinstance(original, list):
        return ([], [1e300] * max(1, len(original)), [math.nan] * max(1, len(original)))
    return VALUES


def mutations(name):
    """Yield ``(path, value, data)`` for every mutation of the shortened shipped case ``name``."""
    from sph.io.case_checks import raw_value

    base = shorten(shipped_case(name))
    for path in key_paths(base):
        original = raw_value(base, path)
        for value in replacement_values(original):
            if isinstance(value, type(original)) and not isinstance(value, float) and value == original:
                continue
            yield path, value, set_value(base, path, value)


def set_value(data, path, value):
    """A deep copy of ``data`` with ``value`` at ``path`` (created when absent)."""
    mutated = copy.deepcopy(data)
    target = mutated
    for part in path[:-1]:
        target = target[part]
    target[path[-1]] = value
    return mutated


def path_text(path):
    """``("domain", "upper", 1)`` -> ``"domain.upper[1]"``."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else ("." if text else "") + str(part)
    return text


def to_toml(data):
    """TOML text of a case dictionary: top-level tables, nested tables inline (enough for case files)."""
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        for key, value in table.items():
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def _toml_key(key):
    return key if key.replace("_", "").replace("-", "").isalnum() else json.dumps(key)


def _toml_string(text):
    """A TOML basic string: backslash, quote and control characters escaped, other characters as they are."""
    escaped = []
    for character in text:
        if character in '"\\':
            escaped.append("\\" + character)
        elif ord(character) < 0x20 or ord(character) == 0x7F:
            escaped.append(f"\\u{ord(character):04X}")
        else:
            escaped.append(character)
    return '"' + "".join(escaped) + '"'


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML form for {value!r}")


# --------------------------------------------------------------------------
# One run and its class
# --------------------------------------------------------------------------


def result_problems(directory, case_data):
    """Stored values outside their physical bounds in the result at ``directory``: a list of strings (empty
    when every field is finite, every fraction and saturation in [0, 1] and the advected concentration within
    [-0.5, 1.5] times the case's amplitude)."""
    import numpy as np

    from sph.io.results import open_result

    result = open_result(directory)
    problems = []
    physics = case_data.get("case", {}).get("physics")
    amplitude = float(case_data.get("advection", {}).get("amplitude", 1.0)) if physics == "advection" else 1.0
    for k in range(len(result)):
        if not np.all(np.isfinite(result.positions(k))):
            problems.append(f"positions not finite at snapshot {k}")
        for name in result.field_names:
            values = result.field(name, k)
            if not np.all(np.isfinite(values)):
                problems.append(f"{name} not finite at snapshot {k}")
                continue
            if name in FRACTION_FIELDS:
                low, high = (-0.5 * amplitude, 1.5 * amplitude) if physics == "advection" else (0.0, 1.0)
                slack = FRACTION_SLACK * max(abs(low), abs(high))
                if values.min() < low - slack or values.max() > high + slack:
                    problems.append(f"{name} in [{values.min():.3g}, {values.max():.3g}] at snapshot {k}")
    return problems


def classify(data, workdir):
    """Run the case dictionary ``data`` with ``sph run`` in this process; return ``(class, message)``."""
    from sph.cli import main

    workdir = Path(workdir)
    case_file = workdir / "case.toml"
    case_file.write_text(to_toml(data), encoding="utf-8")
    out = workdir / "out"
    stderr, stdout = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(stdout):
            code = main(["run", str(case_file), "--out", str(out), "--quiet"])
    except BaseException as error:  # noqa: BLE001 - any escape is what the sweep counts
        return "traceback", f"{type(error).__name__}: {str(error)[:300]}"
    text = stderr.getvalue()
    if "Traceback (most recent call last)" in text:
        return "traceback", text.strip().splitlines()[-1][:300]
    message = " | ".join(line for line in text.strip().splitlines() if line)[:300]
    if code == 2:
        return "rejected", message
    if code in (3, 4):  # the run stopped with a diagnostic; 4: an OSError while writing, named
        return "stopped", message
    if code == 0:
        try:
            problems = result_problems(out, data)
        except Exception as error:  # noqa: BLE001 - an unreadable result is nonsense too
            problems = [f"result unreadable: {type(error).__name__}: {error}"]
        return ("nonsense", "; ".join(problems)[:300]) if problems else ("completed", message)
    return "traceback", f"exit code {code}: {message}"


def _worker():
    """Read one JSON task per line from stdin, answer one JSON line per task on stdout."""
    answers = sys.stdout
    sys.stdout = sys.stderr  # anything printed by the runs must not mix with the answers
    for line in sys.stdin:
        task = json.loads(line)
        started = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="sph-sweep-") as workdir:
            outcome, message = classify(task["data"], workdir)
        answers.write(json.dumps({"index": task["index"], "class": outcome, "message": message,
                                  "seconds": round(time.perf_counter() - started, 3)}) + "\n")
        answers.flush()


def _limit_memory():
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))


class _Worker:
    """A worker process fed one task at a time."""

    def __init__(self):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "verification.mutation", "--worker"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, bufsize=1, preexec_fn=_limit_memory,
            env={**os.environ, "NUMBA_NUM_THREADS": "1"},
        )
        self.task = None
        self.started = None
        self.warm = set()  # cases whose unmutated run this worker has done (compiled code loaded)

    def send(self, task, bases):
        """Send ``task``; first the unmutated base run of its case when this worker has not run it yet."""
        if task["case"] not in self.warm:
            self.warm.add(task["case"])
            task = {"index": -1, "case": task["case"], "data": bases[task["case"]], "then": task}
        self.task, self.started = task, time.perf_counter()
        self.process.stdin.write(json.dumps({"index": task["index"], "data": task["data"]}) + "\n")
        self.process.stdin.flush()

    def limit(self, timeout):
        """Seconds this task may take: a base run may also compile (COMPILE_ALLOWANCE_S)."""
        return timeout + (COMPILE_ALLOWANCE_S if self.task["index"] < 0 else 0.0)

    def stop(self):
        with contextlib.suppress(OSError):
            self.process.kill()
        self.process.wait()


def sweep(names, timeout=60.0, jobs=2, out=None, echo=True):
    """Run every mutation of the shipped cases ``names`` in ``jobs`` workers; return the list of records
    ``{"case", "key", "value", "class", "message", "seconds"}`` (also written as JSON lines to ``out``)."""
    import selectors

    tasks, bases = [], {name: shorten(shipped_case(name)) for name in names}
    for name in names:
        for path, value, data in mutations(name):
            tasks.append({"index": len(tasks), "case": name, "key": path_text(path), "value": repr(value),
                          "data": data})
    records = [None] * len(tasks)
    pending = list(reversed(tasks))
    workers = [_Worker() for _ in range(max(1, jobs))]
    selector = selectors.DefaultSelector()
    for worker in workers:
        selector.register(worker.process.stdout, selectors.EVENT_READ, worker)
    done = 0

    def record(task, outcome, message, seconds):
        nonlocal done
        records[task["index"]] = {"case": task["case"], "key": task["key"], "value": task["value"],
                                  "class": outcome, "message": message, "seconds": seconds}
        done += 1
        if echo and outcome in ("traceback", "signal", "timed out", "nonsense"):
            print(f"[{done}/{len(tasks)}] {outcome:9s} {task['case']} {task['key']} = {task['value']}: {message}",
                  flush=True)

    def replace(worker):
        selector.unregister(worker.process.stdout)
        worker.stop()
        fresh = _Worker()
        selector.register(fresh.process.stdout, selectors.EVENT_READ, fresh)
        workers[workers.index(worker)] = fresh
        return fresh

    for worker in workers:
        if pending:
            worker.send(pending.pop(), bases)
    while any(worker.task is not None for worker in workers):
        for key, _ in selector.select(timeout=1.0):
            worker = key.data
            line = worker.process.stdout.readline()
            task = worker.task
            if line and task["index"] < 0:  # the base run: now the mutation it preceded
                worker.send(task["then"], bases)
            elif line:
                answer = json.loads(line)
                record(task, answer["class"], answer["message"], answer["seconds"])
                worker.task = None
                if pending:
                    worker.send(pending.pop(), bases)
            else:  # the worker died on this task
                code = worker.process.wait()
                record(task.get("then", task), "signal", f"worker exit code {code}",
                       round(time.perf_counter() - worker.started, 3))
                fresh = replace(worker)
                if pending:
                    fresh.send(pending.pop(), bases)
        for worker in list(workers):
            if worker.task is not None and time.perf_counter() - worker.started > worker.limit(timeout):
                record(worker.task.get("then", worker.task), "timed out", f"over {worker.limit(timeout):g} s",
                       round(timeout, 3))
                fresh = replace(worker)
                if pending:
                    fresh.send(pending.pop(), bases)
    for worker in workers:
        worker.process.stdin.close()
        worker.stop()
    if out is not None:
        with open(out, "w", encoding="utf-8") as handle:
            for item in records:
                handle.write(json.dumps(item) + "\n")
    return records


def summary_table(records):
    """Markdown table: one row per case, one column per class, and a total row."""
    cases = list(dict.fromkeys(item["case"] for item in records))
    counts = {name: Counter() for name in cases}
    for item in records:
        counts[item["case"]][item["class"]] += 1
    total = Counter(item["class"] for item in records)
    lines = ["| case | mutations | " + " | ".join(CLASSES) + " |", "|---" * (len(CLASSES) + 2) + "|"]
    for name in cases + ["all"]:
        row = total if name == "all" else counts[name]
        lines.append(f"| {name} | {sum(row.values())} | " + " | ".join(str(row[c]) for c in CLASSES) + " |")
    return "\n".join(lines)


if __name__ == "__main__":  # a worker of sweep(); the command is ``python -m verification sweep``
    _worker()

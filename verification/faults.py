"""The kill test: runs killed at random moments must leave results that say truthfully what happened.

    python -m verification kill-test [--trials 20] [--case NAME] [--seed 0] [--out DIR]

1. One shipped case, shortened (:data:`SHORTENED`) to a few seconds of run with several snapshots, runs
   uninterrupted as ``python -m sph run CASE.toml --out DIR --quiet --threads 1`` in a subprocess; its
   address space (VmSize, /proc) is sampled every 10 ms, and the moments it created result.h5 and its
   first .vtu are noted.
2. ``trials`` runs of the same command are killed with SIGKILL at a random moment (seeded): a fraction u,
   drawn in [-0.1, 1], of the reference's run time after the child created its result.h5 (u < 0: shortly
   before the reference created its result.h5, so that some kills come before the writer exists). Every
   second trial also runs under an address-space limit (``resource.RLIMIT_AS``, set in the child before
   exec) drawn between the address space at the reference's first snapshot and its peak, so that the child
   runs out of memory mid-run when the run's address space grows enough to allow it (the snapshots that
   sph.run keeps grow it). A child that ends by itself before its kill is left to end.
3. Every result must open with :func:`sph.io.results.open_result`, its status must match how the child ended
   (SIGKILL or another signal: "interrupted", or the final status if the writer had closed the file before
   the kill, "completed" then with every snapshot; exit code 0: "completed"; exit code 3: "failed: <why>"), the
   directory must be accepted by ``check_output_directory(..., overwrite=True)`` (no lock left held), and
   every snapshot it holds (result.h5, and each .vtu listed in vtk/result.pvd) must equal the uninterrupted
   run's bit for bit, positions and all fields. A child killed before its writer existed leaves no result.h5,
   which is honest too.
4. A table of the trials and a summary are printed; the exit status is 0 when every trial passed.

Linux only (/proc, RLIMIT_AS, SIGKILL).
"""

import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

#: Per case: spacing (m, None keeps the case's), end time (s) and number of snapshots of the shortened run.
#: advection_gaussian at dx = 0.2 mm has 7,500 particles, so the snapshots that sph.run keeps in memory
#: grow its address space by about 7 MiB during the run (measured), room for an RLIMIT_AS to fall mid-run.
SHORTENED = {"advection_gaussian": {"spacing": 0.0002, "end_time": 1.5, "snapshots": 31}}

#: Shortening of a case not in SHORTENED: this fraction of its end time, this many snapshots.
DEFAULT_FRACTION, DEFAULT_SNAPSHOTS = 0.1, 10

#: Seconds between samples of the child's address space and state.
POLL_S = 0.01

#: Smallest growth of the address space during the run (MiB) for which a limit can fall mid-run.
MINIMUM_GROWTH_MIB = 2.0


def shortened_case(name, spacing=None, end_time=None, snapshots=None):
    """TOML text of the shipped case ``name`` shortened to ``end_time`` (s) with ``snapshots`` output times.

    Defaults from :data:`SHORTENED`, else :data:`DEFAULT_FRACTION` of the case's end time and
    :data:`DEFAULT_SNAPSHOTS`. Output times are whole steps; ``spacing`` (m) replaces the particle spacing.
    """
    from sph.io.case import case_path, load_case

    path = case_path(name)
    settings = {"spacing": None, "end_time": None, "snapshots": DEFAULT_SNAPSHOTS, **SHORTENED.get(name, {})}
    spacing = settings["spacing"] if spacing is None else spacing
    snapshots = settings["snapshots"] if snapshots is None else snapshots
    case = load_case(path)
    step = case.time.time_step
    end_time = end_time or settings["end_time"] or DEFAULT_FRACTION * case.time.end_time
    steps = np.unique(np.rint(np.linspace(0.0, end_time / step, int(snapshots))).astype(np.int64))
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data["time"].update(end_time=float(steps[-1] * step), output_times=[float(k * step) for k in steps],
                        progress=False)
    if spacing is not None:
        data["domain"]["spacing"] = float(spacing)
    load_case(data)  # the shortened case must still be valid
    return _toml(data)


def _toml(data):
    """A case dict (sections of scalars, lists and tables) as TOML text."""

    def value(item):
        if isinstance(item, bool):
            return "true" if item else "false"
        if isinstance(item, (int, float)):
            return repr(item)
        if isinstance(item, str):
            return json.dumps(item)  # a JSON string is a TOML basic string
        if isinstance(item, (list, tuple)):
            return "[" + ", ".join(value(element) for element in item) + "]"
        if isinstance(item, dict):
            return "{" + ", ".join(f"{key} = {value(element)}" for key, element in item.items()) + "}"
        raise TypeError(f"cannot write {item!r} as TOML")

    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines += [f"{key} = {value(item)}" for key, item in table.items()]
        lines.append("")
    return "\n".join(lines)


def _address_space_mib(pid):
    """VmSize of process ``pid`` (MiB), or None once it is gone."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        return None
    return None


def _start(case_file, out, limit_mib=None):
    """Start ``python -m sph run`` on ``case_file`` into ``out``, optionally under RLIMIT_AS = ``limit_mib``."""
    command = [sys.executable, "-m", "sph", "run", str(case_file), "--out", str(out), "--quiet", "--threads", "1"]

    def limit():
        size = int(limit_mib * 1024 * 1024)
        resource.setrlimit(resource.RLIMIT_AS, (size, size))

    stderr = tempfile.TemporaryFile()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stderr,
                               preexec_fn=limit if limit_mib else None)
    return process, stderr


def _last_line(stream):
    """The last non-empty line a child wrote to ``stream`` (a temporary file), or ""."""
    stream.seek(0)
    lines = [line.strip() for line in stream.read().decode("utf-8", "replace").splitlines() if line.strip()]
    stream.close()
    return lines[-1] if lines else ""


def reference_run(case_file, out):
    """Run uninterrupted and sample it; return a dict.

    Keys: wall_s (wall time), writer_s (when result.h5 appeared), first_snapshot_s (when the first .vtu
    appeared), first_snapshot_mib (address space then), peak_mib, code (exit code), stderr (last line).
    """
    started = time.perf_counter()
    process, stderr = _start(case_file, out)
    sample = {"writer_s": None, "first_snapshot_s": None, "first_snapshot_mib": None, "peak_mib": 0.0}
    while process.poll() is None:
        size = _address_space_mib(process.pid)
        now = time.perf_counter() - started
        if size is not None:
            sample["peak_mib"] = max(sample["peak_mib"], size)
            if sample["writer_s"] is None and (out / "result.h5").exists():
                sample["writer_s"] = now
            if sample["first_snapshot_s"] is None and (out / "vtk" / "snapshot_00000.vtu").exists():
                sample["first_snapshot_s"], sample["first_snapshot_mib"] = now, size
        time.sleep(POLL_S)
    sample.update(wall_s=time.perf_counter() - started, code=process.returncode, stderr=_last_line(stderr))
    return sample


def trial(case_file, out, moment, writer_s, run_s, limit_mib=None):
    """Start the run and SIGKILL it at ``moment`` if it is still alive; return (exit code, kill time or None, stderr).

    ``moment`` in [0, 1] is the fraction of the run (``run_s``, s, the reference's time from creating
    result.h5 to its end) after this child created its result.h5; a negative ``moment`` kills at
    ``(1 + moment) * writer_s`` s after the start, near when the reference created its result.h5.
    """
    started = time.perf_counter()
    process, stderr = _start(case_file, out, limit_mib)
    deadline = (1.0 + moment) * writer_s if moment < 0 else None
    killed_at = None
    while process.poll() is None:
        now = time.perf_counter() - started
        if deadline is None and (out / "result.h5").exists():
            deadline = now + moment * run_s
        if deadline is not None and now >= deadline:
            try:
                os.kill(process.pid, signal.SIGKILL)
                killed_at = now
            except ProcessLookupError:
                pass
            process.wait()
            break
        time.sleep(POLL_S / 2)
    return process.returncode, killed_at, _last_line(stderr)


def _same(first, second):
    """Bit-for-bit equality of two float arrays (NaN equal to the same NaN)."""
    first, second = np.ascontiguousarray(first), np.ascontiguousarray(second)
    return first.shape == second.shape and first.dtype == second.dtype and first.tobytes() == second.tobytes()


def check_result(out, reference, code):
    """Check the result a child left in ``out`` against ``reference`` (a Result); return a dict of findings.

    Keys: status (or "no result"), snapshots, vtu (files compared), honest, equal, replaceable, problems.
    """
    import meshio

    from sph.io.results import LOCK_FILE, check_output_directory, open_result

    finding = {"status": "no result", "snapshots": 0, "vtu": 0, "problems": []}
    problems = finding["problems"]
    if not (out / "result.h5").exists():
        # killed before the writer created its file: honest only if the child did not claim success
        finding["honest"] = code != 0
        if code == 0:
            problems.append("exit code 0 without a result")
    else:
        try:
            result = open_result(out)
        except OSError as error:
            problems.append(f"does not open: {error}")
            finding["status"] = "unreadable"
            finding["honest"] = False
            result = None
        if result is not None:
            status = result.status
            finding["status"] = status
            finding["snapshots"] = len(result)
            complete = len(result) == len(reference)
            if code == 0:
                honest = status == "completed" and complete
            elif code == 3:
                honest = status.startswith("failed: ")
            elif code < 0:
                # a signal (SIGKILL, or an abort): interrupted, unless the writer had finished before it came
                honest = (status.startswith(("interrupted: ", "failed: "))
                          or (status == "completed" and complete and not (out / LOCK_FILE).exists()))
            else:
                honest = status.startswith(("failed: ", "interrupted: "))
            finding["honest"] = honest
            if not finding["honest"]:
                problems.append(f"status {status!r} after exit code {code}")
            problems += _compare(result, reference)
            vtu_checked, vtu_problems = _compare_vtu(out, reference, len(result), meshio)
            finding["vtu"] = vtu_checked
            problems += vtu_problems
    try:
        check_output_directory(out, overwrite=True)
        finding["replaceable"] = True
    except OSError as error:
        finding["replaceable"] = False
        problems.append(f"cannot be replaced: {error}")
    finding["equal"] = not any(problem.startswith(("snapshot", "vtu")) for problem in problems)
    return finding


def _compare(result, reference):
    """Problems of the snapshots of ``result`` against the uninterrupted ``reference``."""
    problems = []
    if len(result) > len(reference):
        return [f"snapshots: {len(result)} against {len(reference)} in the uninterrupted run"]
    if len(result) and result.field_names != reference.field_names:
        return [f"snapshot fields {result.field_names} against {reference.field_names}"]
    for k in range(len(result)):
        if not _same(result.times[k:k + 1], reference.times[k:k + 1]):
            problems.append(f"snapshot {k}: time {result.times[k]!r} against {reference.times[k]!r}")
        if not _same(result.positions(k), reference.positions(k)):
            problems.append(f"snapshot {k}: positions differ")
        for name in reference.field_names:
            if not _same(result.field(name, k), reference.field(name, k)):
                problems.append(f"snapshot {k}: field {name} differs")
    return problems


def _compare_vtu(out, reference, count, meshio):
    """Compare each .vtu listed in vtk/result.pvd with the reference; return (files compared, problems)."""
    collection = out / "vtk" / "result.pvd"
    if not collection.exists():
        return 0, []
    try:
        datasets = ElementTree.parse(collection).getroot().findall("./Collection/DataSet")
    except ElementTree.ParseError as error:
        return 0, [f"vtu collection unreadable: {error}"]
    problems = []
    if len(datasets) > count:
        problems.append(f"vtu collection lists {len(datasets)} snapshots, result.h5 holds {count}")
    dimension = reference.dimension
    for k, dataset in enumerate(datasets[: len(reference)]):
        try:
            mesh = meshio.read(out / "vtk" / dataset.get("file"))
        except Exception as error:  # meshio raises many kinds on a damaged file
            problems.append(f"vtu {dataset.get('file')}: unreadable ({type(error).__name__}: {error})")
            continue
        if not (_same(np.ascontiguousarray(mesh.points[:, :dimension]), reference.positions(k))
                and not mesh.points[:, dimension:].any()):
            problems.append(f"vtu {dataset.get('file')}: positions differ")
        for name in reference.field_names:
            if not _same(np.asarray(mesh.point_data.get(name, [])), reference.field(name, k)):
                problems.append(f"vtu {dataset.get('file')}: field {name} differs")
    return len(datasets[: len(reference)]), problems


def kill_test(trials=20, case="advection_gaussian", seed=0, out=None, echo=print):
    """Run the kill test (module docstring); return a summary dict with ``passed`` and the trials' findings."""
    from sph.io.results import open_result

    rng = np.random.default_rng(seed)
    keep = out is not None
    root = Path(out) if keep else Path(tempfile.mkdtemp(prefix="sph-kill-test-"))
    root.mkdir(parents=True, exist_ok=True)
    try:
        case_file = root / f"{case}_short.toml"
        case_file.write_text(shortened_case(case), encoding="utf-8")
        reference_dir = root / "reference"
        shutil.rmtree(reference_dir, ignore_errors=True)
        sample = reference_run(case_file, reference_dir)
        if sample["code"] != 0:
            raise RuntimeError(f"the uninterrupted run failed (exit code {sample['code']}): {sample['stderr']}")
        reference = open_result(reference_dir)
        if reference.status != "completed":
            raise RuntimeError(f"the uninterrupted run's status is {reference.status!r}")
        wall, peak = sample["wall_s"], sample["peak_mib"]
        writer_s = sample["writer_s"] or 0.0
        at_first = sample["first_snapshot_mib"] or peak
        growth = peak - at_first
        settings = {"spacing": None, **SHORTENED.get(case, {})}
        echo(f"kill test: {case} shortened to {reference.times[-1]:g} s, {len(reference)} snapshots, "
             f"{reference.particle_count} particles"
             + (f" (dx = {settings['spacing']:g} m)" if settings["spacing"] else ""))
        echo(f"uninterrupted run: {wall:.1f} s wall, result.h5 created at {writer_s:.1f} s; address space "
             f"{at_first:.0f} MiB at the first snapshot, {peak:.0f} MiB at the peak")
        limited = growth >= MINIMUM_GROWTH_MIB
        low = at_first if limited else 0.5 * at_first
        if not limited:
            echo(f"the address space grows by {growth:.1f} MiB during the run: too little for a limit to fall "
                 "mid-run; the limited trials get limits between half the address space and the peak")
        run_s = max(wall - writer_s, POLL_S)
        echo(f"kills at a random moment u of the run, u in [-0.1, 1] (u < 0: before the writer starts); "
             f"odd trials under RLIMIT_AS between {low:.0f} and {peak:.0f} MiB")
        header = (f"{'trial':>5} {'RLIMIT_AS':>9} {'u, killed at':>13} {'exit':>7} {'snaps':>5} {'vtu':>4}  "
                  f"{'verdict':<7} status")
        echo(header)
        echo("-" * len(header))
        findings = []
        for index in range(trials):
            # most kills fall while the writer works; a few before it exists
            moment = float(rng.uniform(-0.1, 1.0))
            limit = low + float(rng.uniform(0.1, 0.9)) * (peak - low) if index % 2 == 1 else None
            out_dir = root / f"trial_{index:02d}"
            shutil.rmtree(out_dir, ignore_errors=True)
            code, killed_at, message = trial(case_file, out_dir, moment, writer_s, run_s, limit)
            finding = check_result(out_dir, reference, code)
            finding.update(trial=index, moment=moment, killed_at=killed_at, killed=killed_at is not None,
                           limit_mib=limit, code=code, stderr=message)
            finding["passed"] = not finding["problems"]
            findings.append(finding)
            exit_text = "SIGKILL" if code == -signal.SIGKILL else (f"sig {-code}" if code < 0 else str(code))
            status = finding["status"]
            if status == "no result" and message:
                status += f" ({message[:70]})"
            kill_text = f"{moment:+.2f}" + (f" {killed_at:5.2f}s" if killed_at is not None else "  ended")
            echo(f"{index:>5} {f'{limit:.0f} MiB' if limit else '-':>9} {kill_text:>13} {exit_text:>7} "
                 f"{finding['snapshots']:>5} {finding['vtu']:>4}  {'ok' if finding['passed'] else 'BAD':<7} "
                 f"{_shorten(re.sub(r' [(]pid [^)]*[)]', '', status).split(';')[0], 100)}")
            for problem in finding["problems"][:3]:
                echo(f"{'':>5} problem: {problem}")
        summary = _summary(findings, sample)
        for line in summary["lines"]:
            echo(line)
        return summary
    finally:
        if not keep:
            shutil.rmtree(root, ignore_errors=True)


def _shorten(text, width):
    return text if len(text) <= width else text[: width - 3] + "..."


def _summary(findings, sample):
    """Counts over the trials and the summary lines."""
    count = len(findings)
    killed = sum(finding["killed"] for finding in findings)
    by_status = {}
    for finding in findings:
        status = finding["status"]
        # "interrupted", "failed: MemoryError", "completed", "no result", "unreadable"
        key = ":".join(status.split(":")[:2]) if status.startswith("failed") else status.split(":")[0]
        by_status[key] = by_status.get(key, 0) + 1
    opened = sum(finding["status"] != "unreadable" for finding in findings)
    honest = sum(finding["honest"] for finding in findings)
    equal = sum(finding["equal"] for finding in findings)
    replaceable = sum(finding["replaceable"] for finding in findings)
    snapshots = sum(finding["snapshots"] for finding in findings)
    vtu = sum(finding["vtu"] for finding in findings)
    passed = all(finding["passed"] for finding in findings)
    statuses = ", ".join(f"{number} {key}" for key, number in sorted(by_status.items(), key=lambda item: -item[1]))
    lines = [
        f"{count} trials ({sum(finding['limit_mib'] is not None for finding in findings)} under RLIMIT_AS): "
        f"{killed} killed by SIGKILL, {count - killed} ended by themselves; statuses: {statuses}",
        f"results that open: {opened}/{count}; status matches how the child ended: {honest}/{count}; "
        f"replaceable with --overwrite: {replaceable}/{count}",
        f"snapshots bit for bit equal to the uninterrupted run: {equal}/{count} trials "
        f"({snapshots} snapshots in result.h5, {vtu} .vtu files compared)",
        "kill test " + ("PASSED" if passed else "FAILED"),
    ]
    return {"passed": passed, "findings": findings, "lines": lines, "reference": sample,
            "snapshots_compared": snapshots, "vtu_compared": vtu}

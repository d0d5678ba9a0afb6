"""Command line: ``sph run``, ``sph cases`` and ``sph show``.

::

    sph run CASE --out DIR [--overwrite] [--threads N] [--quiet]
    sph cases
    sph show DIR

``CASE`` is a path to a TOML case file or the name of a shipped case (see
``sph cases``). The case and the output directory are checked completely
before anything is written: DIR may be new, empty, or hold a result of this
package (replaced only with ``--overwrite``, and then only once the new run has
written its first snapshot); a directory holding anything else, or whose run is
still going, is refused. While ``sph run`` runs, SIGTERM stops it like Ctrl-C
and the result records ``interrupted: SIGTERM``.

Errors are reported as ``error: <what>: <value>: <why>`` on stderr, one line
(a case file with several problems lists them one per line below it); a user's
mistake or a closed pipe never prints a traceback.

Exit codes:

* 0 success;
* 2 bad input: invalid case, bad option, an output directory that cannot take
  the result (existing result without ``--overwrite``, stray files, a live run,
  a parent that is a file, no permission, a read-only file system), or a result
  that ``sph show`` cannot read (missing, not HDF5, not a result of this package);
* 3 the simulation failed (non-finite values, a breached bound, out of memory);
* 4 the output could not be written during the run (an OSError: disk full,
  permission lost, ...); the message names the path and the reason;
* 130 interrupted by Ctrl-C; 143 stopped by SIGTERM;
* 141 stdout was closed before the output was written (``sph show DIR | head``):
  the rest is dropped quietly, as a process killed by SIGPIPE would be.
"""

import argparse
import os
import signal
import sys
import time
import warnings
from pathlib import Path

from sph.io.case import CaseError, CaseWarning, available_cases, case_path, load_case
from sph.io.results import RunInterrupted

#: Exit code for bad input: invalid case file, existing result, bad option.
EXIT_BAD_INPUT = 2

#: Exit code for a simulation that started but failed.
EXIT_SIMULATION_FAILED = 3

#: Exit code for an OSError while a run wrote its output.
EXIT_OUTPUT_ERROR = 4

#: Exit code after Ctrl-C.
EXIT_INTERRUPTED = 130

#: Exit code when stdout was closed early (128 + SIGPIPE).
EXIT_BROKEN_PIPE = 141

#: Exit code after SIGTERM (128 + SIGTERM).
EXIT_TERMINATED = 143


def main(argv=None):
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    try:
        parser = _parser()
        try:
            arguments = parser.parse_args(argv)
        except SystemExit as exit_request:  # --help, or a usage error already printed by argparse
            return exit_request.code if isinstance(exit_request.code, int) else EXIT_BAD_INPUT
        code = arguments.command(arguments)
        sys.stdout.flush()  # a closed pipe shows here rather than at exit
        return code
    except BrokenPipeError:
        return closed_stdout()
    except CaseError as error:
        return _fail(error, EXIT_BAD_INPUT)
    except RunInterrupted as error:
        return _fail(f"interrupted by {error}", EXIT_TERMINATED)
    except KeyboardInterrupt:
        return _fail("interrupted by Ctrl-C", EXIT_INTERRUPTED)
    except OSError as error:
        return _fail(_os_message(error), EXIT_BAD_INPUT)


def _parser():
    """The argument parser with its three sub-commands."""
    parser = argparse.ArgumentParser(
        prog="sph",
        description="SPH for seepage-induced internal erosion of soils (Ma et al., CMAME 401, 2022).",
    )
    commands = parser.add_subparsers(title="commands", metavar="COMMAND", required=True)

    run = commands.add_parser("run", help="run a case and write DIR/result.h5 and DIR/vtk/")
    run.add_argument("case", metavar="CASE", help="path to a .toml case file, or the name of a shipped case")
    run.add_argument("--out", metavar="DIR", required=True, type=Path, help="output directory")
    run.add_argument("--overwrite", action="store_true", help="replace an existing result in DIR")
    run.add_argument("--threads", metavar="N", type=int, help="number of threads of the parallel loops")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    run.set_defaults(command=_command_run)

    cases = commands.add_parser("cases", help="list the shipped cases")
    cases.set_defaults(command=_command_cases)

    show = commands.add_parser("show", help="summarise a saved result")
    show.add_argument("directory", metavar="DIR", type=Path, help="directory holding result.h5")
    show.set_defaults(command=_command_show)
    return parser


def resolve_case(text):
    """Load ``text`` as a case file path, or else as the name of a shipped case; CaseError if neither.

    A :class:`sph.io.case.CaseWarning` (output times moved to whole steps) is issued as by load_case."""
    path = Path(text)
    if path.suffix == ".toml" or path.exists() or len(path.parts) > 1:
        return load_case(path)
    try:
        shipped = case_path(text)
    except CaseError:
        available = ", ".join(available_cases()) or "none"
        raise CaseError(
            f"CASE = {text!r}: no such case file and no shipped case of that name (shipped: {available})"
        ) from None
    return load_case(shipped)


def _load_quietly(text):
    """``(case, notes)``: :func:`resolve_case` with its CaseWarnings collected as one-line notes."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CaseWarning)
        case = resolve_case(text)
    notes = [str(item.message) for item in caught if issubclass(item.category, CaseWarning)]
    for item in caught:  # anything else is shown as it would have been
        if not issubclass(item.category, CaseWarning):
            warnings.showwarning(item.message, item.category, item.filename, item.lineno)
    return case, notes


def _command_run(arguments):
    """``sph run``: validate everything, then call :func:`sph.simulation.run`."""
    from sph.io.results import RESULT_FILE, check_output_directory

    case, notes = _load_quietly(arguments.case)
    try:
        check_output_directory(arguments.out, overwrite=arguments.overwrite)
    except OSError as error:
        return _fail(f"--out: {_os_message(error)}", EXIT_BAD_INPUT)
    if arguments.threads is not None:
        from sph.core.jit import set_threads

        try:
            set_threads(arguments.threads)
        except ValueError as error:
            return _fail(f"--threads: {error}", EXIT_BAD_INPUT)

    from sph.simulation import SimulationError, run

    if not arguments.quiet:  # after the input checks, so that an error stays the only line
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
    previous = _stop_on_sigterm()
    started = time.time()
    try:
        result = run(
            case,
            out=arguments.out,
            overwrite=arguments.overwrite,
            progress=not arguments.quiet and case.time.progress,
        )
    except SimulationError as error:
        return _fail(error, EXIT_SIMULATION_FAILED)
    except MemoryError:
        return _fail(f"{case.case.name}: out of memory (MemoryError); {str(arguments.out)!r} keeps the snapshots "
                     "written before", EXIT_SIMULATION_FAILED)
    except OSError as error:
        written = arguments.out / RESULT_FILE
        if isinstance(error, (FileExistsError, NotADirectoryError)) or not (
                written.exists() and written.stat().st_mtime >= started - 1.0):
            # the writer could not start (the place changed since it was checked, or refuses a directory)
            return _fail(f"--out: {_os_message(error)}; nothing was written", EXIT_BAD_INPUT)
        return _fail(f"{case.case.name}: writing the result in {str(arguments.out)!r} failed: {_os_message(error)}",
                     EXIT_OUTPUT_ERROR)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if not arguments.quiet:
        times = getattr(result, "times", ())
        print(f"{case.case.name}: {len(times)} snapshot(s) written to {arguments.out}")
    return 0


def _stop_on_sigterm():
    """Make SIGTERM raise RunInterrupted, so the result records "interrupted: SIGTERM"; return the old handler."""

    def interrupt(number, frame):
        raise RunInterrupted(signal.Signals(number).name)

    try:
        return signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not the main thread (main() called from a thread): leave SIGTERM as it is
        return None


def _command_cases(arguments):
    """``sph cases``: one line per shipped case, name and description."""
    names = available_cases()
    width = max((len(name) for name in names), default=0)
    for name in names:
        try:
            description = _load_quietly(str(case_path(name)))[0].case.description
        except CaseError as error:
            description = f"(invalid: {error})"
        print(f"{name:<{width}}  {description}".rstrip())
    return 0


def _command_show(arguments):
    """``sph show``: status, times, fields and metadata of a saved result."""
    from sph.io.results import RESULT_FILE, ResultFileError, open_result

    try:
        result = open_result(arguments.directory)
    except FileNotFoundError as error:
        return _fail(f"{str(arguments.directory)!r} holds no result: {error}", EXIT_BAD_INPUT)
    except ResultFileError as error:
        return _fail(error, EXIT_BAD_INPUT)
    except OSError as error:
        return _fail(f"cannot read {_os_message(error)}", EXIT_BAD_INPUT)
    info = result.case.get("case", {})
    times = ", ".join(f"{time:.6g}" for time in result.times)
    path = arguments.directory if arguments.directory.suffix == ".h5" else arguments.directory / RESULT_FILE
    rows = [
        ("result", str(path)),
        ("case", f"{info.get('name', '?')} ({info.get('physics', '?')})"),
        ("status", result.status),
        ("parameters", result.attrs.get("parameter_hash", "?")),
        ("version", result.attrs.get("sph_version", "?")),
        ("particles", f"{result.particle_count} in {result.dimension}D"),
        ("snapshots", f"{len(result)} at t = {times} s" if len(result) else "0"),
        ("fields", ", ".join(result.field_names) or "none"),
    ]
    known = {"case_toml_json", "parameter_hash", "status", "sph_version", "dimension", "field_names", "snapshot_count"}
    rows += [(key, str(value)) for key, value in sorted(result.attrs.items()) if key not in known]
    width = max(len(label) for label, _ in rows)
    for label, value in rows:
        print(f"{label:<{width}}  {value}")
    if len(result) and result.particle_count:
        time = result.times[-1]
        print(f"at t = {time:.6g} s:")
        for name in result.field_names:
            values = result.field(name, -1)
            print(f"  {name:<{width}}  min {values.min():.6g}  max {values.max():.6g}")
    return 0


def _os_message(error):
    """An OSError as one line naming the path and the reason."""
    if error.filename is not None and error.strerror:
        where = repr(os.fsdecode(error.filename)) if isinstance(error.filename, (str, bytes)) else error.filename
        if error.filename2 is not None:
            where = f"{where} -> {os.fsdecode(error.filename2)!r}"
        return f"{where}: {error.strerror}"
    return str(error)


def closed_stdout():
    """Stdout's reader went away (``| head``): drop the rest quietly and return EXIT_BROKEN_PIPE.

    Python's recipe (documentation of the signal module, note on SIGPIPE): point stdout at devnull, so
    that flushing it again at exit does not raise a second time.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout without a file descriptor (captured)
        pass
    return EXIT_BROKEN_PIPE


def _fail(error, code):
    """Print ``error: <message>`` on stderr and return ``code``; one line unless a CaseError lists problems."""
    text = str(error)
    if not isinstance(error, CaseError):
        text = " ".join(line.strip() for line in text.splitlines())
    print(f"error: {text}", file=sys.stderr)
    return code

"""Command line: ``sph run``, ``sph cases`` and ``sph show``.

::

    sph run CASE --out DIR [--overwrite] [--threads N] [--quiet]
    sph cases
    sph show DIR

``CASE`` is a path to a TOML case file or the name of a shipped case (see
``sph cases``). The case and the output directory are checked completely
before anything is written. Exit codes: 0 success, 2 bad input (invalid case,
existing result, bad option), 3 the simulation failed, 130 interrupted.
"""

import argparse
import sys
from pathlib import Path

from sph.io.case import CaseError, available_cases, case_path, load_case

#: Exit code for bad input: invalid case file, existing result, bad option.
EXIT_BAD_INPUT = 2

#: Exit code for a simulation that started but failed.
EXIT_SIMULATION_FAILED = 3

#: Exit code after Ctrl-C.
EXIT_INTERRUPTED = 130


def main(argv=None):
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    parser = _parser()
    try:
        arguments = parser.parse_args(argv)
    except SystemExit as exit_request:  # --help, or a usage error already printed by argparse
        return exit_request.code if isinstance(exit_request.code, int) else EXIT_BAD_INPUT
    try:
        return arguments.command(arguments)
    except (CaseError, FileExistsError, FileNotFoundError) as error:
        return _fail(error, EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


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
    """Load ``text`` as a case file path, or else as the name of a shipped case; CaseError if neither."""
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


def _command_run(arguments):
    """``sph run``: validate everything, then call :func:`sph.simulation.run`."""
    from sph.io.results import check_output_directory

    case = resolve_case(arguments.case)
    check_output_directory(arguments.out, overwrite=arguments.overwrite)
    if arguments.threads is not None:
        from sph.core.jit import set_threads

        try:
            set_threads(arguments.threads)
        except ValueError as error:
            return _fail(f"--threads: {error}", EXIT_BAD_INPUT)

    from sph.simulation import SimulationError, run

    try:
        result = run(
            case,
            out=arguments.out,
            overwrite=arguments.overwrite,
            progress=not arguments.quiet and case.time.progress,
        )
    except SimulationError as error:
        return _fail(error, EXIT_SIMULATION_FAILED)
    if not arguments.quiet:
        times = getattr(result, "times", ())
        print(f"{case.case.name}: {len(times)} snapshot(s) written to {arguments.out}")
    return 0


def _command_cases(arguments):
    """``sph cases``: one line per shipped case, name and description."""
    names = available_cases()
    width = max((len(name) for name in names), default=0)
    for name in names:
        try:
            description = load_case(case_path(name)).case.description
        except CaseError as error:
            description = f"(invalid: {error})"
        print(f"{name:<{width}}  {description}".rstrip())
    return 0


def _command_show(arguments):
    """``sph show``: status, times, fields and metadata of a saved result."""
    from sph.io.results import RESULT_FILE, open_result

    try:
        result = open_result(arguments.directory)
    except OSError as error:
        if isinstance(error, FileNotFoundError):
            raise
        return _fail(f"cannot read {arguments.directory / RESULT_FILE}: {error}", EXIT_BAD_INPUT)
    info = result.case.get("case", {})
    rows = [
        ("result", str(arguments.directory / RESULT_FILE)),
        ("case", f"{info.get('name', '?')} ({info.get('physics', '?')})"),
        ("status", result.status),
        ("parameters", result.attrs.get("parameter_hash", "?")),
        ("version", result.attrs.get("sph_version", "?")),
        ("particles", f"{result.particle_count} in {result.dimension}D"),
        ("snapshots", f"{len(result)} at t = " + ", ".join(f"{time:.6g}" for time in result.times) + " s"),
        ("fields", ", ".join(result.field_names) or "none"),
    ]
    known = {"case_toml_json", "parameter_hash", "status", "sph_version", "dimension", "field_names"}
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


def _fail(error, code):
    """Print ``error: <message>`` on stderr and return ``code``."""
    print(f"error: {error}", file=sys.stderr)
    return code

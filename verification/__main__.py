"""Command line of the verification harness.

    python -m verification list
    python -m verification run [CASE ...] --level ci|full --jobs N --out DIR [--no-report]
    python -m verification report DIR
    python -m verification bench [--sizes 10000 40000 160000] [--threads 1 2]
    python -m verification kill-test [--trials 20] [--case NAME] [--seed 0] [--out DIR]
    python -m verification sweep [CASE ...] [--timeout 60] [--jobs 2] [--out FILE]
    python -m verification compare OLD_DIR NEW_DIR [--tolerance 1e-10] [--cases NAME ...]

``run`` exits with status 1 when any comparison or order check fails, so it
can gate a pipeline, and 2 on bad arguments; ``kill-test`` (verification.faults)
exits with status 1 when a killed run's result is not truthful; ``compare`` (verification.compare) with
status 1 when a check that passed in OLD_DIR fails in NEW_DIR.
"""

import argparse
import sys

from verification import registry


def _list(arguments):
    for name in registry.names():
        case = registry.get(name)
        ladders = "; ".join(f"{level}: {len(case.ladder[level])} rungs" for level in registry.LEVELS)
        print(f"{name:36s} {case.title}  [{ladders}]")
    return 0


def _run(arguments):
    from verification.harness import run_cases

    unknown = [name for name in arguments.cases if name not in registry.names()]
    if unknown:
        print(f"error: unknown case(s) {', '.join(unknown)}; see `python -m verification list`", file=sys.stderr)
        return 2
    command = "python -m verification " + " ".join(sys.argv[1:])
    if arguments.jobs > 1 and len(arguments.cases) != 1:
        # the case processes would otherwise each compile the coupled solver from a cold cache (sph.warmup);
        # one case runs in one process, which compiles what it needs once
        from sph.warmup import warm_up

        try:
            times = warm_up()
            print("coupled solver compiled or loaded from the cache: "
                  + ", ".join(f"{dim}D {seconds:.0f} s" for dim, seconds in times.items()))
        except RuntimeError as error:
            # the cases that need the solver report the failure themselves
            print(f"warning: {error}", file=sys.stderr)
    summary = run_cases(arguments.cases, arguments.level, arguments.out, arguments.jobs, not arguments.quiet, command)
    for outcome in summary["outcomes"]:
        print(f"{'pass' if outcome['passed'] else 'FAIL'}  {outcome['name']}  ({outcome['wall_time_s']:.1f} s)")
    if not arguments.no_report:
        from verification.report import render_report

        html, pdf = render_report(arguments.out)
        print(f"report: {html}\n        {pdf} ({_pages(pdf)})")
    print(f"{'all passed' if summary['passed'] else 'FAILED'} in {summary['wall_time_s']:.1f} s")
    return 0 if summary["passed"] else 1


def _pages(pdf):
    """ "41 pages: 30 main, 11 appendix", from the page counts the report stores beside the PDF."""
    import json

    from verification.report.render import PAGES_FILE

    pages = json.loads((pdf.parent / PAGES_FILE).read_text())
    return f"{pages['pages']} pages: {pages['main']} main, {pages['appendix']} appendix"


def _report(arguments):
    from verification.report import render_report

    html, pdf = render_report(arguments.directory)
    print(f"{html}\n{pdf} ({_pages(pdf)})")
    return 0


def _bench(arguments):
    from verification.bench import (run_benchmarks, run_coupled_benchmark, run_coupled_implicit_benchmark,
                                    run_coupled_pass_benchmark, run_implicit_solver_benchmark, run_seepage_benchmark,
                                    run_stress_benchmark)

    run_benchmarks(arguments.sizes, arguments.threads, arguments.repeats)
    run_stress_benchmark(arguments.sizes, arguments.threads, arguments.repeats)
    run_coupled_benchmark(arguments.sizes, arguments.threads)
    run_coupled_pass_benchmark(arguments.sizes, arguments.threads)
    run_seepage_benchmark(arguments.sizes, arguments.threads)
    run_coupled_implicit_benchmark(arguments.sizes)
    run_implicit_solver_benchmark(arguments.sizes)
    return 0


def _kill_test(arguments):
    from sph.io.case import available_cases
    from verification.faults import kill_test

    if arguments.trials < 1:
        print(f"error: --trials = {arguments.trials}: must be at least 1", file=sys.stderr)
        return 2
    if arguments.case not in available_cases():
        print(f"error: --case = {arguments.case!r}: no shipped case of that name (see `sph cases`)", file=sys.stderr)
        return 2
    summary = kill_test(arguments.trials, arguments.case, arguments.seed, arguments.out)
    return 0 if summary["passed"] else 1


def _sweep(arguments):
    from sph.io.case import available_cases
    from verification.mutation import summary_table, sweep

    unknown = [name for name in arguments.cases if name not in available_cases()]
    if unknown:
        print(f"error: unknown case(s) {', '.join(unknown)}; see `sph cases`", file=sys.stderr)
        return 2
    records = sweep(arguments.cases or available_cases(), arguments.timeout, arguments.jobs, arguments.out)
    print(summary_table(records))
    bad = sum(record["class"] in ("traceback", "signal", "nonsense") for record in records)
    return 1 if bad else 0


def _compare(arguments):
    from verification.compare import compare_runs, format_comparison

    try:
        result = compare_runs(arguments.old, arguments.new, arguments.tolerance, arguments.cases)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(format_comparison(result, arguments.most))
    return 1 if result.newly_failing else 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m verification", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("list", help="list the registered cases").set_defaults(handler=_list)
    run = commands.add_parser("run", help="run cases and write metrics and the report")
    run.add_argument("cases", nargs="*", help="case names (default: all)")
    run.add_argument("--level", choices=registry.LEVELS, default="ci")
    run.add_argument("--jobs", type=int, default=1, help="cases run in parallel processes")
    run.add_argument("--out", default="reports/latest", help="output directory (default reports/latest)")
    run.add_argument("--no-report", action="store_true", help="write metrics only")
    run.add_argument("--quiet", action="store_true", help="no progress display")
    run.set_defaults(handler=_run)
    report = commands.add_parser("report", help="render the HTML and PDF report of stored results")
    report.add_argument("directory")
    report.set_defaults(handler=_report)
    bench = commands.add_parser("bench", help="time the SPH kernels on 2D jittered lattices")
    bench.add_argument("--sizes", type=int, nargs="+", default=[10_000, 40_000, 160_000])
    bench.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    bench.add_argument("--repeats", type=int, default=20)
    bench.set_defaults(handler=_bench)
    kill = commands.add_parser("kill-test", help="kill runs at random moments; check their results tell the truth")
    kill.add_argument("--trials", type=int, default=20)
    kill.add_argument("--case", default="advection_gaussian", help="shipped case (default advection_gaussian)")
    kill.add_argument("--seed", type=int, default=0, help="seed of the kill moments and limits")
    kill.add_argument("--out", help="keep the runs in this directory (default: a temporary one, removed)")
    kill.set_defaults(handler=_kill_test)
    mutation = commands.add_parser("sweep", help="run every shipped case with one key mutated; tabulate outcomes")
    mutation.add_argument("cases", nargs="*", help="shipped case names (default: all)")
    mutation.add_argument("--timeout", type=float, default=60.0, help="seconds per run (default 60)")
    mutation.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    mutation.add_argument("--out", help="JSON lines file of every record")
    mutation.set_defaults(handler=_sweep)
    compare = commands.add_parser("compare", help="what moved between two stored runs: numbers and verdicts")
    compare.add_argument("old", help="the --out of the earlier run")
    compare.add_argument("new", help="the --out of the later run")
    compare.add_argument("--tolerance", type=float, default=1e-10,
                         help="relative change below which a number counts as unchanged (default 1e-10)")
    compare.add_argument("--cases", nargs="+", help="only these cases")
    compare.add_argument("--most", type=int, default=20, help="moved numbers listed per case (default 20)")
    compare.set_defaults(handler=_compare)
    arguments = parser.parse_args(argv)
    if getattr(arguments, "jobs", 1) < 1:
        parser.error(f"--jobs = {arguments.jobs}: must be at least 1")
    try:
        code = arguments.handler(arguments)
        sys.stdout.flush()  # a closed pipe (| head) shows here rather than at exit
        return code
    except BrokenPipeError:
        from sph.cli import closed_stdout

        return closed_stdout()


if __name__ == "__main__":
    sys.exit(main())

"""Command line: ``python -m verification.report RESULTS_DIR [--out DIR]``."""

import argparse
import sys

from verification.report.render import render_report


def build_parser():
    """Argument parser of the report command."""
    parser = argparse.ArgumentParser(
        prog="python -m verification.report",
        description="Render stored verification results to report.html and report.pdf "
        "(reads files only, never reruns a solver).",
    )
    parser.add_argument("results_dir", help="directory holding summary.json and one folder per case")
    parser.add_argument("--out", dest="output_dir", metavar="DIR", default=None,
                        help="where to write the report (default: RESULTS_DIR)")
    return parser


def main(argv=None):
    """Render the report and print the HTML and PDF paths; return the exit status."""
    arguments = build_parser().parse_args(argv)
    try:
        html_path, pdf_path = render_report(arguments.results_dir, arguments.output_dir)
    except FileNotFoundError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(html_path)
    print(pdf_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

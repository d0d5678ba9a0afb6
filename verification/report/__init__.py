"""Render a verification harness results directory into a self-contained HTML report and a PDF.

Public API::

    from verification.report import render_report
    html_path, pdf_path = render_report("results/ci")

or from the shell: ``python -m verification.report RESULTS_DIR [--out DIR]``.
"""

from verification.report.render import render_report

__all__ = ["render_report"]

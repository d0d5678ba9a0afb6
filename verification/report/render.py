"""Assemble the report context from stored results and render it to HTML and PDF."""

import pathlib
import re

from verification.report import formatting as fmt
from verification.report.loading import load_results
from verification.report.plots import FigureDataError, draw_figure, find_order

TEMPLATE_DIR = pathlib.Path(__file__).parent / "templates"
HTML_TEMPLATE = "report.html"
HTML_FILE = "report.html"
PDF_FILE = "report.pdf"
REPORT_TITLE = "Verification report"


def case_anchor(name):
    """An HTML id for a case section, e.g. ``case-advection_gaussian``."""
    return "case-" + re.sub(r"[^A-Za-z0-9_-]+", "-", name)


def status_fields(passed):
    """The display word and CSS class of a pass/fail outcome."""
    return {"status": fmt.status_word(passed), "status_class": fmt.status_class(passed)}


def order_passed(order):
    """The stored outcome of an order check, as a list for combine_status (empty if no order)."""
    return [order.get("passed")] if order else []


def summary_row(case, quantity="", norm="", comparison=None, order=None, passed=None):
    """One row of the overall summary table."""
    comparison = comparison or {}
    return {
        "case_title": case.metrics.get("title") or case.name,
        "anchor": case_anchor(case.name),
        "quantity": quantity or fmt.MISSING,
        "norm": norm or fmt.MISSING,
        "spacing": fmt.format_number(comparison.get("spacing")),
        "value": fmt.format_number(comparison.get("value")),
        "tolerance": fmt.format_number(comparison.get("tolerance")),
        "order": fmt.format_order(order),
        "order_class": fmt.status_class(order.get("passed")) if order else "",
        **status_fields(passed),
    }


def case_summary_rows(case):
    """Summary rows of one case: every comparison, then orders no comparison covers."""
    comparisons = case.metrics.get("comparisons") or []
    orders = case.metrics.get("orders") or []
    rows = []
    for comparison in comparisons:
        quantity, norm = comparison.get("quantity"), comparison.get("norm")
        order = find_order(orders, quantity, norm)
        passed = fmt.combine_status([comparison.get("passed")] + order_passed(order))
        rows.append(summary_row(case, quantity, norm, comparison, order, passed))
    compared = {(item.get("quantity"), item.get("norm")) for item in comparisons}
    for order in orders:
        quantity, norm = order.get("quantity"), order.get("norm")
        if (quantity, norm) not in compared:
            rows.append(summary_row(case, quantity, norm, None, order, order.get("passed")))
    if not rows:
        rows.append(summary_row(case, passed=case.metrics.get("passed")))
    return rows


def comparison_rows(comparisons):
    """Display rows of a case's comparisons table."""
    return [
        {
            "quantity": item.get("quantity") or fmt.MISSING,
            "norm": item.get("norm") or fmt.MISSING,
            "rung": fmt.format_number(item.get("rung")),
            "spacing": fmt.format_number(item.get("spacing")),
            "value": fmt.format_number(item.get("value")),
            "scale": fmt.format_number(item.get("scale")),
            "tolerance": fmt.format_number(item.get("tolerance")),
            "tolerance_source": fmt.format_number(item.get("tolerance_source")),
            **status_fields(item.get("passed")),
        }
        for item in comparisons
    ]


def order_rows(orders):
    """Display rows of a case's observed-order table."""
    return [
        {
            "quantity": item.get("quantity") or fmt.MISSING,
            "norm": item.get("norm") or fmt.MISSING,
            "observed": fmt.format_number(item.get("observed")),
            "expected": fmt.format_number(item.get("expected")),
            "minimum": fmt.format_number(item.get("minimum")),
            "gci_fine": fmt.format_number(item.get("gci_fine")),
            "gci_safety_factor": fmt.format_number(item.get("gci_safety_factor")),
            "spacings": fmt.format_spacing_list(item.get("spacings")),
            "errors": fmt.format_spacing_list(item.get("errors")),
            **status_fields(item.get("passed")),
        }
        for item in orders
    ]


def figure_entries(case, first_number):
    """Drawn figures of a case, numbered from ``first_number``; failures become notices."""
    orders = case.metrics.get("orders") or []
    entries = []
    for offset, spec in enumerate(case.metrics.get("figures") or []):
        entry = {"number": first_number + offset, "title": spec.get("title") or "", "image": None}
        try:
            entry["image"] = draw_figure(spec, case.arrays, orders)
        except FigureDataError as error:
            entry["error"] = str(error)
        entries.append(entry)
    return entries


def table_entries(tables):
    """Free-form case tables with every cell formatted."""
    return [
        {
            "title": table.get("title") or "",
            "columns": [fmt.format_number(column) for column in table.get("columns") or []],
            "rows": [[fmt.format_number(cell) for cell in row] for row in table.get("rows") or []],
        }
        for table in tables
    ]


def case_context(case, first_figure_number):
    """Everything the template shows for one case section."""
    metrics = case.metrics
    return {
        "anchor": case_anchor(case.name),
        "name": case.name,
        "title": metrics.get("title") or case.name,
        "metrics_found": case.metrics_found,
        "metrics_path": str(case.directory / "metrics.json"),
        "level": fmt.format_number(metrics.get("level")),
        "description": fmt.paragraphs(metrics.get("description")),
        "ladder": fmt.format_spacing_list(metrics.get("ladder")),
        "comparisons": comparison_rows(metrics.get("comparisons") or []),
        "orders": order_rows(metrics.get("orders") or []),
        "figures": figure_entries(case, first_figure_number),
        "tables": table_entries(metrics.get("tables") or []),
        "notes": [str(note) for note in metrics.get("notes") or [] if not fmt.is_missing(note)],
        "parameter_hash": fmt.format_number(metrics.get("parameter_hash")),
        "wall_time": fmt.format_duration(metrics.get("wall_time_s")),
        "parameters": fmt.pretty_json(metrics.get("parameters") or {}),
        **status_fields(metrics.get("passed")),
    }


def case_contexts(cases):
    """Section contexts of all cases, with figure numbers running through the report."""
    contexts = []
    next_figure = 1
    for case in cases:
        context = case_context(case, next_figure)
        next_figure += len(context["figures"])
        contexts.append(context)
    return contexts


def provenance_context(provenance):
    """The run's provenance fields and package versions, formatted for display."""
    provenance = provenance or {}
    dirty = provenance.get("git_dirty")
    packages = provenance.get("packages") or {}
    return {
        "git_commit": fmt.format_number(provenance.get("git_commit")),
        "git_dirty": {True: "yes (uncommitted changes)", False: "no"}.get(dirty, fmt.MISSING),
        "dirty_class": "fail" if dirty else "",
        "command": fmt.format_number(provenance.get("command")),
        "python": fmt.format_number(provenance.get("python")),
        "platform": fmt.format_number(provenance.get("platform")),
        "machine": fmt.format_number(provenance.get("machine")),
        "cpu_count": fmt.format_number(provenance.get("cpu_count")),
        "packages": [(name, fmt.format_number(packages[name])) for name in sorted(packages)],
    }


def report_context(results):
    """The full template context for a loaded results directory."""
    summary = results.summary
    cases = case_contexts(results.cases)
    return {
        "title": REPORT_TITLE,
        "level": fmt.format_number(summary.get("level")),
        "date": fmt.format_timestamp(summary.get("started")),
        "wall_time": fmt.format_duration(summary.get("wall_time_s")),
        "results_dir": str(results.directory),
        "case_count": len(cases),
        "failed_cases": sum(1 for case in cases if case["status_class"] == "fail"),
        "summary_rows": [row for case in results.cases for row in case_summary_rows(case)],
        "cases": cases,
        "provenance": provenance_context(summary.get("provenance")),
        **status_fields(summary.get("passed")),
    }


def template_environment():
    """A Jinja2 environment over the bundled templates, escaping HTML."""
    import jinja2

    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATE_DIR),
        autoescape=jinja2.select_autoescape(["html"]),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def render_html(context):
    """The self-contained report HTML (stylesheet inlined, figures as data URIs)."""
    return template_environment().get_template(HTML_TEMPLATE).render(**context)


def write_pdf(html, pdf_path, base_dir):
    """Typeset the report HTML to PDF with WeasyPrint."""
    import weasyprint

    weasyprint.HTML(string=html, base_url=str(base_dir)).write_pdf(str(pdf_path))


def render_report(results_dir, output_dir=None):
    """Render a harness results directory to ``report.html`` and ``report.pdf``.

    Reads only the stored ``summary.json`` and per-case ``metrics.json`` /
    ``arrays.npz``; never reruns a solver. ``output_dir`` defaults to
    ``results_dir`` and is created if needed. Returns ``(html_path, pdf_path)``.
    Raises FileNotFoundError if ``results_dir`` has no ``summary.json``.
    """
    results = load_results(results_dir)
    output_dir = pathlib.Path(output_dir) if output_dir is not None else results.directory
    output_dir.mkdir(parents=True, exist_ok=True)
    html = render_html(report_context(results))
    html_path = output_dir / HTML_FILE
    pdf_path = output_dir / PDF_FILE
    html_path.write_text(html, encoding="utf-8")
    write_pdf(html, pdf_path, output_dir)
    return html_path, pdf_path

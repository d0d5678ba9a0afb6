"""Assemble the report context from stored results and render it to HTML and PDF."""

import json
import pathlib
import re

from verification.registry import REGRESSION_BAND, stored_kind
from verification.report import formatting as fmt
from verification.report.loading import load_results
from verification.report.plots import FigureDataError, draw_figure

TEMPLATE_DIR = pathlib.Path(__file__).parent / "templates"
HTML_TEMPLATE = "report.html"
HTML_FILE = "report.html"
PDF_FILE = "report.pdf"
REPORT_TITLE = "Verification report"
#: The id of the appendix (regression baselines, case parameters) in the report.
APPENDIX_ANCHOR = "appendix"
PAGES_FILE = "report_pages.json"


def case_anchor(name):
    """An HTML id for a case section, e.g. ``case-advection_gaussian``."""
    return "case-" + re.sub(r"[^A-Za-z0-9_-]+", "-", name)


def status_fields(passed):
    """The display word and CSS class of a pass/fail outcome."""
    return {"status": fmt.status_word(passed), "status_class": fmt.status_class(passed)}


def split_comparisons(comparisons):
    """(accuracy claims, regression baselines) of a case's stored comparisons."""
    accuracy = [item for item in comparisons if stored_kind(item) == "accuracy"]
    baselines = [item for item in comparisons if stored_kind(item) == "regression"]
    return accuracy, baselines


def headline_claim(metrics):
    """The accuracy claim shown on the first page: the one the case names, else its first."""
    accuracy, _ = split_comparisons(metrics.get("comparisons") or [])
    wanted = metrics.get("headline")
    for item in accuracy:
        if wanted and item.get("label") == wanted:
            return item
    return accuracy[0] if accuracy else None


def headline_order(metrics, claim):
    """The order check shown on the first page: on the headline's quantity if there is one, else the first."""
    orders = metrics.get("orders") or []
    if claim is not None:
        for order in orders:
            if order.get("quantity") == claim.get("quantity"):
                return order
    return orders[0] if orders else None


def overview_row(case):
    """One row of the first page: the case, its headline error against its target, its order, its verdict."""
    metrics = case.metrics
    claim = headline_claim(metrics)
    order = headline_order(metrics, claim)
    comparisons = metrics.get("comparisons") or []
    accuracy, baselines = split_comparisons(comparisons)
    orders = metrics.get("orders") or []
    moved = sum(1 for item in baselines if baseline_moved(item))
    worse = any(item.get("passed") is False for item in baselines)
    claim = claim or {}
    return {
        "case_title": metrics.get("title") or case.name,
        "name": case.name,
        "anchor": case_anchor(case.name),
        "paper_section": fmt.format_number(metrics.get("paper_section")),
        "reference": fmt.format_number(metrics.get("reference") or None),
        "headline": fmt.format_number(claim.get("quantity")) + (f" ({claim['norm']})" if claim.get("norm") else ""),
        "value": fmt.format_number(claim.get("value")),
        "target": fmt.format_number(claim.get("tolerance")),
        "headline_class": fmt.status_class(claim.get("passed")) if claim else "unknown",
        "order": fmt.format_order(order) if order else ("no ladder" if len(metrics.get("ladder") or []) < 2
                                                         else "no order check"),
        "order_class": fmt.status_class(order.get("passed")) if order else "",
        "accuracy": fmt.count_passed(accuracy),
        "orders": fmt.count_passed(orders),
        "baselines": fmt.count_passed(baselines) + (f", {moved} moved" if moved else ""),
        "baselines_class": "fail" if worse else ("moved" if moved else ""),
        "wall_time": fmt.format_duration(metrics.get("wall_time_s")),
        **status_fields(metrics.get("passed")),
    }


def comparison_rows(comparisons):
    """Display rows of a case's accuracy claims."""
    return [
        {
            "quantity": item.get("quantity") or fmt.MISSING,
            "norm": item.get("norm") or fmt.MISSING,
            "rung": fmt.format_number(item.get("rung")),
            "spacing": fmt.format_number(item.get("spacing")),
            "value": fmt.format_number(item.get("value")),
            "scale": fmt.format_number(item.get("scale")),
            "tolerance": fmt.format_number(item.get("tolerance")),
            "basis": fmt.format_number(item.get("basis")),
            "tolerance_source": fmt.format_number(item.get("tolerance_source")),
            **status_fields(item.get("passed")),
        }
        for item in comparisons
    ]


def baseline_status(item):
    """How a regression baseline reads: unchanged, or "regression: changed since COMMIT" when it moved."""
    commit = item.get("baseline_commit") or "its baseline"
    if item.get("passed") is False:
        return f"regression: changed since {commit} (worse)"
    if baseline_moved(item):
        return f"regression: changed since {commit} (better: re-measure the baseline)"
    return "unchanged"


def baseline_moved(item):
    """Whether a baseline left its band; for results stored without "moved", below the band's lower edge
    (tolerance / band^2: the band's top is band x measured, its foot measured / band)."""
    if "moved" in item:
        return bool(item["moved"])
    value, tolerance = item.get("value"), item.get("tolerance")
    if fmt.is_missing(value) or fmt.is_missing(tolerance):
        return item.get("passed") is False
    return item.get("passed") is False or value < tolerance / REGRESSION_BAND**2


def baseline_rows(baselines):
    """Display rows of a case's regression baselines."""
    return [
        {
            "quantity": item.get("quantity") or fmt.MISSING,
            "norm": item.get("norm") or fmt.MISSING,
            "spacing": fmt.format_number(item.get("spacing")),
            "value": fmt.format_number(item.get("value")),
            "measured": fmt.format_number(item.get("measured")),
            "tolerance": fmt.format_number(item.get("tolerance")),
            "recorded": " ".join(str(item[key]) for key in ("baseline_date", "baseline_commit") if item.get(key))
                        or fmt.format_number(item.get("tolerance_source")),
            "change": baseline_status(item),
            "status_class": "fail" if item.get("passed") is False else ("moved" if baseline_moved(item) else "pass"),
        }
        for item in baselines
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
            "reason": fmt.format_number(item.get("reason")),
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
    accuracy, baselines = split_comparisons(metrics.get("comparisons") or [])
    return {
        "anchor": case_anchor(case.name),
        "name": case.name,
        "title": metrics.get("title") or case.name,
        "metrics_found": case.metrics_found,
        "metrics_path": str(case.directory / "metrics.json"),
        "level": fmt.format_number(metrics.get("level")),
        "description": fmt.paragraphs(metrics.get("description")),
        "ladder": fmt.format_spacing_list(metrics.get("ladder")),
        "paper_section": fmt.format_number(metrics.get("paper_section")),
        "reference": fmt.format_number(metrics.get("reference") or None),
        "comparisons": comparison_rows(accuracy),
        "baselines": baseline_rows(baselines),
        "orders": order_rows(metrics.get("orders") or []),
        "figures": figure_entries(case, first_figure_number),
        "tables": table_entries(metrics.get("tables") or []),
        "notes": [str(note) for note in metrics.get("notes") or [] if not fmt.is_missing(note)],
        "parameter_hash": fmt.format_number(metrics.get("parameter_hash")),
        "wall_time": fmt.format_duration(metrics.get("wall_time_s")),
        "parameters": fmt.parameter_rows(metrics.get("parameters") or {}),
        **status_fields(metrics.get("passed")),
    }


def numbered_notes(rows, key):
    """Replace each row's long text ``key`` by a note number; return the distinct texts in order (the notes).

    Many checks of a case share one source or one reason: listed once under the table, they keep each row
    to a line."""
    notes = []
    for row in rows:
        text = row[key]
        if text not in notes:
            notes.append(text)
        row[key] = notes.index(text) + 1
    return notes


def case_contexts(cases):
    """Section contexts of all cases, with figure numbers running through the report.

    A description equal to an earlier case's (cases registered from one module share it) is shown once:
    the later cases refer to the first."""
    contexts = []
    next_figure = 1
    described = {}
    for case in cases:
        context = case_context(case, next_figure)
        next_figure += len(context["figures"])
        context["comparison_notes"] = numbered_notes(context["comparisons"], "tolerance_source")
        context["order_notes"] = numbered_notes(context["orders"], "reason")
        text = case.metrics.get("description")
        context["described_in"] = described.get(text) if text else None
        if text and text not in described:
            described[text] = {"anchor": context["anchor"], "name": context["name"]}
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
        "overview_rows": [overview_row(case) for case in results.cases],
        "regression_band": f"{REGRESSION_BAND:g}",
        "counts": _totals(results.cases),
        "cases": cases,
        "provenance": provenance_context(summary.get("provenance")),
        **status_fields(summary.get("passed")),
    }


def _totals(cases):
    """Numbers of accuracy claims, order checks and regression baselines over all cases."""
    totals = {"accuracy": 0, "order": 0, "regression": 0}
    for case in cases:
        accuracy, baselines = split_comparisons(case.metrics.get("comparisons") or [])
        totals["accuracy"] += len(accuracy)
        totals["regression"] += len(baselines)
        totals["order"] += len(case.metrics.get("orders") or [])
    return totals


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


def render_html(context, pdf=False):
    """The self-contained report HTML (stylesheet inlined, figures as data URIs).

    ``pdf=True`` gives the version for print: the regression baselines and the case parameters, folded
    away in ``<details>`` on screen, move to an appendix after the cases.
    """
    return template_environment().get_template(HTML_TEMPLATE).render(**context, pdf=pdf)


def write_pdf(html, pdf_path, base_dir):
    """Typeset the report HTML to PDF with WeasyPrint; return (pages, pages before the appendix)."""
    import weasyprint

    document = weasyprint.HTML(string=html, base_url=str(base_dir)).render()
    document.write_pdf(str(pdf_path))
    main_pages = next((number for number, page in enumerate(document.pages) if APPENDIX_ANCHOR in page.anchors),
                      len(document.pages))
    return len(document.pages), main_pages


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
    context = report_context(results)
    html_path = output_dir / HTML_FILE
    pdf_path = output_dir / PDF_FILE
    html_path.write_text(render_html(context), encoding="utf-8")
    pages, main_pages = write_pdf(render_html(context, pdf=True), pdf_path, output_dir)
    (output_dir / PAGES_FILE).write_text(json.dumps({"pages": pages, "main": main_pages,
                                                     "appendix": pages - main_pages}, indent=1))
    return html_path, pdf_path

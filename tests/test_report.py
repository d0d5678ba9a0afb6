"""Tests of the verification report renderer on a synthetic results directory."""

import json
import re

import numpy as np
import pytest

from verification.report import render_report
from verification.report.__main__ import main as report_main

CASE_TITLE = "Pure advection, Gaussian profile"
SECOND_TITLE = "Gradient on a regular 2D lattice"


def write_json(path, payload):
    """Write ``payload`` as JSON, creating parent directories."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2), encoding="utf-8")


def summary_payload():
    """A summary.json as the harness writes it, for a failed run."""
    return {
        "level": "ci",
        "started": "2026-12-13T09:00:00Z",
        "wall_time_s": 12.3,
        "passed": False,
        "provenance": {
            "git_commit": "abc123",
            "git_dirty": True,
            "python": "3.11.7",
            "platform": "Linux-test",
            "machine": "x86_64",
            "cpu_count": 2,
            "packages": {"numpy": "2.4.6", "numba": "0.68.1"},
            "command": "python -m verification run --level ci",
        },
        "cases": ["advection_gaussian", "gradient_2d_regular", "crashed_case"],
    }


def advection_metrics():
    """A passing case with all figure kinds, a table and a finding."""
    return {
        "name": "advection_gaussian",
        "title": CASE_TITLE,
        "description": "A Gaussian is carried at constant speed u.\n\n"
        "The exact solution is C0 shifted by u times t.\nNo diffusion.",
        "level": "ci",
        "passed": True,
        "wall_time_s": 3.2,
        "parameters": {"flow": {"speed": 0.01}, "kernel": "cubic"},
        "parameter_hash": "0" * 64,
        "ladder": [0.02, 0.01, 0.005],
        "paper_section": "3.4.3",
        "reference": "exact C0(x - v t)",
        "comparisons": [
            {"label": "accuracy: concentration (L2)", "kind": "accuracy", "basis": "physical scale",
             "quantity": "concentration", "norm": "L2", "rung": 2, "spacing": 0.005,
             "value": 1.2e-3, "scale": "peak of C0 (1.0)", "tolerance": 5e-3,
             "tolerance_source": "half a percent of the peak", "passed": True},
            {"label": "regression: centroid (relative)", "kind": "regression", "quantity": "centroid",
             "norm": "relative", "rung": 2, "spacing": 0.005, "value": 1e-7, "scale": "distance travelled",
             "tolerance": 3.3e-7, "measured": 2.6e-7, "measured_where": "dx = 0.005 m",
             "baseline_date": "2026-12-13", "baseline_commit": "a1e556f", "moved": True,
             "tolerance_source": "regression: 1.25 x measured", "passed": True},
        ],
        "orders": [
            {"quantity": "concentration", "norm": "L2", "observed": 1.93, "expected": 2.0,
             "minimum": 1.5, "passed": True, "gci_fine": 0.0012, "gci_safety_factor": 1.25,
             "spacings": [0.02, 0.01, 0.005], "errors": [0.01, 0.0026, 0.0007]},
            {"quantity": "mass", "norm": "Linf", "observed": None, "expected": 2.0,
             "minimum": 1.5, "passed": None, "gci_fine": None, "gci_safety_factor": 1.25,
             "spacings": [0.02, 0.01], "errors": [None, 0.001]},
        ],
        "figures": [
            {"kind": "overlay", "title": "Concentration at t = 58.8 s (dx = 0.005 m)",
             "xlabel": "x (m)", "ylabel": "C (-)",
             "series": [
                 {"label": "SPH", "x": "rung2/x", "y": "rung2/sph_t1", "style": "sph"},
                 {"label": "exact", "x": "rung2/x", "y": "rung2/ref_t1", "style": "reference"},
             ]},
            {"kind": "convergence", "title": "L2 error against spacing",
             "quantity": "concentration", "norm": "L2"},
            {"kind": "line", "title": "Error against regularisation interval",
             "xlabel": "interval (steps)", "ylabel": "L2 error", "logx": True, "logy": True,
             "series": [{"label": "L2", "x": "reg/interval", "y": "reg/l2", "style": "marker"}]},
            {"kind": "convergence", "title": "Mass error with a null entry",
             "quantity": "mass", "norm": "Linf"},
            {"kind": "overlay", "title": "Refers to an array never stored",
             "series": [{"label": "ghost", "x": "rung2/x", "y": "missing/key"}]},
        ],
        "tables": [{"title": "Regularisation study", "columns": ["interval", "L2", "TV"],
                    "rows": [[160, 0.01, 2.0], [320, None, 2.5]]}],
        "notes": ["The regularised error does not converge."],
    }


def gradient_metrics():
    """A failing case with one null value and no figures, tables or notes."""
    return {
        "name": "gradient_2d_regular",
        "title": SECOND_TITLE,
        "description": "Corrected gradient of a linear field.",
        "level": "ci",
        "passed": False,
        "wall_time_s": None,
        "parameters": {"spacing": 0.01},
        "parameter_hash": "f" * 64,
        "ladder": [0.01],
        "comparisons": [
            {"quantity": "gradient", "norm": "Linf", "rung": 0, "spacing": 0.01,
             "value": 0.2, "scale": 1.0, "tolerance": 1e-10,
             "tolerance_source": "round-off", "passed": False},
            {"quantity": "gradient", "norm": "L2", "rung": 0, "spacing": 0.01,
             "value": None, "scale": 1.0, "tolerance": 1e-10,
             "tolerance_source": "round-off", "passed": None},
        ],
    }


@pytest.fixture(scope="module")
def results_dir(tmp_path_factory):
    """A synthetic results directory: two stored cases and one listed without files."""
    root = tmp_path_factory.mktemp("results")
    write_json(root / "summary.json", summary_payload())
    write_json(root / "advection_gaussian" / "metrics.json", advection_metrics())
    write_json(root / "gradient_2d_regular" / "metrics.json", gradient_metrics())
    x_values = np.linspace(0.0, 1.0, 201)
    exact = np.exp(-(((x_values - 0.6) / 0.05) ** 2))
    np.savez(
        root / "advection_gaussian" / "arrays.npz",
        **{
            "rung2/x": x_values,
            "rung2/ref_t1": exact,
            "rung2/sph_t1": exact * 0.98 + 0.001 * np.sin(40 * x_values),
            "reg/interval": np.array([20.0, 40.0, 80.0, 160.0]),
            "reg/l2": np.array([0.004, 0.006, 0.008, 0.01]),
        },
    )
    return root


@pytest.fixture(scope="module")
def rendered(results_dir, tmp_path_factory):
    """Render once into a separate output directory; return (html_path, pdf_path, html)."""
    output_dir = tmp_path_factory.mktemp("report")
    html_path, pdf_path = render_report(results_dir, output_dir)
    return html_path, pdf_path, html_path.read_text(encoding="utf-8")


def test_both_files_are_written(rendered):
    html_path, pdf_path, _ = rendered
    assert html_path.name == "report.html" and html_path.is_file()
    assert pdf_path.name == "report.pdf" and pdf_path.is_file()
    assert pdf_path.read_bytes().startswith(b"%PDF")


def test_html_shows_cases_and_outcome(rendered):
    html = rendered[2]
    assert "Verification report" in html
    assert CASE_TITLE in html and SECOND_TITLE in html
    assert "FAIL" in html and "PASS" in html
    assert "1.93 (\u2265 1.5, theory 2)" in html
    assert "The regularised error does not converge." in html
    assert "Regularisation study" in html
    assert "\u2014" in html  # null values are shown as a dash


def test_html_is_self_contained(rendered):
    html = rendered[2]
    assert html.count("data:image/png;base64,") == 4
    sources = re.findall(r"""src\s*=\s*["']([^"']*)""", html)
    assert len(sources) == 4 and all(source.startswith("data:") for source in sources)
    assert "http://" not in html and "https://" not in html
    assert "<link" not in html
    assert "@page" in html


def test_unavailable_figure_is_reported_not_fatal(rendered):
    html = rendered[2]
    assert "Figure not drawn" in html and "missing/key" in html


def test_case_without_metrics_is_flagged(rendered):
    html = rendered[2]
    assert "crashed_case" in html and "is missing" in html


def test_first_page_has_one_row_per_case(rendered):
    summary = rendered[2].split('id="summary"')[1].split("</section>")[0]
    rows = summary.split("<tbody>")[1].split("</tbody>")[0]
    assert rows.count("<tr>") == 3
    assert "3.4.3" in rows and "exact C0(x - v t)" in rows
    assert "1.93 (\u2265 1.5, theory 2)" in rows
    assert 'href="#case-advection_gaussian"' in rows


def test_table_of_contents_links_every_case(rendered):
    contents = rendered[2].split('id="contents"')[1].split("</nav>")[0]
    for anchor in ("case-advection_gaussian", "case-gradient_2d_regular", "case-crashed_case", "provenance"):
        assert f'href="#{anchor}"' in contents


def test_baselines_and_parameters_are_folded_away_on_screen(rendered):
    case = rendered[2].split('id="case-advection_gaussian"')[1].split("</section>")[0]
    claims = case.split("<h3>Accuracy claims</h3>")[1].split("</ol>")[0]
    assert "half a percent of the peak" in claims.split("</table>")[1] and "centroid" not in claims
    folded = case.split("<details>")[1]
    assert "Regression baselines (1)" in folded
    assert "regression: changed since a1e556f" in folded
    assert "<code>flow.speed</code>" in case.split("Case parameters")[1]


def test_a_shared_description_is_shown_once(tmp_path):
    from verification.report.loading import CaseArrays, CaseResult
    from verification.report.render import case_contexts

    metrics = {"name": "a", "title": "A", "description": "The same problem.", "comparisons": [], "orders": []}
    cases = [CaseResult(name, tmp_path, dict(metrics, name=name), CaseArrays(tmp_path / "none.npz"))
             for name in ("first", "second")]
    first, second = case_contexts(cases)
    assert first["described_in"] is None and second["described_in"]["name"] == "first"


def test_a_baseline_stored_without_moved_is_judged_from_its_band():
    from verification.report.render import baseline_moved

    assert baseline_moved({"value": 1e-5, "tolerance": 1e-3, "passed": True})
    assert not baseline_moved({"value": 7e-4, "tolerance": 1e-3, "passed": True})
    assert baseline_moved({"value": 2e-3, "tolerance": 1e-3, "passed": False})


def test_results_without_kinds_are_classified(rendered):
    case = rendered[2].split('id="case-gradient_2d_regular"')[1].split("</section>")[0]
    assert "<h3>Accuracy claims</h3>" in case and "Regression baselines" not in case


def test_pdf_version_moves_baselines_and_parameters_to_an_appendix(results_dir):
    from verification.report.loading import load_results
    from verification.report.render import render_html, report_context

    html = render_html(report_context(load_results(results_dir)), pdf=True)
    assert "<details>" not in html
    appendix = html.split('id="appendix"')[1]
    assert "regression: changed since a1e556f" in appendix and "<code>flow.speed</code>" in appendix
    assert 'href="#appendix"' in html.split('id="contents"')[1]


def test_page_counts_are_written(rendered):
    pages = json.loads((rendered[0].parent / "report_pages.json").read_text())
    assert pages["main"] + pages["appendix"] == pages["pages"] and 0 < pages["main"] < pages["pages"]


def test_parameter_rows_flatten_nested_sections():
    from verification.report.formatting import parameter_rows

    rows = parameter_rows({"seepage": {"porosity": 0.36, "boundaries": [{"face": "top", "head": 4.0}]},
                           "time": {"output_times": list(range(20))}, "name": "column"})
    assert ("seepage.porosity", "0.36") in rows
    assert ("seepage.boundaries[0].face", "top") in rows
    assert dict(rows)["time.output_times"].endswith("(20 values)")
    assert ("name", "column") in rows


def test_output_defaults_to_results_dir(tmp_path):
    write_json(tmp_path / "summary.json", {"level": "ci", "passed": True, "cases": []})
    html_path, pdf_path = render_report(tmp_path)
    assert html_path == tmp_path / "report.html"
    assert pdf_path.read_bytes().startswith(b"%PDF")


def test_missing_summary_raises(tmp_path):
    with pytest.raises(FileNotFoundError, match="summary.json"):
        render_report(tmp_path)


def test_command_line_prints_paths(results_dir, tmp_path, capsys):
    assert report_main([str(results_dir), "--out", str(tmp_path / "cli")]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / "cli" / "report.html"), str(tmp_path / "cli" / "report.pdf")]


def test_command_line_reports_missing_summary(tmp_path, capsys):
    assert report_main([str(tmp_path)]) == 1
    assert "summary.json" in capsys.readouterr().err

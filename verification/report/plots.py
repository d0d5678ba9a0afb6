"""Draw the figures a case describes and return them as embeddable PNG data URIs.

Figures are built on :class:`matplotlib.figure.Figure` directly, so no pyplot
state and no backend switch are involved; PNG output goes through Agg.
"""

import base64
import io

import numpy as np

from verification.report.formatting import format_number, is_missing
from verification.report.loading import MissingArrayError

#: Two figures side by side on an A4 page (each about 88 mm wide): drawn at 4.4 x 2.9 in, shown at 0.8 scale.
FIGURE_SIZE_INCHES = (4.4, 2.9)
MOST_MARKERS = 60
FIGURE_DPI = 150
FONT_SIZE = 9
#: Legend entries per column.
LEGEND_ROWS = 12


class FigureDataError(ValueError):
    """The stored data cannot produce the requested figure."""


def series_style(style):
    """Matplotlib line keywords for a series style name (sph, reference, marker, other)."""
    if style == "sph":
        return {"linestyle": "-", "linewidth": 1.2, "marker": "o", "markersize": 2.2}
    if style == "reference":
        return {"linestyle": "--", "linewidth": 1.2, "color": "black"}
    if style == "marker":
        return {"linestyle": "-", "linewidth": 0.6, "marker": "o", "markersize": 4.0}
    return {"linestyle": "-", "linewidth": 1.2}


def new_figure():
    """An empty figure with one axes, sized for an A4 text column."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=FIGURE_SIZE_INCHES, dpi=FIGURE_DPI, layout="constrained")
    axes = figure.add_subplot()
    axes.tick_params(which="both", labelsize=FONT_SIZE)
    axes.grid(True, which="major", linewidth=0.4, alpha=0.5)
    return figure, axes


def label_axes(axes, spec, default_xlabel="", default_ylabel=""):
    """Apply the axis labels of a figure spec."""
    axes.set_xlabel(spec.get("xlabel") or default_xlabel, fontsize=FONT_SIZE)
    axes.set_ylabel(spec.get("ylabel") or default_ylabel, fontsize=FONT_SIZE)


def add_legend(axes):
    """Draw a legend if any artist carries a label."""
    handles, labels = axes.get_legend_handles_labels()
    if labels:
        # a column holds about LEGEND_ROWS entries in the figure's height; more go into further columns
        columns = -(-len(labels) // LEGEND_ROWS)
        axes.legend(handles, labels, fontsize=FONT_SIZE, frameon=False, ncols=columns)


def series_data(series, arrays):
    """The x and y arrays of one series, flattened and checked for matching length."""
    try:
        y_values = arrays.get(series["y"]).ravel()
        if series.get("x"):
            x_values = arrays.get(series["x"]).ravel()
        else:
            x_values = np.arange(y_values.size, dtype=float)
    except KeyError as error:
        raise FigureDataError(f"series without key {error}") from error
    except MissingArrayError as error:
        raise FigureDataError(str(error)) from error
    if x_values.size != y_values.size:
        raise FigureDataError(
            f"series {series.get('label')!r}: x has {x_values.size} values, y has {y_values.size}"
        )
    return x_values, y_values


def marker_stride(point_count):
    """Draw every n-th marker so that a dense series shows at most MOST_MARKERS of them."""
    return max(1, -(-point_count // MOST_MARKERS))


def draw_series_figure(spec, arrays):
    """An overlay or line figure: each series from the case arrays, in its style."""
    all_series = spec.get("series") or []
    if not all_series:
        raise FigureDataError("figure has no series")
    figure, axes = new_figure()
    for series in all_series:
        x_values, y_values = series_data(series, arrays)
        style = series_style(series.get("style"))
        if "marker" in style:
            style["markevery"] = marker_stride(x_values.size)
        axes.plot(x_values, y_values, label=series.get("label"), **style)
    if spec.get("logx"):
        axes.set_xscale("log")
    if spec.get("logy"):
        axes.set_yscale("log")
    label_axes(axes, spec)
    add_legend(axes)
    return figure


def find_order(orders, quantity, norm):
    """The entry of ``orders`` for this quantity and norm, or None."""
    for order in orders or []:
        if order.get("quantity") == quantity and order.get("norm") == norm:
            return order
    return None


def usable_points(spacings, errors):
    """Pairs (spacing, error) with both values present and positive, sorted by spacing."""
    pairs = [
        (float(spacing), float(error))
        for spacing, error in zip(spacings or [], errors or [])
        if not is_missing(spacing) and not is_missing(error) and spacing > 0 and error > 0
    ]
    return sorted(pairs)


def expected_slope_line(points, expected_order):
    """Spacings and errors of a line with the expected slope through the finest point."""
    finest_spacing, finest_error = points[0]
    spacings = np.array([points[0][0], points[-1][0]])
    return spacings, finest_error * (spacings / finest_spacing) ** expected_order


def order_label(prefix, value):
    """Legend text such as ``observed order 1.93``; a dash for a missing value."""
    return f"{prefix} {format_number(value)}"


def draw_convergence_figure(spec, orders):
    """Errors against spacing on log-log axes, with the expected slope for comparison."""
    quantity, norm = spec.get("quantity"), spec.get("norm")
    order = find_order(orders, quantity, norm)
    if order is None:
        raise FigureDataError(f"no order entry for quantity {quantity!r}, norm {norm!r}")
    points = usable_points(order.get("spacings"), order.get("errors"))
    if not points:
        raise FigureDataError(f"no positive errors stored for {quantity!r} ({norm})")
    figure, axes = new_figure()
    spacings, errors = zip(*points)
    axes.loglog(
        spacings, errors, **series_style("marker"),
        label=order_label("measured, observed order", order.get("observed")),
    )
    expected = order.get("expected")
    if not is_missing(expected) and len(points) > 1:
        line_spacings, line_errors = expected_slope_line(points, expected)
        axes.loglog(
            line_spacings, line_errors, **series_style("reference"),
            label=order_label("expected order", expected),
        )
    label_axes(axes, spec, "particle spacing", f"{norm} error of {quantity}")
    add_legend(axes)
    return figure


def figure_to_data_uri(figure):
    """Encode a figure as a ``data:image/png;base64,...`` URI."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=FIGURE_DPI)
    encoded = base64.b64encode(buffer.getvalue()).decode("ascii")
    return f"data:image/png;base64,{encoded}"


def draw_figure(spec, arrays, orders):
    """Draw one figure spec of a case; raise FigureDataError when the data do not allow it."""
    kind = spec.get("kind")
    if kind in ("overlay", "line"):
        figure = draw_series_figure(spec, arrays)
    elif kind == "convergence":
        figure = draw_convergence_figure(spec, orders)
    else:
        raise FigureDataError(f"unknown figure kind {kind!r}")
    return figure_to_data_uri(figure)

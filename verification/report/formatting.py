"""Turn stored metric values into short display strings.

Every stored value may be null (the harness writes NaN as null); all helpers
here render such values as an em dash.
"""

import math
import re
from datetime import datetime

MISSING = "\u2014"
SIGNIFICANT_DIGITS = 3


def is_missing(value):
    """True for None and for non-finite floats that carry no number."""
    if value is None:
        return True
    return isinstance(value, float) and math.isnan(value)


def format_number(value, digits=SIGNIFICANT_DIGITS):
    """Format a number with ``digits`` significant digits; other values as text; null as a dash."""
    if is_missing(value):
        return MISSING
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "\u221e" if value > 0 else "\u2212\u221e"
        return f"{value:.{digits}g}"
    return str(value)


def format_spacing_list(values):
    """Comma-separated numbers, e.g. a refinement ladder."""
    if not values:
        return MISSING
    return ", ".join(format_number(value) for value in values)


def format_duration(seconds):
    """Wall time as ``12.3 s`` or ``4 min 05 s`` or ``1 h 02 min``."""
    if is_missing(seconds):
        return MISSING
    seconds = float(seconds)
    if seconds < 60.0:
        return f"{seconds:.3g} s"
    minutes, remainder = divmod(round(seconds), 60)
    if minutes < 60:
        return f"{minutes} min {remainder:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def format_timestamp(text):
    """An ISO 8601 timestamp as ``2026-12-13 09:00 UTC``; unparsable text unchanged."""
    if is_missing(text):
        return MISSING
    try:
        moment = datetime.fromisoformat(str(text).replace("Z", "+00:00"))
    except ValueError:
        return str(text)
    zone = moment.tzname()
    shown = moment.strftime("%Y-%m-%d %H:%M")
    if zone in ("UTC", "UTC+00:00"):
        return f"{shown} UTC"
    return f"{shown} {zone}" if zone else shown


def format_order(order):
    """Observed order with its threshold and theory, e.g. ``1.93 (≥ 1.5, theory 2)``."""
    if not order:
        return MISSING
    observed = format_number(order.get("observed"))
    qualifiers = []
    if not is_missing(order.get("minimum")):
        qualifiers.append(f"\u2265 {format_number(order['minimum'])}")
    if not is_missing(order.get("expected")):
        qualifiers.append(f"theory {format_number(order['expected'])}")
    if not qualifiers:
        return observed
    return f"{observed} ({', '.join(qualifiers)})"


def status_word(passed):
    """PASS, FAIL or a dash when the outcome is unknown."""
    if passed is True:
        return "PASS"
    if passed is False:
        return "FAIL"
    return MISSING


def status_class(passed):
    """CSS class matching :func:`status_word`."""
    if passed is True:
        return "pass"
    if passed is False:
        return "fail"
    return "unknown"


def combine_status(outcomes):
    """False if any outcome failed, None if any is unknown (or none given), else True."""
    outcomes = list(outcomes)
    if any(outcome is False for outcome in outcomes):
        return False
    if not outcomes or any(outcome is not True for outcome in outcomes):
        return None
    return True


def paragraphs(text):
    """Split text at blank lines into paragraphs, each a list of its lines."""
    if is_missing(text) or not str(text).strip():
        return []
    blocks = re.split(r"\n\s*\n", str(text).strip())
    return [[line.strip() for line in block.splitlines() if line.strip()] for block in blocks]


def count_passed(checks):
    """``"3/4"``: how many of ``checks`` (dicts with "passed") passed, of how many; "none" when there are none."""
    if not checks:
        return "none"
    return f"{sum(1 for check in checks if check.get('passed') is True)}/{len(checks)}"


#: Longest list shown in full in a parameter table; longer ones show their first entries and their length.
LIST_SHOWN = 8


def format_parameter(value):
    """A parameter value for a table cell: numbers to 6 digits, lists compact, nested lists flattened."""
    if isinstance(value, (list, tuple)):
        flat = [format_parameter(item) for item in value]
        if len(flat) > LIST_SHOWN:
            return "[" + ", ".join(flat[:LIST_SHOWN]) + f", \u2026] ({len(flat)} values)"
        return "[" + ", ".join(flat) + "]"
    if isinstance(value, float):
        return format_number(value, 6)
    if value is None:
        return "null"
    return format_number(value)


def parameter_rows(parameters, prefix=""):
    """A nested parameter dict as (dotted key, value) rows, e.g. ``("seepage.porosity", "0.36")``."""
    rows = []
    for key, value in parameters.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and value:
            rows.extend(parameter_rows(value, name))
        elif isinstance(value, (list, tuple)) and value and all(isinstance(item, dict) for item in value):
            for index, item in enumerate(value):
                rows.extend(parameter_rows(item, f"{name}[{index}]"))
        else:
            rows.append((name, format_parameter(value)))
    return rows

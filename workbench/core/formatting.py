"""Numbers as the reports print them: one formatter per kind of number, shared by the text reports and the UI.

The text reports (`workbench evaluate`, `analyze`, `ablate`) are plain ASCII in fixed-width columns and print a
missing value as "-"; the UI's Markdown tables print it as an en dash, "–". A value is missing when it is None
(JSON's stand-in for NaN, `workbench.core.atomic.jsonable`) or a non-finite float.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any, Literal

__all__ = ["MISSING", "MISSING_MARKDOWN", "PercentStyle", "is_missing", "number", "p_value", "percent",
           "percent_of"]

#: A missing value in the text reports.
MISSING = "-"
#: A missing value in the UI's Markdown tables (an en dash).
MISSING_MARKDOWN = "–"

#: How `percent` lays out a mean and its spread: "text" (fixed width, ASCII "+-", for aligned plain-text
#: columns), "markdown" ("±" between spaces) or "compact" ("±" without spaces, for narrow table cells).
PercentStyle = Literal["text", "markdown", "compact"]

_PERCENT_LAYOUT: dict[str, tuple[str, str, str]] = {
    # style -> (mean's format, what joins the spread, spread's format)
    "text": ("5.1f", " +- ", "4.1f"),
    "markdown": (".1f", " ± ", ".1f"),
    "compact": (".1f", "±", ".1f"),
}


def is_missing(value: Any) -> bool:
    """Whether a report value is missing: None or a non-finite number (numpy's scalars included).

    >>> is_missing(None), is_missing(float("nan")), is_missing(0.0), is_missing(3)
    (True, True, False, False)
    """
    return value is None or (isinstance(value, numbers.Real) and not math.isfinite(value))


def number(value: Any, fmt: str, *, scale: float = 1.0, missing: str = MISSING) -> str:
    """A number with a format spec, or `missing`.

    Args:
        value: the number (None or a non-finite float: missing).
        fmt: a format spec, as `format(value, fmt)` takes it, e.g. ".2f".
        scale: multiplies the value first (1000: metres to millimetres).
        missing: the text of a missing value.

    >>> number(0.123456, ".4f")
    '0.1235'
    >>> number(float("nan"), ".2f")
    '-'
    >>> number(None, ".1f", missing="–")
    '–'
    >>> number(0.0123, ".1f", scale=1000)
    '12.3'
    """
    if is_missing(value):
        return missing
    return format(value if scale == 1.0 else scale * value, fmt)


def percent(mean: float | None, std: float | None = None, *, style: PercentStyle = "text") -> str:
    """A fraction as a percentage with one decimal, and its spread when there is one.

    Args:
        mean: the fraction, e.g. an accuracy (missing: the style's missing text).
        std: its spread, e.g. the std over the folds, as a fraction (missing: left out).
        style: "text" (fixed width, "-" when missing), "markdown" or "compact" ("–" when missing).

    >>> percent(0.825, 0.013)
    ' 82.5 +-  1.3'
    >>> percent(0.825)
    ' 82.5'
    >>> percent(0.825, 0.013, style="markdown")
    '82.5 ± 1.3'
    >>> percent(0.825, 0.013, style="compact")
    '82.5±1.3'
    >>> percent(None), percent(float("nan"), style="markdown")
    ('-', '–')
    """
    mean_fmt, join, std_fmt = _PERCENT_LAYOUT[style]
    if is_missing(mean):
        return MISSING if style == "text" else MISSING_MARKDOWN
    text = format(100 * mean, mean_fmt)
    return text if is_missing(std) else text + join + format(100 * std, std_fmt)


def percent_of(entry: Mapping[str, Any] | Sequence[float] | None, *, style: PercentStyle = "text") -> str:
    """`percent` of a result's accuracy: a `{"mean", "std"}` mapping (the reports' JSON) or a `(mean, std)` pair.

    >>> percent_of({"mean": 0.9, "std": 0.05})
    ' 90.0 +-  5.0'
    >>> percent_of((0.699, 0.014), style="markdown")
    '69.9 ± 1.4'
    >>> percent_of(None), percent_of({}, style="compact")
    ('-', '–')
    """
    if not entry:
        return percent(None, style=style)
    if isinstance(entry, Mapping):
        return percent(entry.get("mean"), entry.get("std"), style=style)
    return percent(entry[0], entry[1] if len(entry) > 1 else None, style=style)


def p_value(p: float | None) -> str:
    """A p-value in scientific notation with three significant digits; "n/a" when missing.

    >>> p_value(0.000123), p_value(0.0), p_value(None)
    ('1.23e-04', '< 1e-300', 'n/a')
    """
    if is_missing(p):
        return "n/a"
    return "< 1e-300" if p == 0 else f"{p:.2e}"

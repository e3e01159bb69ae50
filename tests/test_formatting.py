"""The report number formatters (`workbench.core.formatting`): their docstring examples, and the layouts the
committed reports and the UI's tables print."""

from __future__ import annotations

import doctest

import numpy as np
import pytest

from workbench.core import formatting
from workbench.core.formatting import number, p_value, percent, percent_of


def test_docstring_examples():
    failures, tried = doctest.testmod(formatting)
    assert tried >= 10 and failures == 0


@pytest.mark.parametrize("missing", [None, float("nan"), float("inf"), np.float32("nan"), np.float64("-inf")])
def test_missing_values_print_as_the_missing_text(missing):
    assert number(missing, ".2f") == "-" and number(missing, ".2f", missing="–") == "–"
    assert percent(missing) == "-" and percent(missing, style="markdown") == percent(missing, style="compact") == "–"
    assert percent(0.5, missing) == " 50.0" and p_value(missing) == "n/a"


def test_the_text_layout_keeps_its_columns():
    """The text reports align their tables on the fixed widths: mean 5 characters, std 4."""
    assert percent(1.0, 0.123) == "100.0 +- 12.3"
    assert len(percent(0.05, 0.01)) == len(percent(0.95, 0.10)) == len(" 95.0 +- 10.0")
    assert percent_of({"mean": np.float64(0.5), "std": None}) == " 50.0"
    assert percent_of([0.25]) == percent_of((0.25,)) == " 25.0"


def test_numpy_scalars_format_as_floats():
    assert number(np.float64(0.12345), ".3f") == "0.123" and number(np.int64(7), "d") == "7"
    assert number(np.float32(2.5), ".1f", scale=1000) == "2500.0"

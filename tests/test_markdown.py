"""The package's one Markdown number formatter and table writer (critic_landscape.files.markdown)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from critic_landscape import CriticLandscapeError
from critic_landscape.files.markdown import escape, format_number, interval, markdown_table


@pytest.mark.parametrize("missing", [None, math.nan, np.nan, math.inf, -np.inf, pd.NA])
def test_a_missing_number_is_the_tables_missing_text(missing):
    assert format_number(missing) == "n/a"
    # the TD warning's tables leave it empty, the settings reference says null
    assert format_number(missing, ".3g", missing="") == ""
    assert format_number(missing, ".6g", missing="null") == "null"


@pytest.mark.parametrize(
    ("value", "digits", "text"),
    [
        (0.12345, ".3f", "0.123"),
        (np.float64(0.000123456), ".3g", "0.000123"),
        (np.float32(0.5), ".3f", "0.500"),
        (7, ".3f", "7"),  # a count stays a count
        (np.int64(12), ".3f", "12"),
        (True, ".3f", "True"),
        ("own", ".3f", "own"),
    ],
)
def test_numbers_take_the_spec_and_other_values_their_text(value, digits, text):
    assert format_number(value, digits) == text


def test_the_scientific_spec_applies_outside_the_range_only():
    table = {"digits": ".4g", "scientific": ".3e"}
    assert format_number(20596.6, **table) == "2.060e+04"
    assert format_number(0.0001, **table) == "1.000e-04"
    assert format_number(0.001029, **table) == "0.001029"
    assert format_number(0.0, **table) == "0"


def test_interval_is_missing_when_its_low_end_is():
    assert interval(0.25, 0.75) == "[0.250, 0.750]"
    assert interval(math.nan, math.nan) == "n/a"
    assert interval(math.nan, 1.0, missing="") == ""


def test_markdown_table_lines_alignment_and_empty_line():
    lines = markdown_table(["a", "b"], [["x", "1"], ["y", ""]], ["---", "---:"])
    assert lines == ["| a | b |", "| --- | ---: |", "| x | 1 |", "| y |  |"]
    assert markdown_table(["a", "b", "c"], [], empty="(none)") == [
        "| a | b | c |",
        "| --- | --- | --- |",
        "| (none) | | |",
    ]
    assert escape("a|b") == "a\\|b"
    with pytest.raises(CriticLandscapeError, match="2 columns but 1 alignments"):
        markdown_table(["a", "b"], [], ["---"])

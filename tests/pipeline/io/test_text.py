"""The text-table parser behind UI-PRMD and the SDK export: what it accepts as a number."""

from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import SequenceFormatError
from pipeline.io.text import parse_numeric_rows

SOURCE = Path("table.txt")


def test_spaces_nan_in_any_case_empty_fields_and_a_trailing_comma():
    text = "\n 1.5 , -2e-3,3,\nNaN,,  nan \n\n4,5,6"
    values, lines = parse_numeric_rows(text, source=SOURCE, n_columns=3)
    expected = [[1.5, -0.002, 3.0], [np.nan, np.nan, np.nan], [4.0, 5.0, 6.0]]
    np.testing.assert_array_equal(values, expected)
    assert lines.tolist() == [2, 3, 5]


def test_a_bad_field_is_named_by_its_line_and_column():
    with pytest.raises(SequenceFormatError, match=r"table\.txt:2: column 2: '2 x' is not"):
        parse_numeric_rows("1,2,3\n1, 2 x ,3", source=SOURCE, n_columns=3)
    with pytest.raises(SequenceFormatError, match=r"table\.txt:1: column 3: 'x' is not"):
        parse_numeric_rows("1,2,x", source=SOURCE, n_columns=3)


@pytest.mark.parametrize(
    "text",
    [
        "1.5\t-2e-3\t3\nnan\t\t4",  # tabs
        "1,5;-2e-3;3\nnan;;4",  # a European spreadsheet: semicolons and decimal commas
        "1,5\t-0,002\t3\nnan\t\t4",  # tabs and decimal commas
    ],
)
def test_tabs_and_semicolons_separate_fields_as_the_first_row_does(text):
    values, lines = parse_numeric_rows(text, source=SOURCE, n_columns=3)
    np.testing.assert_array_equal(values, [[1.5, -0.002, 3.0], [np.nan, np.nan, 4.0]])
    assert lines.tolist() == [1, 2]


def test_runs_of_spaces_separate_fields():
    values, _ = parse_numeric_rows("  1.5   -2e-3 3  \n\nnan 5\t6", source=SOURCE, n_columns=3)
    np.testing.assert_array_equal(values, [[1.5, -0.002, 3.0], [np.nan, 5.0, 6.0]])


def test_a_row_split_otherwise_than_the_first_is_named_by_its_line():
    with pytest.raises(SequenceFormatError, match=r"table\.txt:3: expected 3 columns, found 1"):
        parse_numeric_rows("1\t2\t3\n4\t5\t6\n7,8,9", source=SOURCE, n_columns=3)

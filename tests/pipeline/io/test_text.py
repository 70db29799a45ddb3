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

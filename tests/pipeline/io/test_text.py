"""The text-table parser behind UI-PRMD and the SDK export: what it accepts as a number."""

from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.errors import SequenceFormatError
from pipeline.io import text as text_module
from pipeline.io.text import parse_numeric_rows, read_text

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


def test_a_well_formed_comma_table_reads_as_row_by_row_to_the_bit(uiprmd_dir):
    """Such tables are read by NumPy's C parser in one call; anything it would read
    otherwise than ``float`` does (or refuse) goes row by row. A real UI-PRMD file and the
    quirks of each kind: blank lines, trailing commas, spaces, any-case NaN and infinity,
    Python's digit underscores, a row of another width, a comment line."""
    real = read_text(uiprmd_dir / "correct" / "Positions" / "m01_s01_e01_positions.txt.gz")
    cases = [
        real,
        "\n\n1,2,\n\n3,4,\n",
        " 1.5 , -2e-3\nnan,NaN\nINF,-inf\n",
        "1_0,2\n3,4\n",
        "5,\n6,\n",
        ",\n",  # one missing field: a row of NaN (loadtxt gave no row; the property test)
    ]
    for text in cases:
        fast = parse_numeric_rows(text, source=SOURCE, n_columns=(1, 2, 66))
        slow = row_by_row(text)
        assert fast[0].tobytes() == slow[0].tobytes() and fast[0].shape == slow[0].shape
        assert fast[1].tolist() == slow[1].tolist()
    with pytest.raises(SequenceFormatError, match=r"table\.txt:3: expected 2 columns, found 1"):
        parse_numeric_rows("1,2\n3,4\n5\n", source=SOURCE, n_columns=(1, 2))
    with pytest.raises(SequenceFormatError, match=r"table\.txt:1: column 1: '# x' is not"):
        parse_numeric_rows("# x,y\n1,2\n", source=SOURCE, n_columns=2)  # no comments


def row_by_row(text: str) -> tuple[np.ndarray, np.ndarray]:
    """The reader without its one-call path: one ``float`` per field."""
    rows, numbers = [], []
    for number, line in enumerate(text.splitlines(), start=1):
        if line.strip():
            fields = line.split(",")
            if len(fields) > 1 and not fields[-1].strip():
                fields.pop()
            rows.append([float(f) if f.strip() else np.nan for f in fields])
            numbers.append(number)
    return np.array(rows, dtype=np.float64), np.array(numbers)


fields = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**6), 10**6).map(str),
    st.sampled_from(["", " ", "nan", "NaN", "-inf", "1e400", "1_0", "x", "#", "1,5", " 2 "]),
)
tables = st.lists(
    st.tuples(
        st.lists(fields, min_size=1, max_size=4),
        st.booleans(),  # a trailing comma
        st.sampled_from(["", " ", "\t"]),  # trailing blanks
    ),
    max_size=6,
).map(
    lambda rows: "\n".join(
        ",".join(cells) + ("," if comma else "") + blank for cells, comma, blank in rows
    )
)


@settings(max_examples=300, deadline=None)
@given(text=st.one_of(tables, st.text(alphabet="0123456789.,;\t -+e\nnaNx#_", max_size=60)))
def test_the_one_call_path_reads_every_table_as_the_row_by_row_reader_does(text):
    """Whatever the table, the one-call path gives the row-by-row reader's values to the
    bit, its line numbers and its error, or leaves the table to it."""
    results = []
    for fast in (True, False):
        try:
            with mock.patch.object(text_module, "_comma_table", text_module._comma_table
                                   if fast else lambda *_: None):  # fmt: skip
                values, lines = parse_numeric_rows(text, source=SOURCE, n_columns=(1, 2, 3))
            results.append((values.tobytes(), values.shape, lines.tolist()))
        except SequenceFormatError as exc:
            results.append(str(exc))
    assert results[0] == results[1], text

"""Reading text tables of numbers (UI-PRMD, the Kinect SDK export) with errors that name
the line, and transparent gzip.

The datasets ship as plain or gzip'd CSV with quirks (blank leading lines, a trailing comma
on every row); ``numpy.loadtxt`` would either reject them or report a bad row without its
line number. So a comma table is read by ``loadtxt`` once the quirks are cut off, and any
table it refuses is read again row by row here, one error message per problem. A table
saved by another tool may be separated by tabs, semicolons or runs of spaces instead of
commas (a spreadsheet set to a European locale writes semicolons and decimal commas): the
first row decides, and every row after it is split the same way.
"""

from __future__ import annotations

import gzip
import zlib
from pathlib import Path

import numpy as np

from pipeline.errors import SequenceFormatError

GZIP_MAGIC = b"\x1f\x8b"
ENCODING = "utf-8-sig"
"""UTF-8, less a leading byte-order mark: Excel's "CSV UTF-8" and Notepad write one, and
read as text it would be part of the first number or column name."""


def read_bytes(path: Path) -> bytes:
    """The file's content, un-gzipped when it starts with the gzip magic."""
    raw = Path(path).read_bytes()
    if raw[:2] != GZIP_MAGIC:
        return raw
    try:
        return gzip.decompress(raw)
    except (EOFError, OSError, zlib.error) as exc:
        raise SequenceFormatError(f"corrupt or truncated gzip data ({exc})", source=path) from None


def read_text(path: Path) -> str:
    """The file as text (UTF-8, gzip allowed); a binary file is a clear error."""
    try:
        return read_bytes(path).decode(ENCODING)
    except UnicodeDecodeError as exc:
        raise SequenceFormatError(f"not a text file ({exc.reason})", source=path) from None


SPACES = " "
"""The separator :func:`separator_of` names for fields between runs of spaces."""


def separator_of(row: str) -> str:
    """The field separator of the table whose first row this is: a tab or a semicolon
    wherever the row holds one (such tables may write decimal commas), else a comma, else
    runs of spaces (:data:`SPACES`)."""
    for separator in ("\t", ";", ","):
        if separator in row:
            return separator
    return SPACES


def _cut(line: str, separator: str) -> list[str]:
    """The unstripped fields of one row, without the trailing empty field of 'a,b,'; a
    decimal comma is a point where the separator is not the comma."""
    if separator == SPACES:
        return line.split()
    if separator != "," and "," in line:
        line = line.replace(",", ".")
    fields = line.split(separator)
    if len(fields) > 1 and not fields[-1].strip():
        fields.pop()
    return fields


def split_fields(line: str, separator: str) -> list[str]:
    """The fields of one row split at ``separator`` (:func:`separator_of`), stripped."""
    return [f.strip() for f in _cut(line, separator)]


def parse_number(field: str, *, source: Path, line: int, column: int) -> float:
    """One number; an empty field or 'nan' is NaN (missing), anything else non-numeric fails."""
    if field == "" or field.lower() == "nan":
        return float("nan")
    try:
        return float(field)
    except ValueError:
        raise SequenceFormatError(
            f"column {column}: {field[:40]!r} is not a number", source=source, line=line
        ) from None


def parse_numeric_rows(
    text: str, *, source: Path, n_columns: int | tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """Rows of exactly ``n_columns`` numbers (or of any one of several widths, the first
    row's), split as the first row is (:func:`separator_of`); blank lines are skipped.

    Returns the (N, width) float table and the 1-based line number of each row, so a
    later check of the values can still name the line. Raises on an empty table, a row of
    the wrong width or a non-numeric field.
    """
    widths = (n_columns,) if isinstance(n_columns, int) else n_columns
    fast = _comma_table(text, widths)
    if fast is not None:
        return fast
    rows: list[list[float]] = []
    line_numbers: list[int] = []
    separator = ""
    for line_no, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        separator = separator or separator_of(line)
        fields = _cut(line, separator)  # as split_fields, but unstripped: float() strips itself
        if not rows and len(fields) in widths:
            widths = (len(fields),)  # the first row's width is the table's
        if len(fields) not in widths:
            expected = " or ".join(map(str, widths))
            raise SequenceFormatError(
                f"expected {expected} columns, found {len(fields)}", source=source, line=line_no
            )
        rows.append(_parse_row(fields, source=source, line=line_no))
        line_numbers.append(line_no)
    if not rows:
        raise SequenceFormatError("no data rows (empty file)", source=source)
    return np.array(rows, dtype=np.float64), np.array(line_numbers)


def _comma_table(text: str, widths: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray] | None:
    """A well-formed comma table read in one call of NumPy's C parser, or None for the
    row-by-row reader (which names the line of any problem) to read it: a table that is
    not comma-separated, or whose rows are of different or unexpected widths, or hold a
    field that is empty or no number. UI-PRMD's 2000 tables (positions and angles of 1000
    recordings): parsed in 8.5 → 3.5 s here, and ``load_uiprmd`` 12.6 → 7.6-8.1 s; every
    value to the bit as ``float`` reads it (all 2005 tables of the shared data)."""
    lines = text.splitlines()
    numbers = [i for i, line in enumerate(lines, start=1) if line and not line.isspace()]
    if not numbers or "," not in (first := lines[numbers[0] - 1]) or "\t" in first or ";" in first:
        return None
    rows = [lines[i - 1].rstrip().removesuffix(",") for i in numbers]  # 'a,b,' is two fields
    if not all(rows):  # ',' alone is one missing field, which loadtxt reads as no row
        return None
    try:
        table = np.loadtxt(rows, delimiter=",", dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return None
    if len(table) != len(rows) or table.shape[1] not in widths:
        return None
    return table, np.array(numbers)


def _parse_row(fields: list[str], *, source: Path, line: int) -> list[float]:
    """One row's numbers. ``float`` itself takes surrounding spaces and 'nan' in any case,
    so a row of plain numbers needs one call per field (UI-PRMD's 1000 files, 10.6 million
    numbers: parsing 25 → 7 s under the profiler, loading 16.5 → 12.5 s); only a row it
    refuses (an empty field, or a real error) goes through :func:`parse_number`, which
    says which field is wrong."""
    try:
        return [float(f) for f in fields]
    except ValueError:
        return [
            parse_number(f.strip(), source=source, line=line, column=c)
            for c, f in enumerate(fields, start=1)
        ]

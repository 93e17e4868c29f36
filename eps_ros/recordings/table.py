"""Rows of numbers from a CSV file, checked as they stream past (shared by CSV and phyphox)."""

from __future__ import annotations

import csv
import math

from . import RecordingError

#: The longest cell a recording may have [characters]: a number is a few dozen; a longer
#: cell is a corrupt or foreign file, refused before it fills memory.
MAX_CELL = 1000


def _reader(handle):
    csv.field_size_limit(MAX_CELL)
    return csv.reader(handle)


def numbers(path, handle, columns, first_line):
    """Yield (line number, [floats]) of ``columns`` (indices) from the rows of ``handle``.

    Each row must have a number in each of those columns, finite, and time (the first
    of them) must not go back.  Raise RecordingError naming the line otherwise.
    """
    last_t = -math.inf
    width = max(columns) + 1
    for number, row in rows(path, handle, first_line):
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) < width:
            raise RecordingError(f"{path}, line {number}: {len(row)} columns; "
                                 f"{width} expected")
        try:
            values = [float(row[k]) for k in columns]
        except ValueError:
            bad = next(row[k] for k in columns if not _is_number(row[k]))
            raise RecordingError(f"{path}, line {number}: {bad[:40]!r} is not a "
                                 "number") from None
        if not all(map(math.isfinite, values)):
            raise RecordingError(f"{path}, line {number}: NaN or inf")
        if values[0] < last_t:
            raise RecordingError(f"{path}, line {number}: time goes back from "
                                 f"{last_t!r} to {values[0]!r} s; rows must be in time order")
        last_t = values[0]
        yield number, values
    if last_t == -math.inf:
        raise RecordingError(f"{path}: no rows of numbers")


def rows(path, handle, first_line):
    """Yield (line number, row) of ``handle``'s rows, a bad cell or byte as RecordingError."""
    try:
        yield from enumerate(_reader(handle), first_line)
    except csv.Error as exc:
        raise RecordingError(f"{path}: not a CSV table ({exc}; a cell holds at most "
                             f"{MAX_CELL} characters)") from None
    except UnicodeDecodeError:
        raise RecordingError(f"{path}: not a text file (UTF-8)") from None


def header(path, handle):
    """Return the first row of ``handle`` (the header), or raise RecordingError if empty."""
    try:
        row = next(_reader(handle), None)
    except csv.Error as exc:
        raise RecordingError(f"{path}: not a CSV table ({exc})") from None
    except UnicodeDecodeError:
        raise RecordingError(f"{path}: not a text file (UTF-8)") from None
    if row is None:
        raise RecordingError(f"{path}: the file is empty")
    return [cell.strip() for cell in row]


def _is_number(text):
    try:
        float(text)
    except ValueError:
        return False
    return True

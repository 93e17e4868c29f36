"""A plain CSV log: a time column [s], then the n components of omega in label order.

A header row is optional; when it names the system's labels (``t, wx, wy, wz``)
the columns are taken by name, in any order.
"""

from __future__ import annotations

from . import RecordingError
from .table import _is_number, header, numbers


class CsvRecording:
    """The states of a CSV file, streamed (memory does not grow with its length)."""

    description = None

    def __init__(self, path, labels=None):
        self.path = path
        self.labels = None if labels is None else tuple(labels)
        with open(path, encoding="utf-8", newline="") as handle:
            first = header(path, handle)
        self._has_header = not all(_is_number(cell) for cell in first)
        n = len(first) - 1
        if n < 1:
            raise RecordingError(f"{path}: one column; a time column and the components "
                                 "of omega are expected")
        if self.labels is not None:
            names = first[1:]
            if self._has_header and set(self.labels) <= set(names):
                # by name: eps-ros simulate's CSV also has energy and pose columns
                self._columns = [0] + [1 + names.index(x) for x in self.labels]
                return
            if n != len(self.labels):
                raise RecordingError(
                    f"{path}: {n} columns after the time; the system has n = "
                    f"{len(self.labels)} ({', '.join(self.labels)})")
        self._columns = list(range(n + 1))

    def items(self):
        """Yield ("state", t, omega) for each row."""
        with open(self.path, encoding="utf-8", newline="") as handle:
            if self._has_header:
                next(handle)
            for _, values in numbers(self.path, handle, self._columns,
                                     2 if self._has_header else 1):
                yield "state", values[0], values[1:]

"""A phyphox export of a phone's gyroscope: ``Raw Data.csv`` and ``meta/time.csv``.

``Raw Data.csv`` has the columns ``Time (s)``, ``Gyroscope x (rad/s)``, ``y``, ``z``
(and ``Absolute (rad/s)``), x to the right of the screen, y up it, z out of it.
``meta/time.csv`` lists the START and PAUSE events of the experiment.  Its
experiment time runs on across a pause (a PAUSE and the next START carry the same
time), so rows on the two sides of a pause are seconds apart in the world but not
in the time column: each START begins a new segment.
"""

from __future__ import annotations

import os

from . import RecordingError
from .table import header, numbers, rows

RAW = "Raw Data.csv"
TIME = "Time (s)"
GYRO = tuple(f"Gyroscope {axis} (rad/s)" for axis in "xyz")


def is_phyphox(path):
    """Return True for a phyphox export folder or its Raw Data.csv."""
    return os.path.isfile(os.path.join(path, RAW)) or os.path.basename(path) == RAW


class PhyphoxRecording:
    """The gyroscope of a phyphox export, one segment per START..PAUSE run."""

    description = None

    def __init__(self, path, labels=None):
        folder = path if os.path.isdir(path) else os.path.dirname(path)
        self.path, self._raw = path, os.path.join(folder, RAW)
        if labels is not None and len(labels) != 3:
            raise RecordingError(f"{path}: a phone's gyroscope gives 3 components; the "
                                 f"system has n = {len(labels)}")
        with open(self._raw, encoding="utf-8", newline="") as handle:
            names = header(self._raw, handle)
        missing = [name for name in (TIME, *GYRO) if name not in names]
        if missing:
            raise RecordingError(f"{self._raw}: no column {missing[0]!r}; a phyphox gyroscope "
                                 f"export has {', '.join(map(repr, (TIME, *GYRO)))}")
        self._columns = [names.index(name) for name in (TIME, *GYRO)]
        self.starts = self._starts(os.path.join(folder, "meta", "time.csv"))

    @staticmethod
    def _starts(path):
        """Return the experiment times of the STARTs after the first (segment borders)."""
        if not os.path.isfile(path):
            return []
        starts = []
        with open(path, encoding="utf-8", newline="") as handle:
            names = header(path, handle)
            if "event" not in names or "experiment time" not in names:
                raise RecordingError(f"{path}: the columns 'event' and 'experiment time' "
                                     "are expected")
            event, at = names.index("event"), names.index("experiment time")
            for number, row in rows(path, handle, 2):
                if len(row) <= max(event, at):
                    raise RecordingError(f"{path}, line {number}: {len(row)} columns")
                if row[event].strip() == "START":
                    try:
                        starts.append(float(row[at]))
                    except ValueError:
                        raise RecordingError(f"{path}, line {number}: {row[at][:40]!r} is "
                                             "not a number") from None
        return sorted(starts)[1:]

    def items(self):
        """Yield ("segment", t, None) at each START after the first, ("state", t, omega) rows."""
        borders = list(self.starts)
        with open(self._raw, encoding="utf-8", newline="") as handle:
            next(handle)
            for _, values in numbers(self._raw, handle, self._columns, 2):
                t = values[0]
                while borders and t >= borders[0]:
                    yield "segment", borders.pop(0), None
                yield "state", t, values[1:]

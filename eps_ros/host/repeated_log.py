"""Log a cause that repeats once per interval, with a count, instead of once per occurrence.

2000 bad perturbations a second must not become 2000 ERROR lines a second: the
first of a kind is logged at once, the rest within ``period`` are counted and
summed up in one line (at the next occurrence after the interval, or by
:meth:`RepeatedLog.flush`, which a node calls from a slow timer).
"""

from __future__ import annotations

import time

#: Longest text of a log line that repeats what a user sent (names, values) [characters].
MAX_TEXT = 300


def clipped(text, limit=MAX_TEXT):
    """Return ``text`` cut to ``limit`` characters, saying how long it was when cut."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters in all)"


class RepeatedLog:
    """Rate-limit log lines per kind: ``log(kind, line)`` writes at most one line per period."""

    #: Distinct kinds kept apart; lines of further kinds share one.
    MAX_KINDS = 32

    def __init__(self, write, period=10.0, clock=time.monotonic):
        self.write, self.period, self.clock = write, float(period), clock
        self._kinds = {}     # kind -> [time of the last line written, suppressed, last line]
        self.total = 0

    def log(self, kind, line):
        """Write ``line``, or only count it if a ``kind`` line was written within the period."""
        self.total += 1
        if kind not in self._kinds and len(self._kinds) >= self.MAX_KINDS:
            kind = None
        now = self.clock()
        entry = self._kinds.get(kind)
        if entry is None or now - entry[0] >= self.period:
            self._write(line, entry[1] if entry else 0, now)
            self._kinds[kind] = [now, 0, line]
        else:
            entry[1] += 1
            entry[2] = line

    def flush(self):
        """Write the summary of every kind whose interval is over and that had repeats."""
        now = self.clock()
        for entry in self._kinds.values():
            if entry[1] and now - entry[0] >= self.period:
                self._write(entry[2], entry[1], now, latest=True)
                entry[0], entry[1] = now, 0

    def _write(self, line, suppressed, now, latest=False):
        if suppressed:
            line = (f"{line} ({'the latest of ' if latest else 'and '}{suppressed} more like it "
                    f"in the last {self.period:g} s)")
        self.write(line)

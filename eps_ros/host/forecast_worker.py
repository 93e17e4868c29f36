"""The monitor node's forecasts, off its state stream: one thread, a share of a core.

A forecast integrates the model for up to ``forecast.horizon`` sim seconds
(:mod:`eps_ros.dynamics.forecast`): tens of ms noise-free, up to a second for an
ensemble.  The node's state callbacks must not wait for that, nor must the
simulator beside it on a small machine.  :class:`ForecastWorker` runs forecasts one
at a time on one thread that

- uses at most ``share`` of a core: after a forecast that took c seconds of the
  thread's CPU it rests c (1 / share - 1) seconds before the next;
- lets the interpreter switch threads every millisecond (Python's default is 5 ms),
  so a state callback waits at most about that long for the GIL.  It runs at the
  node's priority: a nicer thread starved on a busy machine (every forecast late);
- keeps at most :data:`MAX_WAITING` forecasts waiting: a newer request then
  replaces the oldest, which resolves to ``forecast_superseded`` (its event still
  goes out), so a motion chattering at the tolerance never builds up a queue, while
  the few forecasts of an ordinary turn (first state, unstable_steady, departure)
  are all made;
- stops at once when the node shuts down: a forecast under way is abandoned (it
  checks :attr:`closed` between steps) and a rest is cut short.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor

#: The interpreter's switch interval in the node [s].
SWITCH_INTERVAL = 1e-3
#: The share of one core the forecasts may use.
SHARE = 0.5
#: What a forecast replaced before it started resolves to.
SUPERSEDED = {"forecast_superseded": True}
#: Forecasts waiting at most (beside the one running).
MAX_WAITING = 4


class ForecastWorker:
    """Run forecast jobs on one background thread (see the module docstring)."""

    def __init__(self, share=SHARE):
        self.share = float(share)
        sys.setswitchinterval(SWITCH_INTERVAL)
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="forecast")
        self._lock = threading.Lock()
        self._waiting = deque()     # (Future, its job's flags) of the jobs not started
        self._rest_until = 0.0      # monotonic time before which the next job waits
        self._closing = threading.Event()

    @property
    def closed(self):
        """Return True once :meth:`shutdown` was called (a job under way should stop)."""
        return self._closing.is_set()

    def submit(self, job):
        """Return a Future of ``job()``; beyond MAX_WAITING the oldest waiting is replaced."""
        with self._lock:
            if len(self._waiting) >= MAX_WAITING:
                future, flags = self._waiting.popleft()
                if not future.cancel():          # resting already: it will see the flag
                    flags["superseded"] = True
            flags = {"superseded": False}
            future = self._pool.submit(self._run, job, flags)
            self._waiting.append((future, flags))
        return future

    def _run(self, job, flags):
        rest = self._rest_until - time.monotonic()
        if rest > 0.0:
            self._closing.wait(rest)
        with self._lock:
            if flags["superseded"] or self.closed:
                return dict(SUPERSEDED)
            for entry in self._waiting:
                if entry[1] is flags:       # it runs now: newer jobs wait behind it
                    self._waiting.remove(entry)
                    break
        start = time.thread_time()
        try:
            return job()
        finally:
            cost = time.thread_time() - start
            self._rest_until = time.monotonic() + cost * (1.0 / self.share - 1.0)

    def shutdown(self):
        """Stop: the waiting jobs are cancelled, a rest is cut short, the job running stops."""
        self._closing.set()
        self._pool.shutdown(wait=False, cancel_futures=True)

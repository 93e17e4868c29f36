"""The monitor node's forecasts, off its state stream: one thread, a share of a core.

A forecast integrates the model for up to ``forecast.horizon`` sim seconds
(:mod:`eps_ros.dynamics.forecast`): tens of ms noise-free, up to a second for an
ensemble.  The node's state callbacks must not wait for that, nor must the
simulator beside it on a small machine.  :class:`ForecastWorker` runs forecasts one
at a time on one thread that

- uses at most ``share`` of a core: after a forecast that took c seconds of the
  thread's CPU it rests c (1 / share - 1) seconds before the next;
- runs at a lower priority (niceness +10 on Linux, where a thread is its own task)
  and lets the interpreter switch threads every millisecond (Python's default is
  5 ms), so a state callback waits at most about that long for the GIL;
- keeps at most one forecast waiting: a newer request replaces it, and the one
  replaced resolves at once to ``forecast_superseded`` (its event still goes out), so
  a motion chattering at the tolerance never builds up a queue.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

#: The worker's niceness above the node's.
NICENESS = 10
#: The interpreter's switch interval in the node [s].
SWITCH_INTERVAL = 1e-3
#: The share of one core the forecasts may use.
SHARE = 0.5
#: What a forecast replaced before it started resolves to.
SUPERSEDED = {"forecast_superseded": True}


def _lower_priority():
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), NICENESS)
    except (AttributeError, OSError):
        pass        # elsewhere the worker runs at the node's priority


class ForecastWorker:
    """Run forecast jobs on one background thread (see the module docstring)."""

    def __init__(self, share=SHARE):
        self.share = float(share)
        sys.setswitchinterval(SWITCH_INTERVAL)
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="forecast",
                                        initializer=_lower_priority)
        self._lock = threading.Lock()
        self._waiting = None        # (Future, its job's flags) of the job not started
        self._rest_until = 0.0      # monotonic time before which the next job waits

    def submit(self, job):
        """Return a Future of ``job()``; a job still waiting is replaced by this one."""
        with self._lock:
            if self._waiting is not None:
                future, flags = self._waiting
                if not future.cancel():          # resting already: it will see the flag
                    flags["superseded"] = True
            flags = {"superseded": False}
            future = self._pool.submit(self._run, job, flags)
            self._waiting = (future, flags)
        return future

    def _run(self, job, flags):
        rest = self._rest_until - time.monotonic()
        if rest > 0.0:
            time.sleep(rest)
        with self._lock:
            if flags["superseded"]:
                return dict(SUPERSEDED)
            if self._waiting is not None and self._waiting[1] is flags:
                self._waiting = None        # it runs now: a newer job waits behind it
        start = time.thread_time()
        try:
            return job()
        finally:
            cost = time.thread_time() - start
            self._rest_until = time.monotonic() + cost * (1.0 / self.share - 1.0)

    def shutdown(self):
        """Stop: the job running ends on its own, the waiting one is cancelled."""
        self._pool.shutdown(wait=False, cancel_futures=True)

"""The steady-motion search of one system, run on a worker thread.

:func:`steady_motions.steady_motions` tracks 2^(p-1) paths: milliseconds for the
catalog's systems, seconds from p = 10 on.  A caller that must not wait (the
simulator node, whose callbacks serve the ROS graph) starts a
:class:`SteadySearch`, goes on, and polls :meth:`SteadySearch.done`.

A daemon thread, not a ThreadPoolExecutor: the interpreter joins pool threads
at exit, so SIGINT would wait for the search.  The heavy work is numpy's batched
linear algebra, which releases the GIL, so the caller's thread keeps running.
"""

from __future__ import annotations

import contextlib
import threading
import time

import numpy as np

from .errors import ModelError
from .homotopy import Cancelled, Tracking
from .steady_motions import SteadySet, steady_motions

#: Systems with at most this many homotopy paths (2^(p-1): p <= 8, a few tenths of a
#: second at most) are searched before they run; larger ones in the background.
SYNC_PATHS = 128


def search_paths(system):
    """Return the number of homotopy paths the search of ``system`` tracks (at most)."""
    return 2 ** max(system.p - 1, 0)


def runs_in_background(system):
    """Return True when the search of ``system`` is long enough to run on a worker thread.

    The one threshold: the simulator searches a smaller system before it runs it
    (its default start is off the first line), a larger one while it runs; the
    CLI shows a progress bar for a larger one.
    """
    return search_paths(system) > SYNC_PATHS


def find_steady_motions(system, seed=0, progress=None, stats=None, run_chunks=None) -> SteadySet:
    """Return :func:`steady_motions` of ``system``; a numerical failure is a ModelError."""
    try:
        return steady_motions(system, seed=seed, progress=progress, stats=stats,
                              run_chunks=run_chunks)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        raise ModelError(f"the steady motions of {system.name} cannot be computed from "
                         f"these values: {exc}") from None


class SteadySearch:
    """Find the steady motions of ``system`` on a daemon thread.

    ``fraction`` tells how far the paths have come; ``result`` (a SteadySet) or
    ``error`` (a ModelError) is set when :meth:`done`; :meth:`cancel` stops it at
    its next progress report (a few times a second at most).  ``run_chunks``
    (a context manager that yields the search's ``run_chunks``, e.g.
    ``eps_ros.cluster.chunk_runner(scheduler=...)``) runs its paths elsewhere; it is
    entered on the search's own thread.
    """

    def __init__(self, system, seed=0, run_chunks=None):
        self.system = system
        self._run_chunks = run_chunks
        self.fraction = 0.0
        self.result = self.error = None
        self.stats = Tracking()
        self.started = time.monotonic()
        self.seconds = None
        self._cancelled = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(seed,), daemon=True,
                                        name="eps_steady_search")
        self._thread.start()

    def _progress(self, fraction):
        if self._cancelled.is_set():
            raise Cancelled
        self.fraction = fraction

    def _run(self, seed):
        try:
            with self._run_chunks() if self._run_chunks else contextlib.nullcontext() as runner:
                self.result = find_steady_motions(self.system, seed, self._progress,
                                                  self.stats, runner)
        except ModelError as exc:
            self.error = exc
        except Cancelled:
            pass
        except Exception as exc:    # MemoryError, a worker's failure: the node goes on
            self.error = ModelError(f"the steady-motion search failed: "
                                    f"{type(exc).__name__}: {exc}")
        self.seconds = time.monotonic() - self.started

    def done(self, wait=0.0):
        """Return True once the search has ended (result, error or cancelled)."""
        self._thread.join(wait)
        return not self._thread.is_alive()

    def cancel(self):
        """Ask the search to stop; it ends without a result."""
        self._cancelled.set()

"""The steady-motion search on more than one process: its homotopy paths as Dask tasks.

A system of dimension p has 2^(p-1) independent paths (Section 4's SLSMs as
the real solutions of a total-degree homotopy).  :class:`ChunkRunner` splits
them into chunks of start points, runs each chunk as one task of a
``dask.distributed`` cluster (``homotopy.track_chunk``: the homotopy is rebuilt
from its seed in the worker, so a task sends the coefficient tensor and two
integers and returns its end points, those that are real lines already polished)
and hands them back in order; the search
itself (:func:`steady_motions.steady_motions` with ``run_chunks``) is the same
as in one process.

- ``chunk_runner(workers=N)``: a LocalCluster of N single-threaded worker
  processes on this machine; its scheduler, workers and the scheduler's HTTP
  server (dashboard, health) listen on 127.0.0.1 only, the HTTP server on a
  free port.
- ``chunk_runner(scheduler="tcp://HOST:8786")``: a running cluster
  (``dask scheduler`` / ``dask worker`` on other hosts, or dask-jobqueue on
  SLURM/PBS), named deliberately.

A worker lost mid-search costs a retry of its chunks (Dask's ``retries``),
never a path: the search's path count says so.  Ctrl-C (or a progress callback
that raises) cancels the futures.
"""

from __future__ import annotations

import logging
import math
from contextlib import contextmanager

from .dynamics.errors import ModelError
from .dynamics.homotopy import chunk_spans

#: The Dask setting of the worker processes' allocator trimming (unset: glibc's default).
TRIM = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
#: The Dask setting that limits the worker processes' allocator to one arena.
ARENAS = "distributed.nanny.pre-spawn-environ.MALLOC_ARENA_MAX"
#: Dask settings of a local cluster, read when its nannies are made.  A worker runs its
#: task on a thread, whose allocations glibc serves from a second arena that it trims
#: and grows again each time: one chunk of 1024 paths (p = 13) took 3.4 s on a thread
#: against 2.8 s on the main thread, and 2.8 s on either with one arena.  The nannies set
#: MALLOC_TRIM_THRESHOLD_=65536 for their workers, which turns off glibc's adaptive mmap
#: threshold: the tracker's large temporaries are then mapped and unmapped each time
#: (one chunk of 1024 paths: 11.5 s instead of 5.7 s).  The workers' profiler, a 100 ms
#: memory monitor and work stealing took ~12 % of a core in the scheduler's process and
#: the workers: p = 15 on 2 workers, 39.6 s with them, 34.4 s without (two plain
#: processes doing the same chunks: 32.0 s).
LOCAL_CONFIG = {TRIM: None, ARENAS: 1, "distributed.worker.profile.enabled": False,
                "distributed.worker.memory.monitor-interval": "5s",
                "distributed.scheduler.work-stealing": False}
#: Seconds to reach a named scheduler before giving up.
CONNECT_TIMEOUT = 10.0
#: Retries of a chunk whose worker was lost (Dask's ``retries``).
RETRIES = 3
#: Chunks per worker at least: two even out paths of different lengths.
CHUNKS_PER_WORKER = 2
#: Paths per chunk: the tracker is fastest on batches of 512-1024 paths (p = 12, one
#: BLAS thread, the 2048 paths in chunks of 2048 / 1024 / 512 / 256: 6.45 / 4.97 / 4.98 /
#: 5.80 s here): smaller batches pay numpy's per-call overhead, larger ones leave the cache.
MIN_CHUNK, MAX_CHUNK = 512, 1024


class ChunkRunner:
    """Run a search's chunks on a Dask client: what ``run_chunks`` of the search is.

    ``spans(paths)`` splits the paths, ``runner(task, spans, progress)`` returns
    ``[task(span) for span in spans]`` computed on the cluster, calling
    ``progress(fraction)`` as chunks finish.
    """

    def __init__(self, client, workers, chunk=None, retries=RETRIES):
        self.client, self.workers, self.chunk, self.retries = client, workers, chunk, retries

    def spans(self, paths):
        """Return the (start, stop) of the chunks of ``paths`` paths."""
        share = math.ceil(paths / (CHUNKS_PER_WORKER * max(self.workers, 1)))
        chunk = self.chunk or min(MAX_CHUNK, max(MIN_CHUNK, share))
        return chunk_spans(paths, chunk)

    def __call__(self, task, spans, progress=None):
        """Return ``[task(span) for span in spans]`` from the cluster, in order."""
        from distributed import as_completed
        futures = self.client.map(task, spans, retries=self.retries, pure=False)
        order = {future.key: k for k, future in enumerate(futures)}
        results = [None] * len(spans)
        try:
            for done, future in enumerate(as_completed(futures), start=1):
                results[order[future.key]] = future.result()
                if progress is not None:
                    progress(done / len(spans))
        except BaseException:
            self.client.cancel(futures)       # Ctrl-C or a cancelled search: nothing runs on
            raise
        return results


@contextmanager
def _sigint_ignored():
    """Ignore SIGINT while worker processes are started (they inherit it), then restore it."""
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield                       # only the main thread handles signals; nothing to do
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def chunk_runner(workers=0, scheduler=None, chunk=None):
    """Yield the ChunkRunner the options ask for, or None (in this process).

    ``workers`` > 0: a LocalCluster of that many worker processes on 127.0.0.1;
    ``scheduler``: the address of a running scheduler.  ModelError when the
    scheduler cannot be reached or Dask is not installed (the ``cluster`` extra).
    """
    if not scheduler and not workers:
        yield None
        return
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError:
        raise ModelError("more than one process needs Dask: pip install "
                         "'eps_ros[cluster]' (dask.distributed)") from None
    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        else:
            # the worker processes inherit an ignored SIGINT: a terminal's Ctrl-C reaches
            # the whole process group, and it is this process that stops them, cleanly
            with dask.config.set(LOCAL_CONFIG), _sigint_ignored():
                cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1,
                                       processes=True, host="127.0.0.1",
                                       dashboard_address="127.0.0.1:0",
                                       worker_dashboard_address=None,
                                       silence_logs=logging.ERROR)
            client = Client(cluster)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise ModelError(f"cannot reach the Dask scheduler at {scheduler or 'a local cluster'}:"
                         f" {exc}") from None
    try:
        count = len(client.scheduler_info().get("workers", {})) or int(workers) or 1
        yield ChunkRunner(client, count, chunk)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

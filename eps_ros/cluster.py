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
import os
import re
import socket
import time
from contextlib import contextmanager

from .dynamics.arguments import available_memory, shown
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
#: Longest wait for a chunk before the search's progress callback (its cancel) runs [s].
PROGRESS_PERIOD = 0.2
#: Seconds to reach a named scheduler, and for it to greet, before giving up.
CONNECT_TIMEOUT = 10.0
#: Local worker processes per CPU at most: the chunks are CPU-bound, more workers only wait.
WORKERS_PER_CPU = 2
#: Memory one local worker process holds while it tracks a chunk of 1024 paths [bytes]
#: (its resident size, measured: docs/benchmarks.md); workers times this must fit in the
#: memory the machine has available.
WORKER_MEMORY = 400 * 2 ** 20
#: A scheduler's address: tcp://HOST:PORT, HOST a name, an IPv4 address or [an IPv6 one].
ADDRESS = re.compile(r"tcp://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?)"
                     r":([0-9]{1,5})", re.ASCII)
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
        """Return ``[task(span) for span in spans]`` from the cluster, in order.

        ``progress(fraction)`` is called as chunks finish and at least every
        PROGRESS_PERIOD seconds while none does: a search cancelled through it (or a
        Ctrl-C) ends at once even when no worker is there to finish a chunk.
        """
        from distributed import wait
        futures = self.client.map(task, spans, retries=self.retries, pure=False)
        order = {future.key: k for k, future in enumerate(futures)}
        results = [None] * len(spans)
        pending, done = set(futures), 0
        try:
            while pending:
                try:
                    finished = wait(pending, timeout=PROGRESS_PERIOD,
                                    return_when="FIRST_COMPLETED").done
                except TimeoutError:      # distributed's is the builtin one
                    finished = ()
                for future in finished:
                    results[order[future.key]] = future.result()
                    pending.discard(future)
                    done += 1
                if progress is not None:
                    progress(done / len(spans))
        except BaseException:
            self.client.cancel(futures)       # Ctrl-C or a cancelled search: nothing runs on
            raise
        return results


def scheduler_address(text):
    """Return (host, port) of the scheduler address ``text``, or raise ModelError.

    The one check of the CLI's ``--scheduler`` and the node's ``steady_search.scheduler``:
    Dask's plain TCP transport, tcp://HOST:PORT (tls:// needs certificates that these
    options do not carry).
    """
    match = ADDRESS.fullmatch(text) if isinstance(text, str) else None
    if match is None or not 0 < int(match.group(2)) < 65536:
        raise ModelError(f"{shown(text, 80)} is not a Dask scheduler address: expected "
                         "tcp://HOST:PORT with a port in 1..65535, e.g. tcp://127.0.0.1:8786")
    return match.group(1).strip("[]"), int(match.group(2))


def _what_answers(host, port, seconds=0.5):
    """Return what the server at host:port is, in words: what it sends unasked, or to HTTP."""
    try:
        with socket.create_connection((host, port), timeout=seconds) as sock:
            try:
                return f"it sent {sock.recv(32)!r} unasked"
            except TimeoutError:
                pass
            sock.sendall(b"GET / HTTP/1.0\r\n\r\n")
            reply = sock.recv(32)
    except OSError:
        return "it sent nothing, even to an HTTP request"
    if reply.startswith(b"HTTP/"):
        return f"it answered an HTTP request with {reply.splitlines()[0]!r}: an HTTP server"
    return f"it sent nothing unasked and {reply!r} to an HTTP request"


def _reach(address, host, port, timeout):
    """Connect to host:port, retrying a refusal until ``timeout`` s (a scheduler starting up).

    As distributed's own connect does: a scheduler and its client are often started
    together.  ModelError with the last reason when nothing accepted in time.
    """
    deadline, pause = time.monotonic() + timeout, 0.05
    while True:
        left = deadline - time.monotonic()
        try:
            socket.create_connection((host, port), timeout=max(left, 0.1)).close()
            return
        except OSError as exc:
            if time.monotonic() + pause >= deadline:
                raise ModelError(f"cannot reach the Dask scheduler at {address}: "
                                 f"{exc.strerror or exc} (for {timeout:g} s)") from None
        time.sleep(pause)
        pause = min(2 * pause, 1.0)


def greet(address, timeout=CONNECT_TIMEOUT):
    """Raise ModelError unless a Dask scheduler answers at ``address`` within ``timeout`` s.

    A scheduler sends its handshake as soon as it accepts a connection.
    ``distributed``'s own connect retries a refused connection until its timeout and
    then waits for the handshake with no time limit, so an HTTP server or a socket
    that accepts and never answers would hang it.  Here a plain TCP connect comes
    first (retried as distributed does), then distributed's handshake, given
    ``timeout`` seconds; a failure says what was found at the address.
    """
    import asyncio

    from distributed.comm import CommClosedError, connect
    host, port = scheduler_address(address)
    _reach(address, host, port, timeout)

    async def handshake():
        comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
        await comm.close()

    try:
        asyncio.run(handshake())
    except TimeoutError:            # asyncio's too: before OSError, whose subclass it is
        raise ModelError(f"something at {address} accepts connections but did not greet as a "
                         f"Dask scheduler within {timeout:g} s ({_what_answers(host, port)}): "
                         "not a Dask scheduler") from None
    except (CommClosedError, OSError) as exc:
        raise ModelError(f"the server at {address} closed the connection instead of greeting "
                         f"as a Dask scheduler ({exc}): not a Dask scheduler") from None
    except Exception as exc:        # a reply distributed cannot read: not its protocol
        raise ModelError(f"the server at {address} does not speak Dask's protocol "
                         f"({type(exc).__name__}: {str(exc)[:120]}): not a Dask "
                         "scheduler") from None


def max_workers():
    """Return (the most local workers this machine holds, the reason in words)."""
    cpus = os.cpu_count() or 1
    bound, why = WORKERS_PER_CPU * cpus, f"{WORKERS_PER_CPU} per CPU, {cpus} CPUs"
    memory = available_memory()
    if memory is not None and memory // WORKER_MEMORY < bound:
        bound = max(1, memory // WORKER_MEMORY)
        why = (f"{WORKER_MEMORY / 2 ** 20:.0f} MB each of the {memory / 2 ** 30:.1f} GB "
               "available")
    return int(bound), why


def check_workers(workers, what="workers"):
    """Raise ModelError unless ``workers`` (>= 0) local worker processes fit on this machine."""
    if workers < 0:
        raise ModelError(f"{what} must be >= 0 (0: search in this process)")
    bound, why = max_workers()
    if workers > bound:
        raise ModelError(f"{what} {workers} is more than this machine can hold: at most "
                         f"{bound} ({why})")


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
    if not scheduler:
        check_workers(int(workers))
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError:
        raise ModelError("more than one process needs Dask: pip install "
                         "'eps_ros[cluster]' (dask.distributed)") from None
    cluster = None
    try:
        if scheduler:
            greet(scheduler)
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

"""Where a node's mirror goes: a file, a viewer on this or another machine, or a new viewer.

Both nodes write under one application id, and the monitor takes the
simulator's recording id from eps/description, so their files merge into one
recording (``rerun sim.rrd mon.rrd``).  Rerun's gRPC sink gives up on a viewer
that is not there when it connects (measured with rerun-sdk 0.41: it waits
5 s, then drops what it was sent), so ``connect`` and ``spawn`` look for the
viewer's port first, and again every few seconds, and connect once it listens.
``spawn`` starts the viewer itself rather than with ``rr.spawn``, whose viewer
listens on every interface (0.0.0.0): this one listens on 127.0.0.1 only.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import rerun as rr

from ..host.rerun_settings import APPLICATION_ID, DEFAULT_URL, MODES, viewer_address

#: Wall seconds between two batches: a viewer sees a row at most LIVE_BATCH late; a file
#: gets few large chunks (each costs ~1.4 kB, and a viewer loads a file chunk by chunk).
LIVE_BATCH = 0.1
FILE_BATCH = 1.0
LEVELS = {"INFO": rr.TextLogLevel.INFO, "WARN": rr.TextLogLevel.WARN,
          "ERROR": rr.TextLogLevel.ERROR}
#: Seconds between two looks for a viewer that was not listening.
RETRY = 2.0
#: Seconds a file or viewer gets to take the last rows when a node stops.
CLOSE_TIMEOUT = 3.0
#: Seconds a spawned viewer must stay up before it counts: without a display it opens its
#: port, then exits (~0.3 s here), and a mirror that connected meanwhile mirrors nothing.
SPAWN_SETTLE = 3.0


def time_column(ns):
    """Return the ``sim_time`` index column of integer nanosecond stamps."""
    return [rr.TimeColumn("sim_time", duration=np.asarray(ns, dtype=np.int64).astype(
        "timedelta64[ns]"))]


def set_time(stream, ns):
    """Set the stream's ``sim_time`` to integer nanoseconds ``ns`` for the next log calls."""
    stream.set_time("sim_time", duration=np.timedelta64(int(ns), "ns"))


class Recording:
    """One node's Rerun recording stream and its sink.

    ``live`` says whether rows logged now go anywhere; while a viewer is awaited
    the mirror logs nothing (nothing piles up in memory), and ``poll`` returns
    True once, when the viewer was found, so the mirror re-sends what a
    newcomer needs (the description and the geometry).
    """

    def __init__(self, mode, recording_id, *, path="", url=DEFAULT_URL, blueprint=None,
                 log=print):
        if mode not in MODES[1:]:
            raise ValueError(f"rerun.mode {mode!r} is not one of {', '.join(MODES)}")
        self.mode, self.url, self.path, self.log = mode, url, path, log
        self.blueprint = blueprint
        self.batch_period = FILE_BATCH if mode == "save" else LIVE_BATCH
        # single log calls (text lines, the geometry of a description) batch the same way
        self.stream = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id,
                                         batcher_config=rr.ChunkBatcherConfig(
                                             flush_tick=self.batch_period))
        self.live = False
        self._found = threading.Event()
        self._looking = None
        self._next_look = 0.0
        self._warned = False
        self._spawned = threading.Event()     # the spawned viewer stayed up, or did not
        if mode == "save":
            folder = os.path.dirname(os.path.abspath(path))
            os.makedirs(folder, exist_ok=True)
            self.stream.save(path, default_blueprint=blueprint)
            self.live = True
            return
        self.address = viewer_address(url)
        if mode == "spawn":
            # rerun's spawn waits up to ~6 s for the new viewer's port: not on the node
            threading.Thread(target=self._spawn, daemon=True, name="rerun_spawn").start()
        self.poll()

    def _spawn(self):
        """Start a viewer on 127.0.0.1 at rerun.url's port; see whether it stays up."""
        exe = os.path.join(os.path.dirname(sys.executable), "rerun")
        exe = exe if os.access(exe, os.X_OK) else shutil.which("rerun")
        command = [exe or "rerun", "--bind", "127.0.0.1", "--port", str(self.address[1]),
                   "--hide-welcome-screen"]
        try:
            with tempfile.TemporaryFile("w+") as errors:
                try:
                    viewer = subprocess.Popen(command, stdin=subprocess.DEVNULL,
                                              stdout=subprocess.DEVNULL, stderr=errors,
                                              start_new_session=True)   # outlives the node
                    status = viewer.wait(SPAWN_SETTLE)
                except subprocess.TimeoutExpired:
                    return                  # it stays up: the looks connect to it
                errors.seek(0)
                lines = [line.strip() for line in errors if line.strip()]
            self.log("WARN", f"the Rerun viewer started here exited (status {status}): "
                             f"{lines[-1] if lines else 'no message'}")
        except OSError as exc:
            self.log("WARN", f"could not start a Rerun viewer ({' '.join(command)}): {exc}")
        finally:
            self._spawned.set()

    def _look(self):
        try:
            with socket.create_connection(self.address, timeout=1.0):
                self._found.set()
        except OSError:
            pass

    def poll(self, now=None):
        """Connect to an awaited viewer that now listens; return True when that happened."""
        if self.live or self.mode == "save":
            return False
        if self.mode == "spawn" and not self._spawned.is_set():
            return False            # its port may open and close again: wait for the verdict
        if self._found.is_set():
            self.stream.connect_grpc(self.url, default_blueprint=self.blueprint)
            self.live = True
            self.log("INFO", f"mirroring into the Rerun viewer at {self.url}")
            return True
        now = time.monotonic() if now is None else now
        if now >= self._next_look and (self._looking is None or not self._looking.is_alive()):
            if self._looking is not None and not self._warned:
                self._warned = True
                self.log("WARN", f"no Rerun viewer listens at {self.url}: publishing goes on "
                                 f"unmirrored; looking again every {RETRY:g} s")
            self._next_look = now + RETRY
            self._looking = threading.Thread(target=self._look, daemon=True, name="rerun_look")
            self._looking.start()
        return False

    def send_blueprint(self, blueprint):
        """Make ``blueprint`` the active and default layout (a system of another kind)."""
        self.blueprint = blueprint
        if self.live:
            self.stream.send_blueprint(blueprint, make_active=True, make_default=True)

    def close(self):
        """Flush what was logged and close the file or connection (a file gets its footer)."""
        if self.live:
            try:
                self.stream.flush(timeout_sec=CLOSE_TIMEOUT)
            except RuntimeError as exc:       # a viewer that went away
                self.log("WARN", f"the Rerun viewer did not take the last rows: {exc}")
        self.stream.disconnect()
        self.live = False

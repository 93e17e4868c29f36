"""A recording monitored offline, as one Rerun recording: its states and the monitor's view.

``eps-ros monitor --rerun FILE.rrd`` writes what a live run's two files hold, on
the recording's own clock: the recorded omega (in the body frame), the energy, the
phase-space trajectory and, where poses were recorded, the body (the simulator's
half, :class:`SimulatorMirror`), then the angle of every state to its nearest
half-line and the events (the monitor's half, :class:`MonitorMirror`).  Each
recording monitored is a recording of its own: the first goes to FILE.rrd, the next
beside it (FILE-2.rrd, ...).
"""

from __future__ import annotations

import os
import uuid

import numpy as np

from ..dynamics.description import read_description
from .monitor_mirror import MonitorMirror
from .recording import Recording
from .simulator_mirror import SimulatorMirror


class ReplayMirror:
    """Write monitored recordings into Rerun files named after ``path``."""

    def __init__(self, path, log=lambda *a: None):
        self.path, self.log, self.files = path, log, []

    def add(self, source, description, trace, events):
        """Write the recording ``source`` into the next file.

        ``trace`` holds (t, omega, angle, pose or None) of each state tracked,
        ``events`` (t, kind, level, text, angle, forecast marks or None) of each event.
        """
        stem, ext = os.path.splitext(self.path)
        path = self.path if not self.files else f"{stem}-{len(self.files) + 1}{ext}"
        doc = dict(description)
        doc["recording_id"] = str(uuid.uuid5(uuid.NAMESPACE_URL, os.path.abspath(source)))
        doc["recorded"] = {"poses": any(row[3] is not None for row in trace)}
        doc.setdefault("sim_time", trace[0][0] if trace else 0.0)
        if trace:       # the energy level drawn is the recording's, not the model's start
            omega = np.asarray(trace[0][1], float)
            inertia = np.asarray(doc["inertia"], float)
            doc["initial_omega"] = omega.tolist()
            doc["energy"] = 0.5 * float(omega @ inertia @ omega)
        recording = Recording("save", doc["recording_id"], path=path, log=self.log)
        states = SimulatorMirror(recording, replay=True)
        states.describe(doc)
        watched = MonitorMirror("save", path, "", "eps-ros monitor", self.log)
        watched.describe(doc, read_description(doc), recording)
        watched.note(doc["sim_time"], f"eps-ros monitor: {source}")
        for t, omega, angle, pose in trace:
            states.state(t, omega, None, pose)
            watched.angle(t, angle)
        for t, kind, level, text, angle, forecast in events:
            watched.event(t, kind, level, text, angle, forecast)
        watched.close()
        states.close()
        self.files.append(path)

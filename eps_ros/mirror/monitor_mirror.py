"""The monitor's half of a recording: the angle it tracks and the events it reports.

It joins the simulator's recording (same application and recording id, taken
from eps/description), so the two files merge into one; a new simulator run
(another recording id) starts a new file.  Its file carries the same default
layout as the simulator's: Rerun's viewer takes the layout from the first file
it opens, whichever that is.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import rerun as rr

from ..host.rerun_settings import default_path, open_command
from ..host.stamps import nanoseconds
from ..scene import phase_space
from .blueprint import default_blueprint, views_of
from .recording import LEVELS, Recording, set_time, time_column

#: Marker shape of each event kind on the angle plot.
MARKERS = {"unstable_steady": "Cross", "departure": "Down", "reversal": "Up", "flip": "Diamond",
           "transition": "Square", "stability_changed": "Asterisk", "gap": "Plus",
           "forecast": "Circle"}
#: Markers of a forecast turn (at its time, at the model's angle then) and its interval's ends.
FORECAST_MARKERS = {"forecast_turn": "Circle", "forecast_low": "Right",
                    "forecast_high": "Left"}


class MonitorMirror:
    """Mirror the monitor's tracking and events into the simulator's recording."""

    @classmethod
    def open(cls, params, node, log):
        """Return the mirror the ``rerun.*`` parameters ask for (its file opens with a run)."""
        return cls(params["rerun.mode"], params["rerun.path"], params["rerun.url"], node, log)

    def __init__(self, mode, path, url, node, log):
        self.mode, self.path, self.url, self.node, self.log = mode, path, url, node, log
        self.recording = None
        self.recording_id = None
        self.views = None
        self.files = []         # every file written, in order
        self.simulator_file = ""    # the simulator's file of the current recording
        self.rows = []          # (t_ns, angle)
        self._shared = False    # the recording is another's (describe's ``recording``)
        self._last_flush = time.monotonic()

    def describe(self, doc, lines, recording=None):
        """Follow a description (``lines``: read_description(doc)).

        A new simulator run (recording id) opens a new recording; a system of
        another kind changes the layout, as the simulator's file does.  An open
        ``recording`` is joined instead (its owner writes the layout and closes it).
        """
        if recording is not None:
            self.close()
            self.recording, self._shared = recording, True
            self.recording_id, self.views = lines.recording_id, None
            recording.stream.log("plots/angle", rr.SeriesLines(names="angle"), static=True)
            return
        system, recording_id, sim_time = lines.name, lines.recording_id, doc.get("sim_time", 0.0)
        views = views_of(doc, lines, phase_space(lines))
        if recording_id == self.recording_id:
            if views != self.views:
                self.views = views
                self.recording.send_blueprint(default_blueprint(views))
            return
        self.close()
        self.views = views
        self.recording_id = recording_id
        path = ""
        if self.mode == "save":
            # the simulator's start in the name: one glob opens the run's two files
            path = self.path or default_path(system, self.node, doc.get("recording_started"))
            if path in self.files:      # a given path holds the first run; later runs
                stem, ext = os.path.splitext(path)     # (or two in one second) go beside it
                path = f"{stem}-{len(self.files) + 1}{ext}"
            self.files.append(path)
        self.simulator_file = doc.get("recording_file", "")
        self.recording = Recording(self.mode, recording_id, path=path, url=self.url,
                                   log=self.log)
        self.recording.send_blueprint(default_blueprint(views))
        if self.recording.live:
            self.recording.stream.log("plots/angle", rr.SeriesLines(names="angle"), static=True)
        self.note(sim_time, f"{self.node} follows {system} (recording {recording_id})")

    def angle(self, t, angle):
        """Keep the angle to the nearest half-line at sim time ``t``."""
        if self.recording is None:
            return
        self.rows.append((nanoseconds(t), angle))
        self.flush()

    def event(self, t, kind, level, text, angle, forecast=None):
        """Log an event as a text line and as a marker on the angle plot, at sim time ``t``.

        ``forecast``: (crossing, angle, low, high) of the turn it forecasts
        (:func:`forecast.marks`), drawn at the forecast time, with the interval's
        ends where it has one.
        """
        if self.recording is None or not self.recording.live:
            return
        stream = self.recording.stream
        set_time(stream, nanoseconds(t))
        stream.log("log/monitor", rr.TextLog(f"{kind}: {text}",
                                             level=LEVELS["WARN" if level == "WARN" else "INFO"]))
        stream.log(f"plots/angle/{kind}", rr.Scalars(angle),
                   rr.SeriesPoints(markers=MARKERS[kind], marker_sizes=8.0, names=kind))
        if forecast is None:
            return
        crossing, at, low, high = forecast
        for name, when in (("forecast_turn", crossing), ("forecast_low", low),
                           ("forecast_high", high)):
            if math.isfinite(when) and math.isfinite(at):
                set_time(stream, nanoseconds(when))
                stream.log(f"plots/angle/{name}", rr.Scalars(at),
                           rr.SeriesPoints(markers=FORECAST_MARKERS[name],
                                           marker_sizes=10.0, names=name))

    def note(self, t, text, level="INFO"):
        """Log a line of the monitor at sim time ``t``."""
        if self.recording is not None and self.recording.live:
            set_time(self.recording.stream, nanoseconds(t))
            self.recording.stream.log("log/monitor", rr.TextLog(text, level=LEVELS[level]))

    def flush(self, force=False):
        """Send the kept angles as one batch once a batch period has passed (or ``force``)."""
        if self.recording is None:
            return
        self.recording.poll()
        now = time.monotonic()
        if not force and now - self._last_flush < self.recording.batch_period:
            return
        self._last_flush = now
        rows, self.rows = self.rows, []
        if rows and self.recording.live:
            ns = np.array([r[0] for r in rows], dtype=np.int64)
            self.recording.stream.send_columns(
                "plots/angle", time_column(ns),
                rr.Scalars.columns(scalars=np.array([r[1] for r in rows], dtype=float)))

    def close(self):
        """Send what is kept and close the recording."""
        if self.recording is not None:
            self.flush(force=True)
            if not self._shared:
                self.recording.close()
            self.recording, self._shared = None, False

    def saved(self):
        """Return the line naming this run's files and the command that opens them, or None.

        Only when the monitor named its files itself (no ``rerun.path``); the
        simulator's file is the one its description names, where it exists here.
        """
        if self.path or not self.files:
            return None
        paths = [path for path in (self.simulator_file, self.files[-1]) if path and
                 os.path.isfile(path)]
        return open_command(paths) if paths else None

"""The monitor on a recording: the same :class:`ReversalDetector`, fed the recorded stream.

Each time window (``--window A:B``, on the recording's own clock) and each segment
of a recording (a phyphox START after a PAUSE) is tracked on its own, by a detector
of its own: a toss's flight is free motion, the hand before and after is not.  A
sensor frame other than the model's body frame is undone by ``rotation`` (the
rotation from the sensor's frame to the body frame): omega_body = R omega_sensor,
and an attitude R_body = R_sensor R^T.
"""

from __future__ import annotations

import math

from ..dynamics.description import read_description
from ..dynamics.reversal import ReversalDetector
from ..dynamics.state_queue import StateQueue
from . import RecordingError
from .sensor import SensorFrame


def parse_window(text):
    """Return (start, end) [s] of 'START:END' (either may be empty: open)."""
    start, sep, end = str(text).partition(":")
    try:
        a = float(start) if start.strip() else -math.inf
        b = float(end) if end.strip() else math.inf
    except ValueError:
        a = b = math.nan
    if not sep or math.isnan(a) or math.isnan(b) or not a < b:
        raise RecordingError(f"--window expects START:END in seconds of the recording's "
                             f"clock with START < END (either may be left out); got {text!r}")
    return a, b


def window_text(window):
    """Return 'START:END' as given back in the events ('' for an open end)."""
    return ":".join("" if math.isinf(x) else repr(float(x)) for x in window)


#: States a window's detector takes as one block (:meth:`ReversalDetector.observe_states`).
BLOCK = 4096


class _Track:
    """One window's detector, made at its first state (after each segment border).

    States wait in ``queue`` (each with the pose of its own stamp, which a recording
    gives just after it) and go to the detector as one block when BLOCK are in or the
    stream turns to something else: a pose of another stamp, a description, a border.
    """

    def __init__(self, window):
        self.window, self.detector = window, None
        self.queue = StateQueue()

    def feed(self):
        """Give the queued states to the detector; return the events."""
        return self.queue.feed(self.detector)


def watch(recording, description=None, windows=(), rotation=None, angle_tolerance=0.05,
          dwell_time=0.0, trace=None, forecaster=None):
    """Yield (window, Event, SteadyLines) for every event of ``recording``, in time order.

    Parameters
    ----------
    recording : a reader of :mod:`eps_ros.recordings`
        Its ``description`` (a simulator run's) is the system when it has one.
    description : dict, optional
        The system otherwise (the document of a params file's system, :func:`describe`).
    windows : sequence of (start, end)
        Only states within one are tracked, each window on its own; none: all of it.
    rotation : 3x3 array, optional
        From the sensor's frame to the body frame (:func:`.sensor.check_rotation`).
    angle_tolerance, dwell_time : float
        The detector's (:class:`ReversalDetector`).
    trace : list, optional
        Gets (t, omega in the body frame, angle to the nearest half-line, the latest
        pose or None) of every state tracked (what ``--rerun`` draws).
    forecaster : Forecaster, optional
        Forecasts each window's turns (:mod:`eps_ros.dynamics.forecast`); None: none.

    """
    doc = recording.description if recording.description is not None else description
    if doc is None:
        raise RecordingError(f"{recording.path}: the recording carries no eps/description; "
                             "give the system with --params-file (and --set)")
    lines = read_description(doc)
    tracks = [_Track(w) for w in (windows or [(-math.inf, math.inf)])]
    frame = SensorFrame(rotation, lines.group)
    pose = None         # the latest attitude, for the trace (a yaw alone is not drawn)

    def finish(track):
        events = track.feed() + track.detector.end() if track.detector is not None else []
        track.detector = None
        return [(track.window, event, lines) for event in events]

    def fed(track):
        return [(track.window, event, lines) for event in track.feed()]

    for kind, t, value in recording.items():
        if kind == "segment":
            for track in tracks:
                yield from finish(track)
            continue
        if kind == "description":
            lines = read_description(value)
            for track in tracks:
                if track.detector is not None:
                    yield from fed(track)
                    for event in track.detector.set_lines(lines):
                        yield track.window, event, lines
            continue
        if kind == "state":
            omega = frame.omega(value)
            if len(omega) != lines.n:
                raise RecordingError(f"{recording.path}: a state of {len(omega)} components at "
                                     f"t = {t!r} s; {lines.name} has n = {lines.n}")
        else:
            value = frame.attitude(value)
            if trace is not None and lines.group == "so3":
                value = pose = value() if callable(value) else value
        for track in tracks:
            a, b = track.window
            if t > b:
                yield from finish(track)
            if not a <= t <= b:
                continue
            if kind == "state":
                if track.detector is None:
                    track.detector = ReversalDetector(lines, angle_tolerance, dwell_time,
                                                      forecaster)
                if trace is None:
                    # states wait for their pose and go in blocks
                    track.queue.add(t, omega)
                    if len(track.queue) >= BLOCK:
                        yield from fed(track)
                    continue
                events = track.detector.observe_state(t, omega)
                if track.detector.last is not None:
                    trace.append((t, list(omega), track.detector.last[1], pose))
            elif track.detector is not None:
                if track.queue.pose_of_last(t, value):
                    continue                      # the pose of the state just taken
                events = track.feed() + track.detector.observe_pose(t, value)
            else:
                continue
            for event in events:
                yield track.window, event, lines
    for track in tracks:
        yield from finish(track)

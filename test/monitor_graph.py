"""Helpers for the monitor's DDS tests: its events and diagnostics as plain Python."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from eps_ros.host.stamps import seconds, sim_time
from eps_ros.nodes.graph import STREAM  # noqa: F401 (eps/events and eps/state as the monitor has them)


@dataclass
class Event:
    """One status of eps/events."""

    stamp: float
    name: str
    level: int
    message: str
    hardware_id: str
    values: dict

    @property
    def kind(self):
        return self.values["kind"]

    def f(self, key):
        return float(self.values[key])


def events_of(inbox, revision=None):
    out = []
    for msg in inbox.messages():
        for s in msg.status:
            values = {kv.key: kv.value for kv in s.values}
            if revision is None or int(values["revision"]) == revision:
                out.append(Event(sim_time(msg), s.name, s.level[0], s.message, s.hardware_id,
                                 values))
    return out


def kinds(events):
    return [e.kind for e in events]


def stated(events):
    """Return the events a state made: all but the late forecasts that follow an event."""
    return [e for e in events if "forecast_of" not in e.values]


def quiet(events):
    """Return the events but the first state's forecast that no turn comes (what a quiet
    motion still reports: its forecast is made when tracking starts; on a loaded machine
    it may go out late, without its keys, and follow as a second forecast event)."""
    return [e for e in events if not (e.kind == "forecast" and
                                      e.values.get("forecast_kind", "none") == "none")]


class Watch:
    """A probe's subscriptions on one simulator/monitor namespace."""

    def __init__(self, probe, namespace, state=True, odom=False):
        self.probe, self.ns = probe, namespace
        self.events = probe.listen(DiagnosticArray, f"{namespace}/eps/events", STREAM)
        self.diagnostics = probe.listen(DiagnosticArray, "/diagnostics")
        self.state = probe.listen(JointState, f"{namespace}/eps/state", STREAM) if state else None
        self.odom = probe.listen(Odometry, f"{namespace}/eps/odom", STREAM) if odom else None

    def description(self, revision=0):
        return self.probe.description(self.ns, revision)

    def tracking(self, monitor):
        """Return the values of the monitor's latest ``tracking`` status, or None."""
        for msg in reversed(self.diagnostics.messages()):
            for s in msg.status:
                if s.name == f"{monitor.status_name}: tracking":
                    return dict(level=s.level[0], message=s.message,
                                stamp=seconds(msg.header.stamp),
                                **{kv.key: kv.value for kv in s.values})
        return None

    def wait_monitored(self, monitor, t, timeout=60.0):
        """Spin until the monitor reports that it has tracked the states up to sim time ``t``.

        Its events for those states were published before that report: an
        assertion that no event came is then about states that were seen.
        """
        def ready():
            status = self.tracking(monitor)
            return status is not None and float(status["sim_time"]) >= t
        self.probe.spin_until(ready, timeout, f"{monitor.node} tracking up to t = {t} "
                                              f"({monitor.log()})")
        return self.tracking(monitor)

    def wait_tracking(self, monitor, system=None, revision=None, timeout=20.0):
        """Spin until the monitor reports states of ``system`` at ``revision``."""
        def ready():
            t = self.tracking(monitor)
            return t is not None and int(t["states"]) > 0 and \
                t["message"].startswith("tracking") and \
                (system is None or t["system"] == system) and \
                (revision is None or int(t["revision"]) == revision)
        self.probe.spin_until(ready, timeout, f"{monitor.node} tracking ({monitor.log()})")
        return self.tracking(monitor)

    def wait_events(self, expected, revision, timeout=60.0, monitor=None):
        """Spin until the events of ``revision`` begin with the kinds ``expected``; return
        them.  The ``forecast`` a tracking start makes is left out unless expected."""
        def found():
            events = events_of(self.events, revision)
            return events if "forecast" in expected else \
                [e for e in events if e.kind != "forecast"]

        def ready():
            return kinds(found())[:len(expected)] == list(expected)
        self.probe.spin_until(ready, timeout,
                              f"events {expected} (have {kinds(events_of(self.events))}; "
                              f"{monitor.log() if monitor else ''})")
        return found()

    def state_at(self, t):
        """Return the latest eps/state message stamped t (a restart repeats stamps)."""
        return _stamped(self.state, t, "eps/state")

    def odom_at(self, t):
        """Return the latest eps/odom message stamped t."""
        return _stamped(self.odom, t, "eps/odom")


def _stamped(inbox, t, topic):
    found = next((m for m in reversed(inbox.messages()) if sim_time(m) == t), None)
    assert found is not None, f"the probe has no {topic} message stamped {t!r} (lost?)"
    return found


def kinetic_angle(w, d, inertia):
    w, d = np.asarray(w, dtype=float), np.asarray(d, dtype=float)
    c = w @ inertia @ d / math.sqrt((w @ inertia @ w) * (d @ inertia @ d))
    return math.acos(max(-1.0, min(1.0, c)))

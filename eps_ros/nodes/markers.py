"""eps/markers: the body, the sleigh and their paths for RViz and Foxglove users.

One visualization_msgs/MarkerArray, latched (transient_local, depth 1), sent
at most every MARKER_PERIOD wall seconds and at each new description; each
message holds everything, so the last one is the whole picture for a late
subscriber.  What only a new description changes is drawn in the body frame
(``child_frame_id``, moved by /tf): on SO(3) the body as a homogeneous box
with the principal moments of I, on E(2) the sleigh's outline, its blade at O
and its centre of mass.  The paths are drawn in ``frame_id`` from the states
eps/odom carries: on SO(3) the trace R omega / abs(omega) of the rotation axis
on the unit sphere (where the reversal shows), on E(2) the paths of O and of
the centre of mass.  A new trajectory (eps/reset, a switch) starts new paths.
"""

from __future__ import annotations

import math
from collections import deque

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..dynamics.group import quat_from_matrix, quat_rotate
from ..scene import body_box, sleigh_outline

#: Wall seconds between two MarkerArray messages (RViz redraws at ~30 Hz).
MARKER_PERIOD = 0.1
#: Sim seconds between two path points, and the most points a path keeps (60 s of it).
PATH_SPACING = 0.02
PATH_POINTS = 3000
NAMESPACE = "eps"


def _color(r, g, b, a=1.0):
    return ColorRGBA(r=r, g=g, b=b, a=a)


BODY, BLADE, TRAIL, COM = (_color(0.67, 0.67, 0.75, 0.8), _color(0.31, 0.59, 1.0),
                           _color(1.0, 0.82, 0.24), _color(1.0, 0.82, 0.24))


def _marker(ident, kind, frame, color, scale, points=None):
    marker = Marker(ns=NAMESPACE, id=ident, type=kind, action=Marker.ADD, color=color)
    marker.header.frame_id = frame
    marker.header.stamp = Time()        # zero: the latest transform
    marker.frame_locked = True          # moves with /tf, between messages too
    marker.pose.orientation.w = 1.0
    marker.scale.x, marker.scale.y, marker.scale.z = scale
    if points is not None:
        marker.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in points]
    return marker


class MarkerScene:
    """The markers of one described system, and its paths as the states come."""

    def __init__(self, doc, frame_id, child_frame_id):
        self.key = self.key_of(doc, frame_id, child_frame_id)
        self.group = str(doc.get("group", "none"))
        self.frame_id = frame_id
        self.trajectory_start = doc.get("trajectory_start", 0.0)
        self.fixed = []
        params = doc.get("parameters") or {}
        self.xi = float(params.get("sleigh.xi", 0.0))
        self.eta = float(params.get("sleigh.eta", 0.0))
        if self.group == "so3":
            half, axes, _ = body_box(doc["inertia"])
            body = _marker(0, Marker.CUBE, child_frame_id, BODY, tuple(2.0 * half))
            qx, qy, qz, qw = quat_from_matrix(axes)
            o = body.pose.orientation
            o.x, o.y, o.z, o.w = float(qx), float(qy), float(qz), float(qw)
            self.fixed.append(body)
        elif self.group == "se2":
            hull, blade = sleigh_outline(self.xi, self.eta)
            self.fixed.append(_marker(0, Marker.LINE_STRIP, child_frame_id, BODY,
                                      (0.02, 0.0, 0.0), hull))
            self.fixed.append(_marker(1, Marker.LINE_STRIP, child_frame_id, BLADE,
                                      (0.05, 0.0, 0.0), blade))
            com = _marker(2, Marker.SPHERE, child_frame_id, COM, (0.08, 0.08, 0.08))
            com.pose.position.x, com.pose.position.y = self.xi, self.eta
            self.fixed.append(com)
        self.paths = [deque(maxlen=PATH_POINTS) for _ in range(2 if self.group == "se2" else 1)]
        self._last = -math.inf

    @staticmethod
    def key_of(doc, frame_id, child_frame_id):
        """Return what decides the markers of a description: a new key, a new scene."""
        params = doc.get("parameters") or {}
        return (doc.get("system"), doc.get("group"), str(doc.get("inertia")),
                params.get("sleigh.xi"), params.get("sleigh.eta"),
                doc.get("trajectory_start"), frame_id, child_frame_id)

    @property
    def drawn(self):
        """True for a system with a pose (SO(3), E(2)): the others have no markers."""
        return self.group in ("so3", "se2")

    def due(self, t):
        """Return True when a state at sim time t adds a path point (PATH_SPACING apart)."""
        return t - self._last >= PATH_SPACING

    def add(self, t, pose, omega):
        """Take a published state (sim time, the pose values of eps/odom, omega) if it is due."""
        if not self.due(t):
            return
        self._last = t
        if self.group == "so3":
            x, y, z = quat_rotate(pose, omega)
            size = math.sqrt(x * x + y * y + z * z)
            if size > 0.0:
                self.paths[0].append(Point(x=x / size, y=y / size, z=z / size))
        elif self.group == "se2":
            x, y, yaw = pose
            c, s = math.cos(yaw), math.sin(yaw)
            self.paths[0].append(Point(x=x, y=y, z=0.0))
            self.paths[1].append(Point(x=x + c * self.xi - s * self.eta,
                                       y=y + s * self.xi + c * self.eta, z=0.0))

    def message(self, replace=False):
        """Return the MarkerArray now; ``replace`` first deletes every marker (a new system)."""
        markers = []
        if replace:
            markers.append(Marker(ns=NAMESPACE, action=Marker.DELETEALL))
        markers += self.fixed
        colors = (TRAIL, COM)
        for k, path in enumerate(self.paths):
            if len(path) >= 2:
                marker = _marker(10 + k, Marker.LINE_STRIP, self.frame_id, colors[k],
                                 (0.01, 0.0, 0.0))
                marker.frame_locked = False
                marker.points = list(path)
                markers.append(marker)
        return MarkerArray(markers=markers)

"""Conversions from a Simulation to ROS messages (eps/state, eps/odom, /tf, /clock, /diagnostics).

The messages are allocated once per system and refilled every tick: at 1 kHz
building fresh messages costs more than integrating.
"""

from __future__ import annotations

import math
from array import array

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ..dynamics.group import Attitude, PlanarPose
from ..event_report import value_text
from ..host.stamps import split

try:    # a ROS install has tf2_msgs; `make venv` builds it (there is no wheel)
    from tf2_msgs.msg import TFMessage
except ImportError:
    TFMessage = None


def stamp(t):
    """Return sim time t [s] as a builtin_interfaces/Time."""
    sec, nanosec = split(t)
    return Time(sec=sec, nanosec=nanosec)


class StateMessages:
    """JointState, Odometry, TFMessage and Clock for one system, refilled from a Simulation.

    ``tf`` (odom -> base_link, the pose of eps/odom at its stamp, REP-105) is None
    without a pose or without tf2_msgs.
    """

    def __init__(self, simulation, frame_id, child_frame_id):
        self.system = simulation.system
        self.state = JointState()
        self.state.name = list(simulation.system.labels)
        self.measurement = JointState()       # eps/measurement: omega as a sensor sees it
        self.measurement.name = self.state.name
        pose = simulation.pose
        self.odom = Odometry() if isinstance(pose, (Attitude, PlanarPose)) else None
        self.tf = None
        if self.odom is not None and TFMessage is not None:
            self.tf = TFMessage(transforms=[TransformStamped()])
            # the transform shares the odometry's header and pose objects' values
            self._transform = self.tf.transforms[0]
        self._attitude = isinstance(pose, Attitude)
        self.set_frames(frame_id, child_frame_id)
        self.clock = Clock()

    def set_frames(self, frame_id, child_frame_id):
        """Set the odometry (and transform) frames."""
        if self.odom is not None:
            self.odom.header.frame_id = frame_id
            self.odom.child_frame_id = child_frame_id
        if self.tf is not None:
            self._transform.header.frame_id = frame_id
            self._transform.child_frame_id = child_frame_id

    def measure(self, omega):
        """Put the measured omega (n values) into eps/measurement (stamped by :meth:`fill`)."""
        self.measurement.velocity = array("d", omega)

    def fill(self, sim):
        """Refill every message from ``sim`` (stamp = sim time)."""
        t = stamp(sim.t)
        omega, reaction = sim.sample()
        self.state.header.stamp = t
        self.measurement.header.stamp = t
        self.clock.clock = t
        # array('d') is taken as is; a list would be checked element by element
        self.state.velocity = array("d", omega)
        self.state.effort = array("d", reaction)
        odom = self.odom
        if odom is None:
            return
        odom.header.stamp = t
        pose, twist = odom.pose.pose, odom.twist.twist
        if self._attitude:
            q = pose.orientation
            q.x, q.y, q.z, q.w = sim.pose.q
            twist.angular.x, twist.angular.y, twist.angular.z = omega
        else:
            x, y, yaw = sim.pose.values()
            pose.position.x, pose.position.y = x, y
            q = pose.orientation
            q.z, q.w = math.sin(0.5 * yaw), math.cos(0.5 * yaw)
            # se(2) coordinates (u, v, omega): body-frame linear and angular velocity
            twist.linear.x, twist.linear.y, twist.angular.z = omega
        if self.tf is not None:
            transform = self._transform
            transform.header.stamp = t
            p, r = transform.transform.translation, transform.transform.rotation
            p.x, p.y = pose.position.x, pose.position.y
            r.x, r.y, r.z, r.w = q.x, q.y, q.z, q.w


def diagnostic_status(name, level, message, hardware_id, values):
    """Return a DiagnosticStatus; ``level`` 'OK', 'WARN' or 'ERROR', ``values`` a dict.

    Values become text: floats as ``repr`` (round-trips exactly), booleans as
    true/false, the rest with ``str``.
    """
    status = DiagnosticStatus(level=LEVELS[level], name=name, message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=k, value=value_text(v)) for k, v in values.items()]
    return status


def diagnostics(stamp_msg, *statuses):
    """Return a DiagnosticArray of ``statuses`` stamped ``stamp_msg``."""
    array = DiagnosticArray(status=list(statuses))
    array.header.stamp = stamp_msg
    return array


LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN,
          "ERROR": DiagnosticStatus.ERROR}

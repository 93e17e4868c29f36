"""A sensor's own messages as the model's states, in the model's body frame.

One reading of each message type serves a bag (messages decoded by ``rosbags``)
and the live monitor (rclpy messages): both have the same fields.

- sensor_msgs/msg/JointState: ``velocity``, by ``name`` when the names are the labels;
- sensor_msgs/msg/Imu: ``angular_velocity``, and ``orientation`` as the attitude unless
  ``orientation_covariance[0]`` is -1 (REP-145: no orientation estimate);
- geometry_msgs/msg/TwistStamped: ``twist.angular`` (SO(3)), or ``linear.x``,
  ``linear.y``, ``angular.z`` (E(2));
- nav_msgs/msg/Odometry: ``twist.twist`` likewise, and ``pose.pose.orientation``;
- geometry_msgs/msg/TwistWithCovarianceStamped (GNSS, a car's velocity): ``twist.twist``.

The sensor's frame need not be the body frame of the model: :class:`SensorFrame`
turns omega and the attitude by the rotation R from the sensor's frame to the body
frame, omega_body = R omega_sensor and R_body = R_sensor R^T.
"""

from __future__ import annotations

import math

import numpy as np

from . import RecordingError

JOINT_STATE = "sensor_msgs/msg/JointState"
IMU = "sensor_msgs/msg/Imu"
TWIST = "geometry_msgs/msg/TwistStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
TWIST_COVARIANCE = "geometry_msgs/msg/TwistWithCovarianceStamped"
#: The message types a motion is read from, by the live monitor's ``input.type`` name.
INPUT_TYPES = {"joint_state": JOINT_STATE, "imu": IMU, "twist": TWIST, "odometry": ODOMETRY,
               "twist_covariance": TWIST_COVARIANCE}
SENSOR_TYPES = tuple(INPUT_TYPES.values())
#: Largest error of a quaternion's norm accepted as a rotation (a typed-in one is rounded).
ROTATION_NORM_TOLERANCE = 1e-6
#: ... and of a sensor's orientation (a driver's float32 quaternion is rounded to ~1e-7; a
#: filter may drift to ~1e-4 before it renormalises).
ORIENTATION_NORM_TOLERANCE = 1e-3


def check_rotation(values):
    """Return the 3x3 matrix of a unit quaternion (x, y, z, w), or raise RecordingError.

    The quaternion is the rotation from the sensor's frame to the body frame of the
    model; four finite numbers whose norm is 1 to within ROTATION_NORM_TOLERANCE.
    """
    from scipy.spatial.transform import Rotation
    try:
        q = np.asarray(values, dtype=float) if values is not None else None
    except (TypeError, ValueError):     # text, a mapping, ragged lists: no quaternion
        q = None
    if q is None or q.shape != (4,) or not np.all(np.isfinite(q)):
        raise RecordingError(f"the sensor rotation must be a quaternion x, y, z, w (4 finite "
                             f"numbers); got {values!r}")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > ROTATION_NORM_TOLERANCE:
        raise RecordingError(f"the sensor rotation {q.tolist()} has norm {norm:.9g}; a rotation "
                             f"is a unit quaternion (norm 1 within {ROTATION_NORM_TOLERANCE:g})")
    return Rotation.from_quat(q / norm).as_matrix()


class SensorFrame:
    """The rotation R from a sensor's frame to the model's body frame (None: the same)."""

    def __init__(self, rotation=None, group=None):
        self.R = None if rotation is None else np.asarray(rotation, float)
        self.group = group
        self._body_to_sensor = None
        if self.R is not None:
            from scipy.spatial.transform import Rotation
            self._body_to_sensor = Rotation.from_matrix(self.R.T)

    def omega(self, omega):
        """Return omega in the body frame: R omega (an angular velocity of 3 components)."""
        if self.R is None:
            return omega
        if len(omega) != 3:
            raise RecordingError(f"a sensor rotation turns an angular velocity of 3 "
                                 f"components; this state has {len(omega)}")
        return self.R @ np.asarray(omega, float)

    def attitude(self, pose):
        """Return the body's attitude, R_sensor R^T as a quaternion (x, y, z, w).

        ``pose`` may be a function returning it (decoded only when needed): so is
        the result then.
        """
        if callable(pose):
            return lambda: self.attitude(pose())
        if self.R is None or self.group != "so3" or pose is None:
            return pose
        from scipy.spatial.transform import Rotation
        return tuple((Rotation.from_quat(pose) * self._body_to_sensor).as_quat())


class SensorMessages:
    """Read omega (and the pose, where there is one) from messages of one type.

    ``labels`` orders a JointState's velocities by name; ``group`` says how a twist
    maps onto omega (E(2): u, v, omega; else the angular velocity) and whether a
    pose is a yaw (E(2)) or a quaternion.
    """

    def __init__(self, msgtype, labels=None, group=None, source="the topic"):
        if msgtype not in SENSOR_TYPES:
            raise RecordingError(f"{source} is {msgtype}; a motion is read from "
                                 f"{', '.join(SENSOR_TYPES)}")
        if group == "se2" and msgtype == IMU:
            raise RecordingError(f"{source} ({msgtype}) has no linear velocity; an E(2) "
                                 "system needs u, v, omega (a TwistStamped or an Odometry)")
        self.msgtype, self.labels, self.group, self.source = msgtype, labels, group, source

    def omega(self, msg):
        """Return the message's omega as a list, in label order."""
        if self.msgtype == JOINT_STATE:
            return self.by_name(msg.name, msg.velocity)
        if self.msgtype == IMU:
            return self._twist(msg.angular_velocity, None)
        # TwistStamped: twist; Odometry and TwistWithCovarianceStamped (GNSS, a car's
        # velocity): twist.twist
        twist = msg.twist if self.msgtype == TWIST else msg.twist.twist
        return self._twist(twist.angular, twist.linear)

    def by_name(self, names, velocity):
        """Return a JointState's velocities in label order when its names are the labels."""
        names, velocity = list(names), list(velocity)
        if self.labels is not None and sorted(names) == sorted(self.labels):
            return [velocity[names.index(x)] for x in self.labels]
        return velocity

    def pose(self, msg):
        """Return the message's pose (E(2) yaw, else a quaternion x, y, z, w) or None."""
        if self.msgtype == IMU and msg.orientation_covariance[0] != -1.0:
            return self.orientation(msg.orientation)
        if self.msgtype == ODOMETRY:
            return self.orientation(msg.pose.pose.orientation)
        return None

    def orientation(self, q):
        """Return a geometry_msgs/Quaternion as the group's pose."""
        return self.attitude((q.x, q.y, q.z, q.w))

    def attitude(self, quaternion):
        """Return a quaternion (x, y, z, w) as the group's pose (E(2): its yaw), or None.

        None for one that is not finite (no estimate); RecordingError for one whose
        norm is not 1 (within :data:`ORIENTATION_NORM_TOLERANCE`): it is no rotation,
        and normalising it would make one up.
        """
        if not all(map(math.isfinite, quaternion)):
            return None
        norm = math.sqrt(sum(x * x for x in quaternion))
        if abs(norm - 1.0) > ORIENTATION_NORM_TOLERANCE:
            raise RecordingError(f"{self.source}: an orientation of norm {norm:.6g} is not a "
                                 "rotation (a unit quaternion; orientation_covariance[0] = -1 "
                                 "says there is none)")
        if self.group == "se2":
            return 2.0 * math.atan2(quaternion[2], quaternion[3])
        return tuple(quaternion)

    def _twist(self, angular, linear):
        if self.group == "se2":
            if linear is None:
                raise RecordingError(f"{self.source} ({self.msgtype}) has no linear velocity; "
                                     "an E(2) system needs u, v, omega")
            return [linear.x, linear.y, angular.z]
        return [angular.x, angular.y, angular.z]

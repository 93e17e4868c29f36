"""The few fields the monitor reads from a serialized (CDR) message, read where they lie.

Decoding a whole message costs more than all the monitoring: rosbags'
deserialisation of a 1 kHz run's eps/state and eps/odom takes five times as long
as reading the bag's bytes.  The fields needed (header stamps, a JointState's names
and velocities, an Odometry's orientation) sit at offsets that follow from the
message definitions and the CDR rules: a 4-byte encapsulation header (its second
byte's low bit says little endian), then each primitive aligned to its size
counted from the end of that header; a string is a uint32 length (with its NUL)
and the bytes; a sequence a uint32 count and the elements.
"""

from __future__ import annotations

import struct

_HEADER = 4     # the encapsulation: representation id and options


def _order(data):
    return "<" if data[1] & 1 else ">"


def _align(offset, size):
    """Return ``offset`` (counted from the payload's start) rounded up to ``size``."""
    return (offset + size - 1) // size * size


class _Reader:
    """A cursor over one CDR payload."""

    def __init__(self, data, offset=0):
        self.data, self.order, self.at = data, _order(data), offset

    def unpack(self, fmt, size, count=1):
        self.at = _align(self.at, size)
        values = struct.unpack_from(f"{self.order}{count}{fmt}", self.data, _HEADER + self.at)
        self.at += size * count
        return values

    def string(self):
        (length,) = self.unpack("I", 4)
        start = _HEADER + self.at
        self.at += length
        return bytes(self.data[start:start + max(length - 1, 0)]).decode("utf-8")

    def skip_string(self):
        (length,) = self.unpack("I", 4)
        self.at += length

    def doubles(self):
        (count,) = self.unpack("I", 4)
        return self.unpack("d", 8, count) if count else ()


def stamp(data):
    """Return the header stamp [s] of a message that starts with a std_msgs/Header."""
    sec, nanosec = struct.unpack_from(_order(data) + "iI", data, _HEADER)
    return sec + 1e-9 * nanosec


def joint_state(data):
    """Return (stamp [s], names, velocities) of a serialized sensor_msgs/JointState."""
    reader = _Reader(data, 8)
    reader.skip_string()                                  # header.frame_id
    (count,) = reader.unpack("I", 4)
    names = tuple(reader.string() for _ in range(count))
    reader.doubles()                                      # position
    return stamp(data), names, reader.doubles()


def odometry_orientation(data):
    """Return pose.pose.orientation (x, y, z, w) of a serialized nav_msgs/Odometry."""
    reader = _Reader(data, 8)
    reader.skip_string()                                  # header.frame_id
    reader.skip_string()                                  # child_frame_id
    reader.unpack("d", 8, 3)                              # pose.pose.position
    return reader.unpack("d", 8, 4)


def imu(data):
    """Return (sec, nanosec, angular_velocity, orientation or None) of a serialized sensor_msgs/Imu.

    The orientation (x, y, z, w) is None when orientation_covariance[0] is -1: the
    driver has no estimate (REP-145).
    """
    reader = _Reader(data, 8)
    reader.skip_string()                                  # header.frame_id
    orientation = reader.unpack("d", 8, 4)
    covariance = reader.unpack("d", 8, 9)                 # orientation_covariance
    angular = reader.unpack("d", 8, 3)
    sec, nanosec = struct.unpack_from(_order(data) + "iI", data, _HEADER)
    return sec, nanosec, angular, None if covariance[0] == -1.0 else orientation

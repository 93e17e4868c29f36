"""rosbag2 bags (sqlite3 or MCAP storage), read through the ``rosbags`` library without ROS.

A bag of a simulator run holds ``eps/state`` (sensor_msgs/JointState), ``eps/odom`` and
``eps/description``: the recorded description is the system, the odometry the pose.
Any other motion comes from one topic (``--topic``) of a sensor's own type, read as
:mod:`eps_ros.recordings.sensor` says.

Times are the messages' header stamps.
"""

from __future__ import annotations

import os
from functools import partial
from pathlib import Path

from . import RecordingError, cdr
from .sensor import IMU, JOINT_STATE, SENSOR_TYPES, SensorMessages

STRING = "std_msgs/msg/String"


def is_bag(path):
    """Return True for a rosbag2 folder (metadata.yaml) or a bag's .db3 / .mcap file."""
    return os.path.isfile(os.path.join(path, "metadata.yaml")) or \
        str(path).endswith((".db3", ".mcap"))


def _seconds(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


class BagRecording:
    """The states (and poses, descriptions) of one topic of a bag, streamed."""

    def __init__(self, path, labels=None, topic=None, group=None):
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.typesys import Stores, get_typestore
        self.path, self.labels, self.group = path, labels, group
        self._reader_errors = (AnyReaderError,)
        try:
            self._reader = AnyReader([Path(path)],
                                     default_typestore=get_typestore(Stores.ROS2_KILTED))
            self._reader.open()
        except Exception as exc:     # rosbags raises its own errors and those of sqlite/mcap
            raise RecordingError(f"{path}: not a readable rosbag2 bag ({exc})") from None
        topics = {c.topic: c.msgtype for c in self._reader.connections}
        if topic is None:
            topic = next((t for t in topics if t.split("/")[-2:] == ["eps", "state"]), None)
            if topic is None:
                usable = [t for t, kind in topics.items() if kind in SENSOR_TYPES]
                if len(usable) != 1:
                    raise RecordingError(
                        f"{path}: no eps/state topic; name one with --topic (of a "
                        f"supported type: {', '.join(sorted(usable)) or 'none here'})")
                topic = usable[0]
        elif topic not in topics:
            raise RecordingError(f"{path}: no topic {topic!r}; the bag has "
                                 f"{', '.join(sorted(topics)) or 'none'}")
        self.topic, self.msgtype = topic, topics[topic]
        self._sensor = SensorMessages(self.msgtype, labels, group, f"{path}: {topic}")
        namespace = topic[:-len("eps/state")] if topic.endswith("eps/state") else None
        self._odom = self._description = None
        if namespace is not None:
            self._odom = namespace + "eps/odom" if namespace + "eps/odom" in topics else None
            if namespace + "eps/description" in topics:
                self._description = namespace + "eps/description"
        self.description = self._first_description()

    def _connections(self, *topics):
        return [c for c in self._reader.connections if c.topic in topics]

    def _first_description(self):
        """Return the first recorded eps/description (the system of the run), or None."""
        if self._description is None:
            return None
        import json
        for connection, _, raw in self._reader.messages(self._connections(self._description)):
            return self._document(json.loads, connection, raw)
        return None

    def _document(self, loads, connection, raw):
        text = self._reader.deserialize(raw, connection.msgtype).data
        try:
            return loads(text)
        except ValueError as exc:
            raise RecordingError(f"{self.path}: {connection.topic} is not JSON ({exc})") from None

    def items(self):
        """Yield the bag's descriptions, states and poses in the order they were recorded."""
        import json
        wanted = [t for t in (self.topic, self._odom, self._description) if t is not None]
        first = True
        try:
            for connection, _, raw in self._reader.messages(self._connections(*wanted)):
                if connection.topic == self._description:
                    doc = self._document(json.loads, connection, raw)
                    if not first:
                        yield "description", None, doc
                    first = False
                    continue
                if connection.topic == self._odom:
                    # decoded only if the detector needs it (two per transit)
                    yield "pose", cdr.stamp(raw), partial(self._odom_pose, raw)
                    continue
                if self.msgtype == JOINT_STATE:     # what the monitor needs, where it lies
                    t, names, velocity = cdr.joint_state(raw)
                    yield "state", t, self._sensor.by_name(names, velocity)
                    continue
                if self.msgtype == IMU:
                    sec, nanosec, angular, quaternion = cdr.imu(raw)
                    t = sec + 1e-9 * nanosec
                    yield "state", t, list(angular)
                    pose = None if quaternion is None else self._sensor.attitude(quaternion)
                    if pose is not None:
                        yield "pose", t, pose
                    continue
                msg = self._reader.deserialize(raw, connection.msgtype)
                t = _seconds(msg.header.stamp)
                yield "state", t, self._sensor.omega(msg)
                pose = self._sensor.pose(msg)
                if pose is not None:
                    yield "pose", t, pose
        except RecordingError:
            raise
        except Exception as exc:
            raise RecordingError(f"{self.path}: cannot read {self.topic} ({exc})") from None

    def _odom_pose(self, raw):
        return self._sensor.attitude(cdr.odometry_orientation(raw))

"""Bags (rosbag2 sqlite3 or MCAP, and ROS 1 ``.bag``), read through ``rosbags`` without ROS.

A bag of a simulator run holds ``eps/state`` (sensor_msgs/JointState), ``eps/odom`` and
``eps/description``: the recorded description is the system, the odometry the pose.
Any other motion comes from one topic (``--topic``) of a sensor's own type, read as
:mod:`eps_ros.recordings.sensor` says.  Type names of old bags without ``/msg/``
(``sensor_msgs/Imu``) are read as the full ones.

Times are the messages' header stamps (``clock`` "header"), or the bag's receive
times ("receive").  By default ("auto") the header stamps, unless they do not advance
over the topic's first messages (a driver that leaves them 0): then the receive times,
with a note saying so (:attr:`BagRecording.notes`).
"""

from __future__ import annotations

import os
from functools import partial
from pathlib import Path

from . import RecordingError, cdr
from .sensor import IMU, JOINT_STATE, SENSOR_TYPES, SensorMessages

STRING = "std_msgs/msg/String"


#: How a bag's times are read: header stamps, receive times, or header where they advance.
CLOCKS = ("auto", "header", "receive")
#: The topic's first messages whose header stamps say whether they advance.
STAMP_PEEK = 64


def is_bag(path):
    """Return True for a rosbag2 folder (metadata.yaml), a .db3 / .mcap file or a ROS 1 .bag."""
    return os.path.isfile(os.path.join(path, "metadata.yaml")) or \
        str(path).endswith((".db3", ".mcap")) or \
        (str(path).endswith(".bag") and os.path.isfile(path))


def _seconds(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


def full_type(name):
    """Return a message type's full name: ``pkg/Type`` (a Dashing-era bag's) as ``pkg/msg/Type``."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def _first_line(exc):
    """Return the first line of an error (rosbags may add a whole schema after it)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


class _Bag:
    """A bag's connections and raw messages, and its standard types deserialised.

    rosbags' low-level reader (rosbag2 or ROS 1) with the typestore of the ROS
    distribution, not the bag's own schemas: the monitor reads standard messages only,
    and a bag may carry schemas rosbags cannot parse (rosbag2's service events, which
    Jazzy records with ``--all``), which then do not stop the topics it can read.
    """

    def __init__(self, path, ros1):
        from rosbags.typesys import Stores, get_typestore
        if ros1:
            from rosbags.rosbag1 import Reader
        else:
            from rosbags.rosbag2 import Reader
        self._store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_KILTED)
        self._decode = self._store.deserialize_ros1 if ros1 else self._store.deserialize_cdr
        self._reader = Reader(Path(path))
        self._reader.open()
        self.connections = list(self._reader.connections)

    def messages(self, connections):
        """Yield (connection, log time [ns], raw bytes) of these connections, in log order."""
        if connections:
            yield from self._reader.messages(connections=connections)

    def deserialize(self, raw, msgtype):
        """Return one message of a standard type (its full name)."""
        return self._decode(raw, msgtype)


class BagRecording:
    """The states (and poses, descriptions) of one topic of a bag, streamed."""

    def __init__(self, path, labels=None, topic=None, group=None, clock="auto"):
        if clock not in CLOCKS:
            raise RecordingError(f"the clock of a bag is one of {', '.join(CLOCKS)}; "
                                 f"got {clock!r}")
        self.path, self.labels, self.group = path, labels, group
        self.notes = []     # what the reader decided that a user should hear (once)
        # a ROS 1 bag's messages are ROS 1 serialised: decoded whole, not read in place
        self._ros1 = str(path).endswith(".bag")
        try:
            self._reader = _Bag(path, self._ros1)
        except Exception as exc:     # rosbags raises its own errors and those of sqlite/mcap
            raise RecordingError(f"{path}: not a readable bag ({_first_line(exc)})") from None
        topics = {c.topic: full_type(c.msgtype) for c in self._reader.connections}
        if topic is None:
            topic = next((t for t in topics if t.split("/")[-2:] == ["eps", "state"]), None)
            if topic is None:
                # the sensor topics that hold messages (a bag may list topics it never got)
                counts = {}
                for c in self._reader.connections:
                    counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
                usable = [t for t, kind in topics.items() if kind in SENSOR_TYPES and counts[t]]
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
        self.clock = self._clock(clock)

    def _clock(self, clock):
        """Return "header" or "receive": what the stamps of the topic's first messages allow."""
        if clock == "receive":
            return clock
        stamps = []
        for connection, _, raw in self._reader.messages(self._connections(self.topic)):
            stamps.append(self._stamp(connection, raw))
            if len(stamps) >= STAMP_PEEK:
                break
        if len(stamps) < 2 or max(stamps) > min(stamps):
            return "header"
        stuck = f"the header stamps of {self.topic} do not advance (the first {len(stamps)} " \
            f"are all {stamps[0]!r} s)"
        if clock == "header":
            raise RecordingError(f"{self.path}: {stuck}; read its receive times with "
                                 "--time receive")
        self.notes.append(f"{self.path}: {stuck}: the bag's receive times are its clock")
        return "receive"

    def _stamp(self, connection, raw):
        """Return the header stamp [s] of one raw message of a stamped type."""
        if self._ros1:
            msg = self._reader.deserialize(raw, full_type(connection.msgtype))
            return _seconds(msg.header.stamp)
        return cdr.stamp(raw)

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
        text = self._reader.deserialize(raw, full_type(connection.msgtype)).data
        try:
            return loads(text)
        except ValueError as exc:
            raise RecordingError(f"{self.path}: {connection.topic} is not JSON ({exc})") from None

    def items(self):
        """Yield the bag's descriptions, states and poses in the order they were recorded.

        A sensor's header stamps that stand still for STAMP_PEEK messages in a row (a
        driver's clock stuck after a good start) are refused in one line: every event
        would be at one instant.  (A paused simulator's eps/state repeats its stamp.)
        """
        sensor = self.clock == "header" and not self.topic.endswith("eps/state")
        last, run = None, 0
        for item in self._items():
            if sensor and item[0] == "state":
                run = run + 1 if item[1] == last else 1
                last = item[1]
                if run >= STAMP_PEEK:
                    raise RecordingError(
                        f"{self.path}: the header stamps of {self.topic} stand still at "
                        f"{last!r} s for {run} messages (a stuck clock); read its receive "
                        "times with --time receive")
            yield item

    def _items(self):
        import json
        wanted = [t for t in (self.topic, self._odom, self._description) if t is not None]
        first, receive, raw_cdr = True, self.clock == "receive", not self._ros1
        try:
            for connection, logtime, raw in self._reader.messages(self._connections(*wanted)):
                if connection.topic == self._description:
                    doc = self._document(json.loads, connection, raw)
                    if not first:
                        yield "description", None, doc
                    first = False
                    continue
                received = 1e-9 * logtime           # the clock when receive is set
                if connection.topic == self._odom:
                    # decoded only if the detector needs it (two per transit)
                    yield "pose", received if receive else cdr.stamp(raw), \
                        partial(self._odom_pose, raw)
                    continue
                if self.msgtype == JOINT_STATE and raw_cdr:   # what it needs, where it lies
                    t, names, velocity = cdr.joint_state(raw)
                    yield "state", received if receive else t, self._sensor.by_name(names, velocity)
                    continue
                if self.msgtype == IMU and raw_cdr:
                    sec, nanosec, angular, quaternion = cdr.imu(raw)
                    t = received if receive else sec + 1e-9 * nanosec
                    yield "state", t, list(angular)
                    pose = None if quaternion is None else self._sensor.attitude(quaternion)
                    if pose is not None:
                        yield "pose", t, pose
                    continue
                msg = self._reader.deserialize(raw, full_type(connection.msgtype))
                t = received if receive else _seconds(msg.header.stamp)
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

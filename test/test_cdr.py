"""The CDR fields the monitor reads where they lie, against rclpy's own deserialisation
of the same bytes (random frame names, joint names and array lengths)."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from eps_ros.host.stamps import seconds
from eps_ros.recordings import cdr

names = st.text(alphabet=st.characters(codec="utf-8", exclude_characters="\x00"), max_size=12)
floats = st.floats(allow_nan=False, allow_infinity=False, width=64)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 999_999_999))


def _stamped(msg, stamp, frame):
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame
    return msg


@given(stamps, names, st.lists(names, max_size=6), st.lists(floats, max_size=5),
       st.lists(floats, max_size=7))
def test_a_joint_states_stamp_names_and_velocities(stamp, frame, joints, position, velocity):
    msg = _stamped(JointState(), stamp, frame)
    msg.name, msg.position, msg.velocity = joints, position, velocity
    data = serialize_message(msg)
    back = deserialize_message(data, JointState)
    t, got_names, got_velocity = cdr.joint_state(data)
    assert t == seconds(back.header.stamp)
    assert list(got_names) == list(back.name)
    assert list(got_velocity) == list(back.velocity)


@given(stamps, names, names, st.tuples(floats, floats, floats),
       st.tuples(floats, floats, floats, floats))
def test_an_odometrys_stamp_and_orientation(stamp, frame, child, position, q):
    msg = _stamped(Odometry(), stamp, frame)
    msg.child_frame_id = child
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = position
    o.x, o.y, o.z, o.w = q
    data = serialize_message(msg)
    back = deserialize_message(data, Odometry).pose.pose.orientation
    assert cdr.stamp(data) == seconds(msg.header.stamp)
    assert cdr.odometry_orientation(data) == (back.x, back.y, back.z, back.w)
    assert not any(map(math.isnan, cdr.odometry_orientation(data)))

"""/tf and eps/markers through real DDS, checked against eps/odom and the description.

The transforms must be eps/odom's pose at the same stamps; the markers' paths
must be points of eps/odom's states (the rotation axis R(q) omega / abs(omega) on
SO(3), the blade point O and the centre of mass on E(2)), the fixed markers in
the body frame and the paths in the odometry frame.
"""

import math
import os

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from ros_graph import LATCHED
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from eps_ros.dynamics.group import quat_rotate
from eps_ros.host.stamps import sim_time
from eps_ros.nodes.graph import STREAM
from eps_ros.nodes.markers import PATH_SPACING
from eps_ros.scene import body_box, sleigh_outline

FRAMES = {"frame_id": "world", "child_frame_id": "top"}


def pose_of(odom):
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    return (p.x, p.y, p.z), (q.x, q.y, q.z, q.w)


@pytest.mark.parametrize("system", ["suslov", "chaplygin_sleigh"])
def test_tf_carries_the_pose_of_eps_odom_at_its_stamps(probe, start_simulator, system):
    sim = start_simulator(params={"system": system, **FRAMES})
    odom = probe.listen(Odometry, sim.topic("eps/odom"), STREAM)
    tf = probe.listen(TFMessage, "/tf", 100)
    probe.spin_until(lambda: len(odom) > 50 and len(tf) > 50, what="eps/odom and /tf")
    by_stamp = {sim_time(m): m for m in odom.messages()}
    matched = 0
    for msg in tf.messages():
        assert len(msg.transforms) == 1
        transform = msg.transforms[0]
        assert (transform.header.frame_id, transform.child_frame_id) == ("world", "top")
        mine = by_stamp.get(sim_time(transform))
        if mine is None:
            continue
        t, r = transform.transform.translation, transform.transform.rotation
        assert ((t.x, t.y, t.z), (r.x, r.y, r.z, r.w)) == pose_of(mine)
        matched += 1
    assert matched > 40


def check_path(found, stamps, min_points):
    """Check a marker path against the probe's eps/odom: ``found`` the stamp of each point.

    The path began before the probe listened: from its first named point on, every
    point is a state, in order, PATH_SPACING apart, but for states the probe itself
    missed (the simulator's writer keeps 10 for a reader that falls behind): a point
    it cannot name lies in a hole of its own stream (two of its states more than 1.5
    publishing intervals apart), or after the newest state it has.
    """
    first = next(k for k, t in enumerate(found) if t is not None)
    found = found[first:]
    named = [t for t in found if t is not None]
    assert len(named) > min_points and named == sorted(named), found
    assert min(np.diff(named)) >= PATH_SPACING - 1e-9
    stamps = sorted(stamps)
    interval = float(np.median(np.diff(stamps)))
    holes = {(a, b) for a, b in zip(stamps, stamps[1:]) if b - a > 1.5 * interval}
    for k, t in enumerate(found):
        if t is None:
            before = max(x for x in found[:k] if x is not None)
            after = next((x for x in found[k + 1:] if x is not None), None)
            assert (before, after) in holes or (after is None and before == stamps[-1]), \
                (k, found, stamps)


def test_markers_draw_the_body_in_its_frame_and_the_axis_path_of_eps_odom(probe,
                                                                        start_simulator):
    sim = start_simulator(params={"real_time_factor": 4.0, **FRAMES})
    odom = probe.listen(Odometry, sim.topic("eps/odom"), STREAM)
    markers = probe.listen(MarkerArray, sim.topic("eps/markers"), LATCHED)
    doc = probe.description(sim.namespace)

    def path():
        last = markers.last().markers if len(markers) else []
        return next((m for m in last if m.id == 10), None)

    probe.spin_until(lambda: len(odom) > 120, what="eps/odom")
    seen = len(markers)
    probe.spin_until(lambda: len(markers) > seen and path() is not None,
                     what="the markers after them")
    msg = markers.last()
    body = next(m for m in msg.markers if m.id == 0)
    assert body.type == Marker.CUBE and body.header.frame_id == "top" and body.frame_locked
    half, axes, _ = body_box(doc["inertia"])
    assert [body.scale.x, body.scale.y, body.scale.z] == pytest.approx(2.0 * half)
    o = body.pose.orientation
    for k in range(3):      # the box's edges lie along the principal axes of I
        e = np.zeros(3)
        e[k] = 1.0
        np.testing.assert_allclose(quat_rotate((o.x, o.y, o.z, o.w), e), axes[:, k],
                                   atol=1e-12)
    trail = path()
    assert trail.header.frame_id == "world" and trail.type == Marker.LINE_STRIP
    # each point is the rotation axis of one published state, in the order of the stamps
    axes_of = []
    for m in odom.messages():
        w = m.twist.twist.angular
        x, y, z = quat_rotate(pose_of(m)[1], (w.x, w.y, w.z))
        size = math.sqrt(x * x + y * y + z * z)
        axes_of.append((sim_time(m), np.array([x, y, z]) / size))
    found = []
    for p in trail.points:
        hits = [t for t, a in axes_of if np.max(np.abs(a - [p.x, p.y, p.z])) < 1e-12]
        found.append(hits[0] if hits else None)
    check_path(found, [t for t, _ in axes_of], min_points=50)
    # a late subscriber gets the whole picture (latched)
    late = probe.listen(MarkerArray, sim.topic("eps/markers"), LATCHED)
    probe.spin_until(lambda: len(late) > 0, what="the latched markers")
    assert {m.id for m in late.last().markers} >= {0, 10}
    # a reset starts a new path: the old one is deleted
    count = len(markers)
    assert probe.call(Trigger, sim.topic("eps/reset")).success
    probe.spin_until(lambda: any(m.action == Marker.DELETEALL for msg in
                                 markers.messages()[count:] for m in msg.markers),
                     what="the markers replaced after the reset")


def test_markers_draw_the_sleigh_and_the_paths_of_its_blade_and_centre_of_mass(
        probe, start_simulator):
    sim = start_simulator(params={"system": "chaplygin_sleigh", "real_time_factor": 4.0,
                                  **FRAMES})
    odom = probe.listen(Odometry, sim.topic("eps/odom"), STREAM)
    markers = probe.listen(MarkerArray, sim.topic("eps/markers"), LATCHED)
    doc = probe.description(sim.namespace)
    xi, eta = doc["parameters"]["sleigh.xi"], doc["parameters"]["sleigh.eta"]

    def paths():
        last = markers.last().markers if len(markers) else []
        return {m.id: m for m in last if m.id in (10, 11)}

    probe.spin_until(lambda: len(odom) > 120, what="eps/odom")
    seen = len(markers)
    probe.spin_until(lambda: len(markers) > seen and len(paths()) == 2,
                     what="both paths after them")
    fixed = {m.id: m for m in markers.last().markers if m.id < 10}
    hull, blade = sleigh_outline(xi, eta)
    assert all(m.header.frame_id == "top" for m in fixed.values())
    assert [(p.x, p.y) for p in fixed[0].points] == [tuple(p) for p in hull]
    assert [(p.x, p.y) for p in fixed[1].points] == [tuple(p) for p in blade]
    assert (fixed[2].pose.position.x, fixed[2].pose.position.y) == (xi, eta)
    poses, stamps = {}, {}
    for m in odom.messages():
        (x, y, _), q = pose_of(m)
        yaw = 2.0 * math.atan2(q[2], q[3])
        poses[(x, y)] = (x + math.cos(yaw) * xi - math.sin(yaw) * eta,
                         y + math.sin(yaw) * xi + math.cos(yaw) * eta)
        stamps[(x, y)] = sim_time(m)
    contact, mass = paths()[10], paths()[11]
    assert contact.header.frame_id == mass.header.frame_id == "world"
    check_path([stamps.get((p.x, p.y)) for p in contact.points], sorted(stamps.values()),
               min_points=40)
    for p, c in zip(contact.points, mass.points):
        if (p.x, p.y) in poses:
            assert poses[(p.x, p.y)] == pytest.approx((c.x, c.y), abs=1e-12)


def test_without_tf2_msgs_the_node_says_so_once_and_runs(probe, start_simulator, tmp_path):
    """An import of tf2_msgs that fails (as on a venv without it): one line, no /tf."""
    fake = tmp_path / "tf2_msgs"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('tf2_msgs is not installed here')\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(tmp_path)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    sim = start_simulator(env=env)
    odom = probe.listen(Odometry, sim.topic("eps/odom"), STREAM)
    probe.spin_until(lambda: len(odom) > 20, what="eps/odom without tf2_msgs")
    lines = [line for line in sim.log().splitlines() if "tf2_msgs" in line]
    assert len(lines) == 1 and "no /tf" in lines[0], sim.log()
    assert probe.node.count_publishers("/tf") == 0

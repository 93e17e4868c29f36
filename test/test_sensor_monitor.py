"""The live monitor on a real body's sensor: sensor_msgs/Imu through DDS, the system from
its own parameters, the sensor frame undone; the same events as ``eps-ros monitor`` on the
same samples, key by key."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
from monitor_graph import Watch, events_of
from ros_graph import MonitorProcess
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Imu
from tosses import MOMENTS, cut_short, middle_axis_crossings, required, toss

from eps_ros.cli import main

#: The sensor publishes at its own rate, as an IMU driver does [Hz].
RATE = 100.0


def _params_file(path, sensor):
    """A params file for both nodes: the racquet, and the rotation sensor -> body."""
    q = Rotation.from_matrix(sensor.T).as_quat()
    path.write_text(
        "/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
        f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n"
        f"    sensor:\n      rotation: {[float(x) for x in q]}\n")
    return path


def _imu(t, omega):
    msg = Imu()
    sec = math.floor(t)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, int(round((t - sec) * 1e9))
    msg.header.frame_id = "imu"
    msg.orientation_covariance[0] = -1.0        # REP-145: no orientation estimate
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, omega)
    return msg


def _prime(probe, watch, monitor, publisher, omega, t=-100.0):
    """Publish the state ``omega`` at time ``t`` until the monitor has it; return its count.

    Best effort has no retransmission: what a publisher sends before the monitor's
    side of the match is up is lost, so the toss waits for a state that arrived.  The
    toss starts long after ``t``: its tracking starts afresh (after a gap).
    """
    def arrived():
        publisher.publish(_imu(t, omega))
        status = watch.tracking(monitor)
        return status is not None and int(status["states"]) > 0
    probe.spin_until(arrived, 30, f"a state through the monitor ({monitor.log()})")
    # the count once it stands still: two more reports of the monitor alike
    def reports():
        return [int(v["states"]) for status, v in monitor.statuses(watch.diagnostics)
                if status.name.endswith(": tracking")]
    before = len(reports())
    probe.spin_until(lambda: len(reports()) >= before + 2 and reports()[-1] == reports()[-2],
                     30, "the monitor's count of states to settle")
    return reports()[-1]


@pytest.mark.parametrize("rate", [RATE, 5000.0], ids=["one by one", "in blocks"])
def test_an_imu_topic_is_watched_as_the_params_files_body(tmp_path, probe, start_monitor,
                                                           capsys, rate):
    """Two tosses about the middle axis, published as sensor_msgs/Imu from a sensor 3 degrees
    off the principal axes: the monitor (input.type imu) reports each flip, at the exact
    crossing within one sample, with the events eps-ros monitor gives on the same samples.

    A 100 Hz sensor's messages are tracked one by one as they come; a 5 kHz sensor's in
    blocks (the node's ``sensor_blocks``), with the same events.
    """
    rng = np.random.default_rng(3)
    first = toss(rng, axis=1, rate=rate)
    second = toss(rng, axis=1, rate=rate, sensor=first.sensor)     # one body, one sensor
    params = _params_file(tmp_path / "racquet.yaml", first.sensor)
    # the second toss 10 s after the first: each is a window of its own offline
    samples = [(10.0 * k + t, w) for k, item in enumerate((first, second))
               for t, w in zip(item.t, item.omega)]
    samples = [(math.floor(t) + 1e-9 * round((t - math.floor(t)) * 1e9), w)
               for t, w in samples]
    mon = start_monitor(params_file=params, params={"input.type": "imu",
                                                    "input.topic": "imu/data"})
    watch = Watch(probe, mon.namespace, state=False)
    publisher = probe.node.create_publisher(Imu, mon.topic("imu/data"), 10)
    primed = _prime(probe, watch, mon, publisher, samples[0][1])
    start = time.monotonic()
    for k, (t, w) in enumerate(samples):
        publisher.publish(_imu(t, w))
        # the sensor's own rate (a schedule, not a wait for an outcome)
        time.sleep(max(0.0, start + (k + 1) / rate - time.monotonic()))
    status = watch.wait_monitored(mon, samples[-1][0])
    assert int(status["states"]) == primed + len(samples), status
    assert (int(status["sensor_blocks"]) > 0) == (rate > 2000.0), status
    assert status["system"] == "euler_top" and int(status["ignored_states"]) == 0, status
    # the state that primed the monitor was tracked, and forecast, long before the tosses
    live = [e for e in events_of(watch.events) if e.stamp >= samples[0][0]]

    csv = tmp_path / "imu.csv"
    csv.write_text("t,wx,wy,wz\n" + "".join(
        ",".join(repr(float(x)) for x in (t, *w)) + "\n" for t, w in samples))
    assert main(["monitor", str(csv), "--params-file", str(params), "--json",
                 "--window", ":5", "--window", "5:"]) == 0
    offline = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    for x in offline:
        del x["recording"], x["window"]
    # live, the second toss begins where the first ended: a gap 10 s long, the rest equal
    assert [e.values for e in live if e.kind != "gap"] == offline
    flips = [e.f("crossing_time") for e in live if e.kind == "flip"]
    exact = [10.0 * k + c for k, item in enumerate((first, second))
             for c in middle_axis_crossings(item)]
    must = [10.0 * k + c for k, item in enumerate((first, second))
            for c in required(item, middle_axis_crossings(item))]
    # every flip at an exact crossing within a sample; every crossing the flight shows found
    # within a sample at 100 Hz; at 5 kHz the gyroscope noise (0.03 rad/s against
    # |d omega_2 / dt| of 50-120 rad/s^2 at a crossing: ~0.5 ms) is more than a sample: 10 ms
    near = 1.0 / RATE
    assert len(must) >= 2 and all(min(abs(c - x) for x in exact) < near for c in flips)
    assert all(any(abs(c - x) < near for c in flips) for x in must), (flips, must)


def test_a_sensor_input_without_its_topic_or_with_a_bad_rotation_is_refused(
        tmp_path, monitor_exe, node_logs):
    """input.type imu without input.topic, a topic that is no ROS name ('imu data', '/imu/'),
    and a sensor.rotation that is not a unit quaternion: the node does not start, and says
    in one line what is wrong and what is allowed."""
    cases = [({"input.type": "imu"}, ["input.topic", "/imu/data"]),
             ({"input.type": "imu", "input.topic": "imu", "sensor.rotation": [0.0, 0.0, 0.0, 2.0]},
              ["sensor.rotation", "norm 2", "unit quaternion"]),
             ({"input.type": "gps", "input.topic": "fix"}, ["input.type", "imu", "odometry"]),
             ({"input.type": "imu", "input.topic": "imu data"},
              ["input.topic", "'imu data'", "alphanumerics", "/imu/data"]),
             ({"input.type": "imu", "input.topic": "/imu/"},
              ["input.topic", "'/imu/'", "forward slash", "/imu/data"])]
    for params, words in cases:
        bad = MonitorProcess(monitor_exe, node_logs, params=params)
        assert bad.proc.wait(60) == 1, bad.log()
        log = bad.log()
        assert "cannot start" in log and "Traceback" not in log, log
        assert all(w in log for w in words), (words, log)


def test_a_parameter_change_rebuilds_the_sensors_model(tmp_path, probe, start_monitor):
    """euler_top.inertia set live on a monitor watching a sensor: a new revision of the
    model, whose middle axis is then z; a bad inertia refused with its reason."""
    params = _params_file(tmp_path / "racquet.yaml", np.eye(3))
    mon = start_monitor(params_file=params, params={"input.type": "imu",
                                                    "input.topic": "imu/data"})
    negative = [float(x) for x in np.diag([1.0, 2.0, -3.0]).ravel()]
    result = probe.set_one(mon.node, "euler_top.inertia", negative)
    assert not result.successful and "euler_top.inertia" in result.reason, result.reason
    middle_z = [float(x) for x in np.diag([3.0, 1.0, 2.0]).ravel()]
    assert probe.set_one(mon.node, "euler_top.inertia", middle_z).successful
    watch = Watch(probe, mon.namespace, state=False)
    publisher = probe.node.create_publisher(Imu, mon.topic("imu/data"), 10)
    # about z, the middle axis of 3:1:2, until one state arrived
    _prime(probe, watch, mon, publisher, [0.0, 0.0, 5.0], t=1.0)
    event = watch.wait_events(["unstable_steady"], 1, monitor=mon)[0]
    assert event.values["stability"] == "unstable" and event.f("angle") < 1e-9, event.values
    assert event.hardware_id == "euler_top" and event.stamp == 1.0


def test_a_flip_cut_short_by_silence_is_reported_not_arrived(tmp_path, probe, start_monitor):
    """A toss whose sensor goes silent after a crossing, while the opposite half holds the
    motion: the node's silence gap reports the flip with arrived false, at its crossing
    within a sample, before the gap itself."""
    rng = np.random.default_rng(5)
    item = toss(rng, axis=1)
    crossing = middle_axis_crossings(item)[0]
    end = cut_short(item, crossing)
    assert end is not None
    params = _params_file(tmp_path / "racquet.yaml", item.sensor)
    mon = start_monitor(params_file=params, params={"input.type": "imu",
                                                    "input.topic": "imu/data"})
    watch = Watch(probe, mon.namespace, state=False)
    publisher = probe.node.create_publisher(Imu, mon.topic("imu/data"), 10)
    _prime(probe, watch, mon, publisher, item.omega[0])
    start = time.monotonic()
    samples = [(t, w) for t, w in zip(item.t, item.omega) if t <= end]
    for k, (t, w) in enumerate(samples):
        publisher.publish(_imu(t, w))
        time.sleep(max(0.0, start + (k + 1) / RATE - time.monotonic()))
    # then nothing: after its silence threshold the node reports the gap
    def cut():
        return [e for e in events_of(watch.events) if e.stamp >= samples[0][0] and
                e.kind in ("flip", "gap")]
    probe.spin_until(lambda: len(cut()) >= 2, 60, f"the cut flip and the gap ({mon.log()})")
    flip, gap = cut()[:2]
    assert flip.kind == "flip" and flip.values["arrived"] == "false", flip.values
    assert abs(flip.f("crossing_time") - crossing) < 1.0 / RATE, (flip.values, crossing)
    assert "duration" not in flip.values and gap.kind == "gap"
    assert gap.values["reason"] == "silence", gap.values

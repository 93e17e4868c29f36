"""The simulator node on the default system (Suslov top), through real DDS.

One node process serves the module; each test brings it to a known state with
eps/reset first.  Expected values are computed here from the description the
node publishes (inertia, constraint) and the equations of motion (1.3)-(1.4).
"""

import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from ros_graph import LATCHED, SimulatorProcess
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from eps_ros.host.stamps import nanoseconds, sim_time


@pytest.fixture(scope="module")
def node(simulator_exe, node_logs, ros_context):
    sim = SimulatorProcess(simulator_exe, node_logs)
    yield sim
    rc, _ = sim.stop()
    assert rc == 0, sim.log()


def description(probe, node):
    inbox = probe.listen(String, node.topic("eps/description"), LATCHED)
    probe.spin_until(lambda: len(inbox) > 0, what="eps/description")
    doc = json.loads(inbox.last().data)
    inbox.close()
    return doc


def reset(probe, node):
    """Bring the module's node to a known state: running, at its initial condition."""
    assert probe.call(SetBool, node.topic("eps/pause"), SetBool.Request(data=False)).success
    response = probe.call(Trigger, node.topic("eps/reset"))
    assert response.success, response.message


def next_state(probe, node, after=None):
    """Return the first eps/state message stamped after ``after`` (default: any)."""
    inbox = probe.listen(JointState, node.topic("eps/state"))
    probe.spin_until(lambda: any(after is None or sim_time(m) > after for m in inbox.messages()),
                     what="eps/state")
    msg = [m for m in inbox.messages() if after is None or sim_time(m) > after][0]
    inbox.close()
    return msg


def paused(probe, node):
    """Pause the node; return an Inbox of eps/state whose last message is the paused state.

    The paused revision's ``sim_time`` is the stamp of the last state published:
    the inbox is returned once that state has arrived.
    """
    inbox = probe.listen(JointState, node.topic("eps/state"))
    probe.spin_until(lambda: len(inbox) > 0, what="eps/state")
    before = description(probe, node)["revision"]
    response = probe.call(SetBool, node.topic("eps/pause"), SetBool.Request(data=True))
    assert response.success and response.message.startswith("paused")
    doc = probe.description_after(node.namespace, before, {})
    assert doc["paused"]
    paused_at = nanoseconds(doc["sim_time"])
    probe.spin_until(lambda: any(ns(m) == paused_at for m in inbox.messages()),
                     what=f"the state at the paused time {doc['sim_time']}")
    assert ns(inbox.last()) == paused_at
    return inbox


def ns(msg):
    """Return a message's stamp in integer nanoseconds (exact, unlike float seconds)."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def reports_while_paused(probe, node, count=2):
    """Spin until ``count`` /diagnostics reports say paused (each ~1 s apart)."""
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: sum(v["paused"] == "true" for _, v in node.statuses(diags))
                     >= count, what=f"{count} reports while paused")
    diags.close()


def changed_state(probe, inbox, count):
    """Return the message that follows the first ``count`` of ``inbox``."""
    probe.spin_until(lambda: len(inbox) > count, what="the changed state")
    return inbox.messages()[count]


def suslov_reaction(inertia, a, omega):
    """Return a*lambda from (1.3)-(1.4): I dw/dt = Iw x w + a lambda with a . dw/dt = 0."""
    Iinv_a = np.linalg.solve(inertia, a)
    gyro = np.linalg.solve(inertia, np.cross(inertia @ omega, omega))
    return -a * (a @ gyro) / (a @ Iinv_a)


def test_state_carries_labels_omega_and_the_constraint_reaction(probe, node):
    reset(probe, node)
    doc = description(probe, node)
    inertia, a = np.array(doc["inertia"]), np.array(doc["constraints"][0])
    msg = next_state(probe, node)
    assert list(msg.name) == ["wx", "wy", "wz"] == doc["labels"]
    omega, effort = np.array(msg.velocity), np.array(msg.effort)
    assert omega.shape == effort.shape == (3,) and len(msg.position) == 0
    assert abs(a @ omega) < 1e-12                                 # (a, omega) = 0, eq. 1.6
    np.testing.assert_allclose(0.5 * omega @ inertia @ omega, 1.0, rtol=1e-9)
    np.testing.assert_allclose(effort, suslov_reaction(inertia, a, omega), rtol=1e-9,
                               atol=1e-12)


def test_odom_frames_unit_quaternion_and_body_twist(probe, node):
    odom = probe.listen(Odometry, node.topic("eps/odom"))
    state = probe.listen(JointState, node.topic("eps/state"))
    probe.spin_until(lambda: len(odom) > 20 and len(state) > 20, what="eps/odom")
    by_stamp = {sim_time(m): m for m in state.messages()}
    matched = 0
    for msg in odom.messages():
        assert msg.header.frame_id == "odom" and msg.child_frame_id == "base_link"
        q = msg.pose.pose.orientation
        assert abs(math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2) - 1.0) < 1e-12
        if sim_time(msg) in by_stamp:
            w = msg.twist.twist.angular
            assert [w.x, w.y, w.z] == list(by_stamp[sim_time(msg)].velocity)
            matched += 1
    assert matched > 10


def test_description_matches_eps_ros_analyze(probe, node, tmp_path):
    doc = description(probe, node)
    cli = subprocess.run([sys.executable, "-m", "eps_ros.cli", "analyze", "--json"],
                         capture_output=True, text=True, check=True)
    offline = json.loads(cli.stdout)
    assert set(doc) == set(offline) | {"revision", "recording_id", "recording_started",
                                       "recording_file", "sim_time", "paused", "noise_seed"}
    for key in ("system", "n", "p", "labels", "structure_constants", "inertia", "constraints",
                "dissipation", "index_sum", "euler_characteristic"):
        assert doc[key] == offline[key], key
    for ours, theirs in zip(doc["steady_motions"], offline["steady_motions"], strict=True):
        np.testing.assert_allclose(ours["direction"], theirs["direction"], rtol=1e-12)
        assert ours["asymptotically_stable"] == theirs["asymptotically_stable"]
    assert isinstance(doc["revision"], int) and len(doc["recording_id"]) == 36
    assert doc["parameters"]["publish_rate"] == 100.0


def test_reset_reverse_kick_and_pause(probe, node):
    reset(probe, node)
    w0 = np.array(next_state(probe, node).velocity)
    response = probe.call(Trigger, node.topic("eps/reverse"))
    assert response.success and "reversed" in response.message
    t_rev = sim_time(next_state(probe, node))
    w1 = np.array(next_state(probe, node, after=t_rev).velocity)
    # one tick of the reversed flow away from -w0
    np.testing.assert_allclose(w1, -w0, atol=0.05)

    response = probe.call(Trigger, node.topic("eps/kick"))
    assert response.success and "kicked" in response.message

    # paused: nothing is published (no stamp twice); resumed: time goes on from there
    inbox = paused(probe, node)
    count, frozen = len(inbox), inbox.last()
    reports_while_paused(probe, node)
    assert len(inbox) == count
    asked = time.monotonic()
    response = probe.call(SetBool, node.topic("eps/pause"), SetBool.Request(data=False))
    assert response.success and response.message.startswith("resumed")
    resumed = changed_state(probe, inbox, count)
    # sim time goes on from the frozen state: no more than the wall time since the resume
    # was asked (real_time_factor 1) and a tick, however slow the machine is meanwhile
    arrived = inbox.items[count][0]
    assert 0.0 < sim_time(resumed) - sim_time(frozen) <= arrived - asked + 0.011
    stamps = [sim_time(m) for m in inbox.messages()]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))

    # eps/reset restarts the trajectory, not the clock
    before_reset = sim_time(inbox.last())
    reset(probe, node)
    after = next_state(probe, node, after=before_reset)
    assert sim_time(after) > before_reset
    initial = np.array(description(probe, node)["initial_omega"])
    np.testing.assert_allclose(after.velocity, initial, atol=0.05 * np.linalg.norm(initial))
    inbox.close()


def test_kick_is_reproducible_with_seed_and_has_the_set_magnitude(probe, node):
    deltas = []
    for _ in range(2):
        reset(probe, node)
        inbox = paused(probe, node)
        count, before = len(inbox), inbox.last()
        kick = probe.call(Trigger, node.topic("eps/kick"))
        assert kick.success
        after = changed_state(probe, inbox, count)
        # published once, a nanosecond after the paused state: the kick is a jump
        assert ns(after) == ns(before) + 1
        before = np.array(before.velocity)
        delta = np.array(after.velocity) - before
        inbox.close()
        # default perturbation.magnitude 0.05 relative to |omega|, on the constraint
        np.testing.assert_allclose(np.linalg.norm(delta), 0.05 * np.linalg.norm(before),
                                   rtol=1e-9)
        assert abs(delta[2]) < 1e-12
        deltas.append(delta / np.linalg.norm(delta))
        probe.call(SetBool, node.topic("eps/pause"), SetBool.Request(data=False))
    # the same direction after each reset: the generator is reseeded with `seed`
    np.testing.assert_allclose(deltas[0], deltas[1], rtol=1e-9)


def test_perturb_adds_projected_delta_and_refuses_bad_input(probe, node):
    doc = description(probe, node)
    inertia, a = np.array(doc["inertia"]), np.array(doc["constraints"][0])
    reset(probe, node)
    inbox = paused(probe, node)
    count, before = len(inbox), np.array(inbox.last().velocity)
    pub = probe.node.create_publisher(Float64MultiArray, node.topic("eps/perturb"), 10)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, what="eps/perturb subscriber")
    delta = np.array([0.1, -0.2, 0.3])
    pub.publish(Float64MultiArray(data=delta.tolist()))
    after = np.array(changed_state(probe, inbox, count).velocity)
    # projection in the kinetic metric: the change satisfies the constraint and
    # differs from delta by a multiple of I^-1 a
    change = after - before
    assert abs(a @ change) < 1e-12
    residual = change - delta
    direction = np.linalg.solve(inertia, a)
    np.testing.assert_allclose(np.cross(residual, direction), 0.0, atol=1e-12)

    # a reason is logged once per interval: inf repeats the NaN one and is only counted,
    # the next one's line shows it was handled (one subscription takes them in order)
    for bad, reason in (([1.0, 2.0], "must have n = 3 values"),
                        ([float("nan"), 0.0, 0.0], "NaN or inf"),
                        ([float("inf"), 0.0, 0.0], None),
                        ([2e6, 0.0, 0.0], "<= 1e+06 rad/s")):
        seen = node.log().count(reason) if reason else 0
        pub.publish(Float64MultiArray(data=bad))
        if reason is None:
            continue
        probe.spin_until(lambda r=reason, k=seen: node.log().count(r) > k,
                         what=f"refusal '{reason}'")
    # a zero perturbation is taken and shown once: the state it shows is the one before
    # the refused ones, and it is the only state published since
    count = len(inbox)
    pub.publish(Float64MultiArray(data=[0.0, 0.0, 0.0]))
    probe.spin_until(lambda: len(inbox) > count, what="the state after a zero perturbation")
    assert len(inbox) == count + 1
    np.testing.assert_array_equal(inbox.last().velocity, after)   # nothing changed
    inbox.close()
    probe.node.destroy_publisher(pub)
    assert probe.call(SetBool, node.topic("eps/pause"), SetBool.Request(data=False)).success


REFUSED = [
    ("suslov.inertia", [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0], "positive definite"),
    ("suslov.inertia", [1.0, 2.0, 3.0], "9 values"),
    ("suslov.inertia", [1.0, 0.0, 0.0, 0.0, float("nan"), 0.0, 0.0, 0.0, 1.0], "NaN"),
    ("suslov.constraint", [0.0, 0.0, 0.0], "nonzero"),
    ("integration.dt", 0.0, "integration.dt out of range Min: 1e-06, Max: 0.1, value: 0.0"),
    ("integration.dt", 0.1000001, "0.1000001"),                  # the value as given
    ("integration.method", "euler", "allowed: gauss4, gauss6, rk4, rk8"),
    ("system", "pendulum", "allowed: suslov, chaplygin_sleigh"),
    ("sleigh.mass", -1.0, "sleigh.mass out of range"),          # checked though not active
    ("sleigh.mass", 1e308, "sleigh.mass out of range"),
    ("suslov.inertia", [1e308, 0.0, 0.0, 0.0, 1e308, 0.0, 0.0, 0.0, 1e308], "<= 1e+12"),
    ("euler_top.inertia", [1e308] * 9, "<= 1e+12"),              # not active either
    ("suslov_son.n", 9, "9"),
    ("initial.omega", [1.0, 0.0], "initial.omega must have n = 3 values"),
    ("initial.omega", [1e300, 0.0, 0.0], "<= 1e+06 rad/s"),
    ("publish_rate", 0.0, "publish_rate out of range"),
    ("publish_clock", True, "read-only"),
    ("suslov.constraint", "up", "type"),
    ("custom.file", "/nonexistent/system.yaml", "/nonexistent/system.yaml"),
]


@pytest.mark.parametrize("name,value,reason", REFUSED,
                         ids=[f"{n}={v}" for n, v, _ in REFUSED])
def test_bad_parameter_is_refused_with_reason_and_state_kept(probe, node, name, value, reason):
    reset(probe, node)
    before = description(probe, node)
    state = next_state(probe, node)
    result = probe.set_one(node.node, name, value)
    assert not result.successful
    assert reason in result.reason, result.reason
    after = description(probe, node)
    assert after["revision"] == before["revision"]
    assert after["parameters"] == before["parameters"]
    # still running the same system, time still advancing
    later = next_state(probe, node, after=sim_time(state))
    assert list(later.name) == list(state.name)


def test_live_constraint_change_projects_the_state_in_the_kinetic_metric(probe, node):
    before = description(probe, node)
    reset(probe, node)
    started = description(probe, node)["trajectory_start"]
    next_state(probe, node, after=started + 0.6)       # away from the start
    # paused, the state the change starts from is the one last published
    inbox = paused(probe, node)
    count, frozen = len(inbox), inbox.last()
    w_old = np.array(frozen.velocity)
    a_new = np.array([0.0, 0.6, 0.8])
    paused_revision = description(probe, node)["revision"]
    result = probe.set_one(node.node, "suslov.constraint", a_new.tolist())
    assert result.successful, result.reason
    doc = probe.description_after(node.namespace, paused_revision,
                                  {"suslov.constraint": a_new.tolist()})
    assert doc["revision"] > before["revision"]
    np.testing.assert_allclose(doc["constraints"][0], a_new)
    changed = changed_state(probe, inbox, count)
    assert ns(changed) == ns(frozen) + 1        # not restarted: a nanosecond after pausing
    # the impulse an ideal constraint exerts: the I-orthogonal projection onto a.w = 0
    Iinv_a = np.linalg.solve(np.array(doc["inertia"]), a_new)
    expected = w_old - Iinv_a * (a_new @ w_old) / (a_new @ Iinv_a)
    w = np.array(changed.velocity)
    np.testing.assert_allclose(w, expected, rtol=1e-12, atol=1e-12)
    assert abs(a_new @ w) < 1e-12
    assert "state kept, energy" in node.log()
    response = probe.call(SetBool, node.topic("eps/pause"), SetBool.Request(data=False))
    assert response.success
    assert sim_time(changed_state(probe, inbox, count + 1)) > sim_time(frozen)
    inbox.close()
    assert probe.set_one(node.node, "suslov.constraint", [0.0, 0.0, 1.0]).successful


def test_method_and_dt_change_live(probe, node):
    for method, dt in (("gauss6", 0.002), ("rk4", 0.0005), ("rk8", 0.05), ("gauss4", 0.01)):
        results = probe.set_parameters(node.node, {"integration.method": method,
                                                   "integration.dt": dt})
        assert all(r.successful for r in results), [r.reason for r in results]
        doc = description(probe, node)
        assert (doc["method"], doc["dt"]) == (method, dt)


def receive_for(probe, inbox, seconds, settle=10):
    """Fill ``inbox`` afresh with states whose arrivals span ``seconds`` of wall time.

    The first ``settle`` arrivals after the call are let go: they may predate a
    change just set (a rate is measured over a window of wall time, so the window
    is the measurement; it ends on the arrivals, not on a clock alone).
    """
    start = len(inbox)
    probe.spin_until(lambda: len(inbox) >= start + settle, what=f"{settle} states")
    inbox.clear()
    probe.spin_until(lambda: len(inbox) >= 2 and
                     inbox.items[-1][0] - inbox.items[0][0] >= seconds,
                     timeout=seconds + 15.0, what=f"states over {seconds} s")


@pytest.mark.realtime
@pytest.mark.parametrize("factor", [1.0, 3.0])
def test_sim_time_follows_wall_time_times_real_time_factor(probe, node, factor):
    assert probe.set_one(node.node, "real_time_factor", factor).successful
    inbox = probe.listen(JointState, node.topic("eps/state"))
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    receive_for(probe, inbox, 4.0)
    # delivery only delays an arrival: the message with the least (arrival - stamp/factor)
    # in the first and the last second is the one delivered fastest, so a stall of the
    # machine in either second does not count as sim time running slow
    items = inbox.items
    w_first, w_last = items[0][0] + 1.0, items[-1][0] - 1.0
    w0, m0 = min((i for i in items if i[0] < w_first), key=lambda i: i[0] - sim_time(i[1]) / factor)
    w1, m1 = min((i for i in items if i[0] > w_last), key=lambda i: i[0] - sim_time(i[1]) / factor)
    # a stall of this machine (50-200 ms happen here) is caught up only 4 ticks' worth, by
    # design: the sim time given up so is on /diagnostics and is added back here
    lost = [float(v["lost_sim_time"]) for t, m in diags.items for s in m.status
            if s.name.startswith(node.status_name) and w0 - 1.0 <= t <= w1 + 1.0
            for v in [{kv.key: kv.value for kv in s.values}]]
    achieved = (sim_time(m1) - sim_time(m0) + (lost[-1] - lost[0])) / (w1 - w0)
    assert abs(achieved / factor - 1.0) < 0.02, (achieved, lost)
    inbox.close()
    diags.close()
    assert probe.set_one(node.node, "real_time_factor", 1.0).successful


@pytest.mark.realtime
def test_diagnostics_report_health_about_once_a_second(probe, node):
    inbox = probe.listen(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: len([m for m in inbox.messages()
                                  if m.status[0].name.startswith(node.status_name)]) >= 3,
                     what="3 diagnostics")
    mine = [(t, m.status[0]) for t, m in inbox.items
            if m.status[0].name.startswith(node.status_name)]
    ours = [status for _, status in mine]
    # two intervals between arrivals (the subscription's discovery is not part of them)
    assert 1.5 < mine[2][0] - mine[0][0] < 5.0
    values = {kv.key: kv.value for kv in ours[-1].values}
    for key in ("energy", "energy_drift", "sim_time", "real_time_factor", "overruns",
                "method", "dt"):
        assert key in values, key
    assert ours[-1].level == b"\x00" and ours[-1].hardware_id == "suslov"
    assert abs(float(values["energy_drift"])) < 1e-12
    # the achieved factor is the sim time advanced over the report's own wall window (a
    # window after a stall of this machine catches up: test_sim_time_follows_wall_time...
    # measures the rate itself); here, it must be what the two reports' numbers say
    for before, after in zip(ours, ours[1:]):
        v0, v1 = ({kv.key: kv.value for kv in s.values} for s in (before, after))
        advanced = float(v1["sim_time"]) - float(v0["sim_time"])
        assert float(v1["real_time_factor"]) * float(v1["window"]) == pytest.approx(
            advanced, rel=1e-9, abs=1e-9)
        assert 0.2 < float(v1["window"]) < 5.0


@pytest.mark.realtime
def test_publish_rate_changes_live(probe, node):
    """The new rate is the node's schedule at once: ``rate`` states per second of sim time.

    Counted on the stamps, not on a wall clock the machine's load can slow: a node
    starved of its core publishes late, and the few ticks it gives up (overruns) are
    within the 10 %; 250 and 100 Hz are told apart by far (how closely
    sim time keeps to wall time, a stall's sim time given up included, is
    test_sim_time_follows_wall_time_times_real_time_factor's).
    """
    inbox = probe.listen(JointState, node.topic("eps/state"))
    for rate in (250.0, 100.0):
        assert probe.set_one(node.node, "publish_rate", rate).successful
        receive_for(probe, inbox, 2.0)
        stamps = [ns(m) for m in inbox.messages()]
        per_sim_second = (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-9)
        assert abs(per_sim_second / rate - 1.0) < 0.1, (rate, per_sim_second)
    inbox.close()


def test_parameters_are_declared_with_descriptors(probe, node):
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters

    from eps_ros.host.parameter_policy import SIMULATOR_PARAMETERS
    names = probe.call(ListParameters, f"{node.node}/list_parameters").result.names
    assert {p.name for p in SIMULATOR_PARAMETERS} <= set(names)
    # every declared parameter has a value (ros2 param dump, GUIs), the empty arrays too
    values = probe.call(GetParameters, f"{node.node}/get_parameters",
                        GetParameters.Request(names=list(names))).values
    assert len(values) == len(names) and all(v.type != 0 for v in values)
    by_name = dict(zip(names, values))
    assert by_name["initial.omega"].type == 8 and list(by_name["initial.omega"]
                                                       .double_array_value) == []
    request = DescribeParameters.Request(names=["integration.dt", "publish_clock",
                                                "suslov_son.n", "initial.omega"])
    dt, clock, son_n, omega0 = probe.call(DescribeParameters,
                                          f"{node.node}/describe_parameters",
                                          request).descriptors
    assert "integration step" in dt.description and not dt.read_only
    assert (dt.floating_point_range[0].from_value, dt.floating_point_range[0].to_value) == \
        (1e-6, 0.1)
    assert clock.read_only
    assert (son_n.integer_range[0].from_value, son_n.integer_range[0].to_value) == (3, 8)
    assert omega0.type == 8 and "projected onto the constraints" in omega0.description


def test_while_paused_each_change_is_one_state_with_a_stamp_of_its_own(probe, node):
    reset(probe, node)
    inbox = paused(probe, node)
    count, paused_at = len(inbox), ns(inbox.last())
    pub = probe.node.create_publisher(Float64MultiArray, node.topic("eps/perturb"), 10)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, what="eps/perturb subscriber")
    actions = [lambda: probe.call(Trigger, node.topic("eps/reverse")),
               lambda: probe.call(Trigger, node.topic("eps/kick")),
               lambda: probe.call(Trigger, node.topic("eps/reset")),
               lambda: pub.publish(Float64MultiArray(data=[0.01, 0.0, 0.0]))]
    for k, act in enumerate(actions):
        act()
        probe.spin_until(lambda k=k: len(inbox) > count + k, what=f"the state of change {k}")
    reports_while_paused(probe, node)
    assert len(inbox) == count + 4                          # one state per change, no more
    stamps = [ns(m) for m in inbox.messages()[count:]]
    assert stamps == [paused_at + 1, paused_at + 2, paused_at + 3, paused_at + 4]
    states = [tuple(m.velocity) for m in inbox.messages()[count - 1:]]
    assert len(set(states)) == len(states)                  # every one a different state
    probe.node.destroy_publisher(pub)
    inbox.close()
    assert probe.call(SetBool, node.topic("eps/pause"), SetBool.Request(data=False)).success


@pytest.mark.realtime
def test_a_burst_of_system_switches_never_stops_the_state_stream(probe, node):
    """120 pipelined switches: all answered, and the node never stalls the way it did.

    The node's own account: a tick more than 4 periods late is an overrun and gives up
    sim time (/diagnostics ``overruns``, ``lost_sim_time``).  Before: 22 overruns and
    2.17 s of sim time lost in one burst (the builds ran on the loop).  The baseline is
    the same node answering a burst of 120 requests that change nothing, just before:
    what the machine's load costs any burst of requests (beside two busy processes, 6
    overruns a burst here) is in both.
    """
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    reset(probe, node)
    diags = probe.listen(DiagnosticArray, "/diagnostics")

    def report(after):
        probe.spin_until(lambda: len(node.statuses(diags)) > after, what="a health report")
        values = node.statuses(diags)[-1][1]
        return len(node.statuses(diags)), int(values["overruns"]), float(
            values["lost_sim_time"])

    client = probe.node.create_client(SetParameters, f"{node.node}/set_parameters",
                                      qos_profile=QoSProfile(
                                          depth=200, reliability=ReliabilityPolicy.RELIABLE))
    probe.spin_until(client.service_is_ready, what="set_parameters")

    def burst(name, values):
        """Return (overruns, lost sim time) over the reports around 120 set requests."""
        n0, overruns0, lost0 = report(len(node.statuses(diags)))
        futures = [client.call_async(SetParameters.Request(parameters=[ParameterMsg(
            name=name, value=Parameter(name, value=v).get_parameter_value())]))
            for v in values]
        probe.spin_until(lambda: all(f.done() for f in futures), timeout=60,
                         what="120 answers")
        assert all(f.result().results[0].successful for f in futures)
        if name == "system":
            last = probe.description_after(node.namespace, -1, {"system": values[-1]})
            assert last["system"] == values[-1]
        n1, _, _ = report(n0 + 1)
        n2, overruns2, lost2 = report(n1 + 1)             # covers the burst and its switch
        return overruns2 - overruns0, lost2 - lost0

    # a stall of the VM itself (50-150 ms, now and then) can fall into one burst's window;
    # one that the switches cause comes every time: a burst over the bound is run once more
    switches = ["chaplygin_sleigh", "euler_top", "caratheodory_sleigh", "suslov"] * 30
    for _ in range(2):
        base_overruns, base_lost = burst("publish_rate", [100.0] * 120)
        overruns, lost = burst("system", switches)
        if overruns <= base_overruns + 4 and lost <= base_lost + 0.1:
            break
    # a twentieth of the sim time and a fifth of the overruns the blocking builds cost
    assert overruns <= base_overruns + 4, (overruns, base_overruns)
    assert lost <= base_lost + 0.1, (lost, base_lost)
    probe.node.destroy_client(client)
    diags.close()

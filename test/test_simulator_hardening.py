"""The simulator node against a hostile or careless user, through its real ROS interfaces.

Each class of crash and stall found by trying (huge values, files that are not
YAML or are built to be expensive, rclpy's own parameters, wrong-typed start
values, rates that stall, work that cannot run in real time, floods of
requests and bad messages, signals, a second node of the same name) is tried
once here against a real node over DDS.  The many-values side of the same
rules runs without ROS in test_parameter_policy.py.
"""

import math
import signal
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_graph import PROMPT_EXIT
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from eps_ros.dynamics.bounded_yaml import MAX_BYTES
from eps_ros.dynamics.errors import ModelError
from eps_ros.host.stamps import sim_time
from eps_ros.params_file import check_params_file


def running(probe, sim, count=25):
    """Assert the node is alive and eps/state flows: ``count`` new states, however slow.

    Return the wall seconds they took (a rate to compare with a baseline of the same test).
    """
    state = probe.listen(JointState, sim.topic("eps/state"))
    probe.spin_until(lambda: len(state) > 0, what="eps/state")
    state.clear()
    t0 = time.monotonic()
    probe.spin_until(lambda: len(state) >= count, what=f"{count} states")
    seconds = time.monotonic() - t0
    stamps = [sim_time(m) for m in state.messages()]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert sim.proc.poll() is None
    state.close()
    return seconds


def test_refused_files_and_values_leave_the_node_running(probe, start_simulator, tmp_path):
    sim = start_simulator()
    sim.description(probe)
    files = {
        "not_utf8.yaml": b"name: \xff\xfe\n",
        "deep.yaml": b"[" * 20000 + b"]" * 20000,
        "big.yaml": b"# " + b"x" * (3 * 1024 * 1024) + b"\n",
        "aliases.yaml": b"a: &a [1,1,1,1,1,1,1,1,1]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n"
                        b"c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n"
                        b"e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\nname: [*e,*e,*e,*e,*e,*e,*e,*e]\n",
    }
    reasons = {"not_utf8.yaml": "not UTF-8", "deep.yaml": "nested more than",
               "big.yaml": f"at most {MAX_BYTES} are read", "aliases.yaml": "stands for more"}
    for name, payload in files.items():
        path = tmp_path / name
        path.write_bytes(payload)
        result = probe.set_parameters(sim.node, {"custom.file": str(path), "system": "custom"})
        assert not result[0].successful and reasons[name] in result[0].reason, result[0].reason
    # that each is refused without blocking is test_parameter_policy.py's, in process;
    # here: answered with the reason, and the node goes on
    # values for a system that is not running are refused when set, not at the switch
    for name, value in (("sleigh.inertia", 1e308), ("sleigh.mass", 1e308),
                        ("euler_top.inertia", [1e308] * 9)):
        assert not probe.set_one(sim.node, name, value).successful
    assert probe.set_one(sim.node, "system", "chaplygin_sleigh").successful
    assert sim.description(probe, revision=1)["system"] == "chaplygin_sleigh"
    # rclpy's own parameter: accepted, and the node goes on
    assert probe.set_one(sim.node, "use_sim_time", True).successful
    running(probe, sim)
    assert "Traceback" not in sim.log()


# the node's own type checks, and one refusal of the host's rules (the rest of those are
# test_simulation_host's, in process: test_a_bad_start_value_is_refused_by_the_host)
@pytest.mark.parametrize("params,expected", [
    ({"publish_rate": 0.0}, "publish_rate must be in [0.1, 2000]; got 0.0"),
    ({"publish_rate": "fast"}, "publish_rate must be a double; got a string ('fast')"),
    ({"seed": 1.5}, "seed must be an integer; got a double (1.5)"),
])
def test_a_bad_start_value_is_one_line_and_exit_1(start_simulator, params, expected):
    sim = start_simulator(params=params)
    assert sim.proc.wait(30) == 1
    log = sim.log()
    assert "cannot start" in log and expected in log and "Traceback" not in log, log
    assert len(log.strip().splitlines()) == 1, log


def test_a_bad_params_file_is_one_line_and_exit_1(start_simulator, tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("/**:\n  ros__parameters:\n    publish_rate: 0.0\n")
    sim = start_simulator(params_file=path)
    assert sim.proc.wait(30) == 1
    log = sim.log()
    assert "cannot start" in log and "publish_rate" in log and "Traceback" not in log, log


def test_an_integer_where_a_double_is_declared_is_taken(probe, start_simulator):
    sim = start_simulator(params={"publish_rate": 100, "real_time_factor": 2})
    sim.description(probe)
    assert probe.get(sim.node, "publish_rate", "real_time_factor") == [100.0, 2.0]
    result = probe.set_one(sim.node, "publish_rate", 200)      # ros2 param set ... 200
    assert result.successful, result.reason
    assert probe.get(sim.node, "publish_rate") == [200.0]
    running(probe, sim)


@pytest.mark.realtime
def test_a_rate_change_takes_effect_at_once(probe, start_simulator):
    sim = start_simulator()
    sim.description(probe)
    assert not probe.set_one(sim.node, "publish_rate", 1e-9).successful
    state = probe.listen(JointState, sim.topic("eps/state"))    # matched before the clock runs
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    slow = time.monotonic()             # before the change: the 10 s wait starts after it
    assert probe.set_one(sim.node, "publish_rate", 0.1).successful
    # a health report after the change: the loop is in its 10 s wait, and it answers
    reports = len(sim.statuses(diags))
    probe.spin_until(lambda: len(sim.statuses(diags)) > reports, what="a report at 0.1 Hz")
    before = len(state)
    assert probe.set_one(sim.node, "publish_rate", 100.0).successful
    probe.spin_until(lambda: len(state) > before + 10, what="eps/state at 100 Hz again")
    # causal, not a speed bound: a loop that finished its 10 s wait at 0.1 Hz first could
    # not have published a state before that wait, begun after ``slow``, was over
    assert time.monotonic() - slow < 1.0 / 0.1


def test_work_that_cannot_run_in_real_time_is_refused_or_degrades_visibly(probe,
                                                                          start_simulator):
    sim = start_simulator(params={"system": "suslov_son", "suslov_son.n": 6})
    sim.description(probe)
    baseline = running(probe, sim, count=50)       # 50 states at 100 Hz, on this machine now
    result = probe.set_parameters(sim.node, {"integration.dt": 1e-4, "real_time_factor": 100.0})
    assert result[0].successful and not result[1].successful
    assert "steps per wall second" in result[1].reason
    assert not probe.set_one(sim.node, "integration.dt", 1e-7).successful
    # the most the rules allow, 2e5 steps per wall second, of so(6) work (~60 us a step
    # here): ~12 core-seconds per second, more than any laptop has by far
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    assert probe.set_one(sim.node, "real_time_factor", 20.0).successful

    # a WARN about the new target: on a loaded machine a report from before the change
    # can warn too ("running at 0.938 x real time instead of 1")
    def warned():
        return [(s, v) for s, v in sim.statuses(diags)
                if s.level == b"\x01" and "x real time instead of 20" in s.message]

    probe.spin_until(warned, timeout=20, what="WARN with the achieved factor")
    status, values = warned()[-1]
    assert float(values["real_time_factor"]) < 0.95 * 20.0
    # the state still comes at its rate: overloaded integration does not slow publishing
    # by more than the machine's own noise (a generous factor of the baseline)
    assert running(probe, sim, count=50) < 3.0 * baseline + 0.5


@pytest.mark.realtime
def test_every_service_request_is_answered_under_a_hammer(probe, start_simulator):
    """5 clients, 6 bursts of 100 concurrent requests each: 3000 requests, 3000 answers."""
    sim = start_simulator()
    sim.description(probe)
    node = rclpy.create_node(f"hammer_{time.monotonic_ns()}")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    kinds = [(Trigger, "eps/reverse"), (Trigger, "eps/kick"), (Trigger, "eps/reverse"),
             (SetBool, "eps/pause"), (Trigger, "eps/reverse")]
    # a client with 100 requests in flight needs a response queue that deep (rclpy's
    # default keeps 10): the node's own request queue is 1000 deep
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    clients = [(node.create_client(kind, sim.topic(name), qos_profile=deep), kind)
               for kind, name in kinds]
    for client, _ in clients:
        assert client.wait_for_service(10.0)
    answered, futures = 0, []
    t0 = time.monotonic()
    for _ in range(6):
        burst = [client.call_async(kind.Request()) for client, kind in clients
                 for _ in range(100)]
        futures += burst
        end = time.monotonic() + 30
        while not all(f.done() for f in burst) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            probe.spin(0.0)             # a poll (no wait): the probe takes what arrived
        answered += sum(f.done() for f in burst)
    elapsed = time.monotonic() - t0
    executor.remove_node(node)
    node.destroy_node()
    assert answered == 3000
    assert probe.call(SetBool, sim.topic("eps/pause"), SetBool.Request(data=False)).success
    # the next report after the hammer: every one sent while it lasted has arrived
    reports = len(sim.statuses(diags))
    probe.spin_until(lambda: len(sim.statuses(diags)) > reports, what="a report after")
    # health messages kept coming while the requests were served
    ours = sim.statuses(diags)
    assert len(ours) >= elapsed * 0.5, (len(ours), elapsed)
    running(probe, sim)


def test_a_flood_of_bad_perturbations_is_logged_once_per_interval(probe, start_simulator):
    sim = start_simulator()
    sim.description(probe)
    pub = probe.node.create_publisher(Float64MultiArray, sim.topic("eps/perturb"), 1000)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, what="eps/perturb subscriber")
    bad = Float64MultiArray(data=[1.0, 2.0])
    good = Float64MultiArray(data=[0.0, 1e-4, 0.0])
    end = time.monotonic() + 3.0
    sent = 0
    while time.monotonic() < end or sent <= 3000:       # 3 s, and 3000 however slow
        for k in range(20):
            pub.publish(bad if k % 3 == 0 else good)
            sent += 1
        probe.spin(0.01)                # paces the sender; the loop ends on count and time
    # one subscription takes them in order: a refusal of another kind comes after the flood
    pub.publish(Float64MultiArray(data=[math.nan, 0.0, 0.0]))
    probe.spin_until(lambda: "NaN or inf" in sim.log(), what="the refusal after the flood")
    refusals = sim.log().count("eps/perturb refused: perturbation must have")
    assert sent > 3000 and 1 <= refusals <= 2, (sent, refusals)
    running(probe, sim)


def test_two_nodes_of_one_name_are_warned_about(probe, start_simulator):
    first = start_simulator()
    second = start_simulator(namespace=first.namespace)
    first.description(probe)
    probe.spin_until(lambda: "another node named" in first.log() + second.log(), timeout=15,
                     what="the warning about the name")


def test_sighup_ends_the_node_cleanly(probe, start_simulator):
    sim = start_simulator()
    sim.description(probe)
    rc, seconds = sim.stop(signal.SIGHUP)
    assert rc == 0 and seconds < PROMPT_EXIT and "Traceback" not in sim.log()


@pytest.mark.realtime
def test_a_system_switch_never_stops_the_state_stream(probe, start_simulator):
    sim = start_simulator()
    sim.description(probe)
    state = probe.listen(JointState, sim.topic("eps/state"))
    probe.spin_until(lambda: len(state) > 0, what="eps/state")
    result = probe.set_parameters(sim.node, {"suslov_son.n": 8, "system": "suslov_son"})
    assert all(r.successful for r in result)
    doc = sim.description(probe, revision=2)
    assert doc["n"] == 28
    arrivals = [t for t, _ in state.items]
    # the old system went on while the new one's steady motions were searched
    assert np.diff(arrivals).max() < 0.5, np.diff(arrivals).max()
    stamps = [sim_time(m) for m in state.messages()]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))


def test_kicks_of_ten_times_omega_keep_the_top_running(probe, start_simulator):
    """Before: the 5th eps/kick at perturbation.magnitude 10 (|omega| ~ 9e3) halted the node."""
    sim = start_simulator(params={"perturbation.magnitude": 10.0})
    sim.description(probe)
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    state = probe.listen(JointState, sim.topic("eps/state"))
    for k in range(6):
        answer = probe.call(Trigger, sim.topic("eps/kick"))
        assert answer.success, (k, answer.message)
        count = len(state)
        probe.spin_until(lambda c=count: len(state) > c + 5, what=f"states after kick {k}")
    reports = len(sim.statuses(diags))
    probe.spin_until(lambda: len(sim.statuses(diags)) >= reports + 2, what="2 more reports")
    status, values = sim.statuses(diags)[-1]
    assert values["halted"] == "false" and status.level != b"\x02", status.message
    assert all(math.isfinite(v) for v in state.last().velocity)
    assert max(abs(v) for v in state.last().velocity) > 1e3


PARAMS_FILES = [(None, "cannot be read"), (b"{[}: not yaml\n  - x: [\n", "not valid YAML"),
                (b"- 1\n- 2\n", "a YAML list"), (b"\xff\xfe\n", "not UTF-8")]


@pytest.mark.parametrize("content,reason", PARAMS_FILES,
                         ids=["missing", "not_yaml", "a_list", "not_utf8"])
def test_a_params_file_rcl_cannot_read_is_refused_with_its_reason(tmp_path, content, reason):
    """What the nodes check before rcl reads their --params-file (rcl ends in a traceback)."""
    path = tmp_path / "params.yaml"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ModelError, match=reason) as refused:
        check_params_file(str(path))
    assert str(path) in str(refused.value)


def test_a_params_file_rcl_cannot_read_is_one_line_and_exit_1(start_simulator, tmp_path):
    content, reason = PARAMS_FILES[1]
    path = tmp_path / "params.yaml"
    path.write_bytes(content)
    sim = start_simulator(params_file=path)
    assert sim.proc.wait(30) == 1
    log = sim.log()
    assert "cannot start: --params-file" in log and str(path) in log and reason in log, log
    assert "Traceback" not in log and len(log.strip().splitlines()) == 1, log

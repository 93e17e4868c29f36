"""The simulator node across systems: configs, switching, physics seen on ROS, exit, faults."""

import math
import signal
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from ros_graph import PROMPT_EXIT
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from eps_ros.dynamics.catalog import SYSTEMS
from eps_ros.host.stamps import sim_time
from eps_ros.nodes.graph import STREAM

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("system", SYSTEMS)
def test_every_config_loads_with_params_file(probe, start_simulator, system, tmp_path):
    # run elsewhere than the repository: custom.file resolves under share/eps_ros
    sim = start_simulator(params_file=REPO / "config" / f"{system}.yaml", cwd=tmp_path)
    doc = sim.description(probe)
    assert doc["system"] == system
    state = probe.listen(JointState, sim.topic("eps/state"))
    probe.spin_until(lambda: len(state) > 3, what="eps/state")
    assert list(state.last().name) == doc["labels"]
    assert len(state.last().velocity) == doc["n"]


def test_live_system_switch_restarts_from_that_systems_start(probe, start_simulator):
    sim = start_simulator()
    sim.description(probe)
    result = probe.set_one(sim.node, "system", "chaplygin_sleigh")
    assert result.successful, result.reason
    doc = sim.description(probe, revision=1)
    assert doc["system"] == "chaplygin_sleigh" and doc["labels"] == ["u", "v", "omega"]
    state = probe.listen(JointState, sim.topic("eps/state"))
    probe.spin_until(lambda: len(state) > 0 and list(state.last().name) == doc["labels"],
                     what="sleigh state")
    msg = state.last()
    assert abs(msg.velocity[1]) < 1e-12                              # the blade: v = 0
    np.testing.assert_allclose(msg.velocity, doc["initial_omega"], atol=0.2)
    # a system with another dimension
    values = {"system": "suslov_son", "suslov_son.n": 5}
    result = probe.set_parameters(sim.node, values)
    assert all(r.successful for r in result), [r.reason for r in result]
    doc = probe.description_after(sim.namespace, doc["revision"], values)
    assert doc["n"] == 10 and doc["p"] == 4


def test_sleigh_total_turn_seen_on_odom_is_pi_A(probe, start_simulator):
    m, J0, xi = 1.0, 0.3, 0.4
    sim = start_simulator(params={
        "system": "chaplygin_sleigh", "sleigh.mass": m, "sleigh.inertia": J0, "sleigh.xi": xi,
        # on the unstable half-line xi*u < 0, a tiny turning rate starts the reversal
        "initial.omega": [-1.0, 0.0, 1e-9], "integration.dt": 0.01,
        "real_time_factor": 25.0})
    # every message is needed (the yaw is unwrapped across them): the stream's own depth,
    # not the probe's default 10, which a loaded machine overflows
    odom = probe.listen(Odometry, sim.topic("eps/odom"), STREAM)
    # at 25x real time the start is over before discovery: restart once we listen
    probe.spin_until(lambda: len(odom) > 0, what="eps/odom")
    reset = probe.call(Trigger, sim.topic("eps/reset"))
    assert reset.success
    t0 = float(reset.message.rsplit("t = ", 1)[1])     # the trajectory restarts here
    odom.clear()
    probe.spin_until(lambda: len(odom) > 0 and sim_time(odom.last()) > t0 + 120.0, timeout=60,
                     what="120 s of sim time")
    msgs = [m for m in odom.messages() if sim_time(m) >= t0]
    start = max(k for k, m in enumerate(msgs) if sim_time(m) < t0 + 0.5)
    msgs = msgs[start:]
    yaw = np.unwrap([2.0 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w)
                     for m in msgs])
    assert msgs[0].header.frame_id == "odom" and sim_time(msgs[0]) < t0 + 1.0
    assert msgs[-1].twist.twist.linear.x * xi > 0                 # it turned itself around
    A = math.sqrt(1.0 + J0 / (m * xi**2))
    np.testing.assert_allclose(abs(yaw[-1] - yaw[0]), math.pi * A, rtol=1e-6)


def test_energy_on_diagnostics_is_the_running_systems(probe, start_simulator):
    """The contract: /diagnostics carries the energy and its drift (the numbers for every
    system, conservative or not, are test_simulation_host's)."""
    sim = start_simulator(params={"system": "euler_top", "real_time_factor": 5.0})
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: len(sim.statuses(diags)) >= 2, timeout=30,
                     what="2 diagnostics")
    seen = sim.statuses(diags)
    assert float(seen[-1][1]["sim_time"]) > 0.0 and seen[-1][1]["system"] == "euler_top"
    np.testing.assert_allclose([float(v["energy"]) for _, v in seen], 1.0, rtol=1e-12)
    assert all(abs(float(v["energy_drift"])) < 1e-12 for _, v in seen)


def test_sim_time_is_one_monotonic_clock_on_every_output(probe, start_simulator):
    sim = start_simulator()                      # /clock is published by default
    clock = probe.listen(Clock, "/clock")
    state = probe.listen(JointState, sim.topic("eps/state"))
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: len(state) > 100, what="eps/state")
    scheduled = [sim_time(m) for m in state.messages()]
    def more_states(k=20):
        count = len(state)
        probe.spin_until(lambda: len(state) >= count + k, what=f"{k} more states")

    assert probe.call(Trigger, sim.topic("eps/reset")).success
    more_states()
    assert all(r.successful for r in probe.set_parameters(sim.node, {"system": "euler_top"}))
    doc = sim.description(probe, revision=2)
    assert doc["system"] == "euler_top"
    more_states()
    assert probe.call(SetBool, sim.topic("eps/pause"), SetBool.Request(data=True)).success
    assert probe.call(SetBool, sim.topic("eps/pause"), SetBool.Request(data=False)).success
    probe.spin_until(lambda: len(sim.statuses(diags)) >= 2, what="2 diagnostics")
    more_states()
    stamps = [sim_time(m) for m in state.messages()]
    # never back (reset, system switch), never twice (pause)
    assert all(b > a for a, b in zip(stamps, stamps[1:])), np.diff(stamps).min()
    assert doc["sim_time"] > scheduled[-1]
    # 100 Hz with dt = 0.01 s: every scheduled tick is a grid point, to the nanosecond
    assert max(abs(t * 100.0 - round(t * 100.0)) for t in scheduled) < 1e-6
    # /clock carries the same instants; /diagnostics is stamped with sim time too
    clocks = {c.clock.sec + 1e-9 * c.clock.nanosec for c in clock.messages()}
    assert len(clocks & set(stamps)) > 0.9 * len(stamps)
    for status, _ in sim.statuses(diags):
        assert not status.name.startswith("/")
    diag_stamps = [sim_time(m) for m in diags.messages()
                   if any(s.name.startswith(sim.status_name) for s in m.status)]
    assert all(stamps[0] - 1.0 <= t <= stamps[-1] + 0.05 for t in diag_stamps), diag_stamps


def test_no_clock_when_disabled(probe, start_simulator):
    sim = start_simulator(params={"publish_clock": False})
    clock = probe.listen(Clock, "/clock")
    state = probe.listen(JointState, sim.topic("eps/state"))
    sim.description(probe)
    probe.spin_until(lambda: len(state) >= 100, what="100 states")    # 1 s of publishing
    assert len(clock) == 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_clean_exit_on_signal(probe, start_simulator, sig):
    sim = start_simulator(params={"publish_rate": 1000.0})
    state = probe.listen(JointState, sim.topic("eps/state"))
    sim.description(probe)
    probe.spin_until(lambda: len(state) >= 200, what="200 states")    # running at 1 kHz
    rc, seconds = sim.stop(sig)
    assert rc == 0 and seconds < PROMPT_EXIT, sim.log()
    assert "Traceback" not in sim.log() and "Error" not in sim.log()


def test_bad_configuration_at_start_is_a_clear_error(start_simulator):
    sim = start_simulator(params={"suslov.inertia": [1.0, 0.0, 0.0, 0.0, -2.0, 0.0,
                                                     0.0, 0.0, 1.0]})
    rc = sim.proc.wait(30)
    assert rc == 1
    log = sim.log()
    assert "cannot start" in log and "positive definite" in log and "Traceback" not in log


def test_a_state_one_step_cannot_take_is_substepped_and_runs(probe, start_simulator):
    # rk4 at dt = 0.1 from |omega| ~ 2e3 (h |omega| ~ 200): one step blows up; before
    # substepping the node halted here.  A halt itself: test_simulation_host.
    sim = start_simulator(params={"integration.method": "rk4", "integration.dt": 0.1})
    sim.description(probe)
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    state = probe.listen(JointState, sim.topic("eps/state"))
    pub = probe.node.create_publisher(Float64MultiArray, sim.topic("eps/perturb"), 10)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, what="subscriber")
    pub.publish(Float64MultiArray(data=[1e3, 2e3, 0.0]))
    probe.spin_until(lambda: any(int(v["substeps"]) > 0 for _, v in sim.statuses(diags)),
                     what="substeps on /diagnostics")
    reports = len(sim.statuses(diags))
    probe.spin_until(lambda: len(sim.statuses(diags)) >= reports + 2, what="2 more reports")
    assert all(v["halted"] == "false" and s.level != b"\x02" for s, v in sim.statuses(diags))
    energies = [float(v["energy"]) for _, v in sim.statuses(diags)[reports:]]
    assert energies[0] > 1e6 and max(energies) / min(energies) - 1 < 1e-3   # rk4, kept
    count = len(state)
    probe.spin_until(lambda: len(state) > count + 10, what="states after the perturbation")
    assert all(math.isfinite(v) for v in state.last().velocity)
    assert probe.call(Trigger, sim.topic("eps/reverse")).success


def test_overrun_is_bounded_counted_and_reported(probe, start_simulator):
    # 20x real time at dt = 1e-4 with gauss6: 2e5 steps per wall second, far more than fit
    sim = start_simulator(params={"real_time_factor": 20.0, "integration.dt": 0.0001,
                                  "integration.method": "gauss6"})
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: any(s.level == b"\x01" for s, _ in sim.statuses(diags)),
                     timeout=30, what="WARN diagnostic")
    status, values = [(s, v) for s, v in sim.statuses(diags) if s.level == b"\x01"][-1]
    assert "x real time instead of 20" in status.message and int(values["overruns"]) > 0
    assert float(values["lost_sim_time"]) > 0.0
    assert 0.0 < float(values["real_time_factor"]) < 20.0
    # the node stays responsive: a service answers promptly
    assert probe.call(Trigger, sim.topic("eps/reverse"), timeout=5.0).success

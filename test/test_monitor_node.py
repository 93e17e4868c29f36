"""The monitor node through real DDS: simulator and monitor as processes, a probe listening.

Every run restarts the simulator from a chosen start by setting ``initial.omega``
once the monitor is tracking, so the events of interest are those of that
description revision.  Expected numbers are closed forms derived in
docs/monitor.md, or independent integrations of the paper's equations with
scipy (never the engine's own code path), with the bound that the sampling of
the states implies: one state every ``real_time_factor / publish_rate`` sim s.
"""

import json
import math
import signal
import time

import numpy as np
import pytest
from closed_forms import euler_half_period, suslov_rate, suslov_transit
from diagnostic_msgs.msg import DiagnosticArray
from monitor_graph import STREAM, Watch, events_of, kinds, kinetic_angle, quiet, stated
from rcl_interfaces.srv import DescribeParameters
from ros_graph import LATCHED, PROMPT_EXIT, MonitorProcess
from scipy.integrate import solve_ivp
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from eps_ros.dynamics import catalog
from eps_ros.dynamics import model_of as eps_model_of
from eps_ros.dynamics.description import describe
from eps_ros.dynamics.group import quat_to_matrix
from eps_ros.dynamics.simulation import Simulation
from eps_ros.host.stamps import sim_time
from eps_ros.nodes.graph import LOG_INTERVAL
from eps_ros.nodes.messages import stamp as ros_stamp

TOL = 0.05            # the monitor's default angle_tolerance
# 250 Hz: 0.04 sim s between states, the bound every sampled number is held to; a pair
# at 500 Hz and the probe on its streams took most of a core of the suite's two
RATE, RTF = 250.0, 10.0
SPACING = RTF / RATE  # sim seconds between published states


@pytest.fixture
def start_pair(probe, start_simulator, start_monitor):
    """Return start(params, **watch_options) -> (simulator, monitor, Watch), one namespace."""
    def start(params=None, **watch_options):
        sim = start_simulator(params={"publish_rate": RATE, "real_time_factor": RTF,
                                      **(params or {})})
        mon = start_monitor(namespace=sim.namespace)
        return sim, mon, Watch(probe, sim.namespace, **watch_options)
    return start


def restart_at(probe, sim, watch, monitor, omega, **params):
    """Set ``params`` then ``initial.omega`` (a restart); return the description revision."""
    watch.wait_tracking(monitor)
    before = watch.description()["revision"]
    values = {**params, "initial.omega": [float(x) for x in omega]}
    results = probe.set_parameters(sim.node, values)
    assert all(r.successful for r in results), [r.reason for r in results]
    doc = probe.description_after(sim.namespace, before, values, why=f"({sim.log()})")
    return doc["revision"], doc


def check_common(events, system, revision):
    for e in events:
        assert e.name == f"eps_monitor: {e.kind}" and e.hardware_id == system
        assert int(e.values["revision"]) == revision
        assert e.stamp == e.f("sim_time")
        warn = e.kind == "unstable_steady" or (e.kind == "stability_changed" and
                                               e.values["new"] == "unstable")
        assert e.level == (1 if warn else 0)
        assert e.message and e.values["stability"] in ("asymptotically_stable", "stable",
                                                       "unstable", "neutral")


def test_suslov_default_start_reverses_with_the_closed_form_numbers(probe, start_pair):
    sim, mon, watch = start_pair()
    doc0 = watch.description()
    revision, doc = restart_at(probe, sim, watch, mon, doc0["initial_omega"])
    events = watch.wait_events(["unstable_steady", "departure", "reversal"], revision,
                               monitor=mon)
    check_common(events, "suslov", revision)
    unstable, departure, reversal = events[:3]
    inertia = np.array(doc["inertia"])
    rate = suslov_rate(inertia, unstable.f("energy"))
    np.testing.assert_allclose(unstable.f("e_folding_time"), 1.0 / rate, rtol=1e-9)
    # the first state of the restarted trajectory (sim time goes on from trajectory_start)
    assert 0.0 < unstable.stamp - doc["trajectory_start"] <= SPACING + 1e-9
    assert unstable.f("angle") < TOL
    assert (unstable.values["line"], unstable.values["half"]) == ("0", "-1")
    assert departure.values["half"] == "-1" and departure.f("angle") >= TOL
    # chi' = K sin chi from the departure angle to the arrival angle
    np.testing.assert_allclose(reversal.f("duration"),
                               suslov_transit(rate, departure.f("angle"), reversal.f("angle")),
                               rtol=1e-6)
    assert reversal.f("duration") == pytest.approx(reversal.stamp - departure.stamp, abs=1e-9)
    assert (reversal.values["from_line"], reversal.values["from_half"]) == ("0", "-1")
    assert reversal.values["half"] == "+1"
    assert reversal.values["stability"] == "asymptotically_stable"
    assert 0.0 < reversal.f("axis_turn") <= math.pi
    # the same transit by the engine, offline, from the state at departure
    offline = Simulation(catalog.build({"system": "suslov"}),
                         initial_omega=list(watch.state_at(departure.stamp).velocity))
    stable = np.array(doc["steady_motions"][0]["direction"])
    while kinetic_angle(offline.omega, stable, inertia) >= TOL:
        offline.step()
    assert abs(reversal.f("duration") - offline.t) <= SPACING + 1e-9
    # and it stays there: 5 s of sim time after the arrival
    probe.spin_until(lambda: sim_time(watch.state.last()) >= reversal.stamp + 5.0,
                     what="5 s of states after the arrival")
    assert kinetic_angle(watch.state.last().velocity, stable, inertia) < TOL


def suslov_axis_reference(inertia, a, omega, rotation, tol, stable, until_angle):
    """Integrate (1.6) with R' = R hat(omega) by scipy until the angle to ``stable`` < until.

    Written out from the paper, independent of the engine: lambda from
    d/dt (a, omega) = 0.  Returns (R at the end, max |omega_2| on the way).
    """
    inv = np.linalg.inv(inertia)

    def field(_, y):
        w, R = y[:3], y[3:].reshape(3, 3)
        gyro = inv @ np.cross(inertia @ w, w)
        lam = -(a @ gyro) / (a @ inv @ a)
        hat = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        return np.concatenate([gyro + lam * (inv @ a), (R @ hat).ravel()])

    def arrived(_, y):
        return kinetic_angle(y[:3], stable, inertia) - until_angle
    arrived.terminal, arrived.direction = True, -1
    sol = solve_ivp(field, (0.0, 1e4), np.concatenate([omega, rotation.ravel()]),
                    method="DOP853", rtol=1e-12, atol=1e-12, events=arrived)
    assert sol.status == 1
    return sol.y_events[0][0][3:].reshape(3, 3), sol.t_events[0][0]


@pytest.mark.realtime      # its probe must keep up with every state to see the departure's
def test_suslov_quiet_on_the_stable_half_then_reverse_swings_the_axis(probe, start_pair):
    A, B, C, b = 1.0, 2.0, 3.0, 0.8
    inertia = np.array([[A, 0, 0], [0, B, b], [0, b, C]])
    # 0.02 sim s between states at 250 Hz: at 1 kHz (rtf 20) a probe on a loaded machine
    # fell more than a second behind state and odom and lost the departure's state
    rate, factor = 250.0, 5.0
    sim, mon, watch = start_pair({"publish_rate": rate, "real_time_factor": factor,
                                  "suslov.inertia": inertia.ravel().tolist()}, odom=True)
    spacing = factor / rate
    stable = np.array(watch.description()["steady_motions"][0]["direction"])
    assert abs(stable[1]) < 1e-12 and abs(stable[2]) < 1e-12      # the line is the e1 axis
    start = stable + np.array([0.0, 0.02, 0.0])                   # 0.014 rad off, stable side
    revision, doc = restart_at(probe, sim, watch, mon, start)
    watch.wait_monitored(mon, doc["trajectory_start"] + 20.0)     # 20 s of sim time tracked
    assert kinds(quiet(events_of(watch.events, revision))) == []
    assert probe.call(Trigger, sim.topic("eps/reverse")).success
    events = watch.wait_events(["unstable_steady", "departure", "reversal"], revision,
                               monitor=mon)
    check_common(events, "suslov", revision)
    _, departure, reversal = events[:3]
    turn = reversal.f("axis_turn")
    # 1. the same window, integrated independently from the departure state and pose
    w_d = np.array(watch.state_at(departure.stamp).velocity)
    q = watch.odom_at(departure.stamp).pose.pose.orientation
    R_d = quat_to_matrix((q.x, q.y, q.z, q.w))
    R_a, _ = suslov_axis_reference(inertia, np.array([0, 0, 1.0]), w_d, R_d, TOL, stable, TOL)
    e1 = stable / np.linalg.norm(stable)
    reference = math.acos(np.clip((R_d @ e1) @ (R_a @ e1), -1, 1))
    energy = 0.5 * w_d @ inertia @ w_d
    # the arrival is seen at the first state after the crossing; |d/dt R e1| = |omega_2|
    sampling = math.sqrt(2 * energy / B) * math.sin(TOL) * spacing
    assert abs(turn - reference) <= sampling + 1e-6, (turn, reference)
    # 2. against the asymptotic turn between t = -inf and +inf: the tails before departure and
    #    after arrival sweep R e1 by an arc sqrt(AB)/|b| times their kinetic angle
    eps = 1e-7
    u = -stable / math.sqrt(stable @ inertia @ stable)
    perp = w_d - (w_d @ inertia @ u) * u
    perp /= math.sqrt(perp @ inertia @ perp)
    w_start = math.sqrt(2 * energy) * (math.cos(eps) * u + math.sin(eps) * perp)
    R_end, _ = suslov_axis_reference(inertia, np.array([0, 0, 1.0]), w_start, np.eye(3), TOL,
                                     stable, eps)
    asymptotic = math.acos(np.clip(e1 @ (R_end @ e1), -1, 1))
    bound = math.sqrt(A * B) / b * (departure.f("angle") + reversal.f("angle") + 2 * eps)
    assert abs(turn - asymptotic) <= bound, (turn, asymptotic, bound)


def friction_sleigh_heading(m, J0, xi, eta, k, w_d, until_angle, inertia, stable):
    """Integrate (3.2) as printed with phi' = omega by scipy until the angle to ``stable`` < until.

    Returns (heading change, |omega| at the end).  k = inf is the Chaplygin sleigh (2.5).
    """
    J = J0 + m * (xi**2 + eta**2)
    lhs = np.array([[1.0, 0.0, -eta], [0.0, 1.0, xi], [-eta, xi, J / m]])

    def field(_, y):
        u, v, w = y[:3]
        rhs = [w * v + xi * w * w, -w * u + eta * w * w - k / m * v, -w * (xi * u + eta * v)]
        return np.concatenate([np.linalg.solve(lhs, rhs), [w]])

    def arrived(_, y):
        return kinetic_angle(y[:3], stable, inertia) - until_angle
    arrived.terminal, arrived.direction = True, -1
    sol = solve_ivp(field, (0.0, 1e3), np.concatenate([w_d, [0.0]]), method="DOP853",
                    rtol=1e-12, atol=1e-12, events=arrived)
    assert sol.status == 1
    y = sol.y_events[0][0]
    return y[3], abs(y[2])


# (xi, eta, friction k or None for the Chaplygin sleigh): both signs of xi, an offset blade
# and friction through DDS; the detector's numbers on more sleighs, in process, are
# test_reversal's (heading = A x the swept phase, the friction sleigh's e-folding time)
SLEIGHS = [(0.4, 0.15, None), (-0.3, -0.2, None), (0.4, 0.0, 2.0)]


def test_sleigh_heading_change_is_pi_A_within_the_tolerance_bound(probe, start_pair):
    m, J0 = 1.0, 0.3
    sim, mon, watch = start_pair({"system": "chaplygin_sleigh"})
    for xi, eta, k in SLEIGHS:
        system = "chaplygin_sleigh" if k is None else "caratheodory_sleigh"
        params = {"system": system, "sleigh.xi": xi, "sleigh.eta": eta}
        if k is not None:
            params["sleigh.friction"] = k
        # on the unstable half-line (xi u < 0), a tiny turning rate starts the reversal
        revision, doc = restart_at(probe, sim, watch, mon,
                                   [-math.copysign(1.0, xi), 0.0, 1e-6], **params)
        events = watch.wait_events(["unstable_steady", "departure", "reversal"], revision,
                                   monitor=mon)
        check_common(events, system, revision)
        unstable, departure, reversal = events[:3]
        heading = reversal.f("heading_change")
        A = math.sqrt(1.0 + J0 / (m * xi**2))
        u0 = math.sqrt(2 * unstable.f("energy") / m)
        if k is None:
            # phi = -A psi + const with psi the kinetic angle: exact (docs/monitor.md)
            turned = A * (math.pi - departure.f("angle") - reversal.f("angle"))
            np.testing.assert_allclose(abs(heading), turned, rtol=1e-6)
            # the paper's pi A from t = -inf to +inf, less the two tails inside the tolerance
            assert 0 < math.pi * A - abs(heading) <= A * (2 * TOL + 0.01), (xi, eta, heading)
            rate = m * abs(xi) * u0 / (J0 + m * xi**2)
        else:
            inertia, stable = np.array(doc["inertia"]), np.array(
                doc["steady_motions"][0]["direction"])
            w_d = np.array(watch.state_at(departure.stamp).velocity)
            reference, w_end = friction_sleigh_heading(m, J0, xi, eta, k, w_d, TOL, inertia,
                                                       stable)
            assert abs(heading - reference) <= w_end * SPACING + 1e-6, (k, heading, reference)
            # the corrected polynomial (3.4) (docs/paper.md), xi u0 < 0
            roots = np.roots([J0 / m, k * (J0 + m * xi**2) / m**2, -abs(xi) * u0 * k / m])
            rate = roots.real.max()
        np.testing.assert_allclose(unstable.f("e_folding_time"), 1.0 / rate, rtol=1e-9)


def test_euler_top_flips_at_the_middle_axis_and_is_quiet_at_the_long_one(probe, start_pair):
    sim, mon, watch = start_pair({"system": "euler_top", "real_time_factor": 20.0}, state=False)
    spacing = 20.0 / RATE
    omega0 = np.array([0.01, 1.0, 0.01])
    revision, _ = restart_at(probe, sim, watch, mon, omega0)
    expected = ["unstable_steady", "departure", "flip", "unstable_steady", "departure", "flip",
                "unstable_steady", "departure"]
    events = watch.wait_events(expected, revision, monitor=mon)
    check_common(events, "euler_top", revision)
    assert "reversal" not in kinds(events)
    flips = [e for e in events if e.kind == "flip"]
    assert [f.values["half"] for f in flips[:2]] == ["-1", "+1"]
    assert all(f.values["stability"] == "unstable" and "axis_turn" in f.values for f in flips)
    departures = [e.stamp for e in events if e.kind == "departure"]
    half_period = euler_half_period(np.array([1.0, 2.0, 3.0]), omega0)
    np.testing.assert_allclose(np.diff(departures), half_period, atol=2 * spacing)
    revision, doc = restart_at(probe, sim, watch, mon, [0.02, 0.02, 1.0])
    watch.wait_monitored(mon, doc["trajectory_start"] + 50.0)   # 50 s around the long axis
    assert quiet(events_of(watch.events, revision)) == []
    assert watch.tracking(mon)["stability"] == "stable"


def test_on_the_symmetric_tops_family_the_angle_is_zero_and_off_it_the_closed_form(
        probe, start_pair):
    """I = diag(1, 1, 2): every equatorial rotation is steady (the family w3 = 0).

    On it the monitor names the family at angle ~0; at w = (1, 0, 0.3) the kinetic angle
    to the plane is atan(sqrt(I3 / I1) w3 / |w_eq|) = atan(0.3 sqrt(2)), constant in time
    (w3 and |w_eq| are integrals of the symmetric top), and no event comes (its members
    are degenerate).
    """
    inertia = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0]
    sim, mon, watch = start_pair({"system": "euler_top", "euler_top.inertia": inertia,
                                  "initial.omega": [0.6, 0.8, 0.0]}, state=False)
    doc = watch.description()
    assert doc["index_sum"] is None and len(doc["families"]) == 1
    status = watch.wait_monitored(mon, 5.0)
    assert status["family"] == "0" and float(status["angle"]) < 1e-12
    assert status["message"] == "tracking: on steady family 0"
    # /diagnostics is stamped with the sim time of the state it reports on, as the
    # simulator's is (the one clock), not with the monitor's wall clock
    assert status["stamp"] == float(status["sim_time"]) >= 5.0
    revision, doc = restart_at(probe, sim, watch, mon, [1.0, 0.0, 0.3])
    status = watch.wait_monitored(mon, doc["trajectory_start"] + 20.0)
    assert int(status["revision"]) == revision and status["message"] == "tracking"
    assert status["family"] == "0"
    assert abs(float(status["angle"]) - math.atan(0.3 * math.sqrt(2.0))) < 1e-9
    assert quiet(events_of(watch.events, revision)) == []


def test_suslov_son_reverses_with_p_3(probe, start_pair):
    # the heaviest step of the catalog (an SO(4) matrix exponential per step): 100 Hz at
    # rtf 5 keeps its share of a loaded machine small
    rate, factor = 100.0, 5.0
    spacing = factor / rate
    sim, mon, watch = start_pair({"system": "suslov_son", "publish_rate": rate,
                                  "real_time_factor": factor})
    doc0 = watch.description()
    assert (doc0["n"], doc0["p"]) == (6, 3)
    revision, doc = restart_at(probe, sim, watch, mon, doc0["initial_omega"])
    events = watch.wait_events(["unstable_steady", "departure", "reversal"], revision,
                               monitor=mon)
    check_common(events, "suslov_son", revision)
    _, departure, reversal = events[:3]
    assert "axis_turn" not in reversal.values and "heading_change" not in reversal.values
    offline = Simulation(catalog.build({"system": "suslov_son"}),
                         initial_omega=list(watch.state_at(departure.stamp).velocity))
    stable, inertia = np.array(doc["steady_motions"][0]["direction"]), np.array(doc["inertia"])
    while kinetic_angle(offline.omega, stable, inertia) >= TOL:
        offline.step()
    assert abs(reversal.f("duration") - offline.t) <= spacing + 1e-9


def test_monitor_joins_late_follows_a_restarted_simulator_and_a_system_switch(
        probe, start_simulator, start_monitor):
    sim = start_simulator(params={"publish_rate": RATE, "real_time_factor": RTF})
    watch = Watch(probe, sim.namespace, state=False)
    watch.description()
    running = probe.listen(JointState, sim.topic("eps/state"), STREAM)
    probe.spin_until(lambda: len(running) >= 20, what="the simulator publishing")
    running.close()
    mon = start_monitor(namespace=sim.namespace)             # after the simulator
    tracking = watch.wait_tracking(mon, system="suslov", revision=0)
    assert tracking["level"] == 0 and tracking["line"] == "0"
    # the simulator goes away: WARN after 2 s without a state, the monitor lives on
    rc, _ = sim.stop()
    assert rc == 0
    probe.spin_until(lambda: watch.tracking(mon)["level"] == 1, timeout=10,
                     what="WARN without states")
    assert "no eps/state" in watch.tracking(mon)["message"]
    # a new simulator (a new recording) in the same namespace, another system
    sim2 = start_simulator(namespace=sim.namespace, params={
        "system": "chaplygin_sleigh", "publish_rate": RATE, "real_time_factor": RTF})
    watch.wait_tracking(mon, system="chaplygin_sleigh", revision=0)
    # a system switch mid-run: the events carry the new revision and system
    assert probe.set_one(sim2.node, "system", "suslov").successful
    events = watch.wait_events(["unstable_steady", "departure", "reversal"], 1, monitor=mon)
    check_common(events, "suslov", 1)
    assert "axis_turn" in events[2].values
    assert probe.set_one(sim2.node, "system", "chaplygin_sleigh").successful
    events = watch.wait_events(["unstable_steady", "departure", "reversal"], 2, monitor=mon)
    check_common(events, "chaplygin_sleigh", 2)
    assert "heading_change" in events[2].values
    # paused: no states come, and the monitor knows why (the description says so): OK
    assert probe.call(SetBool, sim2.topic("eps/pause"), SetBool.Request(data=True)).success
    seen = len(stated(events_of(watch.events)))
    reports = len(mon.statuses(watch.diagnostics))
    # three more reports (1 Hz) span more than the 2 s of silence that would be a WARN
    probe.spin_until(lambda: len(mon.statuses(watch.diagnostics)) >= reports + 3,
                     what="three tracking reports while paused")
    tracking = watch.tracking(mon)
    assert tracking["level"] == 0 and tracking["message"] == "the simulator is paused"
    assert len(stated(events_of(watch.events))) == seen
    assert probe.call(SetBool, sim2.topic("eps/pause"), SetBool.Request(data=False)).success
    # another dimension: n = 6
    assert probe.set_one(sim2.node, "system", "suslov_son").successful
    watch.wait_tracking(mon, system="suslov_son", revision=5)
    assert int(watch.tracking(mon)["ignored_states"]) == 0


def test_constraint_change_that_destabilises_the_rotation_is_reported(probe, start_pair):
    sim, mon, watch = start_pair()
    doc = watch.description()
    stable = np.array(doc["steady_motions"][0]["direction"])
    revision, start = restart_at(probe, sim, watch, mon, stable + [0.01, 0.01, 0.0])
    watch.wait_monitored(mon, start["trajectory_start"] + 1.0 * RTF)
    assert quiet(events_of(watch.events, revision)) == []
    # this plane keeps the spinning top (projected) on the new line, on its unstable half
    # (found by a search over constraint directions; checked through the new description)
    a_new = [0.4156, 0.6161, 0.6691]
    assert probe.set_one(sim.node, "suslov.constraint", a_new).successful
    new = watch.description(revision + 1)
    inertia = np.array(new["inertia"])
    new_stable = np.array(new["steady_motions"][0]["direction"])
    np.testing.assert_allclose(new["constraints"][0], a_new)
    events = watch.wait_events(["stability_changed", "unstable_steady", "departure",
                                "reversal"], revision + 1, monitor=mon)
    check_common(events, "suslov", revision + 1)
    changed = events[0]
    assert (changed.values["old"], changed.values["new"]) == ("asymptotically_stable",
                                                              "unstable")
    assert changed.level == 1 and changed.values["half"] == "-1"
    # the state kept (projected onto the new plane) is on the new line's unstable half
    kept = np.array(watch.state_at(changed.stamp).velocity)
    assert abs(np.dot(a_new, kept)) < 1e-12
    assert kinetic_angle(kept, -new_stable, inertia) < TOL
    assert events[3].values["stability"] == "asymptotically_stable"
    # and back: the rotation on the old constraint's stable half is stable again
    assert probe.set_one(sim.node, "suslov.constraint", [0.0, 0.0, 1.0]).successful
    back = watch.description(revision + 2)
    watch.wait_tracking(mon, revision=revision + 2)
    watch.wait_monitored(mon, back["sim_time"] + 1.0 * RTF)
    assert all(e.kind != "stability_changed" or e.values["new"] != "unstable"
               for e in events_of(watch.events, revision + 2))


def test_reports_before_any_state_carry_the_descriptions_sim_time(probe, start_monitor):
    """A monitor that has a description and no state yet stamps its /diagnostics with the
    description's sim time (a consumer that drops zero stamps keeps them)."""
    mon = start_monitor()
    watch = Watch(probe, mon.namespace, state=False)
    pub_doc = probe.node.create_publisher(String, mon.topic("eps/description"), LATCHED)
    doc = {**describe(Simulation(catalog.build({"system": "suslov"}))), "revision": 0,
           "recording_id": "early", "sim_time": 12.5}
    pub_doc.publish(String(data=json.dumps(doc)))

    def described():
        status = watch.tracking(mon)
        return status is not None and status["system"] == "suslov"
    probe.spin_until(described, 30, f"the monitor's report of the description ({mon.log()})")
    status = watch.tracking(mon)
    assert int(status["states"]) == 0 and status["stamp"] == 12.5, status


def test_a_steady_set_not_fully_decomposed_is_said_so(probe, start_monitor):
    """A description with no line, no family and undecomposed witness points: the monitor
    says the steady set is not fully decomposed, not that there is nothing to track."""
    from test_steady_hardening import heisenberg_with_a_damper
    mon = start_monitor()
    watch = Watch(probe, mon.namespace, state=False)
    pub_doc = probe.node.create_publisher(String, mon.topic("eps/description"), LATCHED)
    model = eps_model_of(heisenberg_with_a_damper())
    doc = {**describe(Simulation(model)), "revision": 0, "recording_id": "doubled",
           "sim_time": 0.0}
    assert doc["undecomposed_points"] > 0 and doc["index_sum"] is None
    pub_doc.publish(String(data=json.dumps(doc)))
    # states keep coming (the report is about the steady set, not about a silence)
    pub_state = probe.node.create_publisher(JointState, mon.topic("eps/state"), STREAM)
    t = [0.0]

    def reported():
        t[0] += 0.01
        msg = JointState(name=list(doc["labels"]), velocity=[0.1, 0.0, 0.0, 1.0, 0.0])
        msg.header.stamp = ros_stamp(t[0])
        pub_state.publish(msg)
        status = watch.tracking(mon)
        return status is not None and status["revision"] == "0" and int(status["states"]) > 0
    probe.spin_until(reported, 30, f"the monitor's report with states ({mon.log()})")
    status = watch.tracking(mon)
    assert status["level"] == 1 and "not fully decomposed" in status["message"], status
    assert "not fully decomposed" in mon.log()


def test_bad_states_and_descriptions_are_counted_logged_once_and_survived(probe, start_monitor):
    mon = start_monitor()
    watch = Watch(probe, mon.namespace, state=False)
    pub_doc = probe.node.create_publisher(String, mon.topic("eps/description"), LATCHED)
    pub_state = probe.node.create_publisher(JointState, mon.topic("eps/state"), STREAM)
    probe.spin_until(lambda: pub_state.get_subscription_count() > 0 and
                     pub_doc.get_subscription_count() > 0, what="the monitor's subscriptions")
    sim = Simulation(catalog.build({"system": "suslov"}))
    doc = {**describe(sim), "revision": 0, "recording_id": "flood", "sim_time": 0.0}
    pub_doc.publish(String(data=json.dumps(doc)))
    t = [0.0]

    def state(omega, names=("wx", "wy", "wz")):
        t[0] += 0.01
        msg = JointState(name=list(names), velocity=[float(x) for x in omega])
        msg.header.stamp = ros_stamp(t[0])
        pub_state.publish(msg)

    stable = np.array(doc["steady_motions"][0]["direction"])
    for _ in range(20):
        state(stable)
    watch.wait_tracking(mon, system="suslov", revision=0)
    bad_descriptions = ["{not json", json.dumps({**doc, "schema": "other/1"}),
                        json.dumps({**doc, "inertia": [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}),
                        json.dumps({**doc, "inertia": [[1e308, 0, 0], [0, 1e308, 0],
                                                       [0, 0, 1e308]], "revision": 5}),
                        "[" * 20000 + "]" * 20000, json.dumps([1, 2, 3])]

    def ignored_descriptions():
        tr = watch.tracking(mon)
        return int(tr["ignored_descriptions"]) if tr else 0

    # depth 1, as the contract has it: a description sent before the one ahead of it was
    # taken replaces it, so each is sent once the monitor has counted the one before
    first_sent = time.monotonic()
    for k, text in enumerate(bad_descriptions * 2):
        pub_doc.publish(String(data=text))
        probe.spin_until(lambda k=k: ignored_descriptions() > k,
                         what=f"bad description {k} counted ({watch.tracking(mon)})")
    for _ in range(100):
        state([1.0, 2.0])
        state([float("nan"), 0.0, 0.0])
        state([float("inf"), 0.0, 0.0])
        probe.spin(0.0)
    end, sent = time.monotonic() + 1.5, 0
    while time.monotonic() < end or sent < 60:      # a sender with other labels, for long
        state([1.0, 0.0, 0.0], names=("a", "b", "c"))
        sent += 1
        probe.spin(0.01)
    # still tracking the good description: the unstable half is reported.  The good
    # states stopped for seconds meanwhile: if the first ones were tracked (they may
    # overtake the description), that is reported as a gap first (with the forecast each
    # tracking start makes)
    for _ in range(5):
        state(-stable)
    probe.spin_until(lambda: "unstable_steady" in kinds(events_of(watch.events, 0)),
                     what=f"unstable_steady ({mon.log()})")
    events = events_of(watch.events, 0)
    first = kinds(events).index("unstable_steady")
    assert set(kinds(events)[:first]) <= {"gap", "forecast"}, kinds(events)
    assert events[first].hardware_id == "suslov"

    # every state sent has been taken once the last one is tracked: 300 bad ones, and the
    # unmatched ones that came over 1 s (UNMATCHED_GRACE) after the first of them
    tr = watch.wait_monitored(mon, t[0])
    unmatched = int(tr["unmatched_states"])
    assert unmatched >= 50 and int(tr["ignored_descriptions"]) == 12, tr
    assert 300 < int(tr["ignored_states"]) < 300 + unmatched, tr
    log = mon.log()
    # a repeated cause is logged once per LOG_INTERVAL: once, unless the sends (awaited one
    # by one at the diagnostics' 1 Hz) spanned more than an interval on a slow machine
    intervals = 1 + int((time.monotonic() - first_sent) // LOG_INTERVAL)
    for reason in ("velocity has 2 values", "contains NaN or inf", "unknown description schema",
                   "Expecting property name", "positive definite", "maximum recursion depth",
                   "not a JSON object", "do not match the description's labels"):
        assert 1 <= log.count(reason) <= intervals, (reason, intervals, log)
    assert mon.proc.poll() is None


def test_monitor_parameters_are_declared_checked_and_live(probe, start_monitor):
    mon = start_monitor(params={"angle_tolerance": 0.1})
    assert probe.get(mon.node, "angle_tolerance", "dwell_time") == [0.1, 0.0]
    request = DescribeParameters.Request(names=["angle_tolerance", "dwell_time"])
    tol, dwell = probe.call(DescribeParameters, f"{mon.node}/describe_parameters",
                            request).descriptors
    assert "kinetic-energy angle" in tol.description
    assert (tol.floating_point_range[0].from_value, tol.floating_point_range[0].to_value) == \
        (0.0, 0.5)
    assert "sim seconds" in dwell.description
    # refused by the descriptor's range (rclpy's words) or by the node (ours, the same bounds)
    for name, value, bounds in (("angle_tolerance", 0.0, "0.5"), ("angle_tolerance", 0.7, "0.5"),
                                ("dwell_time", -1.0, "3600"),
                                ("dwell_time", float("nan"), "3600")):
        result = probe.set_one(mon.node, name, value)
        assert not result.successful, (name, value)
        assert name in result.reason and bounds in result.reason, result.reason
    assert probe.get(mon.node, "angle_tolerance", "dwell_time") == [0.1, 0.0]
    assert probe.set_one(mon.node, "dwell_time", 0.5).successful
    assert probe.get(mon.node, "dwell_time") == [0.5]


def test_monitor_exits_cleanly_on_sigterm_and_refuses_a_bad_start(probe, start_monitor,
                                                                  monitor_exe, node_logs):
    mon = start_monitor()
    diags = probe.listen(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: any(s.name == f"{mon.status_name}: tracking"
                                 for m in diags.messages() for s in m.status),
                     what="the monitor's diagnostics")
    status = [s for m in diags.messages() for s in m.status
              if s.name == f"{mon.status_name}: tracking"]
    assert status[-1].level == b"\x01" and "waiting for eps/description" in status[-1].message
    rc, seconds = mon.stop(signal.SIGTERM)
    assert rc == 0 and seconds < PROMPT_EXIT, mon.log()
    bad = MonitorProcess(monitor_exe, node_logs, params={"angle_tolerance": 2.0})
    assert bad.proc.wait(30) == 1
    assert "cannot start" in bad.log() and "angle_tolerance" in bad.log() and "0.5" in bad.log()
    assert "Traceback" not in bad.log()




def test_the_forecast_goes_out_with_its_events_and_is_scored_and_counted(probe, start_pair):
    """Euler top near its middle axis, through DDS: the unstable_steady and the departure on
    eps/events carry the forecast crossing, which is Jacobi's elliptic solution from the
    state they were triggered by (to 1e-6 relative); the flip carries its score; the
    monitor's /diagnostics counts forecasts made and scored; forecast.horizon 0 stops
    them, and a negative horizon is refused with its range."""
    from closed_forms import euler_crossing_time
    # real_time_factor 5: 2.5 wall s from a departure to its flip, far more than a
    # forecast takes on a loaded machine (so none is replaced by a newer one)
    sim, mon, watch = start_pair({"system": "euler_top", "real_time_factor": 5.0}, state=False)
    spacing = 5.0 / RATE
    omega0 = [0.01, 1.0, 0.01]
    revision, doc = restart_at(probe, sim, watch, mon, omega0)
    events = watch.wait_events(["unstable_steady", "departure", "flip"], revision, monitor=mon)
    check_common(events, "euler_top", revision)
    # the simulator's states on its grid: the library's run from the same start
    offline = Simulation(catalog.build({"system": "euler_top"}), initial_omega=omega0)
    for event in events[:2]:
        offline.advance_to(event.f("sim_time") - doc["trajectory_start"])
        expected = euler_crossing_time([1.0, 2.0, 3.0], offline.omega)
        assert event.f("forecast_crossing") - event.f("sim_time") == \
            pytest.approx(expected, rel=1e-6), event.values
        assert (event.values["forecast_kind"], event.values["forecast_half"]) == ("flip", "-1")
        assert "forecast_axis_turn" in event.values
    flip = events[2]
    assert flip.values["forecast_landed"] == "true"
    # the detector's crossing is linear between states `spacing` apart
    assert abs(flip.f("forecast_error")) < spacing
    assert "forecast: a flip onto half -1 of line" in events[1].message
    assert "as forecast" in flip.message

    def counted():
        status = watch.tracking(mon)
        return status is not None and int(status["forecasts_scored"]) >= 1
    probe.spin_until(counted, 30, f"a scored forecast on /diagnostics ({mon.log()})")
    status = watch.tracking(mon)
    assert int(status["forecasts_made"]) >= 2
    # (the pair's first run counts too: every flip of both is scored)
    assert 0.0 < float(status["forecast_median_abs_error"]) < spacing
    assert status["forecast_inside_share"] == "nan"      # no noise: no interval

    refused = probe.set_one(mon.node, "forecast.horizon", -1.0)
    assert not refused.successful and "forecast.horizon" in refused.reason and \
        "3600" in refused.reason, refused.reason
    assert probe.set_one(mon.node, "forecast.horizon", 0.0).successful
    revision, doc = restart_at(probe, sim, watch, mon, omega0)
    events = watch.wait_events(["unstable_steady", "departure"], revision, monitor=mon)
    assert not any(k.startswith("forecast") for e in events for k in e.values), events

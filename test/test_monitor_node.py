"""The monitor node through real DDS: simulator and monitor as processes, a probe listening.

Every run restarts the simulator from a chosen start by setting ``initial.omega``
once the monitor is tracking, so the events of interest are those of that
description revision.  Expected numbers are closed forms derived in
docs/monitor.md, or independent integrations of the paper's equations with
scipy (never the engine's own code path), with the bound that the sampling of
the states implies: one state every ``real_time_factor / publish_rate`` sim s.
"""

import math

import numpy as np
import pytest
from monitor_graph import Watch, events_of, kinds, kinetic_angle, quaternion_matrix
from scipy.integrate import solve_ivp
from std_srvs.srv import Trigger

from eps_ros.dynamics import catalog
from eps_ros.dynamics.simulation import Simulation

TOL = 0.05            # the monitor's default angle_tolerance
RATE, RTF = 500.0, 10.0
SPACING = RTF / RATE  # sim seconds between published states


def restart_at(probe, sim, watch, monitor, omega, **params):
    """Set ``params`` then ``initial.omega`` (a restart); return the description revision."""
    watch.wait_tracking(monitor)
    results = probe.set_parameters(sim.node, {**params, "initial.omega": list(omega)})
    assert all(r.successful for r in results), [r.reason for r in results]
    doc = watch.description()
    return doc["revision"], doc


def check_common(events, system, revision):
    for e in events:
        assert e.name == f"eps_monitor: {e.kind}" and e.hardware_id == system
        assert int(e.values["revision"]) == revision
        assert e.stamp == e.f("sim_time")
        assert e.level == (1 if e.kind == "unstable_steady" else 0)
        assert e.message and e.values["stability"] in ("asymptotically_stable", "stable",
                                                       "unstable", "neutral")


def suslov_rate(inertia, energy):
    """K of chi' = K sin(chi) for a = e3, I12 = 0 (docs/monitor.md)."""
    I1, I2, I13, I23 = inertia[0, 0], inertia[1, 1], inertia[0, 2], inertia[1, 2]
    return math.sqrt(2 * energy * (I13**2 / I1 + I23**2 / I2) / (I1 * I2))


def test_suslov_default_start_reverses_with_the_closed_form_numbers(probe, start_simulator,
                                                                    start_monitor):
    sim = start_simulator(params={"publish_rate": RATE, "real_time_factor": RTF})
    mon = start_monitor(namespace=sim.namespace)
    watch = Watch(probe, sim.namespace)
    doc0 = watch.description()
    revision, doc = restart_at(probe, sim, watch, mon, doc0["initial_omega"])
    events = watch.wait_events(["unstable_steady", "departure", "reversal"], revision,
                               monitor=mon)
    check_common(events, "suslov", revision)
    unstable, departure, reversal = events[:3]
    inertia = np.array(doc["inertia"])
    rate = suslov_rate(inertia, unstable.f("energy"))
    np.testing.assert_allclose(unstable.f("e_folding_time"), 1.0 / rate, rtol=1e-9)
    assert unstable.stamp == 0.0 and unstable.f("angle") < TOL
    assert (unstable.values["line"], unstable.values["half"]) == ("0", "-1")
    assert departure.values["half"] == "-1" and departure.f("angle") >= TOL
    # chi' = K sin chi from the departure angle to the arrival angle
    closed = math.log(1 / (math.tan(departure.f("angle") / 2) *
                           math.tan(reversal.f("angle") / 2))) / rate
    np.testing.assert_allclose(reversal.f("duration"), closed, rtol=1e-6)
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
    # and it stays there
    probe.spin(0.3)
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


def test_suslov_quiet_on_the_stable_half_then_reverse_swings_the_axis(probe, start_simulator,
                                                                      start_monitor):
    A, B, C, b = 1.0, 2.0, 3.0, 0.8
    inertia = np.array([[A, 0, 0], [0, B, b], [0, b, C]])
    sim = start_simulator(params={"publish_rate": 1000.0, "real_time_factor": 20.0,
                                  "suslov.inertia": inertia.ravel().tolist()})
    spacing = 20.0 / 1000.0
    mon = start_monitor(namespace=sim.namespace)
    watch = Watch(probe, sim.namespace, odom=True)
    stable = np.array(watch.description()["steady_motions"][0]["direction"])
    assert abs(stable[1]) < 1e-12 and abs(stable[2]) < 1e-12      # the line is the e1 axis
    start = stable + np.array([0.0, 0.02, 0.0])                   # 0.014 rad off, stable side
    revision, _ = restart_at(probe, sim, watch, mon, start)
    probe.spin(2.0)                                               # 40 s of sim time
    assert kinds(events_of(watch.events, revision)) == []
    assert probe.call(Trigger, sim.topic("eps/reverse")).success
    events = watch.wait_events(["unstable_steady", "departure", "reversal"], revision,
                               monitor=mon)
    check_common(events, "suslov", revision)
    _, departure, reversal = events[:3]
    turn = reversal.f("axis_turn")
    # 1. the same window, integrated independently from the departure state and pose
    w_d = np.array(watch.state_at(departure.stamp).velocity)
    R_d = quaternion_matrix(watch.odom_at(departure.stamp).pose.pose.orientation)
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

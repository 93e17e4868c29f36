"""The command input eps/effort through real DDS: the energy balance, the watchdog, refusals.

Expected values: the energy balance T(t1) - T(t0) = integral of omega . u dt,
with T from the published velocities and the description's inertia and the
integral by scipy's spline quadrature of the published states; the watchdog's
time from the node's own log line; refusals by their reasons.
"""

import json
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from recordings import Recording
from ros_graph import LATCHED
from scipy.interpolate import CubicSpline
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool

from eps_ros.host.stamps import nanoseconds, sim_time
from eps_ros.nodes.graph import STREAM


def command(names, values):
    return JointState(name=list(names), effort=[float(v) for v in values])


class Bench:
    """A probe's view of one simulator: its states, its /diagnostics, a publisher on eps/effort."""

    def __init__(self, probe, sim):
        self.probe, self.sim = probe, sim
        self.states = probe.listen(JointState, sim.topic("eps/state"), STREAM)
        self.diagnostics = probe.listen(DiagnosticArray, "/diagnostics")
        self.effort = probe.node.create_publisher(JointState, sim.topic("eps/effort"), 10)
        self.doc = probe.description(sim.namespace)
        probe.spin_until(lambda: probe.node.count_subscribers(sim.topic("eps/effort")) > 0,
                         what="the simulator on eps/effort")

    def health(self):
        """Return the values of the simulator's latest /diagnostics report (or None)."""
        reports = self.sim.statuses(self.diagnostics)
        return reports[-1][1] if reports else None

    def wait_health(self, condition, what):
        """Spin until a report satisfies ``condition(values)``; return its values."""
        def met():
            values = self.health()
            return values is not None and condition(values)
        self.probe.spin_until(met, timeout=30, what=f"{what} ({self.sim.log()})")
        return self.health()

    def send(self, names, values):
        self.effort.publish(command(names, values))

    def send_counted(self, names, values):
        """Send a command and wait until the simulator's diagnostics count it."""
        taken = int(self.wait_health(lambda v: True, "a report")["effort_commands"])
        self.send(names, values)
        self.wait_health(lambda v: int(v["effort_commands"]) > taken, "the command taken")

    def pause(self, on):
        assert self.probe.call(SetBool, self.sim.topic("eps/pause"),
                               SetBool.Request(data=on)).success

    def paused_at(self):
        """Pause; return the sim time of the last state (the paused revision's sim_time)."""
        inbox = self.probe.listen(String, self.sim.topic("eps/description"), LATCHED)
        self.pause(True)
        found = []
        self.probe.spin_until(lambda: found.extend(
            d for d in (json.loads(m.data) for m in inbox.messages()) if d["paused"]) or found,
            what="the paused revision")
        inbox.close()
        t = found[0]["sim_time"]
        stamp = nanoseconds(t)
        self.probe.spin_until(lambda: any(
            nanoseconds(sim_time(m)) == stamp for m in self.states.messages()),
            what=f"the state at the paused time {t}")
        return stamp * 1e-9

    def energy(self, omega):
        inertia = np.array(self.doc["inertia"])
        return 0.5 * np.einsum("ij,jk,ik->i", omega, inertia, omega)

    def samples(self, start, stop):
        """Return (t, omega) of the states with start <= t <= stop, one per stamp, in order."""
        rows = {sim_time(m): list(m.velocity) for m in self.states.messages()
                if start <= sim_time(m) <= stop}
        t = np.array(sorted(rows))
        return t, np.array([rows[s] for s in t])


def vector(labels, names, values):
    """Return the command as n values (no names: all of them, in the labels' order)."""
    u = np.zeros(len(labels))
    for name, value in zip(names or labels, values):
        u[labels.index(name)] = value
    return u


def work(t, omega, u):
    """Return the integral of omega . u over the samples (a cubic spline, scipy)."""
    return CubicSpline(t, omega @ np.asarray(u, dtype=float)).integrate(t[0], t[-1])


# the constrained sleigh through DDS (names, a subset, all n; the admissible part acts);
# the same balance on the Euler top, the Suslov top and the sleigh for every method is
# test_effort's, in process
@pytest.mark.parametrize("system, commands", [
    ("chaplygin_sleigh", [(["u", "omega"], [0.5, -0.3]), (["omega"], [0.8]),
                          ([], [-0.6, 2.0, 0.1])]),
])
def test_the_energy_changes_by_the_work_of_each_command(probe, start_simulator, tmp_path,
                                                        system, commands):
    """Three commands in turn, each held SEGMENT sim seconds: Delta T = work (rtol 1e-6).

    Each is sent while paused and counted by /diagnostics before the run resumes,
    so it acts from the first step boundary at or after the paused time (zero-order
    hold): from one dt past the pause every state is under it.  The recording
    shows the same u on its effort plot.
    """
    rrd = tmp_path / "effort.rrd"
    sim = start_simulator(params={"system": system, "real_time_factor": 2.0,
                                  "effort.timeout": 0.0, "rerun.mode": "save",
                                  "rerun.path": str(rrd)})
    bench = Bench(probe, sim)
    dt, segment = 0.01, 1.5
    bounds = []
    for names, values in commands:
        paused = bench.paused_at()
        seen = len(bench.states)
        bench.send_counted(names, values)
        assert len(bench.states) == seen        # paused: kept, and nothing moves
        bench.pause(False)
        bounds.append(paused)
        probe.spin_until(lambda end=paused + segment: bench.states.messages() and
                         sim_time(bench.states.last()) > end,
                         what=f"{segment} s under {names} = {values}")
    bounds.append(bench.paused_at())
    labels = list(bench.doc["labels"])
    for (names, values), start, stop in zip(commands, bounds, bounds[1:]):
        u = vector(labels, names, values)
        t, omega = bench.samples(start + dt + 1e-9, stop)
        # one state every 2 dt; a stall of the node (an overrun gives up the ticks of up to
        # 4 periods, seen once on an idle machine) leaves a hole the spline still bridges
        # to 6.2e-7 of the gross work (measured on these commands: 3 states missing, 2.2e-7)
        assert len(t) > 50 and np.max(np.diff(t)) <= 4 * (2 * dt) + 1e-9, t
        change = np.diff(bench.energy(omega)[[0, -1]])[0]
        # relative to the work done either way (omega . u changes sign, its integral
        # can nearly cancel): |Delta T - W| <= 1e-6 x integral of |omega . u|
        gross = work(t, np.abs(omega * u), np.ones(len(labels)))
        assert gross > 1e-2                  # the command did work
        assert abs(change - work(t, omega, u)) <= 1e-6 * gross, (names, values)
    sim.stop()
    recorded = [(t * 1e-9, u) for t, u in Recording(rrd).series("/plots/effort")]
    for (names, values), start, stop in zip(commands, bounds, bounds[1:]):
        u = vector(labels, names, values)
        inside = [r for t, r in recorded if start + dt < t <= stop]
        assert inside and all(np.allclose(r, u, rtol=0, atol=1e-12) for r in inside)


def lapses(sim):
    return [line for line in sim.log().splitlines() if "no command for effort.timeout" in line]


def test_the_watchdog_sets_u_to_zero_once_per_lapse_and_the_energy_is_kept(probe,
                                                                             start_simulator):
    sim = start_simulator(params={"system": "euler_top", "effort.timeout": 0.3})
    bench = Bench(probe, sim)
    for k in (1, 2):
        bench.send(["wy"], [0.5])
        probe.spin_until(lambda k=k: len(lapses(sim)) >= k, what=f"lapse {k} logged ({sim.log()})")
        line = lapses(sim)[-1]
        expires = float(line.rsplit("from t = ", 1)[1].split()[0])
        t_after = expires + 0.02
        probe.spin_until(lambda end=t_after + 1.0: sim_time(bench.states.last()) > end,
                         what="a second without a command")
        assert len(lapses(sim)) == k                        # once per lapse
        t, omega = bench.samples(t_after, t_after + 1.0)
        energy = bench.energy(omega)
        assert len(t) > 50 and np.ptp(energy) < 1e-12 * energy[0]
        t, omega = bench.samples(expires - 0.3 + 0.02, expires - 0.02)
        forced = bench.energy(omega)
        assert len(t) > 10 and np.ptp(forced) > 1e-3        # it did act before
        values = bench.wait_health(lambda v, t=t_after: float(v["sim_time"]) > t,
                                   "a report after")
        assert values["effort"] == "[0, 0, 0]" and values["effort_power"] == "0.0"
        assert float(values["effort_age"]) > 0.3


REFUSED = [
    ([], [1.0, 2.0], "effort has 2 values and no names; without names it needs n = 3 (wx, wy, wz)"),
    (["wx", "wy"], [1.0], "effort has 1 values for 2 names"),
    (["wx", "spin"], [1.0, 2.0], "unknown name(s) 'spin'; suslov has wx, wy, wz"),
    (["wx", "wx"], [1.0, 2.0], "name(s) 'wx' given twice"),
    (["wy"], [math.nan], "effort must be finite; got wy = nan"),
    ([], [0.0, math.inf, -math.inf], "effort must be finite; got wy = inf, wz = -inf"),
    (["wz"], [20.0], "effort must have every |u_i| <= 10 (effort.max); got 20.0"),
]


def test_every_bad_command_is_refused_with_its_reason_and_the_previous_one_stays(
        probe, start_simulator):
    sim = start_simulator(params={"effort.timeout": 0.0, "effort.max": 10.0})
    bench = Bench(probe, sim)
    bench.send_counted(["wx"], [0.2])
    values = bench.wait_health(lambda v: v["effort"] == "[0.2, 0, 0]", "the command applied")
    refused = int(values["refused_inputs"])
    for names, values, reason in REFUSED:
        bench.send(names, values)
        probe.spin_until(lambda text=f"eps/effort refused: {reason}": text in sim.log(),
                         what=f"refusal: {reason} ({sim.log()})")
    assert "the previous command stays" in sim.log()
    values = bench.wait_health(lambda v: int(v["refused_inputs"]) >= refused + len(REFUSED),
                               "the refusals counted")
    assert values["effort"] == "[0.2, 0, 0]" and values["effort_commands"] == "1"
    assert float(values["effort_power"]) != 0.0
    # a system switch clears it
    before = probe.description(sim.namespace)["revision"]
    assert probe.set_one(sim.node, "system", "euler_top").successful
    probe.description_after(sim.namespace, before, {"system": "euler_top"})
    values = bench.wait_health(lambda v: v["system"] == "euler_top", "the switch")
    assert values["effort"] == "[0, 0, 0]" and values["effort_power"] == "0.0"
    assert "Traceback" not in sim.log()

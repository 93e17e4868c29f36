"""The running system without ROS: switches, pending and cancelled searches, revisions, restores.

Real Simulations and real steady-motion searches; the wall clock is a number the
test steps, and a search can be held at its start (``gated``) so that what
happens while it runs is seen every time, whatever the machine's load.
"""

import math
import re
import threading
import time

import numpy as np
import pytest
from large_systems import so6_system_file

from eps_ros.dynamics.steady_motions import steady_motions
from eps_ros.dynamics.steady_search import SteadySearch
from eps_ros.host.parameter_policy import SIMULATOR_PARAMETERS, ParameterPolicy, ParameterRefused
from eps_ros.host.simulation_host import SimulationHost
from eps_ros.host.stamps import nanoseconds


def gated():
    """Return (a SteadySearch class whose searches wait for the gate, the gate)."""
    gate = threading.Event()

    class GatedSearch(SteadySearch):
        def _run(self, seed):
            gate.wait(60)
            super()._run(seed)

    return GatedSearch, gate


class Outputs:
    """What the host hands the node: descriptions, notes, restores, log lines."""

    def __init__(self):
        self.docs, self.notes, self.restores, self.lines = [], [], [], []

    def log(self, level, text):
        self.lines.append((level, text))

    def describe(self, doc):
        self.docs.append(doc)

    def note(self, t, text, level):
        self.notes.append((t, text, level))

    def restore(self, params):
        self.restores.append(params)


class Wall:
    """A monotonic clock the test moves."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def host_of(search=SteadySearch, **params):
    values = {spec.name: spec.default for spec in SIMULATOR_PARAMETERS}
    values.update(params)
    out, wall = Outputs(), Wall()
    host = SimulationHost(ParameterPolicy(), values, clock=wall, log=out.log, search=search)
    host.listen(out.describe, out.note, out.restore)
    return host, out, wall


def run_for(host, wall, seconds, period=0.01):
    """Tick the host through ``seconds`` of wall time; return how many ticks had a new state."""
    new = 0
    for _ in range(int(round(seconds / period))):
        wall.now += period
        new += host.advance(wall.now)
    return new


def settle(host, wall, timeout=60.0):
    """Tick until a waiting switch has taken effect (its search, and any before it, ended)."""
    end = time.monotonic() + timeout
    while host.building is not None:
        assert time.monotonic() < end, "the switch never took effect"
        for search in [host.building.search, *host._superseded]:
            if search is not None:
                search.done(wait=1.0)
        run_for(host, wall, 0.01)


def change(host, **values):
    host.apply(host.check({name.replace("__", "."): v for name, v in values.items()}))


def test_listen_announces_revision_zero_and_every_announcement_is_one_revision():
    host, out, wall = host_of()
    assert [d["revision"] for d in out.docs] == [0]
    assert out.docs[0]["system"] == "suslov" and out.docs[0]["pending"] == []
    run_for(host, wall, 0.5)
    change(host, real_time_factor=2.0)
    host.pause(True)
    host.pause(True)                    # no change: no revision
    host.pause(False)
    host.reset()
    assert [d["revision"] for d in out.docs] == [0, 1, 2, 3, 4]
    assert [d["paused"] for d in out.docs] == [False, False, True, False, False]
    assert out.docs[-1]["trajectory_start"] == out.docs[-1]["sim_time"] == host.sim.t > 0


def test_check_changes_nothing_and_a_refusal_keeps_the_running_system():
    host, out, wall = host_of()
    run_for(host, wall, 0.3)
    sim, t, params = host.sim, host.sim.t, dict(host.params)
    accepted = host.check({"system": "chaplygin_sleigh"})
    assert host.sim is sim and host.params == params and len(out.docs) == 1
    assert accepted.search is None                  # not even a search thread started
    with pytest.raises(ParameterRefused, match="suslov.constraint"):
        host.check({"suslov.constraint": [0.0, 0.0, 0.0]})
    with pytest.raises(ParameterRefused, match="publish_clock is read-only"):
        host.check({"publish_clock": False})
    assert host.sim is sim and host.sim.t == t and host.params == params
    assert len(out.docs) == 1 and out.notes == []


def test_a_change_that_keeps_the_model_takes_effect_in_the_call():
    host, out, wall = host_of()
    run_for(host, wall, 0.37)
    t = host.sim.t
    change(host, integration__method="gauss6", integration__dt=0.005)
    assert host.sim.method.name == "gauss6" and host.sim.dt == 0.005
    assert out.notes == [(t, "set integration.method = 'gauss6', integration.dt = 0.005",
                          "INFO")]
    assert out.docs[-1]["sim_time"] == t and out.docs[-1]["revision"] == 1


def test_a_rebuilt_model_takes_effect_at_the_next_step_noted_and_described_then():
    host, out, wall = host_of()
    run_for(host, wall, 0.37)
    called = host.sim.t
    energy = host.sim.energy
    change(host, suslov__constraint=[0.0, 0.6, 0.8])   # same n: the state is kept
    assert host.building is not None and len(out.docs) == 1     # answered at once
    run_for(host, wall, 0.01)                                   # the search starts
    settle(host, wall)
    (t, text, level), = out.notes
    assert text == "set suslov.constraint = [0.0, 0.6, 0.8]" and level == "INFO"
    assert t == out.docs[-1]["sim_time"] and called <= t <= called + 0.01 + 1e-12
    assert out.docs[-1]["revision"] == 1
    assert out.docs[-1]["constraints"] == [[0.0, 0.6, 0.8]]
    a = np.array([0.0, 0.6, 0.8])
    assert abs(a @ host.sim.omega) < 1e-12          # projected onto the new constraint
    assert host.sim.energy <= energy * (1 + 1e-12)  # the kinetic-metric projection loses energy


def test_a_switch_waiting_for_its_search_takes_effect_when_the_search_is_done():
    search, gate = gated()
    host, out, wall = host_of(search=search)
    run_for(host, wall, 0.2)
    called_at = host.sim.t
    change(host, system="chaplygin_sleigh")
    # the call returned at once with the search still held: suslov goes on
    assert host.building is not None and host.sim.model.name == "suslov"
    assert host.params["system"] == "chaplygin_sleigh" and len(out.docs) == 1
    assert host.health()[2]["building"] == "chaplygin_sleigh"
    assert run_for(host, wall, 0.3) == 30
    assert host.sim.model.name == "suslov" and len(out.docs) == 1 and out.notes == []
    gate.set()
    settle(host, wall)
    assert host.sim.model.name == "chaplygin_sleigh" and host.building is None
    (t, text, level), = out.notes
    doc = out.docs[-1]
    assert text == "set system = 'chaplygin_sleigh'" and level == "INFO"
    # the contract: noted and described at the sim time the switch took effect
    assert t == doc["sim_time"] == doc["trajectory_start"] > called_at
    assert doc["system"] == "chaplygin_sleigh" and doc["revision"] == 1
    assert any("searching its steady motions in the background" in line
               for _, line in out.lines)


def test_a_burst_of_switches_is_answered_at_once_and_only_the_last_takes_effect():
    search, gate = gated()
    host, out, wall = host_of(search=search)
    systems = ["chaplygin_sleigh", "euler_top", "suslov_son", "caratheodory_sleigh"] * 30
    for k, system in enumerate(systems):
        change(host, system=system)
        assert host.advance(wall.now + 0.01 * (k + 1))    # the running system goes on
    wall.now += 0.01 * len(systems)
    assert host.sim.model.name == "suslov" and len(out.docs) == 1
    gate.set()
    settle(host, wall)
    assert host.sim.model.name == "caratheodory_sleigh" and len(out.docs) == 2
    assert out.notes[-1][1].count("set system") == len(systems)


def test_while_paused_every_change_has_a_stamp_of_its_own():
    host, out, wall = host_of()
    run_for(host, wall, 1.41)
    host.pause(True)
    paused_at, stamps = host.sim.t, []
    for act in (host.reverse, host.kick, host.reset, lambda: host.perturb([0.01, 0.0, 0.0])):
        act()
        if host.advance(wall.now):
            stamps.append(nanoseconds(host.sim.t))
        assert not host.advance(wall.now)           # nothing new: nothing published
    start = nanoseconds(paused_at)
    assert stamps == [start + 1, start + 2, start + 3, start + 4]


def test_a_second_switch_supersedes_a_waiting_one_and_its_search_is_cancelled():
    search, gate = gated()
    host, out, wall = host_of(search=search)
    change(host, system="chaplygin_sleigh")
    run_for(host, wall, 0.01)              # its search starts (held at the gate)
    first = host.building.search
    change(host, sleigh__mass=2.0)         # rebuilds the waiting sleigh, not the top
    run_for(host, wall, 0.01)
    assert first._cancelled.is_set() and host.building.search is not first
    assert host.sim.model.name == "suslov"
    gate.set()
    settle(host, wall)
    assert host.sim.model.name == "chaplygin_sleigh"
    assert host.sim.system.inertia[0, 0] == 2.0
    assert [text for _, text, _ in out.notes] == [
        "set system = 'chaplygin_sleigh'; set sleigh.mass = 2.0"]
    assert [d["revision"] for d in out.docs] == [0, 1]


def test_a_switch_whose_search_fails_later_restores_the_parameters():
    class FailingSearch(SteadySearch):
        gate = threading.Event()

        def _run(self, seed):
            self.gate.wait(60)
            from eps_ros.dynamics.errors import ModelError
            self.error = ModelError("the homotopy diverged")

    host, out, wall = host_of(search=FailingSearch)
    running = dict(host.params)
    change(host, system="euler_top")
    assert host.params["system"] == "euler_top"
    run_for(host, wall, 0.01)
    FailingSearch.gate.set()
    settle(host, wall)
    assert host.sim.model.name == "suslov" and host.params == running
    assert out.restores == [running] and len(out.docs) == 1
    assert out.notes[-1][2] == "ERROR" and "the homotopy diverged" in out.notes[-1][1]


def test_a_large_system_runs_at_once_and_its_lines_arrive_in_a_later_revision(tmp_path):
    path = so6_system_file(tmp_path / "so6_p9.yaml", 9)
    search, gate = gated()
    host, out, wall = host_of(search=search)
    run_for(host, wall, 0.1)
    change(host, system="custom", custom__file=str(path))
    assert host.sim.model.name == "custom" and host.sim.system.p == 9 and host.building is None
    pending = out.docs[-1]
    assert pending["pending"] == ["steady_motions"] and pending["steady_motions"] == []
    assert run_for(host, wall, 0.2) == 20
    assert len(out.docs) == 2               # nothing more while the search is held
    assert host.health()[2]["steady_search"] == "0.00"
    gate.set()
    host.search.done(wait=120)
    run_for(host, wall, 0.01)
    complete = out.docs[-1]
    assert complete["revision"] == pending["revision"] + 1 and complete["pending"] == []
    assert complete["trajectory_start"] == pending["trajectory_start"]     # no restart
    want = steady_motions(host.sim.system)
    assert len(complete["steady_motions"]) == len(want.lines) > 0
    for got, line in zip(complete["steady_motions"], want.lines, strict=True):
        np.testing.assert_allclose(got["direction"], line.omega, rtol=1e-9, atol=1e-12)
    assert host.health()[2]["steady_search"] == "done"


def test_a_switch_away_cancels_the_running_systems_background_search(tmp_path):
    path = so6_system_file(tmp_path / "so6_p9.yaml", 9)
    search, gate = gated()
    host, out, wall = host_of(search=search, system="custom", **{"custom.file": str(path)})
    background = host.search
    assert background is not None and out.docs[0]["pending"] == ["steady_motions"]
    change(host, system="suslov")           # both searches held: suslov waits for its own
    assert host.building is not None and host.sim.system.p == 9
    run_for(host, wall, 0.01)
    gate.set()
    settle(host, wall)
    assert host.sim.model.name == "suslov" and host.search is None
    # the old search was cancelled before it could start: it ends without lines
    assert background._cancelled.is_set()
    assert background.done(wait=30) and background.result is None
    assert [d["pending"] for d in out.docs] == [["steady_motions"], []]


def test_paused_publishes_only_a_users_change_and_resumes_on_schedule():
    host, out, wall = host_of()
    run_for(host, wall, 0.2)
    host.pause(True)
    t = host.sim.t
    assert run_for(host, wall, 0.5) == 0 and host.sim.t == t
    host.reverse()
    assert run_for(host, wall, 0.05) == 1                       # shown once,
    assert host.sim.t == pytest.approx(t + 1e-9, abs=1e-15)     # a nanosecond on
    t = host.sim.t
    host.pause(False)
    assert run_for(host, wall, 0.3) == 30
    assert host.sim.t == pytest.approx(t + 0.3, abs=1e-9)       # no catch-up of the pause


def test_pacing_follows_the_stepped_clock_at_the_real_time_factor():
    host, out, wall = host_of()
    change(host, real_time_factor=4.0)
    t0, w0 = host.sim.t, wall.now
    run_for(host, wall, 1.0)
    assert host.sim.t - t0 == pytest.approx(4.0 * (wall.now - w0), abs=1e-9)
    level, message, values = host.health()
    assert level == "OK" and values["real_time_factor"] == pytest.approx(4.0, rel=1e-6)


def test_a_clock_jump_is_an_overrun_not_a_death_spiral():
    host, out, wall = host_of()
    run_for(host, wall, 0.1)
    host.health()
    t = host.sim.t
    wall.now += 5.0                 # the machine stalled for five seconds
    assert host.advance(wall.now)
    assert host.sim.t - t == pytest.approx(4 * 0.01, abs=1e-9)   # CATCH_UP_TICKS ticks
    level, message, values = host.health()
    assert level == "WARN" and values["overruns"] == 1 and "instead of 1" in message


def test_refused_perturbations_are_counted_and_noted_and_keep_the_state():
    host, out, wall = host_of()
    run_for(host, wall, 0.1)
    omega = host.sim.omega.copy()
    assert not host.perturb([math.nan, 0.0, 0.0])
    assert not host.perturb([1.0, 2.0])
    np.testing.assert_array_equal(host.sim.omega, omega)
    assert host.refusals.total == 2 and [n[2] for n in out.notes] == ["WARN", "WARN"]
    assert host.perturb([0.1, -0.2, 0.0])
    assert host.sim.omega @ np.array([0.0, 0.0, 1.0]) == pytest.approx(0.0, abs=1e-12)


def test_the_start_refuses_what_cannot_run():
    with pytest.raises(ParameterRefused, match="positive definite") as refused:
        host_of(**{"suslov.inertia": [1.0, 0, 0, 0, -2.0, 0, 0, 0, 3.0]})
    assert refused.value.name == "system"


def test_a_step_the_running_state_cannot_take_is_refused_and_it_keeps_running():
    host, out, wall = host_of(**{"integration.method": "rk4", "integration.dt": 1e-4})
    assert host.perturb([3e5, 3e5, 0.0])                  # taken: substeps at dt = 1e-4
    run_for(host, wall, 0.01)
    omega = host.sim.omega.copy()
    with pytest.raises(ParameterRefused, match="integration.dt: the running state cannot"):
        host.check({"integration.dt": 0.1})
    assert host.sim.dt == 1e-4 and np.array_equal(host.sim.omega, omega)
    assert run_for(host, wall, 0.05) == 5 and host.halted is None
    assert host.health()[2]["substeps"] > 0


def test_a_halt_stops_publishing_until_reset_and_says_so():
    # a step no substep can take, forced past the checks the parameters go through
    host, out, wall = host_of(**{"integration.method": "rk4", "integration.dt": 1e-4})
    assert host.perturb([3e5, 3e5, 0.0])
    host.advance(wall.now)                                  # the pacing starts here
    host.sim.set_integration("rk4", 0.1)
    assert not host.advance(wall.now + 0.2)
    level, message, values = host.health()
    assert level == "ERROR" and "eps/reset" in message and values["halted"]
    assert "cannot be integrated" in message
    assert run_for(host, wall, 0.3) == 0                   # nothing published while halted
    assert not host.reverse().success and not host.kick().success
    assert not host.perturb([0.1, 0.0, 0.0])
    assert any(level == "ERROR" and "cannot be integrated" in text for _, text, level in out.notes)
    host.sim.set_integration("rk4", 1e-4)
    assert host.reset().success and host.halted is None
    assert run_for(host, wall, 0.05) == 5 and host.sim.is_finite()
    # halted again; a good initial.omega restarts it as eps/reset would
    assert host.perturb([3e5, 3e5, 0.0])
    host.sim.set_integration("rk4", 0.1)
    run_for(host, wall, 0.05)
    assert host.halted
    change(host, initial__omega=[0.0, 1.0, 0.0], integration__dt=1e-4)
    assert host.halted is None and run_for(host, wall, 0.05) == 5


def test_a_perturbation_no_substep_can_take_is_refused_once_in_one_sentence():
    host, out, wall = host_of(**{"integration.method": "rk4", "integration.dt": 0.1})
    omega = host.sim.omega.copy()
    assert not host.perturb([9e5, 9e5, 0.0])
    (_, text, level), = out.notes
    assert level == "WARN" and text.count("refused") == 1, text
    assert text.startswith("eps/perturb refused: the state cannot be integrated at "
                           "integration.dt = 0.1 s: even 4096 substeps fail"), text
    assert np.array_equal(host.sim.omega, omega) and host.halted is None


def test_a_command_while_paused_is_kept_and_acts_once_running():
    """Paused: the command is taken (counted) but nothing moves; resumed, it does work."""
    host, out, wall = host_of(system="euler_top", **{"effort.timeout": 0.0})
    run_for(host, wall, 0.2)
    host.pause(True)
    energy, t = host.sim.energy, host.sim.t
    assert host.effort(["wx"], [0.5])
    assert host.commands == 1 and host.health()[2]["effort_commands"] == 1
    run_for(host, wall, 0.5)
    assert (host.sim.energy, host.sim.t) == (energy, t)
    assert host.health()[2]["effort"] == "[0, 0, 0]"        # not applied yet
    host.pause(False)
    run_for(host, wall, 0.5)
    values = host.health()[2]
    assert values["effort"] == "[0.5, 0, 0]"
    assert values["effort_power"] == pytest.approx(0.5 * host.sim.omega[0], rel=1e-12)
    assert values["effort_age"] == pytest.approx(host.sim.t - t)
    assert abs(host.sim.energy - energy) > 1e-3


def test_a_system_switch_clears_the_command_and_other_rebuilds_keep_it():
    host, out, wall = host_of(**{"effort.timeout": 0.0})
    run_for(host, wall, 0.1)
    assert host.effort(["wx", "wy"], [0.1, -0.2])
    run_for(host, wall, 0.1)
    change(host, suslov__inertia=[3.0, 0.0, 1.0, 0.0, 3.0, 0.8, 1.0, 0.8, 4.0])
    settle(host, wall)
    change(host, integration__method="rk8")
    run_for(host, wall, 0.1)
    assert host.sim.applied_effort.u == (0.1, -0.2, 0.0)
    np.testing.assert_allclose(host.sim.applied_effort.reduced,
                               host.sim.system.reduced_force([0.1, -0.2, 0.0]))
    change(host, system="euler_top")
    settle(host, wall)
    run_for(host, wall, 0.1)
    assert host.sim.effort is None and host.sim.applied_effort is None
    assert math.isnan(host.health()[2]["effort_age"])


def test_the_watchdog_lapse_is_logged_and_noted_once():
    host, out, wall = host_of(system="euler_top", **{"effort.timeout": 0.2})
    assert host.effort([], [0.1, 0.2, 0.3])
    run_for(host, wall, 1.0)
    lapses = [text for level, text in out.lines if "no command for effort.timeout" in text]
    assert lapses == ["eps/effort: no command for effort.timeout = 0.2 s; u = 0 from t = "
                      "0.2 s"]
    assert [n for n in out.notes if n[1] == lapses[0]]
    assert host.sim.applied_effort is None
    assert host.effort([], [0.1, 0.2, 0.3])
    run_for(host, wall, 1.0)
    assert sum("no command for effort.timeout" in text for _, text in out.lines) == 2


def test_a_refused_command_keeps_the_previous_one_and_is_counted():
    host, out, wall = host_of(**{"effort.timeout": 0.0, "effort.max": 1.0})
    assert host.effort(["wz"], [0.5])
    assert not host.effort(["wz"], [1.5])
    assert not host.effort(["spin"], [0.1])
    run_for(host, wall, 0.1)
    assert host.sim.applied_effort.u == (0.0, 0.0, 0.5)
    assert host.refusals.total == 2 and host.commands == 1
    assert any("eps/effort refused: effort must have every |u_i| <= 1 (effort.max); got 1.5; "
               "the previous command stays" in text for _, text in out.lines)


def health_reports(host, wall, count, seconds=1.0):
    """Return the values of ``count`` health reports, one per ``seconds`` of wall time."""
    reports = []
    for _ in range(count):
        run_for(host, wall, seconds)
        reports.append(host.health(wall.now)[2])
    return reports


@pytest.mark.parametrize("system", ["suslov", "euler_top", "chaplygin_sleigh"])
def test_health_reports_a_constant_energy_for_a_conservative_system(system):
    """T = 1/2 w.I.w is a first integral when K = 0 (eq. 1.5): constant to rounding."""
    host, _, wall = host_of(system=system, real_time_factor=5.0)
    reports = health_reports(host, wall, 4)
    assert reports[-1]["sim_time"] > 10.0 and reports[-1]["system"] == system
    np.testing.assert_allclose([r["energy"] for r in reports], 1.0, rtol=1e-12)
    assert all(abs(r["energy_drift"]) < 1e-12 for r in reports)


def test_health_reports_the_energy_the_friction_takes():
    """dT/dt = -w.K w <= 0 (Section 3): the reported energy never grows and falls."""
    host, _, wall = host_of(system="caratheodory_sleigh", real_time_factor=5.0)
    energies = [r["energy"] for r in health_reports(host, wall, 3)]
    assert all(b <= a for a, b in zip(energies, energies[1:]))
    assert energies[-1] < energies[0]


def test_the_default_start_reverses_within_a_minute():
    """`ros2 run eps_ros simulator` with no arguments: the host's defaults are the node's.

    It starts on the unstable half-line of the Suslov top's steady rotation and arrives on
    the asymptotically stable one within 60 s of sim time (the paper's reversal).
    """
    host, out, wall = host_of()
    line = out.docs[0]["steady_motions"][0]
    assert line["asymptotically_stable"]
    stable = np.array(line["direction"])

    def cosine():
        w = host.sim.omega
        return w @ stable / np.linalg.norm(w) / np.linalg.norm(stable)

    assert cosine() < -0.99
    while cosine() <= 0.9999:
        assert host.sim.t < 60.0, "no reversal within a minute of sim time"
        run_for(host, wall, 0.1)


@pytest.mark.parametrize("params,expected", [
    ({"sleigh.inertia": 1e308}, "sleigh.inertia must be in (0, 1e6]; got 1e+308"),
    ({"integration.dt": 1e-5, "real_time_factor": 100.0}, "steps per wall second")])
def test_a_bad_start_value_is_refused_by_the_host(params, expected):
    """The node turns this refusal into its one `cannot start` line (test_simulator_hardening)."""
    with pytest.raises(ParameterRefused, match=re.escape(expected)):
        host_of(**params)


def test_a_lapse_is_logged_once_across_a_rebuild_that_keeps_the_command():
    """A constraint change moves the lapsed command to the new system: no second line."""
    host, out, wall = host_of(**{"effort.timeout": 0.2})
    assert host.effort([], [0.1, 0.2, 0.3])
    run_for(host, wall, 0.5)
    change(host, suslov__constraint=[0.0, 0.6, 0.8])
    settle(host, wall)
    run_for(host, wall, 0.5)
    lapses = [text for _, text in out.lines if "no command for effort.timeout" in text]
    assert lapses == ["eps/effort: no command for effort.timeout = 0.2 s; u = 0 from t = "
                      "0.2 s"]
    assert sum(n[1] == lapses[0] for n in out.notes) == 1
    assert host.effort([], [0.1, 0.2, 0.3])             # a new command lapses on its own
    run_for(host, wall, 0.5)
    assert sum("no command for effort.timeout" in text for _, text in out.lines) == 2

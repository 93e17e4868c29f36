"""The reversal detector on engine trajectories, against closed forms derived in docs/monitor.md.

No ROS here: a Simulation feeds the detector the way the monitor node does
(state, then the pose of the same sim time).  The node tests repeat the key
checks through DDS.
"""

import json
import math

import numpy as np
import pytest
from closed_forms import euler_half_period, suslov_rate, suslov_transit

from eps_ros import dynamics as eps
from eps_ros.dynamics import catalog
from eps_ros.dynamics.description import SCHEMA, DescriptionError, describe, read_description
from eps_ros.dynamics.reversal import ReversalDetector
from eps_ros.dynamics.simulation import Simulation

TOL = 0.05


def run(params, seconds, tolerance=TOL, dt=0.01):
    """Simulate ``seconds`` and return (events, SteadyLines) as the monitor would see them."""
    sim = Simulation(catalog.build(params), dt=dt, initial_omega=params.get("initial.omega"))
    lines = read_description(json.loads(json.dumps(describe(sim))))
    detector = ReversalDetector(lines, tolerance)
    events = []
    for _ in range(int(round(seconds / dt))):
        events += detector.observe_state(sim.t, sim.omega)
        if lines.group == "se2":
            events += detector.observe_pose(sim.t, math.remainder(sim.pose.yaw, 2 * math.pi))
        elif lines.group == "so3":
            events += detector.observe_pose(sim.t, sim.pose.q)
        sim.step()
    return events, lines


def kinds(events):
    return [e.kind for e in events]


def test_description_names_the_stability_of_both_halves():
    doc = describe(Simulation(catalog.build({"system": "euler_top"})))
    assert doc["schema"] == SCHEMA
    assert [m["stability"] for m in doc["steady_motions"]] == [
        ["stable", "stable"], ["stable", "stable"], ["unstable", "unstable"]]
    for m in doc["steady_motions"]:
        # K = 0: the field is quadratic, so the spectrum at -z is minus that at z (Theorem 2)
        plus = np.sort_complex([complex(*e) for e in m["eigenvalues"]])
        minus = np.sort_complex([-complex(*e) for e in m["eigenvalues_reversed"]])
        np.testing.assert_allclose(plus, minus, atol=1e-12)
    doc = describe(Simulation(catalog.build({"system": "suslov"})))
    assert doc["steady_motions"][0]["stability"] == ["asymptotically_stable", "unstable"]


@pytest.mark.parametrize("inertia", [
    [2.0, 0.0, 1.0, 0.0, 3.0, 0.8, 1.0, 0.8, 4.0],          # the catalog's default
    [1.0, 0.0, 0.0, 0.0, 2.0, 0.7, 0.0, 0.7, 3.0],          # I13 = 0
    [1.5, 0.0, -0.4, 0.0, 1.2, 0.3, -0.4, 0.3, 2.5],
])
def test_suslov_reversal_duration_and_e_folding_time_are_the_closed_form(inertia):
    events, lines = run({"system": "suslov", "suslov.inertia": inertia}, 60.0)
    assert kinds(events) == ["unstable_steady", "departure", "reversal"]
    unstable, departure, reversal = events
    rate = suslov_rate(np.array(inertia).reshape(3, 3), unstable.energy)
    np.testing.assert_allclose(unstable.values["e_folding_time"], 1.0 / rate, rtol=1e-10)
    # chi' = K sin chi: t = ln(tan(chi2/2) / tan(chi1/2)) / K, chi the kinetic angle
    np.testing.assert_allclose(reversal.values["duration"],
                               suslov_transit(rate, departure.angle, reversal.angle), rtol=1e-7)
    assert departure.angle >= TOL > reversal.angle
    assert reversal.half.stability == "asymptotically_stable"
    assert (reversal.values["from_line"], reversal.values["from_half"]) == (0, departure.half.half)
    assert reversal.half.sign == -departure.half.sign and "axis_turn" in reversal.values


SLEIGHS = [(0.4, 0.0), (0.4, 0.15), (-0.4, 0.0), (-0.3, -0.2)]


@pytest.mark.parametrize("xi,eta", SLEIGHS)
def test_sleigh_heading_change_is_A_times_the_swept_phase(xi, eta):
    m, J0 = 1.0, 0.3
    # on the unstable half-line (xi u < 0) with a tiny turning rate
    events, _ = run({"system": "chaplygin_sleigh", "sleigh.xi": xi, "sleigh.eta": eta,
                     "initial.omega": [-math.copysign(1.0, xi), 0.0, 1e-6]}, 60.0)
    assert kinds(events) == ["unstable_steady", "departure", "reversal"]
    _, departure, reversal = events
    A = math.sqrt(1.0 + J0 / (m * xi**2))
    # phi' / psi' = -A: the heading is linear in the kinetic angle (docs/monitor.md)
    turned = A * (math.pi - departure.angle - reversal.angle)
    np.testing.assert_allclose(abs(reversal.values["heading_change"]), turned, rtol=1e-7)
    assert abs(abs(reversal.values["heading_change"]) - math.pi * A) <= A * 2.2 * TOL
    # e-folding: the eigenvalue m xi u0 / (J0 + m xi^2) at u0 = sqrt(2T/m), xi u0 < 0
    u0 = math.sqrt(2 * events[0].energy / m)
    np.testing.assert_allclose(events[0].values["e_folding_time"],
                               (J0 + m * xi**2) / (m * abs(xi) * u0), rtol=1e-9)


def test_friction_sleigh_e_folding_time_is_the_corrected_polynomial_root():
    m, J0, xi, k = 1.0, 0.3, 0.4, 5.0
    events, _ = run({"system": "caratheodory_sleigh", "sleigh.friction": k,
                     "initial.omega": [-1.0, 0.0, 1e-6]}, 30.0)
    assert kinds(events) == ["unstable_steady", "departure", "reversal"]
    u0 = -math.sqrt(2 * events[0].energy / m)
    # lambda^2 J0/m + lambda k (J0 + m xi^2)/m^2 + xi u0 k/m (docs/paper.md, its (3.4) correction)
    roots = np.roots([J0 / m, k * (J0 + m * xi**2) / m**2, xi * u0 * k / m])
    np.testing.assert_allclose(events[0].values["e_folding_time"], 1.0 / roots.real.max(),
                               rtol=1e-9)


def test_euler_top_middle_axis_flips_every_half_period_and_never_reverses():
    omega0 = np.array([0.01, 1.0, 0.01])
    events, lines = run({"system": "euler_top", "initial.omega": omega0.tolist()}, 80.0)
    assert "reversal" not in kinds(events)
    flips = [e for e in events if e.kind == "flip"]
    departures = [e for e in events if e.kind == "departure"]
    assert len(flips) >= 3 and all(f.half.stability == "unstable" for f in flips)
    assert [f.half.sign for f in flips] == [(-1) ** (k + 1) for k in range(len(flips))]
    half = euler_half_period(np.array([1.0, 2.0, 3.0]), omega0)
    np.testing.assert_allclose(np.diff([d.t for d in departures]), half, atol=0.011)


def test_euler_top_near_the_long_axis_reports_nothing():
    events, _ = run({"system": "euler_top", "initial.omega": [0.02, 0.02, 1.0]}, 60.0)
    assert events == []


def test_starting_near_the_stable_half_reports_nothing():
    d = describe(Simulation(catalog.build({"system": "suslov"})))["steady_motions"][0]
    start = np.array(d["direction"]) + np.array([0.01, 0.01, 0.0])
    events, _ = run({"system": "suslov", "initial.omega": start.tolist()}, 30.0)
    assert events == []


def test_nearest_half_and_its_kinetic_angle():
    sim = Simulation(catalog.build({"system": "suslov"}))
    lines = read_description(describe(sim))
    I = lines.inertia  # noqa: E741 (the paper's name)
    rng = np.random.default_rng(3)
    for _ in range(50):
        w = sim.system.project(rng.standard_normal(3))
        half, angle, energy = lines.nearest(w)
        d = half.direction
        arccos = math.acos(w @ I @ d / math.sqrt((w @ I @ w) * (d @ I @ d)))
        assert abs(angle - arccos) < 1e-12 and angle <= math.pi / 2 + 1e-12
        assert energy == pytest.approx(0.5 * w @ I @ w)
    # accurate where arccos is not: 1e-9 rad off the line
    d = lines.halves[0].direction
    perp = sim.system.project(np.cross(d, [0, 0, 1.0]))
    perp -= (perp @ I @ d) / (d @ I @ d) * d
    w = d + 1e-9 * perp / math.sqrt(perp @ I @ perp) * math.sqrt(d @ I @ d)
    assert lines.nearest(w)[1] == pytest.approx(1e-9, rel=1e-6)
    assert lines.nearest(np.zeros(3)) is None


def good_description():
    return json.loads(json.dumps(describe(Simulation(catalog.build({"system": "suslov"})))))


@pytest.mark.parametrize("edit,reason", [
    (lambda d: d.pop("schema"), "unknown description schema"),
    (lambda d: d.update(schema="eps_ros/description/99"), "unknown description schema"),
    (lambda d: d.pop("inertia"), "lacks 'inertia'"),
    (lambda d: d.update(inertia=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]), "positive definite"),
    (lambda d: d["steady_motions"][0].update(stability=["wobbly", "stable"]), "wobbly"),
    (lambda d: d["steady_motions"][0].update(direction=[1.0, "x", 0.0]), "malformed"),
    (lambda d: d["steady_motions"][0].update(direction=[0.0, 0.0]), "direction must be 3"),
    (lambda d: d.update(revision="3"), "revision must be an integer"),
    (lambda d: d.update(structure_constants=[[1, 2], [3, 4]]), "invalid"),
    # what a forecast integrates the model with
    (lambda d: d.update(method="euler"), "method must be one of gauss4"),
    (lambda d: d.update(dt=0.0), "dt a positive number"),
    (lambda d: d.update(dt=float("inf")), "dt a positive number"),
    (lambda d: d.update(parameters={"noise.process": -1.0}), r"noise.process must be a number"),
    (lambda d: d.update(parameters={"noise.process": "loud"}), r"noise.process must be a number"),
])
def test_malformed_descriptions_are_refused_with_the_reason(edit, reason):
    doc = good_description()
    edit(doc)
    with pytest.raises(DescriptionError, match=reason):
        read_description(doc)
    with pytest.raises(DescriptionError, match="not a JSON object"):
        read_description([1, 2])


def test_all_steady_system_is_not_trackable():
    # Suslov with a along an eigenvector of I: every omega is steady (after eq. 1.7)
    doc = json.loads(json.dumps(describe(Simulation(catalog.build(
        {"system": "suslov", "suslov.inertia": [1, 0, 0, 0, 2, 0, 0, 0, 3]})))))
    lines = read_description(doc)
    assert doc["all_steady"] and not lines.trackable
    detector = ReversalDetector(lines)
    assert detector.observe_state(0.0, [1.0, 0.0, 0.0]) == []


@pytest.mark.parametrize("system,seconds", [("suslov", 30.0), ("chaplygin_sleigh", 15.0)])
def test_lazy_poses_are_decoded_only_when_needed_and_give_the_same_numbers(system, seconds):
    eager, lines = run({"system": system}, seconds)
    sim = Simulation(catalog.build({"system": system}))
    detector = ReversalDetector(lines, TOL)
    decoded, lazy = [], []
    for k in range(int(round(seconds / 0.01))):
        lazy += detector.observe_state(sim.t, sim.omega)
        pose = sim.pose.q if system == "suslov" else math.remainder(sim.pose.yaw, 2 * math.pi)
        lazy += detector.observe_pose(sim.t, lambda p=pose, k=k: decoded.append(k) or p)
        sim.step()
    assert [(e.kind, e.t, e.values) for e in lazy] == [(e.kind, e.t, e.values) for e in eager]
    departure, arrival = (e for e in lazy if e.kind in ("departure", "reversal"))
    if system == "suslov":     # two poses per transit
        assert len(decoded) == 2
    else:                      # the yaw is unwrapped from departure to arrival
        assert len(decoded) == int(round((arrival.t - departure.t) / 0.01)) + 1


def test_transition_to_another_line_matches_an_independent_integration():
    """A random p = 3 system (so(4) or e(3) with three constraints) whose unstable half
    flows to a different line (seed found by a search over random systems)."""
    from random_systems import random_system
    from scipy.integrate import solve_ivp

    from eps_ros.dynamics.catalog import Model
    from eps_ros.dynamics.steady_motions import steady_motions

    system = random_system(np.random.default_rng(30), 3)
    sim = Simulation(Model("custom", system, None), dt=0.01)
    lines = read_description(json.loads(json.dumps(describe(sim))))
    detector = ReversalDetector(lines, TOL)
    events, states = [], {}
    for _ in range(6000):
        states[sim.t] = sim.omega.copy()
        events += detector.observe_state(sim.t, sim.omega)
        sim.step()
    assert kinds(events)[:3] == ["unstable_steady", "departure", "transition"]
    _, departure, transition = events[:3]
    assert transition.half.line != departure.half.line
    assert transition.values["from_line"] == departure.half.line
    assert "axis_turn" not in transition.values             # no pose for a custom algebra
    assert len(steady_motions(system).lines) == 3
    # (1.3)-(1.4) written out from the structure constants, integrated by scipy
    c, inertia, A = system.algebra.c, system.inertia, system.constraints
    inv = np.linalg.inv(inertia)

    def field(_, w):
        force = np.einsum("jik,k,j->i", c, inertia @ w, w)
        lam = -np.linalg.solve(A @ inv @ A.T, A @ inv @ force)
        return inv @ (force + A.T @ lam)

    others = [h for h in lines.halves if h.line != departure.half.line]

    def near_other(_, w):
        return min(lines.angle(w, h) for h in others) - TOL
    near_other.terminal, near_other.direction = True, -1
    sol = solve_ivp(field, (0.0, 100.0), states[departure.t], method="DOP853", rtol=1e-11,
                    atol=1e-12, events=near_other)
    assert sol.status == 1
    w_end = sol.y_events[0][0]
    arrived = min(others, key=lambda h: lines.angle(w_end, h))
    assert arrived.key == transition.half.key
    assert abs(sol.t_events[0][0] - transition.values["duration"]) <= 0.01 + 1e-6


def feed(detector, sim, seconds, dt=0.01, skip=None):
    """Step ``sim`` for ``seconds``, feeding states (and poses) except those in ``skip``."""
    events = []
    for _ in range(int(round(seconds / dt))):
        if skip is None or not skip[0] <= sim.t < skip[1]:
            events += detector.observe_state(sim.t, sim.omega)
            events += detector.observe_pose(sim.t, sim.pose.q)
        sim.step()
    return events


def suslov_detector():
    sim = Simulation(catalog.build({"system": "suslov"}), dt=0.01)
    lines = read_description(json.loads(json.dumps(describe(sim))))
    return sim, ReversalDetector(lines, TOL)


def test_missing_states_during_a_transit_are_a_gap_and_never_a_measured_reversal():
    """States lost mid-transit before the crossing: the departure's transit is dropped.
    The motion seen again on the unstable half's side has that half as its origin: its
    crossing after the gap is a reversal, reported without a duration (departed false)."""
    sim, detector = suslov_detector()
    events = feed(detector, sim, 8.0)             # departure at t = 3.48 s
    assert kinds(events) == ["unstable_steady", "departure"]
    # 1.5 s of states lost mid-transit (a partition): the arrival is not measured
    events = feed(detector, sim, 40.0, skip=(8.0, 9.5))
    assert kinds(events) == ["gap", "reversal"]
    gap, seen = events
    assert gap.values["reason"] == "sim_time_jump" and gap.values["transit_dropped"]
    assert gap.t == pytest.approx(7.99) and gap.values["resumed_at"] == pytest.approx(9.5)
    assert gap.values["gap_seconds"] == pytest.approx(1.51)
    assert seen.values["departed"] is False and "duration" not in seen.values
    assert seen.values["crossing_time"] > 9.5 and seen.half.stability == "asymptotically_stable"
    # tracking resumed: omega -> -omega (eps/reverse) brings a reversal with the closed form
    sim.reverse()
    events = feed(detector, sim, 60.0)
    assert kinds(events) == ["unstable_steady", "departure", "reversal"]
    unstable, departure, reversal = events
    rate = suslov_rate(np.array(catalog.defaults()["suslov.inertia"]).reshape(3, 3),
                       unstable.energy)
    np.testing.assert_allclose(reversal.values["duration"],
                               suslov_transit(rate, departure.angle, reversal.angle), rtol=1e-7)


def test_a_silence_the_node_saw_restarts_tracking_and_the_next_transit_is_measured():
    sim, detector = suslov_detector()
    events = feed(detector, sim, 1.0)
    assert kinds(events) == ["unstable_steady"]
    last_t = sim.t - 0.01
    events = detector.gap(last_t)                 # no state for a while, nothing lost
    assert kinds(events) == ["gap"] and events[0].values["reason"] == "silence"
    assert not events[0].values["transit_dropped"] and events[0].t == last_t
    assert math.isnan(events[0].values["gap_seconds"])
    events = feed(detector, sim, 60.0)
    assert kinds(events) == ["unstable_steady", "departure", "reversal"]
    # on the stable half now: a gap says where it was, with no transit to drop
    (gap,) = detector.gap(sim.t - 0.01)
    assert gap.half.stability == "asymptotically_stable" and not gap.values["transit_dropped"]
    assert detector.gap(sim.t - 0.01) == []      # right after: nothing tracked to speak of


def test_a_new_publish_spacing_announced_by_a_revision_is_not_a_gap():
    sim, detector = suslov_detector()
    assert kinds(feed(detector, sim, 2.0)) == ["unstable_steady"]
    doc = describe(sim)
    doc["revision"] = 1                           # publish_rate 100 -> 10 Hz
    detector.set_lines(read_description(json.loads(json.dumps(doc))))
    events = []
    for _ in range(400):
        for _ in range(10):
            sim.step()
        events += detector.observe_state(sim.t, sim.omega)
    assert "gap" not in kinds(events) and "reversal" in kinds(events)


def test_a_gap_before_anything_is_tracked_says_nothing():
    _, detector = suslov_detector()
    assert detector.gap(0.0) == []


def test_states_stamped_close_together_do_not_make_the_next_ordinary_step_a_gap():
    """A late timer that fires twice in a row stamps two states 1/10 of a period apart.

    A run of such states pulls the running estimate of the spacing down; with the
    spacing the description gives (real_time_factor / publish_rate) as its floor, the
    next ordinary step is no gap, and a real hole still is.  (At 10 Hz: every step
    here is over GAP_MIN, below which no step is a gap.)
    """
    sim = Simulation(catalog.build({"system": "suslov"}), dt=0.01)
    doc = describe(sim, parameters={"publish_rate": 10.0, "real_time_factor": 1.0})
    bare = {k: v for k, v in doc.items() if k != "parameters"}
    stamps = [0.1 * k for k in range(20)]
    stamps += [stamps[-1] + 0.01 * k for k in range(1, 13)]           # twelve bunched states
    stamps += [stamps[-1] + 0.1 * k for k in range(1, 20)]            # the ordinary spacing
    described, undescribed = (ReversalDetector(read_description(json.loads(json.dumps(d))),
                                               TOL) for d in (doc, bare))
    assert read_description(doc).state_spacing == 0.1
    w = sim.omega
    seen = {id(d): [] for d in (described, undescribed)}
    for t in stamps:
        for d in (described, undescribed):
            seen[id(d)] += [e.kind for e in d.observe_state(t, w)]
    assert "gap" not in seen[id(described)]
    assert "gap" in seen[id(undescribed)]             # what a stream estimate alone says
    hole = stamps[-1] + 2.0                           # 20 spacings: states were lost
    assert "gap" in [e.kind for e in described.observe_state(hole, w)]


def test_a_kHz_sensor_that_loses_a_few_messages_has_no_gap():
    """A 10 kHz stream that loses 1 to 150 messages at a time (a best-effort subscriber's
    stall): no hole shorter than GAP_MIN (20 ms) is a gap, one by one or in a block; a
    hole of 0.1 s (1000 messages) is."""
    sim = Simulation(catalog.build({"system": "suslov"}), dt=0.01)
    lines = read_description(json.loads(json.dumps(describe(sim))))
    rng = np.random.default_rng(4)
    stamps, t = [], 0.0
    for _ in range(3000):
        t += 1e-4 * (1 + (rng.integers(1, 150) if rng.random() < 0.01 else 0))
        stamps.append(t)
    stamps.append(stamps[-1] + 0.1)
    w = np.tile(sim.omega, (len(stamps), 1))
    one = ReversalDetector(lines, TOL)
    kinds = [e.kind for t, x in zip(stamps, w) for e in one.observe_state(t, x)]
    block = ReversalDetector(lines, TOL).observe_states(stamps, w)
    assert kinds == [e.kind for e in block] and kinds.count("gap") == 1, kinds
    gap = next(e for e in block if e.kind == "gap")
    assert gap.t == stamps[-2], (gap.t, stamps[-2])


def test_a_restarts_states_before_its_late_description_are_tracked_again():
    """A trajectory restarted at trajectory_start = 30 s whose description comes after its
    first ten states (another topic, delayed): the events of the new revision are those of
    a detector that had the description first, starting at the restart's first state.  The
    old trajectory's last state, whose whole-ns stamp lies 0.3 ns after trajectory_start,
    is not taken for the new one's."""
    sim = Simulation(catalog.build({"system": "suslov"}), dt=0.01)
    doc = json.loads(json.dumps(describe(sim)))
    first = {**doc, "revision": 0, "recording_id": "r", "trajectory_start": 0.0}
    restarted = {**doc, "revision": 1, "recording_id": "r", "trajectory_start": 30.0}
    before, after = [], []
    for _ in range(2000):
        before.append((sim.t, sim.omega.copy(), tuple(sim.pose.q)))
        sim.step()
    # the old trajectory's last state, stamped at trajectory_start rounded up to the ns;
    # near the unstable half (as its start was), it would open the new revision's events
    before.append((30.0 + 3e-10, before[0][1], before[0][2]))
    sim.reset()
    for k in range(2500):
        after.append((30.0 + 0.01 * (k + 1), sim.omega.copy(), tuple(sim.pose.q)))
        sim.step()

    def run(late):
        detector = ReversalDetector(read_description(first))
        for t, w, q in before:
            detector.observe_state(t, w)
            detector.observe_pose(t, q)
        events = []
        if not late:
            events += detector.set_lines(read_description(restarted))
        for k, (t, w, q) in enumerate(after):
            if late and k == 10:
                events += detector.set_lines(read_description(restarted))
            new = detector.observe_state(t, w) + detector.observe_pose(t, q)
            events += new if not late or k >= 10 else []
        return [(e.kind, e.t, e.values) for e in events if e.revision == 1]

    on_time = run(late=False)
    assert [kind for kind, _, _ in on_time][:3] == ["unstable_steady", "departure", "reversal"]
    assert on_time[0][1] == after[0][0]
    assert run(late=True) == on_time


def _fed(path, lines, chunk, **detector):
    """Return the events of a trajectory fed one state (chunk None) or a block at a time."""
    detector = ReversalDetector(lines, **detector)
    group, columns = lines.group, path.pose_columns
    poses = None
    if group == "se2":
        poses = np.array([math.remainder(y, 2.0 * math.pi)
                          for y in path.pose[:, columns.index("yaw")]])
    elif group == "so3":
        poses = np.asarray(path.pose, dtype=float)
    events = []
    if chunk is None:
        for k, (t, omega) in enumerate(zip(path.t, path.omega)):
            events += detector.observe_state(t, omega)
            if poses is not None:
                events += detector.observe_pose(t, poses[k] if group == "se2" else
                                                tuple(poses[k]))
        return events
    for a in range(0, len(path.t), chunk):
        events += detector.observe_states(path.t[a:a + chunk], path.omega[a:a + chunk],
                                          None if poses is None else poses[a:a + chunk])
    return events


def _keyed(events):
    return [(e.kind, e.t, e.half.key, e.angle, e.energy, e.revision, sorted(e.values.items()))
            for e in events]


@pytest.mark.parametrize("system, seconds, noise", [
    ("suslov", 30.0, 0.0), ("chaplygin_sleigh", 40.0, 0.0), ("euler_top", 60.0, 0.0),
    ("caratheodory_sleigh", 40.0, 0.0), ("suslov_son", 30.0, 0.0),
    ("euler_top", 60.0, 0.05), ("chaplygin_sleigh", 40.0, 0.03)])
def test_a_block_of_states_gives_the_events_of_the_states_one_by_one(system, seconds, noise):
    """observe_states over blocks of 1, 7, 500 and all the states reports what
    observe_state does state by state, key by key and to the last bit: with the
    tolerance and dwell at their defaults and wide, on every catalog group (poses
    included), under process noise (a motion chattering at the tolerance)."""
    path = eps_trajectory(system, seconds, noise)
    lines = read_description(path.description)
    for detector in ({}, {"angle_tolerance": 0.2, "dwell_time": 0.3}):
        expected = _keyed(_fed(path, lines, None, **detector))
        assert expected, (system, detector)
        for chunk in (1, 7, 500, len(path.t)):
            assert _keyed(_fed(path, lines, chunk, **detector)) == expected, (chunk, detector)


def eps_trajectory(system, seconds, noise):
    return eps.trajectory(catalog.catalog_model(system), seconds, process_noise=noise, seed=3)


def test_a_block_with_a_gap_and_a_restart_in_it_is_the_states_one_by_one():
    """A hole in sim time (a gap) and time running backwards (a restart) inside one
    block are found where the one-state path finds them, with the same events."""
    path = eps.trajectory(catalog.catalog_model("suslov"), 30.0)
    lines = read_description(path.description)
    keep = (path.t < 4.0) | (path.t > 6.0)            # a 2 s hole during the transit
    t = np.concatenate([path.t[keep], path.t[:800]])   # then the run again from 0
    omega = np.concatenate([path.omega[keep], path.omega[:800]])
    one = ReversalDetector(lines)
    expected = [e for k in range(len(t)) for e in one.observe_state(t[k], omega[k])]
    assert "gap" in [e.kind for e in expected]
    block = ReversalDetector(lines)
    assert _keyed(block.observe_states(t, omega)) == _keyed(expected)


def test_a_transit_seen_crossing_is_reported_at_a_gap_or_the_end_without_its_arrival():
    """The Suslov top's reversal cut short after its crossing, while the stable half holds
    it: a gap (states lost) and the stream's end each report the reversal with arrived
    false, the crossing_time of the whole run's reversal (the same states before it), and
    none of the numbers only the arrival gives.  So does an end just 0.15 rad past the
    hyperplane, not yet held.  Cut before the crossing: nothing."""
    sim, detector = suslov_detector()
    whole = feed(detector, sim, 40.0)
    reversal = next(e for e in whole if e.kind == "reversal")
    crossing, arrival = reversal.values["crossing_time"], reversal.t
    cut = arrival - 0.5
    # just past the crossing: 0.15 rad beyond the hyperplane, far from the stable half still
    sim, probe_detector = suslov_detector()
    origin = next(e for e in whole if e.kind == "departure").half
    states = []
    while sim.t < arrival:
        states.append((sim.t, sim.omega.copy()))
        sim.step()
    just = next(t for t, w in states if t > crossing and
                probe_detector.lines.cosine(w, origin) < -math.sin(0.15)) + 0.01
    for ending in ("gap", "end", "before", "just"):
        sim, detector = suslov_detector()
        stop = {"before": crossing - 0.5, "just": just}.get(ending, cut)
        events = feed(detector, sim, stop)
        assert (detector.bound_for() is not None) == (ending in ("gap", "end")), ending
        if ending == "just":
            ending = "end"
        if ending == "gap":
            events = feed(detector, sim, 2.0, skip=(stop, stop + 1.0))
        else:
            events = detector.end()
        turns = [e for e in events if e.kind in ("reversal", "flip", "transition")]
        if ending == "before":
            assert turns == [], turns
            continue
        assert len(turns) == 1 and turns[0].kind == "reversal", events
        cut_short = turns[0]
        assert cut_short.values["arrived"] is False and "duration" not in cut_short.values
        assert cut_short.values["crossing_time"] == crossing
        assert cut_short.half.key == reversal.half.key and cut_short.t < arrival
        if ending == "gap":
            assert kinds(events)[:2] == ["reversal", "gap"]
            assert not events[1].values["transit_dropped"]

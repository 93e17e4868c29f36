"""The monitor's forecast of the next turn, against closed forms, the outcome and noise.

Expected values: the Suslov top's phase equation chi' = K sin chi and the Euler top's
elliptic-function solution (test/closed_forms.py, each checked against DOP853 here
first), the turn an independent DOP853 integration reaches, and the calibration of
the 5-95 % interval over seeded noisy runs.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from eps_ros import dynamics as eps
from eps_ros.dynamics.description import read_description
from eps_ros.dynamics.forecast import (
    Forecaster,
    ForecastScore,
    landing,
    order_quantile,
)
from eps_ros.dynamics.integrators import METHODS, make_method
from eps_ros.dynamics.simulation import ensemble

sys.path.insert(0, str(Path(__file__).parent))
from closed_forms import euler_crossing_time, suslov_rate  # noqa: E402
from random_systems import random_system  # noqa: E402

TURNS = ("reversal", "flip", "transition")


def _forecasts(events):
    return [e for e in events if "forecast_crossing" in e.values]


def _until_first_turn(lines, t, omega, forecaster, **detector):
    """Feed the states to a detector with ``forecaster``, as one block; return the events
    to the first turn."""
    detector = eps.ReversalDetector(lines, forecaster=forecaster, **detector)
    return detector.observe_states(t, omega, until=lambda _, events: any(
        e.kind in TURNS for e in events))


def test_the_suslov_tops_forecast_crossing_is_its_closed_form():
    """From each forecast state at phase chi0 from the unstable half, chi' = K sin chi
    reaches the hyperplane chi = pi/2 after -ln tan(chi0 / 2) / K: the forecast says so to
    1e-6 relative, and the reversal then comes as forecast."""
    model = eps.catalog_model("suslov")
    inertia = model.system.inertia
    path = eps.trajectory(model, 30.0, dt=0.01)
    lines = read_description(path.description)
    unstable = next(h for h in lines.halves if h.stability == "unstable")
    angles = np.array([lines.angle(w, unstable) for w in path.omega])
    # runs started from the wobble a real body has (0.1, 0.3 rad): a forecast event each
    starts = [path.omega[np.argmax(angles > a)] for a in (0.1, 0.3)]
    runs = [path] + [eps.trajectory(model, 30.0, initial_omega=w, dt=0.01) for w in starts]
    checked = 0
    for run in runs:
        events = eps.reversal_events(run)
        kinds = [e.kind for e in events]
        assert "reversal" in kinds, kinds
        for event in _forecasts(events):
            if event.t > run.t[-1] - 20.0:
                continue            # its turn is beyond this run
            rate = suslov_rate(inertia, event.energy)
            transit = -math.log(math.tan(event.angle / 2.0)) / rate
            assert event.values["forecast_kind"] == "reversal"
            assert (event.values["forecast_line"], event.values["forecast_half"]) == \
                (unstable.line, "+1" if unstable.sign < 0 else "-1")
            assert event.values["forecast_crossing"] - event.t == \
                pytest.approx(transit, rel=1e-6), event
            checked += 1
        assert kinds[0] in ("forecast", "unstable_steady")
        reversal = next(e for e in events if e.kind == "reversal")
        assert reversal.values["forecast_landed"] is True
        # the detector's crossing is linear between states 10 ms apart: close, not exact
        assert abs(reversal.values["forecast_error"]) < 1e-4
    assert checked >= 4


def test_the_euler_tops_forecast_is_jacobis_solution_and_its_axis_turn_the_measured():
    """Near the middle axis, the time to the crossing (omega_2 = 0) is (2K - F(phi0, k))
    / lambda; the forecast from each event's state equals it to 1e-6 relative, and the
    forecast axis turn is the one the flip then measures."""
    moments = np.array([1.0, 2.0, 3.0])
    i1, i2, i3 = moments

    def field(_, w):
        return [(i2 - i3) * w[1] * w[2] / i1, (i3 - i1) * w[2] * w[0] / i2,
                (i1 - i2) * w[0] * w[1] / i3]

    def crossing(_, w):
        return w[1]
    crossing.terminal = True
    rng = np.random.default_rng(5)
    for _ in range(8):      # the closed form itself, both cases M^2 <> 2 h I2, every sign
        w0 = rng.standard_normal(3) * [0.3, 1.0, 0.3]
        sol = solve_ivp(field, (0.0, 200.0), w0, method="DOP853", rtol=1e-13, atol=1e-14,
                        events=crossing)
        assert euler_crossing_time(moments, w0) == pytest.approx(sol.t_events[0][0], rel=1e-10)

    model = eps.catalog_model("euler_top")
    checked = 0
    for start in ([0.01, 1.0, 0.01], [0.2, 1.0, -0.05], [-0.05, -1.0, 0.2]):
        path = eps.trajectory(model, 40.0, initial_omega=start, dt=0.01)
        events = eps.reversal_events(path)
        flips = [e for e in events if e.kind == "flip"]
        assert flips, [e.kind for e in events]
        for event in _forecasts(events):
            if event.t > path.t[-1] - 15.0:
                continue
            k = int(round(event.t / 0.01))
            assert path.t[k] == event.t
            expected = euler_crossing_time(moments, path.omega[k])
            assert event.values["forecast_kind"] == "flip"
            assert event.values["forecast_crossing"] - event.t == \
                pytest.approx(expected, rel=1e-6), event
            checked += 1
        for flip in flips:
            forecast = [e for e in _forecasts(events) if e.t < flip.t][-1]
            assert flip.values["forecast_landed"] is True
            assert forecast.values["forecast_axis_turn"] == \
                pytest.approx(flip.values["axis_turn"], abs=1e-6)
    assert checked >= 6


def test_the_sleighs_forecast_heading_change_is_the_measured_one_and_a_pi_a():
    """The Chaplygin sleigh (E(2)): the departure's forecast turns the heading by what
    the reversal then measures, A (pi - alpha_d - alpha_a) with A^2 = 1 + J0 / (m xi^2)
    (docs/monitor.md), and lands on the opposite half."""
    sleigh = eps.catalog_model("chaplygin_sleigh", {"sleigh.xi": 0.4, "sleigh.inertia": 0.3})
    path = eps.trajectory(sleigh, 40.0, initial_omega=[-1.0, 0.0, 1e-6])
    events = eps.reversal_events(path)
    departure = next(e for e in events if e.kind == "departure")
    reversal = next(e for e in events if e.kind == "reversal")
    a = math.sqrt(1.0 + 0.3 / (1.0 * 0.4 ** 2))
    expected = a * (math.pi - departure.angle - reversal.angle)
    assert abs(reversal.values["heading_change"]) == pytest.approx(expected, rel=1e-6)
    assert departure.values["forecast_heading_change"] == \
        pytest.approx(reversal.values["heading_change"], abs=1e-9)
    assert departure.values["forecast_kind"] == "reversal"
    assert reversal.values["forecast_landed"] is True


def test_a_flip_on_a_family_is_forecast_onto_the_family_though_it_arrives_beyond_the_horizon():
    """The free so(4) body (config/systems/free_so4.yaml) leaves its unstable family member
    and flips onto the opposite member: the crossing comes 18 s after the departure, the
    arrival 37 s after it.  With a horizon of 30 s the forecast still names the family
    and the crossing (the arrival may take as long again); with 15 s it says no turn,
    and the flip then says that forecast missed nothing (it crossed beyond 15 s)."""
    model = eps.custom_model(str(Path(__file__).parents[1] / "config" / "systems" /
                                 "free_so4.yaml"))
    path = eps.trajectory(model, 46.0, dt=0.01)
    events = eps.reversal_events(path)
    departure = next(e for e in events if e.kind == "departure")
    flip = next(e for e in events if e.kind == "flip")
    assert flip.values["crossing_time"] - departure.t < 30.0 < flip.t - departure.t
    assert departure.values["forecast_family"] == flip.half.family
    assert departure.values["forecast_kind"] == "flip"
    assert flip.values["forecast_landed"] is True
    assert abs(flip.values["forecast_error"]) < 1e-6
    short = eps.reversal_events(path, horizon=15.0)
    assert next(e for e in short if e.kind == "departure").values["forecast_kind"] == "none"
    assert next(e for e in short if e.kind == "flip").values["forecast_missed"] is False


def test_with_several_lines_the_forecast_lands_where_the_motion_does():
    """A random p = 3 system with three steady lines (two asymptotically stable halves,
    four unstable ones): from 60 random starts near an unstable half, the forecast of
    the first state names the half that an independent DOP853 integration reaches,
    whether a reversal or a transition to another line."""
    rng = np.random.default_rng(4)
    system = random_system(rng, 3)
    steady = eps.steady_motions(system)
    assert len(steady.lines) == 3
    model = eps.model_of(system)
    lines = read_description(eps.describe(eps.Simulation(model, initial_omega=steady.lines[0]
                                                         .omega, steady=steady)))
    unstable = [h for h in lines.halves if h.stability == "unstable"]
    inertia = system.inertia
    rng = np.random.default_rng(7)
    outcomes = []
    forecaster = Forecaster(60.0)
    for _ in range(60):
        d = unstable[rng.integers(len(unstable))].direction
        v = system.full_omega(rng.standard_normal(system.p))
        v -= (v @ inertia @ d) / (d @ inertia @ d) * d
        a = rng.uniform(0.06, 0.3)         # beyond the tolerance, held by the half
        w = math.cos(a) * d / math.sqrt(d @ inertia @ d) + \
            math.sin(a) * v / math.sqrt(v @ inertia @ v)
        ts = np.arange(0.0, 45.0, 0.01)
        sol = solve_ivp(lambda _, z: system.field(z), (0.0, ts[-1]),
                        system.reduce_omega(w * math.sqrt(2.0)), method="DOP853",
                        rtol=1e-11, atol=1e-12, t_eval=ts)
        events = _until_first_turn(lines, sol.t, system.full_omega(sol.y.T), forecaster)
        turns = [e for e in events if e.kind in TURNS]
        if not turns:
            continue
        first = _forecasts(events)[0]
        assert first.kind == "forecast" and first.t == 0.0
        predicted = f"{first.values['forecast_line']}:{first.values['forecast_half']}"
        outcomes.append((predicted, landing(turns[0].half), turns[0].kind))
        assert turns[0].values["forecast_landed"] is (predicted == landing(turns[0].half))
    assert len(outcomes) >= 50
    assert all(p == reached for p, reached, _ in outcomes), outcomes
    # not one answer for all: several halves and both kinds of turn are reached
    assert len({reached for _, reached, _ in outcomes}) >= 3
    assert {kind for _, _, kind in outcomes} == {"reversal", "transition"}


def test_a_noisy_forecasts_interval_holds_the_crossing_nine_times_in_ten():
    """The Chaplygin sleigh under process noise, 200 seeded runs from 0.1 rad off its
    unstable steady motion: the 5-95 % interval of the departure's forecast (19 members
    under the described noise: the 1st and 19th of them, which a further draw falls
    between with probability 18 / 20) holds the crossing the run then reaches in
    90 % +- 5 % of them."""
    model = eps.catalog_model("chaplygin_sleigh")
    dt, sigma = 0.02, 0.02
    path = eps.trajectory(model, dt, dt=dt)
    lines = read_description(path.description)
    unstable = next(h for h in lines.halves if h.stability == "unstable").direction
    inertia = model.system.inertia
    # the one admissible direction kinetically orthogonal to it (p = 2: z with M z_u . z = 0)
    system = model.system
    m_u = system.M @ system.reduce_omega(unstable)
    v = system.full_omega(np.array([-m_u[1], m_u[0]]))
    start = math.cos(0.1) * unstable + math.sin(0.1) * v * math.sqrt(
        (unstable @ inertia @ unstable) / (v @ inertia @ v))
    assert lines.angle(start, lines.nearest(unstable)[0]) == pytest.approx(0.1)
    forecaster = Forecaster(15.0, members=19)
    inside, errors = [], []
    # the 200 runs as one batch: each member takes its own draws, as a plant run with its
    # own seed would (test_a_noisy_ensemble_member_is_the_plants_own_noisy_run)
    path = eps.trajectory(model, dt, initial_omega=start, dt=dt, process_noise=sigma, seed=1)
    lines = read_description(path.description)
    assert lines.process_noise == sigma and lines.integration == ("gauss4", dt)
    t, runs = eps.ensemble(system, np.tile(start, (200, 1)), 10.0, dt=dt, process_noise=sigma,
                           seed=1)
    for run in range(200):
        events = _until_first_turn(lines, t, runs[:, run], forecaster)
        assert [e.kind for e in events] == ["forecast", "departure", "reversal"], \
            [(e.kind, e.t, e.angle) for e in events]
        forecast, turn = events[1], events[2]
        assert forecast.values["forecast_members"] == 19
        shares = json.loads(forecast.values["forecast_lands"])
        assert sum(shares.values()) == pytest.approx(1.0)
        assert forecast.values["forecast_low"] <= forecast.values["forecast_crossing"] <= \
            forecast.values["forecast_high"]
        inside.append(turn.values["forecast_inside"])
        errors.append(turn.values["forecast_error"])
        assert turn.values["forecast_error"] == \
            turn.values["crossing_time"] - forecast.values["forecast_crossing"]
    share = float(np.mean(inside))
    print(f"calibration: {share:.3f} inside, median |error| {np.median(np.abs(errors)):.4f} s")
    assert 0.85 <= share <= 0.95, share
    # the interval is not trivially wide: the median error is a fraction of the transit
    assert np.median(np.abs(errors)) < 0.5


def test_a_noisy_ensemble_member_is_the_plants_own_noisy_run():
    """One member under noise with seed s takes the draws the plant takes with seed s:
    ensemble(process_noise, seed) and trajectory(process_noise, seed) agree to rounding."""
    model = eps.catalog_model("suslov")
    path = eps.trajectory(model, 5.0, dt=0.01, process_noise=0.1, seed=42)
    t, omega = ensemble(model.system, path.omega[:1], 5.0, dt=0.01, process_noise=0.1,
                        seed=42)
    np.testing.assert_allclose(omega[:, 0, :], path.omega, rtol=1e-9, atol=1e-12)
    assert np.abs(path.noise).max() > 0.1
    # members draw their own noise: two members from one start part ways
    _, two = ensemble(model.system, np.repeat(path.omega[:1], 2, axis=0), 5.0, dt=0.01,
                      process_noise=0.1, seed=42)
    assert np.abs(two[-1, 0] - two[-1, 1]).max() > 1e-3
    # a force per member (force_each) on every batch path, the Gauss sweep and its Newton
    # fallback included, is each member's own force (force on the one-state path)
    rng = np.random.default_rng(1)
    Z = rng.standard_normal((3, model.system.p))
    b = rng.standard_normal((3, model.system.p))
    for name in METHODS:
        batch, single = make_method(name, model.system), make_method(name, model.system)
        batch.force_each(b)
        steps = [batch.step_batch(Z, 0.05)]
        if name.startswith("gauss"):
            steps.append(batch._newton(Z, 0.05))
        for i in range(3):
            single.force(b[i])
            for stepped in steps:
                np.testing.assert_allclose(stepped[i], single.step(Z[i], 0.05), rtol=1e-11,
                                           atol=1e-13)


def test_beyond_the_horizon_nothing_is_guessed_and_a_settled_motion_is_said_so():
    """A motion on the Suslov top's asymptotically stable half is forecast to stay (it has
    settled); the Euler top about its long axis has no turn within the horizon; a horizon
    shorter than the turn says so rather than guessing."""
    suslov = eps.catalog_model("suslov")
    doc = eps.trajectory(suslov, 0.01).description
    stable = next((np.array(m["direction"]) * (1 if m["stability"][0] ==
                                               "asymptotically_stable" else -1))
                  for m in doc["steady_motions"])
    events = eps.reversal_events(eps.trajectory(suslov, 2.0, initial_omega=stable))
    assert events[0].kind == "forecast"
    assert events[0].values["forecast_crossing"] == math.inf
    assert events[0].values["forecast_settled"] is True
    top = eps.catalog_model("euler_top")
    events = eps.reversal_events(eps.trajectory(top, 2.0, initial_omega=[0.02, 0.02, 1.0]),
                                 horizon=10.0)
    assert [e.kind for e in events] == ["forecast"]
    assert events[0].values["forecast_crossing"] == math.inf
    assert events[0].values["forecast_settled"] is False
    assert events[0].values["forecast_horizon"] == pytest.approx(10.0)
    short = eps.reversal_events(eps.trajectory(suslov, 2.0), horizon=1.0)
    assert short[0].values["forecast_crossing"] == math.inf
    assert all("forecast_crossing" not in e.values
               for e in eps.reversal_events(eps.trajectory(suslov, 2.0), horizon=0))
    with pytest.raises(eps.ModelError, match="horizon"):
        eps.reversal_events(eps.trajectory(suslov, 0.1), horizon=-1.0)
    with pytest.raises(eps.ModelError, match="members"):
        Forecaster(10.0, members=0)


def test_the_interval_is_the_order_statistics_a_further_draw_falls_between_nine_in_ten():
    """Order statistics at rank p (B + 1): for B = 19 uniform draws, the 5 % and 95 %
    points are the 1st and 19th; a further draw falls between them with probability
    18 / 20 = 0.9 (checked by counting over many seeded samples)."""
    rng = np.random.default_rng(0)
    x = rng.uniform(size=19)
    assert order_quantile(x, 0.05) == np.sort(x)[0]
    assert order_quantile(x, 0.95) == np.sort(x)[-1]
    assert order_quantile([1.0, 2.0, math.inf], 0.5) == 2.0
    assert order_quantile([1.0, math.inf, math.inf], 0.5) == math.inf
    hits = 0
    for _ in range(20000):
        draws = rng.uniform(size=51)
        hits += order_quantile(draws[:50], 0.05) <= draws[50] <= order_quantile(draws[:50],
                                                                                  0.95)
    assert hits / 20000 == pytest.approx(0.9, abs=0.01)


def test_the_running_score_is_the_median_error_and_the_share_inside():
    """ForecastScore: forecasts made, those scored, the median |error|, the share inside."""
    score = ForecastScore()
    half = read_description(eps.trajectory(eps.catalog_model("suslov"), 0.01).description) \
        .halves[0]
    for values in ({"forecast_crossing": 1.0}, {"forecast_crossing": math.inf},
                   {"forecast_error": -0.3, "forecast_inside": True},
                   {"forecast_error": 0.1, "forecast_inside": False},
                   {"forecast_error": 0.2, "forecast_inside": True}):
        score.add(eps.Event("flip", 0.0, half, 0.0, 1.0, 0, values))
    assert score.values() == {"forecasts_made": 2, "forecasts_scored": 3,
                              "forecast_median_abs_error": 0.2,
                              "forecast_inside_share": pytest.approx(2 / 3)}


def test_the_nodes_worker_keeps_one_waiting_rests_after_each_and_runs_below_the_node():
    """ForecastWorker: beyond MAX_WAITING jobs waiting, the oldest is superseded (its
    future resolves at once, to forecast_superseded); after a job of c CPU seconds the
    next starts at least c (1 / share - 1) later;
    a shutdown stops a forecast under way."""
    import threading
    import time

    from eps_ros.host.forecast_worker import MAX_WAITING, SUPERSEDED, ForecastWorker
    worker = ForecastWorker(share=0.5)
    try:
        release, started = threading.Event(), []

        def blocking():
            started.append(threading.get_native_id())
            release.wait(60)
            return {"job": "a"}
        a = worker.submit(blocking)
        while not started:          # a runs: what comes next waits behind it
            time.sleep(0.01)
        b = worker.submit(lambda: {"job": "b"})
        rest = [worker.submit(lambda k=k: {"job": k}) for k in range(MAX_WAITING)]
        assert b.cancelled() or b.result(60) == SUPERSEDED     # the oldest waiting
        release.set()
        assert a.result(60) == {"job": "a"}
        assert [f.result(60) for f in rest] == [{"job": k} for k in range(MAX_WAITING)]

        times = []

        def busy():
            start = time.thread_time()
            while time.thread_time() - start < 0.05:
                pass
            times.append(time.monotonic())
            return {}

        def stamp():
            times.append(time.monotonic())
            return {}
        worker.submit(busy).result(60)
        worker.submit(stamp).result(60)
        assert times[1] - times[0] >= 0.05 * (1 / 0.5 - 1) * 0.99
    finally:
        worker.shutdown()
    # a forecast under way when the worker shuts down stops (the next step sees it)
    worker = ForecastWorker()
    forecaster = Forecaster(3600.0, worker=worker)
    path = eps.trajectory(eps.catalog_model("euler_top"), 0.1, initial_omega=[0.02, 0.02, 1.0])
    detector = eps.ReversalDetector(read_description(path.description), forecaster=forecaster)
    detector.observe_state(path.t[0], path.omega[0])       # the long axis: no turn, ever
    future = detector._queue[0].forecast
    while not future.running():
        time.sleep(0.01)
    time.sleep(0.1)                 # past its start: integrating
    worker.shutdown()
    assert "shutting down" in str(future.exception(60))
    assert detector.poll()[0].values["forecast_failed"] == "the monitor is shutting down"


def test_a_detector_with_a_worker_gives_its_events_in_order_once_their_forecasts_are_done():
    """The node's path: the detector holds an event until its forecast (on the worker) is
    done, and the events behind it too; poll() then returns them in order, with the
    values the in-line forecaster gives (each state given once the last is through)."""
    import time

    from eps_ros.host.forecast_worker import ForecastWorker
    path = eps.trajectory(eps.catalog_model("euler_top"), 30.0,
                          initial_omega=[0.01, 1.0, 0.01])
    lines = read_description(path.description)
    inline = []
    detector = eps.ReversalDetector(lines, forecaster=Forecaster())
    for t, omega, pose in zip(path.t, path.omega, path.pose):
        inline += detector.observe_state(t, omega) + detector.observe_pose(t, tuple(pose))
    worker = ForecastWorker()
    held = 0
    try:
        detector = eps.ReversalDetector(lines, forecaster=Forecaster(worker=worker))
        live = []
        for t, omega, pose in zip(path.t, path.omega, path.pose):
            live += detector.observe_state(t, omega) + detector.observe_pose(t, tuple(pose))
            held = max(held, detector.waiting)
            deadline = time.monotonic() + 60.0
            while detector.waiting and time.monotonic() < deadline:
                time.sleep(0.005)
                live += detector.poll()
    finally:
        worker.shutdown()
    assert held >= 1            # an event did wait for its forecast
    assert [(e.kind, e.t) for e in live] == [(e.kind, e.t) for e in inline]
    assert [e.values for e in live] == [e.values for e in inline]
    assert any("forecast_error" in e.values for e in live)


def test_an_event_that_waits_too_long_goes_out_and_its_forecast_follows():
    """forecast_wait (the node's 2 s): an event whose forecast is not done by then goes out
    with forecast_late, and the forecast follows as a forecast event of the same stamp
    (forecast_of names the event)."""
    import time

    from eps_ros.host.forecast_worker import ForecastWorker
    path = eps.trajectory(eps.catalog_model("euler_top"), 0.1, initial_omega=[0.02, 0.02, 1.0])
    lines = read_description(path.description)
    worker = ForecastWorker()
    try:
        # the long axis for up to 600 s of the model: far longer than the wait
        detector = eps.ReversalDetector(lines, forecaster=Forecaster(600.0, worker=worker))
        detector.forecast_wait = 0.05
        assert detector.observe_state(path.t[0], path.omega[0]) == []     # it waits
        events, deadline = [], time.monotonic() + 60.0
        while len(events) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
            events += detector.poll()
    finally:
        worker.shutdown()
    first, late = events
    assert first.kind == "forecast" and first.values == {"forecast_late": True}
    assert late.kind == "forecast" and late.t == first.t
    assert late.values["forecast_of"] == "forecast"
    assert late.values["forecast_crossing"] == math.inf or "forecast_failed" in late.values


@pytest.mark.parametrize("system, start", [
    ("euler_top", [0.01, 1.0, 0.01]), ("chaplygin_sleigh", None), ("suslov", None)])
def test_without_numba_a_forecast_is_the_same_to_rounding(monkeypatch, system, start):
    """Without numba (the ``fast`` extra not installed) a forecast steps the described
    method in Python: slower, with the same crossing (1e-9 relative), landing and turn
    in space as the compiled path's."""
    from eps_ros.dynamics.integrators import compiled
    path = eps.trajectory(eps.catalog_model(system), 30.0, initial_omega=start)
    fast = [e.values for e in _forecasts(eps.reversal_events(path))]
    monkeypatch.setattr(compiled, "_path", [None])      # as when numba cannot be imported
    slow = [e.values for e in _forecasts(eps.reversal_events(path))]
    assert len(fast) == len(slow) >= 2
    for a, b in zip(fast, slow):
        assert a.keys() == b.keys()
        for key, value in a.items():
            if isinstance(value, float) and math.isfinite(value):
                assert b[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
            else:
                assert b[key] == value, key

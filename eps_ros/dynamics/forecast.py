"""The forecast of a turn: the model integrated on from an event's state, by the detector's rules.

When a motion comes near an unstable half (``unstable_steady``), leaves it
(``departure``), or is first tracked (``forecast``), the model the monitor holds
(the description's system) says what comes next: the time of the next
``crossing_time``, the half it lands on, and how far the body turns in space.
:class:`Forecaster` integrates the model with the engine (:class:`Simulation`,
the description's method and dt) from that state and feeds the states to a
*fork* of the live :class:`ReversalDetector` (:meth:`ReversalDetector.fork`): the
same hold, tolerance and crossing rules decide the forecast turn as decide the
detected one.  The fork's crossing, linear between two model steps, is then
refined to the root of its criterion within the step (Brent's method on the
method's own step of part of dt), so the forecast is as exact as the integration.

Under process noise (``noise.process`` in the description) the forecast is an
ensemble of ``members`` under that noise (:class:`batch.EnsembleRun`, the engine
of :func:`ensemble`), each member followed by its own fork:
``forecast_crossing`` is the median crossing, ``forecast_low`` and
``forecast_high`` the 5 % and 95 % quantiles (order statistics at p (B + 1), so a
crossing drawn from the same law falls inside with probability 90 %), and
``forecast_lands`` the share of members per landing half.

Beyond ``horizon`` seconds nothing is guessed: a member with no turn by then
counts as "not within the horizon" (an infinite crossing), and so does a motion
that has settled near an asymptotically stable half with no transit under way.
"""

from __future__ import annotations

import bisect
import hashlib
import json
import math
from collections import Counter
from concurrent.futures import Future
from functools import partial

import numpy as np
from scipy.optimize import brentq

from .arguments import real, whole
from .errors import ModelError
from .group import AttitudePath, magnus_path
from .noise import MAX_SEED, streams

#: Default horizon [s] and the largest one.
HORIZON, MAX_HORIZON = 30.0, 3600.0
#: Default ensemble size under process noise and the largest one.
MEMBERS, MAX_MEMBERS = 50, 10000
#: Most model steps one forecast integrates; a longer horizon is cut to this many dt.
MAX_STEPS = 200_000
#: The interval of a noisy forecast: these quantiles of the members' crossings.
QUANTILES = (0.05, 0.95)
#: Groups whose pose arrives on eps/odom: arrivals measure heading_change (se2), axis_turn
#: (so3), and forecasts carry the model's pose (the detector's, ``reversal.POSE_GROUPS``).
POSE_GROUPS = ("se2", "so3")
#: The kinds of event a turn is (what a forecast forecasts and the score scores).
TURNS = ("reversal", "flip", "transition")
#: Model steps integrated and followed as one block (a forecast stops after the block of
#: its turn): the first block short (a racquet's flip comes within ~40 steps at dt 10 ms),
#: each next one twice the last, up to MAX_CHUNK.
CHUNK, MAX_CHUNK = 256, 8192
#: The block of an ensemble's steps: all members advance together, and each block costs
#: a pass of every member's fork.
ENSEMBLE_CHUNK = 1024


def order_quantile(values, q):
    """Return the q-quantile of ``values`` at rank q (B + 1) (1-based), linear between ranks.

    With this rank a further draw from the same law falls below it with
    probability q, whatever B (Weibull's plotting position); ``inf`` values
    (no turn within the horizon) count as the largest.
    """
    x = np.sort(np.asarray(values, dtype=float))
    rank = min(max(q * (len(x) + 1), 1.0), float(len(x))) - 1.0
    lo = int(math.floor(rank))
    hi = min(lo + 1, len(x) - 1)
    if math.isinf(x[hi]) or math.isinf(x[lo]):
        return float(x[hi]) if rank > lo else float(x[lo])
    return float(x[lo] + (rank - lo) * (x[hi] - x[lo]))


def landing(half):
    """Return the name of the half a turn lands on: '0:-1', 'family 2', or 'none' (None)."""
    if half is None:
        return "none"
    if half.family is not None:
        return f"family {half.family}"
    return f"{half.line}:{half.half}"


class Forecaster:
    """Forecast turns of the motions a :class:`ReversalDetector` follows.

    Parameters
    ----------
    horizon : float
        Sim seconds integrated at most [s]; later turns are "not within" it.
    members : int
        Ensemble size when the model has process noise (1: the noise-free
        continuation only).
    worker : object, optional
        Where forecasts run: its ``submit(job)`` returns a Future of ``job()``, and a
        forecast under way stops (raising ModelError) once its ``closed`` is true (the
        monitor node's ``ForecastWorker``, so that the
        state stream is never held up); None: at once, in the caller's thread.

    """

    def __init__(self, horizon=HORIZON, members=MEMBERS, worker=None):
        self.horizon = real("horizon", horizon, 0.0, MAX_HORIZON, True)
        self.members = whole("members", members, 1, MAX_MEMBERS)
        self.worker = worker
        self._simulation = None     # (system, method, dt, Simulation): built once per model

    def submit(self, fork, t, omega):
        """Return a Future of the forecast values from the state (t, omega) a fork holds."""
        if self.worker is not None:
            return self.worker.submit(partial(self.forecast, fork, t, omega))
        future = Future()
        try:
            future.set_result(self.forecast(fork, t, omega))
        except BaseException as exc:    # the event still goes out, with the failure said
            future.set_exception(exc)
        return future

    def forecast(self, fork, t, omega):
        """Return the forecast values (docs/monitor.md) from state ``omega`` at sim time t.

        ``fork`` is the detector's fork at that state (:meth:`ReversalDetector.fork`);
        it is used up.
        """
        lines = fork.lines
        method, dt = lines.integration
        steps = min(max(int(math.ceil(self.horizon / dt - 1e-9)), 1), MAX_STEPS)
        noisy = lines.process_noise > 0.0 and self.members > 1
        values = {"forecast_horizon": steps * dt}
        nominal = self._nominal(fork.fork(t) if noisy else fork, t, omega, steps)
        if noisy:
            values.update(self._ensemble(fork, t, omega, steps, nominal))
        else:
            values.update(nominal)
        return values

    @staticmethod
    def warm_up():
        """Load the compiled path now (numba: ~0.4 s from its cache, ~3 s the first time).

        One compiled loop serves every system and method, so one short run of any
        model loads it; a monitor does this before its first state, which would
        otherwise wait that long with the stream (and a 10 kHz sensor's queue) held.
        """
        from .catalog import catalog_model
        from .simulation import Simulation
        sim = Simulation(catalog_model("euler_top"))
        sim.method.path(sim.z, sim.dt, 1)

    def _check_open(self):
        if self.worker is not None and self.worker.closed:
            raise ModelError("the monitor is shutting down")

    # -- the noise-free continuation -----------------------------------------
    def _model_simulation(self, lines, omega):
        from .catalog import Model
        from .group import Attitude, PlanarPose
        from .simulation import Simulation
        from .steady_motions import SteadySet
        method, dt = lines.integration
        cached = self._simulation
        if cached is None or cached[0] is not lines.system or cached[1:3] != (method, dt):
            pose = {"so3": Attitude, "se2": PlanarPose}.get(lines.group)
            model = Model(lines.name, lines.system, pose)
            sim = Simulation(model, method, dt, omega, steady=SteadySet(lines.system.p, [],
                                                                         pending=True))
            self._simulation = cached = (lines.system, method, dt, sim)
        sim = cached[3]
        sim.set_initial(omega)
        sim.reset(0.0)
        return sim

    def _nominal(self, fork, t0, omega, steps):
        """Integrate the model from omega and follow it with ``fork``; return the values.

        The model's path comes a chunk of steps at a time (:meth:`FixedStepMethod.path`,
        one compiled loop where numba is installed), with its poses
        (:func:`group.magnus_path`), and the fork takes each chunk as one block
        (:meth:`ReversalDetector.observe_states`), stopping at the first turn or once
        the motion has settled.
        """
        lines = fork.lines
        sim = self._model_simulation(lines, omega)
        method, dt = lines.integration
        system = lines.system
        z = np.asarray(sim.z, dtype=float)
        pose = None if lines.group not in POSE_GROUPS else \
            (0.0 if lines.group == "se2" else np.array([0.0, 0.0, 0.0, 1.0]))
        times, states = [np.array([t0])], [z[None, :]]
        turn, settled, done, chunk = None, False, 0, CHUNK
        most = min(2 * steps, MAX_STEPS)

        def until(detector, events):
            return any(e.kind in TURNS for e in events) or detector.settled

        # the crossing must come within the horizon; the arrival that completes the turn
        # may take as long again (a slow approach to the half it lands on)
        while done < most:
            if done >= steps and fork.origin is None:
                break
            self._check_open()
            # a chunk twice the last (the first short: most turns come soon)
            chunk = min(2 * chunk, MAX_CHUNK) if done else CHUNK
            count = min(chunk, (steps if done < steps else most) - done)
            Z = sim.method.path(z, dt, count)[0]
            t = t0 + dt * np.arange(done + 1, done + count + 1)
            poses, pose = self._poses(lines, Z, dt, pose)
            events = fork.observe_states(t, system.full_omega(Z[1:]), poses, until)
            taken = fork.taken
            times.append(t[:taken])
            states.append(Z[1:taken + 1])
            turn = next((e for e in events if e.kind in TURNS), None)
            if turn is not None:
                break
            if fork.settled:
                settled = True
                break
            done, z = done + count, Z[-1]
        times, states = np.concatenate(times).tolist(), np.concatenate(states)
        if turn is not None and turn.values["crossing_time"] > t0 + steps * dt:
            turn = None             # it crosses, but beyond the horizon
        if turn is None:
            return {"forecast_crossing": math.inf, "forecast_kind": "none",
                    "forecast_settled": settled}
        crossing, at = turn.values["crossing_time"], None
        origin = fork.arrived_from
        if turn.kind != "transition" and origin is not None:
            half = origin.half
            crossing, at = self._refined(sim, lines, times, states, crossing,
                                         lambda w: lines.cosine(w, half))
        elif turn.kind == "transition":
            k = bisect.bisect_right(times, crossing) - 1
            old, new = (lines.nearest(tuple(system.full_omega(states[j]).tolist()))
                        for j in (k, min(k + 1, len(times) - 1)))
            if old is not None and new is not None and old[0].family is None and \
                    new[0].family is None:
                old, new = old[0], new[0]
                crossing, at = self._refined(sim, lines, times, states, crossing,
                                             lambda w: abs(lines.cosine(w, new)) -
                                             abs(lines.cosine(w, old)), sign=-1.0)
        values = {"forecast_crossing": crossing, "forecast_kind": turn.kind,
                  "forecast_line": turn.half.line, "forecast_half": turn.half.half}
        nearest = lines.nearest(at) if at is not None else None
        if nearest is not None:
            values["forecast_angle"] = nearest[1]    # where the marker goes on the angle plot
        if turn.half.family is not None:
            values["forecast_family"] = turn.half.family
        for key in ("axis_turn", "heading_change"):
            if key in turn.values:
                values["forecast_" + key] = turn.values[key]
        return values

    @staticmethod
    def _poses(lines, Z, dt, pose):
        """Return the poses of the path Z's states after its first, and the last, from ``pose``.

        E(2): the unwrapped yaw (the heading's increments summed); SO(3): the
        attitudes, each computed if the detector asks for it (:class:`AttitudePath`).
        """
        if pose is None:
            return None, None
        omega = magnus_path(lines.system, Z, dt)
        if lines.group == "se2":
            yaw = pose + np.cumsum(omega[:, 2])
            return yaw, float(yaw[-1])
        attitudes = AttitudePath(pose, omega)     # computed where the detector asks
        return attitudes, attitudes

    @staticmethod
    def _refined(sim, lines, times, states, crossing, criterion, sign=1.0):
        """Return (time, omega) of the root of ``criterion`` in the step holding ``crossing``.

        The detector interpolates the crossing linearly between two states; here
        the state within the step is the method's own step of part of dt from the
        step's start, so the root is as exact as the integration.  ``sign``: +1 for a
        criterion that goes from > 0 to <= 0 there, -1 for one that rises through 0.
        """
        k = bisect.bisect_right(times, crossing) - 1
        if not 0 <= k < len(times) - 1 or not math.isfinite(crossing):
            return crossing, None
        system, z0 = lines.system, states[k]

        def omega(s):
            return tuple(system.full_omega(z0 if s == 0.0 else sim.method.step(z0, s)).tolist())

        def f(s):
            return sign * criterion(omega(s))

        h = times[k + 1] - times[k]
        a, b = f(0.0), f(h)
        if not (a > 0.0 >= b):
            return crossing, None
        s = h if b == 0.0 else brentq(f, 0.0, h, xtol=1e-15 * max(1.0, abs(times[k])),
                                      rtol=1e-15)
        return times[k] + s, omega(s)

    # -- under process noise ---------------------------------------------------
    def _ensemble(self, fork, t0, omega, steps, nominal):
        """Follow ``members`` noisy continuations, each with its own fork; return the values.

        The members advance together, a chunk of steps at a time, as one array
        (:meth:`FixedStepMethod.path` with a force per member and step, drawn as
        :class:`batch.EnsembleRun` draws it); each member's chunk goes to its fork as
        one block.  A member is followed until its turn, until it is past the crossing
        and held by the opposite half (:meth:`ReversalDetector.bound_for`), or until
        it has settled.
        """
        from .batch import EnsembleRun
        lines = fork.lines
        method, dt = lines.integration
        B = self.members
        run = EnsembleRun(lines.system, np.tile(np.asarray(omega, float), (B, 1)), method, dt,
                          sigma=lines.process_noise, rng=streams(self.seed(lines, t0, omega))[0])
        forks = [fork.fork(t0, poses=False) for _ in range(B)]
        alive = list(range(B))
        crossings, lands = [math.inf] * B, ["none"] * B
        done, limit, most = 0, t0 + steps * dt, min(2 * steps, MAX_STEPS)

        def until(detector, events):
            return any(e.kind in TURNS for e in events) or \
                detector.bound_for() is not None or detector.settled

        while done < most and alive:
            self._check_open()
            count = min(ENSEMBLE_CHUNK, most - done)
            Z = run.path(count)
            t = t0 + dt * np.arange(done + 1, done + count + 1)
            W = lines.system.full_omega(Z[:, 1:])
            done += count
            keep = []
            for row, member in enumerate(alive):
                twin = forks[member]
                events = twin.observe_states(t, W[row], None, until)
                turn = next((e for e in events if e.kind in TURNS), None)
                bound = twin.bound_for() if turn is None else None
                if turn is not None:
                    crossings[member] = turn.values["crossing_time"]
                    lands[member] = landing(turn.half)
                elif bound is not None:
                    # past the crossing and held by the opposite half: only the noise
                    # could still undo that, and the rest of the way is the costly part
                    crossings[member] = twin.origin.crossing
                    lands[member] = landing(bound)
                finished = turn is not None or bound is not None or twin.settled
                if crossings[member] > limit:
                    crossings[member], lands[member] = math.inf, "none"
                # past the horizon only a member in transit is followed on, to its arrival
                if not finished and (done < steps or twin.origin is not None):
                    keep.append(row)
            alive = [alive[row] for row in keep]
            run.keep(np.array(keep, dtype=int))
        shares = Counter(lands)
        mode = max(shares, key=lambda k: (shares[k], k != "none"))
        values = {"forecast_crossing": order_quantile(crossings, 0.5),
                  "forecast_low": order_quantile(crossings, QUANTILES[0]),
                  "forecast_high": order_quantile(crossings, QUANTILES[1]),
                  "forecast_lands": json.dumps({k: shares[k] / B for k in sorted(shares)}),
                  "forecast_members": B}
        if mode == "none":
            values["forecast_kind"] = "none"
            return values
        for key in ("forecast_kind", "forecast_angle", "forecast_axis_turn",
                    "forecast_heading_change"):
            # the turn in space: the noise-free continuation's, where it lands the same
            if key in nominal and landing_of(nominal) == mode:
                values[key] = nominal[key]
        values.setdefault("forecast_kind", _kind_of(fork, mode))
        if mode.startswith("family "):
            values.update(forecast_line=-1, forecast_half="+1", forecast_family=int(mode[7:]))
        else:
            line, half = mode.split(":")
            values.update(forecast_line=int(line), forecast_half=half)
        return values

    @staticmethod
    def seed(lines, t, omega):
        """Return the noise seed of a forecast: fixed by the model and the state (replayable)."""
        text = f"{lines.recording_id}|{lines.revision}|{float(t)!r}|" + \
            ",".join(repr(float(x)) for x in omega)
        return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little") \
            % MAX_SEED + 1


def landing_of(values):
    """Return the landing name of a forecast's values (as :func:`landing` names a turn)."""
    if values.get("forecast_kind", "none") == "none":
        return "none"
    if "forecast_family" in values:
        return f"family {values['forecast_family']}"
    return f"{values['forecast_line']}:{values['forecast_half']}"


def _kind_of(fork, mode):
    """Return the kind of a turn onto ``mode`` from where the fork's motion is."""
    origin = fork.origin.half if fork.origin is not None else \
        fork.near if fork.near is not None else fork.hold.half if fork.hold is not None else None
    if origin is None or mode.startswith("family ") or origin.family is not None:
        return "transition"
    line, half = mode.split(":")
    target = fork.lines.half(int(line), 1 if half == "+1" else -1)
    if target.line != origin.line:
        return "transition"
    return "reversal" if target.stability == "asymptotically_stable" else "flip"


def score(forecast, made_at, turn):
    """Return the score of a turn against the last forecast of it, made at sim time made_at.

    A forecast of a turn: ``forecast_landed`` (where it said), ``forecast_error`` (the
    crossing minus the forecast one) and, under noise, ``forecast_inside``.  A forecast
    of no turn within its horizon: ``forecast_missed``, true when the turn crossed within
    that horizon after all.
    """
    if "forecast_crossing" not in forecast:
        return {}
    crossing = turn.values.get("crossing_time", math.nan)
    if forecast.get("forecast_kind", "none") == "none":
        return {"forecast_missed": bool(crossing <= made_at + forecast["forecast_horizon"])}
    values = {"forecast_landed": landing_of(forecast) == landing(turn.half)}
    predicted = forecast["forecast_crossing"]
    if math.isfinite(predicted) and math.isfinite(crossing):
        values["forecast_error"] = crossing - predicted
    if "forecast_low" in forecast and math.isfinite(crossing):
        values["forecast_inside"] = forecast["forecast_low"] <= crossing <= \
            forecast["forecast_high"]
    return values


class ForecastScore:
    """Running figures of a monitor's forecasts (its /diagnostics): made, scored, errors."""

    def __init__(self):
        self.made = self.scored = self.intervals = self.inside = 0
        self.errors = []

    def add(self, event):
        """Count the forecast an event carries, or the score of one."""
        v = event.values
        if "forecast_crossing" in v or "forecast_failed" in v:
            self.made += 1
        if "forecast_error" in v:
            self.scored += 1
            bisect.insort(self.errors, abs(v["forecast_error"]))
        if "forecast_inside" in v:
            self.intervals += 1
            self.inside += bool(v["forecast_inside"])

    def values(self):
        """Return the figures: forecasts_made, _scored, the median |error| [s], share inside."""
        errors = self.errors
        median = math.nan if not errors else (
            errors[len(errors) // 2] if len(errors) % 2 else
            0.5 * (errors[len(errors) // 2 - 1] + errors[len(errors) // 2]))
        return {"forecasts_made": self.made, "forecasts_scored": self.scored,
                "forecast_median_abs_error": median,
                "forecast_inside_share": self.inside / self.intervals if self.intervals
                else math.nan}


def marks(values):
    """Return (crossing, angle, low, high) of a forecast to draw, or None (no turn forecast).

    ``values`` are an event's, as numbers or as eps/events' texts; low and high are
    NaN without an interval, the angle the event's own without the model's.
    """
    def number(key, default=math.nan):
        try:
            return float(values.get(key, default))
        except (TypeError, ValueError):
            return math.nan

    crossing = number("forecast_crossing")
    if not math.isfinite(crossing):
        return None
    return crossing, number("forecast_angle", number("angle")), number("forecast_low"), \
        number("forecast_high")


def failed(exc):
    """Return the values of a forecast that could not be made (its reason, said once)."""
    reason = str(exc) if isinstance(exc, ModelError) else f"{type(exc).__name__}: {exc}"
    return {"forecast_failed": reason}

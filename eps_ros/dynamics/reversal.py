"""The reversal phenomenon as events: which SLSM half-line a motion is near, and when it turns.

Theorem 2: on a straight line of steady motions (4.3) the half-line through z and
the one through -z have opposite stability (u(z) = s(-z)), so a motion put on the
unstable half leaves it and, typically, arrives on the other, asymptotically
stable half of the same line (1.7): the reversal.  :class:`ReversalDetector`
follows a stream of states (and poses) of one described system and reports

- ``unstable_steady``: the motion is within ``angle_tolerance`` of an unstable half;
- ``departure``: it has left that neighbourhood;
- ``reversal``: it arrived on the opposite half of the same line, asymptotically stable;
- ``flip``: the same, but that half is not asymptotically stable (Euler top's middle axis);
- ``transition``: it arrived near a different line;
- ``stability_changed``: a new description changed the stability of the half it is near;
- ``gap``: states are missing (sim time jumped, or the node saw none for a while):
  tracking restarts, and a departure under way is never completed across the gap.

A real body (a tossed phone, a robot's IMU) wobbles 0.1-0.3 rad about its steady
motion and never comes within ``angle_tolerance`` of it.  Such a motion is *held*
by the half-line nearest it while that is within :data:`HOLD_ANGLE`; the closest
approach stands in for "near": once the angle has grown :data:`PASS_RISE` above
its least value in the hold (or the hold ends) the motion has come as close as it
will, which departs from an unstable half, and completes a turn onto the opposite
half of the line it left.  A transition to another line still needs the
tolerance: a wobbly flip of the Euler top about its middle axis passes within 0.35 rad
of the near-equal long axis without arriving there.  Each turn carries
``crossing_time``, when the state crossed the hyperplane kinetically orthogonal to
the line (w.I.d = 0, interpolated between states).

Distances are angles in the kinetic-energy metric,
``angle(w, d) = arccos(w.I.d / sqrt(w.I.w d.I.d))``, so they do not depend on the
energy and, for the Suslov top and the Chaplygin sleigh, equal the phase of the
closed-form solution (docs/monitor.md).  Everything here is plain numpy: the
monitor node feeds it messages, tests feed it a :class:`Simulation`.
"""

from __future__ import annotations

import copy
import math
import time
from collections import deque
from dataclasses import dataclass, field
from itertools import chain, repeat

import numpy as np

from .arguments import instance, real
from .description import HalfLine
from .forecast import (
    HORIZON,
    MAX_HORIZON,
    MEMBERS,
    POSE_GROUPS,
    TURNS,
    Forecaster,
    failed,
    score,
)
from .group import quat_rotate
from .state_block import MARGIN, StateBlock

#: States after an arrival without a matching pose before it is reported without one.
POSE_WAIT_STATES = 2
#: States and poses kept to track again when a late description restarts the trajectory
#: (a second of a 1 kHz stream with its poses; far more than DDS delays one topic by).
RECENT_ITEMS = 2048
#: A step of sim time more than this many times the usual spacing of states is a gap.  The
#: usual spacing is the running estimate, but never less than the one the description's
#: publish_rate and real_time_factor give: a publisher whose late timer fires twice in a
#: row (a loaded machine) stamps two states close together, which must not make the next
#: ordinary step look like a hole.
GAP_SPACINGS = 5.0
#: ... and never less than this [sim s]: a best-effort sensor at kHz rates loses that many
#: messages in an ordinary stall of its subscriber (10 ms is 100 messages at 10 kHz), and
#: no rule needs a finer time than a turn takes (over 0.1 s in the catalog and in tosses).
GAP_MIN = 0.02
#: States seen before the usual spacing is trusted.
SPACING_STATES = 8
#: A transit cut short is reported once it is this far past the crossed hyperplane [rad].
PAST_HYPERPLANE = 0.1
#: The running spacing of a block is summed in runs this long (0.75^-512 ~ 1e64).
SPACING_RUN = 512
#: The largest angle_tolerance [rad] and dwell_time [s]: the monitor's parameters' bounds.
MAX_ANGLE_TOLERANCE, MAX_DWELL_TIME = 0.5, 3600.0
#: A motion within this kinetic angle of its nearest half-line is held by it [rad]: wide
#: enough for a hand toss's wobble (0.1-0.3 rad) with a sensor a few degrees off, narrow
#: enough that a toss about one axis is never held by another (they are pi/2 apart).
HOLD_ANGLE = 0.5
#: A held motion has passed its closest approach once its angle is this much above the
#: least it reached [rad]: several times a gyroscope's angle noise (0.03 rad/s on
#: 8 rad/s is 0.004 rad), and early enough to see within a short flight.  Seen early by
#: noise, it only moves a departure or an arrival earlier; a turn still needs the
#: hyperplane crossed and the opposite half holding the motion.
PASS_RISE = 0.02


#: States a block first looks ahead for a quiet run, and the most it looks ahead at once
#: (each run found quiet to its end looks four times as far next).
QUIET_WINDOW, MAX_QUIET_WINDOW = 64, 65536

#: Stabilities that the linearisation leaves open: no events are built on them.
UNDECIDED = ("neutral", "degenerate")
#: The events that carry a forecast of the next turn (``forecast``: tracking starts).
FORECAST_KINDS = ("unstable_steady", "departure", "forecast")


@dataclass
class Event:
    """One event of the reversal (docs/monitor.md), as the monitor publishes it.

    Parameters
    ----------
    kind : str
        ``unstable_steady``, ``departure``, ``reversal``, ``flip``,
        ``transition``, ``stability_changed`` or ``gap``.
    t : float
        Sim time of the state that completed it [s].
    half : HalfLine
        The half-line: ``line`` (index into the steady lines), ``half`` ('+1' along
        its direction, '-1' against), ``stability``.
    angle : float
        Kinetic-energy angle arccos(w.I.d / sqrt(w.I.w d.I.d)) to it [rad].
    energy : float
        T of the state [J].
    revision : int
        The description revision it belongs to.
    values : dict
        The kind's own numbers: ``e_folding_time`` [s]; ``duration`` [s],
        ``heading_change`` (E(2)) or ``axis_turn`` (SO(3)) [rad]; ...

    """

    kind: str
    t: float
    half: HalfLine
    angle: float
    energy: float
    revision: int
    values: dict = field(default_factory=dict)

    @property
    def level(self):
        """Return 'WARN' for an unstable motion, a change towards instability or a gap."""
        warn = self.kind in ("unstable_steady", "gap") or (
            self.kind == "stability_changed" and self.values.get("new") == "unstable")
        return "WARN" if warn else "OK"


@dataclass
class _Origin:
    half: HalfLine
    t: float
    pose: object = None      # the pose at t, once its eps/odom message is in
    side: tuple = None       # (t, w.I.d / |w|_I |d|_I) of the latest state, d the half
    crossing: float = math.nan   # the latest time the state crossed w.I.d = 0 to the far side
    departed: bool = True    # False: the motion was first seen between halves, on this side


@dataclass
class _Hold:
    """The isolated half nearest the motion, within HOLD_ANGLE: a wobbly 'near'."""

    half: HalfLine
    angle: float             # the latest state's angle to it [rad]
    least: float             # the least angle to it so far [rad]
    tight: bool = False      # it came within angle_tolerance: the tolerance decides
    passed: bool = False     # the closest approach is behind


@dataclass
class _Queued:
    event: Event
    origin: _Origin = None   # set while an arrival waits for its pose
    states_waited: int = 0
    forecast: object = None  # a Future of the forecast values it carries
    scored_by: object = None  # the _Queued whose forecast this turn is scored against
    deadline: float = None   # monotonic time after which it goes out without its forecast


def angle_between(a, b):
    """Return the angle between two 3-vectors (atan2 form: accurate near 0 and pi)."""
    (ax, ay, az), (bx, by, bz) = a, b
    cross = (ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)
    return math.atan2(math.sqrt(sum(c * c for c in cross)), ax * bx + ay * by + az * bz)


class ReversalDetector:
    """Turn a stream of (sim time, omega) and poses of one system into :class:`Event` s.

    ``observe_state`` and ``observe_pose`` return the events they complete, in
    the order they happened.  An arrival needs the pose at departure and at
    arrival (eps/odom is a separate topic whose message for a tick comes just
    after the state), so it and the events after it are held until the pose of
    its sim time is in, at most ``POSE_WAIT_STATES`` further states.  Sim
    time running backwards (a simulator restarted) restarts tracking.
    :func:`reversal_events` runs one over a whole :class:`Trajectory`.

    Parameters
    ----------
    lines : SteadyLines
        The described half-lines (``description.read_description`` of a
        :func:`describe` document, as the monitor reads eps/description).
    angle_tolerance : float
        "Near a half-line" means an angle below this [rad].
    dwell_time : float
        Sim seconds a motion must stay near before it counts [s].
    forecaster : Forecaster, optional
        Forecasts the next turn at each ``unstable_steady`` and ``departure`` and
        when tracking starts (a ``forecast`` event), and each turn is scored
        against the last forecast (``eps_ros.dynamics.forecast``).  An event waits in order
        until its forecast is done (a worker's: :meth:`poll` returns it then).

    """

    def __init__(self, lines, angle_tolerance=0.05, dwell_time=0.0, forecaster=None):
        self.angle_tolerance = float(angle_tolerance)
        self.dwell_time = float(dwell_time)
        self.lines = lines
        self.forecaster = forecaster
        # wall seconds an event waits for its forecast before it goes out without it (its
        # forecast then follows as a ``forecast`` event); None: as long as it takes
        self.forecast_wait = None
        self._late = []            # _Queued events that went out before their forecast
        self._poses = deque(maxlen=64)   # [t, pose or a function returning it, resolved]
        # the latest states and poses as given: a restarted trajectory's first ones may
        # come before its description (set_lines tracks them again)
        self._recent = deque(maxlen=RECENT_ITEMS)
        self._restart()

    def _restart(self):
        self._spacing, self._spaced = None, 0   # usual sim time between states
        # events not yet returned: an arrival may wait for a pose (not across a restart),
        # an event for its forecast (it still goes out, in order)
        self._queue = deque(item for item in getattr(self, "_queue", ()) if item.origin is None)
        self._last_t = None
        self._forget()

    def _forget(self):
        """Drop what tracking knows of the motion (after a gap the states are not all in)."""
        self.near = None           # the HalfLine the motion is near (dwell done)
        self._candidate = None     # (HalfLine, since) while dwelling
        self.origin = None         # _Origin after a departure, until an arrival
        self._changed_from = None  # stability of the half near before a physics change
        self.last = None           # (half, angle, energy) of the latest state
        self.hold = None           # _Hold of the latest state, if any
        self._line = None          # (key of the nearest line, since when, latest t, omega)
        self._yaw = self._yaw_t = None   # E(2): yaw unwrapped since the departure, and when
        self._fresh = True         # no state tracked yet: the next one is forecast
        self._foreseen = None      # the _Queued of the last forecast, until a turn scores it
        self._wanted = []          # _Queued events of this state that want its forecast
        self.arrived_from = None   # the _Origin of the latest arrival
        self.taken = 0             # states the latest observe_states took

    # -- input ----------------------------------------------------------------
    def set_lines(self, lines):
        """Follow a new description revision.

        Same system and lines (only a node setting such as the publish rate
        changed): tracking goes on.  Same labels but other physics (a parameter
        change that kept the state): the half the motion was near is re-found
        from the next state, which reports ``stability_changed`` if its stability
        differs; a transit under way is dropped (its line may be gone).
        Otherwise (another system, a restarted simulator, a trajectory restarted
        by eps/reset or initial.omega: a new ``trajectory_start``): tracking restarts,
        and the states already seen of a restarted trajectory (after its
        ``trajectory_start``: its description came after them) are tracked again.
        Returns the events that makes complete.
        """
        old, self.lines = self.lines, lines
        if old.labels != lines.labels or old.recording_id != lines.recording_id or \
                old.trajectory_start != lines.trajectory_start:
            self._restart()
            self._poses.clear()
            # states of the new trajectory that came before its description (another
            # topic: it may be late) are tracked again, as they would have been.  Its
            # first state comes at least 1 ns after trajectory_start; the old one's last
            # may be stamped at it, or half a nanosecond after (stamps are whole ns)
            after = lines.trajectory_start + 0.5e-9
            again = [item for item in self._recent if item[1] >= after] \
                if old.labels == lines.labels and old.recording_id == lines.recording_id \
                else []
            self._recent.clear()
            events = []
            for kind, t, value in again:
                events += self.observe_state(t, value) if kind == "state" else \
                    self.observe_pose(t, value)
            return events
        if old.same_physics(lines):
            # a node setting changed (maybe the publish rate: the spacing of states)
            self._spacing, self._spaced = None, 0
            # the same lines in the same order: carry the halves over by key (a family
            # member keeps its direction; its family is the same)
            if self.near is not None and self.near.family is None:
                self.near = lines.half(*self.near.key)
            if self.origin is not None and self.origin.half.family is None:
                self.origin.half = lines.half(*self.origin.half.key)
            if self.hold is not None:
                self.hold.half = lines.half(*self.hold.half.key)
            self._candidate = None
        else:
            self._changed_from = self.near.stability if self.near is not None else None
            self.near, self._candidate, self.origin, self.hold = None, None, None, None
            self._foreseen = None
            # an arrival waiting for its pose is dropped with the transit; events waiting
            # only for their forecast still go out
            self._queue = deque(item for item in self._queue if item.origin is None)
        return []

    def observe_state(self, t, omega):
        """Take one state at sim time t; return the events now complete (maybe none)."""
        t = float(t)
        self._recent.append(("state", t, omega))
        if self._last_t is not None and t < self._last_t:
            self._restart()
        elif self._last_t is not None:
            step = t - self._last_t
            usual = max(self._spacing or 0.0, self.lines.state_spacing or 0.0)
            if self._spaced >= SPACING_STATES and usual > 0.0 and \
                    step > max(GAP_SPACINGS * usual, GAP_MIN):
                self._gap(self._last_t, t, "sim_time_jump")
            elif step == 0.0:
                pass    # a repeated stamp (a sensor's) is no spacing: 0 makes any step a jump
            elif self._spacing is None:
                self._spacing, self._spaced = step, 1
            else:
                # the usual spacing follows a publish-rate change within a few states
                self._spacing += 0.25 * (step - self._spacing)
                self._spaced += 1
        self._last_t = t
        for item in self._queue:
            if item.origin is not None:
                item.states_waited += 1
                if item.states_waited > POSE_WAIT_STATES:
                    self._measure(item, None)
        self._track(t, tuple(map(float, omega)))
        return self._drain()

    def observe_states(self, t, omega, pose=None, until=None):
        """Take N states (and their poses) at once; return the events now complete, in order.

        The same as ``observe_state(t[k], omega[k])`` (then ``observe_pose(t[k],
        pose[k])`` when poses are given) for k = 0 .. N-1, and the same events, key by
        key.  The geometry of the whole block is computed in numpy (``StateBlock``
        of ``eps_ros.dynamics.state_block``); the rules step one state at a time only
        where one of them could decide something (near a threshold, a line changing, a
        crossing, a gap, a pose awaited), and pass over the runs of states between in
        one step.

        Parameters
        ----------
        t : array_like
            N sim times [s], non-decreasing within a trajectory.
        omega : array_like
            N x n full omegas.
        pose : array_like, optional
            N poses: yaw [rad] (E(2)) or quaternions (x, y, z, w) (SO(3)), or functions
            returning them (as :meth:`observe_pose` takes).
        until : callable, optional
            ``until(detector, events)`` is asked after each state at which a rule
            decided something (with that state's events): when it is true the block
            stops there, and ``taken`` says how many of its states were taken.

        """
        t = np.asarray(t, dtype=float).reshape(-1)
        W = np.asarray(omega, dtype=float).reshape(t.size, -1)
        events, k, N = [], 0, t.size
        block, window = None, QUIET_WINDOW
        self.taken = 0
        while k < N:
            run = 0
            if N - k > 1:
                block = block if block is not None else StateBlock(self.lines, W)
                run = self._quiet(block, t, k, min(N, k + window), pose)
            if run:
                self._pass(block, t, W, pose, k, k + run)
                window = min(4 * window, MAX_QUIET_WINDOW) if run == window else QUIET_WINDOW
                k += run
                continue
            now = self.observe_state(t[k], W[k])
            if pose is not None:
                now += self.observe_pose(t[k], pose[k])
            events += now
            k += 1
            window = QUIET_WINDOW
            if until is not None and until(self, now):
                break
        self.taken = k
        return events

    def _quiet(self, block, t, k, end, pose):
        """Return how many states from k on no rule decides anything at (0: step state k).

        "Nothing": the nearest line stays the same one, the motion is no nearer nor
        farther from a held, near or dwelling half than leaves every test as it is, the
        origin's hyperplane is not crossed, the spacing of states has no gap, and no
        pose is awaited.  Every threshold keeps :data:`MARGIN` to spare.
        """
        if self._last_t is None or self._spacing is None or self._changed_from is not None \
                or (self._fresh and self.forecaster is not None) or self._waiting():
            return 0
        rows = slice(k, end)
        tb = t[rows]
        prev = np.concatenate(([self._last_t], tb[:-1]))
        steps = tb - prev
        quiet = steps >= 0.0
        quiet &= self._no_gap(steps)
        lines, tol = self.lines, self.angle_tolerance
        origin = self.origin
        if pose is not None and origin is not None and origin.pose is None:
            return 0
        if lines.trackable:
            if self._line is None:
                return 0
            key = self._line[0]
            code = -1 - key[1] if isinstance(key, tuple) else key
            quiet &= ~block.rest[rows] & ~block.close[rows] & (block.key[rows] == code)
            angle = block.angle[rows]
            limit = max(HOLD_ANGLE, tol)
            hold = self.hold
            if hold is not None:
                held = block.angle_to(hold.half, rows)
                quiet &= held < limit - MARGIN
                if not (hold.tight or hold.passed):
                    least = np.minimum.accumulate(np.concatenate(([hold.least], held)))[:-1]
                    quiet &= (held >= tol + MARGIN) & (held < least + PASS_RISE - MARGIN)
            else:
                starts = ~block.family[rows] & block.decided[rows] & (angle < limit + MARGIN)
                quiet &= ~starts
            if self.near is not None:
                quiet &= block.angle_to(self.near, rows) < tol - MARGIN
            elif self._candidate is None:
                quiet &= (angle >= tol + MARGIN) | (~block.family[rows] & ~block.decided[rows])
            else:
                half, since = self._candidate
                same = (block.key[rows] == code) & (block.sign[rows] == half.sign) & \
                    ~block.family[rows] & (half.family is None)
                quiet &= same & (angle < tol - MARGIN) & block.decided[rows] & \
                    (tb - since < self.dwell_time - MARGIN)
            if origin is not None:
                c = block.cosine_to(origin.half, rows)
                c0 = np.concatenate(([origin.side[1]], c[:-1]))
                quiet &= ~((c0 > 0.0) & (c <= 0.0)) & (np.abs(c) > MARGIN)
        stop = np.flatnonzero(~quiet)
        return int(stop[0]) if stop.size else end - k

    def _no_gap(self, steps):
        """Return, per step, that it is surely no gap (as observe_state judges it)."""
        moving = steps != 0.0
        floor = self.lines.state_spacing or 0.0
        if not moving.any():
            return np.ones(steps.size, dtype=bool)
        # the running spacing is a mean of the last one and the steps since: never below
        # the least of them, so a block whose every step is below GAP_SPACINGS times that
        # has no gap
        least = max(min(self._spacing, float(steps[moving].min())), floor)
        if least > 0.0 and steps.max() < max(GAP_SPACINGS * least, GAP_MIN) * (1.0 - MARGIN):
            return np.ones(steps.size, dtype=bool)
        spacing = np.full(steps.size, self._spacing)
        spaced = self._spaced + np.cumsum(moving) - moving
        spacing[moving] = np.concatenate(([self._spacing],
                                          self._running_spacing(steps[moving])[:-1]))
        usual = np.maximum(spacing, floor)
        judged = (spaced >= SPACING_STATES) & (usual > 0.0)
        return ~judged | (steps < np.maximum(GAP_SPACINGS * usual, GAP_MIN) * (1.0 - MARGIN))

    def _running_spacing(self, moves):
        """Return the usual spacing after each of the nonzero steps ``moves``.

        observe_state's s += 0.25 (step - s), from the current spacing, in closed form:
        s_k = 0.75^k (s_0 + 0.25 sum_{j <= k} m_j / 0.75^j), in runs of SPACING_RUN steps (so
        0.75^-k stays far inside the floats; every term is positive: no cancellation).
        """
        out, s = np.empty(moves.size), self._spacing
        for a in range(0, moves.size, SPACING_RUN):
            m = moves[a:a + SPACING_RUN]
            power = 0.75 ** np.arange(1, m.size + 1)
            out[a:a + m.size] = power * (s + 0.25 * np.cumsum(m / power))
            s = out[a + m.size - 1]
        return out

    def _pass(self, block, t, W, pose, a, b):
        """Take states a .. b-1, at which no rule decides anything, in one step."""
        tb = t[a:b]
        first = max(a, b - self._recent.maxlen // (2 if pose is not None else 1))
        times = t[first:b].tolist()
        if pose is None:
            self._recent.extend(zip(repeat("state"), times, W[first:b]))
        else:
            self._recent.extend(chain.from_iterable(zip(
                zip(repeat("state"), times, W[first:b]),
                zip(repeat("pose"), times, pose[first:b]))))
        steps = np.diff(np.concatenate(([self._last_t], tb)))
        moves = steps[steps != 0.0]
        if moves.size:
            self._spacing = float(self._running_spacing(moves)[-1])
            self._spaced += int(moves.size)
        self._last_t = float(tb[-1])
        t_last, w_last = float(tb[-1]), tuple(map(float, W[b - 1]))
        if self.lines.trackable:
            found = self.lines.nearest(w_last)
            self.last = found
            half = found[0]
            if self.origin is not None:
                self.origin.side = (t_last, self.lines.cosine(w_last, self.origin.half))
            self._line = (self._line[0], self._line[1], t_last, w_last, half)
            hold = self.hold
            if hold is not None:
                hold.angle = found[1] if half.key == hold.half.key else \
                    self.lines.angle(w_last, hold.half)
                if not (hold.tight or hold.passed):
                    held = block.angle_to(hold.half, slice(a, b))
                    r = a + int(np.argmin(held))
                    hold.least = min(hold.least, self.lines.angle(tuple(map(float, W[r])),
                                                                  hold.half))
            self._fresh = False
        else:
            self.last = None
        if pose is not None:
            self._pass_poses(t, pose, a, b)

    def _pass_poses(self, t, pose, a, b):
        """Take the poses a .. b-1 of quiet states (none is awaited, no origin without one)."""
        for r in range(max(a, b - self._poses.maxlen), b):
            self._poses.append([float(t[r]), pose[r], False])
        if self.lines.group != "se2" or self._yaw is None or self.origin is None:
            return
        values = [self._value([0.0, pose[r], False]) for r in range(a, b)] \
            if callable(pose[a]) else np.asarray(pose[a:b], dtype=float).tolist()
        yaw, when = self._yaw, self._yaw_t
        for r, value in zip(range(a, b), values):
            if value is not None:
                # successive odometry messages turn by far less than pi
                yaw += math.remainder(value - yaw, 2.0 * math.pi)
                when = float(t[r])
        self._yaw, self._yaw_t = yaw, when

    def _track(self, t, omega):
        found = self.lines.nearest(omega) if self.lines.trackable else None
        self.last = found
        changed_from, self._changed_from = self._changed_from, None
        if found is None:
            return
        half, angle, energy = found
        self._follow_side(t, omega)
        self._follow_line(t, omega, half)
        self._leave_hold(t, omega, half, angle, energy)
        self._track_near(t, omega, half, angle, energy, changed_from)
        self._pass_hold(t, omega, energy)
        if self._fresh:
            self._first_seen(t, omega)
        if self.forecaster is not None:
            if self._fresh and not self._wanted:
                self._emit("forecast", t, half, angle, energy)
            self._foresee(t, omega)
        self._fresh = False

    def _foresee(self, t, omega):
        """Give the events of this state that want a forecast the one forecast from it."""
        if not self._wanted:
            return
        future = self.forecaster.submit(self.fork(t), t, omega)
        deadline = None if self.forecast_wait is None else \
            time.monotonic() + self.forecast_wait
        for item in self._wanted:
            item.forecast, item.deadline = future, deadline
        self._foreseen, self._wanted = self._wanted[-1], []

    def fork(self, t, poses=True):
        """Return a copy of this detector that follows a continuation of the motion from t.

        The forecast's (``eps_ros.dynamics.forecast``): it tracks the model's states from the
        state at t on, with the same rules, and reports what this detector would;
        the pose is the model's own, the identity at t, so a transit that departs
        at t has its pose there.  It has its own queue, cache and no forecaster.
        ``poses=False``: it is given no poses, and reports each arrival at once
        without a pose key (a member of a noisy ensemble).
        """
        twin = copy.copy(self)
        twin.lines, twin.forecaster = self.lines.copy(), None
        if not poses:
            twin.lines.group = "none"
        twin._queue, twin._wanted, twin._foreseen, twin._late = deque(), [], None, []
        twin.forecast_wait = None
        twin._recent, twin._poses = deque(maxlen=1), deque(maxlen=64)
        # the model's step may be longer than the stream's: its spacing is its own
        twin._spacing, twin._spaced, twin._fresh = None, 0, False
        twin.hold = copy.copy(self.hold)
        twin.origin = copy.copy(self.origin)
        twin._yaw = twin._yaw_t = None
        if twin.origin is not None:
            at_t = twin.origin.t == t
            twin.origin.pose = (0.0 if self.lines.group == "se2" else (0.0, 0.0, 0.0, 1.0)) \
                if at_t and self.lines.group in POSE_GROUPS else None
            if at_t and self.lines.group == "se2":
                twin._yaw, twin._yaw_t = 0.0, t
        return twin

    @property
    def settled(self):
        """Return True when the motion is near an asymptotically stable half, not in transit."""
        return self.origin is None and self.near is not None and \
            self.near.stability == "asymptotically_stable"

    def bound_for(self):
        """Return the half a transit under way is bound for, once it is decided, else None.

        Decided: the motion has crossed the hyperplane of the half it left and is
        held by the opposite half of that line, over a radian from the hyperplane;
        the arrival there (the turn) is then a matter of time.  A forecast's ensemble
        stops following a member here.
        """
        origin, hold = self.origin, self.hold
        if origin is None or hold is None or not math.isfinite(origin.crossing) or \
                origin.half.family is not None or hold.half.family is not None:
            return None
        half = hold.half
        return half if half.line == origin.half.line and half.sign != origin.half.sign else None

    def line_now(self):
        """Return (key, half) of the steady line nearest the latest state, or None."""
        return None if self._line is None else (self._line[0], self._line[4])

    def _track_near(self, t, omega, half, angle, energy, changed_from):
        """Follow the motion within ``angle_tolerance`` of a half (clean states)."""
        tol = self.angle_tolerance
        if changed_from is not None and angle < tol and half.stability != changed_from:
            self._emit("stability_changed", t, half, angle, energy,
                       old=changed_from, new=half.stability)
        if self.near is not None:
            away = self.lines.angle(omega, self.near)
            if away < tol:
                return
            if self.near.stability == "unstable":
                self._depart(t, omega, self.near, away, energy)
            self.near = None
        if angle >= tol or half.stability in UNDECIDED:
            self._candidate = None
            return
        if self._candidate is None or self._candidate[0].key != half.key:
            self._candidate = (half, t)
        if t - self._candidate[1] < self.dwell_time:
            return
        self.near, self._candidate = half, None
        if self.origin is not None:
            self._arrive(t, half, angle, energy)
        if half.stability == "unstable":
            self._emit("unstable_steady", t, half, angle, energy,
                       e_folding_time=self.lines.e_folding_time(half, energy))

    def _first_seen(self, t, omega):
        """Give a motion first seen between halves the origin on whose side it is.

        A stream (a recording's window, a toss from its release) may begin with the
        motion already on its way, far from the line it is leaving: it was not seen
        departing, but it is on one side of that line's hyperplane.  Among the lines
        with an unstable half on the motion's side, the nearest (largest |cosine|)
        gives that half as the origin (no ``departure`` event; a motion held by an
        unstable half departs from it as usual).  Crossing to the other side and
        arriving at the opposite half is then a turn from it, reported with
        ``departed`` false and no ``duration``.  A motion about a stable half (a toss
        about a stable axis) may cross the hyperplane, but never comes near the
        opposite half: nothing is reported.
        """
        if self.origin is not None or (self.hold is not None and
                                       self.hold.half.stability == "unstable"):
            return
        best, along = None, 0.0
        for line in (h for h in self.lines.halves if h.sign > 0):
            c = self.lines.cosine(omega, line)
            half = line if c >= 0.0 else self.lines.half(line.line, -1)
            if half.stability == "unstable" and abs(c) > abs(along):
                best, along = half, c
        if best is None:
            return
        self.origin = _Origin(best, t, side=(t, abs(along)), departed=False)
        entry = self._entry_at(t)
        if entry is not None:
            self._set_origin_pose(self.origin, entry)

    def _unarrived(self):
        """Report the transit that has crossed but not arrived, where the stream ends or breaks.

        The motion crossed the hyperplane of the half it left (``crossing_time``) and
        is on its way to the opposite half: PAST_HYPERPLANE beyond it after a departure
        seen, or held by that half (:meth:`bound_for`) when first seen between halves (a
        motion about a stable axis crosses the middle axis's hyperplane but never comes
        near its halves).  The turn is reported with ``arrived`` false, at the latest
        state, without the numbers only an arrival gives (``duration``, the pose's
        turn).  A transit that has not crossed is not, nor one still at the hyperplane:
        a wobble about it (gyroscope noise, a sensor frame a few degrees off) crosses it.
        """
        origin, last = self.origin, self.last
        if origin is None or last is None or self._line is None or \
                origin.half.family is not None or not math.isfinite(origin.crossing):
            return
        past = origin.departed and origin.side[1] < -math.sin(PAST_HYPERPLANE)
        if not past and self.bound_for() is None:
            return
        target = self.lines.half(origin.half.line, -origin.half.sign)
        self.origin = None
        t, omega = self._line[2], self._line[3]
        values = dict(arrived=False, crossing_time=origin.crossing,
                      from_line=origin.half.line, from_half=origin.half.half)
        if not origin.departed:
            values["departed"] = False
        self._emit(self._turn(origin.half, target), t, target,
                   self.lines.angle(omega, target), last[2], **values)

    def end(self):
        """End the stream here (a recording, a window, a node shutting down); return its events.

        An arrival waiting for a pose is released without it (:meth:`release`), and
        a transit that has crossed but not arrived is reported (``arrived`` false).
        """
        self._unarrived()
        return self.release()

    def _depart(self, t, omega, half, angle, energy):
        self._emit("departure", t, half, angle, energy)
        self.origin = _Origin(half, t, side=(t, self.lines.cosine(omega, half)))
        entry = self._entry_at(t)
        if entry is not None:
            self._set_origin_pose(self.origin, entry)

    def _follow_side(self, t, omega):
        """Keep the latest time the state crossed to the far side of the origin's hyperplane."""
        origin = self.origin
        if origin is None:
            return
        c = self.lines.cosine(omega, origin.half)
        t0, c0 = origin.side
        if c0 > 0.0 >= c:
            origin.crossing = t0 + (t - t0) * c0 / (c0 - c)
        origin.side = (t, c)

    def _follow_line(self, t, omega, half):
        """Keep when the nearest line last changed (a transition's ``crossing_time``).

        Between the two states the time is interpolated where the state is equally
        near both lines (|cosine| equal); for a family, the state's own time.
        """
        key = ("family", half.family) if half.family is not None else half.line
        line = self._line
        since = t
        if line is not None and line[0] != key:
            old_key, _, t0, w0, old = line
            if half.family is None and old is not None and old.family is None:
                g0 = abs(self.lines.cosine(w0, half)) - abs(self.lines.cosine(w0, old))
                g1 = abs(self.lines.cosine(omega, half)) - abs(self.lines.cosine(omega, old))
                if g0 < 0.0 <= g1:
                    since = t0 + (t - t0) * g0 / (g0 - g1)
        elif line is not None:
            since = line[1]
        self._line = (key, since, t, omega, half)

    def _leave_hold(self, t, omega, half, angle, energy):
        """Hold the motion by the nearest half within HOLD_ANGLE, until it is that far from it.

        The end of a hold whose closest approach was not found yet is that approach.
        Another half growing nearer does not end it (lines of a random system can be
        closer than 2 HOLD_ANGLE): only the tolerance decides between close halves.
        """
        limit = max(HOLD_ANGLE, self.angle_tolerance)
        hold = self.hold
        if hold is not None:
            hold.angle = angle if half.key == hold.half.key else \
                self.lines.angle(omega, hold.half)
            if hold.angle < limit:
                return
            self.hold = None
            if not (hold.tight or hold.passed):
                self._passed(t, omega, hold.half, hold.angle, energy)
        if half.family is None and angle < limit and half.stability not in UNDECIDED:
            self.hold = _Hold(half, angle, angle)
            origin = self.origin
            if origin is not None and not origin.departed and origin.half.key == half.key:
                # first seen on its way to the half it was taken to have left: it was
                # not leaving it, and its departure from it will be seen
                self.origin = None

    def _pass_hold(self, t, omega, energy):
        """Find the closest approach of a held motion that never comes within the tolerance."""
        hold = self.hold
        if hold is None or hold.tight or hold.passed:
            return
        angle = hold.angle
        if angle < self.angle_tolerance:
            hold.tight = True          # the tolerance has it (_track_near)
            return
        hold.least = min(hold.least, angle)
        if angle >= hold.least + PASS_RISE:
            hold.passed = True
            self._passed(t, omega, hold.half, angle, energy)

    def _passed(self, t, omega, half, angle, energy):
        """Depart from or arrive at ``half``: the motion passed its closest approach to it."""
        if self.origin is not None:
            kind = self._turn(self.origin.half, half)
            if kind in ("transition", None):
                # passing by another line is not arriving there; passing by the half
                # it left (never within the tolerance) does not restart the transit
                return
            self._arrive(t, half, angle, energy)
        if half.stability == "unstable" and self.origin is None:
            self._depart(t, omega, half, angle, energy)

    def gap(self, last_t, next_t=math.nan, reason="silence"):
        """Report that states between sim times ``last_t`` and ``next_t`` are missing.

        ``reason`` is ``sim_time_jump`` (found here) or what the node saw (``silence``:
        no state for longer than its threshold).  A ``gap`` event is emitted when the
        motion was being tracked; a departure under way is dropped (its arrival
        would be measured across the gap), and tracking restarts from the next state.
        """
        self._gap(last_t, next_t, reason)
        return self._drain()

    def _gap(self, last_t, next_t, reason):
        queued = [item for item in self._queue if item.origin is not None]
        for item in queued:
            self._measure(item, None)       # held arrivals are released without a pose
        self._unarrived()
        last, origin = self.last, self.origin
        if last is not None:
            half, angle, energy = last
            self._emit("gap", last_t, half, angle, energy, reason=reason,
                       resumed_at=float(next_t), gap_seconds=float(next_t) - last_t,
                       transit_dropped=origin is not None)
        self._forget()

    def release(self):
        """Return the events held for a pose that will not come, released without it.

        At the end of a stream (a recording's last arrival may wait for an eps/odom
        message that never comes), or after each state of a sensor that has no
        attitude: the arrival is reported without the pose key, as it would be after
        ``POSE_WAIT_STATES`` states.
        """
        for item in self._queue:
            if item.origin is not None:
                self._measure(item, None)
        return self._drain()

    def observe_pose(self, t, pose):
        """Take the pose at sim time t: E(2) yaw [rad], SO(3) quaternion (x, y, z, w).

        ``pose`` may also be a function returning it (or None when it is unusable):
        it is called only if the pose is needed, which spares the node decoding
        every eps/odom message (SO(3): two per transit; E(2): those in transit).
        """
        t = float(t)
        self._recent.append(("pose", t, pose))
        entry = [t, pose, False]
        self._poses.append(entry)
        origin, se2 = self.origin, self.lines.group == "se2"
        if origin is not None and origin.pose is None and t >= origin.t:
            self._set_origin_pose(origin, entry)
        elif se2 and self._yaw is not None and (origin is not None or self._waiting()):
            yaw = self._value(entry)
            if yaw is not None:
                # successive odometry messages turn by far less than pi
                self._yaw += math.remainder(yaw - self._yaw, 2.0 * math.pi)
                self._yaw_t = t
        for item in self._queue:
            if item.origin is not None and t >= item.event.t:
                self._measure(item, self._yaw if se2 else self._value(entry))
        return self._drain()

    def _value(self, entry):
        """Return the pose of a _poses entry (yaw, or quaternion), decoding it once."""
        if not entry[2]:
            pose = entry[1]() if callable(entry[1]) else entry[1]
            if pose is not None:
                pose = float(pose) if self.lines.group == "se2" else tuple(map(float, pose))
            entry[1], entry[2] = pose, True
        return entry[1]

    def _set_origin_pose(self, origin, entry):
        origin.pose = self._value(entry)
        if self.lines.group == "se2" and origin.pose is not None:
            self._yaw, self._yaw_t = origin.pose, entry[0]

    def _waiting(self):
        return any(item.origin is not None for item in self._queue)

    # -- events ---------------------------------------------------------------
    def _emit(self, kind, t, half, angle, energy, origin=None, **values):
        event = Event(kind, t, half, angle, energy, self.lines.revision, values)
        item = _Queued(event, origin)
        self._queue.append(item)
        if self.forecaster is not None:
            if kind in FORECAST_KINDS:
                self._wanted.append(item)
            elif kind in TURNS:
                item.scored_by, self._foreseen = self._foreseen, None
        return event

    def poll(self):
        """Return the events now complete: those whose forecast a worker has just finished."""
        return self._drain()

    @property
    def waiting(self):
        """Return how many events are held (for a pose, or for their forecast)."""
        return len(self._queue)

    def _drain(self):
        out, now = [], None
        while self._queue:
            item = self._queue[0]
            if item.origin is not None:
                break
            ready = item.forecast is None or item.forecast.done()
            if not ready:
                now = time.monotonic() if now is None else now
                if item.deadline is None or now < item.deadline:
                    break
                # it has waited long enough: out it goes, its forecast follows when done
                item.event.values["forecast_late"] = True
                self._late.append(item)
            self._queue.popleft()
            if item.forecast is not None and ready:
                item.event.values.update(_forecast_values(item))
            scored = item.scored_by
            if scored is not None and scored.forecast.done():
                item.event.values.update(score(_forecast_values(scored), scored.event.t,
                                               item.event))
            out.append(item.event)
        return out + self._late_forecasts()

    def _late_forecasts(self):
        """Return a ``forecast`` event for each late forecast now done (stamped as its event)."""
        out, waiting = [], []
        for item in self._late:
            if not item.forecast.done():
                waiting.append(item)
                continue
            event = item.event
            out.append(Event("forecast", event.t, event.half, event.angle, event.energy,
                             event.revision,
                             {"forecast_of": event.kind, **_forecast_values(item)}))
        self._late = waiting
        return out

    def _turn(self, origin, half):
        """Return the kind of an arrival at ``half`` from ``origin``, None for no turn."""
        if half.family is None and origin.family is None:
            if half.line != origin.line:
                return "transition"
        elif half.family != origin.family:
            return "transition"
        else:
            # on one family: back near the member it left, its opposite, or another one
            # both directions have |d|_I = 1: c is the cosine of the kinetic angle
            c = float(self.lines.unit(origin) @ self.lines.inertia @ half.direction)
            if abs(c) < math.cos(self.angle_tolerance):
                return "transition"
            if c < 0.0:
                return "reversal" if half.stability == "asymptotically_stable" else "flip"
            return None
        if half.sign == origin.sign:
            return None
        return "reversal" if half.stability == "asymptotically_stable" else "flip"

    def _arrive(self, t, half, angle, energy):
        origin, self.origin = self.origin, None
        self.arrived_from = origin      # what a forecast refines the crossing on
        kind = self._turn(origin.half, half)
        if kind is None or (kind == "transition" and not origin.departed):
            # back where it left from: no turn to report; or first seen between halves
            # and now near another line's: it was on its way there, not leaving that side
            return
        values = dict(duration=t - origin.t, from_line=origin.half.line,
                      from_half=origin.half.half) if origin.departed else \
            dict(departed=False, from_line=origin.half.line, from_half=origin.half.half)
        values["crossing_time"] = self._line[1] if kind == "transition" else origin.crossing
        if origin.half.family is not None:
            values["from_family"] = origin.half.family
        if self.lines.group not in POSE_GROUPS:
            self._emit(kind, t, half, angle, energy, **values)
            return
        self._emit(kind, t, half, angle, energy, origin=origin, **values)
        if self.lines.group == "se2":
            pose = self._yaw if self._yaw_t == t else None
        else:
            entry = self._entry_at(t)
            pose = self._value(entry) if entry is not None else None
        if pose is not None and origin.pose is not None:
            self._measure(self._queue[-1], pose)

    def _entry_at(self, t):
        """Return the _poses entry stamped t (its eps/odom came before the state), or None."""
        for entry in reversed(self._poses):
            if entry[0] == t:
                return entry
            if entry[0] < t:
                break
        return None

    def _measure(self, item, pose):
        """Add heading_change / axis_turn to a held arrival and release it."""
        event, origin = item.event, item.origin
        item.origin = None
        if origin.pose is None or pose is None:
            return
        if self.lines.group == "se2":
            event.values["heading_change"] = pose - origin.pose
        else:
            # the body-fixed direction of each line (its + half; a family's member),
            # carried into space
            d_from, d_to = (self.lines.unit(h if h.family is not None else
                                            self.lines.half(h.line, 1))
                            for h in (origin.half, event.half))
            event.values["axis_turn"] = angle_between(quat_rotate(origin.pose, d_from),
                                                      quat_rotate(pose, d_to))


def _forecast_values(item):
    """Return the forecast values a queued event carries (its reason if it failed)."""
    if item.forecast.cancelled():
        return {"forecast_superseded": True}    # a busy worker took a newer state's instead
    exc = item.forecast.exception()
    return failed(exc) if exc is not None else dict(item.forecast.result())


def reversal_events(trajectory, angle_tolerance=0.05, dwell_time=0.0, horizon=HORIZON,
                    members=MEMBERS):
    """Return the events the monitor would report on a :class:`Trajectory`.

    The same :class:`ReversalDetector` the ``eps_monitor`` node runs, fed each
    sample's state and then its pose, as eps/state and eps/odom bring them (as one
    block: :meth:`ReversalDetector.observe_states`).

    Parameters
    ----------
    trajectory : Trajectory
        From :func:`trajectory` (its description
        carries the steady lines and their stability, Theorem 2).
    angle_tolerance : float
        "Near a half-line" means a kinetic-energy angle below this [rad].
    dwell_time : float
        Sim seconds a motion must stay near before it counts [s].
    horizon : float
        Each ``unstable_steady``, ``departure`` and the first state are forecast this
        far [s] (``eps_ros.dynamics.forecast``); 0: no forecasts.
    members : int
        The ensemble of a forecast when the trajectory ran under process noise.

    Returns
    -------
    list of Event
        In order: ``forecast`` (the first state's), ``unstable_steady`` (with
        ``e_folding_time`` [s]), ``departure`` (both with the ``forecast_*`` keys),
        ``reversal`` / ``flip`` / ``transition`` (with ``duration`` [s] and, on
        E(2), ``heading_change`` [rad] or, on SO(3), ``axis_turn`` [rad]), ...
        (docs/monitor.md).

    """
    from .description import read_description
    from .simulation import Trajectory
    instance("trajectory", trajectory, Trajectory, "from eps.trajectory")
    angle_tolerance = real("angle_tolerance", angle_tolerance, 0.0, MAX_ANGLE_TOLERANCE, True)
    dwell_time = real("dwell_time", dwell_time, 0.0, MAX_DWELL_TIME)
    horizon = real("horizon", horizon, 0.0, MAX_HORIZON)
    forecaster = Forecaster(horizon, members) if horizon else None
    lines = read_description(trajectory.description)
    detector = ReversalDetector(lines, angle_tolerance, dwell_time, forecaster)
    columns = trajectory.pose_columns
    poses = None
    if lines.group == "se2":
        poses = [math.remainder(yaw, 2.0 * math.pi)
                 for yaw in trajectory.pose[:, columns.index("yaw")]]
    elif lines.group == "so3":
        poses = np.asarray(trajectory.pose, dtype=float)
    # the whole trajectory as one block: the same events as state by state
    return detector.observe_states(trajectory.t, trajectory.omega, poses)

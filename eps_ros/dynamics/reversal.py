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

Distances are angles in the kinetic-energy metric,
``angle(w, d) = arccos(w.I.d / sqrt(w.I.w d.I.d))``, so they do not depend on the
energy and, for the Suslov top and the Chaplygin sleigh, equal the phase of the
closed-form solution (docs/monitor.md).  Everything here is plain numpy: the
monitor node feeds it messages, tests feed it a :class:`Simulation`.
"""

from __future__ import annotations

import math
import operator
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .description import SCHEMA
from .eps_system import EPSSystem
from .errors import ModelError
from .group import quat_rotate
from .lie_algebra import LieAlgebra
from .steady_motions import STABILITIES

#: Groups whose pose arrives on eps/odom: arrivals measure heading_change (se2), axis_turn (so3).
POSE_GROUPS = ("se2", "so3")
#: States after an arrival without a matching pose before it is reported without one.
POSE_WAIT_STATES = 2
#: A step of sim time more than this many times the usual spacing of states is a gap.
GAP_SPACINGS = 5.0
#: States seen before the usual spacing is trusted.
SPACING_STATES = 8


class DescriptionError(ModelError):
    """An eps/description document that cannot be monitored (malformed, unknown schema)."""


@dataclass(frozen=True, eq=False)
class HalfLine:
    """One half of an SLSM: ``sign`` * ``direction`` of the description's line ``line``."""

    line: int
    sign: int                 # +1 along the description's direction, -1 opposite
    direction: np.ndarray     # full omega at energy T = 1 on this half
    stability: str

    @property
    def half(self):
        """Return '+1' or '-1', as the event values spell it."""
        return "+1" if self.sign > 0 else "-1"

    @property
    def key(self):
        """Return (line, sign): what identifies the half within one description."""
        return (self.line, self.sign)


class SteadyLines:
    """The SLSM half-lines of one described system and the kinetic-energy metric.

    Built from the eps/description document (:func:`description.describe`); the
    system itself is rebuilt from its structure constants, inertia, constraints
    and dissipation so that the linearisation can be evaluated at any energy.
    """

    def __init__(self, system, halves, name, group, labels, revision=0, recording_id="",
                 all_steady=False, trajectory_start=0.0, pending=False):
        self.system = system
        self.pending = pending      # the simulator is still searching the lines
        self.trajectory_start = float(trajectory_start)
        self.halves = tuple(halves)
        self.name, self.group, self.labels = name, group, tuple(labels)
        self.revision, self.recording_id = revision, recording_id
        self.all_steady = all_steady
        self.inertia = system.inertia
        self.n = system.n
        self._by_key = {(h.line, h.sign): h for h in self.halves}
        # one state is a handful of dot products: plain Python on tuples beats numpy's
        # per-call cost (and its cold-cache cost between states) for n up to ~10
        self._rows = tuple(tuple(map(float, row)) for row in self.inertia)
        self._unit, self._metric = {}, {}
        for h in self.halves:
            d = h.direction / math.sqrt(h.direction @ self.inertia @ h.direction)
            self._unit[h.key] = tuple(map(float, d))                       # d / |d|_I
            self._metric[h.key] = tuple(map(float, self.inertia @ d))     # I d / |d|_I
        self._lines = [h for h in self.halves if h.sign > 0]

    @classmethod
    def from_description(cls, doc):
        """Return the SteadyLines of a parsed description, or raise DescriptionError."""
        if not isinstance(doc, dict):
            raise DescriptionError("the description is not a JSON object")
        if doc.get("schema") != SCHEMA:
            raise DescriptionError(f"unknown description schema {doc.get('schema')!r}; "
                                   f"this monitor reads {SCHEMA!r}")
        try:
            with np.errstate(all="ignore"):   # overflow is reported by the checks below
                return cls._build(doc)
        except DescriptionError:
            raise
        except ModelError as exc:
            raise DescriptionError(f"the described system is invalid: {exc}") from None
        except KeyError as exc:
            raise DescriptionError(f"the description lacks {exc.args[0]!r}") from None
        except (TypeError, ValueError, IndexError, ArithmeticError,
                np.linalg.LinAlgError) as exc:
            raise DescriptionError(f"the description is malformed ({exc})") from None

    @classmethod
    def _build(cls, doc):
        labels = [str(x) for x in doc["labels"]]
        algebra = LieAlgebra(doc["structure_constants"], labels, name=str(doc["system"]))
        system = EPSSystem(algebra, doc["inertia"], doc["constraints"] or None,
                           doc["dissipation"], name=str(doc["system"]))
        halves = []
        for k, entry in enumerate(doc["steady_motions"]):
            d = np.asarray(entry["direction"], dtype=float)
            if d.shape != (system.n,) or not np.all(np.isfinite(d)) or not d.any():
                raise DescriptionError(f"steady_motions[{k}].direction must be {system.n} "
                                       "finite numbers, not all zero")
            stabilities = entry["stability"]
            for sign, stability in ((1, stabilities[0]), (-1, stabilities[1])):
                if stability not in STABILITIES:
                    raise DescriptionError(f"steady_motions[{k}].stability {stability!r} "
                                           f"is not one of {', '.join(STABILITIES)}")
                halves.append(HalfLine(k, sign, sign * d, stability))
        revision = doc["revision"] if "revision" in doc else 0
        if isinstance(revision, bool) or not isinstance(revision, int):
            raise DescriptionError(f"revision must be an integer; got {revision!r}")
        pending = doc.get("pending", [])
        if not isinstance(pending, list):
            raise DescriptionError(f"pending must be a list of field names; got {pending!r}")
        return cls(system, halves, str(doc["system"]), str(doc.get("group", "none")),
                   labels, revision, str(doc.get("recording_id", "")),
                   bool(doc.get("all_steady", False)), float(doc.get("trajectory_start", 0.0)),
                   pending="steady_motions" in pending)

    # -- geometry ------------------------------------------------------------
    @property
    def trackable(self):
        """Return True when some half-line is isolated (not ``neutral``)."""
        return not self.pending and not self.all_steady and \
            any(h.stability != "neutral" for h in self.halves)

    def half(self, line, sign):
        """Return the HalfLine ``(line, sign)``."""
        return self._by_key[(line, sign)]

    def same_physics(self, other):
        """Return True when ``other`` has the same system and lines (a node setting changed)."""
        a, b = self.system, other.system
        if self.labels != other.labels or len(self.halves) != len(other.halves):
            return False
        if not all(np.array_equal(x, y) for x, y in (
                (a.algebra.c, b.algebra.c), (a.inertia, b.inertia),
                (a.constraints, b.constraints), (a.dissipation, b.dissipation))):
            return False
        return all(h.key == g.key and h.stability == g.stability and
                   np.array_equal(h.direction, g.direction)
                   for h, g in zip(self.halves, other.halves))

    def unit(self, half):
        """Return the half's direction scaled to |d|_I = 1, as a tuple."""
        return self._unit[half.key]

    @staticmethod
    def warm_up():
        """Run the linear algebra of :meth:`e_folding_time` once (the first call loads code)."""
        np.linalg.eigvals(np.linalg.solve(np.eye(2), np.eye(2)))

    def _norm2(self, w):
        """Return w.I.w."""
        return sum(x * _dot(row, w) for x, row in zip(w, self._rows))

    def angle(self, omega, half, _along=None):
        """Return the kinetic-energy angle between omega and a half-line (accurate near 0)."""
        w = omega if isinstance(omega, tuple) else tuple(map(float, omega))
        along = _dot(self._metric[half.key], w) if _along is None else _along
        # the perpendicular part itself, not 1 - cos^2: no cancellation at small angles
        perp = tuple(x - along * d for x, d in zip(w, self._unit[half.key]))
        return math.atan2(math.sqrt(max(self._norm2(perp), 0.0)), along)

    def nearest(self, omega):
        """Return (half, angle, energy) of the half-line nearest omega, or None at rest."""
        if not self._lines:
            return None
        w = tuple(map(float, omega))
        two_t = self._norm2(w)
        if not two_t > 0.0:
            return None
        best, along = None, 0.0
        for line in self._lines:
            c = _dot(self._metric[line.key], w)
            if best is None or abs(c) > abs(along):
                best, along = line, c
        half = best if along >= 0.0 else self.half(best.line, -1)
        return half, self.angle(w, half, abs(along)), 0.5 * two_t

    def e_folding_time(self, half, energy):
        """Return 1 / max Re of the spectrum of (4.6) at the point of ``half`` with energy T.

        For K = 0 the field is homogeneous quadratic and the spectrum scales with
        sqrt(T); with friction it does not, so the Jacobian is evaluated at that point.
        """
        z = self.system.reduce_omega(half.direction * math.sqrt(energy))
        rate = float(np.linalg.eigvals(self.system.jacobian(z)).real.max())
        return 1.0 / rate if rate > 0.0 else math.inf


@dataclass
class Event:
    """One monitor event; ``values`` are the kind's extra keys, in order."""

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


@dataclass
class _Queued:
    event: Event
    origin: _Origin = None   # set while an arrival waits for its pose
    states_waited: int = 0


def _dot(a, b):
    return sum(map(operator.mul, a, b))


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
    its sim time is in, at most :data:`POSE_WAIT_STATES` further states.  Sim
    time running backwards (a simulator restarted) restarts tracking.
    """

    def __init__(self, lines, angle_tolerance=0.05, dwell_time=0.0):
        self.angle_tolerance = float(angle_tolerance)
        self.dwell_time = float(dwell_time)
        self.lines = lines
        self._poses = deque(maxlen=64)   # [t, pose or a function returning it, resolved]
        self._restart()

    def _restart(self):
        self._spacing, self._spaced = None, 0   # usual sim time between states
        self._queue = deque()      # events not yet returned (an arrival may wait for a pose)
        self._last_t = None
        self._forget()

    def _forget(self):
        """Drop what tracking knows of the motion (after a gap the states are not all in)."""
        self.near = None           # the HalfLine the motion is near (dwell done)
        self._candidate = None     # (HalfLine, since) while dwelling
        self.origin = None         # _Origin after a departure, until an arrival
        self._changed_from = None  # stability of the half near before a physics change
        self.last = None           # (half, angle, energy) of the latest state
        self._yaw = self._yaw_t = None   # E(2): yaw unwrapped since the departure, and when

    # -- input ----------------------------------------------------------------
    def set_lines(self, lines):
        """Follow a new description revision.

        Same system and lines (only a node setting such as the publish rate
        changed): tracking goes on.  Same labels but other physics (a parameter
        change that kept the state): the half the motion was near is re-found
        from the next state, which reports ``stability_changed`` if its stability
        differs; a transit under way is dropped (its line may be gone).
        Otherwise (another system, a restarted simulator, a trajectory restarted
        by eps/reset or initial.omega: a new ``trajectory_start``): tracking restarts.
        """
        old, self.lines = self.lines, lines
        if old.labels != lines.labels or old.recording_id != lines.recording_id or \
                old.trajectory_start != lines.trajectory_start:
            self._restart()
            self._poses.clear()
        elif old.same_physics(lines):
            # a node setting changed (maybe the publish rate: the spacing of states)
            self._spacing, self._spaced = None, 0
            # the same lines in the same order: carry the halves over by key
            if self.near is not None:
                self.near = lines.half(*self.near.key)
            if self.origin is not None:
                self.origin.half = lines.half(*self.origin.half.key)
            self._candidate = None
        else:
            self._changed_from = self.near.stability if self.near is not None else None
            self.near, self._candidate, self.origin = None, None, None
            self._queue.clear()

    def observe_state(self, t, omega):
        """Take one state at sim time t; return the events now complete (maybe none)."""
        t = float(t)
        if self._last_t is not None and t < self._last_t:
            self._restart()
        elif self._last_t is not None:
            step = t - self._last_t
            if self._spaced >= SPACING_STATES and step > GAP_SPACINGS * self._spacing:
                self._gap(self._last_t, t, "sim_time_jump")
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

    def _track(self, t, omega):
        found = self.lines.nearest(omega) if self.lines.trackable else None
        self.last = found
        changed_from, self._changed_from = self._changed_from, None
        if found is None:
            return
        half, angle, energy = found
        tol = self.angle_tolerance
        if changed_from is not None and angle < tol and half.stability != changed_from:
            self._emit("stability_changed", t, half, angle, energy,
                       old=changed_from, new=half.stability)
        if self.near is not None:
            away = self.lines.angle(omega, self.near)
            if away < tol:
                return
            if self.near.stability == "unstable":
                self._emit("departure", t, self.near, away, energy)
                self.origin = _Origin(self.near, t)
                entry = self._entry_at(t)
                if entry is not None:
                    self._set_origin_pose(self.origin, entry)
            self.near = None
        if angle >= tol or half.stability == "neutral":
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
        last, origin = self.last, self.origin
        if last is not None:
            half, angle, energy = last
            self._emit("gap", last_t, half, angle, energy, reason=reason,
                       resumed_at=float(next_t), gap_seconds=float(next_t) - last_t,
                       transit_dropped=origin is not None)
        self._forget()

    def observe_pose(self, t, pose):
        """Take the pose at sim time t: E(2) yaw [rad], SO(3) quaternion (x, y, z, w).

        ``pose`` may also be a function returning it (or None when it is unusable):
        it is called only if the pose is needed, which spares the node decoding
        every eps/odom message (SO(3): two per transit; E(2): those in transit).
        """
        t = float(t)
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
        self._queue.append(_Queued(event, origin))
        return event

    def _drain(self):
        out = []
        while self._queue and self._queue[0].origin is None:
            out.append(self._queue.popleft().event)
        return out

    def _arrive(self, t, half, angle, energy):
        origin, self.origin = self.origin, None
        if half.line == origin.half.line:
            if half.sign == origin.half.sign:
                return           # back where it left from: no turn to report
            kind = "reversal" if half.stability == "asymptotically_stable" else "flip"
        else:
            kind = "transition"
        values = dict(duration=t - origin.t, from_line=origin.half.line,
                      from_half=origin.half.half)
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
            # the body-fixed direction of each line (its + half), carried into space
            d_from = self.lines.unit(self.lines.half(origin.half.line, 1))
            d_to = self.lines.unit(self.lines.half(event.half.line, 1))
            event.values["axis_turn"] = angle_between(quat_rotate(origin.pose, d_from),
                                                      quat_rotate(pose, d_to))

"""The JSON document that describes a system: ``eps-ros analyze --json`` and ``eps/description``.

Its writer, :func:`describe`, and its reader, :func:`read_description` (the
monitor, the Rerun mirror: the system rebuilt from its structure constants,
inertia, constraints and dissipation, and its SLSM half-lines as
:class:`SteadyLines`), live here together, so the layout has one owner.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

import numpy as np

from .eps_system import EPSSystem
from .errors import ModelError
from .lie_algebra import LieAlgebra
from .steady_motions import STABILITIES

#: Version of the document's layout; readers (the monitor) refuse others.
SCHEMA = "eps_ros/description/1"


def _eig_pairs(eig):
    order = np.lexsort((-eig.imag, -eig.real))
    return [[float(eig[k].real), float(eig[k].imag)] for k in order]


def steady_motion_entry(line):
    """Return one SLSM as a JSON-ready dict (direction at energy T = 1).

    ``eigenvalues`` are those of (4.6) on the half-line along ``direction``,
    ``eigenvalues_reversed`` on the opposite one; ``stability`` names both halves
    in that order (:func:`steady_motions.half_stability`).
    """
    return {
        "direction": [float(x) for x in line.omega],
        "eigenvalues": _eig_pairs(line.eigenvalues),
        "eigenvalues_reversed": _eig_pairs(line.eigenvalues_reversed),
        "stability": list(line.stability),
        "unstable": line.unstable,
        "stable": line.stable,
        "index": line.index,
        "asymptotically_stable": bool(line.asymptotically_stable),
        "degenerate": bool(line.degenerate),
    }


def describe(simulation, parameters=None):
    """Return the description of a Simulation's system: the document of eps/description.

    Parameters
    ----------
    simulation : Simulation
        Its system, initial condition, method and steady motions are described.
    parameters : dict, optional
        Parameter values to include.

    Returns
    -------
    dict
        JSON-ready: ``schema``, ``system``, ``n``, ``p``, ``labels``,
        ``structure_constants``, ``inertia``, ``constraints``, ``dissipation``,
        ``group``, ``initial_omega``, ``energy`` [J], ``steady_motions`` (each with
        ``direction`` at T = 1, ``eigenvalues`` of (4.6), ``stability`` of both
        halves, ``index`` (4.7)), ``index_sum``, ``euler_characteristic`` (Theorem 3).

    """
    sysm = simulation.system
    steady = simulation.steady
    doc = {
        "schema": SCHEMA,
        "system": simulation.model.name,
        "n": sysm.n,
        "p": sysm.p,
        "labels": list(sysm.labels),
        "structure_constants": sysm.algebra.c.tolist(),
        "inertia": sysm.inertia.tolist(),
        "constraints": sysm.constraints.tolist(),
        "dissipation": sysm.dissipation.tolist(),
        "group": simulation.model.group,
        "initial_omega": [float(x) for x in sysm.full_omega(simulation.z_initial)],
        "energy": float(sysm.energy(simulation.z_initial)),
        "trajectory_start": simulation.trajectory_start,
        "method": simulation.method.name,
        "dt": simulation.dt,
        # fields still being computed: "steady_motions" while the search runs (its
        # list is empty and index_sum null until a later revision brings them)
        "pending": ["steady_motions"] if steady.pending else [],
        "all_steady": steady.all_steady,
        "steady_motions": [steady_motion_entry(line) for line in steady.lines],
        "index_sum": steady.index_sum,
        "euler_characteristic": steady.euler_characteristic,
    }
    if parameters is not None:
        doc["parameters"] = parameters
    return doc


def _dot(a, b):
    return sum(map(operator.mul, a, b))


def _unit_max(w):
    """Return w / max |w_i| (None at rest or when not finite): angles without underflow."""
    size = max(map(abs, w), default=0.0)
    if not 0.0 < size < math.inf:
        return None
    return tuple(x / size for x in w)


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
    def _read(cls, doc):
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
        """Return the kinetic-energy angle between omega and a half-line (accurate near 0).

        Scale-free: omega is divided by its largest component first, so a motion of
        1e-300 rad/s (whose w.I.w underflows) has its angle like any other.
        """
        w = omega if isinstance(omega, tuple) else tuple(map(float, omega))
        if _along is None:
            w = _unit_max(w) or w
        along = _dot(self._metric[half.key], w) if _along is None else _along
        # the perpendicular part itself, not 1 - cos^2: no cancellation at small angles
        perp = tuple(x - along * d for x, d in zip(w, self._unit[half.key]))
        return math.atan2(math.sqrt(max(self._norm2(perp), 0.0)), along)

    def nearest(self, omega):
        """Return (half, angle, energy) of the half-line nearest omega, or None at rest."""
        if not self._lines:
            return None
        w = tuple(map(float, omega))
        u = _unit_max(w)
        if u is None:
            return None
        best, along = None, 0.0
        for line in self._lines:
            c = _dot(self._metric[line.key], u)
            if best is None or abs(c) > abs(along):
                best, along = line, c
        half = best if along >= 0.0 else self.half(best.line, -1)
        # T itself may underflow to 0 for a tiny motion: the angle does not
        return half, self.angle(u, half, abs(along)), 0.5 * self._norm2(w)

    def e_folding_time(self, half, energy):
        """Return 1 / max Re of the spectrum of (4.6) at the point of ``half`` with energy T.

        For K = 0 the field is homogeneous quadratic and the spectrum scales with
        sqrt(T); with friction it does not, so the Jacobian is evaluated at that point.
        """
        z = self.system.reduce_omega(half.direction * math.sqrt(energy))
        rate = float(np.linalg.eigvals(self.system.jacobian(z)).real.max())
        return 1.0 / rate if rate > 0.0 else math.inf


def read_description(doc):
    """Return the SteadyLines of a parsed description (a dict), or raise DescriptionError.

    The inverse of :func:`describe`: every field a reader relies on is checked
    (schema, shapes, finiteness, stability names), so a malformed document is
    one clear error, never an exception from deep inside the linear algebra.

    Parameters
    ----------
    doc : dict
        A description, as :func:`describe` or eps/description gives it.

    Returns
    -------
    SteadyLines
        The rebuilt system, its half-lines with their stability, and the
        kinetic-energy metric (``angle``, ``nearest``, ``e_folding_time``).

    Raises
    ------
    DescriptionError
        What is wrong with the document.

    """
    return SteadyLines._read(doc)

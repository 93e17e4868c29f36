"""The JSON document that describes a system: ``eps-ros analyze --json`` and ``eps/description``.

Its writer, :func:`describe`, and its reader, :func:`read_description` (the
monitor, the Rerun mirror: the system rebuilt from its structure constants,
inertia, constraints and dissipation, and its SLSM half-lines as
:class:`SteadyLines`), live here together, so the layout has one owner.
"""

from __future__ import annotations

import copy
import math
import operator
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .eps_system import EPSSystem
from .errors import ModelError
from .integrators import METHODS
from .lie_algebra import LieAlgebra
from .noise import MAX_NOISE
from .steady_families import FAMILY_STABILITIES, spectrum_type, transverse_spectrum
from .steady_motions import STABILITIES
from .subspace import null_space

#: Version of the document's layout.  2 added ``families`` and ``theorem3``; every field
#: of 1 is still there with its meaning, so the readers here take both.
SCHEMA = "eps_ros/description/2"
#: The layouts :func:`read_description` reads.
SCHEMAS = ("eps_ros/description/1", SCHEMA)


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


def family_entry(family):
    """Return one family of steady motions as a JSON-ready dict.

    ``real_points`` are full omega at T = 1 (at most
    :data:`steady_families.MAX_POINTS`); ``stability`` and ``eigenvalues`` (the
    spectrum of (4.6) transverse to the family) are at each point, ``..._reversed``
    at its opposite; ``span`` (orthonormal rows) when ``linear``.
    """
    return {
        "dimension": family.dimension,
        "degree": family.degree,
        "linear": bool(family.linear),
        # + 0.0: no -0.0 from the echelon form's sign fixing in the document
        "span": None if family.span is None else [[float(x) + 0.0 for x in v]
                                                  for v in family.span.T],
        "real_points": [[float(x) + 0.0 for x in w] for w in family.points],
        "stability": list(family.stability),
        "stability_reversed": list(family.stability_reversed),
        "eigenvalues": [_eig_pairs(e) for e in family.eigenvalues],
        "eigenvalues_reversed": [_eig_pairs(e) for e in family.eigenvalues_reversed],
        "certified": bool(family.certified),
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
        halves, ``index`` (4.7)), ``families`` of steady motions that are not
        isolated (``family_entry``), ``undecomposed_points`` (singular witness
        points no family holds: a non-reduced family may be missing where it is not
        0), ``index_sum``, ``euler_characteristic``
        (Theorem 3) and ``theorem3`` (null when it applies, else why not).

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
        "search_failed": steady.failed,
        "all_steady": steady.all_steady,
        "steady_motions": [steady_motion_entry(line) for line in steady.lines],
        "families": [family_entry(f) for f in steady.families],
        "undecomposed_points": steady.undecomposed,
        "index_sum": steady.index_sum,
        "theorem3": steady.theorem3,
        "euler_characteristic": steady.euler_characteristic,
    }
    if parameters is not None:
        doc["parameters"] = parameters
    return doc


def _dot(a, b):
    return sum(map(operator.mul, a, b))


class DescriptionError(ModelError):
    """An eps/description document that cannot be monitored (malformed, unknown schema)."""


@dataclass(frozen=True, eq=False)
class HalfLine:
    """One half of an SLSM: ``sign`` * ``direction`` of the description's line ``line``."""

    line: int
    sign: int                 # +1 along the description's direction, -1 opposite
    direction: np.ndarray     # full omega at energy T = 1 on this half
    stability: str
    family = None             # the index of a family (FamilyMember), None for a line

    @property
    def half(self):
        """Return '+1' or '-1', as the event values spell it."""
        return "+1" if self.sign > 0 else "-1"

    @property
    def key(self):
        """Return (line, sign): what identifies the half within one description."""
        return (self.line, self.sign)


class FamilyMember:
    """The member of a family of steady motions nearest a state, seen as a half-line.

    ``line`` is -1 and ``half`` '+1' (a family holds both halves of each of its lines);
    ``family`` is its index in the description's ``families``.  Its stability (the
    transverse spectrum of (4.6) there, :mod:`steady_families`) is computed when first
    asked for: a state far from every steady motion never pays for it.
    """

    line, sign, half = -1, 1, "+1"

    def __init__(self, lines, family, direction):
        self._lines, self.family, self.direction = lines, family, direction
        self._stability = None
        # the direction at |d|_I = 1 and I times it (SteadyLines.unit, .cosine), when first
        # asked: a member's direction is fixed
        self.unit = self.metric = None

    @property
    def key(self):
        """Return ('family', index): a motion anywhere on the family is near the same one."""
        return ("family", self.family)

    @property
    def stability(self):
        """Return the type of the transverse spectrum here (:data:`FAMILY_STABILITIES`)."""
        if self._stability is None:
            eig, scale = self._lines.transverse(self, 1.0)
            self._stability = spectrum_type(eig, scale)
        return self._stability


class SteadyLines:
    """The SLSM half-lines of one described system and the kinetic-energy metric.

    Built from the eps/description document (:func:`description.describe`); the
    system itself is rebuilt from its structure constants, inertia, constraints
    and dissipation so that the linearisation can be evaluated at any energy.
    """

    def __init__(self, system, halves, name, group, labels, revision=0, recording_id="",
                 all_steady=False, trajectory_start=0.0, pending=False, families=(),
                 state_spacing=None, search_failed=None, undecomposed=0,
                 integration=("gauss4", 0.01), process_noise=0.0):
        self.system = system
        # how the plant is integrated (method, dt [s]) and the intensity of its process
        # noise: what a forecast integrates the model with (:mod:`forecast`)
        self.integration, self.process_noise = integration, process_noise
        self.search_failed = search_failed  # why the search gave no answer, or None
        self.undecomposed = undecomposed    # singular witness points on no family found
        # sim seconds between published states, from the described publish_rate and
        # real_time_factor (None when the document does not carry them)
        self.state_spacing = state_spacing
        # each family: (span's I-orthonormal basis, n x k, or None; its real points, I-unit)
        self.families = tuple(families)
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
        self._last = None       # the last state asked about (:meth:`_state`)
        self._unit, self._metric = {}, {}
        for h in self.halves:
            d = h.direction / math.sqrt(h.direction @ self.inertia @ h.direction)
            self._unit[h.key] = tuple(map(float, d))                       # d / |d|_I
            self._metric[h.key] = tuple(map(float, self.inertia @ d))     # I d / |d|_I
        self._lines = [h for h in self.halves if h.sign > 0]
        self._families = [self._family_geometry(*f) for f in self.families]
        # a linear family's span as tuples (its columns U_j and I U_j): one state's angle
        # to it in plain Python, as a line's (:meth:`_family_angle`)
        self._spans = [None if U is None else
                       (tuple(tuple(map(float, col)) for col in U.T),
                        tuple(tuple(map(float, col)) for col in (self.inertia @ U).T))
                       for U, _ in self._families]

    def _family_geometry(self, span, points):
        """Return (U, points): U I-orthonormal on a linear family's span, else the points."""
        unit = [w / math.sqrt(w @ self.inertia @ w) for w in points]
        if span is None:
            return None, np.array(unit).reshape(-1, self.n)
        S = np.asarray(span, float).T                  # n x k
        L = np.linalg.cholesky(S.T @ self.inertia @ S)
        return S @ np.linalg.inv(L).T, np.array(unit).reshape(-1, self.n)

    @classmethod
    def _read(cls, doc):
        if not isinstance(doc, dict):
            raise DescriptionError("the description is not a JSON object")
        if doc.get("schema") not in SCHEMAS:
            raise DescriptionError(f"unknown description schema {doc.get('schema')!r}; "
                                   f"this monitor reads {' and '.join(map(repr, SCHEMAS))}")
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
        params = doc.get("parameters") or {}
        spacing = None
        if isinstance(params, dict):
            rate, factor = params.get("publish_rate"), params.get("real_time_factor")
            if all(isinstance(x, (int, float)) and not isinstance(x, bool) and
                   0.0 < x < math.inf for x in (rate, factor)):
                spacing = float(factor) / float(rate)
        if not isinstance(pending, list):
            raise DescriptionError(f"pending must be a list of field names; got {pending!r}")
        integration = (str(doc.get("method", "gauss4")), float(doc.get("dt", 0.01)))
        if integration[0] not in METHODS or not 0.0 < integration[1] < math.inf:
            raise DescriptionError(f"method must be one of {', '.join(METHODS)} and dt a "
                                   f"positive number of seconds; got {integration}")
        sigma = params.get("noise.process", 0.0) if isinstance(params, dict) else 0.0
        if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or \
                not 0.0 <= sigma <= MAX_NOISE:
            raise DescriptionError(f"parameters.noise.process must be a number in [0, "
                                   f"{MAX_NOISE:g}]; got {sigma!r}")
        failed = doc.get("search_failed")
        if failed is not None and not isinstance(failed, str):
            raise DescriptionError(f"search_failed must be a sentence or null; got {failed!r}")
        undecomposed = doc.get("undecomposed_points", 0)
        if isinstance(undecomposed, bool) or not isinstance(undecomposed, int) or \
                undecomposed < 0:
            raise DescriptionError(f"undecomposed_points must be a count; got {undecomposed!r}")
        return cls(system, halves, str(doc["system"]), str(doc.get("group", "none")),
                   labels, revision, str(doc.get("recording_id", "")),
                   bool(doc.get("all_steady", False)), float(doc.get("trajectory_start", 0.0)),
                   pending="steady_motions" in pending,
                   families=[_read_family(k, entry, system.n)
                             for k, entry in enumerate(doc.get("families", []))],
                   state_spacing=spacing, search_failed=failed, undecomposed=undecomposed,
                   integration=integration, process_noise=float(sigma))

    def copy(self):
        """Return a copy with its own cache of the last state (for another thread's detector)."""
        twin = copy.copy(self)
        twin._last = None
        return twin

    # -- geometry ------------------------------------------------------------
    @cached_property
    def trackable(self):
        """Return True when some half-line is isolated (not ``neutral``) or a family is real."""
        return not self.pending and not self.all_steady and (
            any(h.stability != "neutral" for h in self.halves) or
            any(len(points) for _, points in self._families))

    def half(self, line, sign):
        """Return the HalfLine ``(line, sign)``."""
        return self._by_key[(line, sign)]

    def same_physics(self, other):
        """Return True when ``other`` has the same system and lines (a node setting changed)."""
        a, b = self.system, other.system
        if self.labels != other.labels or len(self.halves) != len(other.halves) or \
                len(self.families) != len(other.families):
            return False
        if not all(np.array_equal(x, y) for x, y in (
                (a.algebra.c, b.algebra.c), (a.inertia, b.inertia),
                (a.constraints, b.constraints), (a.dissipation, b.dissipation))):
            return False
        return all(h.key == g.key and h.stability == g.stability and
                   np.array_equal(h.direction, g.direction)
                   for h, g in zip(self.halves, other.halves)) and all(
            (f[0] is None) == (g[0] is None) and np.array_equal(f[1], g[1]) and
            (f[0] is None or np.array_equal(f[0], g[0]))
            for f, g in zip(self.families, other.families))

    def unit(self, half):
        """Return the half's direction scaled to |d|_I = 1, as a tuple."""
        if half.family is not None:
            if half.unit is None:
                d = half.direction
                half.unit = tuple(map(float, d / math.sqrt(d @ self.inertia @ d)))
            return half.unit
        return self._unit[half.key]

    @staticmethod
    def warm_up():
        """Run the linear algebra of :meth:`e_folding_time` once (the first call loads code)."""
        np.linalg.eigvals(np.linalg.solve(np.eye(2), np.eye(2)))

    def _state(self, omega):
        """Return (w, u, Iu, u.I.u, size) of a state, u = w / size, size = max |w_i|.

        The monitor asks several questions of each state (its nearest half, an angle,
        a side): the last state's answer is kept, so its metric is computed once.
        """
        w = omega if isinstance(omega, tuple) else tuple(map(float, omega))
        if self._last is not None and self._last[0] == w:
            return self._last
        size = max(map(abs, w), default=0.0)
        if 0.0 < size < math.inf:
            u = tuple(x / size for x in w)
            iu = tuple(_dot(row, u) for row in self._rows)
            state = (w, u, iu, _dot(u, iu), size)
        else:
            state = (w, None, None, 0.0, size)
        self._last = state
        return state

    def angle(self, omega, half):
        """Return the kinetic-energy angle between omega and a half-line (accurate near 0).

        Scale-free: omega is divided by its largest component first, so a motion of
        1e-300 rad/s (whose w.I.w underflows) has its angle like any other.
        """
        w, u, iu, _, _ = self._state(omega)
        if half.family is not None:
            return self._family_angle(half.family, u, iu)[0]
        if u is None:
            u, iu = w, tuple(_dot(row, w) for row in self._rows)
        return self._line_angle(u, iu, half.key, _dot(self._metric[half.key], u))

    def _line_angle(self, u, iu, key, along):
        """Return the angle of u (with I u) to the half-line ``key``, given u.I.d."""
        # the perpendicular part itself, not 1 - cos^2: no cancellation at small angles;
        # I perp = I u - along I d
        perp = [x - along * d for x, d in zip(u, self._unit[key])]
        iperp = [x - along * m for x, m in zip(iu, self._metric[key])]
        return math.atan2(math.sqrt(max(_dot(perp, iperp), 0.0)), along)

    def cosine(self, omega, half):
        """Return w.I.d / (|w|_I |d|_I) for a half-line d: its side of the hyperplane.

        Positive on the half's side of the hyperplane kinetically orthogonal to its
        line, negative on the opposite half's side; 0 at rest.
        """
        _, u, _, nu, _ = self._state(omega)
        if u is None:
            return 0.0
        if half.family is None:
            metric = self._metric[half.key]
        else:
            if half.metric is None:
                half.metric = tuple(map(float, self.inertia @ np.asarray(self.unit(half))))
            metric = half.metric
        return _dot(metric, u) / math.sqrt(nu)

    def family_geometry(self, k):
        """Return (U, points) of family k: U I-orthonormal on its span (or None), I-unit points."""
        return self._families[k]

    def _family_angle(self, k, u, iu):
        """Return (angle, nearest member at |d|_I = 1) from u (with I u) to family k's real part.

        A linear family: the angle to its span in the kinetic metric (the member is
        the I-orthogonal projection U c, c = U^T I w, U I-orthonormal), from the
        perpendicular part itself as for a line.  A non-linear one: to the nearest of
        its real sample points, up to sign.
        """
        if u is None:
            return math.pi, None
        span = self._spans[k]
        if span is not None:
            columns, metrics = span
            c = [_dot(col, iu) for col in columns]
            perp, iperp = list(u), list(iu)
            for cj, col, icol in zip(c, columns, metrics):
                perp = [x - cj * y for x, y in zip(perp, col)]
                iperp = [x - cj * y for x, y in zip(iperp, icol)]
            size = math.sqrt(_dot(c, c))
            angle = math.atan2(math.sqrt(max(_dot(perp, iperp), 0.0)), size)
            if size == 0.0:
                return angle, np.array(columns[0])
            member = [0.0] * len(u)
            for cj, col in zip(c, columns):
                member = [m + cj / size * y for m, y in zip(member, col)]
            return angle, np.array(member)
        _, points = self._families[k]
        if not len(points):
            return math.pi, None
        w = np.array(u)
        norm = math.sqrt(max(_dot(u, iu), 0.0))
        c = points @ self.inertia @ w
        j = int(np.argmax(np.abs(c)))
        member = points[j] * math.copysign(1.0, c[j])
        return math.acos(min(1.0, abs(float(c[j])) / norm)), member

    def transverse(self, member, energy):
        """Return the transverse spectrum of (4.6) (and its scale) at a family member, energy T."""
        U, points = self._families[member.family]
        d = member.direction
        z = self.system.reduce_omega(d / math.sqrt(d @ self.inertia @ d) * math.sqrt(2 * energy))
        if U is not None:
            tangent = np.column_stack([self.system.reduce_omega(u) for u in U.T])
        else:
            tangent = np.column_stack([z, *self._nonlinear_tangent(z)])
        return transverse_spectrum(self.system, z, tangent)

    def _nonlinear_tangent(self, z):
        """Return the kernel of dQ(z, .) beside z: the non-linear family's cone at z."""
        J = 2.0 * np.einsum("aij,j->ai", self.system.Q, z)
        return list(null_space(J, rcond=1e-7).T)

    def nearest(self, omega):
        """Return (half, angle, energy) of the steady motion nearest omega, or None at rest.

        The half is a :class:`HalfLine` of an isolated line or the
        :class:`FamilyMember` of a family, whichever is nearer.
        """
        w, u, iu, nu, size = self._state(omega)
        if u is None or not (self._lines or self._families):
            return None
        # T itself may underflow to 0 for a tiny motion: the angle does not
        energy = 0.5 * size * size * nu
        found = None
        for k in range(len(self._families)):
            angle, member = self._family_angle(k, u, iu)
            if member is not None and (found is None or angle < found[1]):
                found = (FamilyMember(self, k, member), angle)
        if not self._lines:
            return None if found is None else (found[0], found[1], energy)
        best, along = None, 0.0
        for line in self._lines:
            c = _dot(self._metric[line.key], u)
            if best is None or abs(c) > abs(along):
                best, along = line, c
        half = best if along >= 0.0 else self.half(best.line, -1)
        angle = self._line_angle(u, iu, half.key, abs(along))
        if found is not None and found[1] < angle:
            half, angle = found
        return half, angle, energy

    def e_folding_time(self, half, energy):
        """Return 1 / max Re of the spectrum of (4.6) at the point of ``half`` with energy T.

        For K = 0 the field is homogeneous quadratic and the spectrum scales with
        sqrt(T); with friction it does not, so the Jacobian is evaluated at that point.
        At a family member the spectrum is the transverse one.
        """
        if half.family is not None:
            rate = float(self.transverse(half, energy)[0].real.max(initial=-math.inf))
            return 1.0 / rate if rate > 0.0 else math.inf
        z = self.system.reduce_omega(half.direction * math.sqrt(energy))
        rate = float(np.linalg.eigvals(self.system.jacobian(z)).real.max())
        return 1.0 / rate if rate > 0.0 else math.inf


def _read_family(k, entry, n):
    """Return (span or None, real points) of one ``families`` entry, checked."""
    where = f"families[{k}]"
    points = np.asarray(entry["real_points"], dtype=float).reshape(-1, n) \
        if entry["real_points"] else np.zeros((0, n))
    if not np.all(np.isfinite(points)) or (len(points) and not np.all(points.any(axis=1))):
        raise DescriptionError(f"{where}.real_points must be rows of {n} finite numbers, "
                               "not all zero")
    for stability in entry.get("stability", []):
        if stability not in FAMILY_STABILITIES:
            raise DescriptionError(f"{where}.stability {stability!r} is not one of "
                                   f"{', '.join(FAMILY_STABILITIES)}")
    span = entry.get("span")
    if span is None:
        return None, points
    S = np.asarray(span, dtype=float)
    if S.ndim != 2 or S.shape[1] != n or not np.all(np.isfinite(S)) or \
            np.linalg.matrix_rank(S) != S.shape[0]:
        raise DescriptionError(f"{where}.span must be independent rows of {n} finite numbers")
    return S, points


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

"""The kinetic-energy geometry of a block of states at once: what the detector asks of each.

:class:`SteadyLines` answers for one state (nearest half-line, angle, side)
in plain Python, the cheapest way for one.  :class:`StateBlock` answers for N
states in a few numpy passes: the nearest steady motion of every state (an
isolated half-line of (4.3) or a family), its kinetic angle
arccos(w.I.d / sqrt(w.I.w d.I.d)), the energy, and on demand the angle to and
the side of one given half.  :meth:`ReversalDetector.observe_states` uses it to
find the states at which none of its rules can decide anything, and passes over
them in one step (the rules themselves stay in the detector, one copy).

The numbers agree with the one-state answers to rounding, not bit for bit (the
sums run in another order); the detector therefore leaves every state within
:data:`MARGIN` of one of its thresholds to the one-state rules.
"""

from __future__ import annotations

import numpy as np

#: States this close to a threshold of the rules [rad, or relative] are decided one by one.
MARGIN = 1e-9
#: The stabilities on which no event is built (as ``reversal.UNDECIDED``).
UNDECIDED = ("neutral", "degenerate")


class StateBlock:
    """The geometry of the states ``omega`` (N x n) against the lines of ``lines``.

    Attributes (arrays over the N states): ``rest`` (no direction: at rest or not
    finite), ``key`` (the nearest steady motion: the line's index, or -1 - k for
    family k), ``sign`` (+1 / -1: which half of that line), ``angle`` (to it
    [rad]), ``decided`` (an isolated half whose stability is neither neutral nor
    degenerate), ``family`` (the nearest is a family member), ``close`` (the choice
    of the nearest is within rounding of another).
    """

    def __init__(self, lines, omega):
        self.lines = lines
        # the angle to and the side of a half, over the whole block, once asked: the
        # detector asks of the same half window after window
        self._angles, self._cosines = {}, {}
        W = np.asarray(omega, dtype=float)
        with np.errstate(invalid="ignore", over="ignore"):
            size = np.abs(W).max(axis=1) if W.size else np.zeros(len(W))
            self.rest = ~((size > 0.0) & (size < np.inf))
            U = W / np.where(self.rest, 1.0, size)[:, None]
            self.U, self.IU = U, U @ lines.inertia.T
            self.nu = np.einsum("ij,ij->i", U, self.IU)
            self.energy = 0.5 * size * size * self.nu
        N = len(W)
        self.key = np.full(N, -(10 ** 6), dtype=np.int64)
        self.sign = np.ones(N, dtype=np.int64)
        self.angle = np.full(N, np.inf)
        self.close = np.zeros(N, dtype=bool)
        self.family = np.zeros(N, dtype=bool)
        self.decided = np.zeros(N, dtype=bool)
        plus = lines._lines
        if plus:
            metric = np.array([lines._metric[h.key] for h in plus])       # L x n: I d
            along = U @ metric.T                                           # N x L
            mag = np.abs(along)
            best = np.argmax(mag, axis=1)
            rows = np.arange(N)
            a = along[rows, best]
            if len(plus) > 1:
                top2 = np.sort(mag, axis=1)[:, -2:]
                self.close |= top2[:, 1] - top2[:, 0] <= MARGIN * top2[:, 1]
            self.key = np.array([h.line for h in plus])[best]
            self.sign = np.where(a >= 0.0, 1, -1)
            self.angle = self._line_angles(np.abs(a), best, self.sign)
            table = {h.key: h.stability not in UNDECIDED for h in lines.halves}
            lines_of = np.array([h.line for h in plus])
            ok = np.array([[table[(ln, 1)], table[(ln, -1)]] for ln in lines_of])
            self.decided = ok[best, np.where(self.sign > 0, 0, 1)]
        for k in range(len(lines._families)):
            angle = self.family_angle(k)
            nearer = angle < self.angle
            self.close |= np.abs(angle - self.angle) <= MARGIN
            self.key = np.where(nearer, -1 - k, self.key)
            self.angle = np.where(nearer, angle, self.angle)
            self.family |= nearer
            self.decided &= ~nearer
        self.angle[self.rest] = np.nan

    def _line_angles(self, along, best, sign):
        """Return the angles of the states to the halves (line ``best``, ``sign``), given u.I.d."""
        lines = self.lines
        plus = lines._lines
        units = np.array([lines._unit[h.key] for h in plus])[best] * sign[:, None]
        metrics = np.array([lines._metric[h.key] for h in plus])[best] * sign[:, None]
        perp = self.U - along[:, None] * units
        iperp = self.IU - along[:, None] * metrics
        return np.arctan2(np.sqrt(np.maximum(np.einsum("ij,ij->i", perp, iperp), 0.0)), along)

    def family_angle(self, k, rows=slice(None)):
        """Return the angles of the states ``rows`` to family k's real part (as SteadyLines')."""
        span, points = self.lines.family_geometry(k)
        U, IU, nu = self.U[rows], self.IU[rows], self.nu[rows]
        if span is not None:
            c = IU @ span
            perp = U - c @ span.T
            iperp = perp @ self.lines.inertia.T
            return np.arctan2(np.sqrt(np.maximum(np.einsum("ij,ij->i", perp, iperp), 0.0)),
                              np.linalg.norm(c, axis=1))
        if not len(points):
            return np.full(len(U), np.pi)
        c = np.abs(IU @ points.T).max(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.arccos(np.minimum(1.0, c / np.sqrt(nu)))

    def angle_to(self, half, rows=slice(None)):
        """Return the angles of the states ``rows`` to one half (a HalfLine or FamilyMember)."""
        key = ("family", half.family) if half.family is not None else half.key
        if key not in self._angles:
            self._angles[key] = self._angle_to(half)
        return self._angles[key][rows]

    def _angle_to(self, half):
        if half.family is not None:
            return self.family_angle(half.family)
        lines = self.lines
        unit, metric = np.array(lines._unit[half.key]), np.array(lines._metric[half.key])
        U, IU = self.U, self.IU
        along = U @ metric
        perp = U - along[:, None] * unit
        iperp = IU - along[:, None] * metric
        return np.arctan2(np.sqrt(np.maximum(np.einsum("ij,ij->i", perp, iperp), 0.0)), along)

    def cosine_to(self, half, rows=slice(None)):
        """Return w.I.d / (|w|_I |d|_I) of the states ``rows`` for a half (its side)."""
        lines = self.lines
        key = half.key if half.family is None else ("member", half.family, lines.unit(half))
        if key not in self._cosines:
            metric = np.array(lines._metric[half.key]) if half.family is None else \
                lines.inertia @ np.asarray(lines.unit(half))
            with np.errstate(invalid="ignore", divide="ignore"):
                self._cosines[key] = (self.U @ metric) / np.sqrt(self.nu)
        return self._cosines[key][rows]

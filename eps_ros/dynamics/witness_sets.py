"""Numerical irreducible decomposition of a homogeneous quadratic system P(y, y) = 0.

The positive-dimensional part of the solution set V in P^{q-1}, one dimension d
at a time from the top (q - 2) down to 1, as in Sommese, Verschelde and Wampler
(*Numerical decomposition of the solution sets of polynomial systems into
irreducible components*, SIAM J. Numer. Anal. 38, 2001), the method Bertini and
HomotopyContinuation.jl implement:

1. **Witness superset.**  V is cut by d random complex hyperplanes L y = 0 and
   the system randomised to q - 1 - d quadrics; in the slice's own coordinates
   that is a square system solved by :mod:`homotopy`'s total-degree homotopy
   (2^(q-1-d) paths).  End points that satisfy the whole system P, not just its
   randomisation, are on V.
2. **Junk removal.**  A witness point is a regular isolated point of V cut by
   the slice: the Jacobian of [P; L] has rank q - 1 there.  A point on a
   component of larger dimension (found before) never is, since that
   component's own slice through it is positive-dimensional.  The singular end
   points are sorted by a membership test, the larger components' witness points
   moved to a slice through the point (a linear component: the point is in its
   span): junk if some component holds it, else a singular witness point (of a
   non-reduced component), which is counted, not decomposed.
3. **Irreducible pieces.**  Monodromy: the slice is moved around random loops
   and the points it carries come back permuted; points in one orbit are on one
   irreducible component.  The trace test certifies an orbit: the sum of its
   points, in a fixed affine chart, is linear in a parallel translation of the
   slice exactly when the orbit is a whole component.  Its size is the degree;
   degree 1 is a linear space.

Everything here is complex projective geometry; which pieces are real, and what
they mean for the mechanics, is :mod:`steady_families`' business.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .homotopy import Segment, TotalDegreeHomotopy, Tracking, track, track_all
from .subspace import null_space

#: Relative residual |P(y, y)| / |y|^2 below which a polished point is on V.
ON_VARIETY = 1e-9
#: Projective distance below which two points are the same.
SAME_POINT = 1e-7
#: Singular values below this (relative to the largest) count as zero (ranks).
RANK_TOL = 1e-7
#: Monodromy loops without a new merge, after which an orbit that fails the trace test
#: is reported as it is (never reached on the systems of the test suite).
MAX_LOOPS = 24
#: Singular end points of one dimension tested for membership in non-linear components.
MEMBERSHIP_TESTS = 8
#: Relative second difference of the trace below which it is linear.
TRACE_TOL = 1e-6


def crandn(rng, *shape):
    """Return standard complex Gaussian samples of ``shape``."""
    return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)


def _unit(y):
    """Return each row scaled to unit norm and its largest entry made real positive."""
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    k = np.argmax(np.abs(y), axis=-1)
    phase = np.take_along_axis(y, k[..., None], axis=-1)
    return y * (np.abs(phase) / phase)


def projective_distance(a, b):
    """Return the distance between the lines through a and b (rows), sin of their angle."""
    a, b = _unit(np.atleast_2d(a)), _unit(np.atleast_2d(b))
    overlap = np.abs(np.einsum("bi,bi->b", a.conj(), b))
    return np.sqrt(np.maximum(0.0, 1.0 - np.minimum(overlap, 1.0) ** 2))


class SliceHomotopy:
    """F(y) = 0 fixed, L(t) y = 0 moving: H = [F(y); ((1 - t) gamma L0 + t L1) y; c.y - 1].

    F (c, q, q) are symmetric complex quadrics, L0 and L1 (d, q) two slices of the
    same dimension.  A path carries a point of {F = 0} on the first slice to one
    on the second (the gamma trick keeps the paths apart for a generic gamma).
    Same interface as :class:`homotopy.TotalDegreeHomotopy`, so
    :func:`homotopy.track` moves it.
    """

    def __init__(self, F, L0, L1, gamma, rng):
        self.F, self.L0, self.L1, self.gamma = F, L0, L1, gamma
        self._rng = rng

    def evaluate(self, y, t, c):
        """Return H (B, q), dH/dy (B, q, q) and dH/dt (B, q) at a batch of points."""
        B, q = y.shape
        nf = self.F.shape[0]
        s = (1.0 - t) * self.gamma
        L = s[:, None, None] * self.L0 + t[:, None, None] * self.L1
        Fy = np.einsum("kij,bj->bki", self.F, y)
        H = np.empty((B, q), complex)
        Hy = np.empty((B, q, q), complex)
        H[:, :nf] = np.einsum("bki,bi->bk", Fy, y)
        Hy[:, :nf] = 2.0 * Fy
        H[:, nf:-1] = np.einsum("bki,bi->bk", L, y)
        Hy[:, nf:-1] = L
        H[:, -1] = np.einsum("bi,bi->b", c, y) - 1.0
        Hy[:, -1] = c
        Ht = np.zeros((B, q), complex)
        Ht[:, nf:-1] = y @ (self.L1 - self.gamma * self.L0).T
        return H, Hy, Ht

    # the same random charts as the start homotopy's (its own rng: self._rng)
    new_charts = TotalDegreeHomotopy.new_charts


def move(F, L0, L1, points, rng, gamma=None, stats=None):
    """Carry ``points`` (rows, on {F = 0} and L0 y = 0) to the slice L1; NaN rows: lost.

    ``gamma`` None draws a random one (a path of the gamma trick); 1.0 is the
    straight segment between the slices (the trace test's parallel translation).
    """
    if not len(points):
        return np.zeros((0, L0.shape[1]), complex)
    gamma = np.exp(2j * np.pi * rng.random()) if gamma is None else gamma
    H = SliceHomotopy(F, L0, L1, gamma, rng)
    c, y = H.new_charts(np.asarray(points, complex))
    B = len(y)
    y, c, ok, _ = track(H, y, c, np.zeros(B), np.ones(B), Segment(), np.full(B, 0.05), 0.1,
                        stats if stats is not None else Tracking())
    y[~ok] = np.nan
    return _unit(y)


@dataclass
class Component:
    """One irreducible component of V of dimension ``dimension`` (in P^{q-1}).

    ``points`` (degree rows) are its witness points on the slice ``slice`` (d rows),
    ``equations`` the randomised quadrics (q - 1 - d) whose solutions they are
    regular ones of.  ``span`` (q, d + 1, orthonormal columns) when it is linear.
    """

    dimension: int
    points: np.ndarray
    slice: np.ndarray
    equations: np.ndarray
    span: np.ndarray | None = None
    certified: bool = True       # the trace test passed

    @property
    def degree(self):
        """Return the number of witness points: the component's degree."""
        return len(self.points)

    @property
    def linear(self):
        """Return True for a linear space (degree 1)."""
        return self.degree == 1

    def sample(self, slices, rng):
        """Return the component's points on each of the given slices (a list of (d, q))."""
        return [move(self.equations, self.slice, L, self.points, rng) for L in slices]

    def contains(self, y, rng):
        """Return True when the point y (q) lies on the component (membership test)."""
        y = np.asarray(y, complex)
        if self.span is not None:
            rest = y - self.span @ (self.span.conj().T @ y)
            return np.linalg.norm(rest) <= SAME_POINT * np.linalg.norm(y)
        # a slice through y: random hyperplanes made to contain it
        L = crandn(rng, self.dimension, y.size)
        L -= np.outer(L @ y, y.conj()) / (y.conj() @ y)
        ends = move(self.equations, self.slice, L, self.points, rng)
        ok = np.all(np.isfinite(ends), axis=1)
        return bool(ok.any() and projective_distance(ends[ok], np.broadcast_to(
            y, ends[ok].shape)).min() < 1e3 * SAME_POINT)


@dataclass
class Decomposition:
    """The positive-dimensional components of V, largest dimension first, and what was seen."""

    components: list = field(default_factory=list)
    singular_points: int = 0      # singular points on no larger component (not decomposed)
    unsorted: int = 0             # singular points not membership-tested (MEMBERSHIP_TESTS)
    paths: int = 0                # homotopy paths tracked, all dimensions
    loops: int = 0                # monodromy loops run


def _residual(P, y):
    """Return |P(y, y)| / |y|^2 for rows y."""
    val = np.einsum("kij,bi,bj->bk", P, y, y)
    return np.abs(val).max(axis=1) / np.einsum("bi,bi->b", y.conj(), y).real


def _polish(P, L, y, iters=40):
    """Newton (least squares) on [P(y, y) = 0, L y = 0, c.y = 1] from the rows y (complex).

    The chart c = conj(y0) / |y0|^2 is fixed per point, so every equation is
    holomorphic and the convergence quadratic at a regular point (3-4 steps); at a
    point of a multiple component it is linear (the error halves per step), hence
    the many steps allowed.  A point leaves once its residual is at rounding level
    or its step is.  The points come back unit.
    """
    y = _unit(y)
    c = y.conj()
    live = np.arange(len(y))
    for _ in range(iters):
        if not live.size:
            break
        yl, cl = y[live], c[live]
        r = np.concatenate([np.einsum("kij,bi,bj->bk", P, yl, yl), yl @ L.T,
                            (np.einsum("bi,bi->b", cl, yl) - 1.0)[:, None]], axis=1)
        J = np.concatenate([2.0 * np.einsum("kij,bj->bki", P, yl),
                            np.broadcast_to(L, (len(yl),) + L.shape), cl[:, None, :]], axis=1)
        dy = np.array([np.linalg.lstsq(j, -v, rcond=None)[0] for j, v in zip(J, r, strict=True)])
        y[live] = yl + dy
        done = (np.abs(r).max(axis=1) < 1e-15) | (np.abs(dy).max(axis=1) < 1e-15)
        live = live[~done]
    return _unit(y)


def _regular(P, L, y):
    """Return True where [dP/dy; L] at y has rank q - 1 (y is an isolated point of V n L)."""
    J = np.concatenate([2.0 * np.einsum("kij,bj->bki", P, y),
                        np.broadcast_to(L, (len(y),) + L.shape)], axis=1)
    sv = np.linalg.svd(J, compute_uv=False)
    return sv[:, -2] > RANK_TOL * sv[:, 0] if sv.shape[1] >= 2 else np.ones(len(y), bool)


def _distinct(points):
    """Return the indices of the first of each group of coinciding projective points."""
    keep = []
    for k, y in enumerate(points):
        if not keep or projective_distance(points[keep], np.broadcast_to(
                y, (len(keep), y.size))).min() > SAME_POINT:
            keep.append(k)
    return keep


def _witness_points(P, d, rng, stats):
    """Return (slice L, points of V n L) for dimension d: a witness superset, polished."""
    q = P.shape[1]
    L = crandn(rng, d, q)
    B = null_space(L)                                   # the slice: y = B x, x in C^{q-d}
    PB = np.einsum("kij,ia,jb->kab", P, B, B)
    PB = PB / max(np.abs(PB).max(), 1e-300)
    ends = track_all(PB, seed=int(rng.integers(2**32)), stats=stats) @ B.T
    ends = ends[np.all(np.isfinite(ends), axis=1)]
    if not len(ends):
        return L, ends
    y = _polish(P, L, ends)
    return L, y[_residual(P, y) < ON_VARIETY]


def _trace_linear(F, L, points, rng):
    """Return True when the trace of ``points`` is linear under parallel slice translation."""
    q = L.shape[1]
    chart = crandn(rng, q)
    shift = np.outer(crandn(rng, L.shape[0]), chart)
    traces = []
    for s in (0.0, 0.5, -0.5):
        ends = points if s == 0.0 else move(F, L, L - s * shift, points, rng, gamma=1.0)
        if not np.all(np.isfinite(ends)):
            return False
        traces.append((ends / (ends @ chart)[:, None]).sum(axis=0))
    second = traces[1] + traces[2] - 2.0 * traces[0]
    return np.linalg.norm(second) <= TRACE_TOL * (1.0 + np.linalg.norm(traces[0]))


def _orbits(F, L, points, rng, out):
    """Group witness points into irreducible components by monodromy and the trace test."""
    parent = list(range(len(points)))

    def root(k):
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    def groups():
        found = {}
        for k in range(len(points)):
            found.setdefault(root(k), []).append(k)
        return list(found.values())

    certified = {}
    quiet = 0
    while quiet < MAX_LOOPS:
        for g in groups():
            key = tuple(g)
            if key not in certified:
                certified[key] = _trace_linear(F, L, points[g], rng)
        if all(certified[tuple(g)] for g in groups()):
            break
        out.loops += 1
        L1 = crandn(rng, *L.shape)
        back = move(F, L1, L, move(F, L, L1, points, rng), rng)
        merged = False
        for k, y in enumerate(back):
            if not np.all(np.isfinite(y)):
                continue
            dist = projective_distance(points, np.broadcast_to(y, points.shape))
            j = int(np.argmin(dist))
            if dist[j] < 1e3 * SAME_POINT and root(j) != root(k):
                parent[root(j)] = root(k)
                merged = True
        quiet = 0 if merged else quiet + 1
    return [(g, certified.get(tuple(g), False)) for g in groups()]


def _span(component, rng):
    """Return an orthonormal basis (q, d + 1) of a linear component's span."""
    d, q = component.dimension, component.slice.shape[1]
    samples = component.sample([crandn(rng, d, q) for _ in range(d + 1)], rng)
    Y = np.vstack([component.points] + samples)
    Y = Y[np.all(np.isfinite(Y), axis=1)]
    u, sv, _ = np.linalg.svd(Y.T, full_matrices=False)
    return u[:, :int(np.sum(sv > RANK_TOL * sv[0]))]


def _sort_singular(points, out, rng):
    """Count the singular end points that no larger component holds (membership tests).

    Against a linear component the test is a projection; against a non-linear one a
    homotopy each, so at most MEMBERSHIP_TESTS points go to those, the rest are
    counted as ``unsorted``.
    """
    linear = [c for c in out.components if c.span is not None]
    curved = [c for c in out.components if c.span is None]
    rest = [y for y in points if not any(c.contains(y, rng) for c in linear)]
    if curved:
        out.unsorted += max(len(rest) - MEMBERSHIP_TESTS, 0)
        rest = rest[:MEMBERSHIP_TESTS]
    out.singular_points += sum(not any(c.contains(y, rng) for c in curved) for y in rest)


def decompose(P, seed=0, stats=None) -> Decomposition:
    """Return the positive-dimensional irreducible components of {P(y, y) = 0} in P^{q-1}.

    Parameters
    ----------
    P : numpy.ndarray
        (r, q, q) quadrics, symmetric in the last two axes (real or complex).
    seed : int
        Seed of every random slice, randomisation and loop.
    stats : Tracking, optional
        Receives the paths' steps.

    Returns
    -------
    Decomposition
        Its ``components`` (:class:`Component`), dimension q - 2 down to 1; a zero P
        is the one component of dimension q - 1.

    """
    P = np.asarray(P, complex)
    P = 0.5 * (P + P.transpose(0, 2, 1))      # the Jacobians below take P symmetric
    r, q, _ = P.shape
    rng = np.random.default_rng(seed)
    stats = stats if stats is not None else Tracking()
    out = Decomposition()
    if np.abs(P).max(initial=0.0) == 0.0:
        if q >= 2:
            eye = np.eye(q, dtype=complex)
            out.components.append(Component(q - 1, eye[:1], eye[1:], np.zeros((0, q, q)),
                                            span=eye))
        return out
    P = P / np.abs(P).max()
    for d in range(q - 2, 0, -1):
        before = stats.paths
        L, points = _witness_points(P, d, rng, stats)
        out.paths += 2 ** (q - 1 - d)
        stats.paths = before + 2 ** (q - 1 - d)
        if not len(points):
            continue
        points = points[_distinct(points)]
        # a point of a larger component C is never a regular point of V n L (C n L is
        # positive-dimensional there), so the rank test drops the junk; a singular point
        # that no larger component holds (membership test) is a non-reduced witness point
        regular = _regular(P, L, points)
        _sort_singular(points[~regular], out, rng)
        points = points[regular]
        if not len(points):
            continue
        F = np.einsum("kl,lij->kij", crandn(rng, q - 1 - d, r), P)
        for group, certified in _orbits(F, L, points, rng, out):
            component = Component(d, points[group], L, F, certified=certified)
            if component.linear:
                component.span = _span(component, rng)
            out.components.append(component)
    return out

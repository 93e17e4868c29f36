"""All isolated projective solutions of a homogeneous quadratic system.

Solves P_k(y, y) = 0 (k = 1..r) for y in P^{q-1}, the algebraic problem (4.4).
The system is randomised to q - 1 equations F (isolated solutions survive a
generic randomisation; the extra ones are filtered out afterwards) and joined
to the total-degree start system G_k(y) = (a_k.y)^2 - (b.y)^2, whose 2^(q-1)
solutions are known, by the gamma trick H = (1 - t) gamma G + t F.  By Bezout's
theorem every isolated solution is the end of some path (Section 4); no initial
guesses are involved.

Each path is tracked on its own (its own t, step size and affine chart c.y = 1,
switched when the coordinates grow), vectorised over the paths still running:
an RK4 predictor along the tangent, two Newton corrections, the step set by
the size of the first.  Near t = 1 a path whose end is singular (a multiple or
non-isolated solution, where the Jacobian degenerates and the step would
shrink without end) goes to the Cauchy endgame: it is tracked around the
circle |1 - t| = ENDGAME_RADIUS in the complex t plane until it closes up
(after c loops, c its winding number), and the end point is the mean of the
loop's equally spaced samples -- the trapezoid rule for Cauchy's integral,
exact up to O(ENDGAME_RADIUS^LOOP_SAMPLES).  A loop that does not close within
MAX_LOOPS (typically a path ending on a positive-dimensional set of solutions)
leaves its point nearest t = 1 to the polishing.  In homogeneous coordinates no
path goes to infinity; a path that stalls before the endgame is counted as
failed (:class:`Tracking`), and two regular paths that end at one point (a path
that jumped) are tracked again with smaller steps.

The tracker this one replaced (one common t and step for all paths) is kept in
the test suite (test/reference_homotopy.py) as the reference the results are
compared with.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import numpy as np

from .arguments import MEMORY_SHARE, available_memory
from .errors import ModelError

#: Largest step in t on the segment [0, 1].
MAX_STEP = 0.1
#: A path whose step falls below this (in t or in loop angle) has stalled.
MIN_STEP = 1e-10
#: A Newton correction below this (relative) ends the corrector; the point after it is
#: then good to ~ its square.
NEWTON_TOL = 1e-8
#: Corrections at most per step.
NEWTON_ITERATIONS = 3
#: The first correction (the predictor's error) the step size aims at.
PREDICTOR_TARGET = 1e-3
#: |1 - t| at which the Cauchy endgame starts, and its loop's radius.
ENDGAME_RADIUS = 0.05
#: Samples per loop of the endgame (the trapezoid rule's nodes).
LOOP_SAMPLES = 16
#: Loops after which the endgame gives up on a path (its winding number would exceed it).
MAX_LOOPS = 3
#: Steps a path may take from the endgame circle straight to t = 1 (regular ones took
#: at most ~80 on the benchmark's systems) and along one arc of the loop, before it
#: counts as singular / unclosed.
FINISH_ATTEMPTS = 200
ARC_ATTEMPTS = 12
#: An end point is singular when its Jacobian's condition number exceeds this.
SINGULAR_CONDITION = 1e8
#: A chart is changed when a coordinate exceeds this.
CHART_LIMIT = 1e4


class Cancelled(Exception):
    """Raised through :func:`track_all` when its ``progress`` callback asks to stop."""


@dataclass
class Tracking:
    """What happened to the paths of one solve (for benchmarks and progress reports)."""

    paths: int = 0
    nonsingular: int = 0      # ended where the Jacobian is regular
    endgame: int = 0          # ended by the Cauchy endgame (singular end points)
    singular: int = 0         # the endgame did not close up: the end approached along t
    failed: int = 0           # stalled before the endgame; their end points are dropped
    retracked: int = 0        # tracked again after two paths met
    steps: int = 0            # accepted predictor-corrector steps, all paths


class TotalDegreeHomotopy:
    """H(y, t) = (1 - t) gamma G(y) + t F(y), plus one chart row c.y - 1 per path."""

    def __init__(self, P, rng):
        r, q, _ = P.shape
        self.q = q

        def crandn(*shape):
            return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)

        F = np.einsum("kl,lij->kij", crandn(q - 1, r), P.astype(complex))
        self.a = crandn(q - 1, q)
        self.b = crandn(q)
        G = self.a[:, :, None] * self.a[:, None, :] - self.b[:, None] * self.b[None, :]
        # G_k(y) = (a_k.y)^2 - (b.y)^2 = y.G_k.y: both systems are homogeneous quadrics, so
        # dH_k/dy = 2 (s G_k + t F_k) y is one product of [s y, t y] with the stacked rows
        # (columns (k, i)), and H_k = dH_k/dy . y / 2
        self._rows = np.concatenate([G, F], axis=2).reshape((q - 1) * q, 2 * q).T.copy()
        self._F_rows = F.reshape((q - 1) * q, q).T.copy()
        self.gamma = np.exp(2j * np.pi * rng.random())
        self._rng = rng

    def starts(self):
        """Return the 2^(q-1) solutions of G = 0 in the chart b.y = 1, and that chart."""
        q = self.q
        signs = 1.0 - 2.0 * ((np.arange(2 ** (q - 1))[:, None] >> np.arange(q - 1)) & 1)
        rhs = np.hstack([signs, np.ones((signs.shape[0], 1))]).astype(complex)
        y = np.linalg.solve(np.vstack([self.a, self.b]), rhs.T).T
        return y, np.broadcast_to(self.b, y.shape).copy()

    def evaluate(self, y, t, c):
        """Return H (B, q), dH/dy (B, q, q) and dH/dt (B, q) at a batch of points."""
        B, q = y.shape
        s = (1.0 - t) * self.gamma
        Hy = np.empty((B, q, q), complex)
        Hy[:, :-1] = (np.hstack([(2.0 * s)[:, None] * y, (2.0 * t)[:, None] * y])
                      @ self._rows).reshape(B, q - 1, q)
        Hy[:, -1] = c
        H = 0.5 * (Hy @ y[:, :, None])[..., 0]
        H[:, -1] = 2.0 * H[:, -1] - 1.0        # the chart row is linear: c.y - 1
        ay = y @ self.a.T
        g = ay**2 - (y @ self.b)[:, None] ** 2
        # dH/dt = F(y) - gamma G(y), with F(y) = (H - s G) / t; near t = 0 from F itself
        f = np.empty_like(g)
        far = np.abs(t) > 0.01
        f[far] = (H[far, :-1] - s[far, None] * g[far]) / t[far, None]
        near = ~far
        if near.any():
            Fy = (y[near] @ self._F_rows).reshape(-1, q - 1, q)
            f[near] = np.einsum("bki,bi->bk", Fy, y[near])
        Ht = np.zeros((B, q), complex)
        Ht[:, :-1] = f - self.gamma * g
        return H, Hy, Ht

    def new_charts(self, y):
        """Return a random chart for each point and the point rescaled into it."""
        c = self._rng.standard_normal(y.shape) + 1j * self._rng.standard_normal(y.shape)
        c /= np.linalg.norm(c, axis=1, keepdims=True)
        return c, y / np.einsum("bi,bi->b", c, y)[:, None]


def _solve(J, b):
    """Batched J x = b for b (B, q) or (B, q, k); a singular J gets a least-squares step."""
    column = b.ndim == 2
    b = b[..., None] if column else b
    try:
        x = np.linalg.solve(J, b)
    except np.linalg.LinAlgError:
        x = np.array([np.linalg.lstsq(j, v, rcond=None)[0] for j, v in zip(J, b, strict=True)])
    return x[..., 0] if column else x


def _relative(dy, y):
    return np.abs(dy).max(axis=1) / (1.0 + np.abs(y).max(axis=1))


class Segment:
    """t(tau) = tau for tau in [tau0, tau1]: the straight path to t = 1."""

    def t(self, tau):
        """Return t at the parameters ``tau``."""
        return tau.astype(complex)

    def dt(self, tau):
        """Return dt/dtau at ``tau``."""
        return np.ones_like(tau, dtype=complex)


class Loop:
    """t(tau) = 1 - radius e^{i tau}: the Cauchy endgame's circle around t = 1."""

    def __init__(self, radius):
        self.radius = radius

    def t(self, tau):
        """Return t at the angles ``tau``."""
        return 1.0 - self.radius * np.exp(1j * tau)

    def dt(self, tau):
        """Return dt/dtau at ``tau``."""
        return -1j * self.radius * np.exp(1j * tau)


def track(H, y, c, tau, tau_end, curve, step, max_step, stats, switch_charts=True,
          attempts=None, poll=None):
    """Move every path from ``tau`` to ``tau_end`` along ``curve``; return y, c, ok, step.

    Each path keeps its own step size (``step`` in, the next one out); a path leaves
    the batch when it arrives, stalls or has made ``attempts`` steps (``ok`` False).
    ``poll()`` is called before every step (it may raise to stop).
    """
    y, c, tau, step = y.copy(), c.copy(), tau.copy(), step.copy()
    ok = np.ones(len(y), bool)
    running = np.flatnonzero(tau < tau_end)
    tries = 0

    def tangent(yb, taub, cb):
        _, Hy, Ht = H.evaluate(yb, curve.t(taub), cb)
        return _solve(Hy, -Ht * curve.dt(taub)[:, None])

    # dy/dtau at each path's current point; after a step, from the corrector's last matrix
    slope = np.zeros_like(y)
    if running.size:
        with np.errstate(all="ignore"):
            slope[running] = tangent(y[running], tau[running], c[running])
    while running.size:
        if poll is not None:
            poll()
        yb, cb, taub = y[running], c[running], tau[running]
        left = tau_end[running] - taub
        arrive = step[running] >= left
        h = np.where(arrive, left, step[running])
        with np.errstate(all="ignore"):
            k1 = slope[running]
            k2 = tangent(yb + 0.5 * h[:, None] * k1, taub + 0.5 * h, cb)
            k3 = tangent(yb + 0.5 * h[:, None] * k2, taub + 0.5 * h, cb)
            k4 = tangent(yb + h[:, None] * k3, taub + h, cb)
            pred = yb + (h / 6.0)[:, None] * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            ynew, e1, good, k1new = _correct(H, pred, curve.t(taub + h), cb,
                                             curve.dt(taub + h))
        slope[running[good]] = k1new[good]
        accepted = running[good]
        y[accepted] = ynew[good]
        tau[accepted] = np.where(arrive[good], tau_end[accepted], taub[good] + h[good])
        stats.steps += int(good.sum())
        # RK4: the predictor's error goes as h^5; a step cut short to arrive keeps its size
        with np.errstate(divide="ignore"):
            grow = np.clip(0.8 * (PREDICTOR_TARGET / e1[good]) ** 0.2, 0.5, 2.0)
        step[accepted] = np.minimum(np.maximum(h[good] * grow,
                                               np.where(arrive[good], step[accepted], 0.0)),
                                    max_step)
        step[running[~good]] = 0.5 * h[~good]
        if switch_charts and accepted.size:
            far = accepted[np.abs(y[accepted]).max(axis=1) > CHART_LIMIT]
            if far.size:
                c[far], y[far] = H.new_charts(y[far])
                with np.errstate(all="ignore"):     # the tangent in the new chart
                    slope[far] = tangent(y[far], tau[far], c[far])
        stalled = running[step[running] < MIN_STEP]
        ok[stalled] = False
        tries += 1
        if attempts is not None and tries >= attempts:
            ok[running[tau[running] < tau_end[running]]] = False
        running = running[(tau[running] < tau_end[running]) & ok[running]]
    return y, c, ok, step


def _correct(H, y, t, c, dtdtau):
    """Run Newton's method at fixed t; return point, first correction, convergence, tangent.

    The tangent dy/dtau comes from the last matrix (the point moves by less than
    NEWTON_TOL after it).  Converged: the first correction is within the basin (< 1e-2
    relative), each later one at most a tenth of the one before (the quadratic
    convergence of a point on the path it started from; a predictor that jumped to
    another path rarely shows it), and the last below NEWTON_TOL.  At most
    NEWTON_ITERATIONS corrections; a path leaves the iteration once it has converged.
    """
    y = y.copy()
    slope = np.zeros_like(y)
    first = np.full(len(y), np.inf)
    last = np.full(len(y), np.inf)
    good = np.zeros(len(y), bool)
    live = np.arange(len(y))
    for k in range(NEWTON_ITERATIONS):
        val, Hy, Ht = H.evaluate(y[live], t[live], c[live])
        d = _solve(Hy, -np.stack([val, Ht * dtdtau[live][:, None]], axis=2))
        slope[live] = d[..., 1]
        d = d[..., 0]
        e = _relative(d, y[live])
        y[live] += d
        if k == 0:
            first[live] = e
            fine = e < 1e-2
        else:
            fine = (e < 0.1 * last[live]) | (e < 1e-12)
        last[live] = e
        fine &= np.isfinite(e)
        good[live[fine & (e < NEWTON_TOL)]] = True
        live = live[fine & (e >= NEWTON_TOL)]
        if not live.size:
            break
    return y, first, good, slope


def _singular(H, y, c):
    """Return whether each end point at t = 1 is singular (ill-conditioned Jacobian)."""
    _, Hy, _ = H.evaluate(y, np.ones(len(y), complex), c)
    sv = np.linalg.svd(Hy, compute_uv=False)
    with np.errstate(divide="ignore"):
        return ~(sv[:, -1] > sv[:, 0] / SINGULAR_CONDITION)


def _cauchy_endgame(H, y, c, stats, poll=None):
    """Return the end points at t = 1 of paths standing at t = 1 - ENDGAME_RADIUS.

    Also returns which paths closed up within MAX_LOOPS loops.
    """
    loop = Loop(ENDGAME_RADIUS)
    arc = 2 * np.pi / LOOP_SAMPLES
    cur, total = y.copy(), np.zeros_like(y)
    ends = np.full_like(y, np.nan)
    step = np.full(len(y), arc)
    open_ = np.arange(len(y))
    for k in range(LOOP_SAMPLES * MAX_LOOPS):
        if not open_.size:
            break
        total[open_] += cur[open_]
        tau = np.full(open_.size, arc * k)
        cur[open_], _, fine, step[open_] = track(H, cur[open_], c[open_], tau, tau + arc, loop,
                                                 step[open_], arc, stats, switch_charts=False,
                                                 attempts=ARC_ATTEMPTS, poll=poll)
        if (k + 1) % LOOP_SAMPLES == 0:
            closed = fine & (_relative(cur[open_] - y[open_], y[open_]) < 1e-8)
            done = open_[closed]
            ends[done] = total[done] / (k + 1)
            open_ = open_[~closed & fine]
        else:
            open_ = open_[fine]
    return ends, np.isfinite(ends).all(axis=1)


def _meeting(points, tol=1e-8):
    """Return the indices of projective points that coincide with another one."""
    if len(points) < 2:
        return np.zeros(0, int)
    k = np.argmax(np.abs(points), axis=1)
    u = points / points[np.arange(len(points)), k][:, None]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    key = (u @ np.linspace(1.0, 2.0, u.shape[1])).real
    order = np.argsort(key)
    close = np.linalg.norm(u[order[1:]] - u[order[:-1]], axis=1) < tol
    return np.unique(np.concatenate([order[1:][close], order[:-1][close]]))


#: How a path ended (:func:`track_all`): at a regular point; by the Cauchy endgame at
#: a singular one; at a singular point approached along t (the endgame did not close up
#: within MAX_LOOPS: typically a point of a positive-dimensional solution set, whose
#: lines are not isolated); or it stalled before the endgame.
REGULAR, ENDGAME, SINGULAR, FAILED = 0, 1, 2, 3


class Chunk(NamedTuple):
    """What :func:`track_chunk` returns for its paths, one row each."""

    ends: np.ndarray            # end points (complex; NaN rows: failed)
    how: np.ndarray             # how each ended: REGULAR, ENDGAME, SINGULAR or FAILED
    stats: Tracking
    points: np.ndarray | None   # their real_points (with a tol), else None


def track_chunk(P, seed, span, max_step=None, tol=None):
    """Track the paths ``span`` = (start, stop) of the homotopy of (P, seed), on their own.

    Return a :class:`Chunk`; with ``tol`` its end points are also polished here
    (:func:`real_points`).  A chunk needs nothing but its arguments (the homotopy
    is rebuilt from the seed), so it can run in another process: the unit of work
    of :func:`track_all` with ``run_chunks``.
    """
    H = TotalDegreeHomotopy(P, np.random.default_rng(seed))
    y0, c0 = H.starts()
    start, stop = span
    stats = Tracking(paths=stop - start)
    ends, how = _track_paths(H, y0[start:stop], c0[start:stop], max_step or MAX_STEP, stats,
                             None)
    return Chunk(ends, how, stats, None if tol is None else real_points(P, ends, tol))


def chunk_spans(paths, chunk):
    """Return the (start, stop) of consecutive chunks of ``chunk`` paths covering ``paths``."""
    return [(start, min(start + chunk, paths)) for start in range(0, paths, chunk)]


def _merged(parts, stats):
    """Return (ends, how, real points or None) of chunks in order; their steps go into ``stats``."""
    for part in parts:
        stats.steps += part.stats.steps
    points = None if parts[0].points is None else np.concatenate([c.points for c in parts])
    return (np.concatenate([c.ends for c in parts]), np.concatenate([c.how for c in parts]),
            points)


def track_all(P, seed=0, progress=None, stats=None, run_chunks=None):
    """Return the end points (complex, one row per path) of all 2^(q-1) paths.

    Rows of failed paths are NaN.  ``progress(fraction)`` is called as the paths
    advance; it may raise :class:`Cancelled` (or anything) to stop the solve.
    ``run_chunks``, if given, splits the paths (``run_chunks.spans(paths)`` gives
    the chunks' (start, stop)) and ``run_chunks(task, spans, progress)`` returns
    ``[task(span) for span in spans]`` by its own means (other processes, a
    cluster: ``eps_ros.cluster``), reporting progress as chunks finish.  The paths
    are independent, so the end points are those of one batch (to the tracker's
    tolerance: a chart change draws another random chart); the few paths that met
    are tracked again here.
    """
    return _tracked(P, seed, progress, stats, run_chunks)[0]


def _tracked(P, seed, progress, stats, run_chunks, tol=None):
    """Return :func:`track_all`'s end points and, with ``tol``, their :func:`real_points`.

    On chunks the polishing is the chunks' own work, done where they run; here
    only the paths tracked again are polished.
    """
    stats = stats if stats is not None else Tracking()
    H = TotalDegreeHomotopy(P, np.random.default_rng(seed))
    y0, c0 = H.starts()
    stats.paths = len(y0)
    if run_chunks is None:
        _check_room(len(y0), y0.shape[1])
        ends, how = _track_paths(H, y0, c0, MAX_STEP, stats, progress)
        points = None if tol is None else real_points(P, ends, tol)
    else:
        spans = run_chunks.spans(len(y0))
        parts = run_chunks(partial(track_chunk, P, seed, tol=tol), spans, progress)
        ends, how, points = _merged(parts, stats)
    for shrink in (4.0, 16.0):
        regular = np.flatnonzero(how == REGULAR)
        met = regular[_meeting(ends[regular])]
        if not met.size:
            break
        stats.retracked += met.size
        ends[met], how[met] = _track_paths(H, y0[met], c0[met], MAX_STEP / shrink, stats, None)
        if points is not None:
            points[met] = real_points(P, ends[met], tol)
    stats.nonsingular = int(np.sum(how == REGULAR))
    stats.endgame = int(np.sum(how == ENDGAME))
    stats.singular = int(np.sum(how == SINGULAR))
    stats.failed = int(np.sum(how == FAILED))
    return ends, points


#: Bytes the tracking of one path of q unknowns takes at its peak, in units of 16 q^2 (a
#: complex q x q matrix): measured 4.9-6.0 for q = 9..13 (tracemalloc), rounded up.
PATH_MATRICES = 8


def _check_room(paths, q):
    """Raise ModelError, naming the size, if ``paths`` paths cannot all be tracked here."""
    need = paths * PATH_MATRICES * 16 * q * q
    memory = available_memory()
    if memory is not None and need > MEMORY_SHARE * memory:
        raise ModelError(
            f"the steady-motion search tracks {paths} paths (p = {q}) at once in this "
            f"process: ~{need / 2 ** 30:.3g} GiB, and half the {memory / 2 ** 30:.3g} GiB "
            "this process may still take is the most it uses; search it on Dask instead, "
            "whose chunks of at most 1024 paths fit (eps-ros --workers N or --scheduler "
            "ADDRESS; the simulator's steady_search.scheduler)")


def _track_paths(H, y0, c0, max_step, stats, progress):
    """Track paths from t = 0 to 1; return their end points and how each ended."""
    B = len(y0)
    y, c, ok = y0.copy(), c0.copy(), np.ones(B, bool)
    step = np.full(B, max_step / 4)
    tau = 0.0

    def poll():
        if progress is not None:
            progress(tau)

    # up to the endgame circle in a few legs, so that progress tells how far they are
    for stop in np.linspace(0.0, 1.0 - ENDGAME_RADIUS, 9)[1:]:
        live = np.flatnonzero(ok)
        y[live], c[live], ok[live], step[live] = track(
            H, y[live], c[live], np.full(live.size, tau), np.full(live.size, stop), Segment(),
            step[live], max_step, stats, poll=poll)
        tau = float(stop)
    at_circle, c_circle, on_circle = y.copy(), c.copy(), ok.copy()
    live = np.flatnonzero(ok)
    y[live], c[live], ok[live], step[live] = track(
        H, y[live], c[live], np.full(live.size, tau), np.ones(live.size), Segment(),
        step[live], max_step, stats, attempts=FINISH_ATTEMPTS, poll=poll)
    ends = np.full_like(y, np.nan)
    how = np.full(B, FAILED)
    done = np.flatnonzero(ok)
    regular = done[~_singular(H, y[done], c[done])]
    ends[regular], how[regular] = y[regular], REGULAR
    # a singular end, or no arrival from the circle: the endgame from the circle; where it
    # does not close up, the point nearest t = 1 stands for the end (polishing decides)
    game = np.setdiff1d(np.flatnonzero(on_circle), regular)
    ends[game], how[game] = y[game], SINGULAR
    if game.size:
        ends_game, closed = _cauchy_endgame(H, at_circle[game], c_circle[game], stats, poll)
        ends[game[closed]], how[game[closed]] = ends_game[closed], ENDGAME
    if progress is not None:
        progress(1.0)
    return ends, how


def real_projective_solutions(P, seed=0, tol=1e-9, progress=None, stats=None, run_chunks=None):
    """Return the real solutions of P(y, y) = 0 as unit vectors, one per line (sign fixed).

    ``run_chunks``: how the paths' chunks run (:func:`track_all`); None: in this process.
    """
    P = normalized(P)
    if P.shape[1] == 1:
        return [np.ones(1)] if np.abs(P).max() <= tol else []
    _, points = _tracked(P, seed, progress, stats, run_chunks, tol)
    return distinct_lines(points)


def normalized(P):
    """Return P (r, q, q) as the search takes it: symmetric in (i, j), scaled to max |P| = 1.

    The scale does not move the solutions of P(y, y) = 0; it makes the tracker's and
    the polish's tolerances relative.  A zero P stays zero.
    """
    P = np.asarray(P, dtype=float)
    P = 0.5 * (P + P.transpose(0, 2, 1))
    return P / max(np.abs(P).max(), 1e-300)


def real_lines(P, ends, tol=1e-9):
    """Return the distinct real solutions among the end points, polished, as unit vectors."""
    return distinct_lines(real_points(P, ends, tol))


def real_points(P, ends, tol=1e-9):
    """Return each end point as a real unit solution, polished, sign fixed; NaN rows if none.

    An end point counts when it is real to 1e-5 (relative) and Gauss-Newton on the
    whole system P (not the randomised one) takes it to a residual below ``tol``: the
    spurious solutions of the randomisation and the non-real ones drop out here.
    One row per end point, so chunks of end points are polished where they are.
    """
    points = np.full((len(ends), P.shape[1]), np.nan)
    P_long = P.astype(np.longdouble)
    for row, y in enumerate(ends):
        if not np.all(np.isfinite(y)):
            continue
        k = np.argmax(np.abs(y))
        y = y / y[k]
        if np.linalg.norm(y.imag) > 1e-5 * np.linalg.norm(y):
            continue
        x = _polish(P, P_long, y.real / np.linalg.norm(y.real))
        if x is None or np.abs(_quad(P, x[None])[0]).max() > tol:
            continue
        points[row] = x * np.sign(x[np.argmax(np.abs(x))])
    return points


def distinct_lines(points):
    """Return the distinct lines among real unit points (rows; NaN rows skipped), in order."""
    found = []
    for x in points:
        if np.all(np.isfinite(x)) and not any(
                min(np.linalg.norm(x - f), np.linalg.norm(x + f)) < 1e-6 for f in found):
            found.append(x)
    return found


def _quad(P, y):
    """Return P_k(y, y) for a batch y (B, q) -> (B, r)."""
    return np.einsum("kij,bi,bj->bk", P, y, y)


def _quad_jac(P, y):
    """Return d P_k(y, y) / dy for a batch -> (B, r, q); P symmetric in (i, j)."""
    return 2.0 * np.einsum("kij,bj->bki", P, y)


#: Refinement steps after Gauss-Newton, each with its residual in extended precision.
REFINE = 3


def _polish(P, P_long, x, iters=30):
    """Gauss-Newton on [P(x, x) = 0, |x|^2 = 1] to the last bit; None if it fails.

    Gauss-Newton in doubles stops at cond(J) x eps of the root; a few steps whose
    residual is computed in extended precision (np.longdouble, 64-bit mantissa on
    x86-64) then take it to the double nearest the root, whatever the conditioning:
    end points that differ in rounding (another split of the paths, another BLAS)
    polish to the same line to ~1e-16, not to cond x 1e-16.  ``P_long`` is P as
    np.longdouble (converted once per batch of points).
    """
    for _ in range(iters):
        res = np.concatenate([_quad(P, x[None])[0], [x @ x - 1.0]])
        J = np.vstack([_quad_jac(P, x[None])[0], 2.0 * x[None, :]])
        dx = np.linalg.lstsq(J, -res, rcond=None)[0]
        x = x + dx
        if np.abs(dx).max() < 1e-15:
            break
    if not np.all(np.isfinite(x)):
        return None
    xl = x.astype(np.longdouble)
    for _ in range(REFINE):
        res = np.concatenate([np.einsum("kij,i,j->k", P_long, xl, xl), [xl @ xl - 1]])
        x = xl.astype(float)
        J = np.vstack([_quad_jac(P, x[None])[0], 2.0 * x[None, :]])
        xl = xl + np.linalg.lstsq(J, -res.astype(float), rcond=None)[0]
    return (xl / np.sqrt(xl @ xl)).astype(float)

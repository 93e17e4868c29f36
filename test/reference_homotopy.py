"""All isolated projective solutions of a homogeneous quadratic system.

Solves P_k(y, y) = 0 (k = 1..r) for y in P^{q-1}, the algebraic problem (4.4).
The system is randomised to q - 1 equations (isolated solutions survive a
generic randomisation; the extra ones are filtered out afterwards), written in a
random complex affine chart c.y = 1, and tracked from the total-degree start
system (a_k.y)^2 = 1, whose 2^(q-1) solutions are known, with the gamma trick
H = (1 - t) gamma G + t F.  Every isolated solution is the end of some path
(Bezout, Section 4); no initial guesses are involved.
"""

from __future__ import annotations

import itertools

import numpy as np

from eps_ros.dynamics.homotopy import _quad, _quad_jac, normalized, real_lines


def _solve(J, b):
    """Batched J x = b; a path whose matrix is singular gets a least-squares step."""
    try:
        return np.linalg.solve(J, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return np.array([np.linalg.lstsq(j, v, rcond=None)[0] for j, v in zip(J, b, strict=True)])


class _Homotopy:
    def __init__(self, P, rng):
        r, q, _ = P.shape
        self.q = q
        def crandn(*shape):
            return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
        R = crandn(q - 1, r)
        self.F = np.einsum("kl,lij->kij", R, P.astype(complex))
        self.a = crandn(q - 1, q)
        self.c = crandn(q)
        self.gamma = np.exp(2j * np.pi * rng.random())

    def starts(self):
        q = self.q
        rows = np.vstack([self.a, self.c])
        out = []
        for signs in itertools.product((1.0, -1.0), repeat=q - 1):
            out.append(np.linalg.solve(rows, np.array(list(signs) + [1.0], dtype=complex)))
        return np.array(out)

    def value(self, y, t):
        ay = y @ self.a.T
        g = ay**2 - 1.0
        f = _quad(self.F, y)
        h = (1.0 - t) * self.gamma * g + t * f
        chart = (y @ self.c - 1.0)[:, None]
        return np.hstack([h, chart])

    def jac_y(self, y, t):
        ay = y @ self.a.T
        gy = 2.0 * ay[:, :, None] * self.a[None, :, :]
        fy = _quad_jac(self.F, y)
        hy = (1.0 - t) * self.gamma * gy + t * fy
        cy = np.broadcast_to(self.c, (y.shape[0], 1, self.q))
        return np.concatenate([hy, cy], axis=1)

    def jac_t(self, y):
        ay = y @ self.a.T
        ht = _quad(self.F, y) - self.gamma * (ay**2 - 1.0)
        return np.hstack([ht, np.zeros((y.shape[0], 1))])

    def tangent(self, y, t):
        return _solve(self.jac_y(y, t), -self.jac_t(y))

    def correct(self, y, t, iters=4):
        for _ in range(iters):
            dy = _solve(self.jac_y(y, t), -self.value(y, t))
            y = y + dy
        return y, np.abs(dy).max(axis=1) / (1.0 + np.abs(y).max(axis=1))


def track_all(P, seed=0, max_step=0.02):
    """Return the end points (complex, chart coordinates) of all 2^(q-1) paths."""
    rng = np.random.default_rng(seed)
    H = _Homotopy(P, rng)
    y = H.starts()
    t, dt = 0.0, max_step / 4
    t_end = 1.0
    for _ in range(100000):
        if t >= t_end:
            break
        dt = min(dt, t_end - t)
        # RK4 predictor along the path's tangent, Newton corrector at t + dt
        k1 = H.tangent(y, t)
        k2 = H.tangent(y + 0.5 * dt * k1, t + 0.5 * dt)
        k3 = H.tangent(y + 0.5 * dt * k2, t + 0.5 * dt)
        k4 = H.tangent(y + dt * k3, t + dt)
        with np.errstate(all="ignore"):
            pred = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            ynew, err = H.correct(pred, t + dt, iters=3)
        ok = np.all(np.isfinite(ynew)) and err.max() < 1e-9
        if ok:
            y, t = ynew, t + dt
            dt = min(2 * dt, max_step)
        elif dt < 1e-8:
            # a singular end point (a multiple or non-isolated solution) stalls the
            # common step: take the step and let the polishing decide
            y = np.where(np.isfinite(ynew), ynew, y)
            t, dt = t + dt, 1e-4
        else:
            dt *= 0.5
    return y


def real_projective_solutions(P, seed=0, tol=1e-9):
    """Return the real solutions of P(y, y) = 0 as unit vectors, one per line (sign fixed).

    The end points go through the same real-line filter as the new tracker's
    (:func:`eps_ros.dynamics.homotopy.real_lines`), so a comparison sees the trackers only.
    """
    P = normalized(P)
    if P.shape[1] == 1:
        return [np.ones(1)] if np.abs(P).max() <= tol else []
    return real_lines(P, track_all(P, seed=seed), tol)


def same_lines(a, b, tol=1e-8):
    """Return whether two lists of unit vectors are the same lines (up to sign and order)."""
    def has(lines, x):
        return any(min(np.linalg.norm(x - y), np.linalg.norm(x + y)) < tol for y in lines)
    return len(a) == len(b) and all(has(b, x) for x in a) and all(has(a, y) for y in b)

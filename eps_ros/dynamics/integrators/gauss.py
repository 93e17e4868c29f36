"""Gauss-Legendre collocation methods (implicit, symplectic, A-stable).

An s-stage Gauss method has order 2s and conserves every quadratic first
integral exactly when its stage equations are solved exactly; here they are
solved to rounding level by fixed-point sweeps (a sweep is a few microseconds on
one state) with Newton's method as the fallback when the sweeps stall, so the
energy (1.5) of a conservative system is kept to ~1e-15 per step.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ModelError
from ..kernels import compile_kernels, step_combination
from .base import FixedStepMethod

_EPS = np.finfo(float).eps


def gauss_legendre_tableau(s):
    """Return (A, b, c) of the s-stage Gauss-Legendre method on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(s)
    c = 0.5 * (x + 1.0)
    b = 0.5 * w
    # a_ij = integral_0^{c_i} l_j(t) dt with l_j the Lagrange basis on the nodes
    A = np.empty((s, s))
    for j in range(s):
        others = np.delete(c, j)
        lj = np.poly1d(np.poly(others) / np.prod(c[j] - others))
        Lj = lj.integ()
        A[:, j] = Lj(c) - Lj(0.0)
    return A, b, c


def stage_sweep_source(A, b, p):
    """Return the source of ``sweep`` and ``combine`` for an s-stage tableau on p components.

    ``sweep(z, K, h, f)`` is one fixed-point sweep on the stage equations: it
    returns the new stage derivatives f(z + h sum_j A_ij K_j) and the largest
    change max |K_new - K|; ``combine(z, K, h)`` is the new state
    z + h sum_j b_j K_j.  K holds the s stage derivatives (tuples of p floats).
    """
    s, row = len(b), step_combination
    ks = ", ".join(f"k{j}" for j in range(s))
    news = ", ".join(f"n{i}" for i in range(s))
    body = "".join(f"    n{i} = f(({', '.join(row(q, A[i]) for q in range(p))},))\n"
                   for i in range(s))
    diffs = ", ".join(f"abs(n{i}[{q}] - k{i}[{q}])" for i in range(s) for q in range(p))
    return (f"def sweep(z, K, h, f):\n    {ks}, = K\n{body}"
            f"    return ({news},), max({diffs}, 0.0)\n\n"
            f"def combine(z, K, h):\n    {ks}, = K\n"
            f"    return ({', '.join(row(q, b) for q in range(p))},)\n")


class GaussLegendre(FixedStepMethod):
    """s-stage Gauss-Legendre collocation: fixed-point sweeps on the stages, Newton as fallback."""

    stages = 2
    max_newton = 12

    def __init__(self, system):
        super().__init__(system)
        self.A, self.b, self.c = gauss_legendre_tableau(self.stages)
        self.order = 2 * self.stages
        self._sweep_tuple, self._combine_tuple = compile_kernels(
            stage_sweep_source(self.A, self.b, system.p), "sweep", "combine")

    #: Fixed-point sweeps tried before falling back to Newton (batch path, tuple path).
    max_sweeps = 40
    max_sweeps_tuple = 40

    def step_tuple(self, z, h):
        """Return the tuple state one step of size h after the tuple z.

        Fixed-point iteration on the stage derivatives K_i = f(z + h sum_j a_ij K_j);
        a sweep is a few microseconds, so many cheap sweeps beat one Newton step.
        """
        f, sweep, ah = self.field_tuple, self._sweep_tuple, abs(h)
        K = (f(z),) * self.stages
        tol = 2.0 * _EPS * (1.0 + max(map(abs, z)))
        prev = math.inf
        for _ in range(self.max_sweeps_tuple):
            K, diff = sweep(z, K, h, f)
            diff *= ah
            if diff <= tol:
                return self._combine_tuple(z, K, h)
            if diff > 0.5 * prev:
                break
            prev = diff
        return tuple(self._newton(np.asarray(z, dtype=float)[None, :], h)[0].tolist())

    def step_batch(self, Z, h):
        """Return the batch (B, p) one step of size h after Z."""
        Z1 = self._sweep(Z, h)
        return self._newton(Z, h) if Z1 is None else Z1

    def _stage_field(self, Y):
        # stage-major rows, as the sweep's: a force per member (force_each) tiles onto them
        B, s, p = Y.shape
        rows = Y.transpose(1, 0, 2).reshape(s * B, p)
        return self.field(rows).reshape(s, B, p).transpose(1, 0, 2)

    def _sweep(self, zb, h):
        """Fixed-point iteration on the stage derivatives: cheap, contracts when h L is small.

        Stage-major layout (s, B, p), so each sweep is one matrix product with A
        and one batched field call over all s * B stage values.  Returns None when
        it does not contract; Newton then takes over.
        """
        B, p = zb.shape
        s, field = self.stages, self.field
        hA, hb = h * self.A, h * self.b
        K = np.broadcast_to(field(zb), (s, B, p))
        tol = 2.0 * _EPS * (1.0 + np.abs(zb).max()) / abs(h)
        prev = np.inf
        for _ in range(self.max_sweeps):
            Y = zb + (hA @ K.reshape(s, B * p)).reshape(s, B, p)
            new = field(Y.reshape(s * B, p)).reshape(s, B, p)
            diff = np.abs(new - K).max()
            K = new
            if diff <= tol:
                return zb + (hb @ K.reshape(s, B * p)).reshape(B, p)
            if diff > 0.5 * prev:
                return None
            prev = diff
        return None

    def _newton(self, zb, h):
        """Full Newton on the stage values (for steps too large for the sweep)."""
        B, p = zb.shape
        s = self.stages
        sysm = self.system
        A = self.A
        Y = np.repeat(zb[:, None, :], s, axis=1)
        eye = np.eye(s * p)
        scale = 1.0 + np.abs(zb).max()
        for _ in range(self.max_newton):
            F = self._stage_field(Y)
            G = Y - zb[:, None, :] - h * (A @ F)
            Jy = sysm.jacobian(Y.reshape(B * s, p)).reshape(B, s, p, p)
            # block (i, j) of the Newton matrix is delta_ij I - h a_ij J(Y_j)
            blocks = A[None, :, :, None, None] * Jy[:, None, :, :, :]
            jac = eye - h * blocks.transpose(0, 1, 3, 2, 4).reshape(B, s * p, s * p)
            dY = np.linalg.solve(jac, -G.reshape(B, s * p, 1)).reshape(B, s, p)
            Y += dY
            if np.abs(dY).max() <= 8.0 * _EPS * scale:
                return zb + h * (self.b @ self._stage_field(Y))
        raise ModelError(
            f"the Gauss stage equations did not converge at dt = {h:g} "
            f"(|omega| ~ {scale:.3g}); reduce integration.dt")


class Gauss4(GaussLegendre):
    """Two-stage Gauss-Legendre, order 4 (the default method)."""

    name = "gauss4"
    stages = 2


class Gauss6(GaussLegendre):
    """Three-stage Gauss-Legendre, order 6."""

    name = "gauss6"
    stages = 3

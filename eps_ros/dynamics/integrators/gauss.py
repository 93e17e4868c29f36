"""Gauss-Legendre collocation methods (implicit, symplectic, A-stable).

An s-stage Gauss method has order 2s and conserves every quadratic first
integral exactly when its stage equations are solved exactly; here they are
solved by Newton's method to rounding level, so the energy (1.5) of a
conservative system is kept to ~1e-15 per step.
"""

from __future__ import annotations

import numpy as np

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


class GaussLegendre(FixedStepMethod):
    """s-stage Gauss-Legendre collocation with Newton iteration on the stage values."""

    stages = 2
    conserves_quadratic_invariants = True
    max_newton = 12

    def __init__(self, system):
        super().__init__(system)
        self.A, self.b, self.c = gauss_legendre_tableau(self.stages)
        self.order = 2 * self.stages

    #: Fixed-point sweeps tried for a single state before falling back to Newton.
    max_sweeps = 8

    def step(self, z, h):
        """Return the state one step of size h after z (one state or a batch)."""
        z = np.asarray(z, dtype=float)
        if z.ndim == 1:
            z1 = self._step_single(z, h)
            if z1 is not None:
                return z1
        batch = z.ndim == 2
        zb = z if batch else z[None, :]
        B, p = zb.shape
        s = self.stages
        sysm = self.system
        A = self.A
        f0 = sysm.field(zb)
        Y = zb[:, None, :] + h * self.c[None, :, None] * f0[:, None, :]
        eye = np.eye(s * p)
        scale = 1.0 + np.abs(zb).max()
        for _ in range(self.max_newton):
            F = sysm.field(Y.reshape(B * s, p)).reshape(B, s, p)
            G = Y - zb[:, None, :] - h * np.einsum("ij,bjp->bip", A, F)
            Jy = sysm.jacobian(Y.reshape(B * s, p)).reshape(B, s, p, p)
            # block (i, j) of the Newton matrix is delta_ij I - h a_ij J(Y_j)
            blocks = A[None, :, :, None, None] * Jy[:, None, :, :, :]
            jac = eye - h * blocks.transpose(0, 1, 3, 2, 4).reshape(B, s * p, s * p)
            dY = np.linalg.solve(jac, -G.reshape(B, s * p, 1)).reshape(B, s, p)
            Y += dY
            if np.abs(dY).max() <= 4.0 * _EPS * scale:
                break
        F = sysm.field(Y.reshape(B * s, p)).reshape(B, s, p)
        z1 = zb + h * np.einsum("i,bip->bp", self.b, F)
        return z1 if batch else z1[0]


    def _step_single(self, z, h):
        """Fixed-point iteration on the stage values: few small numpy calls, fast at small h.

        Returns None when it does not contract (large h L); Newton then takes over.
        """
        field = self.system.field_stages
        hA = h * self.A
        Y = z + np.outer(self.c * h, self.system.field(z))
        tol = 2.0 * _EPS * (1.0 + np.abs(z).max())
        prev = np.inf
        for _ in range(self.max_sweeps):
            F = field(Y)
            Ynew = z + hA @ F
            diff = np.abs(Ynew - Y).max()
            Y = Ynew
            if diff <= tol:
                break
            if diff > 0.5 * prev:
                return None
            prev = diff
        else:
            return None
        return z + h * (self.b @ field(Y))


class Gauss4(GaussLegendre):
    """Two-stage Gauss-Legendre, order 4 (the default method)."""

    name = "gauss4"
    stages = 2


class Gauss6(GaussLegendre):
    """Three-stage Gauss-Legendre, order 6."""

    name = "gauss6"
    stages = 3

"""An Euler-Poincare-Suslov system (g, I, A, K) and its reduced equations (4.1).

Full equations (1.3), (1.4), (3.1)::

    m = I omega,   dm_i/dt = sum_jk c_ji^k m_k omega_j - (K omega)_i + (A^T lambda)_i,
    A omega = 0.

With N an orthonormal basis of ker A and omega = N z the constraint holds
identically and the multipliers drop out of ``N^T I N dz/dt = N^T F(N z)``: a
homogeneous quadratic field plus a linear dissipative part,

    dz/dt = v(z) = Q(z, z) - D z,

whose coefficient tensor Q (p x p x p, symmetric in its last two indices) and
matrix D are computed once here.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from .errors import ModelError
from .kernels import quadratic_form
from .lie_algebra import LieAlgebra
from .subspace import null_space

#: Relative tolerance for symmetry, definiteness and rank checks.
MATRIX_TOL = 1e-10
#: An entry of Q this small against the sum of the magnitudes of its terms is rounding
#: (a few hundred units in the last place of a sum of a few dozen products).
ROUNDING = 1e-13
#: The absolute floor of an inertia's eigenvalues: 1000 x the smallest normal double, so
#: that its products with omega keep their digits.
SMALLEST_EIGENVALUE = 1e-305
#: Largest |entry| of inertia, constraints and dissipation: energies of |omega| <= 1e6 and the
#: eigenvalue problems of the steady-motion search stay far inside the floats.
MAX_ENTRY = 1e12


def _finite_matrix(value, shape, what) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.size != int(np.prod(shape)):
        raise ModelError(
            f"{what} must have {int(np.prod(shape))} entries ({shape[0]} x {shape[1]}); "
            f"got {a.size}")
    a = a.reshape(shape)
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{what} must be finite; it contains NaN or inf")
    big = np.abs(a).max(initial=0.0)
    if big > MAX_ENTRY:
        raise ModelError(f"{what} has an entry of size {big:.6g}; every |entry| must be "
                         f"<= {MAX_ENTRY:g} (rescale the units)")
    return a


def check_spd(a, what) -> np.ndarray:
    """Return the symmetric matrix ``a`` or raise ModelError saying why it is not SPD.

    Symmetry and conditioning are judged relative to the matrix's own size (a MEMS
    body's 1e-12 kg m^2 is as good as a robot's 1), with one absolute floor: an
    eigenvalue below SMALLEST_EIGENVALUE leaves too few digits in floating point.
    """
    scale = np.abs(a).max()
    asym = np.abs(a - a.T).max()
    if asym > MATRIX_TOL * scale:
        raise ModelError(f"{what} must be symmetric (max |a_ij - a_ji| = {asym:.3g})")
    a = 0.5 * (a + a.T)
    eig = np.linalg.eigvalsh(a)
    lo, hi = eig.min(), eig.max()
    if lo <= 0.0:
        raise ModelError(
            f"{what} must be positive definite; its smallest eigenvalue is {lo:.6g}")
    if lo <= MATRIX_TOL * scale:
        raise ModelError(
            f"{what} is too ill-conditioned: its eigenvalues {lo:.6g} .. {hi:.6g}; the "
            f"smallest must exceed {MATRIX_TOL:g} x its largest entry")
    if lo < SMALLEST_EIGENVALUE:
        raise ModelError(
            f"{what} is too small for floating point: its smallest eigenvalue {lo:.6g} is "
            f"below the absolute floor {SMALLEST_EIGENVALUE:g} (change its unit)")
    return a


class EPSSystem:
    """An EPS system (g, I, A, K): eqs. (1.3), (1.4) and, with friction, (3.1).

    m = I omega, dm_i/dt = sum c_ji^k m_k omega_j - (K omega)_i + (A^T lambda)_i,
    A omega = 0.  With N an orthonormal basis of ker A and omega = N z, the
    reduced field is dz/dt = Q(z, z) - D z (4.1), precomputed once.

    Parameters
    ----------
    algebra : LieAlgebra
        The Lie algebra g (dimension n).
    inertia : array_like
        I, shape (n, n), symmetric positive definite [kg m^2 on SO(3)].
    constraints : array_like, optional
        A, shape (m, n), full row rank: the left-invariant constraints A omega = 0.
    dissipation : array_like, optional
        K, shape (n, n), positive semidefinite: Rayleigh friction (Section 3).
    name : str
        A name for messages and descriptions.

    Attributes
    ----------
    n : int
        Dimension of g.
    p : int
        Dimension of the reduced state z: p = n - m.
    inertia : numpy.ndarray
        I as validated, (n, n).
    constraints : numpy.ndarray
        A, (m, n); (0, n) without constraints.
    dissipation : numpy.ndarray
        K, (n, n).
    labels : tuple of str
        The names of omega's coordinates.

    Raises
    ------
    ModelError
        Wrong shapes, I not SPD, dependent constraint rows, K not PSD.

    """

    def __init__(self, algebra: LieAlgebra, inertia, constraints=None, dissipation=None,
                 name="custom"):
        n = algebra.n
        self.algebra = algebra
        self.name = name
        self.n = n
        self.inertia = check_spd(_finite_matrix(inertia, (n, n), "inertia"), "inertia")
        if constraints is None or np.size(constraints) == 0:
            A = np.zeros((0, n))
        else:
            A = np.atleast_2d(np.asarray(constraints, dtype=float))
            if A.shape[-1] != n or A.size % n:
                raise ModelError(
                    f"each constraint row needs {n} entries (one per basis element); "
                    f"got shape {np.shape(constraints)}")
            A = _finite_matrix(A, (A.size // n, n), "constraints")
        for r, row in enumerate(A):
            if np.linalg.norm(row) <= MATRIX_TOL:
                raise ModelError(
                    f"constraint row {r} is zero: a constraint needs a nonzero covector")
        rank_tol = MATRIX_TOL * (np.abs(A).max() if A.size else 1.0)
        if A.shape[0] and np.linalg.matrix_rank(A, tol=rank_tol) < A.shape[0]:
            raise ModelError(
                f"the {A.shape[0]} constraint rows are linearly dependent: give independent rows")
        if A.shape[0] > n - 1:
            raise ModelError(
                f"{A.shape[0]} constraints leave {n - A.shape[0]} degrees of freedom; "
                "at least one is needed")
        self.constraints = A
        if dissipation is None or np.size(dissipation) == 0:
            K = np.zeros((n, n))
        else:
            K = _finite_matrix(dissipation, (n, n), "dissipation")
            scale = max(1.0, np.abs(K).max())
            if np.abs(K - K.T).max() > MATRIX_TOL * scale:
                raise ModelError("dissipation (Rayleigh matrix K) must be symmetric")
            K = 0.5 * (K + K.T)
            lo = np.linalg.eigvalsh(K).min()
            if lo < -MATRIX_TOL * scale:
                raise ModelError(
                    f"dissipation must be positive semidefinite; smallest eigenvalue {lo:.6g}")
        self.dissipation = K
        self.n_constraints = A.shape[0]
        self.p = n - self.n_constraints
        self._reduce()

    # -- precomputation -------------------------------------------------------
    def _reduce(self):
        n, c, inertia = self.n, self.algebra.c, self.inertia
        # (ad*_omega I omega)_i = sum_jl C[i, j, l] omega_j omega_l,  C_ijl = sum_k c_ji^k I_kl
        C = np.einsum("jik,kl->ijl", c, inertia)
        self.coadjoint = 0.5 * (C + C.transpose(0, 2, 1))
        self.N = np.eye(n) if self.n_constraints == 0 else null_space(self.constraints)
        self.M, self.Q, self.D = self.reduced_on(self.N)
        p = self.p
        # Q(z, z) = sum over pairs i <= j of Q_pairs[:, k] z_i z_j (both orders summed)
        self.pairs = np.triu_indices(p)
        sym = self.Q + self.Q.transpose(0, 2, 1)
        sym[:, np.arange(p), np.arange(p)] *= 0.5
        self.Q_pairs = np.ascontiguousarray(sym[:, self.pairs[0], self.pairs[1]])
        self.conservative = not np.any(self.dissipation)

    def reduced_on(self, N):
        """Return (M, Q, D) of (4.1) in the coordinates z of omega = N z (N: a basis of ker A).

        An entry of Q that is the rounding of the terms it sums is 0: a round body's
        Q is 2e-16, not 0, and normalised that rounding would look like a quadratic part.
        """
        c, inertia = self.algebra.c, self.inertia
        M = N.T @ inertia @ N
        Minv_Nt = np.linalg.solve(M, N.T)
        Q = np.einsum("ai,ijl,jb,lc->abc", Minv_Nt, self.coadjoint, N, N)
        terms = np.einsum("ai,ijl,jb,lc->abc", np.abs(Minv_Nt), np.abs(
            np.einsum("jik,kl->ijl", np.abs(c), np.abs(inertia))), np.abs(N), np.abs(N))
        Q[np.abs(Q) <= ROUNDING * terms] = 0.0
        return M, Q, Minv_Nt @ self.dissipation @ N

    def steady_residual(self, z):
        """Return the largest relative residual of the steady condition (4.3) at z (0: steady).

        Each equation a of Q(z, z) - D z is measured against the size its coefficients
        give at the norm r of z (the sum of abs(Q_abc) times r^2 plus the sum of
        abs(D_ab) times r), so that a point is judged alike at any scale of the body and
        of z, and an equation with small coefficients (a top's (I1 - I2) / I3 next to
        (I2 - I3) / I1) is judged by its own.
        """
        z = np.asarray(z, dtype=float)
        v = np.einsum("abc,b,c->a", self.Q, z, z) - self.D @ z
        r = float(np.linalg.norm(z))
        size = np.abs(self.Q).sum(axis=(1, 2)) * r * r + np.abs(self.D).sum(axis=1) * r
        judged = size > 0.0
        return float((np.abs(v[judged]) / size[judged]).max(initial=0.0))

    # -- coordinates ----------------------------------------------------------
    def reduce_omega(self, omega) -> np.ndarray:
        """Return z with omega = N z; omega is first projected onto ker A (in the I-metric)."""
        w = np.asarray(omega, dtype=float)
        return np.linalg.solve(self.M, self.N.T @ self.inertia @ w.T).T

    def full_omega(self, z) -> np.ndarray:
        """Return omega = N z (works on (p,) and (B, p))."""
        return np.asarray(z) @ self.N.T

    def project(self, omega) -> np.ndarray:
        """Project omega onto the constraint space, orthogonally in the kinetic-energy metric.

        This is the velocity an ideal constraint lets through after an impulse:
        Delta m = P + A^T mu with A omega = 0.
        """
        return self.full_omega(self.reduce_omega(omega))

    # -- the reduced field (4.1) ---------------------------------------------
    def field(self, z, b=None) -> np.ndarray:
        """Return dz/dt = Q(z, z) - D z (+ b) for one state (p,) or a batch (B, p).

        ``b`` is a held generalized force in reduced form (:meth:`reduced_force`).
        """
        # component-major: p(p+1)/2 long products instead of B tiny outer products
        zT = np.asarray(z, dtype=float).T
        i, j = self.pairs
        out = self.Q_pairs @ (zT[i] * zT[j])
        if not self.conservative:
            out -= self.D @ zT
        if b is not None:
            out += np.asarray(b, dtype=float).reshape((-1,) + (1,) * (out.ndim - 1))
        return out.T

    def reduced_force(self, u) -> np.ndarray:
        """Return b = M^-1 N^T u: what a generalized force u (n) adds to dz/dt.

        With u on the right of the momentum equation (1.3), dm/dt = ... + u + A^T lambda,
        the reduction (4.1) keeps N^T u, the part the constraints admit; the rest is
        taken up by the reaction (:meth:`reaction`).  Its power is omega.u = z.(N^T u).
        """
        return np.linalg.solve(self.M, self.N.T @ np.asarray(u, dtype=float))

    def jacobian(self, z) -> np.ndarray:
        """Return dv/dz, eq. (4.6): (p, p) for one state, (B, p, p) for a batch."""
        z = np.asarray(z, dtype=float)
        return 2.0 * (self.Q @ z[..., None, :, None])[..., 0] - self.D if z.ndim > 1 \
            else 2.0 * self.Q @ z - self.D

    def energy(self, z) -> np.ndarray:
        """Return T = 1/2 omega.I omega, eq. (1.5), for one state or a batch."""
        z = np.asarray(z, dtype=float)
        return 0.5 * np.einsum("...a,ab,...b->...", z, self.M, z)

    def dissipation_rate(self, z) -> np.ndarray:
        """Return dT/dt = -omega.K omega (Section 3)."""
        w = self.full_omega(z)
        return -np.einsum("...a,ab,...b->...", w, self.dissipation, w)

    def unconstrained_force(self, omega) -> np.ndarray:
        """Return F(omega) = sum c_ji^k m_k omega_j - K omega: dm/dt without the reaction, (1.4)."""
        omega = np.asarray(omega, dtype=float)
        return (np.einsum("...j,ijl,...l->...i", omega, self.coadjoint, omega)
                - omega @ self.dissipation.T)

    def reaction(self, z, u=None) -> np.ndarray:
        """Return the constraint reaction A^T lambda = I domega/dt - F(omega) (- u), eq. (1.4).

        With a generalized force u (n) the reaction also holds what the constraints
        do not let it do: :meth:`effort_reaction` of u.
        """
        omega = self.full_omega(z)
        out = self.full_omega(self.field(z)) @ self.inertia.T - self.unconstrained_force(omega)
        return out if u is None else out + self.effort_reaction(u)

    def effort_reaction(self, u) -> np.ndarray:
        """Return the part of A^T lambda a generalized force u causes: (I N M^-1 N^T - 1) u."""
        u = np.asarray(u, dtype=float)
        return self.inertia @ self.N @ self.reduced_force(u) - u

    @cached_property
    def effort_map(self) -> np.ndarray:
        """Return the (2p + n, n) matrix that gives, from u, b, N^T u and the reaction's share.

        One product per command instead of three (a 1 kHz command stream).
        """
        reduced = np.linalg.solve(self.M, self.N.T)
        return np.vstack([reduced, self.N.T, self.inertia @ self.N @ reduced - np.eye(self.n)])

    def multipliers(self, z) -> np.ndarray:
        """Return lambda (one per constraint) with A^T lambda = reaction(z)."""
        if self.n_constraints == 0:
            return np.zeros(np.shape(z)[:-1] + (0,))
        r = self.reaction(z)
        return np.linalg.lstsq(self.constraints.T, np.atleast_2d(r).T, rcond=None)[0].T.reshape(
            np.shape(z)[:-1] + (self.n_constraints,))

    # -- the same for one state as a tuple (generated code, see kernels.py) ----
    @cached_property
    def field_tuple(self):
        """Return :meth:`field` for one state held as a tuple of floats (generated code)."""
        return quadratic_form("field", self._pair_tensor(), self.D, numpy_above=None)

    def _pair_tensor(self):
        """Return Q with Q[a,b,c] z_b z_c summed over b <= c only (fewer generated terms)."""
        Q = np.zeros_like(self.Q)
        Q[:, self.pairs[0], self.pairs[1]] = self.Q_pairs
        return Q

    @cached_property
    def forced_field_tuple(self):
        """Return (z, b) -> :meth:`field` of the tuple z plus the held force b (generated code)."""
        return quadratic_form("forced_field", self._pair_tensor(), self.D, numpy_above=None,
                              offset=True)

    @cached_property
    def energy_tuple(self):
        """Return :meth:`energy` for one state held as a tuple, as a 1-tuple (generated code)."""
        return quadratic_form("energy", 0.5 * self.M[None, :, :], numpy_above=None)

    @cached_property
    def reaction_tuple(self):
        """Return :meth:`reaction` for one state held as a tuple (generated code).

        Both terms of A^T lambda = I N v(z) - F(N z) are quadratic in z (plus the
        linear friction), so the reaction is one more quadratic form; entries that
        are rounding residue of exact cancellations (an unconstrained system has no
        reaction) are set to zero.
        """
        N, IN = self.N, self.inertia @ self.N
        inertial = np.einsum("ia,abc->ibc", IN, self.Q)
        R2 = inertial - np.einsum("ijl,jb,lc->ibc", self.coadjoint, N, N)
        R1 = IN @ self.D - self.dissipation @ N       # enters with a minus sign
        scale = max(np.abs(inertial).max(), np.abs(R1).max(), 1.0)
        R2[np.abs(R2) < 1e-13 * scale] = 0.0
        R1[np.abs(R1) < 1e-13 * scale] = 0.0
        return quadratic_form("reaction", R2, R1)

    @property
    def labels(self):
        """Coordinate labels of the full omega (the algebra's)."""
        return self.algebra.labels

"""Finite-dimensional Lie algebras given by basis matrices or structure constants.

Convention (docs/paper.md): ``[E_i, E_j] = sum_k c_ij^k E_k`` with the matrix
commutator ``[A, B] = AB - BA``.  With the homogeneous 3x3 matrices of E(2)
this reproduces the paper's commutation relations (2.1).
"""

from __future__ import annotations

import functools

import numpy as np

from .errors import ModelError

#: Relative tolerance of the antisymmetry and Jacobi checks.
STRUCTURE_TOL = 1e-9
#: Largest |structure constant| or basis entry: brackets of |omega| <= 1e6 stay finite.
MAX_CONSTANT = 1e6


def hat3(w) -> np.ndarray:
    """Return the skew matrix of a 3-vector, so that ``hat3(a) @ b == a x b``."""
    x, y, z = w
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


class LieAlgebra:
    """A Lie algebra g with basis E_1..E_n and structure constants ``c[i, j, k]``.

    ``c[i, j, k]`` is c_ij^k of eq. (1.1): [E_i, E_j] = sum_k c_ij^k E_k.  Build
    one from structure constants (this constructor), from basis matrices of a
    matrix group (:meth:`from_basis`, e.g. E(2) as 3 x 3 homogeneous matrices,
    which gives (2.1)), or take :meth:`so` (n) or :meth:`se2`.  Antisymmetry and
    the Jacobi identity are checked.

    Parameters
    ----------
    structure_constants : array_like
        Shape (n, n, n), antisymmetric in its first two indices.
    labels : sequence of str, optional
        Names of the n coordinates of omega (default ``e1 .. en``).
    basis : array_like, optional
        Shape (n, d, d): the matrices E_i, when the algebra is a matrix group's
        (its element can then be reconstructed by dg/dt = g sum omega_i E_i).
    name : str
        A name for messages.

    Attributes
    ----------
    n : int
        The dimension.
    c : numpy.ndarray
        The structure constants, shape (n, n, n).
    basis : numpy.ndarray or None
        The basis matrices, or None.

    Raises
    ------
    ModelError
        Constants of the wrong shape, not antisymmetric, or failing Jacobi.

    """

    def __init__(self, structure_constants, labels=None, basis=None, name="custom"):
        c = np.asarray(structure_constants, dtype=float)
        if c.ndim != 3 or not (c.shape[0] == c.shape[1] == c.shape[2]):
            raise ModelError(
                f"structure constants must have shape (n, n, n); got {c.shape}")
        n = c.shape[0]
        if n < 1:
            raise ModelError("a Lie algebra needs at least one basis element")
        if not np.all(np.isfinite(c)):
            raise ModelError("structure constants must be finite; they contain NaN or inf")
        if np.abs(c).max() > MAX_CONSTANT:
            raise ModelError(f"structure constants must be at most {MAX_CONSTANT:g} in size "
                             "(rescale the basis)")
        self.c = c
        self._c_flat = c.reshape(n * n, n)
        self.n = n
        self.name = name
        self.basis = None if basis is None else np.asarray(basis, dtype=float)
        if labels is None:
            labels = [f"w{i + 1}" for i in range(n)]
        labels = [str(s) for s in labels]
        if len(labels) != n:
            raise ModelError(f"need {n} labels, one per basis element; got {len(labels)}")
        if len(set(labels)) != n:
            raise ModelError(f"labels must be distinct; got {labels}")
        self.labels = labels
        self._check()

    # -- construction ---------------------------------------------------------
    @classmethod
    def from_basis(cls, basis, labels=None, name="custom") -> "LieAlgebra":
        """Build the algebra spanned by matrices E_i; c_ij^k from their commutators."""
        E = np.asarray(basis, dtype=float)
        if E.ndim != 3 or E.shape[1] != E.shape[2]:
            raise ModelError(f"basis must be a list of square matrices; got shape {E.shape}")
        if not np.all(np.isfinite(E)):
            raise ModelError("basis matrices must be finite; they contain NaN or inf")
        if np.abs(E).max(initial=0.0) > MAX_CONSTANT:
            raise ModelError(f"basis matrix entries must be at most {MAX_CONSTANT:g} in size")
        n, d, _ = E.shape
        if n == 0 or d == 0:
            raise ModelError("a Lie algebra needs at least one nonzero basis matrix")
        flat = E.reshape(n, d * d).T
        if np.linalg.matrix_rank(flat, tol=1e-10 * max(1.0, np.abs(flat).max())) < n:
            raise ModelError("basis matrices are linearly dependent")
        comm = np.einsum("iab,jbc->ijac", E, E) - np.einsum("jab,ibc->ijac", E, E)
        rhs = comm.reshape(n * n, d * d).T
        coef, *_ = np.linalg.lstsq(flat, rhs, rcond=None)
        resid = flat @ coef - rhs
        scale = max(1.0, np.abs(rhs).max())
        if np.abs(resid).max() > STRUCTURE_TOL * scale:
            raise ModelError(
                "the span of the basis matrices is not closed under the commutator "
                f"(residual {np.abs(resid).max():.3g}): it is not a Lie algebra")
        c = coef.T.reshape(n, n, n)
        c[np.abs(c) < 1e-14 * scale] = 0.0
        return cls(c, labels=labels, basis=E, name=name)

    @classmethod
    @functools.lru_cache(maxsize=16)
    def so(cls, n: int, angular_velocity=True) -> "LieAlgebra":
        """Return the rotation algebra of R^n, basis E_ij = e_i e_j^T - e_j e_i^T (i < j).

        For n = 3 with ``angular_velocity`` the basis is the hat map of e_x, e_y, e_z
        instead, so that the coordinates are the body angular velocity and (1.3) is
        Euler's (1.6).
        """
        if n < 2:
            raise ModelError(f"so(n) needs n >= 2; got {n}")
        if n == 3 and angular_velocity:
            return cls.from_basis([hat3(e) for e in np.eye(3)], ["wx", "wy", "wz"], name="so3")
        mats, labels = [], []
        for i in range(n):
            for j in range(i + 1, n):
                m = np.zeros((n, n))
                m[i, j], m[j, i] = 1.0, -1.0
                mats.append(m)
                labels.append(f"w{i + 1}{j + 1}")
        return cls.from_basis(mats, labels, name=f"so{n}")

    @classmethod
    @functools.lru_cache(maxsize=1)
    def se2(cls) -> "LieAlgebra":
        """Return e(2) with the homogeneous generators E_xi, E_eta, E_phi of Section 2."""
        e_xi = np.zeros((3, 3))
        e_xi[0, 2] = 1.0
        e_eta = np.zeros((3, 3))
        e_eta[1, 2] = 1.0
        e_phi = np.zeros((3, 3))
        e_phi[0, 1], e_phi[1, 0] = -1.0, 1.0
        return cls.from_basis([e_xi, e_eta, e_phi], ["u", "v", "omega"], name="se2")

    # -- checks -----------------------------------------------------------------
    def _check(self):
        c = self.c
        scale = max(1.0, np.abs(c).max())
        anti = np.abs(c + c.transpose(1, 0, 2)).max()
        if anti > STRUCTURE_TOL * scale:
            raise ModelError(
                f"structure constants are not antisymmetric: max |c_ij^k + c_ji^k| = {anti:.3g}")
        jac = np.abs(self.jacobi_residual()).max()
        if jac > STRUCTURE_TOL * scale * scale:
            raise ModelError(
                f"structure constants violate the Jacobi identity (max residual {jac:.3g})")

    def jacobi_residual(self) -> np.ndarray:
        """Return the Jacobiator [[e_i,e_j],e_k] + cyclic, (n, n, n, n); zero for a Lie algebra."""
        c = self.c
        # [[e_i, e_j], e_k] = c_ij^l c_lk^m e_m
        t = np.einsum("ijl,lkm->ijkm", c, c)
        return t + t.transpose(1, 2, 0, 3) + t.transpose(2, 0, 1, 3)

    # -- operations -------------------------------------------------------------
    def bracket(self, x, y) -> np.ndarray:
        """Return [x, y] in coordinates."""
        return np.outer(x, y).ravel() @ self._c_flat

    def matrix(self, omega) -> np.ndarray:
        """Return sum_i omega_i E_i (needs basis matrices)."""
        if self.basis is None:
            raise ModelError("this algebra was given by structure constants, not matrices")
        return np.tensordot(omega, self.basis, axes=1)

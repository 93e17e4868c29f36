"""Families of steady motions: the SLSMs (4.3) that are not isolated.

A symmetric top spins steadily about every equatorial axis, a free n-dimensional
body about every Omega with [J, Omega^2] = 0: the steady cone {z in ker D :
Q(z, z) = 0} then has positive-dimensional pieces, which
:func:`witness_sets.decompose` finds (numerical irreducible decomposition).  Here
each piece becomes a :class:`Family` of the mechanics: its dimension as a set of
lines, its degree, its span when it is linear, real sample points on the energy
level T = 1 in full omega coordinates, and the stability at each of them.

Stability across a family.  At a point z of a family F the tangent space T of
the cone F (dimension ``dimension + 1``: the line itself and its neighbours in F)
consists of steady motions to first order, so the linearisation A = dv/dz (4.6)
vanishes on it: A T = 0.  In a basis [T, C] (C a complement) A is block upper
triangular with a zero block on T, and the rest of its spectrum is that of the
block of A on C along C: the **transverse spectrum**, p - 1 - dimension
eigenvalues.  Its type is ``unstable`` (some Re > 0), ``asymptotically_stable``
(all Re < 0), ``degenerate`` (some eigenvalue 0: the linearisation decides
nothing) or ``stable`` (the rest: imaginary pairs, or no transverse direction
at all when every motion is steady).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .subspace import null_space
from .witness_sets import RANK_TOL, decompose, move

#: The stability types of a family's point (see the module docstring).
FAMILY_STABILITIES = ("asymptotically_stable", "stable", "unstable", "degenerate")
#: At most this many real sample points per family (the latched description stays small).
MAX_POINTS = 8
#: Real slices tried for a non-linear family's real points.
REAL_SLICES = 12
#: Transverse eigenvalues with |Re| below this (relative to the spectrum's scale) are 0.
NEUTRAL_TOL = 1e-8


@dataclass
class Family:
    """One irreducible family of steady motions (a component of the steady cone).

    Parameters
    ----------
    dimension : int
        As a set of lines (a plane of steady motions has dimension 1).
    degree : int
        The number of its points on a generic slice of complementary dimension.
    linear : bool
        Whether it is a linear space (degree 1).
    span : numpy.ndarray or None
        When linear: an orthonormal basis (n, dimension + 1) of its span in full
        omega coordinates, the principal axes of the inertia on the span.
    points : numpy.ndarray
        Real sample points (k, n), full omega at energy T = 1; k = 0 when no real
        point was found (a complex family, or one whose real part is lower-dimensional).
    eigenvalues, eigenvalues_reversed : list of numpy.ndarray
        The transverse spectrum (p - 1 - dimension values) at each point and at its
        opposite.
    stability, stability_reversed : list of str
        Their types (one of ``FAMILY_STABILITIES``).
    certified : bool
        The trace test certified the family as a whole irreducible component.

    """

    dimension: int
    degree: int
    linear: bool
    span: np.ndarray | None
    points: np.ndarray
    eigenvalues: list = field(default_factory=list)
    eigenvalues_reversed: list = field(default_factory=list)
    stability: list = field(default_factory=list)
    stability_reversed: list = field(default_factory=list)
    certified: bool = True
    component: object = field(default=None, repr=False)   # its witness set (membership)
    basis: np.ndarray | None = field(default=None, repr=False)   # W: y -> z coordinates

    def contains(self, z, rng=None):
        """Return True when the reduced direction z lies on the family (membership test)."""
        if self.component is None:          # every motion is steady
            return True
        rng = rng if rng is not None else np.random.default_rng(0)
        return self.component.contains(self.basis.T @ np.asarray(z, float), rng)


def transverse_spectrum(system, z, tangent):
    """Return the eigenvalues of (4.6) at z transverse to the family's tangent space, and a scale.

    ``tangent`` (p, k) spans the family's cone at z (it contains z).  A vanishes on
    it, so in the basis [tangent, complement] the spectrum of A is k zeros and the
    returned p - k values.  The scale (the largest |A_ij|) is what "zero" is
    relative to.
    """
    A = system.jacobian(z)
    T = np.linalg.qr(tangent)[0]
    C = null_space(T.T)
    S = np.hstack([T, C])
    return (np.linalg.eigvals(np.linalg.solve(S, A @ C)[T.shape[1]:]),
            max(np.abs(A).max(initial=0.0), 1e-300))


def spectrum_type(eig, scale):
    """Return the :data:`FAMILY_STABILITIES` type of a transverse spectrum."""
    tol = NEUTRAL_TOL * scale
    if np.any(eig.real > tol):
        return "unstable"
    if np.any(np.abs(eig.real) <= tol):
        return "degenerate" if np.any(np.abs(eig) <= tol) else "stable"
    return "asymptotically_stable"


def _real_span(span):
    """Return a real orthonormal basis of a complex span that is real, else None."""
    k = span.shape[1]
    u, sv, _ = np.linalg.svd(np.hstack([span.real, span.imag]), full_matrices=False)
    if np.sum(sv > RANK_TOL * sv[0]) != k:
        return None
    return u[:, :k]


def _unit_energy(system, z):
    return z / np.sqrt(system.energy(z))


def _sign_fixed(v):
    """Return v with its first entry that is not ~0 made positive."""
    k = int(np.argmax(np.abs(v) > 1e-9 * np.abs(v).max()))
    return v * np.sign(v[k]) + 0.0          # + 0.0: no -0.0 entries


def echelon_basis(Y):
    """Return an orthonormal basis of span(Y) in echelon form: e1, e2 for the plane w3 = 0.

    The reduced row echelon form of the span (pivots in coordinate order), then
    Gram-Schmidt in that order: a span that coordinate axes or simple combinations
    of them span gets those as its basis, not an arbitrary rotation of them.
    """
    R = np.linalg.qr(Y)[0].T.copy()            # rows span the space
    k, n = R.shape
    row = 0
    for col in range(n):
        if row == k:
            break
        piv = row + int(np.argmax(np.abs(R[row:, col])))
        if abs(R[piv, col]) <= 1e-9:
            continue
        R[[row, piv]] = R[[piv, row]]
        R[row] /= R[row, col]
        others = np.arange(k) != row
        R[others] -= np.outer(R[others, col], R[row])
        row += 1
    R[np.abs(R) < 1e-13] = 0.0
    Q = np.linalg.qr(R.T)[0]
    return np.column_stack([_sign_fixed(Q[:, j]) for j in range(k)])


#: The angle (rad) of the sample points between two basis vectors: not 45 degrees, whose
#: combinations are often special (where two families meet).
BETWEEN = 1.0
#: Random members tried per sample point wanted before a linear family keeps fewer.
GENERIC_TRIES = 8


def _linear_points(system, Z, rng, dimension=None, P=None, W=None):
    """Return sample points of the linear family spanning Z (reduced z), at T = 1.

    Generic members only: the basis vectors, the points between pairs of them, then
    random combinations, each kept only where the steady set's local dimension is the
    family's (the Jacobian of the quadrics ``P`` on ``W`` drops rank by ``dimension``
    + 1 there).  A basis vector often lies where two families meet (E12 of the free
    so(5) body is on three planes; the so(3) ideals of so(4) meet the planes): there
    the spectrum transverse to the family is not that of its members.  As many points
    as the span and its pairs give, at most MAX_POINTS.
    """
    k = Z.shape[1]
    axes = list(Z.T)
    wanted = min(MAX_POINTS, k + k * (k - 1) // 2)
    candidates = axes + [np.cos(BETWEEN) * axes[i] + np.sin(BETWEEN) * axes[j]
                         for i in range(k) for j in range(i + 1, k)]
    candidates += [Z @ rng.standard_normal(k) for _ in range(GENERIC_TRIES * wanted)]
    pts = []
    for z in candidates:
        if len(pts) == wanted:
            break
        if P is None or _local_dimension(P, W.T @ z) == dimension + 1:
            pts.append(_sign_fixed(z / np.linalg.norm(z)))
    return [_unit_energy(system, z) for z in pts]


def _local_dimension(P, y):
    """Return the dimension of the steady cone's tangent at y: the kernel of dQ(y, .)."""
    sv = np.linalg.svd(2.0 * np.einsum("kij,j->ki", P, y), compute_uv=False)
    return P.shape[2] - int(np.sum(sv > RANK_TOL * sv[0])) if sv.size and sv[0] > 0 else \
        P.shape[2]


def _nonlinear_points(system, W, P, component, rng):
    """Return real points of a non-linear family: its points on random real slices."""
    found = []
    d, q = component.dimension, component.slice.shape[1]
    for _ in range(REAL_SLICES):
        ends = move(component.equations, component.slice, rng.standard_normal((d, q)) + 0j,
                    component.points, rng)
        for y in ends:
            if not np.all(np.isfinite(y)) or np.linalg.norm(y.imag) > 1e-8:
                continue
            z = _sign_fixed(W @ y.real)
            if all(min(np.linalg.norm(z - f), np.linalg.norm(z + f)) > 1e-6 for f in found):
                found.append(z / np.linalg.norm(z))
        if len(found) >= MAX_POINTS:
            break
    return [_unit_energy(system, z) for z in found[:MAX_POINTS]]


def _tangent(P, W, y, component, span_z):
    """Return the family's cone at the point y (reduced coordinates z = W y)."""
    if span_z is not None:
        return span_z
    J = 2.0 * np.einsum("kij,j->ki", P, y)
    T = null_space(J, rcond=RANK_TOL)
    return W @ T[:, :component.dimension + 1]


def families(system, W, P, seed=0):
    """Return the families of the steady cone Q(z, z) = 0 on ker D = span W, and a count.

    ``P`` are the quadrics of Q on W (``steady_motions._reduced_problem``).  The
    :class:`Family` list comes largest dimension first; the count is of the
    singular witness points left undecomposed (``Decomposition.singular_points``
    and ``unsorted``): 0 unless a non-reduced family may be missing.
    """
    rng = np.random.default_rng(seed + 1)
    out = []
    decomposition = decompose(P, seed=seed)
    for component in decomposition.components:
        span_z = None
        if component.linear:
            real = _real_span(component.span)
            if real is not None:
                span_z = W @ real
                full = _span_full(system, span_z)
                pts = _linear_points(system, np.column_stack(
                    [system.reduce_omega(v) for v in full.T]), rng, component.dimension, P, W)
            else:
                pts = []
        else:
            pts = _nonlinear_points(system, W, P, component, rng)
        # only steady points are reported (4.3), to 1e-9 relative to their terms
        pts = [z for z in pts if system.steady_residual(z) <= 1e-9]
        fam = Family(component.dimension, component.degree, component.linear,
                     None if span_z is None else full,
                     np.array([system.full_omega(z) for z in pts]).reshape(-1, system.n),
                     certified=component.certified, component=component, basis=W)
        for z in pts:
            tangent = _tangent(P, W, W.T @ z, component, span_z)
            (eig, scale), (eig_r, scale_r) = (transverse_spectrum(system, s * z, tangent)
                                              for s in (1.0, -1.0))
            fam.eigenvalues.append(eig)
            fam.eigenvalues_reversed.append(eig_r)
            fam.stability.append(spectrum_type(eig, scale))
            fam.stability_reversed.append(spectrum_type(eig_r, scale_r))
        out.append(fam)
    out.sort(key=lambda f: (-f.dimension, -f.degree,
                            tuple(np.round(-np.abs(f.points[0]), 9)) if len(f.points) else ()))
    return out, decomposition.singular_points + decomposition.unsorted


def _span_full(system, span_z):
    """Return the echelon basis (:func:`echelon_basis`) of N span_z in full omega."""
    return echelon_basis(system.N @ span_z)


def everything(system):
    """Return the one family of a system whose every motion is steady (v = 0)."""
    full = _span_full(system, np.eye(system.p))
    pts = _linear_points(system, np.column_stack([system.reduce_omega(v) for v in full.T]),
                         np.random.default_rng(1))
    return Family(system.p - 1, 1, True, full,
                  np.array([system.full_omega(z) for z in pts]).reshape(-1, system.n),
                  [np.zeros(0, complex)] * len(pts), [np.zeros(0, complex)] * len(pts),
                  ["stable"] * len(pts), ["stable"] * len(pts))

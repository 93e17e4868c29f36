"""Straight lines of steady motions (SLSM, eq. 4.3), their linearisation and indices.

Every equilibrium of dz/dt = Q(z, z) - D z lies in ker D: along Q the energy is
conserved, so at an equilibrium 0 = z.M Q(z,z) = z.M D z = omega.K omega and K
omega = 0 (K is PSD).  The steady set is therefore the cone {z in ker D :
Q(z, z) = 0}, a union of SLSMs: isolated lines found by :mod:`homotopy` (real
ones kept) and, where some of its paths end at singular points, families of
lines (:mod:`steady_families`; an isolated line lying on a family is not
reported twice).  For each SLSM the linearisation A = dv/dz (4.6) is evaluated at
the unit-energy point; u/s counts (Theorem 2), j = (-1)^s, index (4.7) and the
index sum against the Euler characteristic of S^{p-1} (Theorem 3), which
applies only when every steady line is isolated.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .arguments import instance, whole
from .errors import ModelError
from .homotopy import Tracking, normalized, real_lines, real_projective_solutions
from .steady_families import everything, families
from .subspace import null_space

#: Eigenvalues with |Re| below this (relative to the spectrum's scale) count as neutral.
NEUTRAL_TOL = 1e-8

#: The stability of one half-line, from the spectrum of (4.6) there (see :func:`half_stability`).
STABILITIES = ("asymptotically_stable", "stable", "unstable", "neutral")


@dataclass
class SLSM:
    """One straight line of steady motions (4.3), described at its unit-energy point.

    Parameters
    ----------
    z, omega : numpy.ndarray
        The direction at energy T = 1: reduced (p) and full omega = N z (n) [rad/s].
    eigenvalues, eigenvalues_reversed : numpy.ndarray
        The spectrum of (4.6) at z and at -z (complex, p each; one is 0).
    unstable, stable : int
        u(z) and s(z): eigenvalues with Re > 0 and Re < 0 at z.
    unstable_reversed, stable_reversed : int
        u(-z), s(-z) (Theorem 2: u(z) = s(-z) when K = 0).
    asymptotically_stable : bool
        The half-line through z is asymptotically stable on its energy level.
    degenerate : bool
        More than one zero eigenvalue: the index (4.7) is undefined.

    Attributes
    ----------
    index : int or None
        j(z) + j(-z), j = (-1)^s (eq. 4.7).
    stability : tuple of str
        Of the half through z and of the one through -z: ``asymptotically_stable``,
        ``stable``, ``unstable`` or ``neutral``.

    """

    z: np.ndarray                    # reduced direction, energy T = 1
    omega: np.ndarray                # full omega = N z
    eigenvalues: np.ndarray          # of A = dv/dz at z (complex, p of them)
    eigenvalues_reversed: np.ndarray  # of A at -z
    unstable: int                    # u(z): Re > 0
    stable: int                      # s(z): Re < 0
    unstable_reversed: int           # u(-z)
    stable_reversed: int             # s(-z)
    asymptotically_stable: bool      # the half-line through z is (on its energy level)
    degenerate: bool                 # more than one zero eigenvalue (4.7 undefined)

    @property
    def index(self):
        """Return i = j(z) + j(-z), j = (-1)^s (eq. 4.7); None when degenerate."""
        if self.degenerate:
            return None
        return (-1) ** self.stable + (-1) ** self.stable_reversed

    @property
    def stability(self):
        """Return the stability of the half-line through z and of the one through -z."""
        p = self.z.size
        return (half_stability(self.unstable, self.stable, p, self.degenerate),
                half_stability(self.unstable_reversed, self.stable_reversed, p,
                               self.degenerate))


def half_stability(unstable, stable, p, degenerate):
    """Return one of :data:`STABILITIES` for a half-line with u, s eigenvalue counts.

    One eigenvalue of (4.6) is always 0 (along the line itself); the other p - 1
    decide.  ``unstable``: some Re > 0 (Lyapunov's first method).
    ``asymptotically_stable``: all p - 1 have Re < 0.  ``stable``: none has
    Re > 0 and none is 0 (purely imaginary pairs: spectrally stable, like the
    Euler top's extreme axes).  ``neutral``: a further zero eigenvalue (the line
    is not isolated; the linearisation decides nothing).
    """
    if unstable > 0:
        return "unstable"
    if p > 1 and stable == p - 1:
        return "asymptotically_stable"
    if degenerate or p <= 1:
        return "neutral"
    return "stable"


@dataclass
class SteadySet:
    """All SLSMs of a system, plus the degenerate cases the paper names.

    Parameters
    ----------
    p : int
        Dimension of the reduced state.
    lines : list of SLSM
        The isolated lines, stable first.
    families : list of steady_families.Family
        The families of lines that are not isolated, largest dimension first.
    undecomposed : int
        Singular witness points of the decomposition that no family holds: a
        non-reduced family (a multiple component) is not decomposed, so where this
        is not 0 one may be missing from ``families``.
    all_steady : bool
        The reduced field vanishes identically (e.g. Suslov's top with Ia = rho a).
    pending : bool
        A background search is still running; ``lines`` is empty until it ends.
    failed : str or None
        Why the search ended without an answer (it ran out of memory, say): then
        ``lines`` and ``families`` are empty for want of one, not because there are none.

    Attributes
    ----------
    index_sum : int or None
        The sum of the indices (4.7); None if a line is degenerate or some steady
        lines are not isolated (Theorem 3 does not apply: see :attr:`theorem3`).
    euler_characteristic : int
        chi(S^(p-1)) = 1 + (-1)^(p+1): what Theorem 3 says the sum is.

    """

    p: int
    lines: list = field(default_factory=list)
    families: list = field(default_factory=list)
    undecomposed: int = 0             # singular witness points not decomposed (see below)
    all_steady: bool = False          # v = 0 identically (e.g. Suslov with Ia = rho a)
    pending: bool = False
    failed: str = None                # why the search ended without an answer, if it did

    @property
    def euler_characteristic(self):
        """Return chi(S^{p-1}) = 1 + (-1)^{p+1}, the index sum of Theorem 3."""
        return 1 + (-1) ** (self.p + 1)

    @property
    def index_sum(self):
        """Return the sum of indices, or None if some SLSM is degenerate."""
        if self.theorem3 is not None:
            return None
        return sum(line.index for line in self.lines)

    @property
    def theorem3(self):
        """Return None when Theorem 3's index sum applies, else the reason it does not."""
        if self.pending:
            return "the search is still running"
        if self.failed:
            return f"the search failed ({self.failed})"
        if self.undecomposed:
            return (f"the steady set is not fully decomposed: {self.undecomposed} singular "
                    "witness point(s) lie on no family found (a component of multiplicity "
                    "above one, which the decomposition does not split): some steady lines "
                    "are not isolated")
        if self.all_steady or self.families:
            return ("some steady lines are not isolated (a family of them): the index "
                    "(4.7) and Theorem 3 need isolated lines")
        if any(line.degenerate for line in self.lines):
            return "a line is degenerate (a second zero eigenvalue): its index is undefined"
        return None


def _counts(eig, scale):
    tol = NEUTRAL_TOL * scale
    re = eig.real
    return int(np.sum(re > tol)), int(np.sum(re < -tol)), int(np.sum(np.abs(eig) <= tol))


def _reduced_problem(system):
    """Return (W, P): a basis W of ker D and the quadrics P of Q on it, or None if v = 0."""
    Q, D = system.Q, system.D
    if not np.any(Q) and not np.any(D):     # Q's rounding is 0 already (reduced_on)
        return None
    W = np.eye(system.p) if not np.any(D) else null_space(D, rcond=1e-12)
    return W, np.einsum("aij,ib,jc->abc", Q, W, W)


def steady_motions(system, seed=0, progress=None, stats=None, run_chunks=None) -> SteadySet:
    """Return every real SLSM of ``system`` (an :class:`EPSSystem`), ordered deterministically.

    The straight lines of steady motions (4.3) are the real solutions of
    Q(z, z) = 0 on ker D, found without initial guesses by a total-degree
    homotopy (2^(p-1) paths); each is classified by the spectrum of (4.6) on
    both halves (Theorem 2), with its index (4.7).  Ordering: lines with an
    asymptotically stable half-line first, then by index, then by the
    direction's coordinates, so "the first SLSM" is stable.

    Where paths end at singular points, the families of lines that are not
    isolated are decomposed (``steady_families.families``, a numerical
    irreducible decomposition); when every end point is regular there is no
    family (each positive-dimensional component of the steady set draws some
    paths of the total-degree homotopy), so a generic system costs nothing more.

    Parameters
    ----------
    system : EPSSystem
        The system.
    seed : int
        Seed of the homotopy's random start system.
    progress : callable, optional
        Called with the fraction of paths done.
    stats : object, optional
        A ``homotopy.Tracking`` to fill with path counts.
    run_chunks : object, optional
        Runs the homotopy's paths in chunks elsewhere (``eps_ros.cluster``:
        worker processes, a Dask cluster); None: in this process.

    Returns
    -------
    SteadySet
        The isolated lines (:class:`SLSM`), the ``families``, ``index_sum`` and
        ``euler_characteristic`` (Theorem 3: equal, when every line is isolated),
        ``all_steady`` when the field vanishes identically.

    """
    from .eps_system import EPSSystem
    instance("system", system, EPSSystem, "a model's .system")
    seed = whole("seed", seed, 0, 2 ** 32 - 1)
    if stats is not None:
        instance("stats", stats, Tracking, "homotopy.Tracking(), filled in by the search")
    if progress is not None and not callable(progress):
        raise ModelError(f"progress must be a function of the fraction done; got "
                         f"{type(progress).__name__}")
    if run_chunks is not None and not (callable(run_chunks) and
                                       callable(getattr(run_chunks, "spans", None))):
        raise ModelError("run_chunks must be a chunk runner (what eps_ros.cluster.chunk_runner "
                         f"yields: spans(paths) and a call); got {type(run_chunks).__name__}")
    result = SteadySet(p=system.p)
    problem = _reduced_problem(system)
    if problem is None:
        result.all_steady = True
        if system.p > 1:
            result.families.append(everything(system))
        return result
    W, P = problem
    if W.shape[1] == 0:
        return result
    if W.shape[1] > 1 and not np.any(P):     # every direction in ker D is steady
        result.families, result.undecomposed = families(system, W, P, seed=seed)
        return result
    stats = stats if stats is not None else Tracking()
    searched, back = balanced(system, W, P)
    ys = [back(y) for y in real_projective_solutions(searched, seed=seed, progress=progress,
                                                     stats=stats, run_chunks=run_chunks)]
    if stats.endgame + stats.singular + stats.failed and W.shape[1] > 2:
        result.families, result.undecomposed = families(system, W, normalized(P), seed=seed)
        rng = np.random.default_rng(seed)
        cheap_first = sorted(result.families, key=lambda f: not f.linear)   # a projection
        ys = [y for y in ys if not any(f.contains(W @ y, rng) for f in cheap_first)]
    # a point that is not steady to STEADY_RESIDUAL (relative) is not reported
    result.lines = [_describe(system, W @ y) for y in ys
                    if system.steady_residual(W @ y) <= STEADY_RESIDUAL]
    _order(result.lines)
    return result


#: Largest relative residual of the steady condition (4.3) at a reported point.
STEADY_RESIDUAL = 1e-9
#: Coefficients of the steady condition spread over more than this many orders of
#: magnitude are balanced before the search (an inertia diag(1, 1e4, 1e8): twelve).
SPREAD = 1e6


def _spread(P):
    """Return the orders of magnitude P's nonzero coefficients span (0 if none)."""
    size = np.abs(P[np.nonzero(P)])
    return float(np.log10(size.max() / size.min())) if size.size else 0.0


def balanced(system, W, P):
    """Return (P_b, back): the steady condition to search, and its lines back in W's terms.

    ``back`` maps a unit line of P_b to the unit line in W's coordinates it stands for.
    Q(z, z) = 0 on ker D is homogeneous: other coordinates, and scaled equations and
    unknowns, keep every line of solutions.  Where the kinetic metric or P's
    coefficients spread over more than SPREAD (an inertia diag(1, 1e4, 1e8), rotated
    or not: twelve orders), Q and D are computed afresh on the principal axes of the
    kinetic metric (there no rounding of a large entry falls on a small one), then
    equations and unknowns are scaled so that the logarithms of the coefficients are
    as equal as least squares makes them: the search's relative tolerances then mean
    the same for every coefficient.  Otherwise P itself.
    """
    metric, V = np.linalg.eigh(system.M)            # z = V x: x on the principal axes
    if _spread(P) <= np.log10(SPREAD) and metric[-1] <= SPREAD * metric[0]:
        return P, lambda y: y
    _, Q, D = system.reduced_on(system.N @ V)
    X = np.eye(system.p) if not np.any(D) else null_space(D, rcond=1e-12)
    R = np.einsum("aij,ib,jc->abc", Q, X, X)
    if not np.any(R):
        return P, lambda y: y
    a, b, c = np.nonzero(R)
    p, q = R.shape[0], R.shape[1]
    A = np.zeros((a.size, p + q))
    A[np.arange(a.size), a] = 1.0
    np.add.at(A, (np.arange(a.size), p + b), 1.0)
    np.add.at(A, (np.arange(a.size), p + c), 1.0)
    x = np.linalg.lstsq(A, -np.log(np.abs(R[a, b, c])), rcond=None)[0]
    rows, cols = np.exp(x[:p]), np.exp(x[p:])

    def back(y):
        y = W.T @ (V @ (X @ (cols * y)))            # x on ker D, then z, then W's terms
        return y / np.linalg.norm(y)
    return rows[:, None, None] * R * cols[None, :, None] * cols[None, None, :], back


def _order(lines):
    lines.sort(key=lambda s: (not s.asymptotically_stable, -(s.index or 0),
                              tuple(np.round(-s.omega, 9))))


def lines_by_newton(system, starts=64, seed=0):
    """Return some SLSMs of ``system`` quickly: Gauss-Newton from random directions.

    Not complete (that is :func:`steady_motions`' job); used for the default start
    while the complete search still runs.  The homotopy's own polishing and
    filter (:func:`homotopy.real_lines`) started from random unit vectors.
    """
    problem = _reduced_problem(system)
    if problem is None or problem[0].shape[1] <= 1:
        return steady_motions(system).lines
    W, P = problem
    z = np.random.default_rng(seed).standard_normal((starts, W.shape[1]))
    with np.errstate(all="ignore"):
        found = real_lines(normalized(P), z)
    lines = [_describe(system, W @ y) for y in found]
    _order(lines)
    return lines


def linearization(system, z):
    """Return A = dv/dz at z (eq. 4.6) and its eigenvalues."""
    A = system.jacobian(z)
    return A, np.linalg.eigvals(A)


def _describe(system, z):
    z = z / np.sqrt(system.energy(z))
    _, eig = linearization(system, z)
    _, eig_r = linearization(system, -z)
    scale = max(np.abs(eig).max(), np.abs(eig_r).max(), 1e-300)
    u, s, zeros = _counts(eig, scale)
    ur, sr, zeros_r = _counts(eig_r, scale)
    p = system.p
    degenerate = zeros > 1 or zeros_r > 1
    if sr == p - 1 and s != p - 1:
        # point the direction along the asymptotically stable half-line
        z, eig, eig_r = -z, eig_r, eig
        u, s, ur, sr = ur, sr, u, s
    return SLSM(z=z, omega=system.full_omega(z), eigenvalues=eig, eigenvalues_reversed=eig_r,
                unstable=u, stable=s,
                unstable_reversed=ur, stable_reversed=sr,
                asymptotically_stable=(s == p - 1 and p > 1), degenerate=degenerate)

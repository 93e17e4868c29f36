"""The inertia (and dissipation) of a body identified from its recorded motion.

The momentum equation (1.3), I dw/dt = ad*_w (I w) - K w + A^T lambda, is linear
in the entries of I and K.  Integrated over short intervals [t_a, t_b] it reads

    I (w(t_b) - w(t_a)) - int ad*_w (I w) dt + K int w dt = A^T int lambda dt,

which needs no derivative of the noisy w (Simpson's rule on the samples).  The
reaction is unknown: N^T, N a basis of ker A, projects it out.  Every interval is
one set of p linear equations in theta = (entries of I, entries of K); they are
homogeneous, so theta is known up to a scale, which a free body's motion cannot
show: it is fixed by the trace of the model's inertia.  The uncertainty is the
least-squares covariance of the entries, s^2 (B^T B)^-1 with s the residual per
degree of freedom, on non-overlapping intervals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import simpson

from .errors import ModelError

#: Samples per interval of the integral form (an even number of steps for Simpson's rule).
INTERVAL = 10
#: The largest standard deviation of an entry, relative to the mean principal moment,
#: that still counts as identified.
MAX_RELATIVE_STD = 0.05


@dataclass
class Fit:
    """The identified inertia (and dissipation) with their standard deviations."""

    inertia: np.ndarray
    inertia_std: np.ndarray
    dissipation: np.ndarray | None
    dissipation_std: np.ndarray | None
    residual: float          # root mean square of the equations at the fit [N m s]
    samples: int
    intervals: int


def _symmetric_basis(n, pattern=None):
    """Return the symmetric matrices E_kl (k <= l), only where ``pattern`` is nonzero."""
    basis = []
    for k in range(n):
        for m in range(k, n):
            if pattern is not None and pattern[k, m] == 0.0:
                continue
            E = np.zeros((n, n))
            E[k, m] = E[m, k] = 1.0
            basis.append(E)
    return basis


def fit_inertia(system, runs, interval=INTERVAL):
    """Return the :class:`Fit` of ``system``'s inertia (and its dissipation's nonzero entries).

    Parameters
    ----------
    system : EPSSystem
        Its algebra, constraints and the pattern of its dissipation are taken as
        known; its inertia's trace sets the scale.
    runs : sequence of (t, omega)
        Stretches of free motion (a toss's flight): times (m,) and omega (m, n) in
        the system's body frame.
    interval : int
        Samples per interval of the integral form (even: Simpson's rule).

    Raises
    ------
    ModelError
        Too few samples, or a motion that leaves entries undetermined (a spin
        about one axis only), with what is missing.

    """
    n, c = system.n, system.algebra.c
    N = system.N                                   # n x p basis of ker A
    inertia_basis = _symmetric_basis(n)
    K = system.dissipation
    damping_basis = _symmetric_basis(n, K) if np.any(K) else []
    def row(dw, ww2, w1):
        """Return the equations of one interval from its change, int w w^T dt and int w dt."""
        columns = []
        for E in inertia_basis:
            # ad*_w (E w)_i = sum_jk c_ji^k w_j (E w)_k, integrated
            force = np.einsum("jik,kl,jl->i", c, E, ww2)
            columns.append(N.T @ (E @ dw - force))
        for E in damping_basis:
            columns.append(N.T @ (E @ w1))
        return np.column_stack(columns)

    rows, samples = [], 0
    for t, omega in runs:
        t, omega = np.asarray(t, float), np.asarray(omega, float)
        samples += len(t)
        for a in range(0, len(t) - interval, interval):
            s = slice(a, a + interval + 1)
            tt, ww = t[s], omega[s]
            # int w_j w_l dt and int w dt
            rows.append(row(ww[-1] - ww[0], simpson(np.einsum("tj,tl->tjl", ww, ww), x=tt,
                                                     axis=0), simpson(ww, x=tt, axis=0)))
    if len(rows) < len(inertia_basis) + len(damping_basis):
        raise ModelError(f"{samples} samples give {len(rows)} intervals of {interval} samples; "
                         f"the fit needs at least {len(inertia_basis) + len(damping_basis)} "
                         "(record a longer motion)")
    B = np.vstack(rows)
    unknowns = len(inertia_basis) + len(damping_basis)
    # the model's entries (E holds a 1 at (k, m) and at (m, k))
    model = np.array([float(np.sum(E * system.inertia) / np.sum(E)) for E in inertia_basis] +
                     [float(np.sum(E * K) / np.sum(E)) for E in damping_basis])
    # an entry that no motion within the constraints can feel (the Suslov top's I33 when
    # w3 = 0) keeps the model's value: its column vanishes for every such motion (seen on
    # generic ones: random omegas in ker A).  One this motion does not show (a planar
    # motion's out-of-plane moments) is not identified: the fit is refused
    size = np.linalg.norm(B, axis=0)
    free = size > 1e-12 * size.max()
    probe = np.random.default_rng(0).normal(size=(N.shape[1], 2 * n + 2))
    W = N @ probe
    generic = np.linalg.norm(row(W[:, 0], W[:, 1:n + 1] @ W[:, 1:n + 1].T, W[:, -1]), axis=0)
    unseen = (generic > 1e-9 * generic.max()) & ~free
    if unseen.any():
        names = [f"I{i + 1}{j + 1}" for i in range(n) for j in range(i, n)] + \
            [f"K{i + 1}{j + 1}" for i in range(n) for j in range(i, n) if K[i, j] != 0.0]
        hidden = [name for name, u in zip(names, unseen) if u]
        raise ModelError(
            "the motion does not identify the inertia: " + ", ".join(hidden) + " never " +
            ("show" if len(hidden) > 1 else "shows") + " in it (a motion about one axis, or "
            "in a plane, does not turn the others); record a motion that tumbles (a toss "
            "about the middle axis) or several tosses about different axes")
    diagonal = np.array([np.trace(E) == 1.0 for E in inertia_basis] +
                        [False] * len(damping_basis))
    target = float(np.trace(system.inertia))     # the scale: the model's trace
    rest = target - float(model[diagonal & ~free].sum())
    trace = (diagonal & free)[free].astype(float)
    if not trace.any():
        raise ModelError("the motion shows no principal moment: nothing sets the scale")
    theta_p = trace * rest / trace.sum()
    Z = np.linalg.svd(trace[None, :])[2][1:].T          # basis of trace^T phi = 0
    Bf = B[:, free]
    A = Bf @ Z
    phi, *_ = np.linalg.lstsq(A, -Bf @ theta_p, rcond=None)
    theta = model.copy()
    theta[free] = theta_p + Z @ phi
    r = B @ theta
    dof = max(len(r) - A.shape[1], 1)
    s2 = float(r @ r) / dof
    gram = A.T @ A
    std = np.zeros(unknowns)
    if np.linalg.cond(gram) > 1e14:
        std[free] = np.inf
    else:
        cov = Z @ (s2 * np.linalg.inv(gram)) @ Z.T
        std[free] = np.sqrt(np.maximum(np.diag(cov), 0.0))

    def assemble(values, basis):
        return sum((v * E for v, E in zip(values, basis)), np.zeros((n, n)))

    k = len(inertia_basis)
    inertia, inertia_std = assemble(theta[:k], inertia_basis), assemble(std[:k], inertia_basis)
    scale = target / n
    worst = float(np.max(inertia_std)) / scale
    if not worst <= MAX_RELATIVE_STD:
        free = [f"I{i + 1}{j + 1}" for i in range(n) for j in range(i, n)
                if not inertia_std[i, j] <= MAX_RELATIVE_STD * scale]
        raise ModelError(
            "the motion does not identify the inertia: " + ", ".join(free) + " " +
            ("are" if len(free) > 1 else "is") + " left free (standard deviation "
            f"{'inf' if math.isinf(worst) else f'{worst:.0%}'} of the mean moment); a spin "
            "about one axis shows only the moments across it: record a motion that tumbles "
            "(a toss about the middle axis) or several tosses about different axes")
    dissipation = dissipation_std = None
    if damping_basis:
        dissipation = assemble(theta[k:], damping_basis)
        dissipation_std = assemble(std[k:], damping_basis)
    return Fit(inertia, inertia_std, dissipation, dissipation_std,
               math.sqrt(float(r @ r) / len(r)), samples, len(rows))

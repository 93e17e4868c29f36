"""Pure-Python kernels for one state of a small system: field (4.1), reaction, Magnus step.

For p <= 8 a numpy call costs more (2-5 us each here) than the arithmetic it does,
so a single trajectory -- the node's case -- runs on straight-line Python code
generated once per system from the coefficient tensors, the way sympy's
``lambdify`` turns an expression into a function.  The constants are written
with ``repr`` and are therefore exact; ``test_kernels.py`` checks every kernel
against the numpy implementation to rounding.
"""

from __future__ import annotations

import math

import numpy as np

#: The two Gauss nodes on [0, 1], where the Magnus step samples omega.
GAUSS_NODES = (0.5 - math.sqrt(3.0) / 6.0, 0.5 + math.sqrt(3.0) / 6.0)


def _quadratic_source(name, args, Q, D=None):
    """Return the source of ``name(args) -> tuple``: out_a = sum Q[a,b,c] x_b y_c - D[a,b] x_b."""
    rows = []
    x, y = args
    for a in range(Q.shape[0]):
        terms = []
        for b in range(Q.shape[1]):
            for c in range(Q.shape[2]):
                if Q[a, b, c] != 0.0:
                    terms.append(f"{float(Q[a, b, c])!r} * {x}[{b}] * {y}[{c}]")
        if D is not None:
            terms += [f"{-float(D[a, b])!r} * {x}[{b}]" for b in range(D.shape[1])
                      if D[a, b] != 0.0]
        rows.append(" + ".join(terms) or "0.0")
    params = x if x == y else f"{x}, {y}"
    return f"def {name}({params}):\n    return ({', '.join(rows)},)\n"


#: Forms with more nonzero terms than this run as one numpy product instead of
#: straight-line Python (suslov_son n = 8: the reaction has 28 x 49 terms, ~40 us a
#: call as Python, ~5 us as numpy; a Suslov top's form has a dozen terms).
LARGE_FORM = 300


def _quadratic_numpy(Q, D=None):
    """Return z -> tuple: the form of :func:`_quadratic_source` on the products z_b z_c, b <= c."""
    p = Q.shape[1]
    i, j = np.triu_indices(p)
    sym = Q + Q.transpose(0, 2, 1)
    sym[:, np.arange(p), np.arange(p)] *= 0.5
    pairs = np.ascontiguousarray(sym[:, i, j])
    linear = None if D is None or not np.any(D) else np.ascontiguousarray(D)

    def form(z):
        zt = np.array(z, dtype=float)
        out = pairs @ (zt[i] * zt[j])
        if linear is not None:
            out -= linear @ zt
        return tuple(out.tolist())
    return form


def _quadratic(name, Q, D=None):
    """Return the form out_a = sum Q[a,b,c] z_b z_c - D[a,b] z_b as the cheaper implementation."""
    terms = np.count_nonzero(Q) + (0 if D is None else np.count_nonzero(D))
    if terms > LARGE_FORM:
        return _quadratic_numpy(Q, D)
    return _compile(_quadratic_source(name, ("z", "z"), Q, D), name)


def _compile(source, name):
    namespace = {}
    exec(compile(source, f"<eps kernel {name}>", "exec"), namespace)  # noqa: S102
    return namespace[name]


def _step_combination(q, coefs):
    """Return the source of z[q] + h * sum_j coefs[j] k_j[q] (zero coefficients left out)."""
    terms = " + ".join(f"{float(a)!r} * k{j}[{q}]" for j, a in enumerate(coefs) if a != 0.0)
    return f"z[{q}] + h * ({terms})" if terms else f"z[{q}]"


def field_kernel(system):
    """Return f(z) -> tuple: the reduced field (4.1) of ``system`` for one state (a sequence)."""
    # the system's pair tensor: Q[a,b,c] z_b z_c over b <= c only
    Q = np.zeros_like(system.Q)
    Q[:, system.pairs[0], system.pairs[1]] = system.Q_pairs
    return _compile(_quadratic_source("field", ("z", "z"), Q, system.D), "field")


def linear_kernel(matrix, name="linear"):
    """Return x -> tuple(matrix @ x) for one vector."""
    rows = []
    for i in range(matrix.shape[0]):
        terms = [f"{float(matrix[i, j])!r} * x[{j}]" for j in range(matrix.shape[1])
                 if matrix[i, j] != 0.0]
        rows.append(" + ".join(terms) or "0.0")
    return _compile(f"def {name}(x):\n    return ({', '.join(rows)},)\n", name)


def runge_kutta_kernels(A, b, p):
    """Return (sweep, combine) for an s-stage Runge-Kutta tableau on p components.

    ``sweep(z, K, h, f)`` is one fixed-point sweep of an implicit method: it
    returns the new stage derivatives f(z + h sum_j A_ij K_j) and the largest
    change max |K_new - K|; ``combine(z, K, h)`` is the new state
    z + h sum_j b_j K_j.  K holds the s stage derivatives (tuples of p floats).
    """
    s, row = len(b), _step_combination
    ks = ", ".join(f"k{j}" for j in range(s))
    news = ", ".join(f"n{i}" for i in range(s))
    body = "".join(f"    n{i} = f(({', '.join(row(q, A[i]) for q in range(p))},))\n"
                   for i in range(s))
    diffs = ", ".join(f"abs(n{i}[{q}] - k{i}[{q}])" for i in range(s) for q in range(p))
    source = (f"def sweep(z, K, h, f):\n    {ks}, = K\n{body}"
              f"    return ({news},), max({diffs}, 0.0)\n\n"
              f"def combine(z, K, h):\n    {ks}, = K\n"
              f"    return ({', '.join(row(q, b) for q in range(p))},)\n")
    return _compile(source, "sweep"), _compile(source, "combine")


def reaction_kernel(system):
    """Return z -> tuple: the constraint reaction A^T lambda = I N v(z) - F(N z), eq. (1.4).

    Both terms are quadratic in z (plus the linear friction), so the reaction is
    one more quadratic form; entries that are rounding residue of exact
    cancellations (an unconstrained system has no reaction) are set to zero.
    """
    N, IN = system.N, system.inertia @ system.N
    R2 = np.einsum("ia,abc->ibc", IN, system.Q) - np.einsum("ijl,jb,lc->ibc", system.B, N, N)
    R1 = IN @ system.D - system.dissipation @ N       # enters with a minus sign
    scale = max(np.abs(np.einsum("ia,abc->ibc", IN, system.Q)).max(), np.abs(R1).max(), 1.0)
    R2[np.abs(R2) < 1e-13 * scale] = 0.0
    R1[np.abs(R1) < 1e-13 * scale] = 0.0
    return _quadratic("reaction", R2, R1)


def energy_kernel(system):
    """Return z -> (T,): the kinetic energy 1/2 z.M z, eq. (1.5), for one state."""
    return _compile(_quadratic_source("energy", ("z", "z"), 0.5 * system.M[None, :, :]),
                    "energy")


def explicit_rk_kernel(A, b, p):
    """Return advance(z, h, f) -> tuple: one step of an explicit Runge-Kutta tableau, unrolled."""
    s, combo = len(b), _step_combination
    lines = ["def advance(z, h, f):", "    k0 = f(z)"]
    for i in range(1, s):
        lines.append(f"    k{i} = f(({', '.join(combo(q, A[i, :i]) for q in range(p))},))")
    lines.append(f"    return ({', '.join(combo(q, b) for q in range(p))},)")
    return _compile("\n".join(lines) + "\n", "advance")


def magnus_kernel(N, algebra):
    """Return magnus(z0, z1, f0, f1, h, theta) -> tuple: the Magnus step of group.MagnusStep.

    With a, b the cubic Hermite values of the step (z0, f0) -> (z1, f1) of length h
    at the Gauss nodes theta c1, theta c2, and A = N a, B = N b, the result is
    k/2 (A + B) + sqrt(3)/12 k^2 [A, B], k = theta h (the fourth-order Magnus
    term for right multiplication over the part theta of the step).
    """
    n, p = N.shape
    c1, c2 = GAUSS_NODES
    lines = ["def magnus(z0, z1, f0, f1, h, theta):", "    k = theta * h"]
    for w, c in (("p", c1), ("r", c2)):
        # cubic Hermite weights at s = theta c (see group.hermite_weights)
        lines += [f"    s = theta * {c!r}", "    s2 = s * s", "    s3 = s2 * s",
                  f"    {w}0 = 2.0 * s3 - 3.0 * s2 + 1.0", f"    {w}1 = (s3 - 2.0 * s2 + s) * h",
                  f"    {w}2 = 3.0 * s2 - 2.0 * s3", f"    {w}3 = (s3 - s2) * h"]
    lines += ["    half = 0.5 * k", f"    q = {math.sqrt(3.0) / 12.0!r} * k * k"]
    for j in range(p):
        lines.append(f"    a{j} = p0 * z0[{j}] + p1 * f0[{j}] + p2 * z1[{j}] + p3 * f1[{j}]")
        lines.append(f"    b{j} = r0 * z0[{j}] + r1 * f0[{j}] + r2 * z1[{j}] + r3 * f1[{j}]")
    for name, src in (("A", "a"), ("B", "b")):
        for i in range(n):
            terms = " + ".join(f"{float(N[i, j])!r} * {src}{j}" for j in range(p)
                               if N[i, j] != 0.0)
            lines.append(f"    {name}{i} = {terms or '0.0'}")
    rows = []
    for k in range(n):
        br = " + ".join(f"{float(algebra.c[i, j, k])!r} * A{i} * B{j}" for i in range(n)
                        for j in range(n) if algebra.c[i, j, k] != 0.0)
        rows.append(f"half * (A{k} + B{k})" + (f" + q * ({br})" if br else ""))
    lines.append(f"    return ({', '.join(rows)},)")
    return _compile("\n".join(lines) + "\n", "magnus")

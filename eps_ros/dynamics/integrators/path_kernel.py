"""Every state of a run of fixed steps of a Runge-Kutta tableau, as one compiled loop (numba).

The forecast (:mod:`eps_ros.dynamics.forecast`) needs the model's whole path over
its horizon, thousands of steps, in milliseconds: one Python call per step
(~40 us) is what made it slow.  ``rk_path`` is the same method as the Python
steps (:class:`~.explicit.ExplicitRungeKutta`, :class:`~.gauss.GaussLegendre`)
with the field (4.1) evaluated from its coefficients: an explicit tableau stage
by stage, an implicit one (Gauss) by the same fixed-point sweeps on the stage
derivatives with the same stopping rule (change below 2 eps (1 + max |z|) / h),
so the states agree with the Python path to rounding.  A sweep that stops
contracting is reported (the step is handed back to the Python method, whose
Newton fallback takes over).  Imported only where numba is installed.
"""

import numba
import numpy as np

_EPS = np.finfo(np.float64).eps


@numba.njit(cache=True)
def _field(y, Qp, first, second, D, g, out):
    """Out = Q(y, y) - D y + g (eq. 4.1 with a held force g), Q over the pairs i <= j."""
    p, pairs = Qp.shape
    for a in range(p):
        acc = g[a]
        for t in range(pairs):
            c = Qp[a, t]
            if c != 0.0:
                acc += c * y[first[t]] * y[second[t]]
        for c in range(p):
            if D[a, c] != 0.0:
                acc -= D[a, c] * y[c]
        out[a] = acc


@numba.njit(cache=True)
def _stage(z, h, A, K, i, upto, y):
    """Write the stage value y = z + h sum_{j < upto} A_ij K_j (upto: i explicit, s implicit)."""
    for q in range(z.shape[0]):
        acc = 0.0
        for j in range(upto):
            acc += A[i, j] * K[j, q]
        y[q] = z[q] + h * acc


@numba.njit(cache=True, nogil=True)
def rk_path(Z, h, steps, A, b, implicit, Qp, first, second, D, force, noise, max_sweeps):
    """Return (states (B, steps + 1, p), failed row, failed step): ``steps`` steps of each row.

    ``force`` (p) is held on every step; ``noise`` is (B, steps, p), a reduced force
    per row and step (empty (0, 0, 0): none).  Rows and steps past a failed sweep
    (row, step >= 0) are not computed.
    """
    B, p = Z.shape
    s = b.shape[0]
    out = np.empty((B, steps + 1, p))
    K = np.empty((s, p))
    new = np.empty((s, p))
    y = np.empty(p)
    z = np.empty(p)
    g = np.empty(p)
    noisy = noise.shape[0] > 0
    for r in range(B):
        for q in range(p):
            z[q] = Z[r, q]
            out[r, 0, q] = z[q]
        for k in range(steps):
            for q in range(p):
                g[q] = force[q] + noise[r, k, q] if noisy else force[q]
            if not implicit:
                for i in range(s):
                    _stage(z, h, A, K, i, i, y)
                    _field(y, Qp, first, second, D, g, K[i])
            else:
                _field(z, Qp, first, second, D, g, K[0])
                for i in range(1, s):
                    for q in range(p):
                        K[i, q] = K[0, q]
                size = 0.0
                for q in range(p):
                    size = max(size, abs(z[q]))
                tol = 2.0 * _EPS * (1.0 + size)
                prev = np.inf
                done = False
                for _ in range(max_sweeps):
                    for i in range(s):
                        _stage(z, h, A, K, i, s, y)
                        _field(y, Qp, first, second, D, g, new[i])
                    diff = 0.0
                    for i in range(s):
                        for q in range(p):
                            diff = max(diff, abs(new[i, q] - K[i, q]))
                            K[i, q] = new[i, q]
                    diff *= abs(h)
                    if diff <= tol:
                        done = True
                        break
                    if diff > 0.5 * prev:
                        break
                    prev = diff
                if not done:
                    return out, r, k
            for q in range(p):
                acc = 0.0
                for i in range(s):
                    acc += b[i] * K[i, q]
                z[q] = z[q] + h * acc
                out[r, k + 1, q] = z[q]
    return out, -1, -1

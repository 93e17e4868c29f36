"""Ensembles of an explicit Runge-Kutta method as one compiled loop (numba, optional).

The numpy batch step (:meth:`ExplicitRungeKutta.step_batch`) makes ~4 passes over
the whole batch per stage; each pass is bound by memory, not arithmetic.  Here
the method's tableau and the system's field (4.1) are written out as straight-line
code for one state -- the same generation as :mod:`..kernels` -- inside a loop
over the states, and numba compiles it: every stage of every step stays in
registers, and the states are spread over the cores (``prange``).  Used by
:meth:`ExplicitRungeKutta.integrate` for batches when numba is installed (the
``fast`` extra); without it the numpy path runs, with the same results to
rounding.
"""

from __future__ import annotations

import importlib.util
import linecache

import numpy as np

#: Systems up to this many reduced coordinates get a compiled loop (the code grows as p^3).
MAX_P = 12
#: Calls with fewer state-steps (batch size x steps) run on numpy: compiling takes ~2 s,
#: what numpy needs for ~3e6 state-steps of rk8 on a p = 3 system here.
MIN_WORK = 2_000_000
_kernels = {}


def available():
    """Return True when numba can be imported."""
    return importlib.util.find_spec("numba") is not None


def ensemble_source(A, b, Q_pairs, pairs, D):
    """Return the source of ``ensemble(Z, h, steps)``: ``steps`` steps of the tableau (A, b).

    The field is out_a = sum_t Q_pairs[a, t] y_i(t) y_j(t) - sum_c D[a, c] y_c with
    (i(t), j(t)) the pairs i <= j, as in :class:`EPSSystem`.  Constants are written
    with ``repr``, so they are exact.
    """
    p, s = Q_pairs.shape[0], len(b)
    first, second = pairs
    lines = ["def ensemble(Z, h, steps):", "    out = np.empty_like(Z)",
             "    for r in numba.prange(Z.shape[0]):"]
    lines += [f"        z{q} = Z[r, {q}]" for q in range(p)]
    lines.append("        for _ in range(steps):")
    for i in range(s):
        for q in range(p):
            terms = " + ".join(f"{float(A[i, j])!r} * k{j}_{q}" for j in range(i)
                               if A[i, j] != 0.0)
            lines.append(f"            y{q} = z{q} + h * ({terms})" if terms
                         else f"            y{q} = z{q}")
        for a in range(p):
            terms = [f"{float(Q_pairs[a, t])!r} * y{first[t]} * y{second[t]}"
                     for t in range(len(first)) if Q_pairs[a, t] != 0.0]
            terms += [f"{-float(D[a, c])!r} * y{c}" for c in range(p) if D[a, c] != 0.0]
            lines.append(f"            k{i}_{a} = " + (" + ".join(terms) or "0.0"))
    for q in range(p):
        terms = " + ".join(f"{float(b[j])!r} * k{j}_{q}" for j in range(s) if b[j] != 0.0)
        lines.append(f"            z{q} = z{q} + h * ({terms})")
    lines += [f"        out[r, {q}] = z{q}" for q in range(p)]
    lines.append("    return out")
    return "\n".join(lines) + "\n"


def ensemble_kernel(method):
    """Return the compiled ``ensemble(Z, h, steps)`` of an explicit method, or None.

    None when numba is not installed or the system is too large for straight-line
    code.  Compiled once per (method, system) in a process (~2 s); a traceback
    into it shows the generated line (the source is registered with linecache).
    """
    system = method.system
    if system.p > MAX_P or not available():
        return None
    key = (method.name, id(system))
    if key not in _kernels:
        import numba
        source = ensemble_source(method.A, method.b, system.Q_pairs, system.pairs, system.D)
        filename = f"<eps_ros ensemble {method.name} p={system.p} #{len(_kernels)}>"
        linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
        namespace = {"np": np, "numba": numba}
        exec(compile(source, filename, "exec"), namespace)  # noqa: S102
        # the system is kept alive with its kernel, so its id() is not reused
        _kernels[key] = (system, numba.njit(parallel=True)(namespace["ensemble"]), source)
    return _kernels[key][1]

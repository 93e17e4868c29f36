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

import hashlib
import importlib.util
import os
import sys
import tempfile

#: Systems up to this many reduced coordinates get a compiled loop (the code grows as p^3).
MAX_P = 12
#: Calls with fewer state-steps (batch size x steps) run on numpy: compiling takes ~2 s,
#: what numpy needs for ~3e6 state-steps of rk8 on a p = 3 system here.
MIN_WORK = 2_000_000
_kernels = {}


def available():
    """Return True when numba can be imported."""
    return importlib.util.find_spec("numba") is not None


def ensemble_source(A, b, Q_pairs, pairs, D, forcing=None):
    """Return the source of ``ensemble(Z, h, steps)``: ``steps`` steps of the tableau (A, b).

    The field is out_a = sum_t Q_pairs[a, t] y_i(t) y_j(t) - sum_c D[a, c] y_c (+ f_a,
    a held force ``forcing``) with (i(t), j(t)) the pairs i <= j, as in
    :class:`EPSSystem`.  Constants are written with ``repr``, so they are exact.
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
            if forcing is not None and forcing[a] != 0.0:
                terms.append(f"{float(forcing[a])!r}")
            lines.append(f"            k{i}_{a} = " + (" + ".join(terms) or "0.0"))
    for q in range(p):
        terms = " + ".join(f"{float(b[j])!r} * k{j}_{q}" for j in range(s) if b[j] != 0.0)
        lines.append(f"            z{q} = z{q} + h * ({terms})")
    lines += [f"        out[r, {q}] = z{q}" for q in range(p)]
    lines.append("    return out")
    return "\n".join(lines) + "\n"


def cache_dir():
    """Return the folder of the generated modules (numba keeps its machine code beside them)."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(root, "eps_ros", "ensembles")


def ensemble_kernel(method):
    """Return the compiled ``ensemble(Z, h, steps)`` of an explicit method, or None.

    None when numba is not installed or the system is too large for straight-line
    code.  The generated source is written once to :func:`cache_dir` under its
    hash and imported from there, so numba caches the machine code on disk: the
    first use of a system compiles (~2 s here), later processes load it (~0.1 s).
    A traceback into it shows the generated line.
    """
    system = method.system
    if system.p > MAX_P or not available():
        return None
    source = ("import numba\nimport numpy as np\n\n\n"
              "@numba.njit(parallel=True, cache=True)\n"
              + ensemble_source(method.A, method.b, system.Q_pairs, system.pairs, system.D,
                              method.forcing))
    key = hashlib.sha256(source.encode()).hexdigest()[:20]
    if key not in _kernels:
        folder = cache_dir()
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError:                      # no home to write to: a temporary folder
            folder = os.path.join(tempfile.gettempdir(), "eps_ros_ensembles")
            os.makedirs(folder, exist_ok=True)
        path = os.path.join(folder, f"ensemble_{key}.py")
        if not os.path.exists(path):
            tmp = f"{path}.{os.getpid()}.tmp"
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(source)
            os.replace(tmp, path)           # atomic: parallel processes never see half a file
        spec = importlib.util.spec_from_file_location(f"eps_ros_ensemble_{key}", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module     # numba's cache finds the module by name
        spec.loader.exec_module(module)
        _kernels[key] = module.ensemble
    return _kernels[key]


#: The compiled path of any Runge-Kutta tableau (made on first use, None without numba).
_path = []


def path_kernel():
    """Return the compiled ``rk_path`` (every state of a run of steps), or None without numba.

    One function for every tableau and system (they are its arguments, not code
    written out), so it is compiled once per machine (~3 s, cached on disk by numba)
    whatever the system: a forecast (:mod:`..forecast`) calls it with a new model at
    every description.
    """
    if not _path:
        if not available():
            _path.append(None)
        else:
            from . import path_kernel as module
            _path.append(module.rk_path)
    return _path[0]

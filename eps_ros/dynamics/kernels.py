"""Code generation for one state of a small system: straight-line Python from tensors.

For p <= 8 a numpy call costs more (2-5 us each here) than the arithmetic it does,
so a single trajectory -- the node's case -- runs on straight-line Python code
generated once per system from the coefficient tensors, the way sympy's
``lambdify`` turns an expression into a function.  The constants are written
with ``repr`` and are therefore exact.  Each kernel is generated beside the numpy
code it mirrors (the field, reaction and energy in :mod:`.eps_system`, each
method's step in its class, the Magnus step in :mod:`.group`); ``test_kernels.py``
checks every kernel against its numpy twin to rounding.

A generated function keeps its source as ``fn.source`` and is registered with
:mod:`linecache`, so a traceback through it shows the generated line.
"""

from __future__ import annotations

import hashlib
import linecache

import numpy as np

#: Forms with more nonzero terms than this run as one numpy product instead of
#: straight-line Python (suslov_son n = 8: the reaction has 28 x 49 terms, ~40 us a
#: call as Python, ~5 us as numpy; a Suslov top's form has a dozen terms).
LARGE_FORM = 300


def compile_kernels(source, *names):
    """Compile ``source`` once and return its functions ``names`` (a tuple).

    The source is entered into :mod:`linecache` under a name made from its hash
    (the same source, the same entry), so tracebacks and ``inspect.getsource``
    show the generated code; each function also carries it as ``source``.
    """
    digest = hashlib.sha1(source.encode()).hexdigest()[:12]
    filename = f"<eps kernel {names[0]} {digest}>"
    # mtime None: linecache.checkcache keeps the entry (there is no file to compare)
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    namespace = {}
    exec(compile(source, filename, "exec"), namespace)  # noqa: S102
    functions = tuple(namespace[name] for name in names)
    for fn in functions:
        fn.source = source
    return functions


def compile_kernel(source, name):
    """Compile ``source`` and return its one function ``name``."""
    return compile_kernels(source, name)[0]


def terms(coefficients, factors):
    """Return the source of sum_k c_k * factor_k over the nonzero c_k ('0.0' if none)."""
    out = [f"{float(c)!r} * {f}" for c, f in zip(coefficients, factors) if c != 0.0]
    return " + ".join(out) or "0.0"


def step_combination(q, coefs):
    """Return the source of z[q] + h * sum_j coefs[j] k_j[q] (zero coefficients left out)."""
    if not np.any(coefs):
        return f"z[{q}]"
    return f"z[{q}] + h * ({terms(coefs, [f'k{j}[{q}]' for j in range(len(coefs))])})"


def linear_map(matrix, name="linear"):
    """Return x -> tuple(matrix @ x) for one vector."""
    cols = [f"x[{j}]" for j in range(matrix.shape[1])]
    rows = ", ".join(terms(row, cols) for row in matrix)
    return compile_kernel(f"def {name}(x):\n    return ({rows},)\n", name)


def quadratic_form(name, Q, D=None, numpy_above=LARGE_FORM, offset=False):
    """Return z -> tuple: out_a = sum_bc Q[a,b,c] z_b z_c - sum_b D[a,b] z_b, for one state.

    Straight-line Python, or one numpy product on the pairs z_b z_c (b <= c) when
    the form has more than ``numpy_above`` nonzero terms (None: never).  With
    ``offset`` the function is (z, b) -> tuple and adds the constant b_a to out_a
    (the forced field: a command held over a step, (1.3) with an external force).
    """
    size = np.count_nonzero(Q) + (0 if D is None else np.count_nonzero(D))
    if numpy_above is not None and size > numpy_above and not offset:
        return _quadratic_numpy(Q, D)
    p = Q.shape[1]
    coefficients = [Q[a].ravel() for a in range(Q.shape[0])]
    factors = [f"z[{b}] * z[{c}]" for b in range(p) for c in range(p)]
    if D is not None:
        coefficients = [np.concatenate([q, -d]) for q, d in zip(coefficients, D)]
        factors += [f"z[{b}]" for b in range(p)]
    rows = [terms(row, factors) for row in coefficients]
    if offset:
        rows = ", ".join(f"{row} + b[{a}]" for a, row in enumerate(rows))
        return compile_kernel(f"def {name}(z, b):\n    return ({rows},)\n", name)
    return compile_kernel(f"def {name}(z):\n    return ({', '.join(rows)},)\n", name)


def _quadratic_numpy(Q, D=None):
    """Return z -> tuple: the form of :func:`quadratic_form` on the products z_b z_c, b <= c."""
    p = Q.shape[1]
    i, j = np.triu_indices(p)
    sym = Q + Q.transpose(0, 2, 1)
    sym[:, np.arange(p), np.arange(p)] *= 0.5
    pairs = np.ascontiguousarray(sym[:, i, j])
    linear = None if D is None or not np.any(D) else np.ascontiguousarray(D)

    def form(z):
        z = np.array(z, dtype=float)
        out = pairs @ (z[i] * z[j])
        if linear is not None:
            out -= linear @ z
        return tuple(out.tolist())
    return form

"""Custom-system files too large for a synchronous steady-motion search (p > 8)."""

import numpy as np
import yaml

from eps_ros.dynamics.lie_algebra import LieAlgebra


def so6_system_file(path, p, seed=6):
    """Write an so(6) custom system (n = 15) with 15 - p random constraints; return its path."""
    rng = np.random.default_rng(seed)
    algebra = LieAlgebra.so(6)
    n = algebra.n
    a = rng.standard_normal((n, n))
    doc = {"name": f"so6_p{p}", "structure_constants": algebra.c.tolist(),
           "inertia": (a @ a.T + 0.5 * np.eye(n)).tolist(),
           "constraints": rng.standard_normal((n - p, n)).tolist()}
    path.write_text(yaml.safe_dump(doc))
    return path


def free_so7_system_file(path):
    """Write the free so(7) body (p = 21: 2^20 homotopy paths) as a custom file; its path."""
    algebra = LieAlgebra.so(7)
    J = np.array([1.0, 1.5, 2.0, 3.0, 4.0, 5.5, 7.0])
    pairs = [(i, j) for i in range(7) for j in range(i + 1, 7)]
    doc = {"name": "free_so7", "basis": algebra.basis.tolist(),
           "inertia": np.diag([J[i] + J[j] for i, j in pairs]).tolist()}
    path.write_text(yaml.safe_dump(doc))
    return path

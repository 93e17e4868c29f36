"""Orthonormal bases of null spaces, by numpy's SVD.

The same rule as ``scipy.linalg.null_space`` (singular values above rcond times the
largest count towards the rank; rcond defaults to eps * max(M, N)).  Not imported
from scipy because ``scipy.linalg`` costs ~0.2 s of import at every start of a node
(measured with ``python -X importtime``), more than the rest of the math layer.
"""

from __future__ import annotations

import numpy as np


def null_space(A, rcond=None):
    """Return an orthonormal basis (columns) of the null space of A (real or complex)."""
    A = np.atleast_2d(A)
    M, N = A.shape
    if M == 0:
        return np.eye(N, dtype=A.dtype)
    _, s, vh = np.linalg.svd(A, full_matrices=True)
    if rcond is None:
        rcond = np.finfo(s.dtype).eps * max(M, N)
    rank = int(np.sum(s > (s.max(initial=0.0) * rcond)))
    return vh[rank:].T.conj()

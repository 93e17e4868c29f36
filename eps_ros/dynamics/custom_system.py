"""A user-defined EPS system read from YAML (``system: custom``).

Format (docs/custom.md)::

    name: my_system            # optional
    labels: [a, b, c]          # optional, one per basis element
    basis: [[[...]], ...]      # n square matrices, or instead:
    structure_constants: ...   # c[i][j][k] = c_ij^k, n x n x n
    inertia: [[...], ...]      # n x n, SPD
    constraints: [[...], ...]  # optional, m x n, full row rank
    dissipation: [[...], ...]  # optional, n x n, PSD (Rayleigh matrix K)

Every check of :class:`LieAlgebra` and :class:`EPSSystem` applies; errors name
the file and the problem.
"""

from __future__ import annotations

import numpy as np

from .bounded_yaml import load_yaml
from .eps_system import EPSSystem
from .errors import ModelError
from .lie_algebra import LieAlgebra

#: Longest system name or label.
MAX_NAME = 64
KEYS = {"name", "labels", "basis", "structure_constants", "inertia", "constraints",
        "dissipation"}


def _array(doc, key, where):
    try:
        a = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ModelError(f"{where}: '{key}' must be nested lists of numbers ({exc})") from None
    return a


def system_from_dict(doc, where="custom system") -> EPSSystem:
    """Return the EPSSystem described by a parsed YAML mapping."""
    if not isinstance(doc, dict):
        raise ModelError(f"{where}: expected a mapping with keys {sorted(KEYS)}")
    unknown = set(doc) - KEYS
    if unknown:
        raise ModelError(f"{where}: unknown keys {sorted(unknown)}; allowed: {sorted(KEYS)}")
    if ("basis" in doc) == ("structure_constants" in doc):
        raise ModelError(f"{where}: give exactly one of 'basis' or 'structure_constants'")
    if "inertia" not in doc:
        raise ModelError(f"{where}: 'inertia' (n x n, symmetric positive definite) is required")
    name = doc.get("name", "custom")
    if not isinstance(name, str) or not 0 < len(name) <= MAX_NAME:
        raise ModelError(f"{where}: 'name' must be a string of 1..{MAX_NAME} characters")
    labels = doc.get("labels")
    if labels is not None and not (isinstance(labels, list) and all(
            isinstance(s, (str, int)) and len(str(s)) <= MAX_NAME for s in labels)):
        raise ModelError(f"{where}: 'labels' must be a list of names (strings of at most "
                         f"{MAX_NAME} characters)")
    try:
        if "basis" in doc:
            algebra = LieAlgebra.from_basis(_array(doc, "basis", where), labels, name=name)
        else:
            algebra = LieAlgebra(_array(doc, "structure_constants", where), labels, name=name)
        constraints = _array(doc, "constraints", where) if doc.get("constraints") else None
        dissipation = _array(doc, "dissipation", where) if doc.get("dissipation") else None
        return EPSSystem(algebra, _array(doc, "inertia", where), constraints, dissipation,
                         name=name)
    except ModelError as exc:
        raise ModelError(f"{where}: {exc}") from None


def load_custom(path) -> EPSSystem:
    """Read (size, nesting and aliases bounded) and validate a custom system file."""
    return system_from_dict(load_yaml(path, "custom.file"), where=f"custom.file {path!r}")

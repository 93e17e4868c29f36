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
import yaml

from .eps_system import EPSSystem
from .errors import ModelError
from .lie_algebra import LieAlgebra

KEYS = {"name", "labels", "basis", "structure_constants", "inertia", "constraints",
        "dissipation"}


def _array(doc, key, where):
    try:
        a = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError) as exc:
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
    name = str(doc.get("name", "custom"))
    labels = doc.get("labels")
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
    """Read and validate a custom system file."""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.safe_load(fh)
    except OSError as exc:
        raise ModelError(f"custom.file {path!r} cannot be read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ModelError(f"custom.file {path!r} is not valid YAML: {exc}") from None
    return system_from_dict(doc, where=f"custom.file {path!r}")

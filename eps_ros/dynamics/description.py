"""The JSON document that describes a system: ``eps-ros analyze --json`` and ``eps/description``."""

from __future__ import annotations

import numpy as np

#: Version of the document's layout; readers (the monitor) refuse others.
SCHEMA = "eps_ros/description/1"


def _eig_pairs(eig):
    order = np.lexsort((-eig.imag, -eig.real))
    return [[float(eig[k].real), float(eig[k].imag)] for k in order]


def steady_motion_entry(line):
    """Return one SLSM as a JSON-ready dict (direction at energy T = 1).

    ``eigenvalues`` are those of (4.6) on the half-line along ``direction``,
    ``eigenvalues_reversed`` on the opposite one; ``stability`` names both halves
    in that order (:func:`steady_motions.half_stability`).
    """
    return {
        "direction": [float(x) for x in line.omega],
        "eigenvalues": _eig_pairs(line.eigenvalues),
        "eigenvalues_reversed": _eig_pairs(line.eigenvalues_reversed),
        "stability": list(line.stability),
        "unstable": line.unstable,
        "stable": line.stable,
        "index": line.index,
        "asymptotically_stable": bool(line.asymptotically_stable),
        "degenerate": bool(line.degenerate),
    }


def describe(simulation, parameters=None):
    """Return the description of a Simulation's system (and its initial condition)."""
    sysm = simulation.system
    steady = simulation.steady
    doc = {
        "schema": SCHEMA,
        "system": simulation.model.name,
        "n": sysm.n,
        "p": sysm.p,
        "labels": list(sysm.labels),
        "structure_constants": sysm.algebra.c.tolist(),
        "inertia": sysm.inertia.tolist(),
        "constraints": sysm.constraints.tolist(),
        "dissipation": sysm.dissipation.tolist(),
        "group": simulation.model.group,
        "initial_omega": [float(x) for x in sysm.full_omega(simulation.z_initial)],
        "energy": float(sysm.energy(simulation.z_initial)),
        "trajectory_start": simulation.trajectory_start,
        "method": simulation.method.name,
        "dt": simulation.dt,
        # fields still being computed: "steady_motions" while the search runs (its
        # list is empty and index_sum null until a later revision brings them)
        "pending": ["steady_motions"] if steady.pending else [],
        "all_steady": steady.all_steady,
        "steady_motions": [steady_motion_entry(line) for line in steady.lines],
        "index_sum": steady.index_sum,
        "euler_characteristic": steady.euler_characteristic,
    }
    if parameters is not None:
        doc["parameters"] = parameters
    return doc

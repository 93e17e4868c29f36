"""The Euler top's three lines of steady motions, their indices and Theorem 3.

The rigid body without constraints (p = 3): rotations about the principal axes.
The extreme axes are centres (index 2 each), the middle one a saddle (index -2):
the sum 2 = chi(S^2), as Theorem 3 says.  Trajectories (polhodes) on one energy
level show the two kinds.
"""

from __future__ import annotations

import numpy as np

from ..dynamics.eps_system import EPSSystem
from ..dynamics.integrators import make_method
from ..dynamics.lie_algebra import LieAlgebra
from ..dynamics.steady_motions import steady_motions
from ..scene import ellipsoid_wireframe
from . import plotting

NAME = "euler_top_lines"
MOMENTS = (1.0, 2.0, 3.0)


def compute(small=False):
    """Find the lines and integrate polhodes on the level T = 1."""
    inertia = np.diag(MOMENTS)
    sysm = EPSSystem(LieAlgebra.so(3), inertia, name="euler_top")
    steady = steady_motions(sysm)
    by_axis = {int(np.argmax(np.abs(s.omega))): s for s in steady.lines}
    axis_error = max(1.0 - abs(s.omega[k]) / np.linalg.norm(s.omega) for k, s in by_axis.items())
    indices = [by_axis[k].index for k in sorted(by_axis)] if len(by_axis) == 3 else []
    ok = indices == [2, -2, 2] and steady.index_sum == steady.euler_characteristic == 2
    rng = np.random.default_rng(3)
    starts = rng.standard_normal((12 if small else 40, 3))
    W = starts / np.sqrt(0.5 * np.einsum("bi,ij,bj->b", starts, inertia, starts))[:, None]
    Z = W @ sysm.N
    method, paths = make_method("rk8", sysm), [Z]
    for _ in range(200):
        Z = method.integrate(Z, 0.05, 1)
        paths.append(Z)
    return {"system": sysm, "steady": steady, "indices": indices,
            "residual": axis_error if ok else float("inf"),
            "omega": np.array(paths) @ sysm.N.T}


def checks(data):
    """Return the lines' distance from the principal axes (inf if an index is wrong)."""
    return [{"claim": "three SLSMs on the principal axes, indices 2, -2, 2, sum chi(S^2) = 2",
             "residual": data["residual"]}]


def draw(data, path):
    """Draw the energy ellipsoid, polhodes and the three lines labelled with their indices."""
    sysm, steady = data["system"], data["steady"]
    fig, (ax,) = plotting.figure(5.6, three_d=(0,))
    for strip in ellipsoid_wireframe(sysm.inertia, 2.0, rings=7, points=60):
        ax.plot(*strip.T, color="0.85", lw=0.5)
    for k in range(data["omega"].shape[1]):
        ax.plot(*data["omega"][:, k].T, color="tab:blue", lw=0.6, alpha=0.7)
    for line in steady.lines:
        for _, segment, stability in plotting.halves(line, 1.3):
            ax.plot(*segment.T, lw=2.5, color=plotting.STABILITY_COLORS[stability])
        tip = 1.45 * line.omega
        ax.text(*tip, f"index {line.index}\n({line.stability[0]})", fontsize=8)
    ax.set(xlabel="ω₁ [rad/s]", ylabel="ω₂ [rad/s]", zlabel="ω₃ [rad/s]",
           title=f"Euler top I = diag{MOMENTS}: three lines, index sum "
                 f"{steady.index_sum} = χ(S²) (Theorem 3); polhodes on T = 1")
    return plotting.save(fig, path)


def strips(data):
    """Return the energy ellipsoid, the polhodes and the six half-lines for a Rerun file."""
    return plotting.omega_strips(data["system"], data["omega"], "polhodes",
                                 data["steady"].lines, 1.3)


def states(data):
    """Return (times, the states of every trajectory at each time) for a Rerun file."""
    return 0.05 * np.arange(len(data["omega"])), data["omega"]

"""Suslov's problem in SO(n), n = 4, 5: the reversal (1.7) in more dimensions.

The body's angular velocity Omega (n x n, antisymmetric) has Omega_ij = 0 for
2 <= i < j <= n, so p = n - 1.  One SLSM: one half asymptotically stable, the
other unstable with n - 2 unstable directions.  Started just off the unstable
half, the motion turns itself around onto the stable one; drawn in the plane of
the line's direction and the largest part perpendicular to it.
"""

from __future__ import annotations

import numpy as np

from ..dynamics import catalog
from ..dynamics.simulation import Simulation
from ..dynamics.steady_motions import steady_motions
from . import plotting

NAME = "suslov_son_reversal"
NS = (4, 5)


def _run(n, small):
    model = catalog.build(catalog.defaults() | {"system": "suslov_son", "suslov_son.n": n})
    sysm = model.system
    line = steady_motions(sysm).lines[0]
    rng = np.random.default_rng(n)
    w0 = -line.omega + 1e-3 * sysm.project(rng.standard_normal(sysm.n))
    sim = Simulation(model, dt=0.05, initial_omega=w0)
    rows = []
    for _ in range(3000 if small else 6000):
        rows.append((sim.t, *sim.omega))
        sim.step(2)
    rows = np.array(rows)
    t, omega = rows[:, 0], rows[:, 1:]
    d = line.omega / np.linalg.norm(line.omega)
    along = omega @ d
    across = np.linalg.norm(omega - along[:, None] * d, axis=1)
    target = np.sqrt(sim.energy) * line.omega
    return {"n": n, "t": t, "along": along, "across": across,
            "unstable": line.unstable_reversed, "stable": line.stable,
            "final_error": float(np.abs(omega[-1] - target).max() / np.linalg.norm(target))}


def compute(small=False):
    """Run n = 4 and n = 5 from just off the unstable half-line."""
    return {"runs": [_run(n, small) for n in NS]}


def checks(data):
    """Return each run's distance from the stable half at the end."""
    return [{"claim": f"n = {r['n']}: omega -> +omega_0 (relative)", "residual": r["final_error"]}
            for r in data["runs"]]


def draw(data, path):
    """Draw the component along the line against time, and the path in (along, across)."""
    fig, (ax, axp) = plotting.figure(4.4, panels=2)
    for r in data["runs"]:
        norm = np.hypot(r["along"], r["across"])
        ax.plot(r["t"], r["along"] / norm, label=f"n = {r['n']} (p = {r['n'] - 1}; "
                f"{r['unstable']} unstable directions on the reversed half)")
        axp.plot(r["along"], r["across"], label=f"n = {r['n']}")
    ax.axhline(1.0, color=plotting.STABILITY_COLORS["asymptotically_stable"], lw=2)
    ax.axhline(-1.0, color=plotting.STABILITY_COLORS["unstable"], lw=2)
    ax.set(xlabel="t [s]", ylabel="cos(angle to the line's direction d)", xlim=(0, 40),
           title="Suslov's problem in SO(n): −ω₀ → +ω₀")
    ax.legend(fontsize=8)
    axp.set(xlabel="ω · d [rad/s]", ylabel="|ω − (ω · d) d| [rad/s]", aspect="equal",
            title="the path around the energy level")
    axp.legend()
    return plotting.save(fig, path)

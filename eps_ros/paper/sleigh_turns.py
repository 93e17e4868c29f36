"""Fig. 3: trajectories of the point O1 of the Chaplygin sleigh for several A.

Started on the unstable straight motion (xi u < 0) with a tiny turning rate, the
sleigh turns itself around onto the stable one (xi u > 0); on the way its axis
turns by pi A, A^2 = 1 + J0 / (m xi^2), whatever the start (Section 2).  Each
trajectory is labelled with its measured total turn.
"""

from __future__ import annotations

import math

import numpy as np

from ..dynamics import catalog
from ..dynamics.simulation import Simulation
from . import plotting
from .systems import sleigh

NAME = "fig3_sleigh_turns"
AS = (1.5, 2.0, 3.0, 5.0)
#: The turning rate the sleigh starts with on its unstable straight motion [rad/s].
START_RATE = 1e-9


def run(A, xi=None, eta=0.0, m=1.0, friction=None):
    """Return times, O1's path and the yaw of a sleigh with A (J0 = m xi^2 (A^2 - 1))."""
    xi = catalog.defaults()["sleigh.xi"] if xi is None else xi
    J0 = m * xi * xi * (A * A - 1.0)
    sim = Simulation(sleigh(J0, xi, eta, m, friction), dt=0.01,
                     initial_omega=[-math.copysign(1.0, xi), 0.0, START_RATE])
    # e-folding time of the turning rate on the unstable line: (J0 + m xi^2) / (m |xi u|)
    tau = (J0 + m * xi * xi) / (m * abs(xi))
    duration = 40.0 * tau       # ~21 e-foldings to leave 1e-9, then the turn and its end
    rows = []
    chunk = 5
    for _ in range(int(duration / (chunk * sim.dt))):
        x, y, yaw = sim.pose.values()
        rows.append((sim.t, x - eta * math.sin(yaw), y + eta * math.cos(yaw), yaw,
                     sim.omega[0]))
        sim.step(chunk)
    t, x, y, yaw, u = np.array(rows).T
    return {"A": A, "t": t, "x": x, "y": y, "yaw": yaw, "u": u, "xi": xi}


def turn_window(yaw, margin=20):
    """Return the slice of samples from 1 % to 99 % of the turn, with a margin either side."""
    done = np.abs(yaw - yaw[0]) / abs(yaw[-1] - yaw[0])
    return slice(max(0, np.searchsorted(done, 1e-2) - margin),
                 min(len(yaw), np.searchsorted(done, 1 - 1e-2) + margin))


def compute(small=False):
    """Run the sleigh for each A of AS."""
    return {"runs": [run(A) for A in AS]}


def checks(data):
    """Return each run's measured total turn against pi A."""
    out = []
    for r in data["runs"]:
        turn = abs(r["yaw"][-1] - r["yaw"][0])
        out.append({"claim": f"A = {r['A']:g}: total turn |Δφ| = π A (relative error)",
                    "residual": float(abs(turn - math.pi * r["A"]) / (math.pi * r["A"])),
                    "turned_around": bool(r["u"][-1] * r["xi"] > 0 > r["u"][0] * r["xi"])})
    return out


def draw(data, path):
    """Draw O1's path through the turn for each A (one panel each), with its total turn."""
    runs = data["runs"]
    fig, axes = plotting.figure(6.4, panels=len(runs), rows=2)
    for ax, r, check in zip(axes, runs, checks(data), strict=True):
        yaw = r["yaw"]
        turn = abs(yaw[-1] - yaw[0])
        window = turn_window(yaw)
        x, y = r["x"][window] - r["x"][window][0], r["y"][window] - r["y"][window][0]
        ax.plot(x, y, lw=1.6)
        ax.plot(x[0], y[0], "o", color=plotting.STABILITY_COLORS["unstable"], ms=5,
                label="unstable straight run")
        ax.plot(x[-1], y[-1], ">", color=plotting.STABILITY_COLORS["asymptotically_stable"],
                ms=6, label="stable straight run")
        ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title=f"A = {r['A']:g}")
        ax.text(0.02, 0.02, f"Δφ = {turn:.6f} rad\nπA = {math.pi * r['A']:.6f}\n"
                f"rel. error {check['residual']:.0e}", transform=ax.transAxes, fontsize=8,
                va="bottom")
    axes[0].legend(loc="upper left", fontsize=7)
    fig.suptitle(f"the point O₁ of the Chaplygin sleigh turning itself around "
                 f"(m = 1 kg, ξ = {runs[0]['xi']:g} m, η = 0, J₀ = mξ²(A² − 1))")
    return plotting.save(fig, path)

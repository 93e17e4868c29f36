"""Fig. 1: the phase portrait of Suslov's problem (1.6) on one energy level.

With the constraint (a, omega) = 0 the motion of omega lies on the ellipse where
the constraint plane cuts the energy ellipsoid T = 1/2 omega.I omega (1.5).  The
steady rotations omega_0 = mu a x Ia (1.8) meet it at two points: one half of the
line is asymptotically stable, the other unstable, and every other motion runs
from the unstable point to the stable one (1.7).  Hundreds of trajectories
started evenly around the ellipse (the batch integrator, one call) pile up at
the stable end: no invariant measure with a summable density can exist.
"""

from __future__ import annotations

import numpy as np

from ..dynamics import catalog
from ..dynamics.integrators import make_method
from ..dynamics.steady_motions import steady_motions
from ..scene import ellipse, ellipsoid_wireframe
from . import plotting

NAME = "fig1_suslov_portrait"


def _angle(L, z):
    """Return the angle of z on the level ellipse z.M.z = 2 (M = L L^T) as a circle angle."""
    u = z @ L
    return np.arctan2(u[..., 1], u[..., 0])


def compute(small=False):
    """Integrate trajectories from evenly spaced points of the T = 1 level."""
    model = catalog.build(catalog.defaults() | {"system": "suslov"})
    sysm = model.system
    line = steady_motions(sysm).lines[0]
    M = sysm.N.T @ sysm.inertia @ sysm.N
    L = np.linalg.cholesky(M)
    count, duration, samples = (60, 40.0, 81) if small else (300, 60.0, 241)
    theta = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False) + np.pi / count
    circle = np.stack([np.cos(theta), np.sin(theta)], axis=1) * np.sqrt(2.0)
    Z = np.linalg.solve(L.T, circle.T).T              # z.M.z = 2: energy 1
    method, dt = make_method("rk8", sysm), 0.05
    times = np.linspace(0.0, duration, samples)
    per = int(round((times[1] - times[0]) / dt))
    path = [Z]
    for _ in times[1:]:
        Z = method.integrate(Z, dt, per)
        path.append(Z)
    z = np.array(path)                                # (samples, count, 2)
    return {"system": sysm, "line": line, "L": L, "times": times, "z": z,
            "omega": z @ sysm.N.T}


def checks(data):
    """Return what Fig. 1 shows, measured: the level, the plane, the pile-up."""
    sysm, line, z = data["system"], data["line"], data["z"]
    omega = data["omega"]
    energy = 0.5 * np.einsum("...i,ij,...j->...", omega, sysm.inertia, omega)
    A = sysm.constraints
    stable = line.z if line.stability[0] == "asymptotically_stable" else -line.z
    L = data["L"]
    final = np.abs(np.angle(np.exp(1j * (_angle(L, z[-1]) - _angle(L, stable)))))
    return [
        {"claim": "the trajectories stay on the energy level T = 1 (1.5)",
         "residual": float(np.abs(energy - 1.0).max())},
        {"claim": "and on the constraint plane (a, omega) = 0 (1.6)",
         "residual": float(np.abs(omega @ A.T).max() / np.abs(omega).max())},
        {"claim": "every trajectory ends near the stable half-line (1.7): largest angle [rad]",
         "residual": float(final.max())},
    ]


def draw(data, path):
    """Draw omega-space in 3D and the angle on the level ellipse against time."""
    sysm, line, z, times, L = data["system"], data["line"], data["z"], data["times"], data["L"]
    fig, (ax3, ax2, axd) = plotting.figure(5.0, panels=3, three_d=(0,), widths=(1.25, 1, 1))
    for strip in ellipsoid_wireframe(sysm.inertia, 2.0, rings=7, points=60):
        ax3.plot(*strip.T, color="0.82", lw=0.5)
    M = sysm.N.T @ sysm.inertia @ sysm.N
    ring = ellipse(M, 2.0, sysm.N)
    ax3.plot(*ring.T, color="k", lw=1.2, label="T = 1 and (a, ω) = 0")
    for side, segment, stability in plotting.halves(line, 1.35):
        ax3.plot(*segment.T, lw=2.5, color=plotting.STABILITY_COLORS[stability],
                 label=f"half-line {'+' if side == 'plus' else '−'}: "
                       f"{stability.replace('_', ' ')}")
    omega = data["omega"]
    for k in range(0, omega.shape[1], max(1, omega.shape[1] // 24)):
        ax3.plot(*omega[:: 4, k].T, ".", color="tab:blue", ms=1.5, alpha=0.5)
    ax3.set(xlabel="ω₁ [rad/s]", ylabel="ω₂ [rad/s]", zlabel="ω₃",
            title="ω-space: T = 1 ∩ (a, ω) = 0")
    ax3.legend(loc="upper left", fontsize=7)
    ax3.set_box_aspect(None, zoom=0.8)
    stable = line.z if line.stability[0] == "asymptotically_stable" else -line.z
    ref = _angle(L, stable)
    rel = np.unwrap(_angle(L, z) - ref, axis=0)
    rel = (rel + np.pi) % (2 * np.pi) - np.pi
    ax2.plot(times, rel, color="tab:blue", lw=0.4, alpha=0.5)
    ax2.axhline(0.0, color=plotting.STABILITY_COLORS["asymptotically_stable"], lw=2,
                label="stable half-line")
    for level in (-np.pi, np.pi):
        ax2.axhline(level, color=plotting.STABILITY_COLORS["unstable"], lw=2,
                    label="unstable half-line" if level > 0 else None)
    ax2.set(xlabel="t [s]", ylabel="angle from the stable point [rad]",
            title=f"{z.shape[1]} trajectories on the ellipse (rk8 batch)", ylim=(-3.3, 3.3))
    ax2.legend(loc="upper right")
    bins = np.linspace(-np.pi, np.pi, 38)      # a bin centred on the stable point
    for t_show in (0.0, times[-1] * 0.1, times[-1] * 0.3, times[-1]):
        k = int(np.argmin(np.abs(times - t_show)))
        axd.hist(rel[k], bins=bins, histtype="step", lw=1.4, label=f"t = {times[k]:.0f} s")
    axd.set(xlabel="angle from the stable point [rad]", ylabel="trajectories per bin",
            title="the flow piles up at the stable end")
    axd.legend()
    return plotting.save(fig, path)


def strips(data):
    """Return Fig. 1's 3D content for a Rerun file: level set, half-lines, trajectories."""
    sysm, line = data["system"], data["line"]
    M = sysm.N.T @ sysm.inertia @ sysm.N
    out = plotting.omega_strips(sysm, data["omega"], "trajectories", [line], 1.35)
    out["omega/level_ellipse"] = ([ellipse(M, 2.0, sysm.N)], (20, 20, 20))
    return out


def states(data):
    """Return (times, the states of every trajectory at each time) for a Rerun file."""
    return data["times"], data["omega"]

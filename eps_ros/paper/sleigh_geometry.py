"""Fig. 2: the Chaplygin sleigh as Section 2 describes it, from the catalog's parameters.

The moving frame O xi eta has its origin O at the blade's contact point and its
xi axis along the blade (the constraint v = 0, eq. 2.2); the centre of mass G is
at (xi, eta); O1 is where the line through G parallel to the blade meets the
perpendicular to it through O, i.e. (0, eta) (the Proposition of Section 2).
The pose is (x, y, phi) of O on the plane (2.5_12).
"""

from __future__ import annotations

import numpy as np

from ..dynamics import catalog
from ..scene import planar, sleigh_outline
from . import plotting

NAME = "fig2_sleigh_geometry"
#: eta is 0 by default (then O1 = O); the figure moves G off the blade's line to show O1.
ETA = 0.15
POSE = (0.6, 0.35, 0.5)        # x, y [m] and phi [rad] of the drawn pose


def compute(small=False):
    """Return the catalog's sleigh (default m, J0, xi; eta = ETA) and its geometry."""
    params = catalog.defaults() | {"system": "chaplygin_sleigh", "sleigh.eta": ETA}
    model = catalog.build(params)
    inertia = model.system.inertia
    m = inertia[0, 0]
    # (2.3): T = m/2 ((u - omega eta)^2 + (v + omega xi)^2) + J0 omega^2 / 2
    xi, eta = inertia[1, 2] / m, -inertia[0, 2] / m
    return {"params": params, "m": m, "xi": xi, "eta": eta,
            "J0": inertia[2, 2] - m * (xi**2 + eta**2), "O1": np.array([0.0, eta]),
            "constraints": model.system.constraints}


def checks(data):
    """Return the geometry read back from the model's inertia and constraint."""
    p = data["params"]
    return [
        {"claim": "G = (xi, eta) and J0 recovered from the kinetic energy (2.3) of the model",
         "residual": float(max(abs(data["xi"] - p["sleigh.xi"]),
                               abs(data["eta"] - p["sleigh.eta"]),
                               abs(data["J0"] - p["sleigh.inertia"])))},
        {"claim": "the constraint is v = 0 (2.2): the blade is the xi axis",
         "residual": float(np.abs(data["constraints"] - [[0.0, 1.0, 0.0]]).max())},
    ]


def draw(data, path):
    """Draw the sleigh in its own frame and at a pose on the plane."""
    xi, eta = data["xi"], data["eta"]
    hull, blade = sleigh_outline(xi, eta)
    fig, (ax, axw) = plotting.figure(4.4, panels=2)
    ax.fill(*hull.T, color="#d9e6f2", edgecolor="#4a6a8a", label="body")
    ax.plot(*blade.T, color="k", lw=4, solid_capstyle="butt", label="blade (v = 0)")
    arrow = dict(width=0.004, head_width=0.03, length_includes_head=True)
    ax.arrow(0, 0, 0.45, 0, color="tab:blue", **arrow)
    ax.arrow(0, 0, 0, 0.35, color="tab:blue", **arrow)
    ax.text(0.47, -0.04, "ξ", color="tab:blue", fontsize=13)
    ax.text(-0.05, 0.37, "η", color="tab:blue", fontsize=13)
    ax.plot([0, xi], [eta, eta], "--", color="0.4", lw=1)
    ax.plot([0, 0], [0, eta], ":", color="0.4", lw=1)
    ax.plot(0, 0, "ko")
    ax.text(0.015, -0.06, "O (contact point)")
    ax.plot(xi, eta, "o", color="tab:red", ms=8, label=f"G = (ξ, η) = ({xi:g}, {eta:g}) m")
    ax.text(xi + 0.02, eta + 0.02, "G")
    ax.plot(*data["O1"], "s", color="tab:purple", ms=7, label="O₁ = (0, η)")
    ax.text(-0.09, eta + 0.02, "O₁")
    ax.set(aspect="equal", xlabel="ξ [m] (body frame)", ylabel="η [m]",
           title=f"the sleigh's frame: m = {data['m']:g} kg, J₀ = {data['J0']:g} kg m²")
    ax.set_ylim(-0.16, 0.5)
    ax.legend(loc="upper right", fontsize=8)
    x, y, phi = POSE
    axw.fill(*planar(hull, x, y, phi).T, color="#d9e6f2", edgecolor="#4a6a8a")
    axw.plot(*planar(blade, x, y, phi).T, color="k", lw=4, solid_capstyle="butt")
    g = planar([[xi, eta]], x, y, phi)[0]
    axw.plot(*g, "o", color="tab:red", ms=8)
    axw.plot(x, y, "ko")
    axw.arrow(x, y, 0.4 * np.cos(phi), 0.4 * np.sin(phi), color="tab:blue", **arrow)
    axw.plot([x, x + 0.5], [y, y], ":", color="0.4")
    t = np.linspace(0, phi, 20)
    axw.plot(x + 0.3 * np.cos(t), y + 0.3 * np.sin(t), color="0.3", lw=1)
    axw.text(x + 0.32, y + 0.06, "φ", fontsize=13)
    axw.text(x - 0.12, y - 0.08, "O = (x, y)")
    axw.set(aspect="equal", xlabel="x [m] (plane)", ylabel="y [m]", xlim=(0.1, 1.3),
            ylim=(0.0, 1.0), title="on the plane: the pose (x, y, φ) of O (2.5₁₂)")
    return plotting.save(fig, path)

"""Section 3's limit: the friction sleigh becomes the Chaplygin sleigh as k grows.

No figure in the paper.  Without the constraint v = 0 the lateral velocity is damped, dT/dt = -k v^2
(eq. 3.1); started like Fig. 3 (A = 2) the sleigh turns around too, and its total
turn tends to pi A as k -> infinity.
"""

from __future__ import annotations

import math

import numpy as np

from . import plotting
from .sleigh_turns import run, turn_window

NAME = "friction_limit"
A = 2.0
KS = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0)


def compute(small=False):
    """Run the friction sleigh for each k and the Chaplygin sleigh."""
    ks = KS[::2] + (KS[-1],) if small else KS
    runs = [run(A, friction=k) for k in ks]
    chaplygin = run(A)
    turns = [abs(r["yaw"][-1] - r["yaw"][0]) for r in runs]
    limit = abs(chaplygin["yaw"][-1] - chaplygin["yaw"][0])
    return {"ks": ks, "runs": runs, "chaplygin": chaplygin, "turns": turns,
            "turn_error": [abs(t - math.pi * A) / (math.pi * A) for t in turns],
            "from_chaplygin": [abs(t - limit) / limit for t in turns]}


def checks(data):
    """Return the turn's distance from the Chaplygin sleigh's at the largest k, and its trend."""
    err = data["from_chaplygin"]
    return [{"claim": f"k = {data['ks'][-1]:g}: |Δφ(k) − Δφ(∞)| / Δφ(∞)", "residual": err[-1],
             "shrinks_with_k": bool(all(b < a for a, b in zip(err, err[1:])))}]


def draw(data, path):
    """Draw the paths of O for each k beside the Chaplygin sleigh's, and the turn against k."""
    fig, (axp, ax, axk) = plotting.figure(4.6, panels=3)
    for r, k in zip(data["runs"] + [data["chaplygin"]], data["ks"] + (None,), strict=True):
        window = turn_window(r["yaw"])
        axp.plot(r["x"][window] - r["x"][window][0], r["y"][window] - r["y"][window][0],
                 "k--" if k is None else "-", lw=1.6 if k is None else 1.0)
    axp.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title="the point O through the turn")
    for r, k in zip(data["runs"], data["ks"], strict=True):
        ax.plot(r["t"], np.abs(r["yaw"] - r["yaw"][0]), lw=1.0, label=f"k = {k:g} kg/s")
    c = data["chaplygin"]
    ax.plot(c["t"], np.abs(c["yaw"] - c["yaw"][0]), "k--", lw=1.6, label="Chaplygin (k = ∞)")
    ax.axhline(math.pi * A, color="0.5", lw=0.8)
    ax.text(0, math.pi * A + 0.1, "πA", color="0.3")
    ax.set(xlabel="t [s]", ylabel="turn |φ(t) − φ(0)| [rad]",
           title=f"the turn against time (A = {A:g})")
    ax.legend(fontsize=7)
    axk.loglog(data["ks"], data["from_chaplygin"], "o-", label="|Δφ(k) − Δφ(∞)| / Δφ(∞)")
    axk.loglog(data["ks"], data["turn_error"], "s--", label="|Δφ(k) − πA| / πA")
    axk.set(xlabel="friction k [kg/s]", ylabel="relative difference",
            title="total turn → the Chaplygin sleigh's")
    axk.legend(fontsize=8)
    return plotting.save(fig, path)

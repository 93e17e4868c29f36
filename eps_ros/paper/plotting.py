"""The one plotting layer of the figures: matplotlib, one style, PNGs at README width.

matplotlib (the ``figures`` extra) is imported here only, without a display
(Agg), so the figures are made the same way on a laptop and in CI.
"""

from __future__ import annotations

import os

import numpy as np

from ..scene import ellipsoid_wireframe

#: Colours of a half-line's stability, as in the Rerun recordings.
STABILITY_COLORS = {"asymptotically_stable": "#3cc86e", "stable": "#5096ff",
                    "neutral": "#969696", "unstable": "#eb463c"}


def rgb(stability):
    """Return a stability's colour as (r, g, b) in 0..255 (for Rerun files)."""
    code = STABILITY_COLORS[stability].lstrip("#")
    return tuple(int(code[k:k + 2], 16) for k in (0, 2, 4))


#: Figure width [in] at DPI: 1000 px, shown at README width (~800 px) without blur.
WIDTH, DPI = 10.0, 100


def pyplot():
    """Return matplotlib.pyplot set up for files (Agg) in the figures' style."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10,
                         "legend.fontsize": 9, "figure.dpi": DPI, "savefig.dpi": DPI,
                         "axes.grid": True, "grid.alpha": 0.3})
    return plt


def figure(height, panels=1, three_d=(), widths=None, rows=1):
    """Return (figure, axes list) of ``panels`` in ``rows`` rows; indices in ``three_d`` are 3D.

    ``widths``: relative panel widths of a row (default equal).
    """
    plt = pyplot()
    fig = plt.figure(figsize=(WIDTH, height), layout="constrained")
    cols = -(-panels // rows)
    grid = fig.add_gridspec(rows, cols, width_ratios=widths)
    axes = [fig.add_subplot(grid[k // cols, k % cols], projection="3d" if k in three_d
                            else None) for k in range(panels)]
    return fig, axes


def save(fig, path):
    """Write the figure as PNG and close it; return the path."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path)
    pyplot().close(fig)
    return path


def halves(line, length):
    """Yield (``plus``/``minus``, segment (2, 3) from 0 to length x +-omega, stability)."""
    for sign, stability in ((1.0, line.stability[0]), (-1.0, line.stability[1])):
        yield ("plus" if sign > 0 else "minus",
               np.stack([np.zeros(3), length * sign * line.omega]), stability)


def omega_strips(system, trajectories, name, lines, length):
    """Return a Rerun file's strips: the T = 1 ellipsoid, trajectories, every half-line."""
    out = {"omega/energy_ellipsoid": (ellipsoid_wireframe(system.inertia, 2.0), (200, 200, 200)),
           f"omega/{name}": (list(np.asarray(trajectories).transpose(1, 0, 2)), (40, 110, 190))}
    for k, line in enumerate(lines):
        for side, segment, stability in halves(line, length):
            out[f"omega/line_{k}_{side}"] = ([segment], rgb(stability))
    return out

"""The paper's figures, regenerated from the engine (``make figures``).

One module per figure; each has ``compute(small)`` (the numbers, from the
dynamics layer only), ``draw(data, path)`` (through :mod:`.plotting`, the one
place matplotlib is set up) and ``checks(data)`` (what the figure claims, as
measured residuals).  ``python -m eps_ros.paper`` writes them all.
"""

from . import (  # noqa: E402
               euler_top_lines,
               friction_limit,
               sleigh_geometry,
               sleigh_turns,
               suslov_portrait,
               suslov_son_reversal,
)

#: Every figure module: the paper's Fig. 1-3, then what the paper states without a figure.
FIGURES = (suslov_portrait, sleigh_geometry, sleigh_turns, friction_limit, euler_top_lines,
           suslov_son_reversal)

"""A figure's 3D content as a Rerun recording (``python -m eps_ros.paper --rrd DIR``).

For the figures a reader would rather turn in 3D (Fig. 1's omega-space, the Euler
top's lines): every curve as a static line strip, coloured as in the PNG, and the
states of all trajectories as points on a timeline ``t`` (scrub it to watch the
flow), in a file ``rerun FILE`` opens.
"""

from __future__ import annotations

import numpy as np
import rerun as rr


def save(path, name, strips, times, states):
    """Write a figure's 3D content to ``path``.

    ``strips``: {entity path: (list of (k, 3) arrays, (r, g, b))}; ``times`` (T,) [s]
    and ``states`` (T, B, 3): the points of every trajectory at each time.
    """
    stream = rr.RecordingStream(application_id="eps_ros_paper", recording_id=name)
    stream.save(path)
    stream.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for entity, (lines, color) in strips.items():
        stream.log(entity, rr.LineStrips3D(lines, colors=[color], radii=[0.004]), static=True)
    states = np.asarray(states, dtype=float)
    stream.log("omega/states", rr.Points3D.from_fields(radii=0.015, colors=[(255, 170, 40)]),
               static=True)
    stream.send_columns("omega/states", indexes=[rr.TimeColumn("t", duration=times)],
                        columns=rr.Points3D.columns(positions=states.reshape(-1, 3))
                        .partition([states.shape[1]] * states.shape[0]))
    stream.flush(timeout_sec=10.0)
    stream.disconnect()
    return path

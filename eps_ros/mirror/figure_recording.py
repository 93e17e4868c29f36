"""A figure's 3D content as a Rerun recording (``python -m eps_ros.paper --rrd DIR``).

For the figures a reader would rather turn in 3D (Fig. 1's omega-space, the Euler
top's lines): every curve as a static line strip, coloured as in the PNG, in a file
``rerun FILE`` opens.
"""

from __future__ import annotations

import rerun as rr


def save(path, name, strips):
    """Write ``strips`` ({entity path: (list of (k, 3) arrays, (r, g, b))}) to ``path``."""
    stream = rr.RecordingStream(application_id="eps_ros_paper", recording_id=name)
    stream.save(path)
    stream.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for entity, (lines, color) in strips.items():
        stream.log(entity, rr.LineStrips3D(lines, colors=[color]), static=True)
    stream.flush(blocking=True)
    stream.disconnect()
    return path

"""Recordings of a motion, read without ROS: rosbag2 bags, phyphox exports, plain CSV.

Every reader turns its file into one stream of ``(kind, t, value)`` items in time
order, on the recording's own clock (a bag's header stamps, a CSV's time column):

- ``("state", t, omega)``: the n components of omega in the system's label order;
- ``("pose", t, pose)``: where the recording has one (E(2) yaw, SO(3) quaternion x, y, z, w;
  or a function returning it, or None when it is not finite: decoded only if needed);
- ``("description", t, doc)``: an eps/description document recorded with a simulator run;
- ``("segment", t, None)``: a new part starts (a phyphox START after a PAUSE): the
  motion before it is not continuous with the motion after.

:func:`open_recording` picks the reader from the path.  A reader that finds a
problem raises :class:`RecordingError` with one sentence naming the file, the place
and what is allowed; :mod:`eps_ros.recordings.watch` reports no event of a recording
that ends that way.
"""

from __future__ import annotations

import os

from ..dynamics.errors import ModelError


class RecordingError(ModelError):
    """A recording that cannot be read as a motion (what is wrong, where, what is allowed)."""


def open_recording(path, labels=None, group=None, topic=None, clock="auto"):
    """Return the reader of the recording at ``path``.

    Parameters
    ----------
    path : str
        A rosbag2 bag (its folder, or its ``.db3`` / ``.mcap`` file), a ROS 1 ``.bag``, a
        phyphox export
        (its folder or its ``Raw Data.csv``), or a plain CSV file (time, then omega).
    labels : sequence of str, optional
        The system's coordinate labels, when known (from a params file): a CSV or a
        sensor topic must give that many components.
    group : str, optional
        The system's group (``so3``, ``se2``, ...): how a sensor's twist maps onto omega.
    topic : str, optional
        The bag topic to read (default: ``eps/state`` of a simulator run, else the one
        topic of a supported type that holds messages).
    clock : str
        A bag's clock: ``header`` stamps, ``receive`` times, or ``auto`` (the header
        stamps where they advance; :mod:`.bag`).

    """
    from .bag import BagRecording, is_bag
    from .csv_log import CsvRecording
    from .phyphox import PhyphoxRecording, is_phyphox
    if not os.path.exists(path):
        raise RecordingError(f"{path}: no such file or folder")
    _refuse_irregular(path)
    if is_bag(path):
        return BagRecording(path, labels, topic, group, clock)
    if topic is not None:
        raise RecordingError(f"{path}: --topic applies to a bag; this is not one")
    if clock != "auto":
        raise RecordingError(f"{path}: --time applies to a bag; this is not one (its times "
                             "are its own time column)")
    if is_phyphox(path):
        return PhyphoxRecording(path, labels)
    if os.path.isdir(path):
        raise RecordingError(f"{path}: a folder that is neither a rosbag2 bag (metadata.yaml) "
                             "nor a phyphox export (Raw Data.csv)")
    return CsvRecording(path, labels)


def _refuse_irregular(path):
    """Refuse a recording that is, or holds, a file that is not regular (before opening it).

    Opening a FIFO waits for a writer and a device never ends: the path itself, and in
    a folder (a bag, a phyphox export) every file, must be a regular file.
    """
    from ..dynamics.bounded_yaml import irregular
    names = [path] if not os.path.isdir(path) else [
        os.path.join(folder, name) for folder, _, files in os.walk(path) for name in files]
    for name in names:
        kind = irregular(os.stat(name).st_mode)
        if kind is not None:
            raise RecordingError(f"{name}: is {kind}; a recording is read from regular files "
                                 "only")

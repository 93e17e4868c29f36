"""States waiting to go to a reversal detector as one block, each with its pose.

A stream brings a state and then (a recording, eps/odom) the pose of the same stamp,
or no pose at all (a gyroscope).  :class:`StateQueue` keeps them in arrival order
and gives them to :meth:`ReversalDetector.observe_states` in runs: the states with
a pose as one block with their poses, the states without one as another, so the
detector sees what one ``observe_state`` (and ``observe_pose``) per state would
show it.  The offline monitor (``eps_ros.recordings.watch``) and the live
monitor's sensor input (the ``eps_monitor`` node) both queue their states here.
"""

from __future__ import annotations

#: The pose of a state whose pose has not come (yet).
NO_POSE = object()


class StateQueue:
    """States (t, omega, pose or :data:`NO_POSE`) in arrival order, fed in runs."""

    def __init__(self):
        self.rows = []

    def __len__(self):
        """Return how many states wait."""
        return len(self.rows)

    def add(self, t, omega, pose=NO_POSE):
        """Queue a state at sim time t (its pose, if it is known already)."""
        self.rows.append([t, omega, pose])

    def pose_of_last(self, t, pose):
        """Give the last state its pose if it has stamp t and none yet; return whether it did."""
        rows = self.rows
        if rows and rows[-1][0] == t and rows[-1][2] is NO_POSE:
            rows[-1][2] = pose
            return True
        return False

    def feed(self, detector, release=False):
        """Give every queued state to ``detector`` (in runs with or without poses); return events.

        ``release``: the states without a pose have none to come (a sensor without an
        attitude), so an arrival among them is complete without one
        (:meth:`ReversalDetector.release` after their run).
        """
        events, rows, self.rows = [], self.rows, []
        start = 0
        while start < len(rows):
            posed = rows[start][2] is not NO_POSE
            end = start
            while end < len(rows) and (rows[end][2] is not NO_POSE) == posed:
                end += 1
            run = rows[start:end]
            events += detector.observe_states([row[0] for row in run], [row[1] for row in run],
                                              [row[2] for row in run] if posed else None)
            if release and not posed:
                events += detector.release()
            start = end
        return events

"""Sim time as the integer stamps ROS messages and the Rerun timeline carry.

One conversion for both, so a recording's ``sim_time`` equals the published
``header.stamp`` to the nanosecond.
"""

from __future__ import annotations

import math

NANO = 1_000_000_000


def split(t):
    """Return sim time ``t`` [s] as (sec, nanosec), nanosec rounded to the nearest."""
    sec = math.floor(t)
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= NANO:
        sec, nanosec = sec + 1, nanosec - NANO
    return int(sec), nanosec


def nanoseconds(t):
    """Return sim time ``t`` [s] as integer nanoseconds, equal to its ROS stamp."""
    sec, nanosec = split(t)
    return sec * NANO + nanosec


def seconds(stamp):
    """Return a builtin_interfaces/Time (``sec``, ``nanosec``) as float seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def sim_time(msg):
    """Return the sim time a stamped message carries (its ``header.stamp``) in seconds."""
    return seconds(msg.header.stamp)

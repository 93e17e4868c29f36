"""Real-time pacing: how many integration steps a tick owes, without a death spiral.

Sim time follows wall time x real_time_factor from an anchor.  A tick that
finds more steps due than ``catch_up`` ticks' worth integrates only that many,
counts an overrun and moves the anchor, so a slow machine runs slower than
real time instead of falling ever further behind.
"""

from __future__ import annotations

import math

#: How many ticks' worth of steps one late tick may integrate.
CATCH_UP_TICKS = 4


class Pacer:
    """Owe steps of ``dt`` so that sim time tracks wall time x ``real_time_factor``."""

    def __init__(self, dt, real_time_factor, tick_period):
        self.dt = float(dt)
        self.real_time_factor = float(real_time_factor)
        self.tick_period = float(tick_period)
        self.overruns = 0
        self.lost_sim_time = 0.0
        self._wall0 = None
        self._steps_done = 0

    @property
    def max_steps(self):
        """Most steps one tick may integrate."""
        nominal = self.real_time_factor * self.tick_period / self.dt
        return max(1, math.ceil(CATCH_UP_TICKS * nominal))

    def anchor(self, wall):
        """Restart the schedule at ``wall`` (after a pause, a change of dt or rate)."""
        self._wall0 = float(wall)
        self._steps_done = 0

    def due(self, wall):
        """Return the number of steps to integrate now, and record them as done."""
        if self._wall0 is None:
            self.anchor(wall)
        owed = (wall - self._wall0) * self.real_time_factor / self.dt
        # the tiny slack keeps exact multiples of dt from rounding one step short
        n = math.floor(owed + 1e-9) - self._steps_done
        if n > self.max_steps:
            self.overruns += 1
            self.lost_sim_time += (n - self.max_steps) * self.dt
            n = self.max_steps
            self.anchor(wall)
            return n
        n = max(n, 0)
        self._steps_done += n
        return n

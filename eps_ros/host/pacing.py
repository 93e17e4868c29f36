"""Real-time pacing: the sim time a tick should show, without a death spiral.

Sim time follows wall time x real_time_factor from an anchor.  A tick that
finds itself more than ``CATCH_UP_TICKS`` ticks' worth of sim time behind goes
only that far, counts an overrun and moves the anchor, so a slow machine runs
slower than real time instead of falling ever further behind.
"""

from __future__ import annotations

import time

#: How many ticks' worth of sim time one late tick may integrate.
CATCH_UP_TICKS = 4
#: A loop further behind its schedule than this drops the missed ticks [s].
MAX_LAG = 0.1
#: Longest wait for executor work, so a new rate or a signal is seen within it [s].
MAX_WAIT = 0.1


class Pacer:
    """Map wall time to sim time at ``real_time_factor``, with bounded catch-up."""

    def __init__(self, real_time_factor, tick_period):
        self.real_time_factor = float(real_time_factor)
        self.tick_period = float(tick_period)
        self.overruns = 0
        self.lost_sim_time = 0.0
        self._wall0 = self._sim0 = None

    def anchor(self, wall, sim_time):
        """Restart the schedule: sim time ``sim_time`` at wall time ``wall``."""
        self._wall0, self._sim0 = float(wall), float(sim_time)

    def target(self, wall, sim_time):
        """Return the sim time to show at ``wall``, given the sim time shown now."""
        if self._wall0 is None:
            self.anchor(wall, sim_time)
        t = self._sim0 + (wall - self._wall0) * self.real_time_factor
        limit = sim_time + CATCH_UP_TICKS * self.tick_period * self.real_time_factor
        if t > limit:
            self.overruns += 1
            self.lost_sim_time += t - limit
            self.anchor(wall, limit)
            return limit
        return max(t, sim_time)

    def fell_behind(self, wall, target, shown):
        """Count a tick whose integration stopped at ``shown`` short of ``target`` (out of time)."""
        self.overruns += 1
        self.lost_sim_time += target - shown
        self.anchor(wall, shown)


def spin_at_rate(spin_once, tick, period, stopped):
    """Call ``tick(deadline)`` every ``period()`` seconds, serving ``spin_once(timeout)`` between.

    A deadline loop instead of a ROS timer: rclpy's timer skips a period whenever
    a callback runs late, which loses ~10% of the ticks at 1 kHz here; this loop
    runs the missed ticks back to back (up to MAX_LAG behind), each with its own
    deadline, so every tick's sim time is on the schedule; between late ticks the
    executor is still served, so an overloaded node keeps answering.  The next
    deadline is the last one plus ``period()`` read afresh on every turn, so a
    rate change takes effect at once (from 0.1 Hz back to 1 kHz included).
    """
    last = time.monotonic() - period()
    while not stopped():
        now = time.monotonic()
        deadline = last + period()
        if now >= deadline:
            tick(deadline)
            last = deadline
            after = time.monotonic()
            if after - (last + period()) > MAX_LAG:
                last = after - period()
            if after >= last + period():
                # behind schedule: still serve services, parameters and timers
                spin_once(0.0)
        else:
            spin_once(min(deadline - now, MAX_WAIT))

"""Real-time pacing: sim time = wall time x factor, bounded catch-up, overruns counted."""

import pytest

from eps_ros.host.pacing import CATCH_UP_TICKS, Pacer


@pytest.mark.parametrize("factor", [0.5, 1.0, 7.0])
def test_sim_time_is_wall_time_times_the_factor(factor):
    pacer = Pacer(factor, tick_period=0.01)
    t = 0.0
    for k in range(1000):
        t = pacer.target(100.0 + 0.01 * k, t)
    assert t == pytest.approx(9.99 * factor, rel=1e-12)
    assert pacer.overruns == 0


def test_a_stall_is_caught_up_only_a_bounded_amount_and_counted():
    pacer = Pacer(2.0, tick_period=0.01)
    t = pacer.target(0.0, 0.0)
    t = pacer.target(1.0, t)                     # one second late: owes 2 s of sim time
    assert t == pytest.approx(CATCH_UP_TICKS * 0.01 * 2.0)
    assert pacer.overruns == 1
    assert pacer.lost_sim_time == pytest.approx(2.0 - t)
    # the schedule restarts from there: no spiral of ever larger debts
    t2 = pacer.target(1.01, t)
    assert t2 == pytest.approx(t + 0.02) and pacer.overruns == 1


def test_sim_time_never_goes_back():
    pacer = Pacer(1.0, tick_period=0.01)
    pacer.anchor(10.0, 5.0)
    assert pacer.target(9.0, 5.0) == 5.0

"""eps/step, eps/measurement and the noise parameters through DDS, once (the logic is
test_test_bench.py on the host): two runs of the node with one seed publish the same
states, bit for bit.

Real simulator processes; the probe pauses each, gives one command (held by the
zero-order hold with effort.timeout = 0, its arrival seen on /diagnostics before the
steps), and calls eps/step; each answer comes after its state is published.
"""

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from eps_ros.host.stamps import seconds, sim_time

STEPS = 12


def lockstep_run(start_simulator, probe, seed):
    """Return (states, measurements, answers, clock stamps) of STEPS eps/step calls."""
    sim = start_simulator(params={
        "system": "euler_top", "noise.process": 0.2, "noise.measurement": 0.01,
        "noise.seed": seed, "effort.timeout": 0.0, "step.count": 3})
    sim.description(probe)
    states = probe.listen(JointState, sim.topic("eps/state"))
    measured = probe.listen(JointState, sim.topic("eps/measurement"))
    clock = probe.listen(Clock, "/clock")
    diagnostics = probe.listen(DiagnosticArray, "/diagnostics")
    assert probe.call(SetBool, sim.topic("eps/pause"), SetBool.Request(data=True)).success
    assert probe.call(Trigger, sim.topic("eps/reset")).success     # the same start each run
    effort = probe.node.create_publisher(JointState, sim.topic("eps/effort"), 10)
    probe.spin_until(lambda: effort.get_subscription_count() > 0, what="eps/effort matched")
    effort.publish(JointState(name=["wx", "wz"], effort=[0.2, -0.1]))
    probe.spin_until(lambda: any(v["effort_commands"] == "1" for _, v in
                                 sim.statuses(diagnostics)), timeout=30,
                     what="the command taken")
    # each stream counted from its own start: eps/measurement is sent only once it has a
    # subscriber, so it may have matched later and hold fewer of the states before
    answers, first, first_measured = [], len(states), len(measured)
    for _ in range(STEPS):
        answer = probe.call(Trigger, sim.topic("eps/step"))
        assert answer.success, answer.message
        answers.append(answer.message)
    probe.spin_until(lambda: len(states) >= first + STEPS and
                     len(measured) >= first_measured + STEPS, what="the stepped states")
    steps = states.messages()[-STEPS:]
    sensed = measured.messages()[-STEPS:]
    ticks = [seconds(m.clock) for m in clock.messages()]
    sim.stop()
    return steps, sensed, answers, ticks


def test_eps_step_publishes_each_stepped_state_and_two_seeded_runs_are_the_same(
        start_simulator, probe):
    steps, sensed, answers, ticks = lockstep_run(start_simulator, probe, seed=77)
    times = [sim_time(m) for m in steps]
    dt3 = 3 * 0.01
    for k, (t, answer) in enumerate(zip(times, answers)):
        assert answer.startswith("stepped 3 x dt = 0.01 s to t = ")
        assert float(answer.rsplit(" ", 1)[1]) == pytest.approx(t, abs=1e-9)   # its sim time
        if k:
            assert abs(t - times[k - 1] - dt3) < 1e-9                 # 3 steps each, exactly
        assert t in ticks                                             # /clock went with it
    # eps/measurement: stamped as the state it measures, off it by the sensor's error
    assert [sim_time(m) for m in sensed] == times
    errors = [a - b for m, s in zip(sensed, steps) for a, b in zip(m.velocity, s.velocity)]
    assert 0 < max(map(abs, errors)) < 0.01 * 6 and list(sensed[0].name) == ["wx", "wy", "wz"]
    again, sensed_again, _, _ = lockstep_run(start_simulator, probe, seed=77)
    assert [list(m.velocity) for m in again] == [list(m.velocity) for m in steps]
    assert [list(m.effort) for m in again] == [list(m.effort) for m in steps]
    assert [list(m.velocity) for m in sensed_again] == [list(m.velocity) for m in sensed]


def test_a_huge_eps_step_is_refused_and_ctrl_c_during_it_ends_the_node(start_simulator, probe,
                                                                         tmp_path):
    """so(6) with p = 12, paused, step.count 1e6 (minutes of steps): the call is refused
    with its cost, the node answers its parameter service right after, and a SIGINT sent
    while the call is under way ends it cleanly at once."""
    import signal

    from large_systems import so6_system_file
    from ros_graph import PROMPT_EXIT
    path = so6_system_file(tmp_path / "so6.yaml", 12)
    sim = start_simulator(params={"system": "custom", "custom.file": str(path),
                                  "step.count": 10 ** 6})
    sim.description(probe)
    assert probe.call(SetBool, sim.topic("eps/pause"), SetBool.Request(data=True)).success
    answer = probe.call(Trigger, sim.topic("eps/step"))
    assert not answer.success and "eps/step refused" in answer.message, answer.message
    assert probe.get(sim.node, "step.count") == [10 ** 6]      # not deaf
    client = probe._clients[(Trigger, sim.topic("eps/step"))]
    client.call_async(Trigger.Request())
    probe.spin(0.0)
    rc, took = sim.stop(signal.SIGINT)
    assert rc == 0 and took < PROMPT_EXIT, sim.log()

"""The Rerun mirror through the real nodes: files written, stopped by signals, read back.

Every expected value is what the nodes published over DDS to a probe in this
process (stamps, omega, the reaction, events), or follows from it (the energy
1/2 omega.I omega with the published inertia).
"""

import os
import signal
import socket
import subprocess

import numpy as np
import pytest
from monitor_graph import STREAM, Watch, events_of, kinds
from recordings import RERUN, Recording, rerun_cli, verify
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from eps_ros.host.stamps import nanoseconds


def ns(header_stamp):
    """Return a message stamp as integer nanoseconds (the recording's sim_time)."""
    return header_stamp.sec * 1_000_000_000 + header_stamp.nanosec


def free_port():
    """Return a TCP port nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def save(path):
    return {"rerun.mode": "save", "rerun.path": str(path)}


def test_simulator_and_monitor_files_are_one_recording_of_what_was_published(
        probe, start_simulator, start_monitor, tmp_path):
    """Both nodes save under their default names, as in a launch with rerun_mode:=save."""
    sim = start_simulator(params={"real_time_factor": 4.0, "rerun.mode": "save"}, cwd=tmp_path)
    mon = start_monitor(namespace=sim.namespace, params={"rerun.mode": "save"}, cwd=tmp_path)
    watch = Watch(probe, sim.namespace, state=False)
    states, events = probe.listen(JointState, sim.topic("eps/state"), STREAM), watch.events
    doc = probe.description(sim.namespace)
    # one name stem, the simulator's start (the description carries it): one glob opens both
    stem = f"recordings/suslov-{doc['recording_started']}-"
    sim_name, mon_name = stem + "eps_simulator.rrd", stem + "eps_monitor.rrd"
    assert doc["recording_file"] == sim_name
    sim_file, mon_file = tmp_path / sim_name, tmp_path / mon_name
    # on a loaded machine the monitor may join after the start has left the unstable half
    # (then it sees no departure, so no reversal): once it tracks, the run starts again
    watch.wait_tracking(mon)
    assert probe.call(Trigger, sim.topic("eps/reset")).success
    probe.spin_until(lambda: "reversal" in kinds(events_of(events)), timeout=60,
                     what="the default Suslov run's reversal")
    # the run goes on past the event: states stamped after it reach the probe
    reversed_at = max(ns(m.header.stamp) for m in events.messages())
    probe.spin_until(lambda: sum(ns(m.header.stamp) > reversed_at
                                 for m in states.messages()) >= 20,
                     what="20 states after the reversal")
    states.close()
    assert sim.stop(signal.SIGINT)[0] == 0
    assert mon.stop(signal.SIGINT)[0] == 0
    assert sorted(tmp_path.glob(stem + "*.rrd")) == sorted([mon_file, sim_file])
    # at exit each says where its file is; the monitor gives the command that opens both
    assert f"Rerun recording: {sim_name}" in sim.log()
    assert f"Rerun recordings: {sim_name}, {mon_name}; open them together with: rerun " \
           f"{sim_name} {mon_name}" in mon.log(), mon.log()
    verify(sim_file, mon_file)
    recorded, monitored = Recording(sim_file), Recording(mon_file)
    assert recorded.stores == monitored.stores == [("eps_ros", doc["recording_id"])]
    # Rerun's viewer takes the layout from the first file it opens: both carry it
    assert recorded.blueprints >= 1 and monitored.blueprints >= 1

    # every state the probe received, in the recording with the same stamp and values
    received = [(ns(m.header.stamp), list(m.velocity), list(m.effort))
                for m in states.messages()]
    assert len(received) > 100
    first, last = received[0][0], received[-1][0]
    for entity, column in (("/plots/omega", 1), ("/plots/reaction", 2)):
        rows = [r for r in recorded.series(entity) if first <= r[0] <= last]
        assert [t for t, _ in rows] == [r[0] for r in received], entity
        assert all(v == r[column] for (_, v), r in zip(rows, received)), entity
    inertia = np.array(doc["inertia"])
    energy = dict(recorded.series("/plots/energy"))
    for t, omega, _ in received:
        w = np.array(omega)
        assert energy[t][0] == pytest.approx(0.5 * w @ inertia @ w, rel=1e-14)
    times = [t for t, _ in recorded.series("/plots/omega")]
    assert times == sorted(set(times)) and times[0] == nanoseconds(0.0)

    # every event: a text line at its stamp and a marker at its angle
    lines = monitored.texts("/log/monitor")
    marked = [kind for kind in ("unstable_steady", "departure", "reversal")
              if monitored.series(f"/plots/angle/{kind}")]
    assert marked == ["unstable_steady", "departure", "reversal"]
    for msg in events.messages():
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            at = ns(msg.header.stamp)
            assert (at, ["WARN" if status.level == b"\x01" else "INFO"],
                    [f"{values['kind']}: {status.message}"]) in lines
            assert (at, [float(values["angle"])]) in monitored.series(
                f"/plots/angle/{values['kind']}")
    # the monitor's angle is sampled at published stamps
    angles = monitored.series("/plots/angle")
    assert len(angles) > 100 and {t for t, _ in angles} <= set(times)
    assert all(0.0 <= v[0] <= np.pi for _, v in angles)

    merged = tmp_path / "merged.rrd"
    done = rerun_cli("rrd", "merge", str(sim_file), str(mon_file), "-o", str(merged))
    assert done.returncode == 0, done.stderr
    both = Recording(merged)
    assert both.stores == [("eps_ros", doc["recording_id"])]
    assert {"/plots/omega", "/plots/angle", "/log/monitor", "/description"} <= set(both.rows)


def test_a_system_switch_stays_on_one_timeline_and_sigterm_leaves_a_valid_file(
        probe, start_simulator, tmp_path):
    path = tmp_path / "switch.rrd"
    sim = start_simulator(params=save(path))
    states = probe.listen(JointState, sim.topic("eps/state"), STREAM)
    before = probe.description(sim.namespace)["labels"]
    probe.spin_until(lambda: sum(list(m.name) == before for m in states.messages()) >= 50,
                     what="50 Suslov states")
    assert probe.set_one(sim.node, "system", "chaplygin_sleigh").successful
    switched = probe.description(sim.namespace, revision=1, why="after the switch")
    labels = switched["labels"]
    probe.spin_until(lambda: sum(list(m.name) == labels for m in states.messages()) >= 50,
                     what="50 sleigh states")
    states.close()
    assert sim.stop(signal.SIGTERM)[0] == 0
    verify(path)
    rec = Recording(path)
    at = nanoseconds(switched["sim_time"])
    pages = [(t, v["TextDocument:text"][0]) for t, v in rec.rows["/description"]]
    assert [text.splitlines()[0] for _, text in pages] == ["# suslov", "# chaplygin_sleigh"]
    assert pages[1][0] == at
    assert any("set system = 'chaplygin_sleigh'" in text[0] and t == at
               for t, _, text in rec.texts("/log/simulator"))
    # the body before, the sleigh after, one clock for both
    assert rec.rows["/world/body"] and max(t for t, _ in rec.rows["/world/body"]) <= at
    sleigh = rec.rows["/plane/ground/sleigh"]
    assert len(sleigh) > 10 and min(t for t, _ in sleigh) >= at
    omega = dict(rec.series("/plots/omega"))
    times = sorted(omega)
    assert times == [t for t, _ in rec.series("/plots/omega")] and len(set(times)) == len(times)
    for m in states.messages():
        assert omega[ns(m.header.stamp)] == list(m.velocity)


def test_connect_without_a_viewer_keeps_publishing_and_connects_when_one_listens(
        probe, start_simulator, tmp_path):
    port = free_port()
    sim = start_simulator(params={"rerun.mode": "connect",
                                  "rerun.url": f"rerun+http://127.0.0.1:{port}/proxy"})
    states = probe.listen(JointState, sim.topic("eps/state"), STREAM)
    doc = probe.description(sim.namespace)
    probe.spin_until(lambda: "no Rerun viewer listens" in sim.log(), what="the warning")
    probe.spin_until(lambda: len(states) >= 200, what="200 states without a viewer")
    out = tmp_path / "viewer.rrd"
    viewer = subprocess.Popen([RERUN, "--port", str(port), "--save", str(out)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        probe.spin_until(lambda: "mirroring into the Rerun viewer" in sim.log(), timeout=20,
                         what="the connection")
        count = len(states)
        probe.spin_until(lambda: len(states) >= count + 150, what="150 states mirrored")
        states.close()
        assert sim.stop(signal.SIGINT)[0] == 0
    finally:
        viewer.send_signal(signal.SIGINT)
        try:
            viewer.wait(10)
        except subprocess.TimeoutExpired:
            viewer.kill()
            viewer.wait()
    assert sim.log().count("no Rerun viewer listens") == 1
    rec = Recording(out)
    assert rec.stores == [("eps_ros", doc["recording_id"])]
    assert rec.rows["/description"], "the description is sent again on connecting"
    mirrored = dict(rec.series("/plots/omega"))
    published = {ns(m.header.stamp): list(m.velocity) for m in states.messages()}
    assert len(mirrored) >= 100
    # from the connection on, the states the probe received are all there, as published
    since = [t for t in published if t >= min(mirrored)]
    assert len(since) >= 100 and all(mirrored[t] == published[t] for t in since)
    assert {t for t in mirrored if t <= max(published)} <= set(published)


def test_spawn_without_a_display_warns_and_keeps_publishing(probe, start_simulator):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    sim = start_simulator(params={"rerun.mode": "spawn",
                                  "rerun.url": f"rerun+http://127.0.0.1:{free_port()}/proxy"},
                          env=env)
    states = probe.listen(JointState, sim.topic("eps/state"), STREAM)
    probe.spin_until(lambda: "no Rerun viewer listens" in sim.log(), timeout=30,
                     what="the warning")
    count = len(states)
    probe.spin_until(lambda: len(states) >= count + 100, what="states after the warning")
    states.close()
    assert sim.stop(signal.SIGINT)[0] == 0


@pytest.mark.parametrize("params, says", [
    ({"rerun.mode": "video"},
     "rerun.mode 'video' is not known; allowed: off, save, connect, spawn"),
    ({"rerun.mode": "connect", "rerun.url": "http://localhost:9876"},
     "is not a Rerun gRPC URL; expected rerun+http://HOST:PORT/proxy"),
    ({"rerun.mode": "save", "rerun.path": "/proc/eps_ros/sim.rrd"}, "cannot mirror into Rerun"),
])
def test_a_bad_rerun_setting_stops_the_simulator_with_one_line(start_simulator, params, says):
    sim = start_simulator(params=params)
    assert sim.proc.wait(30) == 1
    lines = [line for line in sim.log().splitlines() if "cannot start" in line]
    assert len(lines) == 1 and says in lines[0], sim.log()


def test_the_rerun_settings_are_read_only_and_a_monitor_that_cannot_save_goes_on(
        probe, start_simulator, start_monitor):
    sim = start_simulator(params={"real_time_factor": 4.0})
    mon = start_monitor(namespace=sim.namespace,
                        params={"rerun.mode": "save", "rerun.path": "/proc/eps_ros/mon.rrd"})
    watch = Watch(probe, sim.namespace, state=False)
    probe.description(sim.namespace)
    result = probe.set_one(sim.node, "rerun.mode", "save")
    assert not result.successful and "read-only" in result.reason
    # on a loaded machine the monitor may join after the start has left the unstable half:
    # once it tracks, the run starts again under its eyes
    watch.wait_tracking(mon)
    assert probe.call(Trigger, sim.topic("eps/reset")).success
    probe.spin_until(lambda: "reversal" in kinds(events_of(watch.events)), timeout=60,
                     what="events from a monitor without its file")
    assert mon.log().count("cannot mirror into Rerun") == 1

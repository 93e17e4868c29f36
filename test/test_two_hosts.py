"""Simulator on one host, monitor and a probe on another: DDS over a veth pair.

The two hosts are network namespaces of this machine (test/two_hosts.py), so a
partition is `ip link set down` and a slow link is a token bucket (tc tbf).
Every test ends with no namespace and no process of its own left.
"""

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from closed_forms import suslov_rate, suslov_transit
from two_hosts import PROBE, Hosts, Record, leftover_namespaces, require, wait

from eps_ros.dynamics import catalog
from eps_ros.nodes.monitor import GAP_MIN

NS = f"/far{os.getpid()}"      # its own: another run may be on this machine


@pytest.fixture
def hosts(tmp_path):
    require()
    made = Hosts()
    try:
        yield made
    finally:
        made.close()
        assert not leftover_namespaces()
        left = subprocess.run(["pgrep", "-f", f"__ns:={NS}"], capture_output=True)
        assert left.returncode == 1, left.stdout


def start(hosts, tmp_path, simulator_exe, monitor_exe, sim_params=(), restart=True):
    """Monitor and the recording probe in b, simulator in a; return (simulator, record).

    Discovery across the link takes seconds, so with ``restart`` the run is
    restarted (eps/reset, called from b) once b tracks it: every event of the
    default start then happens with both sides connected.
    """
    ros = ["--ros-args", "-r", f"__ns:={NS}"]
    hosts.start("b", [monitor_exe, *ros], tmp_path / "monitor.log")
    record = Record(hosts.start("b", [sys.executable, PROBE, "record", NS],
                                tmp_path / "probe.log"))
    sim = hosts.start("a", [simulator_exe, *ros, *[a for p in sim_params for a in ("-p", p)]],
                      tmp_path / "simulator.log")
    wait(lambda: record.descriptions() and record.states()["count"] > 20, 90,
         "the description and states across the link")
    wait(lambda: any(s["message"] == "tracking" for s in tracking(record)), 30,
         "the monitor tracking across the link")
    if restart:
        assert hosts.call("b", f"{NS}/eps/reset")["success"]
    return sim, record


def tracking(record):
    """Return the monitor's /diagnostics statuses seen by the probe."""
    return [s for r in record.lines("diagnostics") for s in r["statuses"]
            if s["name"].endswith("eps_monitor: tracking")]


def check_reversal(events):
    """Assert the last departure -> reversal pair has the closed-form duration (Suslov)."""
    departure = [e for e in events if e["kind"] == "departure"][-1]
    reversal = [e for e in events if e["kind"] == "reversal"][-1]
    rate = suslov_rate(np.array(catalog.defaults()["suslov.inertia"]).reshape(3, 3),
                       float(reversal["energy"]))
    expected = suslov_transit(rate, float(departure["angle"]), float(reversal["angle"]))
    assert float(reversal["duration"]) == pytest.approx(expected, rel=1e-6)


def test_events_cross_from_the_simulators_host_to_the_monitors(
        hosts, tmp_path, simulator_exe, monitor_exe):
    sim, record = start(hosts, tmp_path, simulator_exe, monitor_exe, ["real_time_factor:=4.0"])
    wait(lambda: "reversal" in record.kinds(1), 60, "a reversal reported across the link")
    assert record.kinds(1)[-3:] == ["unstable_steady", "departure", "reversal"]
    check_reversal(record.events())
    assert record.states()["count"] > 100
    assert sim.poll() is None


def test_a_partition_during_a_transit_is_a_gap_and_later_reversals_are_measured(
        hosts, tmp_path, simulator_exe, monitor_exe):
    sim, record = start(hosts, tmp_path, simulator_exe, monitor_exe, ["real_time_factor:=2.0"])
    wait(lambda: "departure" in record.kinds(1), 60, "the departure after the restart")
    hosts.link(up=False)
    time.sleep(4 * GAP_MIN)                  # longer than the monitor's gap threshold
    hosts.link(up=True)
    wait(lambda: "gap" in record.kinds(1), 30, "the gap event")
    gaps = [e for e in record.events() if e["kind"] == "gap" and e["revision"] == "1"]
    assert gaps[0]["transit_dropped"] == "true", record.events()
    assert gaps[0]["reason"] in ("silence", "sim_time_jump")
    # the motion reaches the stable half meanwhile: no reversal is claimed for that transit
    count = record.states()["count"]
    wait(lambda: record.states()["count"] > count + 500, 60, "states again after the heal")
    assert "reversal" not in record.kinds(1)
    # tracking resumed: the paper's experiment (omega -> -omega), called across the link
    assert hosts.call("b", f"{NS}/eps/reverse")["success"]
    wait(lambda: "reversal" in record.kinds(1), 60, "the reversal after eps/reverse")
    after = record.kinds(1)[record.kinds(1).index("gap") + 1:]
    assert after[-3:] == ["unstable_steady", "departure", "reversal"]
    check_reversal(record.events())
    assert sim.poll() is None


def test_a_simulator_restarted_during_a_partition_is_seen_after_the_heal(
        hosts, tmp_path, simulator_exe, monitor_exe):
    sim, record = start(hosts, tmp_path, simulator_exe, monitor_exe, restart=False)
    first = record.descriptions()[-1]["recording_id"]
    hosts.link(up=False)
    sim.send_signal(2)
    assert sim.wait(10) == 0
    hosts.start("a", [simulator_exe, "--ros-args", "-r", f"__ns:={NS}", "-p",
                      "system:=euler_top"], tmp_path / "simulator2.log")
    time.sleep(3.0)
    hosts.link(up=True)
    wait(lambda: any(d["system"] == "euler_top" for d in record.descriptions()), 60,
         "the new simulator's description after the heal")
    latest = record.descriptions()[-1]
    assert latest["system"] == "euler_top" and latest["recording_id"] != first
    wait(lambda: "euler_top revision 0" in (tmp_path / "monitor.log").read_text(), 30,
         "the monitor following the new simulator")
    assert "Traceback" not in (tmp_path / "monitor.log").read_text()
    # a late joiner on b gets the current latched description, not the old one
    late = Record(hosts.start("b", [sys.executable, PROBE, "record", NS], tmp_path / "late.log"))
    wait(lambda: late.descriptions(), 30, "the description for a late joiner")
    assert [d["recording_id"] for d in late.descriptions()] == [latest["recording_id"]]


def test_a_rate_limited_link_at_1_khz_delivers_what_it_can_and_the_monitor_says_so(
        hosts, tmp_path, simulator_exe, monitor_exe):
    sim, record = start(hosts, tmp_path, simulator_exe, monitor_exe, ["publish_rate:=1000.0"],
                        restart=False)
    # once both sides found each other (discovery through a saturated bucket can take
    # minutes): eps/state + eps/odom at 1 kHz need ~6 Mbit/s
    hosts.limit("2mbit")
    time.sleep(2.0)
    t0, c0 = time.monotonic(), record.states()["count"]
    time.sleep(5.0)
    t1, c1 = time.monotonic(), record.states()["count"]
    rate = (c1 - c0) / (t1 - t0)
    assert 0 < rate < 1000
    (tmp_path / "rate.txt").write_text(f"{rate:.1f} Hz arrived of 1000\n")
    # what the monitor says: its counts on /diagnostics; whatever it reports is no transit
    said = tracking(record)
    assert said and int(said[-1]["values"]["states"]) > 0
    assert set(record.kinds()) <= {"unstable_steady", "departure", "gap"}
    # the simulator goes on: a message DDS refuses to send to the slow reader is dropped
    assert sim.poll() is None
    assert "Traceback" not in (tmp_path / "simulator.log").read_text()

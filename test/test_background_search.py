"""A large custom system: the simulator runs at once and publishes its lines when found.

Real processes over DDS.  The system is so(6) (n = 15) with random SPD inertia and
random constraints: p = 11 (1024 homotopy paths), searched on a Dask scheduler that has
no worker until the test has seen what happens during the search (a race with the
search's speed would not hold on a fast machine); p = 13 where the search is ended by a
switch or a signal (it must outlast discovery on a loaded machine); and p = 10, the size
users start with.
"""

import json
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from large_systems import so6_system_file
from ros_graph import LATCHED, PROMPT_EXIT
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from eps_ros.cluster import LOCAL_CONFIG
from eps_ros.dynamics.custom_system import load_custom
from eps_ros.host.stamps import sim_time


@pytest.fixture
def gate():
    """A Dask scheduler on 127.0.0.1 with no worker: a search on it waits for ``scale(1)``."""
    import dask
    from distributed import LocalCluster
    with dask.config.set(LOCAL_CONFIG), \
            LocalCluster(n_workers=0, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address=None, worker_dashboard_address=None) as cluster:
        yield cluster


def test_runs_during_the_search_and_publishes_the_lines_when_found(
        start_simulator, start_monitor, probe, tmp_path, gate):
    path = so6_system_file(tmp_path / "so6_p11.yaml", 11)
    system = load_custom(str(path))
    sim = start_simulator(params={"system": "custom", "custom.file": str(path),
                                  "steady_search.scheduler": gate.scheduler_address})
    mon = start_monitor(namespace=sim.namespace)
    docs = probe.listen(String, sim.topic("eps/description"), LATCHED)
    states = probe.listen(JointState, sim.topic("eps/state"))
    diagnostics = probe.listen(DiagnosticArray, "/diagnostics")

    def revisions():
        return [json.loads(m.data) for m in docs.messages()]

    probe.spin_until(lambda: revisions(), timeout=30, what="the first description")
    first = revisions()[0]
    assert first["pending"] == ["steady_motions"] and first["steady_motions"] == []
    assert first["index_sum"] is None and first["p"] == 11
    # while the search runs: states flow, a service and a parameter call are answered
    probe.spin_until(lambda: len(states) >= 20, timeout=15, what="states during the search")
    answer = probe.call(SetBool, sim.topic("eps/pause"), SetBool.Request(data=False))
    assert answer.success
    assert probe.get(sim.node, "publish_rate") == [100.0]
    assert all(d["pending"] for d in revisions())      # no worker yet: it cannot have ended
    gate.scale(1)
    probe.spin_until(lambda: any(not d["pending"] for d in revisions()), timeout=120,
                     what="the complete description")
    complete = [d for d in revisions() if not d["pending"]][0]
    assert complete["revision"] > first["revision"]
    assert complete["trajectory_start"] == first["trajectory_start"]   # no restart
    assert complete["initial_omega"] == first["initial_omega"]
    lines = [np.array(s["direction"]) for s in complete["steady_motions"]]
    # each line a steady motion of (4.1) at energy 1, no two alike (the search's own
    # agreement with an independent tracker is test_homotopy's; this is the transport)
    assert len(lines) > 0
    for w in lines:
        z = system.reduce_omega(w)
        np.testing.assert_allclose(system.full_omega(z), w, atol=1e-12)   # on the constraints
        assert system.energy(z) == pytest.approx(1.0, rel=1e-9)
        assert np.linalg.norm(system.field(z)) < 1e-9
    units = np.array([w / np.linalg.norm(w) for w in lines])
    assert np.abs(units @ units.T - np.eye(len(lines))).max() < 1 - 1e-6
    assert complete["index_sum"] == 2                          # Theorem 3: chi(S^10), p odd
    # integration ran during the search: states stamped before the complete revision
    assert any(sim_time(m) < complete["sim_time"] for m in states.messages())
    # the monitor said why it reported nothing, then tracks the complete revision
    def tracking_said():
        return [s.message for s, _ in mon.statuses(diagnostics) if s.name.endswith(": tracking")]

    probe.spin_until(lambda: "tracking" in tracking_said(), timeout=15,
                     what="the monitor tracking the complete description")
    said = tracking_said()
    assert said[0].startswith("steady lines not known yet") or \
        "steady lines not known yet" in mon.log()
    log = sim.log()
    assert "searched in the background (1024 paths" in log
    assert f"{len(lines)} steady lines found in" in log


def test_p10_publishes_at_once(start_simulator, probe, tmp_path):
    """p = 10: the first state comes with the pending description, before the lines."""
    path = so6_system_file(tmp_path / "so6_p10.yaml", 10, seed=10)
    sim = start_simulator(params={"system": "custom", "custom.file": str(path),
                                  "publish_rate": 200.0})
    docs = probe.listen(String, sim.topic("eps/description"), LATCHED)
    states = probe.listen(JointState, sim.topic("eps/state"))
    probe.spin_until(lambda: len(docs) and not json.loads(docs.last().data)["pending"],
                     timeout=60, what="the complete description")
    seen = [json.loads(m.data) for m in docs.messages()]
    complete = seen[-1]
    assert complete["steady_motions"]
    # the description is latched with depth 1: a probe that matches after the search (a
    # loaded machine) sees only the complete one, so the log says what the node did first
    assert all(doc["pending"] == ["steady_motions"] for doc in seen[:-1])
    assert "searched in the background" in sim.log()
    # it ran from sim time 0 on while the search went on: the lines came at a later time
    assert complete["sim_time"] > 0.0 and complete["trajectory_start"] == 0.0
    probe.spin_until(lambda: len(states) > 0, timeout=10, what="eps/state")


def test_switching_systems_during_a_search(start_simulator, probe, tmp_path):
    """A switch cancels the running search; the new system's description is complete."""
    # p = 13 (~10 s of search): the probe sees the pending description first even on a
    # loaded machine (p = 11 once ended before the probe matched), and the switch ends it
    path = so6_system_file(tmp_path / "so6_p13.yaml", 13)
    sim = start_simulator(params={"system": "custom", "custom.file": str(path)})
    doc = probe.description(sim.namespace)
    assert doc["pending"] == ["steady_motions"]
    result = probe.set_one(sim.node, "system", "suslov")
    assert result.successful, result.reason
    doc = probe.description(sim.namespace, doc["revision"] + 1)
    assert doc["system"] == "suslov" and doc["pending"] == [] and len(doc["steady_motions"]) == 1
    # the cancelled search never reports into the new system's description: two health
    # reports later, the next revision is the reset's own
    diagnostics = probe.listen(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: sum(v["steady_search"] == "done" and v["system"] == "suslov"
                                 for _, v in sim.statuses(diagnostics)) >= 2,
                     what="two reports of suslov")
    assert probe.call(Trigger, sim.topic("eps/reset")).success
    later = probe.description(sim.namespace, doc["revision"] + 1)
    assert later["system"] == "suslov" and later["revision"] == doc["revision"] + 1
    assert later["trajectory_start"] > doc["trajectory_start"]           # the reset's
    assert "steady lines found" not in sim.log()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_search_exits_at_once(start_simulator, probe, tmp_path, sig):
    # the longest thing a node does after it starts (a start-up build is < 0.5 s now); p = 13
    # (~10 s of search) outlasts discovery and the first health report on a loaded machine,
    # and costs no more than p = 11: the signal ends it after the first report
    path = so6_system_file(tmp_path / "so6_p13.yaml", 13)
    sim = start_simulator(params={"system": "custom", "custom.file": str(path)})
    doc = probe.description(sim.namespace)
    assert doc["pending"] == ["steady_motions"]
    diagnostics = probe.listen(DiagnosticArray, "/diagnostics")
    probe.spin_until(lambda: any(v["steady_search"] != "done"
                                 for _, v in sim.statuses(diagnostics)),
                     what="a report while the search runs")
    rc, seconds = sim.stop(sig)
    assert rc == 0 and seconds < PROMPT_EXIT, (rc, seconds, sim.log())
    assert "Traceback" not in sim.log()


def test_a_search_cancelled_while_no_chunk_completes_ends_and_its_tasks_go(gate, tmp_path):
    """On a scheduler with no worker no chunk ever completes: a cancel still ends the search
    at once, and its tasks leave the scheduler (cancelled, not left to run later)."""
    from functools import partial

    from distributed import Client

    from eps_ros.cluster import chunk_runner
    from eps_ros.dynamics.steady_search import SteadySearch
    system = load_custom(so6_system_file(tmp_path / "so6.yaml", 11))
    search = SteadySearch(system, run_chunks=partial(chunk_runner,
                                                     scheduler=gate.scheduler_address))
    with Client(gate.scheduler_address) as client:
        def tasks():
            return client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks))
        deadline = time.monotonic() + 60
        while tasks() == 0:
            assert time.monotonic() < deadline, "the search's chunks never reached the scheduler"
            time.sleep(0.05)
        search.cancel()
        assert search.done(wait=30), "a cancelled search waited for a chunk"
        assert search.result is None and search.error is None
        while tasks() > 0:
            assert time.monotonic() < deadline, "the cancelled search's tasks stayed"
            time.sleep(0.05)

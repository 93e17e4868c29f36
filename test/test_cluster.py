"""The steady-motion search on Dask: the same lines as in one process, whatever happens.

Expected values come from the in-process search of the same system (itself
checked against closed forms and a reference tracker in test_homotopy): the
directions to 1e-12, the order, the indices and the stabilities, and a path
count that proves no path was lost.
"""

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from large_systems import so6_system_file
from random_systems import random_system
from ros_graph import SimulatorProcess

from eps_ros.cluster import ChunkRunner, chunk_runner
from eps_ros.dynamics.homotopy import Tracking
from eps_ros.dynamics.lie_algebra import LieAlgebra
from eps_ros.dynamics.steady_motions import steady_motions

REPO = Path(__file__).resolve().parents[1]
#: worker processes that use every core: run alone (`make test`'s second part); the
#: unreachable scheduler (no worker at all) and the two-host test (one worker of one
#: thread) run with the rest
cluster = pytest.mark.cluster


@pytest.fixture(scope="module")
def runner():
    """A LocalCluster of two worker processes on 127.0.0.1 for the module."""
    with chunk_runner(workers=2) as made:
        yield made


@cluster
def test_the_local_cluster_listens_on_loopback_only(runner):
    """Scheduler, workers and the scheduler's HTTP server: 127.0.0.1, nothing else."""
    info = runner.client.scheduler_info()
    assert runner.client.scheduler.address.startswith("tcp://127.0.0.1:")
    assert len(info["workers"]) == 2
    assert all(address.startswith("tcp://127.0.0.1:") for address in info["workers"])
    assert runner.client.dashboard_link.startswith("http://127.0.0.1:")


def systems():
    """p = 6..9 on random algebras (the killed-worker test: p = 9 on so(5), constrained)."""
    rng = np.random.default_rng(2026)
    return [random_system(rng, p) for p in (6, 7, 8, 9)]


def assert_same_lines(a, b):
    assert len(a.lines) == len(b.lines)
    for x, y in zip(a.lines, b.lines):
        np.testing.assert_allclose(x.omega, y.omega, rtol=0, atol=1e-12)
        assert (x.index, x.stability) == (y.index, y.stability)
    assert a.index_sum == b.index_sum


@cluster
@pytest.mark.parametrize("system", systems(), ids=lambda s: f"p{s.p}")
def test_two_worker_processes_find_the_lines_of_one_process(runner, system):
    here = steady_motions(system)
    for chunk in (None, 7):             # the default split, and one of many small chunks
        stats = Tracking()
        split = ChunkRunner(runner.client, runner.workers, chunk=chunk)
        there = steady_motions(system, run_chunks=split, stats=stats)
        assert stats.paths == 2 ** (system.p - 1)
        assert_same_lines(here, there)


@cluster
def test_a_worker_killed_during_the_search_costs_a_retry_not_a_path(runner):
    system = random_system(np.random.default_rng(7), 9, LieAlgebra.so(5))
    here = steady_motions(system)
    client = runner.client
    pids = client.run(os.getpid)            # worker address -> its process
    killed = []

    def progress(fraction):
        if not killed:                      # the first chunk is in: kill a worker at work
            busy = [w for w, tasks in client.processing().items() if tasks] or list(pids)
            os.kill(pids[busy[0]], signal.SIGKILL)
            killed.append(busy[0])

    stats = Tracking()
    there = steady_motions(system, run_chunks=ChunkRunner(client, 2, chunk=8), stats=stats,
                           progress=progress)
    assert killed
    assert stats.paths == 256
    assert_same_lines(here, there)
    client.wait_for_workers(2, timeout=60)  # the nanny brought it back for the next test


@cluster
def test_the_cli_uses_two_workers_and_ctrl_c_stops_it_cleanly(tmp_path):
    path = so6_system_file(tmp_path / "so6.yaml", 13)
    args = [sys.executable, "-m", "eps_ros.cli", "analyze", "--set", "system=custom",
            "--set", f"custom.file={path}", "--workers", "2"]
    # as typed at a terminal: SIGINT at its default (a run started in the background, as
    # CI may start it, inherits it ignored, and Python then never raises KeyboardInterrupt)
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    line = proc.stderr.readline()           # not a terminal: one line when the search starts
    assert "tracking 4096 paths" in line, line
    line = proc.stderr.readline()           # and one when the cluster is up and searching
    assert "on 2 Dask workers (scheduler tcp://127.0.0.1:" in line, line
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "eps-ros: interrupted" in err, err
    assert "Traceback" not in err


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@cluster
def test_the_simulator_searches_on_a_named_scheduler(probe, simulator_exe, node_logs,
                                                    runner, tmp_path):
    path = so6_system_file(tmp_path / "so6.yaml", 9)
    address = runner.client.scheduler.address
    sim = SimulatorProcess(simulator_exe, node_logs, params={
        "system": "custom", "custom.file": str(path), "steady_search.scheduler": address})
    try:
        doc = None
        for revision in range(1, 4):
            doc = sim.description(probe, revision)
            if not doc["pending"]:
                break
        assert doc["pending"] == [], sim.log()
    finally:
        assert sim.stop()[0] == 0, sim.log()
    from eps_ros import dynamics as eps
    here = steady_motions(eps.custom_model(str(path)).system)
    assert len(doc["steady_motions"]) == len(here.lines)
    for entry, line in zip(doc["steady_motions"], here.lines):
        np.testing.assert_allclose(entry["direction"], line.omega, rtol=0, atol=1e-12)
        assert entry["stability"] == list(line.stability)


def test_an_unreachable_scheduler_stops_the_simulator_at_start(simulator_exe, node_logs):
    address = f"tcp://127.0.0.1:{free_port()}"
    sim = SimulatorProcess(simulator_exe, node_logs, params={"steady_search.scheduler": address})
    assert sim.proc.wait(60) == 1
    lines = [line for line in sim.log().splitlines() if "cannot start" in line]
    assert len(lines) == 1 and "steady_search.scheduler: cannot reach the Dask scheduler at " \
        f"{address}" in lines[0], sim.log()


def test_a_scheduler_and_worker_on_one_host_serve_a_client_on_another(tmp_path):
    """Two network namespaces (the two-host harness): the traffic stays on their veth pair."""
    from two_hosts import Hosts, require
    require()
    hosts = Hosts()
    try:
        a = hosts.address("a")
        dask = str(Path(sys.executable).with_name("dask"))
        hosts.start("a", [dask, "scheduler", "--host", a, "--port", "8786", "--no-dashboard"],
                    tmp_path / "scheduler.log")
        hosts.start("a", [dask, "worker", f"tcp://{a}:8786", "--host", a, "--nthreads", "1",
                          "--nworkers", "1", "--no-dashboard"], tmp_path / "worker.log")
        system = random_system(np.random.default_rng(11), 9)
        np.save(tmp_path / "system.npy", {"c": system.algebra.c, "inertia": system.inertia,
                                          "constraints": system.constraints}, allow_pickle=True)
        client = subprocess.run(
            ["ip", "netns", "exec", hosts.names["b"], sys.executable,
             str(REPO / "test" / "cluster_client.py"), f"tcp://{a}:8786",
             str(tmp_path / "system.npy")],
            capture_output=True, text=True, timeout=180)
        assert client.returncode == 0, client.stderr + open(tmp_path / "worker.log").read()
        there = json.loads(client.stdout.strip().splitlines()[-1])
    finally:
        hosts.close()
    here = steady_motions(system)
    assert there["paths"] == 256 and len(there["lines"]) == len(here.lines)
    for (direction, index, stability), line in zip(there["lines"], here.lines):
        np.testing.assert_allclose(direction, line.omega, rtol=0, atol=1e-12)
        assert (index, tuple(stability)) == (line.index, line.stability)


@cluster
def test_many_recordings_are_monitored_on_the_cluster_with_the_same_output(runner, tmp_path,
                                                                           capsys):
    """eps-ros monitor on six toss recordings and a bad one, on the cluster: the lines of
    the run in one process, in the same order; the bad one refused in its one line."""
    from tosses import MOMENTS, toss

    from eps_ros.cli import main
    rng = np.random.default_rng(77)
    paths = []
    for k in range(6):
        item = toss(rng, axis=1)
        path = tmp_path / f"toss{k}.csv"
        path.write_text("t,wx,wy,wz\n" + "".join(
            ",".join(repr(float(x)) for x in (t, *w)) + "\n" for t, w in zip(item.t,
                                                                            item.omega)))
        paths.append(str(path))
    bad = tmp_path / "bad.csv"
    bad.write_text("t,wx,wy,wz\n0.0,1,2,x\n")
    paths.insert(3, str(bad))
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n")
    argv = ["monitor", *paths, "--params-file", str(params), "--json"]
    assert main(argv) == 2
    here = capsys.readouterr()
    from distributed import get_task_stream
    with get_task_stream(runner.client) as stream:
        assert main(argv + ["--scheduler", runner.client.scheduler.address]) == 2
    there = capsys.readouterr()
    assert there.out == here.out and there.err == here.err
    assert here.err.count("\n") == 1 and "bad.csv" in here.err
    assert len(here.out.splitlines()) >= 6
    # one task per recording, on the cluster's workers
    ran = [task for task in stream.data if task["key"].startswith("report")]
    assert len(ran) == len(paths), [t["key"] for t in stream.data]

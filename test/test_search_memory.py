"""A small file with a huge steady-motion search, under a container's memory limit: the
command line refuses it up front naming the size and what to do, and the simulator
logs an ERROR, says so in its description, and goes on running."""

from __future__ import annotations

import os
import resource
import subprocess
import sys

from large_systems import free_so7_system_file
from ros_graph import SimulatorProcess
from sensor_msgs.msg import JointState

from eps_ros.dynamics import homotopy
from eps_ros.dynamics.custom_system import load_custom
from eps_ros.dynamics.errors import ModelError
from eps_ros.dynamics.steady_search import SteadySearch
from eps_ros.host.stamps import sim_time

#: The address space a container might grant this process [bytes].
LIMIT = 6 * 2 ** 30


def _limited():
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))


def test_the_command_line_refuses_a_search_that_cannot_fit_in_one_line(tmp_path):
    path = free_so7_system_file(tmp_path / "so7.yaml")
    assert path.stat().st_size < 20_000
    exe = os.path.join(os.path.dirname(sys.executable), "eps-ros")
    done = subprocess.run([exe, "analyze", str(path)], capture_output=True, text=True,
                          timeout=300, preexec_fn=_limited)
    # the search's announcement (not a terminal: one line), then the refusal in one line
    errors = [line for line in done.stderr.splitlines() if line.startswith("eps-ros: error")]
    assert done.returncode == 2 and len(errors) == 1, done.stderr
    for words in ("1048576 paths", "p = 21", "GiB", "--workers", "--scheduler"):
        assert words in done.stderr, done.stderr
    assert "Traceback" not in done.stderr


class _DyingWorkers:
    """A chunk runner whose workers run out of memory (what a cluster reports then)."""

    def spans(self, paths):
        return homotopy.chunk_spans(paths, 256)

    def __call__(self, task, spans, progress=None):
        raise MemoryError("Unable to allocate 6.89 GiB for an array")


def test_any_failure_of_a_background_search_is_its_error_not_a_dead_thread(tmp_path):
    from contextlib import nullcontext
    system = load_custom(free_so7_system_file(tmp_path / "so7.yaml"))
    search = SteadySearch(system, run_chunks=lambda: nullcontext(_DyingWorkers()))
    assert search.done(wait=60)
    assert isinstance(search.error, ModelError) and search.result is None
    assert "MemoryError" in str(search.error) and "6.89 GiB" in str(search.error)


def test_the_simulator_logs_the_failed_search_and_goes_on_running(tmp_path, probe,
                                                                 simulator_exe, node_logs):
    path = free_so7_system_file(tmp_path / "so7.yaml")
    sim = SimulatorProcess(simulator_exe, node_logs, params={
        "system": "custom", "custom.file": str(path)}, preexec_fn=_limited)
    try:
        doc = sim.description(probe, 1)       # revision 0 is pending, 1 the search's end
        assert doc["pending"] == [] and doc["steady_motions"] == [], doc["pending"]
        assert "1048576 paths" in doc["search_failed"] and "--workers" in doc["search_failed"]
        states = probe.listen(JointState, sim.topic("eps/state"))
        probe.spin_until(lambda: any(sim_time(m) > doc["sim_time"] for m in states.messages()),
                         30, f"a state after the failed search ({sim.log()})")
        log = sim.log()
        assert "ERROR" in log and "1048576 paths" in log and "Traceback" not in log, log
    finally:
        rc, _ = sim.stop()
    assert rc == 0, sim.log()

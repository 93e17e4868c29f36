"""Shared fixtures: a seeded random generator, this run's ROS domain, the installed nodes."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import eps_ros.dynamics  # noqa: F401,E402 (loads numpy's and scipy's BLAS before the limit)
from eps_ros.host.thread_pools import limit_thread_pools

#: One BLAS thread per test process, as in the nodes: the suite's matrices are small, and
#: OpenBLAS's spinning second thread in each of the parallel workers costs a core for nothing.
#: threadpoolctl limits numpy's pool, loaded above; scipy's own OpenBLAS (scipy.linalg,
#: loaded later) and the node processes the tests start read the variables it also sets.
_POOLS = limit_thread_pools()


#: Modules whose tests wait longest (sim time at real-time rates, partitions, a scheduler
#: that never greets): collected first, so that pytest-xdist hands them out at the start
#: and the short ones fill the workers' gaps after, instead of one long test running
#: alone at the end (a test that sleeps costs nothing while the others keep both cores busy).
LONGEST_FIRST = ("test_two_hosts.py", "test_hostile_input.py", "test_cluster.py",
                 "test_monitor_node.py", "test_paper_figures.py", "test_integrators.py",
                 "test_rerun_mirror.py", "test_simulator_systems.py", "test_steady_families.py",
                 "test_background_search.py", "test_examples.py")


def pytest_collection_modifyitems(items):
    """Put the tests of LONGEST_FIRST first, in that order (stable: the same on every worker)."""
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "realtime: asserts a node's wall-clock rates or gaps, or needs its probe "
        "to keep up with 1 kHz; `make test` runs these after the parallel part, two at a "
        "time (each holds beside two busy processes), not beside the parallel part's load")
    config.addinivalue_line(
        "markers", "cluster: starts Dask worker processes that use every core; `make test` "
        "runs these alone too, so that they cannot starve the parallel part's DDS tests")
    # a warning our own code causes (a deprecated call into rerun, numpy, rclpy) fails the
    # test that shows it, the day the library starts to warn
    config.addinivalue_line("filterwarnings", "error:::eps_ros")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


# -- ROS graph fixtures ----------------------------------------------------------------
# This run's own DDS domain, discovery on localhost only: parallel runs never talk,
# nothing leaves the machine.
#: ROS domains this suite may claim (on Linux, ids above 101 clash with ephemeral ports).
DOMAINS = range(1, 102)


def claim_domain():
    """Return a ROS domain id no other run on this machine holds, and its lock file.

    One lock file per id under the temporary directory, held (flock) for as long as
    this process lives: two runs can never share a domain, and a crashed run frees
    its id with its process.
    """
    import fcntl
    import tempfile
    start = os.getpid() % len(DOMAINS)
    for k in range(len(DOMAINS)):
        domain = DOMAINS[(start + k) % len(DOMAINS)]
        lock = open(os.path.join(tempfile.gettempdir(), f"eps_ros_domain_{domain}.lock"), "w")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            continue
        return domain, lock
    raise RuntimeError(f"every ROS domain in {DOMAINS} is held by another test run")


_DOMAIN, _DOMAIN_LOCK = claim_domain()
os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def ros_install(tmp_path_factory):
    """colcon-build the package into a fresh install space; return its package prefix.

    One build per run: under pytest-xdist the first worker builds (under a lock, in the
    run's shared temporary directory) and the others use its install space.
    """
    import fcntl
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent
    base = root / "colcon"
    with open(root / "colcon.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (base / "built").exists():
            colcon = Path(sys.executable).with_name("colcon")
            subprocess.run([str(colcon), "--log-base", str(base / "log"), "build",
                            "--paths", str(REPO), "--build-base", str(base / "build"),
                            "--install-base", str(base / "install")],
                           cwd=root, check=True, capture_output=True, timeout=300)
            (base / "built").touch()
    prefix = base / "install" / "eps_ros"
    # the venv's ROS packages stay visible beside the new install space
    os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join(
        [str(prefix), sys.prefix] + [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(
            os.pathsep) if p])
    return prefix


def installed_executable(name):
    """Return lib/eps_ros/<name> as `ros2 run eps_ros <name>` would find it."""
    from ament_index_python.packages import get_package_prefix
    exe = Path(get_package_prefix("eps_ros")) / "lib" / "eps_ros" / name
    assert exe.is_file() and os.access(exe, os.X_OK), exe
    return str(exe)


@pytest.fixture(scope="session")
def simulator_exe(ros_install):
    return installed_executable("simulator")


@pytest.fixture(scope="session")
def monitor_exe(ros_install):
    return installed_executable("monitor")


@pytest.fixture(scope="session")
def ros_context():
    """rclpy initialised once for the probe nodes of this process."""
    import rclpy
    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.fixture
def probe(ros_context):
    from ros_graph import Probe
    p = Probe()
    yield p
    p.close()


@pytest.fixture(scope="session")
def node_logs(tmp_path_factory):
    return str(tmp_path_factory.mktemp("node_logs"))


def _starter(process_class, exe, node_logs):
    started = []

    def start(**kwargs):
        proc = process_class(exe, node_logs, **kwargs)
        started.append(proc)
        return proc

    return start, started


@pytest.fixture
def start_simulator(simulator_exe, node_logs, ros_context):
    """Return a function that starts a simulator process (stopped after the test)."""
    from ros_graph import SimulatorProcess
    start, started = _starter(SimulatorProcess, simulator_exe, node_logs)
    yield start
    for sim in started:
        sim.stop()
        assert "Traceback" not in sim.log(), sim.log()


@pytest.fixture
def start_monitor(monitor_exe, node_logs, ros_context):
    """Return a function that starts a monitor process; after the test it must exit 0 on SIGINT."""
    from ros_graph import PROMPT_EXIT, MonitorProcess
    start, started = _starter(MonitorProcess, monitor_exe, node_logs)
    yield start
    for mon in started:
        rc, seconds = mon.stop()
        assert rc == 0 and seconds < PROMPT_EXIT, mon.log()
        assert "Traceback" not in mon.log(), mon.log()

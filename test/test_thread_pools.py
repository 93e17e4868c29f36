"""The nodes' BLAS/OpenMP limit (eps_ros.host.thread_pools), seen from a fresh process."""

import json
import os
import subprocess
import sys

import pytest

from eps_ros.host.thread_pools import LOAD_TIME

PROBE = """
import json, numpy
from threadpoolctl import threadpool_info
from eps_ros.host.thread_pools import limit_thread_pools
before = [p["num_threads"] for p in threadpool_info()]
held = limit_thread_pools()
after = [p["num_threads"] for p in threadpool_info()]
loaded = {p["filepath"] for p in threadpool_info()}
import scipy.linalg         # scipy's own OpenBLAS, loaded after the limit (as in a node)
later = [p["num_threads"] for p in threadpool_info() if p["filepath"] not in loaded]
print(json.dumps({"before": before, "after": after, "later": later}))
"""


def pools(value):
    # as a user's shell starts a node: none of the variables the limit sets (this test
    # process has them, from conftest's own limit)
    env = {k: v for k, v in os.environ.items() if k not in ("EPS_ROS_BLAS_THREADS", *LOAD_TIME)}
    if value is not None:
        env["EPS_ROS_BLAS_THREADS"] = value
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout)


@pytest.mark.parametrize("value,expected", [(None, 1), ("1", 1), ("2", 2)])
def test_every_pool_is_limited(value, expected):
    seen = pools(value)
    assert seen["after"], "numpy's BLAS pool is visible to threadpoolctl"
    assert all(n == min(expected, b) for n, b in zip(seen["after"], seen["before"]))
    # a pool loaded after the limit (scipy's OpenBLAS) is held to it as well
    assert seen["later"] and all(n == min(expected, os.cpu_count()) for n in seen["later"])


def test_zero_leaves_the_pools_alone():
    seen = pools("0")
    assert seen["after"] == seen["before"]


def test_a_bad_value_stops_a_node_with_one_line(simulator_exe):
    env = dict(os.environ, EPS_ROS_BLAS_THREADS="many")
    run = subprocess.run([simulator_exe], env=env, capture_output=True, text=True, timeout=60)
    assert run.returncode == 1
    assert "cannot start: EPS_ROS_BLAS_THREADS must be a whole number" in run.stderr
    assert "Traceback" not in run.stderr

"""A Dask client on its own host (a network namespace): search a system, print the lines.

Usage: cluster_client.py SCHEDULER SYSTEM.npy -- prints one JSON line: the path
count and each line's direction, index and stability.
"""

import json
import sys

import numpy as np

from eps_ros.cluster import chunk_runner
from eps_ros.dynamics.eps_system import EPSSystem
from eps_ros.dynamics.homotopy import Tracking
from eps_ros.dynamics.lie_algebra import LieAlgebra
from eps_ros.dynamics.steady_motions import steady_motions


def main():
    scheduler, path = sys.argv[1], sys.argv[2]
    data = np.load(path, allow_pickle=True).item()
    system = EPSSystem(LieAlgebra(data["c"]), data["inertia"],
                       data["constraints"])
    stats = Tracking()
    with chunk_runner(scheduler=scheduler, chunk=32) as runner:
        runner.client.wait_for_workers(1, timeout=60)
        found = steady_motions(system, run_chunks=runner, stats=stats)
    print(json.dumps({"paths": stats.paths, "lines": [
        [line.omega.tolist(), line.index, list(line.stability)] for line in found.lines]}))


if __name__ == "__main__":
    main()

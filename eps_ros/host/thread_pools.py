"""Keep BLAS / OpenMP thread pools from spinning on the small problems of one trajectory.

numpy's OpenBLAS starts a thread per core for matrix products and lets the threads
spin after each one; on the SO(n) steps of one trajectory (n <= 8) that cost more
than a core for nothing (suslov_son at 1 kHz: 129-146 % of a core, 30-41 % with one
thread).  The nodes and ``eps-ros simulate`` therefore limit every pool to
``EPS_ROS_BLAS_THREADS`` threads (default 1; 0 leaves the pools alone) with
threadpoolctl.  threadpoolctl reaches only the libraries loaded so far, and scipy
brings its own OpenBLAS, loaded with ``scipy.linalg`` (in a node: when an SO(n) pose
first moves, after the limit): so the standard variables those libraries read when
they load (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``) are set
to the same number too, which the node's own processes inherit as well.  The batch
paths (ensembles in ``bench/run.py``) do not call this and keep every core.
"""

from __future__ import annotations

import os

#: Environment variable: threads per BLAS/OpenMP pool in a node (0 = no limit).
ENV = "EPS_ROS_BLAS_THREADS"
#: What a BLAS or OpenMP library reads when it loads: a pool loaded after the limit.
LOAD_TIME = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def limit_thread_pools():
    """Limit the pools as ``EPS_ROS_BLAS_THREADS`` says; return threadpoolctl's limiter or None.

    Keep the returned object alive for as long as the limit should hold.
    """
    text = os.environ.get(ENV, "1").strip() or "1"
    try:
        threads = int(text)
    except ValueError:
        raise ValueError(f"{ENV} must be a whole number of threads (0 = no limit); "
                         f"got {text!r}") from None
    if threads <= 0:
        return None
    for name in LOAD_TIME:          # the pools loaded from now on
        os.environ[name] = str(threads)
    from threadpoolctl import threadpool_limits
    return threadpool_limits(limits=threads)

"""The system a command line names: ``--params-file`` and ``--set``, built and searched.

The same parameters and checks as the simulator's; a large system's steady motions
are searched with a progress report, on ``--workers`` local processes or the Dask
cluster at ``--scheduler`` when asked.  ``eps-ros analyze``, ``simulate``, ``monitor``
and ``fit`` all take their system from here.
"""

from __future__ import annotations

import sys
import time

from .dynamics import catalog
from .dynamics.errors import ModelError
from .dynamics.simulation import Simulation
from .dynamics.steady_search import find_steady_motions, runs_in_background, search_paths
from .host.parameter_policy import check
from .interrupt import INTERRUPTED
from .params_file import load_params_file, parse_assignment


def check_options(args):
    """Raise ModelError if --workers or --scheduler cannot work, before anything starts.

    The same checks as the simulator's ``steady_search.scheduler``, for every p: the
    address's form, then a scheduler's greeting there.
    """
    from .cluster import check_workers, greet
    check_workers(args.workers, "--workers")
    if args.scheduler is not None:
        try:
            greet(args.scheduler)
        except ModelError as exc:
            raise ModelError(f"--scheduler: {exc}") from None


def _parameters(args):
    params = {}
    if args.params_file:
        params.update(load_params_file(args.params_file))
    for text in args.set or []:
        name, value = parse_assignment(text)
        params[name] = value
    known = set(catalog.PARAMETER_BY_NAME)
    # node-only parameters (publish_rate, frame ids, ...) may share a params file
    return {k: check(k, v) for k, v in params.items() if k in known}


def simulation_from_args(args):
    """Return (Simulation, flat parameters) for the parsed command line."""
    params = catalog.defaults()
    params.update(_parameters(args))
    model = catalog.build(params)
    sim = Simulation(model, method=params["integration.method"], dt=params["integration.dt"],
                     initial_omega=params["initial.omega"],
                     steady=_search(model.system, getattr(args, "workers", 0),
                                    getattr(args, "scheduler", None)))
    return sim, params


def _search(system, workers=0, scheduler=None):
    """Return the system's SteadySet; a long search reports its progress on stderr.

    A long one runs on ``workers`` local processes or the cluster at ``scheduler``
    when asked (:mod:`eps_ros.cluster`); a short one always here.
    """
    if not runs_in_background(system):
        return find_steady_motions(system)
    paths = search_paths(system)
    from tqdm import tqdm
    started = time.monotonic()
    terminal = sys.stderr.isatty()
    if not terminal:
        print(f"{system.name}: p = {system.p}, tracking {paths} paths for its steady motions",
              file=sys.stderr, flush=True)
    from .cluster import chunk_runner
    with chunk_runner(workers, scheduler) as runner, \
            tqdm(total=100, file=sys.stderr, disable=not terminal, unit="%",
                 desc=f"steady motions ({paths} paths)",
                 bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}") as bar:
        def progress(fraction):
            if INTERRUPTED.is_set():
                raise KeyboardInterrupt
            bar.update(round(100 * fraction) - bar.n)
        if runner is not None:
            bar.write(f"{system.name}: on {runner.workers} Dask workers (scheduler "
                      f"{runner.client.scheduler.address})", file=sys.stderr)
        steady = find_steady_motions(system, progress=progress, run_chunks=runner)
    if not terminal:
        print(f"{system.name}: {len(steady.lines)} steady lines in "
              f"{time.monotonic() - started:.3g} s", file=sys.stderr, flush=True)
    return steady

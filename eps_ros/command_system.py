"""The system a command line names: ``--params-file`` and ``--set``, built and searched.

The same parameters and checks as the simulator's; a large system's steady motions
are searched with a progress report, on ``--workers`` local processes or the Dask
cluster at ``--scheduler`` when asked.  ``eps-ros analyze``, ``simulate``, ``monitor``
and ``fit`` all take their system from here.
"""

from __future__ import annotations

import os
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


def file_kind(path):
    """Return 'params' or 'custom' for a FILE argument, told apart by its content.

    A params file maps node names (or ``/**``) to ``ros__parameters``; a custom system
    file is a mapping of the custom system's keys with a ``basis`` or
    ``structure_constants``.  Anything else is one ModelError saying both.
    """
    from .dynamics.bounded_yaml import load_yaml
    from .dynamics.custom_system import KEYS
    try:
        doc = load_yaml(path, "FILE")
    except ModelError:
        if not os.path.isfile(path):
            raise ModelError(f"FILE {path}: no such file") from None
        doc = "not valid YAML"
    if isinstance(doc, dict) and doc:
        if any(isinstance(v, dict) and "ros__parameters" in v for v in doc.values()):
            return "params"
        if set(doc) <= KEYS and ({"basis", "structure_constants"} & set(doc)):
            return "custom"
    what = doc if isinstance(doc, str) else f"a YAML {type(doc).__name__}"
    raise ModelError(f"FILE {path} ({what}) is neither a params file (node names or /** "
                     "mapping to ros__parameters) nor a custom system file (keys "
                     f"{', '.join(sorted(KEYS))}, with basis or structure_constants)")


def given_parameters(args):
    """Return every parameter the command line gives (FILE, --params-file, --set), unchecked.

    Later ones win; node-only names (publish_rate, sensor.rotation, ...) included.
    """
    params = {}
    given = getattr(args, "file", None)
    kind = file_kind(given) if given else None
    if kind == "params":
        params.update(load_params_file(given))
    if args.params_file:
        params.update(load_params_file(args.params_file))
    if kind == "custom":        # the file is the system, whatever the params files say
        params.update({"system": "custom", "custom.file": given})
    for text in args.set or []:
        name, value = parse_assignment(text)
        params[name] = value
    return params


def _parameters(args):
    known = set(catalog.PARAMETER_BY_NAME)
    # node-only parameters (publish_rate, frame ids, ...) may share a params file
    return {k: check(k, v) for k, v in given_parameters(args).items() if k in known}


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

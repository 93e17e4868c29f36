"""make bench (forecast part): what one forecast costs, compiled and stepped in Python.

In one run, for each catalog system at its dt (and the Euler top at dt 1 ms): the
median wall time of one noise-free forecast over the default 30 s horizon from
its departure, with the model's path as one compiled loop (numba) and, as the
baseline in the same command, stepped by the method in Python (no numba); one
50-member forecast under process noise; and ``reversal_events`` with the default
forecasts against ``horizon=0`` on 60 s of the Euler top and on 30 s of the free
so(4) body under process noise 0.05 (issue 47's figures).  Writes
bench/results/forecast.json.  Usage: python bench/forecast.py [--repeats 7]
"""

import argparse
import json
import os
import platform
import statistics
import time

from eps_ros import dynamics as eps
from eps_ros.dynamics.description import read_description
from eps_ros.dynamics.forecast import Forecaster
from eps_ros.dynamics.integrators import compiled

HERE = os.path.dirname(os.path.abspath(__file__))
SYSTEMS = [("suslov", {}, 0.01), ("chaplygin_sleigh", {}, 0.01), ("euler_top", {}, 0.01),
           ("euler_top", {}, 0.001), ("caratheodory_sleigh", {}, 0.01),
           ("suslov_son", {}, 0.01)]


def departure(name, params, dt, noise=0.0):
    """Return (lines, detector fork, t, omega) at the first departure of a default run."""
    model = eps.catalog_model(name, params)
    path = eps.trajectory(model, 40.0, dt=dt, process_noise=noise, seed=2)
    lines = read_description(path.description)
    detector = eps.ReversalDetector(lines)
    for t, omega in zip(path.t, path.omega):
        if any(e.kind == "departure" for e in detector.observe_state(t, omega)):
            return lines, detector, float(t), omega
    raise RuntimeError(f"{name}: no departure in 40 s")


def timed(job, repeats):
    """Return the median wall seconds of ``job()`` over ``repeats`` calls (after one warm-up)."""
    job()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        job()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def one_forecast(lines, detector, t, omega, members=1):
    forecaster = Forecaster(30.0, members)
    return lambda: forecaster.forecast(detector.fork(t), t, omega)


def library(model, seconds, noise, repeats):
    path = eps.trajectory(model, seconds, process_noise=noise, seed=5)
    on = timed(lambda: eps.reversal_events(path), repeats)
    off = timed(lambda: eps.reversal_events(path, horizon=0), repeats)
    return {"events": len(eps.reversal_events(path)), "with_forecasts_s": on,
            "without_s": off, "ratio": on / off}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    rows = []
    for name, params, dt in SYSTEMS:
        lines, detector, t, omega = departure(name, params, dt)
        fast = timed(one_forecast(lines, detector, t, omega), args.repeats)
        saved = compiled._path[:]
        compiled._path[:] = [None]          # as without numba: the method's own steps
        try:
            slow = timed(one_forecast(lines, detector, t, omega), max(1, args.repeats // 3))
        finally:
            compiled._path[:] = saved
        rows.append({"system": name, "dt": dt, "compiled_ms": 1e3 * fast,
                     "python_ms": 1e3 * slow, "speedup": slow / fast})
        print(f"{name:20s} dt {dt:<6g} one forecast: compiled {1e3 * fast:7.2f} ms, "
              f"python steps {1e3 * slow:8.1f} ms ({slow / fast:.0f}x)")
    lines, detector, t, omega = departure("chaplygin_sleigh", {}, 0.01, noise=0.02)
    noisy = timed(one_forecast(lines, detector, t, omega, members=50), args.repeats)
    print(f"chaplygin_sleigh under noise 0.02: one 50-member forecast {1e3 * noisy:.1f} ms")
    euler = library(eps.catalog_model("euler_top"), 60.0, 0.0, 3)
    print(f"reversal_events, 60 s Euler top: {euler['with_forecasts_s']:.3f} s with its "
          f"forecasts, {euler['without_s']:.3f} s without ({euler['ratio']:.2f}x)")
    so4 = library(eps.catalog_model("custom", {"custom.file": os.path.join(
        HERE, "..", "config", "systems", "free_so4.yaml")}), 30.0, 0.05, 1)
    print(f"reversal_events, 30 s free so(4) under noise 0.05: {so4['with_forecasts_s']:.2f} s "
          f"with its forecasts, {so4['without_s']:.2f} s without ({so4['events']} events)")
    result = {"machine": f"{platform.machine()} {os.cpu_count()} cores, "
                         f"Python {platform.python_version()}",
              "numba": compiled.available(), "one_forecast": rows,
              "fifty_members_ms": 1e3 * noisy, "euler_top_60s": euler, "free_so4_30s_noisy": so4}
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", "forecast.json"), "w") as fh:
        json.dump(result, fh, indent=2)


if __name__ == "__main__":
    main()

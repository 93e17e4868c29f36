"""The commands of ``eps-ros``: analyze, simulate and run (:mod:`eps_ros.cli` parses them)."""

from __future__ import annotations

import csv
import json
import sys

from .command_system import simulation_from_args
from .dynamics.errors import ModelError


def _analyze(args):
    from .dynamics.description import describe
    sim, params = simulation_from_args(args)
    doc = describe(sim, parameters=params)
    if args.json:
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(f"system {doc['system']}: n = {doc['n']}, p = {doc['p']}, labels {doc['labels']}")
    if doc["all_steady"]:
        print("every motion is steady (the reduced field vanishes identically)")
    for k, s in enumerate(doc["steady_motions"]):
        eig = ", ".join(f"{re:+.6g}{im:+.6g}i" for re, im in s["eigenvalues"])
        print(f"SLSM {k}: direction {[round(x, 9) for x in s['direction']]}")
        print(f"  eigenvalues [{eig}]  u = {s['unstable']}  s = {s['stable']}  "
              f"index {s['index']}  asymptotically stable: {s['asymptotically_stable']}"
              + ("  DEGENERATE" if s["degenerate"] else ""))
    for k, f in enumerate(doc["families"]):
        kind = "linear" if f["linear"] else "not linear"
        print(f"family {k}: dimension {f['dimension']} (as a set of lines), degree {f['degree']}, "
              f"{kind}" + ("" if f["certified"] else " (trace test not passed)"))
        for v in f["span"] or []:
            print(f"  span {[round(x, 9) for x in v]}")
        if not f["real_points"]:
            print("  no real point found (a complex family)")
        for w, st, sr in zip(f["real_points"], f["stability"], f["stability_reversed"]):
            print(f"  point {[round(x, 6) for x in w]}: {st}, reversed {sr}")
    if doc["undecomposed_points"]:
        print(f"note: {doc['undecomposed_points']} singular witness points lie on no family "
              "found (a multiple family is not decomposed: one may be missing)")
    if doc["theorem3"] is None:
        print(f"index sum {doc['index_sum']}, Euler characteristic of S^(p-1) "
              f"{doc['euler_characteristic']}")
    else:
        print(f"Theorem 3 (index sum) does not apply: {doc['theorem3']}")
    return 0


def _simulate(args):
    from .host.thread_pools import limit_thread_pools
    pools = limit_thread_pools()  # noqa: F841 (one trajectory: small matrices, one thread)
    from .dynamics.arguments import grid, real
    rate = real("--output-rate", args.output_rate, 0.0)
    real("--duration", args.duration, 0.0)          # before the model is built and searched
    sim, _ = simulation_from_args(args)
    steps, _ = grid(args.duration, sim.dt, 1)
    every = max(1, int(round(1.0 / (rate * sim.dt)))) if rate else 1
    out = open(args.output, "w", newline="", encoding="utf-8") if args.output else sys.stdout
    try:
        writer = csv.writer(out)
        pose_cols = list(sim.pose.columns) if sim.pose is not None else []
        writer.writerow(["t", *sim.system.labels, "energy", *pose_cols])

        def row():
            pose = list(sim.pose.values()) if sim.pose is not None else []
            writer.writerow([repr(sim.t), *map(repr, sim.omega.tolist()), repr(sim.energy),
                             *map(repr, pose)])
        row()
        done = 0
        while done < steps:
            k = min(every, steps - done)
            sim.step(k)
            done += k
            if not sim.is_finite():
                raise ModelError(f"the state became non-finite at t = {sim.t:g}; reduce dt")
            row()
    finally:
        if out is not sys.stdout:
            out.close()
    return 0


def _run(args):
    from .launcher import run_nodes
    if not args.params_file:
        raise ModelError("eps-ros run needs --params-file (e.g. config/suslov.yaml)")
    _analyze(args)
    sys.stdout.flush()
    return run_nodes(args.params_file, args.ros_args, args.recordings)


def _monitor(args):
    from .recording_commands import monitor
    return monitor(args)


def _fit(args):
    from .recording_commands import fit
    return fit(args)


#: What each command runs.
COMMANDS = {"analyze": _analyze, "simulate": _simulate, "run": _run, "monitor": _monitor,
            "fit": _fit}

"""make bench: the steady-motion search at scale, against its predecessor and Bertini 2.

Writes bench/results/steady.json and prints the Markdown tables of docs/benchmarks.md.

- targets: random so(6)/so(7) systems with random constraints, p = 10 .. 15, wall
  time of ``steady_motions`` (the complete search: paths, polishing, linearisation);
  the common-step tracker it replaced (kept as test/reference_homotopy.py) where it
  finishes in minutes, for the ratio.
- agreement: 50 random systems per p = 3..8 (test/random_systems.random_system), same lines
  as the reference tracker; the catalog's systems.
- peer: Bertini 2 (PyPI ``bertini``, ZeroDim Cauchy double precision, total degree) on
  the same square system (the EPS system's q equations times one real random
  (q-1) x q matrix, dehomogenised at the last coordinate), p = 4..8 (its time grows
  ~10x per p: p = 8 takes minutes): wall time, paths per second, finite end points,
  real lines after the same polishing.

- cluster (``--cluster``, also written by the full run): the same search on Dask
  (eps_ros.cluster) with 1 and 2 local worker processes against one process for
  p = 12..15 (search time; the cluster is started before), p = 17 end to end with 2
  workers (cluster start included), and the task overhead: an empty task's round
  trip and one chunk of MIN_CHUNK paths.  Writes bench/results/cluster.json.

- families (``--families``, also in the full run): ``steady_motions`` with the
  decomposition of families against the isolated-only search on the same systems:
  a symmetric top, the free so(4) and so(5) bodies, a free so(5) body with a random
  inertia, and random constrained so(5)/so(6) systems p = 3..10 (where it must find nothing).

Usage: python bench/steady.py [--quick] [--no-bertini] [--no-reference] [--cluster]
       [--families]
"""

import argparse
import json
import os
import sys
import time

import numpy as np
from scipy.linalg import null_space

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "test"))
sys.path.insert(0, HERE)

import reference_homotopy  # noqa: E402
from node import write_results  # noqa: E402
from random_systems import random_spd, random_system  # noqa: E402
from reference_homotopy import same_lines  # noqa: E402

from eps_ros.dynamics import catalog, homotopy  # noqa: E402
from eps_ros.dynamics.eps_system import EPSSystem  # noqa: E402
from eps_ros.dynamics.lie_algebra import LieAlgebra  # noqa: E402
from eps_ros.dynamics.steady_motions import (  # noqa: E402
    _describe,
    _reduced_problem,
    steady_motions,
)


def constrained(p, seed):
    """Return a random so(k) system with p degrees of freedom (k = 5 to p = 9, 6 to 14, 7)."""
    rng = np.random.default_rng(seed)
    k = 5 if p <= 9 else 6 if p <= 14 else 7
    algebra = LieAlgebra.so(k)
    n = algebra.n
    return EPSSystem(algebra, random_spd(rng, n), rng.standard_normal((n - p, n)),
                     name=f"so({k}), p = {p}")


def timed(f, *args, **kwargs):
    t0 = time.perf_counter()
    out = f(*args, **kwargs)
    return out, time.perf_counter() - t0


def targets(ps, reference_up_to):
    rows = []
    for p in ps:
        sysm = constrained(p, seed=p)
        stats = homotopy.Tracking()
        steady, seconds = timed(steady_motions, sysm, stats=stats)
        row = {"system": sysm.name, "p": p, "paths": stats.paths, "seconds": seconds,
               "paths_per_second": stats.paths / seconds, "lines": len(steady.lines),
               "steps_per_path": stats.steps / stats.paths, "nonsingular": stats.nonsingular,
               "endgame": stats.endgame, "singular": stats.singular, "failed": stats.failed,
               "index_sum": steady.index_sum}
        if p <= reference_up_to:
            old, old_seconds = timed(reference_homotopy.real_projective_solutions, sysm.Q)
            new = [line.z / np.linalg.norm(line.z) for line in steady.lines]
            row.update(reference_seconds=old_seconds, speedup=old_seconds / seconds,
                       same_as_reference=same_lines(new, old))
        rows.append(row)
        print(row, flush=True)
    return rows


def agreement(samples):
    rows = []
    for p in range(3, 9):
        rng = np.random.default_rng(5000 + p)
        agree, new_s, old_s, lines = 0, 0.0, 0.0, 0
        for _ in range(samples):
            sysm = random_system(rng, p)
            new, t_new = timed(homotopy.real_projective_solutions, sysm.Q)
            old, t_old = timed(reference_homotopy.real_projective_solutions, sysm.Q)
            agree += same_lines(new, old)
            new_s, old_s, lines = new_s + t_new, old_s + t_old, lines + len(new)
        rows.append({"p": p, "systems": samples, "same_lines": agree, "lines": lines,
                     "seconds": new_s, "reference_seconds": old_s,
                     "speedup": old_s / new_s})
        print(rows[-1], flush=True)
    return rows


def catalog_rows():
    rows = []
    for name in catalog.SYSTEMS:
        if name == "custom":
            continue
        sysm = catalog.build(catalog.defaults() | {"system": name}).system
        # best of 3: milliseconds, and the first call of a process pays for imports
        steady, seconds = min((timed(steady_motions, sysm) for _ in range(3)),
                              key=lambda r: r[1])
        W = null_space(sysm.D, rcond=1e-12) if np.any(sysm.D) else np.eye(sysm.p)
        P = np.einsum("aij,ib,jc->abc", sysm.Q, W, W)      # the problem steady_motions solves
        old_seconds = min(timed(reference_homotopy.real_projective_solutions, P)[1]
                          for _ in range(3))
        rows.append({"system": name, "p": sysm.p, "lines": len(steady.lines),
                     "seconds": seconds, "reference_seconds": old_seconds})
        print(rows[-1], flush=True)
    return rows


def bertini_square(S):
    """Return a Bertini system for S(y, y) = 0, S real (q-1, q, q), at y_q = 1."""
    import bertini as pb
    from bertini.function_tree.symbol import Float
    r, q, _ = S.shape
    x = [pb.Variable(f"x{i}") for i in range(q - 1)]
    system = pb.System()
    for k in range(r):
        f = None
        for i in range(q):
            for j in range(i, q):
                c = Float(repr(float(S[k, i, j] * (1.0 if i == j else 2.0))))
                term = c if i == j == q - 1 else c * x[i] if j == q - 1 else c * x[i] * x[j]
                f = term if f is None else f + term
        system.add_function(f)
    system.add_variable_group(pb.VariableGroup(x))
    system.homogenize()
    system.auto_patch()
    return system


def peer(ps):
    import bertini as pb
    rows = []
    for p in ps:
        sysm = constrained(p, seed=p)
        P = 0.5 * (sysm.Q + sysm.Q.transpose(0, 2, 1))
        P = P / np.abs(P).max()
        rng = np.random.default_rng(p)
        S = np.einsum("kl,lij->kij", rng.standard_normal((p - 1, p)), P)
        stats = homotopy.Tracking()
        ends, ours = timed(homotopy.track_all, S, stats=stats)
        our_lines = homotopy.real_lines(P, ends)
        system, build = timed(bertini_square, S)
        solver = pb.nag_algorithm.ZeroDimCauchyDoublePrecisionTotalDegree(system)
        _, theirs = timed(solver.solve)
        points = []
        for s in solver.solutions():
            d = np.asarray(system.dehomogenize_point(s), dtype=complex)
            points.append(np.append(d, 1.0))
        points = np.array(points)
        finite = np.isfinite(points).all(axis=1) & (np.abs(points).max(axis=1) < 1e8)
        their_lines = homotopy.real_lines(P, points[finite])
        rows.append({"p": p, "paths": stats.paths, "eps_ros_seconds": ours,
                     "eps_ros_paths_per_second": stats.paths / ours,
                     "eps_ros_finite": int(np.isfinite(ends).all(axis=1).sum()),
                     "eps_ros_lines": len(our_lines),
                     "bertini_seconds": theirs, "bertini_build_seconds": build,
                     "bertini_paths_per_second": stats.paths / theirs,
                     "bertini_finite": int(finite.sum()), "bertini_lines": len(their_lines),
                     "same_lines": same_lines(our_lines, their_lines),
                     "ratio": theirs / ours})
        print(rows[-1], flush=True)
    return rows


def isolated_only(system):
    """Return the search before families were decomposed: the homotopy's real lines."""
    W, P = _reduced_problem(system)
    return [_describe(system, W @ y) for y in homotopy.real_projective_solutions(P)]


def free_body(J):
    """Return the free so(n) body M = J Omega + Omega J (Manakov): inertia J_i + J_j on E_ij."""
    n = len(J)
    return EPSSystem(LieAlgebra.so(n), np.diag([J[i] + J[j] for i in range(n)
                                                for j in range(i + 1, n)]),
                     name=f"free so({n}), J = {tuple(J)}")


def family_systems():
    """Systems with families: the textbook cases and a generic free so(5) body."""
    rng = np.random.default_rng(10)
    return [EPSSystem(LieAlgebra.so(3), np.diag([1.0, 1.0, 2.0]), name="symmetric top"),
            free_body([1.0, 2.0, 3.5, 5.0]), free_body([1.0, 2.0, 3.5, 5.0, 7.5]),
            EPSSystem(LieAlgebra.so(5), random_spd(rng, 10), name="so(5) free, random I")]


def families(generic=5):
    """Return rows of the decomposition's cost: with families against the isolated-only search.

    On systems with families (the whole steady set), and on random generic systems
    p = 3..10 (:func:`constrained`, ``generic`` per p), where it must find nothing.
    """
    rows = []
    for system in family_systems():
        stats = homotopy.Tracking()
        steady, seconds = timed(steady_motions, system, stats=stats)
        alone, alone_s = timed(isolated_only, system)
        rows.append({"system": system.name, "p": system.p, "seconds": seconds,
                     "isolated_only_s": alone_s, "ratio": seconds / alone_s,
                     "lines": len(steady.lines), "isolated_only_lines": len(alone),
                     "families": [[f.dimension, f.degree, bool(f.linear), len(f.points)]
                                  for f in steady.families],
                     "ends": [stats.nonsingular, stats.endgame, stats.singular, stats.failed]})
        print(rows[-1], flush=True)
    for p in range(3, 11):
        with_f = alone_t = 0.0
        found = 0
        for k in range(generic):
            system = constrained(p, 31 + k)
            steady, seconds = timed(steady_motions, system)
            _, alone_s = timed(isolated_only, system)
            with_f, alone_t, found = with_f + seconds, alone_t + alone_s, found + len(
                steady.families)
        rows.append({"system": f"{generic} random generic systems", "p": p, "seconds": with_f,
                     "isolated_only_s": alone_t, "ratio": with_f / alone_t, "families": found})
        print(rows[-1], flush=True)
    return rows


def families_markdown(rows):
    """Return the Markdown table of :func:`families`."""
    out = ["| system | p | with families [s] | isolated only [s] | ratio | found |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        if isinstance(r["families"], int):
            found = f"{r['families']} families"
        else:
            groups = {}
            for d, g, lin, k in r["families"]:
                kind = f"dim {d} " + ("linear" if lin else f"deg {g}") + \
                    ("" if k else " (no real point)")
                groups[kind] = groups.get(kind, 0) + 1
            found = f"{r['lines']} lines (isolated-only: {r['isolated_only_lines']}); " + \
                ", ".join(f"{n} x {kind}" for kind, n in groups.items())
        out.append(f"| {r['system']} | {r['p']} | {r['seconds']:.2f} | "
                   f"{r['isolated_only_s']:.2f} | {r['ratio']:.2f} | {found} |")
    return "\n".join(out)


def node_start(repeats=3):
    """Wall seconds from starting the simulator to its first eps/state and its lines.

    Baseline in the same run: the Suslov top (one line, searched before it starts).
    The difference is what a large system adds to the start; the rest is Python,
    rclpy and DDS discovery.
    """
    import json
    import signal
    import subprocess
    import tempfile
    from pathlib import Path

    import rclpy
    from large_systems import so6_system_file
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE)
    simulator = os.path.join(os.path.dirname(sys.executable), "simulator")
    folder = Path(tempfile.mkdtemp())
    cases = {"suslov": [], "custom so(6), p = 10": ["system:=custom", "custom.file:=" + str(
        so6_system_file(folder / "p10.yaml", 10, seed=10))],
        "custom so(6), p = 12": ["system:=custom", "custom.file:=" + str(
            so6_system_file(folder / "p12.yaml", 12))]}
    rclpy.init()
    node = rclpy.create_node("bench_steady_start")
    rows = []
    for name, params in cases.items():
        runs = []
        for k in range(repeats):
            ns = f"/start{k}"
            seen = {"state": None, "description": None, "complete": None}

            def on_state(_msg, seen=seen):
                seen["state"] = seen["state"] or time.monotonic()

            def on_description(msg, seen=seen):
                now = time.monotonic()
                seen["description"] = seen["description"] or now
                if not json.loads(msg.data).get("pending"):
                    seen["complete"] = seen["complete"] or now

            subs = [node.create_subscription(JointState, f"{ns}/eps/state", on_state, 10),
                    node.create_subscription(String, f"{ns}/eps/description", on_description,
                                             latched)]
            t0 = time.monotonic()
            proc = subprocess.Popen([simulator, "--ros-args", "-r", f"__ns:={ns}",
                                     *[a for p in params for a in ("-p", p)]],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            end = t0 + 120
            while time.monotonic() < end and not (seen["state"] and seen["complete"]):
                rclpy.spin_once(node, timeout_sec=0.01)
            proc.send_signal(signal.SIGINT)
            proc.wait(10)
            for sub in subs:
                node.destroy_subscription(sub)
            runs.append({key: (value - t0 if value else None) for key, value in seen.items()})
        med = {key: float(np.median([r[key] for r in runs])) for key in runs[0]}
        rows.append({"system": name, "first_state_s": med["state"],
                     "first_description_s": med["description"],
                     "complete_description_s": med["complete"], "runs": runs})
        print(rows[-1], flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    base = rows[0]["first_state_s"]
    for row in rows:
        row["first_state_after_baseline_s"] = row["first_state_s"] - base
    return rows


def _lines_equal(a, b):
    return len(a.lines) == len(b.lines) and all(
        np.max(np.abs(x.omega - y.omega)) <= 1e-12 and x.index == y.index and
        x.stability == y.stability for x, y in zip(a.lines, b.lines))


def cluster(ps=(12, 13, 14, 15), big=17):
    """Return the Dask rows: 1 and 2 workers against one process, p = big end to end."""
    from eps_ros.cluster import MIN_CHUNK, chunk_runner
    rows, systems = [], {p: constrained(p, seed=p) for p in ps}
    here = {}
    for p, system in systems.items():
        here[p] = timed(steady_motions, system)
        print(f"p = {p}: one process {here[p][1]:.1f} s", flush=True)
    overhead = {}
    for workers in (1, 2):
        started = time.perf_counter()
        with chunk_runner(workers=workers) as runner:
            up = time.perf_counter() - started
            if workers == 2:
                client = runner.client
                client.submit(int, 0, pure=False).result()
                t0 = time.perf_counter()
                for k in range(50):
                    client.submit(int, k, pure=False).result()
                overhead["empty_task_ms"] = (time.perf_counter() - t0) / 50 * 1e3
                P = _problem(systems[ps[0]])
                t0 = time.perf_counter()
                client.submit(homotopy.track_chunk, P, 0, (0, MIN_CHUNK), tol=1e-9,
                              pure=False).result()
                overhead["chunk_ms"] = (time.perf_counter() - t0) * 1e3
                overhead["chunk_paths"] = MIN_CHUNK
            for p, system in systems.items():
                there, seconds = timed(steady_motions, system, run_chunks=runner)
                paths = 2 ** (p - 1)
                rows.append({"p": p, "workers": workers, "paths": paths,
                             "one_process_s": here[p][1], "seconds": seconds,
                             "speedup": here[p][1] / seconds, "cluster_start_s": up,
                             "chunks": len(runner.spans(paths)),
                             "same_lines": _lines_equal(here[p][0], there)})
                print(f"p = {p}, {workers} workers: {seconds:.1f} s "
                      f"({rows[-1]['speedup']:.2f}x)", flush=True)
    started = time.perf_counter()
    with chunk_runner(workers=2) as runner:
        stats = homotopy.Tracking()
        found = steady_motions(constrained(big, seed=big), run_chunks=runner, stats=stats)
    seconds = time.perf_counter() - started
    whole = {"p": big, "workers": 2, "paths": stats.paths, "seconds": seconds,
             "paths_per_second": stats.paths / seconds, "lines": len(found.lines),
             "index_sum": found.index_sum, "euler_characteristic": found.euler_characteristic}
    one, two = plain_processes(ps[-1])
    ceiling = {"p": ps[-1], "one_process_s": one, "two_processes_s": two, "speedup": one / two}
    return {"rows": rows, "end_to_end": whole, "overhead": overhead, "ceiling": ceiling,
            "worker_memory": worker_memory()}


def _peak_rss_bytes():
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024    # Linux: kB


def worker_memory(p=13):
    """Return a local worker's peak resident size while it tracks p's chunks (1024 paths each).

    The figure behind ``eps_ros.cluster.WORKER_MEMORY``, the per-worker share of the
    memory bound on ``--workers``.
    """
    from eps_ros.cluster import WORKER_MEMORY, chunk_runner
    with chunk_runner(workers=1) as runner:
        idle = max(runner.client.run(_peak_rss_bytes).values())
        steady_motions(constrained(p, seed=p), run_chunks=runner)
        peak = max(runner.client.run(_peak_rss_bytes).values())
    return {"p": p, "idle_rss_mb": idle / 2 ** 20, "peak_rss_mb": peak / 2 ** 20,
            "bound_mb": WORKER_MEMORY / 2 ** 20, "bound_over_peak": WORKER_MEMORY / peak}


def _track_spans(args):
    """Track the chunks ``spans`` of (P, seed 0) in this process (one BLAS thread)."""
    from eps_ros.host.thread_pools import limit_thread_pools
    P, spans = args
    pools = limit_thread_pools()  # noqa: F841
    for span in spans:
        homotopy.track_chunk(P, 0, span, tol=1e-9)     # the search's chunk: tracked, polished


def plain_processes(p, chunk=1024):
    """Return (one process, two processes) seconds for the chunks alone, no Dask.

    What two cores of this machine give two processes of the same chunks: the
    ceiling a cluster of two workers can reach.
    """
    import multiprocessing
    P = _problem(constrained(p, seed=p))
    spans = homotopy.chunk_spans(2 ** (p - 1), chunk)
    context = multiprocessing.get_context("spawn")
    seconds = []
    for split in ([spans], [spans[0::2], spans[1::2]]):
        with context.Pool(len(split)) as pool:
            t0 = time.perf_counter()
            pool.map(_track_spans, [(P, part) for part in split])
            seconds.append(time.perf_counter() - t0)
    return seconds


def _problem(system):
    """Return the homotopy's coefficient tensor P of ``system``, scaled as the search does."""
    from eps_ros.dynamics.steady_motions import _reduced_problem
    return homotopy.normalized(_reduced_problem(system)[1])


def cluster_markdown(doc):
    out = ["| p | paths | one process [s] | 1 worker [s] | 2 workers [s] | speed-up 1 / 2 "
           "workers | chunks (2 workers) | same lines |", "|---|---|---|---|---|---|---|---|"]
    by = {(r["p"], r["workers"]): r for r in doc["rows"]}
    for p in sorted({r["p"] for r in doc["rows"]}):
        one, two = by[(p, 1)], by[(p, 2)]
        out.append(f"| {p} | {one['paths']} | {one['one_process_s']:.1f} | {one['seconds']:.1f} "
                   f"| {two['seconds']:.1f} | {one['speedup']:.2f}x / {two['speedup']:.2f}x | "
                   f"{two['chunks']} | {one['same_lines'] and two['same_lines']} |")
    w, o = doc["end_to_end"], doc["overhead"]
    out += ["", f"p = {w['p']} end to end on {w['workers']} workers (cluster start included): "
            f"{w['paths']} paths in {w['seconds']:.0f} s, {w['paths_per_second']:.0f} paths/s, "
            f"{w['lines']} lines, index sum {w['index_sum']} = chi {w['euler_characteristic']}.",
            f"Task overhead: an empty task's round trip {o['empty_task_ms']:.2f} ms; one chunk "
            f"of {o['chunk_paths']} paths {o['chunk_ms']:.0f} ms."]
    if "ceiling" in doc:
        c = doc["ceiling"]
        out.append(f"Two plain processes (no Dask) tracking the same chunks of p = {c['p']}: "
                   f"{c['one_process_s']:.1f} s in one, {c['two_processes_s']:.1f} s in two, "
                   f"{c['speedup']:.2f}x: what two cores give here.")
    if "worker_memory" in doc:
        m = doc["worker_memory"]
        out.append(f"A local worker's resident size: {m['idle_rss_mb']:.0f} MB started, "
                   f"{m['peak_rss_mb']:.0f} MB at its peak tracking p = {m['p']}; the --workers "
                   f"bound counts {m['bound_mb']:.0f} MB each ({m['bound_over_peak']:.2f}x).")
    return "\n".join(out)


def markdown(doc):
    out = ["| system | p | paths | wall [s] | paths/s | lines | steps/path | ends: regular / "
           "endgame / singular / failed | common-step tracker [s] | speed-up |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in doc["targets"]:
        ref = f"{r['reference_seconds']:.1f}" if "reference_seconds" in r else "—"
        sp = f"{r['speedup']:.0f}x" if "speedup" in r else "—"
        out.append(f"| {r['system']} | {r['p']} | {r['paths']} | {r['seconds']:.2f} | "
                   f"{r['paths_per_second']:.0f} | {r['lines']} | {r['steps_per_path']:.0f} | "
                   f"{r['nonsingular']} / {r['endgame']} / {r['singular']} / {r['failed']} | "
                   f"{ref} | {sp} |")
    if doc.get("peer"):
        out += ["", "| p | paths | eps_ros [s] | Bertini 2 [s] | Bertini / eps_ros | paths/s "
                "eps_ros / Bertini | finite ends eps_ros / Bertini | real lines eps_ros / "
                "Bertini | same lines |", "|---|---|---|---|---|---|---|---|---|"]
        for r in doc["peer"]:
            out.append(f"| {r['p']} | {r['paths']} | {r['eps_ros_seconds']:.3f} | "
                       f"{r['bertini_seconds']:.3f} | {r['ratio']:.0f}x | "
                       f"{r['eps_ros_paths_per_second']:.0f} / "
                       f"{r['bertini_paths_per_second']:.1f} | "
                       f"{r['eps_ros_finite']} / {r['bertini_finite']} | "
                       f"{r['eps_ros_lines']} / {r['bertini_lines']} | {r['same_lines']} |")
    if doc.get("agreement"):
        out += ["", "| p | random systems | same lines as the common-step tracker | lines | "
                "eps_ros [s] | common-step [s] | speed-up |", "|---|---|---|---|---|---|---|"]
        for r in doc["agreement"]:
            out.append(f"| {r['p']} | {r['systems']} | {r['same_lines']} | {r['lines']} | "
                       f"{r['seconds']:.2f} | {r['reference_seconds']:.2f} | "
                       f"{r['speedup']:.1f}x |")
    out += ["", "| simulator started with | first eps/state [s] | its lines complete [s] | "
            "first state later than the Suslov top's [s] |", "|---|---|---|---|"]
    for r in doc["node_start"]:
        out.append(f"| {r['system']} | {r['first_state_s']:.2f} | "
                   f"{r['complete_description_s']:.2f} | "
                   f"{r['first_state_after_baseline_s']:+.2f} |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="p = 10, 12; 5 systems per p; peer to 8")
    ap.add_argument("--no-bertini", action="store_true")
    ap.add_argument("--no-reference", action="store_true",
                    help="skip the common-step tracker at p = 10 (about a minute)")
    ap.add_argument("--cluster", action="store_true", help="only the Dask rows")
    ap.add_argument("--families", action="store_true", help="only the decomposition's rows")
    ap.add_argument("--worker-memory", action="store_true",
                    help="only a local worker's peak resident size (the --workers bound)")
    args = ap.parse_args()
    if args.worker_memory:
        print(json.dumps(worker_memory(), indent=2))
        return
    if args.families:
        rows = families()
        write_results("families", {"families": rows})
        print(families_markdown(rows))
        return
    if args.cluster:
        doc = cluster()
        write_results("cluster", doc)
        print(cluster_markdown(doc))
        return
    ps = [10, 12] if args.quick else [10, 11, 12, 13, 14, 15]
    doc = {"targets": targets(ps, 0 if args.no_reference else 10),
           "agreement": agreement(5 if args.quick else 50),
           "catalog": catalog_rows(), "families": families()}
    if not args.no_bertini:
        # Bertini's time grows ~10x per p here (p = 8: ~5 minutes): p = 9 would take an hour
        doc["peer"] = peer(range(4, 8) if args.quick else range(4, 9))
    doc["node_start"] = node_start(1 if args.quick else 3)
    write_results("steady", doc)
    print(markdown(doc))
    print(families_markdown(doc["families"]))
    if not args.quick:
        clustered = cluster()
        write_results("cluster", clustered)
        print(cluster_markdown(clustered))


if __name__ == "__main__":
    main()

"""make bench: integrator speed and accuracy against scipy's solve_ivp, in one run.

Writes bench/results/engine.json and prints a Markdown table for docs/benchmarks.md.
Usage: python bench/run.py [--ensemble N] [--quick] [--only ensemble|single|drift|pools]
"""

import argparse
import json
import os
import platform
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

from eps_ros.dynamics import catalog
from eps_ros.dynamics.integrators import make_method

HERE = os.path.dirname(os.path.abspath(__file__))


def machine():
    import scipy
    return {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "platform": platform.platform()}


def reference(sysm, z0, T):
    sol = solve_ivp(lambda t, z: sysm.field(z), (0, T), z0, method="DOP853",
                    rtol=1e-13, atol=1e-14)
    return sol.y[:, -1]


def ivp(sysm, z0, T, rtol):
    return solve_ivp(lambda t, z: sysm.field(z), (0, T), z0, method="DOP853",
                     rtol=rtol, atol=rtol * 1e-2).y[:, -1]


def largest_dt(method, Z0, T, refs, target, start_steps):
    """Return (dt, err): the largest step T/N (N grown by 10%) whose final error is <= target."""
    steps = start_steps
    while True:
        dt = T / steps
        err = np.abs(method.integrate(Z0, dt, steps) - refs).max()
        if err <= target or dt < 1e-4:
            return dt, float(err)
        steps = int(steps * 1.1) + 1


def stacked(sysm, Z0, T, rtol):
    """Return the end of one solve_ivp call on all trajectories at once, and its nfev.

    The stacked system's right-hand side is one numpy field evaluation over the
    whole batch: what a numpy-fluent user writes instead of a loop.
    """
    p = sysm.p
    sol = solve_ivp(lambda t, y: sysm.field(y.reshape(-1, p)).ravel(), (0, T), Z0.ravel(),
                    method="DOP853", rtol=rtol, atol=rtol * 1e-2)
    return sol.y[:, -1].reshape(-1, p), int(sol.nfev)


def ensemble(sysm, count, T, sample, target=1e-9):
    """Batch integrators vs solve_ivp, each at its cheapest setting reaching ``target``.

    Peers: one solve_ivp call on the stacked system (the honest one), and a loop of
    solve_ivp calls (timed on ``sample`` trajectories and scaled).  The accuracy is
    the largest final error over ``sample`` trajectories against a DOP853 reference
    at rtol 1e-13.  rk8 runs on numpy and, with numba, as the compiled loop (its
    compilation timed apart, in a fresh cache).
    """
    from eps_ros.dynamics.integrators import compiled
    from eps_ros.dynamics.integrators.base import FixedStepMethod
    rng = np.random.default_rng(0)
    Z0 = rng.standard_normal((count, sysm.p))
    Z0 /= np.sqrt(sysm.energy(Z0))[:, None]
    refs = np.array([reference(sysm, Z0[k], T) for k in range(sample)])
    out = {"count": count, "T": T, "target": target, "ivp_sample": sample, "batch": {}}
    for rtol in np.logspace(-7, -13, 25):
        ivp_err = max(np.abs(ivp(sysm, Z0[k], T, rtol) - refs[k]).max() for k in range(sample))
        if ivp_err <= target:
            break
    t0 = time.perf_counter()
    for k in range(sample):
        ivp(sysm, Z0[k], T, rtol)
    loop_s = (time.perf_counter() - t0) * count / sample
    out.update(ivp_rtol=float(rtol), ivp_err=float(ivp_err), ivp_loop_s_extrapolated=loop_s)
    for srtol in np.logspace(-7, -13, 25):
        t0 = time.perf_counter()
        Zs, nfev = stacked(sysm, Z0, T, srtol)
        stacked_s = time.perf_counter() - t0
        stacked_err = np.abs(Zs[:sample] - refs).max()
        if stacked_err <= target:
            break
    out["stacked"] = {"rtol": float(srtol), "err": float(stacked_err), "nfev": nfev,
                      "s": stacked_s}
    for name, start_steps in (("rk8", 200), ("gauss6", 400), ("rk4", 4000)):
        method = make_method(name, sysm)
        dt, _ = largest_dt(method, Z0[:sample], T, refs, target, start_steps)
        steps = round(T / dt)
        t0 = time.perf_counter()
        Z = FixedStepMethod.integrate(method, Z0, T / steps, steps)     # the numpy batch
        batch_s = time.perf_counter() - t0
        out["batch"][name] = {"dt": T / steps, "batch_s": batch_s,
                              "err": float(np.abs(Z[:sample] - refs).max()),
                              "speedup": loop_s / batch_s, "vs_stacked": stacked_s / batch_s}
        if name == "rk8" and compiled.available():
            with tempfile.TemporaryDirectory() as cache:
                before = os.environ.get("XDG_CACHE_HOME")
                os.environ["XDG_CACHE_HOME"] = cache          # a cold compile, not a load
                t0 = time.perf_counter()
                kernel = compiled.ensemble_kernel(method)
                kernel(Z0[:2], T / steps, 1)
                compile_s = time.perf_counter() - t0
                if before is None:
                    del os.environ["XDG_CACHE_HOME"]
                else:
                    os.environ["XDG_CACHE_HOME"] = before
                import numba
                threads = numba.get_num_threads()
                for label, use in (("rk8 compiled, 1 thread", 1),
                                   (f"rk8 compiled, {threads} threads", threads)):
                    numba.set_num_threads(use)
                    runs = []
                    for _ in range(3):
                        t0 = time.perf_counter()
                        Zc = kernel(Z0, T / steps, steps)   # the compiled loop
                        runs.append(time.perf_counter() - t0)
                    out["batch"][label] = {
                        "dt": T / steps, "batch_s": min(runs), "runs_s": runs,
                        "compile_s": compile_s, "err": float(np.abs(Zc[:sample] - refs).max()),
                        "speedup": loop_s / min(runs), "vs_stacked": stacked_s / min(runs),
                        "threads": use}
                numba.set_num_threads(threads)
    return out


def single(sysm, T, target=1e-9):
    z0 = np.array([0.3, 1.0, 0.4])[: sysm.p]
    z0 = z0 / np.sqrt(sysm.energy(z0))
    ref = reference(sysm, z0, T)
    rows = {}
    for name in ("gauss4", "gauss6", "rk4", "rk8"):
        method = make_method(name, sysm)
        dt, err = largest_dt(method, z0, T, ref, target, start_steps=int(T / 0.5))
        steps = round(T / dt)
        t0 = time.perf_counter()
        method.integrate(z0, T / steps, steps)
        rows[name] = {"dt": T / steps, "err": err, "s_per_sim_s": (time.perf_counter() - t0) / T}
    for rtol in np.logspace(-8, -13, 11):
        t0 = time.perf_counter()
        z = ivp(sysm, z0, T, rtol)
        el = time.perf_counter() - t0
        err = np.abs(z - ref).max()
        if err <= target:
            break
    rows["solve_ivp_DOP853"] = {"rtol": float(rtol), "err": float(err), "s_per_sim_s": el / T}
    base = rows["solve_ivp_DOP853"]["s_per_sim_s"]
    for r in rows.values():
        r["ratio_vs_solve_ivp"] = r["s_per_sim_s"] / base
    return rows


def drift(sysm, steps, dt=0.01):
    z0 = np.array([0.3, 1.0, 0.4])[: sysm.p]
    out = {}
    for name in ("gauss4", "rk4"):
        m = make_method(name, sysm)
        t0 = time.perf_counter()
        z = m.integrate(z0, dt, steps)
        out[name] = {"steps": steps, "dt": dt,
                     "relative_drift": float(sysm.energy(z) / sysm.energy(z0) - 1.0),
                     "us_per_step": (time.perf_counter() - t0) / steps * 1e6}
    return out


def pools(sysm, count, T, dt=0.3):
    """Time the rk8 batch of ``count`` states with BLAS at its default pool, then one thread.

    The nodes limit the pools to one thread (eps_ros.host.thread_pools); the batch paths do
    not: this measures what that leaves on the table for a batch, if anything.
    """
    from threadpoolctl import threadpool_info, threadpool_limits
    rng = np.random.default_rng(1)
    Z0 = rng.standard_normal((count, sysm.p))
    method = make_method("rk8", sysm)
    steps = int(round(T / dt))

    def best_of_two():
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            method.integrate(Z0, T / steps, steps)
            times.append(time.perf_counter() - t0)
        return min(times)

    default_threads = [p["num_threads"] for p in threadpool_info()]
    default = best_of_two()
    with threadpool_limits(limits=1):
        one = best_of_two()
    return {"count": count, "T": T, "dt": T / steps, "default_threads": default_threads,
            "batch_s_default_pool": default, "batch_s_one_thread": one}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ensemble", type=int, default=10_000)
    ap.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    ap.add_argument("--only", choices=["ensemble", "single", "drift", "pools"],
                    action="append",
                    help="run these sections only; the others are kept from the last results")
    args = ap.parse_args()
    sections = {"ensemble", "single", "drift", "pools"}
    only = set(args.only or sections)
    top = catalog.build({"system": "euler_top"}).system
    q = args.quick
    path = os.path.join(HERE, "results", "engine.json")
    res = {}
    if only != sections and os.path.exists(path):
        with open(path) as fh:
            res = json.load(fh)
    res.update({"machine": machine(), "system_ensemble": "euler_top (default parameters)",
                "system_single": "euler_top (default parameters)",
                "system_drift": "euler_top (default parameters), a periodic orbit"})
    if "ensemble" in only:
        res["ensemble"] = ensemble(top, 200 if q else args.ensemble, 10.0 if q else 100.0,
                                   sample=20 if q else 200)
        print("ensemble", json.dumps(res["ensemble"]))
    if "single" in only:
        res["single"] = single(top, 20.0 if q else 100.0)
        print("single", json.dumps(res["single"]))
    if "drift" in only:
        res["drift"] = drift(top, 10_000 if q else 1_000_000)
        print("drift", json.dumps(res["drift"]))
    if "pools" in only:
        res["pools"] = pools(top, 200 if q else args.ensemble, 10.0 if q else 100.0)
        print("pools", json.dumps(res["pools"]))
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        json.dump(res, fh, indent=2)
    e = res["ensemble"]
    st = e["stacked"]
    print("\n| benchmark | ours | solve_ivp (DOP853) | ratio |\n|---|---|---|---|")
    for name, r in e["batch"].items():
        extra = f" (+{r['compile_s']:.1f} s compile, once)" if "compile_s" in r else ""
        print(f"| ensemble {e['count']} x {e['T']:g} s to {e['target']:g} | {name} "
              f"dt={r['dt']:.4g}: {r['batch_s']:.2f} s{extra}, err {r['err']:.1e} | stacked "
              f"rtol={st['rtol']:.1e}: {st['s']:.2f} s, {st['nfev']} evaluations, err "
              f"{st['err']:.1e} | **{r['vs_stacked']:.2f}x** faster than stacked; "
              f"{r['speedup']:.0f}x than a loop ({e['ivp_loop_s_extrapolated']:.0f} s) |")
    base = res["single"]["solve_ivp_DOP853"]
    for name, r in res["single"].items():
        if name == "solve_ivp_DOP853":
            continue
        print(f"| single, 1e-9 | {name} dt={r['dt']:.4g}: {r['s_per_sim_s'] * 1e3:.2f} ms/sim-s, "
              f"err {r['err']:.1e} | rtol={base['rtol']:.1e}: {base['s_per_sim_s'] * 1e3:.2f} "
              f"ms/sim-s, err {base['err']:.1e} | {r['ratio_vs_solve_ivp']:.2f}x the time |")
    for name, r in res["drift"].items():
        print(f"| energy drift, {r['steps']:.0e} steps dt={r['dt']} | {name}: "
              f"{r['relative_drift']:.1e} ({r['us_per_step']:.0f} us/step) | | |")


if __name__ == "__main__":
    main()

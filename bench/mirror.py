"""make bench (mirror part): simulator and monitor with the Rerun mirror off and saving.

The default Suslov run at 100 Hz and 1 kHz, real time, both nodes in one namespace,
once with ``rerun.mode off`` and once with ``save``, interleaved, --repeats times.
A subscriber in a third process records eps/state arrivals over the window.
Reported per rate and mode: achieved rate and the share of published states that
arrived, the inter-message gap p50 / p99 / max, the CPU (utime + stime from /proc
over the window) of the simulator and of the monitor (median of the runs), and with
``save`` what a minute of recording costs on disk (both files, over the run's wall
time).  Of the rates and gaps the run with the median p99 is reported; the ratios
compare save with off in the same command.  Writes bench/results/mirror.json.

Usage: python bench/mirror.py [--seconds 20] [--repeats 5] [--rates 100 1000]
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
from node import cpu_while, write_results

HERE = os.path.dirname(os.path.abspath(__file__))


def measure(rate, mode, seconds, folder, warmup=4.0):
    """Run both nodes with ``rerun.mode`` = ``mode`` at ``rate``; return the figures."""
    bindir = os.path.dirname(sys.executable)
    namespace = f"/mirror{os.getpid()}_{int(rate)}_{mode}"
    files = {node: os.path.join(folder, f"{namespace.strip('/')}-{node}.rrd")
             for node in ("simulator", "monitor")}
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}

    def args(node):
        out = ["--ros-args", "-r", f"__ns:={namespace}", "-p", f"rerun.mode:={mode}"]
        return out + (["-p", f"rerun.path:={files[node]}"] if mode == "save" else [])

    started = time.monotonic()
    monitor = subprocess.Popen([os.path.join(bindir, "monitor"), *args("monitor")], **quiet)
    simulator = subprocess.Popen([os.path.join(bindir, "simulator"), *args("simulator"),
                                  "-p", f"publish_rate:={rate}"], **quiet)
    try:
        time.sleep(warmup)
        sub = subprocess.Popen([sys.executable, os.path.join(HERE, "node.py"), "--subscribe",
                                f"{namespace}/eps/state", str(seconds)], stdout=subprocess.PIPE)
        time.sleep(1.0)                 # discovery; the window is the subscriber's rest
        (out, _), cpu = cpu_while([simulator, monitor],
                                  lambda: sub.communicate(timeout=seconds + 60))
    finally:
        for p in (simulator, monitor):
            p.send_signal(signal.SIGINT)
            p.wait(15)
    ran = time.monotonic() - started
    rows = np.array(json.loads(out))
    arrival, stamps = rows[:, 0], rows[:, 1]
    gaps = np.diff(arrival) * 1e3
    result = {
        "rate_hz": rate, "mode": mode, "messages": len(rows),
        "achieved_hz": (len(rows) - 1) / (arrival[-1] - arrival[0]),
        "held_fraction": (len(rows) - 1) / ((stamps[-1] - stamps[0]) * rate),
        "gap_ms": {"p50": float(np.percentile(gaps, 50)), "p99": float(np.percentile(gaps, 99)),
                   "max": float(gaps.max())},
        "simulator_cpu_percent": cpu[simulator.pid],
        "monitor_cpu_percent": cpu[monitor.pid],
    }
    if mode == "save":
        sizes = {node: os.path.getsize(path) for node, path in files.items()}
        result["megabytes_per_minute"] = {node: size / 1e6 * 60.0 / ran
                                          for node, size in sizes.items()}
        for path in files.values():
            os.remove(path)
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 1000.0])
    args = parser.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as folder:
        for rate in args.rates:
            runs = {"off": [], "save": []}
            for _ in range(args.repeats):
                for mode in runs:
                    runs[mode].append(measure(rate, mode, args.seconds, folder))
            median = {mode: sorted(ms, key=lambda m: m["gap_ms"]["p99"])[len(ms) // 2]
                      for mode, ms in runs.items()}
            off, on = median["off"], median["save"]
            # CPU varies by several points from run to run on this VM: medians of every run
            cpu = {mode: {who: float(np.median([m[f"{who}_cpu_percent"] for m in ms]))
                          for who in ("simulator", "monitor")} for mode, ms in runs.items()}
            results.append({
                "rate_hz": rate, "off": off, "save": on, "median_cpu_percent": cpu,
                "p99_ratio": on["gap_ms"]["p99"] / off["gap_ms"]["p99"],
                "simulator_cpu_ratio": cpu["save"]["simulator"] / cpu["off"]["simulator"],
                "monitor_cpu_ratio": cpu["save"]["monitor"] / cpu["off"]["monitor"],
                "p99_ms_of_every_run": {mode: [m["gap_ms"]["p99"] for m in ms]
                                        for mode, ms in runs.items()},
                "cpu_percent_of_every_run": {mode: [[m["simulator_cpu_percent"],
                                                     m["monitor_cpu_percent"]] for m in ms]
                                             for mode, ms in runs.items()}})
    write_results("mirror", {"seconds": args.seconds, "repeats": args.repeats,
                             "results": results})
    print("| rate | rerun.mode | achieved Hz (held) | gap p50 / p99 / max [ms] | CPU simulator "
          "/ monitor | MB per minute (simulator + monitor) |")
    print("|---|---|---|---|---|---|")
    for r in results:
        for mode in ("off", "save"):
            m = r[mode]
            size = m.get("megabytes_per_minute")
            print(f"| {r['rate_hz']:g} Hz | {mode} | {m['achieved_hz']:.1f} "
                  f"({100 * m['held_fraction']:.2f}%) | {m['gap_ms']['p50']:.3f} / "
                  f"{m['gap_ms']['p99']:.3f} / {m['gap_ms']['max']:.2f} | "
                  f"{r['median_cpu_percent'][mode]['simulator']:.1f}% / "
                  f"{r['median_cpu_percent'][mode]['monitor']:.1f}% | "
                  + (f"{size['simulator']:.2f} + {size['monitor']:.2f}" if size else "—") + " |")
        print(f"| {r['rate_hz']:g} Hz | save / off | | p99 {r['p99_ratio']:.2f}× | "
              f"{r['simulator_cpu_ratio']:.2f}× / {r['monitor_cpu_ratio']:.2f}× | |")
    for r in results:
        print(f"{r['rate_hz']:g} Hz: p99 of every run {r['p99_ms_of_every_run']}; CPU "
              f"(simulator, monitor) of every run {r['cpu_percent_of_every_run']}")


if __name__ == "__main__":
    sys.exit(main())

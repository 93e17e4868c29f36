"""make bench (hosts part): eps/state from one network namespace to another vs on one host.

A subscriber (bench/node.py --subscribe) records arrivals of eps/state at 1 kHz
from (1) the bare publisher of bench/node.py (the same JointState and Odometry,
stamped with the system clock: the namespaces share this machine's clock, so
arrival - stamp is the latency) and (2) the simulator (the default Suslov run:
its stamps are sim time, so only rate and gaps).  Each once with both on this
host's network (loopback) and once publisher in namespace a, subscriber in b,
joined by a veth pair (test/two_hosts.py builds them; root only).  Interleaved,
--repeats runs each; the median-p99 run is reported.  Writes
bench/results/hosts.json.

Usage: python bench/hosts.py [--seconds 15] [--repeats 3] [--rate 1000]
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
from node import write_results

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "test"))


def measure(where, publisher, rate, seconds, warmup=4.0):
    """Return the figures of one run; ``where`` is 'one host' or 'two hosts'."""
    from two_hosts import Hosts
    simulator = [os.path.join(os.path.dirname(sys.executable), "simulator"), "--ros-args",
                 "-r", "__ns:=/hosts", "-p", f"publish_rate:={rate}"] \
        if publisher == "simulator" else \
        [sys.executable, os.path.join(HERE, "node.py"), "--bare", str(rate)]
    topic = "/hosts/eps/state" if publisher == "simulator" else "/eps/state"
    subscriber = [sys.executable, os.path.join(HERE, "node.py"), "--subscribe", topic,
                  str(seconds)]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    hosts = Hosts() if where == "two hosts" else None
    try:
        if hosts:
            hosts.start("a", simulator, os.devnull)
            time.sleep(warmup)
            sub = subprocess.Popen(["ip", "netns", "exec", hosts.names["b"], *subscriber],
                                   stdout=subprocess.PIPE, env=hosts.env())
        else:
            pub = subprocess.Popen(simulator, **quiet)
            time.sleep(warmup)
            sub = subprocess.Popen(subscriber, stdout=subprocess.PIPE)
        out, _ = sub.communicate(timeout=seconds + 60)
    finally:
        if hosts:
            hosts.close()
        else:
            pub.send_signal(2)
            pub.wait(10)
    rows = np.array(json.loads(out))
    arrival, stamps = rows[:, 0], rows[:, 1]
    gaps = np.diff(arrival) * 1e3
    result = {"where": where, "publisher": publisher, "rate_hz": rate, "messages": len(rows),
              "achieved_hz": (len(rows) - 1) / (arrival[-1] - arrival[0]),
              "held_fraction": (len(rows) - 1) / ((stamps[-1] - stamps[0]) * rate),
              "gap_ms_p99": float(np.percentile(gaps, 99))}
    if publisher == "bare":
        latency = (rows[:, 2] - stamps) * 1e3
        result["latency_ms"] = {"p50": float(np.percentile(latency, 50)),
                                "p99": float(np.percentile(latency, 99))}
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=15.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rate", type=float, default=1000.0)
    args = parser.parse_args()
    runs = {(w, p): [] for p in ("bare", "simulator") for w in ("one host", "two hosts")}
    for _ in range(args.repeats):
        for where, publisher in runs:
            runs[(where, publisher)].append(measure(where, publisher, args.rate, args.seconds))
    median = {key: sorted(ms, key=lambda m: m["gap_ms_p99"])[len(ms) // 2]
              for key, ms in runs.items()}
    write_results("hosts", {"seconds": args.seconds, "repeats": args.repeats,
                            "median": list(median.values()),
                            "runs": [m for ms in runs.values() for m in ms]})
    print("| publisher | where | achieved Hz (held) | gap p99 [ms] | latency p50 / p99 [ms] |")
    print("|---|---|---|---|---|")
    for (where, publisher), m in median.items():
        latency = m.get("latency_ms")
        print(f"| {publisher} | {where} | {m['achieved_hz']:.1f} "
              f"({100 * m['held_fraction']:.2f}%) | {m['gap_ms_p99']:.3f} | "
              + (f"{latency['p50']:.3f} / {latency['p99']:.3f}" if latency else "—") + " |")
    one = median[("one host", "bare")]["latency_ms"]
    two = median[("two hosts", "bare")]["latency_ms"]
    print(f"latency two hosts / one host: p50 {two['p50'] / one['p50']:.2f}x, "
          f"p99 {two['p99'] / one['p99']:.2f}x")

if __name__ == "__main__":
    sys.exit(main())

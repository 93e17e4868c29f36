"""make bench (monitor part): event latency, the monitor's CPU beside the simulator's, drops.

The Euler top is started near its middle axis, so the motion flips between the
two unstable halves every half period (~19.5 sim s) and each flip brings three
events (flip, unstable_steady, departure); real_time_factor 20 makes that about
three events per wall second.  A listener in a third process records the
arrival of every eps/state and eps/events message and the monitor's
/diagnostics.  Reported per publish rate:

- latency: event arrival - arrival of the state with the same stamp (the state
  that met the criterion), both at the listener: the monitor's reaction plus one
  DDS hop, p50 / p99 / max;
- CPU (utime + stime from /proc over the window) of the monitor and the simulator;
- states dropped by the monitor: the listener's state count minus the monitor's
  own ``states`` count, taken at its first and last /diagnostics in the window.

Writes bench/results/monitor.json.  Usage: python bench/monitor.py [--seconds 30]
[--rates 100 1000] (role used internally: --listen NAMESPACE SECONDS).
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TICK = os.sysconf("SC_CLK_TCK")
RTF = 20.0
START = "[0.01,1.0,0.01]"


def listen(namespace, seconds):
    """Record states, events and the monitor's diagnostics for ``seconds``; print JSON."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("bench_listener")
    stream = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    states, events, diags = [], [], []

    def seconds_of(msg):
        return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec

    def on_state(msg):
        states.append((time.monotonic(), seconds_of(msg)))

    def on_event(msg):
        now = time.monotonic()
        for s in msg.status:
            kind = next(kv.value for kv in s.values if kv.key == "kind")
            events.append((now, seconds_of(msg), kind))

    def on_diagnostics(msg):
        for s in msg.status:
            if s.name == f"{namespace}/eps_monitor: tracking":
                values = {kv.key: kv.value for kv in s.values}
                diags.append((time.monotonic(), int(values["states"]), len(states)))

    node.create_subscription(JointState, f"{namespace}/eps/state", on_state, stream)
    node.create_subscription(DiagnosticArray, f"{namespace}/eps/events", on_event, stream)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
    executor = EventsExecutor()
    executor.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    json.dump({"states": states, "events": events, "diagnostics": diags}, sys.stdout)
    node.destroy_node()
    rclpy.try_shutdown()


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def measure(rate, seconds, warmup=4.0):
    bindir = os.path.dirname(sys.executable)
    namespace = f"/bench{os.getpid()}_{int(rate)}"
    ros = ["--ros-args", "-r", f"__ns:={namespace}"]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    monitor = subprocess.Popen([os.path.join(bindir, "monitor"), *ros], **quiet)
    simulator = subprocess.Popen([os.path.join(bindir, "simulator"), *ros, "-p",
                                  "system:=euler_top", "-p", f"initial.omega:={START}",
                                  "-p", f"publish_rate:={rate}", "-p",
                                  f"real_time_factor:={RTF}"], **quiet)
    try:
        time.sleep(warmup)
        listener = subprocess.Popen([sys.executable, __file__, "--listen", namespace,
                                     str(seconds + 2.0)], stdout=subprocess.PIPE)
        time.sleep(2.0)                     # discovery; the window is the listener's rest
        cpu0 = {p.pid: cpu_seconds(p.pid) for p in (monitor, simulator)}
        w0 = time.monotonic()
        out, _ = listener.communicate(timeout=seconds + 60)
        w1 = time.monotonic()
        cpu = {p.pid: 100.0 * (cpu_seconds(p.pid) - cpu0[p.pid]) / (w1 - w0)
               for p in (monitor, simulator)}
    finally:
        for p in (simulator, monitor):
            p.send_signal(signal.SIGINT)
            p.wait(10)
    data = json.loads(out)
    arrival = {}
    for t_arrival, stamp in data["states"]:
        arrival.setdefault(stamp, t_arrival)
    latency = np.array([1e3 * (t - arrival[stamp]) for t, stamp, _ in data["events"]
                        if stamp in arrival])
    (_, m0, s0), (_, m1, s1) = data["diagnostics"][1], data["diagnostics"][-1]
    received = s1 - s0
    kinds = {}
    for _, _, kind in data["events"]:
        kinds[kind] = kinds.get(kind, 0) + 1
    return {
        "rate_hz": rate,
        "events": int(latency.size), "kinds": kinds,
        "latency_ms": {"p50": float(np.percentile(latency, 50)),
                       "p99": float(np.percentile(latency, 99)), "max": float(latency.max())},
        "state_period_ms": 1e3 / rate,
        "states_in_window": received,
        "dropped_by_monitor": received - (m1 - m0),
        "monitor_cpu_percent": cpu[monitor.pid],
        "simulator_cpu_percent": cpu[simulator.pid],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 1000.0])
    parser.add_argument("--listen", nargs=2)
    args = parser.parse_args()
    if args.listen:
        return listen(args.listen[0], float(args.listen[1]))
    results = [measure(rate, args.seconds) for rate in args.rates]
    from run import machine
    doc = {"machine": machine(), "seconds": args.seconds, "system": "euler_top",
           "initial_omega": START, "real_time_factor": RTF, "results": results}
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", "monitor.json"), "w") as fh:
        json.dump(doc, fh, indent=2)
    print("| rate | events | latency p50 / p99 / max [ms] | state period [ms] | states "
          "(dropped by the monitor) | CPU monitor / simulator |")
    print("|---|---|---|---|---|---|")
    for r in results:
        lat = r["latency_ms"]
        print(f"| {r['rate_hz']:g} Hz | {r['events']} | {lat['p50']:.3f} / {lat['p99']:.3f} / "
              f"{lat['max']:.3f} | {r['state_period_ms']:g} | {r['states_in_window']} "
              f"({r['dropped_by_monitor']}) | {r['monitor_cpu_percent']:.1f}% / "
              f"{r['simulator_cpu_percent']:.1f}% |")


if __name__ == "__main__":
    sys.exit(main())

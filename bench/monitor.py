"""make bench (monitor part): event latency, the monitor's CPU beside the simulator's, drops.

The Euler top is started near its middle axis, so the motion flips between the
two unstable halves every half period (~19.5 sim s) and each flip brings three
events (flip, unstable_steady, departure); real_time_factor 100 makes that about
15 events per wall second.  A listener in a third process records the
arrival of every eps/state and eps/events message and the monitor's
/diagnostics.  Reported per publish rate:

- latency: event arrival - arrival of the state with the same stamp (the state
  that met the criterion), both at the listener: the monitor's reaction plus one
  DDS hop, p50 / p99 / max;
- the same for a bare relay in the monitor's place (same subscriptions, raw
  eps/odom; republishes every k-th state as a DiagnosticArray of the events'
  size with that state's stamp, ~15 a second, no monitoring): the floor that rclpy
  and DDS set on this machine, measured in the same command;
- CPU (utime + stime from /proc over the window) of the monitor and the simulator;
- states dropped by the monitor: the listener's state count minus the monitor's
  own ``states`` count, taken at its first and last /diagnostics in the window;
- the same monitor with its forecasts off (``forecast.horizon`` 0), in the same
  command: the forecasts run on a worker thread and must not slow the state stream
  (drops, CPU); the events that carry a forecast (unstable_steady, departure) wait
  for it, so their latency includes it, and the flips' do not.

Each observer runs --repeats times, interleaved, and its run with the median p99 is
reported (with every run's p99).  Writes bench/results/monitor.json.
Usage: python bench/monitor.py [--seconds 20] [--repeats 3] [--rates 100 1000]
(roles used internally: --listen NAMESPACE SECONDS, --relay RATE).
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
from node import cpu_while, write_results

HERE = os.path.dirname(os.path.abspath(__file__))
RTF = 100.0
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
            keys = {kv.key for kv in s.values}
            events.append((now, seconds_of(msg), kind, "forecast_crossing" in keys,
                           "forecast_superseded" in keys))

    def on_diagnostics(msg):
        for s in msg.status:
            if s.name == f"{namespace}/eps_monitor: tracking".lstrip("/"):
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


def relay(rate):
    """Run the bare relay under the name eps_monitor (see the module docstring)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from nav_msgs.msg import Odometry
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    node = rclpy.create_node("eps_monitor")
    stream = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(DiagnosticArray, "eps/events", stream)
    every = max(1, int(rate / 15))
    count = [0]

    def on_state(msg):
        count[0] += 1
        if count[0] % every == 0:
            status = DiagnosticStatus(level=DiagnosticStatus.OK, name="eps_monitor: relay",
                                      message="a relayed state of the same size as an event",
                                      hardware_id="euler_top")
            status.values = [KeyValue(key=f"key{k}", value=repr(0.1 * k)) for k in range(12)]
            status.values[0] = KeyValue(key="kind", value="relay")
            out = DiagnosticArray(status=[status])
            out.header.stamp = msg.header.stamp
            pub.publish(out)

    node.create_subscription(JointState, "eps/state", on_state, stream)
    node.create_subscription(Odometry, "eps/odom", lambda data: None, stream, raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    import gc
    gc.freeze()                     # as the nodes do (eps_ros.nodes.runner)
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()


def measure(rate, seconds, observer, warmup=4.0):
    bindir = os.path.dirname(sys.executable)
    namespace = f"/bench{os.getpid()}_{int(rate)}_{observer}"
    ros = ["--ros-args", "-r", f"__ns:={namespace}"]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    command = [os.path.join(bindir, "monitor"), *ros] if observer == "monitor" else \
        [os.path.join(bindir, "monitor"), *ros, "-p", "forecast.horizon:=0.0"] \
        if observer == "unforecast" else [sys.executable, __file__, "--relay", str(rate), *ros]
    monitor = subprocess.Popen(command, **quiet)
    simulator = subprocess.Popen([os.path.join(bindir, "simulator"), *ros, "-p",
                                  "system:=euler_top", "-p", f"initial.omega:={START}",
                                  "-p", f"publish_rate:={rate}", "-p",
                                  f"real_time_factor:={RTF}"], **quiet)
    try:
        time.sleep(warmup)
        listener = subprocess.Popen([sys.executable, __file__, "--listen", namespace,
                                     str(seconds + 2.0)], stdout=subprocess.PIPE)
        time.sleep(2.0)                     # discovery; the window is the listener's rest
        (out, _), cpu = cpu_while([monitor, simulator],
                                  lambda: listener.communicate(timeout=seconds + 60))
    finally:
        for p in (simulator, monitor):
            p.send_signal(signal.SIGINT)
            p.wait(10)
    data = json.loads(out)
    arrival = {}
    for t_arrival, stamp in data["states"]:
        arrival.setdefault(stamp, t_arrival)
    latency = np.array([1e3 * (t - arrival[stamp]) for t, stamp, *_ in data["events"]
                        if stamp in arrival])
    by_kind = {}
    for t, stamp, kind, *_ in data["events"]:
        if stamp in arrival:
            by_kind.setdefault(kind, []).append(1e3 * (t - arrival[stamp]))
    kinds = {}
    for _, _, kind, *_ in data["events"]:
        kinds[kind] = kinds.get(kind, 0) + 1
    forecast = {"made": sum(e[3] for e in data["events"]),
                "superseded": sum(e[4] for e in data["events"])}
    if observer != "relay":
        (_, m0, s0), (_, m1, s1) = data["diagnostics"][1], data["diagnostics"][-1]
        received, dropped = s1 - s0, (s1 - s0) - (m1 - m0)
    else:
        received, dropped = len(data["states"]), None
    return {
        "rate_hz": rate, "observer": observer,
        "events": int(latency.size), "kinds": kinds,
        "latency_ms": {"p50": float(np.percentile(latency, 50)),
                       "p99": float(np.percentile(latency, 99)), "max": float(latency.max())},
        "latency_p50_ms_by_kind": {k: float(np.median(v)) for k, v in by_kind.items()},
        "state_period_ms": 1e3 / rate,
        "states_in_window": received,
        "dropped_by_monitor": dropped,
        "forecasts": forecast,
        "observer_cpu_percent": cpu[monitor.pid],
        "simulator_cpu_percent": cpu[simulator.pid],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 1000.0])
    parser.add_argument("--listen", nargs=2)
    parser.add_argument("--relay", type=float)
    args, _ = parser.parse_known_args()
    if args.listen:
        return listen(args.listen[0], float(args.listen[1]))
    if args.relay:
        return relay(args.relay)
    results = []
    for rate in args.rates:
        # interleaved repeats: the VM stalls now and then (~100 ms), which decides a p99
        # of a few hundred events; the median run of each observer is reported
        runs = {"monitor": [], "unforecast": [], "relay": []}
        for _ in range(args.repeats):
            for who in runs:
                runs[who].append(measure(rate, args.seconds, who))
        ours, unforecast, bare = (sorted(runs[who], key=lambda m: m["latency_ms"]["p99"])[
            args.repeats // 2] for who in ("monitor", "unforecast", "relay"))
        results.append({"rate_hz": rate, "monitor": ours, "unforecast": unforecast,
                        "relay": bare,
                        "p99_ratio": ours["latency_ms"]["p99"] / bare["latency_ms"]["p99"],
                        "p99_ms_of_every_run": {who: [m["latency_ms"]["p99"] for m in ms]
                                                for who, ms in runs.items()}})
    write_results("monitor", {"seconds": args.seconds, "system": "euler_top",
                              "initial_omega": START, "real_time_factor": RTF,
                              "results": results})
    print("| rate | observer | events | latency p50 / p99 / max [ms] | state period [ms] | "
          "states (dropped by the monitor) | CPU observer / simulator |")
    print("|---|---|---|---|---|---|---|")
    for r in results:
        for who in ("monitor", "unforecast", "relay"):
            m = r[who]
            lat = m["latency_ms"]
            dropped = "" if m["dropped_by_monitor"] is None else f" ({m['dropped_by_monitor']})"
            print(f"| {r['rate_hz']:g} Hz | {who} | {m['events']} | {lat['p50']:.3f} / "
                  f"{lat['p99']:.3f} / {lat['max']:.3f} | {m['state_period_ms']:g} | "
                  f"{m['states_in_window']}{dropped} | {m['observer_cpu_percent']:.1f}% / "
                  f"{m['simulator_cpu_percent']:.1f}% |")
        print(f"| {r['rate_hz']:g} Hz | ratio | | p99 {r['p99_ratio']:.2f}x | | | |")
    for r in results:
        for who in ("monitor", "unforecast"):
            kinds = ", ".join(f"{k} {v:.3f}" for k, v in
                              r[who]["latency_p50_ms_by_kind"].items())
            print(f"{r['rate_hz']:g} Hz, {who} latency p50 by kind [ms]: {kinds}; forecasts "
                  f"{r[who]['forecasts']}")
        print(f"{r['rate_hz']:g} Hz, p99 of every run [ms]: {r['p99_ms_of_every_run']}")


if __name__ == "__main__":
    sys.exit(main())

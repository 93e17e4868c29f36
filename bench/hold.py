"""make bench (hold part): a feedback controller beside the monitor, forecasts on and off.

``examples/hold_unstable.py`` holds the Suslov top on its unstable half-line by
answering every eps/state with a command on eps/effort.  The simulator runs at
``real_time_factor`` 10 under process noise 1e-3, so its effort watchdog
(``effort.timeout`` 0.5 sim s) gives the controller 50 ms of wall time per answer;
the monitor runs beside both at its defaults (forecasts on), or with
``forecast.horizon`` 0 (off), interleaved, on the same machine.  A listener in a
fourth process records the arrival of every state and command (matched by stamp)
and the monitor's events.  Reported per mode, over ``--hold`` sim seconds of hold:

- the controller's answer time (command arrival - state arrival at the listener)
  p50 / p99 / max [ms], and the deadlines missed (answers over 50 ms, and states
  never answered);
- the watchdog's lapses during the hold (the simulator's log line);
- the hold lost (a departure or reversal before the release) and the events that
  came ``forecast_late``.

Writes bench/results/hold.json.
Usage: python bench/hold.py [--hold 150] [--repeats 2]   (role: --listen NS FLAG)
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from node import write_results

HERE = os.path.dirname(os.path.abspath(__file__))
RTF = 10.0
NOISE = 1e-3
#: effort.timeout (0.5 sim s) at RTF 10 [wall ms].
DEADLINE_MS = 1e3 * 0.5 / RTF


def listen(namespace, flag):
    """Record states, commands and events on ``namespace`` until ``flag`` exists; print JSON."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("bench_hold_listener", namespace=namespace)
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    states, commands, events = {}, {}, []

    def ns(msg):
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    node.create_subscription(JointState, "eps/state",
                             lambda m: states.setdefault(ns(m), time.monotonic()), deep)
    node.create_subscription(JointState, "eps/effort",
                             lambda m: commands.setdefault(ns(m), time.monotonic()), deep)

    def on_event(msg):
        for status in msg.status:
            values = {v.key: v.value for v in status.values}
            events.append({"kind": values.get("kind"), "t": ns(msg) * 1e-9,
                           "late": values.get("forecast_late") == "true"})

    node.create_subscription(DiagnosticArray, "eps/events", on_event, deep)
    while not os.path.exists(flag):
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"states": list(states.items()), "commands": list(commands.items()),
                      "events": events}))


def one_run(mode, hold, k):
    """Run simulator, monitor, listener and the hold example once; return the figures."""
    bindir = os.path.dirname(sys.executable)
    namespace = f"/benchhold{os.getpid()}_{k}"
    ros = ["--ros-args", "-r", f"__ns:={namespace}"]
    with tempfile.TemporaryDirectory() as tmp:
        flag, sim_log = os.path.join(tmp, "done"), os.path.join(tmp, "simulator.log")
        with open(sim_log, "w") as log:
            simulator = subprocess.Popen(
                [os.path.join(bindir, "simulator"), *ros, "-p", f"real_time_factor:={RTF}",
                 "-p", f"noise.process:={NOISE}"], stdout=log, stderr=subprocess.STDOUT)
        monitor = subprocess.Popen(
            [os.path.join(bindir, "monitor"), *ros] +
            ([] if mode == "on" else ["-p", "forecast.horizon:=0.0"]),
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        listener = subprocess.Popen([sys.executable, __file__, "--listen", namespace, flag],
                                    stdout=subprocess.PIPE, text=True)
        try:
            example = subprocess.run(
                [sys.executable, os.path.join(HERE, "..", "examples", "hold_unstable.py"),
                 "--hold", str(hold), *ros], capture_output=True, text=True,
                timeout=hold / RTF + 180)
            open(flag, "w").close()
            heard = json.loads(listener.communicate(timeout=60)[0])
        finally:
            for p in (monitor, simulator, listener):
                p.terminate()
                p.wait(timeout=30)
        log = open(sim_log).read()
    out = example.stdout + example.stderr
    held_from = float(out.split("from t = ")[1].split()[0])
    released = float(out.split("released at t = ")[1].split()[0])
    states, commands = dict(heard["states"]), dict(heard["commands"])
    during = [s for s in states if held_from * 1e9 <= s <= released * 1e9]
    answers = [1e3 * (commands[s] - states[s]) for s in during if s in commands]
    lapses = [line for line in log.splitlines() if "no command for effort.timeout" in line and
              held_from < float(line.split("u = 0 from t = ")[1].split()[0]) < released]
    before = [e for e in heard["events"] if held_from < e["t"] < released]
    return {"mode": mode, "held_from": held_from, "released": released,
            "states_held": len(during), "unanswered": len(during) - len(answers),
            "answer_ms_p50": float(np.percentile(answers, 50)),
            "answer_ms_p99": float(np.percentile(answers, 99)),
            "answer_ms_max": float(max(answers)),
            "missed": sum(a > DEADLINE_MS for a in answers) + len(during) - len(answers),
            "watchdog_lapses": len(lapses),
            "lost": any(e["kind"] in ("departure", "reversal", "flip") for e in before),
            "forecast_late": sum(e["late"] for e in heard["events"]),
            "events": len(heard["events"])}


def main():
    """Run the bench and write bench/results/hold.json."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hold", type=float, default=150.0)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--listen", nargs=2, metavar=("NAMESPACE", "FLAG"))
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", "42")
    if args.listen:
        return listen(*args.listen)
    runs = [one_run(mode, args.hold, 2 * k + j) for k in range(args.repeats)
            for j, mode in enumerate(("on", "off"))]
    for r in runs:
        print(f"forecasts {r['mode']:3s}: {r['states_held']} states held over "
              f"{r['released'] - r['held_from']:.0f} sim s, answers p50 {r['answer_ms_p50']:.1f}"
              f" / p99 {r['answer_ms_p99']:.1f} / max {r['answer_ms_max']:.1f} ms, missed "
              f"{r['missed']} (>{DEADLINE_MS:g} ms or none), watchdog lapses "
              f"{r['watchdog_lapses']}, hold lost: {r['lost']}, forecast_late "
              f"{r['forecast_late']} of {r['events']} events")
    write_results("hold", {"rtf": RTF, "noise": NOISE, "hold": args.hold, "runs": runs})
    return 0


if __name__ == "__main__":
    sys.exit(main())

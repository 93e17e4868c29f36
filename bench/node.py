"""make bench (node part): the simulator beside a bare rclpy publisher, same messages, same rate.

For each publish rate, each publisher runs alone for the measured window while a
subscriber in a third process records arrival times.  Reported: achieved rate,
inter-message gaps (p50, p99, max), the real-time-factor error (sim time in the
stamps vs wall time at the subscriber), and the publisher's CPU (utime + stime
from /proc over the window).  Writes bench/results/node.json.

Every catalog system runs (``--systems`` picks some), each beside the same bare
publisher measured once per rate in the same command; the row "suslov + eps/effort"
is the Suslov top under a stream of commands at 1 kHz from a fourth process, with
the overruns the simulator's /diagnostics report over the window.

Each publisher runs --repeats times, interleaved; the run with the median p99 is
reported (with every run's p99 in the JSON).

Usage: python bench/node.py [--seconds 10] [--repeats 3] [--rates 100 1000]
       [--systems suslov ...]
       (roles used internally: --bare RATE, --subscribe TOPIC SECONDS, --command RATE)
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


def bare(rate):
    """Run a bare rclpy node: the same JointState + Odometry at ``rate``, same loop."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from eps_ros.host.pacing import spin_at_rate
    from eps_ros.nodes.simulator import STATE_DEPTH  # the same QoS as the simulator's

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    node = rclpy.create_node("bare_publisher")
    pub_state = node.create_publisher(JointState, "eps/state", STATE_DEPTH)
    pub_odom = node.create_publisher(Odometry, "eps/odom", STATE_DEPTH)
    state, odom = JointState(name=["wx", "wy", "wz"]), Odometry()
    odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
    clock = node.get_clock()

    def tick():
        now = clock.now().to_msg()
        state.header.stamp = odom.header.stamp = now
        state.velocity = [0.1, 0.2, 0.3]
        state.effort = [0.0, 0.0, 0.1]
        odom.pose.pose.orientation.w = 1.0
        pub_state.publish(state)
        pub_odom.publish(odom)

    executor = EventsExecutor()
    executor.add_node(node)
    spin_at_rate(lambda timeout: executor.spin_once(timeout_sec=timeout), lambda _: tick(),
                 lambda: 1.0 / rate, lambda: bool(stop))
    node.destroy_node()
    rclpy.try_shutdown()


def command(rate):
    """Publish a small command on eps/effort at ``rate`` (the simulator's input under load)."""
    import math

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from eps_ros.host.pacing import spin_at_rate

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    node = rclpy.create_node("bench_commander")
    pub = node.create_publisher(JointState, "eps/effort", 10)
    msg = JointState(name=["wx", "wy"])

    def tick(wall):
        msg.effort = [1e-3 * math.sin(wall), 1e-3 * math.cos(wall)]
        pub.publish(msg)

    executor = EventsExecutor()
    executor.add_node(node)
    spin_at_rate(lambda timeout: executor.spin_once(timeout_sec=timeout), tick,
                 lambda: 1.0 / rate, lambda: bool(stop))
    node.destroy_node()
    rclpy.try_shutdown()


def subscribe(topic, seconds):
    """Record (arrival, stamp, arrival in system time) of JointState on ``topic``; print JSON.

    The bare publisher stamps with the system clock, so for it the last column
    minus the stamp is the delivery latency (one machine, one clock).  Also
    printed: the simulator's overruns and commands taken over the window, from
    its /diagnostics (None for the bare publisher).
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("bench_subscriber")
    rows, health = [], []
    node.create_subscription(
        JointState, topic,
        lambda m: rows.append((time.monotonic(), m.header.stamp.sec
                               + 1e-9 * m.header.stamp.nanosec, time.time())), 100)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: health.extend(
        {kv.key: kv.value for kv in s.values} for s in m.status
        if s.name.endswith("eps_simulator: simulation")), 10)
    executor = EventsExecutor()
    executor.add_node(node)
    while not rows:
        executor.spin_once(timeout_sec=0.1)
    first = len(health)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    window = health[max(first - 1, 0):]
    counts = None
    if len(window) >= 2:
        counts = {key: int(window[-1][key]) - int(window[0][key])
                  for key in ("overruns", "effort_commands") if key in window[-1]}
    json.dump({"rows": rows, "counts": counts}, sys.stdout)
    node.destroy_node()
    rclpy.try_shutdown()


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def cpu_while(procs, wait):
    """Return (what ``wait()`` returned, {pid: CPU % of each process while it waited})."""
    cpu0 = {p.pid: cpu_seconds(p.pid) for p in procs}
    w0 = time.monotonic()
    out = wait()
    w1 = time.monotonic()
    return out, {p.pid: 100.0 * (cpu_seconds(p.pid) - cpu0[p.pid]) / (w1 - w0) for p in procs}


def write_results(name, doc):
    """Write ``doc`` with the machine's description to bench/results/<name>.json."""
    from run import machine
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", f"{name}.json"), "w") as fh:
        json.dump({"machine": machine(), **doc}, fh, indent=2)


def measure(cmd, rate, seconds, warmup=4.0, side=None):
    """Measure the publisher ``cmd`` at ``rate`` (with the process ``side`` beside it)."""
    env = dict(os.environ)
    pub = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    beside = side and subprocess.Popen(side, env=env, stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL)
    try:
        time.sleep(warmup)
        sub = subprocess.Popen([sys.executable, __file__, "--subscribe", "eps/state",
                                str(seconds)], env=env, stdout=subprocess.PIPE)
        # the window starts when the subscriber sees its first message (~1 s discovery)
        time.sleep(1.0)
        (out, _), cpu = cpu_while([pub], lambda: sub.communicate(timeout=seconds + 60))
    finally:
        for proc in (beside, pub):
            if proc:
                proc.send_signal(signal.SIGINT)
                proc.wait(10)
    out = json.loads(out)
    rows = np.array(out["rows"])
    arrival, stamps = rows[:, 0], rows[:, 1]
    span = arrival[-1] - arrival[0]
    # latency only adds to (arrival - stamp): its minimum over the first and last
    # second is the clock offset without the delivery jitter
    offset = arrival - stamps
    first, last = arrival < arrival[0] + 1.0, arrival > arrival[-1] - 1.0
    drift = offset[last].min() - offset[first].min()
    gaps = np.diff(arrival) * 1e3
    return {
        "rate_hz": rate, "messages": len(rows), "span_s": span,
        "achieved_hz": (len(rows) - 1) / span,
        # messages that arrived / messages published over the stamps' own span
        "held_fraction": (len(rows) - 1) / ((stamps[-1] - stamps[0]) * rate),
        "gap_ms": {"p50": float(np.percentile(gaps, 50)), "p99": float(np.percentile(gaps, 99)),
                   "max": float(gaps.max())},
        "real_time_factor_error": float(-drift / span),
        "cpu_percent": cpu[pub.pid],
        "counts": out["counts"],
    }


#: The catalog's systems as the node is started for them (name -> extra ROS parameters).
SYSTEMS = {
    "suslov": [],
    "chaplygin_sleigh": ["system:=chaplygin_sleigh"],
    "caratheodory_sleigh": ["system:=caratheodory_sleigh"],
    "euler_top": ["system:=euler_top"],
    "suslov_son n=4": ["system:=suslov_son", "suslov_son.n:=4"],
    "suslov_son n=8": ["system:=suslov_son", "suslov_son.n:=8"],
    "custom (heisenberg_sleigh)": [
        "system:=custom",
        "custom.file:=" + os.path.join(HERE, "..", "config", "systems", "heisenberg_sleigh.yaml")],
    "suslov + eps/effort at 1 kHz": [],
}
#: Rows run with a command stream beside them: name -> its rate [Hz].
COMMANDED = {"suslov + eps/effort at 1 kHz": 1000.0}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 1000.0])
    parser.add_argument("--systems", nargs="+", default=list(SYSTEMS), metavar="NAME",
                        help=f"any of {list(SYSTEMS)}")
    parser.add_argument("--bare", type=float)
    parser.add_argument("--subscribe", nargs=2)
    parser.add_argument("--command", type=float)
    args = parser.parse_args()
    if args.bare:
        return bare(args.bare)
    if args.command:
        return command(args.command)
    if args.subscribe:
        return subscribe(args.subscribe[0], float(args.subscribe[1]))
    simulator = os.path.join(os.path.dirname(sys.executable), "simulator")
    results = []
    for rate in args.rates:
        commands = {"bare": [sys.executable, __file__, "--bare", str(rate)]}
        for name in args.systems:
            params = [f"publish_rate:={rate}", *SYSTEMS[name]]
            commands[name] = [simulator, "--ros-args", *[a for p in params for a in ("-p", p)]]
        # interleaved repeats: this VM stalls now and then (~100 ms), which decides the
        # p99 of a window; each publisher's run with the median p99 is reported
        runs = {who: [] for who in commands}
        for _ in range(args.repeats):
            for who, cmd in commands.items():
                side = COMMANDED.get(who)
                runs[who].append(measure(cmd, rate, args.seconds, side=side and [
                    sys.executable, __file__, "--command", str(side)]))
        median = {who: sorted(ms, key=lambda m: m["gap_ms"]["p99"])[len(ms) // 2]
                  for who, ms in runs.items()}
        base = median["bare"]
        for name in args.systems:
            ours = median[name]
            results.append({"rate_hz": rate, "system": name, "simulator": ours, "bare": base,
                            "p99_ratio": ours["gap_ms"]["p99"] / base["gap_ms"]["p99"],
                            "cpu_ratio": ours["cpu_percent"] / base["cpu_percent"],
                            "p99_ms_of_every_run": [m["gap_ms"]["p99"] for m in runs[name]],
                            "bare_p99_ms_of_every_run": [m["gap_ms"]["p99"]
                                                         for m in runs["bare"]]})
    write_results("node", {"seconds": args.seconds, "repeats": args.repeats,
                           "results": results})
    print("| rate | system | achieved Hz (held) | gap p50 / p99 / max [ms] | RTF error "
          "| CPU | p99 / CPU vs bare | over the window |")
    print("|---|---|---|---|---|---|---|---|")
    shown = set()
    for r in results:
        if r["rate_hz"] not in shown:
            shown.add(r["rate_hz"])
            m = r["bare"]
            print(f"| {r['rate_hz']:g} Hz | bare publisher | {m['achieved_hz']:.1f} "
                  f"({100 * m['held_fraction']:.2f}%) | {m['gap_ms']['p50']:.3f} / "
                  f"{m['gap_ms']['p99']:.3f} / {m['gap_ms']['max']:.2f} | — "
                  f"| {m['cpu_percent']:.1f}% | | |")
        m = r["simulator"]
        print(f"| {r['rate_hz']:g} Hz | {r['system']} | {m['achieved_hz']:.1f} "
              f"({100 * m['held_fraction']:.2f}%) | {m['gap_ms']['p50']:.3f} / "
              f"{m['gap_ms']['p99']:.3f} / {m['gap_ms']['max']:.2f} | "
              f"{m['real_time_factor_error']:+.2e} | {m['cpu_percent']:.1f}% "
              f"| {r['p99_ratio']:.2f}× / {r['cpu_ratio']:.2f}× | {m['counts']} |")
    for r in results:
        print(f"{r['rate_hz']:g} Hz {r['system']}: p99 of every run "
              f"{[round(x, 3) for x in r['p99_ms_of_every_run']]} ms, bare "
              f"{[round(x, 3) for x in r['bare_p99_ms_of_every_run']]} ms")


if __name__ == "__main__":
    sys.exit(main())

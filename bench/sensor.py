"""make bench (sensor part): the live monitor on a 10 kHz sensor_msgs/Imu topic.

A racquet-like body (principal moments 1 : 9 : 10 g m^2, config/racquet.yaml) is
spun about its middle axis and flips about twice a second for ``--seconds``.  Its
omega comes from Euler's equations integrated by scipy's DOP853 (not the engine),
and a publisher process sends it as sensor_msgs/Imu at ``--rate`` (best effort,
depth 100: what an IMU driver offers), stamped with the sample times, no orientation
(REP-145).  In the same run:

- a bare rclpy subscriber with the monitor's QoS counts what it takes: the floor;
- the ``monitor`` node (``input.type`` imu, the forecasts at their defaults) counts
  what it takes (its /diagnostics ``states``) and reports the flips on eps/events;
- a listener records the monitor's events and /diagnostics.

Reported: messages taken by each (the ratio monitor / bare), the flips reported
against the exact crossings of the middle axis's hyperplane (omega_2 = 0), the
largest error of a flip's ``crossing_time`` [samples], and how late the events came
after their state was sent (p50 / p99 [ms]).  Writes bench/results/sensor.json.
Usage: python bench/sensor.py [--seconds 10] [--rate 10000] [--repeats 2]
(roles used internally: --publish, --bare, --listen).
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
from node import write_results

HERE = os.path.dirname(os.path.abspath(__file__))
MOMENTS = np.array([1.0, 9.0, 10.0]) * 1e-3
TOPIC = "/bench/imu"
#: The stamps start here [s]: far from 0, as a sensor's clock is.
EPOCH = 1000.0


def toss(seconds, rate):
    """Return (t, omega (N x 3), the exact crossings of omega_2 = 0 that arrive in time)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def field(_, w):
        i1, i2, i3 = MOMENTS
        return [(i2 - i3) * w[1] * w[2] / i1, (i3 - i1) * w[2] * w[0] / i2,
                (i1 - i2) * w[0] * w[1] / i3]

    off = 0.3                    # kinetic angle off the middle axis [rad]
    x = np.array([math.sin(off) * 0.6, math.cos(off), math.sin(off) * 0.8])
    w0 = x / np.sqrt(MOMENTS)
    w0 *= 12.0 / np.linalg.norm(w0)
    t = np.arange(0.0, seconds, 1.0 / rate)
    sol = solve_ivp(field, (0.0, t[-1]), w0, method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=True)
    omega = sol.sol(t).T
    f = lambda s: sol.sol(s)[1]      # noqa: E731
    grid = np.linspace(0.0, t[-1], 20 * len(t) // 100)
    values = f(grid)
    crossings = [brentq(f, a, b, xtol=1e-13) for a, b, fa, fb in
                 zip(grid, grid[1:], values, values[1:]) if fa * fb < 0.0]
    # a flip is complete at the closest approach to the other half, which must come
    # within the stream (0.1 s before its end) for the flip to be reportable
    x = np.sqrt(MOMENTS) * omega
    angle = np.arccos(np.abs(x[:, 1]) / np.linalg.norm(x, axis=1))
    required = []
    for c, nxt in zip(crossings, crossings[1:] + [t[-1]]):
        span = (t >= c) & (t <= nxt)
        if t[span][np.argmin(angle[span])] < t[-1] - 0.1:
            required.append(c)
    return t, omega, required


def _node(name):
    import rclpy
    rclpy.init()
    return rclpy, rclpy.create_node(name)


def publish(seconds, rate, subscribers):
    """Publish the toss as Imu at ``rate`` once ``subscribers`` are matched; print JSON."""
    from sensor_msgs.msg import Imu

    from eps_ros.nodes.graph import SENSOR
    t, omega, crossings = toss(seconds, rate)
    rclpy, node = _node("bench_imu")
    pub = node.create_publisher(Imu, TOPIC, SENSOR)
    while pub.get_subscription_count() < subscribers:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(2.0)              # every side of the matches up (best effort loses the rest)
    msg = Imu()
    msg.header.frame_id = "imu"
    msg.orientation_covariance[0] = -1.0
    stamps = EPOCH + t
    start = time.monotonic()
    sent = []
    for k in range(len(t)):
        due = start + t[k]
        while time.monotonic() < due:
            time.sleep(max(0.0, min(due - time.monotonic(), 0.001)))
        sec = math.floor(stamps[k])
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, int(round((stamps[k] - sec) * 1e9))
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = \
            map(float, omega[k])
        pub.publish(msg)
        sent.append(time.monotonic())
    print(json.dumps({"sent": len(t), "crossings": [EPOCH + c for c in crossings],
                      "spacing": 1.0 / rate, "wall_span": sent[-1] - sent[0],
                      "send_wall": {"t0": stamps[0], "wall0": sent[0]}}))
    node.destroy_node()
    rclpy.shutdown()


def bare(seconds):
    """Count the Imu messages a bare subscriber with the monitor's QoS takes; print JSON."""
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import Imu

    from eps_ros.nodes.graph import SENSOR
    rclpy, node = _node("bench_bare")
    count = [0]
    node.create_subscription(Imu, TOPIC, lambda msg: count.__setitem__(0, count[0] + 1),
                             SENSOR)
    executor = EventsExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + seconds + 60.0
    last, seen = time.monotonic(), 0
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
        if count[0] != seen:
            seen, last = count[0], time.monotonic()
        elif seen and time.monotonic() - last > 3.0:
            break
    print(json.dumps({"taken": count[0]}))


def listen(seconds, flag):
    """Record the monitor's events (with their arrival) and its last state count; print JSON."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rclpy, node = _node("bench_listen")
    events, counts = [], []
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

    def on_event(msg):
        for status in msg.status:
            values = {v.key: v.value for v in status.values}
            events.append({"kind": status.name.split(": ")[-1], "arrival": time.monotonic(),
                           "t": msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                           "crossing_time": values.get("crossing_time")})

    def on_diag(msg):
        for status in msg.status:
            if status.name.endswith(": tracking"):
                counts.append(int({v.key: v.value for v in status.values}["states"]))

    node.create_subscription(DiagnosticArray, "eps/events", on_event, reliable)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    deadline, after = time.monotonic() + seconds + 90.0, None
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        if after is None and os.path.exists(flag):
            after = len(counts)          # the stream has ended: reports from here on
        # done: three reports since the end, the count standing still
        if after is not None and len(counts) >= after + 3 and counts[-1] == counts[-3]:
            break
    print(json.dumps({"events": events, "states": counts[-1] if counts else 0}))


def one_run(seconds, rate):
    """Run publisher, bare subscriber, monitor and listener once; return the figures."""
    import tempfile
    bindir = os.path.dirname(sys.executable)
    me = [sys.executable, __file__]
    quiet = {"stdout": subprocess.PIPE, "stderr": subprocess.DEVNULL, "text": True}
    with tempfile.TemporaryDirectory() as tmp:
        flag = os.path.join(tmp, "stream")
        monitor = subprocess.Popen(
            [os.path.join(bindir, "monitor"), "--ros-args", "--params-file",
             os.path.join(HERE, "..", "config", "racquet.yaml"), "-p", "input.type:=imu",
             "-p", f"input.topic:={TOPIC}"], stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        listener = subprocess.Popen(me + ["--listen", str(seconds), flag], **quiet)
        bare_sub = subprocess.Popen(me + ["--bare", str(seconds)], **quiet)
        try:
            pub = subprocess.run(me + ["--publish", str(seconds), str(rate), "2"],
                                 timeout=seconds + 120, check=True, **quiet)
            open(flag, "w").close()
            sent = json.loads(pub.stdout)
            taken = json.loads(bare_sub.communicate(timeout=120)[0])["taken"]
            heard = json.loads(listener.communicate(timeout=120)[0])
        finally:
            for p in (monitor, listener, bare_sub):
                p.terminate()
                p.wait(timeout=30)
    # the wall time each state was sent: stamps are sent on a schedule from wall0
    t0, wall0 = sent["send_wall"]["t0"], sent["send_wall"]["wall0"]
    flips = [e for e in heard["events"] if e["kind"] in ("flip", "reversal")]
    late = [1e3 * (e["arrival"] - (wall0 + e["t"] - t0)) for e in heard["events"]]
    errors = []
    for c in sent["crossings"]:
        found = [abs(float(e["crossing_time"]) - c) for e in flips if e["crossing_time"]]
        errors.append(min(found) / sent["spacing"] if found else math.inf)
    gaps = sum(e["kind"] == "gap" for e in heard["events"])
    return {"sent": sent["sent"], "gaps": gaps,
            "missed": [k for k, e in enumerate(errors) if e > 1.0],
            "late_by_kind": {kind: float(np.percentile(
                [x for x, e in zip(late, heard["events"]) if e["kind"] == kind], 99))
                for kind in sorted({e["kind"] for e in heard["events"]})},
            "bare_taken": taken, "monitor_taken": heard["states"],
            "ratio": heard["states"] / taken if taken else math.nan,
            "crossings": len(sent["crossings"]), "flips": len(flips),
            "found": sum(e <= 1.0 for e in errors),
            "worst_crossing_error_samples": max(errors, default=0.0),
            "events": len(heard["events"]),
            "late_ms_p50": float(np.percentile(late, 50)) if late else math.nan,
            "late_ms_p99": float(np.percentile(late, 99)) if late else math.nan}


def main():
    """Run the bench and write bench/results/sensor.json."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=10000.0)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--publish", nargs=3, metavar=("SECONDS", "RATE", "SUBSCRIBERS"))
    parser.add_argument("--bare", metavar="SECONDS")
    parser.add_argument("--listen", nargs=2, metavar=("SECONDS", "FLAG"))
    args = parser.parse_args()
    # DDS stays on this machine (as make bench sets it)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", "42")
    if args.publish:
        return publish(float(args.publish[0]), float(args.publish[1]), int(args.publish[2]))
    if args.bare:
        return bare(float(args.bare))
    if args.listen:
        return listen(float(args.listen[0]), args.listen[1])
    runs = [one_run(args.seconds, args.rate) for _ in range(args.repeats)]
    for r in runs:
        print(f"{args.rate:g} Hz Imu, {args.seconds:g} s: sent {r['sent']}, bare subscriber "
              f"took {r['bare_taken']}, monitor {r['monitor_taken']} ({r['ratio']:.3f}x); "
              f"flips {r['found']}/{r['crossings']} within one sample (worst "
              f"{r['worst_crossing_error_samples']:.2f}), events late p50 "
              f"{r['late_ms_p50']:.1f} / p99 {r['late_ms_p99']:.1f} ms; gaps {r['gaps']}, "
              f"missed {r['missed']}, p99 by kind {r['late_by_kind']}")
    write_results("sensor", {"rate": args.rate, "seconds": args.seconds, "runs": runs})
    return 0


if __name__ == "__main__":
    sys.exit(main())

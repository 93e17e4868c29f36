"""make soak: the simulator under 10 minutes of mixed use; memory, rate and health recorded.

A driver node in this process does one thing every 50 ms, drawn at random: a
parameter change (good or bad, physics, integration, rate, system switch), a
perturbation (good or bad), or a service call (reverse, kick, reset, a short
pause).  It records every eps/state arrival and the simulator's /diagnostics,
and samples the simulator's resident memory every 5 s.  Reported: RSS in the
first and the last minute (growth), the state rate per second (min / median
outside pauses), the longest gap between states outside pauses, the longest
gap between /diagnostics, requests sent and answered.  Writes
bench/results/soak.json.

Usage: python bench/soak.py [--minutes 10] [--rate 1000]
"""

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

PARAMETERS = [
    ("suslov.inertia", [2.0, 0.0, 1.0, 0.0, 3.0, 0.8, 1.0, 0.8, 4.0]),
    ("suslov.inertia", [3.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0]),
    ("suslov.inertia", [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0]),     # refused
    ("sleigh.mass", 1.5), ("sleigh.mass", 1e308), ("sleigh.xi", 0.3),
    ("integration.method", "rk4"), ("integration.method", "gauss4"),
    ("integration.method", "euler"),                                           # refused
    ("integration.dt", 0.005), ("integration.dt", 0.01), ("integration.dt", 1e-7),
    ("real_time_factor", 2.0), ("real_time_factor", 1.0),
    ("publish_rate", 200.0), ("publish_rate", None),                            # back to --rate
    ("perturbation.magnitude", 0.1), ("seed", 7),
    ("system", "suslov"), ("system", "euler_top"), ("system", "chaplygin_sleigh"),
    ("system", "caratheodory_sleigh"), ("system", "suslov_son"), ("suslov_son.n", 5),
    ("suslov_son.n", 4), ("system", "pendulum"),                                # refused
]


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    args = parser.parse_args()

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.srv import SetParameters
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import SetBool, Trigger

    namespace = f"/soak{os.getpid()}"
    # the node's log goes to a file: a pipe nobody reads fills in minutes and blocks it
    log = tempfile.TemporaryFile(mode="w+")
    sim = subprocess.Popen([os.path.join(os.path.dirname(sys.executable), "simulator"),
                            "--ros-args", "-r", f"__ns:={namespace}", "-p",
                            f"publish_rate:={args.rate}"],
                           stdout=log, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    node = rclpy.create_node("soak_driver")
    executor = EventsExecutor()
    executor.add_node(node)
    # the driver must keep up with 1 kHz states and every answer: deep queues
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    states, diags, rss, pauses = [], [], [], []
    node.create_subscription(JointState, f"{namespace}/eps/state",
                             lambda m: states.append(time.monotonic()), deep)
    node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: diags.append(time.monotonic()) if any(
            s.name.startswith(namespace.lstrip("/")) for s in m.status) else None, 10)
    perturb = node.create_publisher(Float64MultiArray, f"{namespace}/eps/perturb", 10)
    clients = {name: node.create_client(kind, f"{namespace}/eps/{name}", qos_profile=deep)
               for name, kind in (("reverse", Trigger), ("kick", Trigger), ("reset", Trigger),
                                  ("pause", SetBool))}
    params = node.create_client(SetParameters, f"{namespace}/eps_simulator/set_parameters",
                                qos_profile=deep)
    for client in (*clients.values(), params):
        client.wait_for_service(30.0)
    rng = random.Random(0)
    sent, futures, labels = 0, [], []
    paused_until = None
    start = time.monotonic()
    end = start + 60.0 * args.minutes
    next_action, next_rss = start, start
    while time.monotonic() < end and sim.poll() is None:
        executor.spin_once(timeout_sec=0.002)
        now = time.monotonic()
        if now >= next_rss:
            rss.append((now - start, rss_kib(sim.pid)))
            next_rss += 5.0
        if paused_until is not None and now >= paused_until:
            futures.append(clients["pause"].call_async(SetBool.Request(data=False)))
            labels.append((now - start, "resume"))
            pauses[-1] = (pauses[-1][0], now + 0.2)
            paused_until = None
            sent += 1
        if now < next_action:
            continue
        next_action += 0.05
        roll = rng.random()
        if roll < 0.35:
            name, value = rng.choice(PARAMETERS)
            value = args.rate if value is None else value
            request = SetParameters.Request(parameters=[ParameterMsg(
                name=name, value=Parameter(name, value=value).get_parameter_value())])
            futures.append(params.call_async(request))
            labels.append((now - start, f"set {name}={value}"))
        elif roll < 0.75:
            n = rng.choice([2, 3, 3, 3, 10])
            data = [rng.gauss(0.0, 0.05) for _ in range(n)]
            if rng.random() < 0.2:
                data[0] = rng.choice([float("nan"), float("inf"), 1e300])
            perturb.publish(Float64MultiArray(data=data))
        elif roll < 0.98 or paused_until is not None:
            name = rng.choice(["reverse", "kick", "reset"])
            futures.append(clients[name].call_async(Trigger.Request()))
            labels.append((now - start, name))
        else:
            futures.append(clients["pause"].call_async(SetBool.Request(data=True)))
            labels.append((now - start, "pause"))
            paused_until = now + 1.0
            pauses.append((now, None))
        sent += 1
    alive = sim.poll() is None
    drain = time.monotonic() + 10.0
    while not all(f.done() for f in futures) and time.monotonic() < drain:
        executor.spin_once(timeout_sec=0.05)
    answered = sum(f.done() for f in futures)
    sim.send_signal(signal.SIGINT)
    rc = sim.wait(10)
    log.seek(0)
    text = log.read()
    traceback, log_lines = "Traceback" in text, len(text.splitlines())
    executor.remove_node(node)
    node.destroy_node()
    rclpy.try_shutdown()

    def in_pause(t0, t1):
        return any(p0 - 0.05 <= t1 and t0 <= (p1 or end) for p0, p1 in pauses)

    arrivals = np.array(states)
    gaps = [(b - a) for a, b in zip(arrivals, arrivals[1:]) if not in_pause(a, b)]
    seconds = np.floor(arrivals - start).astype(int)
    counts = np.bincount(seconds[seconds >= 0])[5:-1]
    rates = [c for s, c in enumerate(counts, start=5) if not in_pause(start + s, start + s + 1)]
    first = [r for t, r in rss if 60.0 <= t < 120.0]
    last = [r for t, r in rss if t >= 60.0 * args.minutes - 60.0]
    result = {
        "minutes": args.minutes, "publish_rate_hz": args.rate,
        "requests_sent": sent, "service_and_parameter_requests": len(futures),
        "answered": answered, "alive_at_end": alive, "exit_code_on_sigint": rc,
        "traceback": traceback, "log_lines": log_lines,
        "rss_mib": {"second_minute": float(np.mean(first)) / 1024,
                    "last_minute": float(np.mean(last)) / 1024,
                    "max": max(r for _, r in rss) / 1024},
        "state_rate_hz_outside_pauses": {"min": int(min(rates)), "median": float(np.median(rates))},
        "longest_state_gap_s_outside_pauses": float(max(gaps)),
        "longest_diagnostics_gap_s": float(np.diff(diags).max()),
        "pauses": len(pauses),
        "first_unanswered": [label for f, label in zip(futures, labels) if not f.done()][:10],
        "rss_samples": rss,
    }
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", "soak.json"), "w") as fh:
        json.dump(result, fh, indent=1)
    print(json.dumps({k: v for k, v in result.items() if k != "rss_samples"}, indent=1))


if __name__ == "__main__":
    main()

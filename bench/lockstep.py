"""make bench (lockstep part): a controller in lockstep with the simulator beside a bare service.

Two rows, measured in the same command on this machine:

- **lockstep**: ``examples/lockstep.py``'s loop against a running simulator (the
  Euler top, one integration step per eps/step call): wait for the stepped state,
  publish a command on eps/effort, call eps/step.  Rounds per second.
- **bare rclpy service**: the same client calling a std_srvs/Trigger service of a
  bare rclpy node in another process that answers at once: the round trip that
  bounds any lockstep loop over DDS.

The ratio says what the simulator's step, state message and command cost on top of
the round trip.  Writes bench/results/lockstep.json.

Usage: python bench/lockstep.py [--rounds 2000] [--repeats 3]
       (role used internally: --serve, the bare service)
"""

import argparse
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "examples"))


def serve():
    """Answer std_srvs/Trigger on eps/step at once, until killed (the baseline's server)."""
    import rclpy
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    rclpy.init()
    node = Node("bare_service")

    def answer(request, response):
        response.success, response.message = True, "done"
        return response

    node.create_service(Trigger, "eps/step", answer)
    from rclpy.executors import ExternalShutdownException
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def bare_round_trips(rounds):
    """Return round trips per second of Trigger calls to the bare service."""
    import rclpy
    from lockstep import Lockstep
    from std_srvs.srv import Trigger
    server = subprocess.Popen([sys.executable, __file__, "--serve"])
    rclpy.init()
    node = Lockstep()
    try:
        node.call("eps/step", Trigger.Request())        # matched and warm
        started = time.perf_counter()
        for _ in range(rounds):
            node.call("eps/step", Trigger.Request())
        return rounds / (time.perf_counter() - started)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        server.terminate()
        server.wait()


def lockstep_rounds(rounds):
    """Return rounds per second of the lockstep loop against a simulator process."""
    import rclpy
    from lockstep import Lockstep, run
    simulator = os.path.join(os.path.dirname(sys.executable), "simulator")
    proc = subprocess.Popen([simulator, "--ros-args", "-p", "system:=euler_top",
                             "-p", "effort.timeout:=0.0"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Lockstep()
    try:
        run(node, 20, 0.2)                              # matched and warm
        _, wall, *_ = run(node, rounds, 0.2)
        return rounds / wall
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        proc.terminate()
        proc.wait()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.serve:
        return serve()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rows = {"lockstep": [], "bare": []}
    for _ in range(args.repeats):               # interleaved: a stall of the VM hits both
        rows["bare"].append(bare_round_trips(args.rounds))
        rows["lockstep"].append(lockstep_rounds(args.rounds))
    median = {name: sorted(values)[len(values) // 2] for name, values in rows.items()}
    from node import write_results
    write_results("lockstep", {"rounds": args.rounds, "runs": rows, "median": median,
                               "ratio": median["lockstep"] / median["bare"]})
    print("| loop | rounds/s (median of %d) | vs bare |" % args.repeats)
    print("|---|---|---|")
    print(f"| bare rclpy Trigger round trip | {median['bare']:.0f} | 1 |")
    print(f"| lockstep: state, command, eps/step | {median['lockstep']:.0f} | "
          f"{median['lockstep'] / median['bare']:.2f}x |")


if __name__ == "__main__":
    sys.exit(main())

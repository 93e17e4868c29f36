"""A controller in lockstep with the simulator: read the state, send a command, step, repeat.

Run it beside the simulator (``ros2 run eps_ros simulator`` or ``make run``)::

    python3 examples/lockstep.py                  # 2000 steps of a damping controller
    python3 examples/lockstep.py --steps 500 --gain 0.5
    python3 examples/lockstep.py --ros-args -r __ns:=/robot1   # a namespaced simulator

It pauses the simulator and resets it, then runs the loop a test or a learning
loop runs: wait for the state the last step published (eps/state), compute the
command, publish it on eps/effort, call eps/step (std_srvs/Trigger; one call
advances ``step.count`` integration steps, default 1) and wait for the answer.
Sim time moves only when the loop says so, whatever the machine's speed, so the
run is the same on a laptop and on a loaded CI runner; with ``noise.seed`` set it
is the same bit for bit.

The law is a damper on the body, u = -c I omega: the energy falls as
T(t) = T(0) exp(-2 c t) (to O(c^2 dt t) under the zero-order hold), which the loop
checks at the end.  It prints the steps per second the round trip allows.

The command arrives on a topic and the step is a service: the node serves the
messages that came before a request first (rclpy's executor takes a wait's
subscriptions before its services), so a command published before the call acts
in its steps.
"""

import argparse
import json
import math
import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)


class Lockstep(Node):
    """The loop's node: eps/state in, eps/effort out, eps/pause, eps/reset, eps/step called."""

    def __init__(self):
        super().__init__("eps_lockstep")
        self.doc, self.state = None, None
        self.create_subscription(String, "eps/description", self._describe, LATCHED)
        self.create_subscription(JointState, "eps/state", self._on_state, 10)
        self.effort = self.create_publisher(JointState, "eps/effort", 10)
        self.services_used = {name: self.create_client(kind, name) for name, kind in (
            ("eps/pause", SetBool), ("eps/reset", Trigger), ("eps/step", Trigger))}

    def _describe(self, msg):
        self.doc = json.loads(msg.data)

    def _on_state(self, msg):
        self.state = msg

    def spin_until(self, condition, timeout, what):
        """Spin until ``condition()``; exit with the reason after ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > end:
                sys.exit(f"lockstep: no {what} after {timeout:g} s (is the simulator running?)")
            rclpy.spin_once(self, timeout_sec=0.05)

    def call(self, name, request, repeatable=False, refusal_ok=False):
        """Call service ``name`` and return its answer; exit if it refuses (unless ``refusal_ok``).

        A new client's first answer can be lost (its reader is not matched yet when
        the server answers); a ``repeatable`` call (one whose repetition changes
        nothing that matters) is sent again until an answer comes.
        """
        client = self.services_used[name]
        self.spin_until(client.service_is_ready, 30.0, f"{name} service")
        end = time.monotonic() + 30.0
        while True:
            future = client.call_async(request)
            wait = 1.0 if repeatable else 30.0
            deadline = time.monotonic() + wait
            while not future.done() and time.monotonic() < deadline:
                rclpy.spin_once(self, timeout_sec=0.05)
            if future.done():
                break
            client.remove_pending_request(future)
            if not repeatable or time.monotonic() > end:
                sys.exit(f"lockstep: no answer from {name} (is the simulator running?)")
        answer = future.result()
        if not answer.success and not refusal_ok:
            sys.exit(f"lockstep: {name} refused: {answer.message}")
        return answer


def run(node, steps, gain):
    """Run the loop; return (sim seconds, wall seconds, T at start, T at end, dt)."""
    node.spin_until(lambda: node.doc is not None, 30.0, "eps/description")
    # each service answers once before the loop: eps/step while running is refused (and a
    # step taken while already paused is undone by the reset), so its first answer may be lost
    node.call("eps/step", Trigger.Request(), repeatable=True, refusal_ok=True)
    node.call("eps/pause", SetBool.Request(data=True), repeatable=True)
    node.state = None
    node.call("eps/reset", Trigger.Request(), repeatable=True)    # twice: the same start
    node.spin_until(lambda: node.state is not None, 30.0, "state after the reset")
    inertia = np.array(node.doc["inertia"], dtype=float)
    dt = float(node.doc["parameters"]["integration.dt"]) * int(
        node.doc["parameters"].get("step.count", 1))
    names = list(node.doc["labels"])

    def energy(msg):
        omega = np.array(msg.velocity)
        return float(0.5 * omega @ inertia @ omega)

    start_t, start_energy = stamp(node.state), energy(node.state)
    started = time.perf_counter()
    for _ in range(steps):
        omega = np.array(node.state.velocity)
        node.effort.publish(JointState(name=names, effort=list(-gain * inertia @ omega)))
        last = node.state
        node.call("eps/step", Trigger.Request())
        node.spin_until(lambda last=last: node.state is not last, 30.0, "stepped state")
    wall = time.perf_counter() - started
    return stamp(node.state) - start_t, wall, start_energy, energy(node.state), dt


def stamp(msg):
    """Return the sim time [s] of a stamped message."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def main():
    """Run the loop against the simulator on this ROS graph; print its rate and its check."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="eps/step calls (default 2000)")
    ap.add_argument("--gain", type=float, default=0.2, help="damping c of u = -c I omega [1/s]")
    args, ros_args = ap.parse_known_args()
    rclpy.init(args=[sys.argv[0]] + ros_args)
    node = Lockstep()
    try:
        sim_seconds, wall, t0, t1, dt = run(node, args.steps, args.gain)
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    expected = t0 * math.exp(-2.0 * args.gain * sim_seconds)
    print(f"lockstep: {args.steps} steps, {sim_seconds:.6g} sim s (dt {dt:g} s per call) in "
          f"{wall:.3g} wall s: {args.steps / wall:.0f} steps/s")
    print(f"lockstep: energy {t0!r} -> {t1!r} J; the damper's law exp(-2 c t) gives "
          f"{expected:.6g} J ({t1 / expected - 1:+.2e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A minimal eps_ros subscriber to copy: the state, its energy, and the monitor's events.

Run it beside the simulator and the monitor (``make run`` starts both)::

    python3 examples/listener.py                      # or: --ros-args -r __ns:=/robot1

The energy is computed from the inertia in ``eps/description`` (T = 1/2 w.I.w,
eq. 1.5 of Kozlov's paper): for a system without friction it stays constant.
"""

import json
import signal

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import String

# the description is latched (transient_local): a late subscriber still gets it
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
EVENTS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
PRINT_EVERY = 100   # states


class Listener(Node):
    """Print the energy every PRINT_EVERY states and every event as it comes."""

    def __init__(self):
        super().__init__("eps_listener")
        self.inertia = None
        self.states = 0
        self.create_subscription(String, "eps/description", self.on_description, LATCHED)
        self.create_subscription(JointState, "eps/state", self.on_state, 10)
        self.create_subscription(DiagnosticArray, "eps/events", self.on_events, EVENTS)

    def on_description(self, msg):
        """Keep the inertia of the system (and print what it is)."""
        doc = json.loads(msg.data)
        self.inertia = doc["inertia"]
        print(f"system {doc['system']} (revision {doc['revision']}): n = {doc['n']}, "
              f"{len(doc['steady_motions'])} steady lines", flush=True)

    def on_state(self, msg):
        """Print t, omega and T = 1/2 w.I.w every PRINT_EVERY states."""
        w = list(msg.velocity)
        if self.inertia is None or len(w) != len(self.inertia):
            return
        self.states += 1
        if self.states % PRINT_EVERY == 0:
            energy = 0.5 * sum(w[i] * self.inertia[i][j] * w[j]
                               for i in range(len(w)) for j in range(len(w)))
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            print(f"t = {t:8.3f} s  {dict(zip(msg.name, (round(x, 4) for x in w)))}  "
                  f"energy = {energy:.12f}", flush=True)

    def on_events(self, msg):
        """Print each event's kind, sim time and sentence."""
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            print(f"event {values['kind']} at t = {float(values['sim_time']):.3f} s: "
                  f"{status.message}", flush=True)


def main():
    """Spin until Ctrl-C (SIGINT) or SIGTERM."""
    # a flag, not rclpy's KeyboardInterrupt: raised inside rclpy's C++ code (taking a
    # message) it turns into a RuntimeError and a traceback instead of a clean exit
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda number, _frame: stop.append(number))
    node = Listener()
    try:
        while not stop:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

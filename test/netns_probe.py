"""A probe that runs on the other "host" (inside a network namespace): records what arrives.

``record NAMESPACE``: prints one JSON line per eps/description, eps/events and
/diagnostics message, and one per second with the eps/state count and last stamp
(the states themselves stay here: at 1 kHz a line each would cost more than
receiving them).  ``call SERVICE``: calls a std_srvs/Trigger and prints the answer.
"""

import json
import signal
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from eps_ros.host.stamps import sim_time

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
STREAM = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def out(**line):
    print(json.dumps({"arrival": time.monotonic(), **line}), flush=True)


def statuses(msg):
    return [{"name": s.name, "level": s.level[0], "message": s.message,
             "values": {kv.key: kv.value for kv in s.values}} for s in msg.status]


def record(namespace):
    node = rclpy.create_node("netns_probe")
    states = {"count": 0, "stamp": None}

    def on_state(msg):
        states["count"] += 1
        states["stamp"] = sim_time(msg)

    node.create_subscription(String, f"{namespace}/eps/description",
                             lambda m: out(topic="description", doc=json.loads(m.data)), LATCHED)
    node.create_subscription(DiagnosticArray, f"{namespace}/eps/events",
                             lambda m: out(topic="events", stamp=sim_time(m),
                                           statuses=statuses(m)), STREAM)
    node.create_subscription(DiagnosticArray, "/diagnostics",
                             lambda m: out(topic="diagnostics", statuses=statuses(m)), 10)
    node.create_subscription(JointState, f"{namespace}/eps/state", on_state, STREAM)
    node.create_timer(0.2, lambda: out(topic="states", **states))
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    while not stop:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()


def call(service):
    node = rclpy.create_node("netns_caller")
    client = node.create_client(Trigger, service)
    if not client.wait_for_service(timeout_sec=20.0):
        print(json.dumps({"success": False, "message": "no service"}))
        return 1
    future = client.call_async(Trigger.Request())
    rclpy.spin_until_future_complete(node, future, timeout_sec=20.0)
    response = future.result()
    print(json.dumps({"success": bool(response and response.success),
                      "message": response.message if response else "no answer"}))
    node.destroy_node()
    return 0


def main():
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    try:
        return record(sys.argv[2]) if sys.argv[1] == "record" else call(sys.argv[2])
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())

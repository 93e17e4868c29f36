"""What both nodes share on the ROS graph: QoS, the guarded publish, names, logs, the mirror.

One place for each, so the simulator and the monitor cannot drift apart: the
latched profile of eps/description, the reliable stream of states and
events, a publish that a refusing DDS cannot turn into a crash, the status
name /diagnostics aggregators match on, a logger called by level, and the
Rerun mirror's lifecycle (rerun imported only by a node that mirrors).
"""

from __future__ import annotations

from rclpy._rclpy_pybind11 import RCLError  # rclpy raises this for a failed rcl call
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..host.repeated_log import RepeatedLog

#: eps/description: the latest document reaches a node that joins later (robot_description).
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
#: The monitor's states in and events out: reliable and deep, so a 1 kHz burst is not dropped.
STREAM = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                    reliability=ReliabilityPolicy.RELIABLE)
#: A sensor's topic (input.type): best effort, which matches a publisher of either
#: reliability (REP-2003's sensor data profile), and deep enough that a 10 kHz IMU's
#: burst over a 0.1 s stall of this process is kept.
SENSOR = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                    reliability=ReliabilityPolicy.BEST_EFFORT)
#: Service requests queue this deep before DDS drops one (rclpy's default is 10).
SERVICE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
#: A repeated cause (a refused publish, a refused input) is logged once per this many seconds.
LOG_INTERVAL = 10.0


def leveled(logger):
    """Return ``log(level, text)`` writing to an rclpy logger (level 'INFO', 'WARN', 'ERROR').

    rclpy ties one call site to one severity: one call per level.
    """
    def log(level, text):
        if level == "ERROR":
            logger.error(text)
        elif level == "WARN":
            logger.warning(text)
        else:
            logger.info(text)
    return log


def status_name(node):
    """Return a node's name in /diagnostics: fully qualified without the leading '/'."""
    return node.get_fully_qualified_name().lstrip("/")


class Sender:
    """Publish on a node's publishers; a message DDS refuses is dropped, counted, logged.

    rmw_fastrtps raises when a reliable writer's history is full of samples that a
    reader behind a slow link has not acknowledged: that reader misses the
    message, the rest of the graph must not lose the node.  Every publisher of
    both nodes goes through :meth:`send`.
    """

    def __init__(self, logger, interval=LOG_INTERVAL):
        self.drops = RepeatedLog(logger.warning, interval)

    def send(self, publisher, msg):
        """Publish ``msg`` on ``publisher``; return False when it was dropped."""
        try:
            publisher.publish(msg)
        except RCLError as exc:
            self.drops.log(publisher.topic_name,
                           f"{publisher.topic_name}: a message was dropped ({exc})")
            return False
        return True

    @property
    def dropped(self):
        """Messages dropped so far."""
        return self.drops.total


def open_mirror(node_kind, params, node_name, log, **context):
    """Return a node's Rerun mirror as the ``rerun.*`` parameters ask, or None when off.

    ``node_kind`` is 'simulator' or 'monitor'; rerun takes ~0.4 s to import, so
    only a node that mirrors pays for it.  OSError or RuntimeError when the
    recording cannot be opened.
    """
    if params["rerun.mode"] == "off":
        return None
    if node_kind == "simulator":
        from ..mirror.simulator_mirror import SimulatorMirror as Mirror
    else:
        from ..mirror.monitor_mirror import MonitorMirror as Mirror
    return Mirror.open(params, node=node_name, log=log, **context)


def close_mirror(mirror, log=None):
    """Close a node's mirror (a file gets its footer) if there is one; return None.

    A mirror that named its files itself (no ``rerun.path``, as in a launch with
    ``rerun_mode:=save``) says where they are with ``log``; a caller that chose the
    paths (``eps-ros run``) prints them itself.
    """
    if mirror is not None:
        mirror.close()
        line = mirror.saved()
        if line and log is not None:
            log("INFO", line)
    return None

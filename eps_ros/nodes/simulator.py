"""The ``eps_simulator`` node: one EPS system integrated in real time on the ROS graph.

Interface (docs/ros.md, "Topics and services"): publishes ``eps/state``, ``eps/odom``,
``eps/description`` (transient_local), ``eps/markers`` (transient_local),
``/diagnostics``, ``/tf`` and ``/clock`` (both optional); serves
``eps/reset``, ``eps/reverse``, ``eps/kick``, ``eps/pause``; listens on
``eps/perturb`` and ``eps/effort`` (the command input: a labelled generalized
force, sensor_msgs/JointState ``name`` + ``effort``).  The running system, its
changes and its revisions are
:class:`eps_ros.host.simulation_host.SimulationHost`; this node holds the ROS
entities and maps them onto it, as turtlesim's frame holds its turtle.
"""

from __future__ import annotations

import json
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from ..host.pacing import spin_at_rate
from ..host.parameter_policy import SIMULATOR_PARAMETERS, ParameterPolicy, ParameterRefused
from ..host.simulation_host import SimulationHost
from .graph import LATCHED, SERVICE_QOS, Sender, close_mirror, leveled, open_mirror, status_name
from .markers import MARKER_PERIOD, MarkerScene
from .messages import StateMessages, TFMessage, diagnostic_status, diagnostics, stamp
from .parameters import (
    declare_all,
    parameter_value,
    resolve_custom_file,
    ros_parameter,
    value_of,
)
from .runner import run_node

NODE_NAME = "eps_simulator"
#: Share of a tick period the integration may take; the rest publishes and serves.
WORK_SHARE = 0.5
#: How long after start-up the graph is searched for a second node of this name [s]
#: (discovery on a loaded machine can take several seconds).
NAME_CHECK_SECONDS = 30.0
#: History of eps/state and eps/odom (keep-last, reliable).  Deeper histories (100, 1000)
#: were tried: rmw_fastrtps then refused publishes to a reader behind a slow link more
#: often, blocking the tick for its max_blocking_time each time.
STATE_DEPTH = 10
#: History of /tf, as tf2's own broadcasters keep it.
TF_DEPTH = 100


class SimulatorNode(Node):
    """Integrate the selected system in real time and publish it (the host does the work)."""

    def __init__(self):
        self.mirror = self._log = None  # first: destroy_node may run if construction fails
        super().__init__(NODE_NAME)
        declare_all(self, SIMULATOR_PARAMETERS)
        log = self._log = leveled(self.get_logger())
        host = self.host = SimulationHost(
            ParameterPolicy(resolve_custom_file),
            {spec.name: parameter_value(self, spec.name) for spec in SIMULATOR_PARAMETERS},
            log=log)
        try:
            self.mirror = open_mirror("simulator", host.params, NODE_NAME, log,
                                      recording_id=host.recording_id, system=host.model.name,
                                      started=host.recording_started)
        except (OSError, RuntimeError) as exc:
            raise ParameterRefused("rerun.path", f"cannot mirror into Rerun: {exc}") from None
        if self.mirror is not None:     # the monitor names its file after it, and says so
            host.recording_file = self.mirror.file
        self.sender = Sender(self.get_logger())
        self.msgs = None
        self.name_taken = False
        self._accepted = None       # the change on-set checked, for post-set to carry out
        self._restoring = False

        self.pub_state = self.create_publisher(JointState, "eps/state", STATE_DEPTH)
        self.pub_measurement = self.create_publisher(JointState, "eps/measurement", STATE_DEPTH)
        self.pub_odom = self.create_publisher(Odometry, "eps/odom", STATE_DEPTH)
        self.pub_description = self.create_publisher(String, "eps/description", LATCHED)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_clock = (self.create_publisher(ClockMsg, "/clock", 10)
                          if host.params["publish_clock"] else None)
        self.pub_tf = None
        if host.params["publish_tf"] and TFMessage is not None:
            self.pub_tf = self.create_publisher(TFMessage, "/tf", TF_DEPTH)
        elif host.params["publish_tf"]:
            log("INFO", "tf2_msgs cannot be imported: no /tf (it comes with a ROS install; "
                        "`make venv` builds it); eps/odom carries the same pose")
        self.pub_markers = self.create_publisher(MarkerArray, "eps/markers", LATCHED)
        self.markers = None
        self._markers_sent = -float("inf")
        for name, kind, call in (("eps/reset", Trigger, lambda request: host.reset()),
                                 ("eps/reverse", Trigger, lambda request: host.reverse()),
                                 ("eps/kick", Trigger, lambda request: host.kick()),
                                 ("eps/pause", SetBool, lambda request: host.pause(request.data)),
                                 ("eps/step", Trigger, self._step)):
            self.create_service(kind, name, self._served(name, call), qos_profile=SERVICE_QOS)
        self.create_subscription(Float64MultiArray, "eps/perturb",
                                 lambda msg: host.perturb(msg.data), 10)
        self.create_subscription(JointState, "eps/effort",
                                 lambda msg: host.effort(msg.name, msg.effort), 10)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_diagnostics, clock=wall)
        self._started = time.monotonic()
        self._name_checks = self.create_timer(1.0, self._check_name, clock=wall)
        host.listen(self._publish_description, self._note, self._restore)
        self.get_logger().info(
            f"{host.sim.model.name}: n = {host.sim.system.n}, p = {host.sim.system.p}, "
            f"{host.lines_found()}; {host.sim.method.name} dt = {host.sim.dt:g} s, "
            f"publishing at {host.params['publish_rate']:g} Hz")

    @property
    def period(self):
        """Seconds between ticks (1 / publish_rate)."""
        return self.host.period

    # -- parameters: on-set validates, post-set carries out ---------------------
    def _check_parameters(self, request):
        self._accepted = None
        if self._restoring:
            return SetParametersResult(successful=True)
        try:
            self._accepted = self.host.check({p.name: value_of(p) for p in request})
        except ParameterRefused as exc:
            self.host.refused(f"parameter {exc.name}", f"parameter change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters):
        accepted, self._accepted = self._accepted, None
        if accepted is not None:
            self.host.apply(accepted)

    def _restore(self, params):
        """Set the ROS parameters back to ``params`` (the host already has)."""
        back = [ros_parameter(spec, params[spec.name]) for spec in SIMULATOR_PARAMETERS
                if params[spec.name] != parameter_value(self, spec.name)]
        self._restoring = True
        try:
            self.set_parameters(back)
        finally:
            self._restoring = False

    # -- output ---------------------------------------------------------------
    def tick(self, wall):
        """Integrate the steps due at monotonic time ``wall`` and publish the state."""
        running = not self.host.halted
        if self.host.advance(wall, WORK_SHARE):
            self._publish_state()
        elif running and self.host.halted:
            self._publish_diagnostics()     # a halt is reported at once, not within 1 s

    def _publish_state(self):
        sim, msgs = self.host.sim, self.msgs
        msgs.fill(sim)
        self.sender.send(self.pub_state, msgs.state)
        # drawn whether or not anyone listens (a replay must not depend on it), sent only
        # to a subscriber: a second message per tick is not free at 1 kHz
        measured = self.host.measured(msgs.state.velocity)
        if self.pub_measurement.get_subscription_count():
            msgs.measure(measured)
            self.sender.send(self.pub_measurement, msgs.measurement)
        if msgs.odom is not None:
            self.sender.send(self.pub_odom, msgs.odom)
            if self.pub_tf is not None and msgs.tf is not None:
                self.sender.send(self.pub_tf, msgs.tf)
            self._mark(sim, msgs.state.velocity)
        if self.pub_clock is not None:
            self.sender.send(self.pub_clock, msgs.clock)
        if self.mirror is not None:
            applied = self.host.acting_effort
            self.mirror.state(sim.t, msgs.state.velocity, msgs.state.effort,
                              sim.pose.values() if msgs.odom is not None else None,
                              applied.u if applied is not None else None,
                              self.host.acting_noise)

    def _mark(self, sim, omega):
        """Add the state to the markers' paths; send them every MARKER_PERIOD wall seconds."""
        markers = self.markers
        if markers is None or not markers.drawn:
            return
        if markers.due(sim.t):          # the pose is worked out only for a path point
            markers.add(sim.t, sim.pose.values(), omega)
        now = time.monotonic()
        if now - self._markers_sent >= MARKER_PERIOD:
            self._markers_sent = now
            self.sender.send(self.pub_markers, markers.message())

    def _describe_markers(self, doc, params):
        """Start new markers for a description that changes them (a new trajectory too)."""
        frames = (params["frame_id"], params["child_frame_id"])
        if self.markers is not None and self.markers.key == MarkerScene.key_of(doc, *frames):
            return
        self.markers = MarkerScene(doc, *frames)
        self._markers_sent = time.monotonic()
        self.sender.send(self.pub_markers, self.markers.message(replace=True))

    def _publish_description(self, doc):
        """Publish a new revision (the host's one announce path); messages follow the system."""
        params = self.host.running_params
        if self.msgs is None or self.msgs.system is not self.host.sim.system:
            self.msgs = StateMessages(self.host.sim, params["frame_id"], params["child_frame_id"])
        else:
            self.msgs.set_frames(params["frame_id"], params["child_frame_id"])
        self.sender.send(self.pub_description, String(data=json.dumps(doc)))
        self._describe_markers(doc, params)
        if self.mirror is not None:
            self.mirror.describe(doc)

    def _note(self, t, text, level):
        if self.mirror is not None:
            self.mirror.note(t, text, level)

    def _step(self, request):
        """eps/step: the host takes the steps, the state at the last one is published."""
        answer = self.host.step()
        if answer.success:
            self._publish_state()
        return answer

    def _served(self, name, call):
        """Return a service callback: the host answers, the answer goes into the recording."""
        def served(request, response):
            answer = call(request)
            response.success, response.message = answer.success, answer.message
            self.host.note(f"{name}: {answer.message}", "INFO" if answer.success else "WARN")
            return response
        return served

    def _publish_diagnostics(self):
        self.host.refusals.flush()
        self.sender.drops.flush()
        if self.mirror is not None:
            self.mirror.flush(force=True)   # paused or slow: rows wait at most a second
        level, message, values = self.host.health()
        if level == "OK" and self.name_taken:
            level, message = "WARN", "another node of this name is on the graph"
        values["dropped_messages"] = self.sender.dropped
        self.sender.send(self.pub_diagnostics, diagnostics(
            stamp(self.host.sim.t),
            diagnostic_status(f"{status_name(self)}: simulation", level, message,
                              self.host.sim.model.name, values)))

    def _check_name(self):
        """Warn once if another node of this name is on the graph (discovery takes a moment)."""
        ours = (self.get_name(), self.get_namespace())
        if self.get_node_names_and_namespaces().count(ours) > 1 and not self.name_taken:
            self.name_taken = True
            self.get_logger().warning(
                f"another node named {self.get_fully_qualified_name()} is on this ROS graph: "
                "parameter calls reach one of the two and eps/description alternates; start "
                "this one in another namespace (-r __ns:=/robot2) or under another name "
                "(-r __node:=eps_simulator2)")
        if time.monotonic() - self._started > NAME_CHECK_SECONDS or self.name_taken:
            self._name_checks.cancel()

    def destroy_node(self):
        """Close the recording (a file gets its footer), then destroy the node."""
        self.mirror = close_mirror(self.mirror, self._log)
        super().destroy_node()


def main(args=None):
    """Run the node until SIGINT or SIGTERM; exit status 0, 1 on a bad configuration."""
    def loop(executor, node, stopped):
        spin_at_rate(lambda timeout: executor.spin_once(timeout_sec=timeout), node.tick,
                     lambda: node.period, stopped)

    return run_node(SimulatorNode, NODE_NAME, args, loop)


if __name__ == "__main__":
    sys.exit(main())

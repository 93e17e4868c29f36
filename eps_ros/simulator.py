"""The ``eps_simulator`` node: one EPS system integrated in real time on the ROS graph.

Interface (README, "Topics and services"): publishes ``eps/state``, ``eps/odom``,
``eps/description`` (transient_local), ``/diagnostics`` and optionally ``/clock``; serves
``eps/reset``, ``eps/reverse``, ``eps/kick``, ``eps/pause``; listens on
``eps/perturb``.  The physics is :class:`eps_ros.dynamics.simulation.Simulation`;
this module only maps parameters, services and messages onto it.
"""

from __future__ import annotations

import json
import os
import sys
import time
import uuid

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from .dynamics import catalog
from .dynamics.description import describe
from .dynamics.errors import ModelError
from .dynamics.integrators import make_method
from .dynamics.simulation import Simulation
from .messages import StateMessages, diagnostic_status, diagnostics
from .node_parameters import ALL_PARAMETERS, BY_NAME, check_node_value, declare_all, read, value_of
from .node_runner import run_node
from .pacing import Pacer, spin_at_rate

NODE_NAME = "eps_simulator"
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
#: Parameters that define the model (a change rebuilds the system).
PHYSICS = frozenset(p.name for p in catalog.PARAMETERS) - {
    "initial.omega", "integration.method", "integration.dt"}


def resolve_custom_file(path):
    """Return ``path``, or its place under share/eps_ros when it is relative and not here."""
    if not path or os.path.isabs(path) or os.path.exists(path):
        return path
    try:
        from ament_index_python.packages import get_package_share_directory
        shared = os.path.join(get_package_share_directory("eps_ros"), path)
    except (ImportError, LookupError):
        return path
    return shared if os.path.exists(shared) else path


def physics_of(params):
    """Return the catalog's flat parameters (custom.file resolved) from all node parameters."""
    out = {name: params[name] for name in catalog.PARAMETER_BY_NAME}
    out["custom.file"] = resolve_custom_file(out["custom.file"])
    return out


def check_all_users(changed, params):
    """Build every catalog system a changed parameter feeds, so a bad value is refused now."""
    physics = physics_of(params)
    for name in changed:
        for system in catalog.systems_using(name):
            if system != params["system"] and not (system == "custom" and not physics[name]):
                catalog.build({**physics, "system": system})


class Simulator(Node):
    """Integrate the selected system in real time and publish it."""

    def __init__(self):
        super().__init__(NODE_NAME)
        declare_all(self)
        self.params = {spec.name: read(self, spec.name) for spec in ALL_PARAMETERS}
        self.sim = self._new_simulation(self.params)
        self.msgs = StateMessages(self.sim, self.params["frame_id"],
                                  self.params["child_frame_id"])
        self.rng = np.random.default_rng(self.params["seed"])
        self.revision = 0
        self.recording_id = str(uuid.uuid4())
        self.paused = False
        self.halted = None  # why integration stopped on its own, or None
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)

        self.pub_state = self.create_publisher(JointState, "eps/state", 10)
        self.pub_odom = self.create_publisher(Odometry, "eps/odom", 10)
        self.pub_description = self.create_publisher(String, "eps/description", LATCHED)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_clock = (self.create_publisher(ClockMsg, "/clock", 10)
                          if self.params["publish_clock"] else None)
        self.create_service(Trigger, "eps/reset", self._on_reset)
        self.create_service(Trigger, "eps/reverse", self._on_reverse)
        self.create_service(Trigger, "eps/kick", self._on_kick)
        self.create_service(SetBool, "eps/pause", self._on_pause)
        self.create_subscription(Float64MultiArray, "eps/perturb", self._on_perturb, 10)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        rate = self.params["publish_rate"]
        self.pacer = Pacer(self.params["real_time_factor"], 1.0 / rate)
        self.create_timer(1.0, self._publish_diagnostics, clock=self.wall)
        self._window = (time.monotonic(), self.sim.t, self.pacer.overruns)
        self._publish_description()
        self.get_logger().info(
            f"{self.sim.model.name}: n = {self.sim.system.n}, p = {self.sim.system.p}, "
            f"{len(self.sim.steady.lines)} steady lines; {self.sim.method.name} dt = "
            f"{self.sim.dt:g} s, publishing at {rate:g} Hz")

    # -- building -------------------------------------------------------------
    def _new_simulation(self, params):
        model = catalog.build(physics_of(params))
        omega0 = params["initial.omega"]
        if len(omega0) not in (0, model.system.n):
            self.get_logger().warning(
                f"initial.omega has {len(omega0)} values but {model.name} has n = "
                f"{model.system.n}; starting from the default initial condition")
            omega0 = []
        return Simulation(model, method=params["integration.method"],
                          dt=catalog.check_scalar(BY_NAME["integration.dt"],
                                                  params["integration.dt"]),
                          initial_omega=omega0)

    def _plan(self, changes, params):
        """Return (Simulation, kept): the one ``params`` asks for, validated; kept = state kept."""
        for name in changes:
            if name not in catalog.PARAMETER_BY_NAME:
                check_node_value(name, params[name])
        physics = PHYSICS & set(changes)
        check_all_users(physics, params)
        sim = self.sim
        if "system" in changes or any(params["system"] in catalog.systems_using(name)
                                      for name in physics):
            sim = self._new_simulation(params)
            same_system = params["system"] == self.params["system"]
            kept = same_system and sim.system.n == self.sim.system.n and \
                "initial.omega" not in changes
            if kept:
                sim.continue_from(self.sim)
            return sim, kept
        if "integration.method" in changes:
            make_method(params["integration.method"], sim.system)
        if "integration.dt" in changes:
            catalog.check_scalar(BY_NAME["integration.dt"], params["integration.dt"])
        if "initial.omega" in changes and len(params["initial.omega"]):
            sim.check_omega(params["initial.omega"], "initial.omega")
        return sim, True

    def _on_set_parameters(self, request):
        changes = {p.name: value_of(p) for p in request}
        params = {**self.params, **changes}
        try:
            sim, kept = self._plan(changes, params)
        except ModelError as exc:
            self.get_logger().error(f"parameter change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self._apply(sim, kept, changes, params)
        return SetParametersResult(successful=True)

    def _apply(self, sim, kept, changes, params):
        old = self.sim
        self.params = params
        if sim is not old:
            self.sim = sim
            self.msgs = StateMessages(sim, params["frame_id"], params["child_frame_id"])
            self.halted = None
            self.get_logger().info(
                f"{sim.model.name}: " + (f"state kept, energy {old.energy:.12g} -> "
                                         f"{sim.energy:.12g}" if kept else
                                         "restarted from its initial condition"))
        elif {"integration.method", "integration.dt"} & set(changes):
            sim.set_integration(params["integration.method"], params["integration.dt"])
        if "initial.omega" in changes and sim is old:
            sim.set_initial(params["initial.omega"])
            sim.reset()
        if {"frame_id", "child_frame_id"} & set(changes):
            self.msgs.set_frames(params["frame_id"], params["child_frame_id"])
        if "seed" in changes:
            self.rng = np.random.default_rng(params["seed"])
        self.pacer.real_time_factor = params["real_time_factor"]
        self.pacer.tick_period = 1.0 / params["publish_rate"]
        self.pacer.anchor(time.monotonic(), self.sim.t)
        self.revision += 1
        self._publish_description()

    # -- running --------------------------------------------------------------
    @property
    def period(self):
        """Seconds between ticks (1 / publish_rate)."""
        return 1.0 / self.params["publish_rate"]

    def tick(self, wall):
        """Integrate the steps due at monotonic time ``wall`` and publish the state."""
        if self.halted:
            return
        if not self.paused:
            try:
                self.sim.advance_to(self.pacer.target(wall, self.sim.t), latest_step=True)
            except ModelError as exc:
                return self._halt(str(exc))
            if not self.sim.is_finite():
                return self._halt(f"the state became non-finite near t = {self.sim.t:.6g} s")
        self.msgs.fill(self.sim)
        self.pub_state.publish(self.msgs.state)
        if self.msgs.odom is not None:
            self.pub_odom.publish(self.msgs.odom)
        if self.pub_clock is not None:
            self.pub_clock.publish(self.msgs.clock)

    def _halt(self, reason):
        self.halted = f"{reason}; integration stopped, call eps/reset"
        self.get_logger().error(self.halted)
        self._publish_diagnostics()

    def _publish_diagnostics(self):
        wall, t, overruns = time.monotonic(), self.sim.t, self.pacer.overruns
        wall0, t0, overruns0 = self._window
        self._window = (wall, t, overruns)
        achieved = (t - t0) / (wall - wall0) if wall > wall0 and t >= t0 else 0.0
        if self.halted:
            level, message = "ERROR", self.halted
        elif overruns > overruns0:
            level, message = "WARN", (f"{overruns - overruns0} overruns in the last "
                                      f"{wall - wall0:.2g} s: running slower than real time")
        else:
            level, message = "OK", "paused" if self.paused else "running"
        finite = self.sim.is_finite()
        values = {
            "system": self.sim.model.name,
            "energy": self.sim.energy if finite else float("nan"),
            "energy_drift": self.sim.energy_drift if finite else float("nan"),
            "sim_time": t,
            "real_time_factor": achieved,
            "real_time_factor_target": self.pacer.real_time_factor,
            "overruns": overruns,
            "lost_sim_time": self.pacer.lost_sim_time,
            "paused": self.paused,
            "method": self.sim.method.name,
            "dt": self.sim.dt,
            "steps": self.sim.steps,
        }
        self.pub_diagnostics.publish(diagnostics(
            self.get_clock().now().to_msg(),
            diagnostic_status(f"{self.get_fully_qualified_name()}: simulation", level,
                              message, self.sim.model.name, values)))

    def _publish_description(self):
        doc = describe(self.sim, parameters=dict(self.params))
        doc.update(revision=self.revision, recording_id=self.recording_id, sim_time=self.sim.t)
        self.pub_description.publish(String(data=json.dumps(doc)))

    # -- services and input ---------------------------------------------------
    def _on_reset(self, request, response):
        self.sim.reset()
        self.rng = np.random.default_rng(self.params["seed"])
        self.halted = None
        self.pacer.anchor(time.monotonic(), self.sim.t)
        response.success = True
        response.message = f"reset to omega = {_fmt(self.sim.omega)}, t = 0"
        return response

    def _refuse_if_halted(self, response):
        if self.halted:
            response.success, response.message = False, self.halted
            return True
        return False

    def _on_reverse(self, request, response):
        if not self._refuse_if_halted(response):
            self.sim.reverse()
            response.success = True
            response.message = f"omega reversed to {_fmt(self.sim.omega)} at t = {self.sim.t:.6g}"
        return response

    def _on_kick(self, request, response):
        if self._refuse_if_halted(response):
            return response
        sysm = self.sim.system
        direction = sysm.project(self.rng.standard_normal(sysm.n))
        scale = self.params["perturbation.magnitude"] * max(np.linalg.norm(self.sim.omega), 1e-12)
        delta = scale * direction / np.linalg.norm(direction)
        self.sim.perturb(delta)
        response.success = True
        response.message = f"kicked by delta omega = {_fmt(delta)} at t = {self.sim.t:.6g}"
        return response

    def _on_pause(self, request, response):
        self.paused = bool(request.data)
        if not self.paused:
            self.pacer.anchor(time.monotonic(), self.sim.t)
        response.success = True
        response.message = ("paused" if self.paused else "resumed") + f" at t = {self.sim.t:.6g}"
        return response

    def _on_perturb(self, msg):
        if self.halted:
            self.get_logger().error(f"eps/perturb refused: {self.halted}")
            return
        try:
            self.sim.perturb(msg.data)
        except ModelError as exc:
            self.get_logger().error(f"eps/perturb refused: {exc}")


def _fmt(v):
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def main(args=None):
    """Run the node until SIGINT or SIGTERM; exit status 0, 1 on a bad configuration."""
    def loop(executor, node, stopped):
        spin_at_rate(lambda timeout: executor.spin_once(timeout_sec=timeout), node.tick,
                     lambda: node.period, stopped)

    return run_node(Simulator, NODE_NAME, args, loop)


if __name__ == "__main__":
    sys.exit(main())

"""The ``eps_simulator`` node: one EPS system integrated in real time on the ROS graph.

Interface (README, "Topics and services"): publishes ``eps/state``, ``eps/odom``,
``eps/description`` (transient_local), ``/diagnostics`` and optionally ``/clock``; serves
``eps/reset``, ``eps/reverse``, ``eps/kick``, ``eps/pause``; listens on
``eps/perturb``.  The physics is :class:`eps_ros.dynamics.simulation.Simulation`;
this module only maps parameters, services and messages onto it.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import uuid

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult

# rclpy raises this for a failed rcl call; it is not re-exported elsewhere
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from .dynamics.description import describe
from .dynamics.errors import ModelError
from .dynamics.simulation import Simulation
from .dynamics.steady_motions import SteadySet
from .dynamics.steady_search import SYNC_PATHS, SteadySearch, find_steady_motions, search_paths
from .messages import StateMessages, diagnostic_status, diagnostics, stamp
from .node_parameters import declare_all, parameter_value, ros_parameter, value_of
from .node_runner import leveled, run_node
from .pacing import Pacer, spin_at_rate
from .parameter_policy import SIMULATOR_PARAMETERS, ParameterPolicy, ParameterRefused, start_omega
from .repeated_log import RepeatedLog

NODE_NAME = "eps_simulator"
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
#: Service requests queue this deep before DDS drops one (rclpy's default is 10).
SERVICE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
#: A switch to a system of p <= 8 whose steady motions take longer than this [s] is
#: swapped in when they are found, so a parameter call is answered at once.
SYNC_BUILD = 0.1
#: Share of a tick period the integration may take; the rest publishes and serves.
WORK_SHARE = 0.5
#: How long after start-up the graph is searched for a second node of this name [s]
#: (discovery on a loaded machine can take several seconds).
NAME_CHECK_SECONDS = 30.0
#: A repeated refusal (eps/perturb, parameters) is logged once per this many seconds.
LOG_INTERVAL = 10.0
#: History of eps/state and eps/odom (keep-last, reliable).  Deeper histories (100, 1000)
#: were tried: rmw_fastrtps then refused publishes to a reader behind a slow link more
#: often, blocking the tick for its max_blocking_time each time.
STATE_DEPTH = 10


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


def new_simulation(model, params, steady):
    """Return the Simulation of ``model`` with the integration and start ``params`` ask for."""
    return Simulation(model, method=params["integration.method"], dt=params["integration.dt"],
                      initial_omega=start_omega(model, params), steady=steady)


def steady_for(model):
    """Return (SteadySet, SteadySearch or None) for a model about to run at start-up.

    Up to SYNC_PATHS homotopy paths (p <= 8) the search is done here; a larger one
    runs in the background and the set is pending meanwhile.  A ModelError says why
    the search failed.
    """
    if search_paths(model.system) <= SYNC_PATHS:
        return find_steady_motions(model.system), None
    return SteadySet(model.system.p, pending=True), SteadySearch(model.system)


class Build:
    """A changed model of p <= 8 waiting for its steady motions, which set its default start.

    The search runs on a worker thread; the running system goes on meanwhile and the
    new one is swapped in by the tick that finds the search done.
    """

    def __init__(self, change, restart):
        self.change, self.restart = change, restart
        self.search = SteadySearch(change.model.system)

    def done(self, wait=0.0):
        """Return True once the search has ended."""
        return self.search.done(wait)


class SimulatorNode(Node):
    """Integrate the selected system in real time and publish it.

    Sim time is the one clock: every stamp (eps/state, eps/odom, /clock,
    /diagnostics) and the description's ``sim_time`` read it; it never goes
    back (eps/reset and a ``system`` switch restart the trajectory, not the
    clock) and a stamp is never published twice (nothing is published while
    paused or halted).
    """

    def __init__(self):
        self.mirror = None      # first: destroy_node may run if construction fails
        super().__init__(NODE_NAME)
        declare_all(self, SIMULATOR_PARAMETERS)
        self.policy = ParameterPolicy(resolve_custom_file)
        start = self.policy.start({spec.name: parameter_value(self, spec.name)
                                   for spec in SIMULATOR_PARAMETERS})
        self.params = start.params          # what the parameters say
        self.running_params = start.params  # what the running Simulation was built from
        self.model = start.model            # the model the parameters describe
        steady, self.search = steady_for(start.model)
        self.sim = new_simulation(start.model, start.params, steady)
        self.msgs = StateMessages(self.sim, self.params["frame_id"],
                                  self.params["child_frame_id"])
        self.rng = np.random.default_rng(self.params["seed"])
        self.revision = 0
        self.recording_id = str(uuid.uuid4())
        self.paused = False
        self.halted = None  # why integration stopped on its own, or None
        self.building = None    # a Build waiting for its steady motions
        self.published_t = None   # sim time of the last eps/state
        self.state_changed = False  # by a user (service, eps/perturb, parameter) since then
        self.name_taken = False
        self._restoring = False
        self.refusals = RepeatedLog(self.get_logger().error, LOG_INTERVAL)
        self.drops = RepeatedLog(self.get_logger().warning, LOG_INTERVAL)   # see _send
        try:
            if self.params["rerun.mode"] != "off":
                # rerun takes ~0.4 s to import: only a node that mirrors pays for it
                from .mirror.simulator_mirror import SimulatorMirror
                self.mirror = SimulatorMirror.open(self.params, self.recording_id,
                                                   start.model.name, NODE_NAME,
                                                   leveled(self.get_logger()))
        except (OSError, RuntimeError) as exc:
            raise ParameterRefused("rerun.path", f"cannot mirror into Rerun: {exc}") from None
        wall = Clock(clock_type=ClockType.STEADY_TIME)

        self.pub_state = self.create_publisher(JointState, "eps/state", STATE_DEPTH)
        self.pub_odom = self.create_publisher(Odometry, "eps/odom", STATE_DEPTH)
        self.pub_description = self.create_publisher(String, "eps/description", LATCHED)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_clock = (self.create_publisher(ClockMsg, "/clock", 10)
                          if self.params["publish_clock"] else None)
        for name, kind, callback in (("eps/reset", Trigger, self._on_reset),
                                     ("eps/reverse", Trigger, self._on_reverse),
                                     ("eps/kick", Trigger, self._on_kick),
                                     ("eps/pause", SetBool, self._on_pause)):
            self.create_service(kind, name, self._noted(name, callback), qos_profile=SERVICE_QOS)
        self.create_subscription(Float64MultiArray, "eps/perturb", self._on_perturb, 10)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.pacer = Pacer(self.params["real_time_factor"], self.period)
        self.create_timer(1.0, self._publish_diagnostics, clock=wall)
        self._started = time.monotonic()
        self._name_checks = self.create_timer(1.0, self._check_name, clock=wall)
        self._window = (time.monotonic(), self.sim.t, self.pacer.overruns)
        self._publish_description()
        self.get_logger().info(
            f"{self.sim.model.name}: n = {self.sim.system.n}, p = {self.sim.system.p}, "
            f"{self._lines_found()}; {self.sim.method.name} dt = "
            f"{self.sim.dt:g} s, publishing at {self.params['publish_rate']:g} Hz")

    def _lines_found(self):
        if self.sim.steady.pending:
            return (f"steady motions searched in the background ({search_paths(self.sim.system)} "
                    "paths; eps/description marks them pending)")
        return f"{len(self.sim.steady.lines)} steady lines"

    # -- parameters -----------------------------------------------------------
    def _on_set_parameters(self, request):
        changes = {p.name: value_of(p) for p in request}
        if self._restoring:
            return SetParametersResult(successful=True)
        try:
            change = self.policy.change(self.params, changes, self.model,
                                        rebuild=self.building is not None)
        except ParameterRefused as exc:
            return self._refuse(exc.name, str(exc))
        if change.model is None:
            self.params = change.params
            self.revision += 1
            self._apply(change)
        else:
            restart = not change.keep_state or (self.building is not None and
                                                self.building.restart)
            if self.building is not None:
                self.building.search.cancel()       # superseded by this change
                self.building = None
            if search_paths(change.model.system) > SYNC_PATHS:
                # a large system runs at once; its lines follow in a later revision
                try:
                    sim = new_simulation(change.model, change.params,
                                         SteadySet(change.model.system.p, pending=True))
                except ModelError as exc:
                    return self._refuse("system", f"{change.model.name} cannot run: {exc}")
                self.params, self.model = change.params, change.model
                self.revision += 1
                self._swap(change, sim, SteadySearch(change.model.system), restart)
            else:
                build = Build(change, restart)
                if build.done(wait=SYNC_BUILD) and build.search.error is not None:
                    return self._refuse("system", f"{change.model.name} cannot run: "
                                                  f"{build.search.error}")
                self.params, self.model, self.building = change.params, change.model, build
                self.revision += 1  # one per accepted change; published when carried out
                if build.done():
                    self._finish_build()    # the common case: done before the call returns
                else:
                    self.get_logger().info(
                        f"{change.model.name}: searching its steady motions in the "
                        f"background; {self.sim.model.name} goes on meanwhile")
        self._note("set " + ", ".join(f"{name} = {value!r}" for name, value in changes.items()
                                      if name in change.params))
        return SetParametersResult(successful=True)

    def _refuse(self, name, reason):
        """Answer a parameter call with a refusal; nothing changes."""
        self.refusals.log(f"parameter {name}", f"parameter change refused: {reason}")
        self._note(f"parameter change refused: {reason}", "WARN")
        return SetParametersResult(successful=False, reason=reason)

    def _apply(self, change):
        """Carry out a change that keeps the model."""
        sim, params = self.sim, change.params
        if change.touches("integration.method", "integration.dt"):
            sim.set_integration(params["integration.method"], params["integration.dt"])
        if change.touches("initial.omega"):
            sim.set_initial(params["initial.omega"])
            sim.reset()
            self.halted = None
        self.state_changed = True
        if change.touches("frame_id", "child_frame_id"):
            self.msgs.set_frames(params["frame_id"], params["child_frame_id"])
        if change.touches("seed"):
            self.rng = np.random.default_rng(params["seed"])
        self.pacer.real_time_factor = params["real_time_factor"]
        self.pacer.tick_period = self.period
        self.pacer.anchor(time.monotonic(), self.sim.t)
        self.running_params = params
        self._publish_description()

    def _swap(self, change, sim, search, restart):
        """Run the new Simulation of a changed model from now on (its search may go on)."""
        old = self.sim
        if self.search is not None:
            self.search.cancel()        # the old system's: nobody needs its lines now
        self.search = search
        if restart:
            sim.reset(t=old.t)
        else:
            sim.continue_from(old)
        self.sim, self.halted = sim, None
        self.msgs = StateMessages(sim, change.params["frame_id"], change.params["child_frame_id"])
        self.get_logger().info(
            f"{sim.model.name}: " + ("restarted from its initial condition" if restart
                                     else f"state kept, energy {old.energy:.12g} -> "
                                          f"{sim.energy:.12g}")
            + f"; {self._lines_found()}")
        self._apply(change)

    def _finish_build(self):
        """Swap in a Build whose search ended, or say why not and keep the running system."""
        build = self.building
        if build is None or not build.done():
            return
        self.building = None
        change = build.change
        try:
            if build.search.error is not None:
                raise build.search.error
            sim = new_simulation(change.model, change.params, build.search.result)
        except ModelError as exc:
            # the call was answered long ago: the parameters go back
            self.get_logger().error(f"{change.model.name} cannot run: {exc}; "
                                    f"{self.sim.model.name} goes on, parameters restored")
            return self._restore()
        self._swap(change, sim, None, build.restart)

    def _restore(self):
        """Set the parameters back to those of the running Simulation."""
        self.params, self.model = self.running_params, self.sim.model
        back = [ros_parameter(spec, self.running_params[spec.name])
                for spec in SIMULATOR_PARAMETERS
                if self.running_params[spec.name] != parameter_value(self, spec.name)]
        self._restoring = True
        try:
            self.set_parameters(back)
        finally:
            self._restoring = False

    def _finish_search(self):
        """Put the lines of a finished background search into the description."""
        search = self.search
        if search is None or not search.done():
            return
        self.search = None
        if search.error is not None:
            self.get_logger().error(f"{self.sim.model.name}: {search.error}; the description "
                                    "lists no steady motions")
            steady = SteadySet(self.sim.system.p)
        else:
            steady = search.result
            self.get_logger().info(
                f"{self.sim.model.name}: {len(steady.lines)} steady lines found in "
                f"{search.seconds:.3g} s ({search.stats.paths} paths)")
        self.sim.set_steady(steady)
        self.revision += 1
        self._publish_description()

    # -- running --------------------------------------------------------------
    @property
    def period(self):
        """Seconds between ticks (1 / publish_rate)."""
        return 1.0 / self.params["publish_rate"]

    def tick(self, wall):
        """Integrate the steps due at monotonic time ``wall`` and publish the state."""
        self._finish_build()
        self._finish_search()
        if self.halted:
            return
        if self.paused:
            if self.state_changed:
                self._publish_state()   # a user's change while paused, at the paused time
            return
        target = self.pacer.target(wall, self.sim.t)
        deadline = max(wall, time.monotonic()) + WORK_SHARE * self.period
        try:
            if not self.sim.advance_to(target, latest_step=True, deadline=deadline):
                self.pacer.fell_behind(wall, target, self.sim.t)
        except ModelError as exc:
            return self._halt(str(exc))
        if not self.sim.is_finite():
            return self._halt(f"the state became non-finite near t = {self.sim.t:.6g} s")
        if self.published_t is None or self.sim.t > self.published_t:
            self._publish_state()       # a stamp is never published twice by the clock

    def _publish_state(self):
        self.published_t, self.state_changed = self.sim.t, False
        msgs = self.msgs
        msgs.fill(self.sim)
        self._send(self.pub_state, msgs.state)
        if msgs.odom is not None:
            self._send(self.pub_odom, msgs.odom)
        if self.pub_clock is not None:
            self._send(self.pub_clock, msgs.clock)
        if self.mirror is not None:
            self.mirror.state(self.sim.t, msgs.state.velocity, msgs.state.effort,
                              self.sim.pose.values() if msgs.odom is not None else None)

    def _send(self, publisher, msg):
        """Publish ``msg``; one that DDS refuses is dropped, counted and logged, never fatal.

        rmw_fastrtps raises when a reliable writer's history is full of samples a reader
        behind a slow link has not acknowledged: that reader misses the message, the rest
        of the graph must not lose the simulator.
        """
        try:
            publisher.publish(msg)
        except RCLError as exc:
            self.drops.log(publisher.topic_name,
                           f"{publisher.topic_name}: a message was dropped ({exc})")

    def _noted(self, name, callback):
        """Return a service callback that also puts its answer into the recording."""
        def served(request, response):
            response = callback(request, response)
            self._note(f"{name}: {response.message}", "INFO" if response.success else "WARN")
            return response
        return served

    def _note(self, text, level="INFO"):
        """Put a command, change or refusal into the recording at the current sim time."""
        if self.mirror is not None:
            self.mirror.note(self.sim.t, text, level)

    def destroy_node(self):
        """Close the recording (a file gets its footer), then destroy the node."""
        if self.mirror is not None:
            self.mirror.close()
            self.mirror = None
        super().destroy_node()

    def _halt(self, reason):
        self.halted = f"{reason}; integration stopped, call eps/reset"
        self.get_logger().error(self.halted)
        self._note(self.halted, "ERROR")
        self._publish_diagnostics()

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

    def _publish_diagnostics(self):
        self.refusals.flush()
        self.drops.flush()
        if self.mirror is not None:
            self.mirror.flush(force=True)   # paused or slow: rows wait at most a second
        wall, t, overruns = time.monotonic(), self.sim.t, self.pacer.overruns
        wall0, t0, overruns0 = self._window
        self._window = (wall, t, overruns)
        achieved = (t - t0) / (wall - wall0) if wall > wall0 and t >= t0 else 0.0
        energy = self.sim.energy if self.sim.is_finite() else math.nan
        if self.halted is None and not math.isfinite(energy):
            self._halt(f"the energy overflowed near t = {t:.6g} s")
        if self.halted:
            level, message = "ERROR", self.halted
        elif overruns > overruns0:
            level, message = "WARN", (
                f"running at {achieved:.3g} x real time instead of "
                f"{self.pacer.real_time_factor:g}: {overruns - overruns0} ticks ran out of "
                f"time in the last {wall - wall0:.2g} s")
        elif self.name_taken:
            level, message = "WARN", "another node of this name is on the graph"
        else:
            level, message = "OK", "paused" if self.paused else "running"
        values = {
            "system": self.sim.model.name,
            "energy": energy,
            "energy_drift": self.sim.energy_drift if math.isfinite(energy) else math.nan,
            "sim_time": t,
            "real_time_factor": achieved,
            "window": wall - wall0,
            "real_time_factor_target": self.pacer.real_time_factor,
            "overruns": overruns,
            "lost_sim_time": self.pacer.lost_sim_time,
            "paused": self.paused,
            "halted": self.halted is not None,
            "building": self.building.change.model.name if self.building else "",
            "steady_search": (f"{self.search.fraction:.2f}" if self.search is not None
                              else "done"),
            "method": self.sim.method.name,
            "dt": self.sim.dt,
            "steps": self.sim.steps,
            "refused_inputs": self.refusals.total,
            "dropped_messages": self.drops.total,
        }
        self._send(self.pub_diagnostics, diagnostics(
            stamp(t), diagnostic_status(f"{self.status_name}: simulation", level, message,
                                        self.sim.model.name, values)))

    @property
    def status_name(self):
        """The node's name in /diagnostics: fully qualified without the leading '/'."""
        return self.get_fully_qualified_name().lstrip("/")

    def _publish_description(self):
        doc = describe(self.sim, parameters=dict(self.params))
        doc.update(revision=self.revision, recording_id=self.recording_id, sim_time=self.sim.t,
                   paused=self.paused)
        self.pub_description.publish(String(data=json.dumps(doc)))
        if self.mirror is not None:
            self.mirror.describe(doc)

    # -- services and input ---------------------------------------------------
    def _on_reset(self, request, response):
        self.sim.reset()
        self.rng = np.random.default_rng(self.params["seed"])
        try:
            self.sim.check_step()
        except ModelError as exc:
            response.success = False
            response.message = self.halted = (f"the initial condition cannot be integrated: "
                                              f"{exc}; set initial.omega or integration.dt")
            return response
        self.halted, self.state_changed = None, True
        self.pacer.anchor(time.monotonic(), self.sim.t)
        self.revision += 1      # a new trajectory_start: the monitor restarts its tracking
        self._publish_description()
        response.success = True
        response.message = f"reset to omega = {_fmt(self.sim.omega)} at t = {self.sim.t:.6g}"
        return response

    def _refuse_if_halted(self, response):
        if self.halted:
            response.success, response.message = False, self.halted
            return True
        return False

    def _on_reverse(self, request, response):
        if not self._refuse_if_halted(response):
            self.sim.reverse()
            self.state_changed = response.success = True
            response.message = f"omega reversed to {_fmt(self.sim.omega)} at t = {self.sim.t:.6g}"
        return response

    def _on_kick(self, request, response):
        if self._refuse_if_halted(response):
            return response
        try:
            delta = self.sim.kick(self.rng, self.params["perturbation.magnitude"])
        except ModelError as exc:
            response.success, response.message = False, f"eps/kick refused: {exc}"
            return response
        self.state_changed = response.success = True
        response.message = f"kicked by delta omega = {_fmt(delta)} at t = {self.sim.t:.6g}"
        return response

    def _on_pause(self, request, response):
        if self.paused != bool(request.data):
            self.paused = bool(request.data)
            self.revision += 1      # the description says so: consumers see why states stop
            self._publish_description()
        if not self.paused:
            self.pacer.anchor(time.monotonic(), self.sim.t)
        response.success = True
        response.message = ("paused" if self.paused else "resumed") + f" at t = {self.sim.t:.6g}"
        return response

    def _on_perturb(self, msg):
        try:
            if self.halted:
                raise ModelError(self.halted)
            self.sim.perturb(msg.data)
            self.state_changed = True
            self._note(f"eps/perturb: delta omega = {_fmt(msg.data)}")
        except ModelError as exc:
            self.refusals.log(f"eps/perturb: {exc}", f"eps/perturb refused: {exc}")
            self._note(f"eps/perturb refused: {exc}", "WARN")


def _fmt(v):
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def main(args=None):
    """Run the node until SIGINT or SIGTERM; exit status 0, 1 on a bad configuration."""
    def loop(executor, node, stopped):
        spin_at_rate(lambda timeout: executor.spin_once(timeout_sec=timeout), node.tick,
                     lambda: node.period, stopped)

    return run_node(SimulatorNode, NODE_NAME, args, loop)


if __name__ == "__main__":
    sys.exit(main())

"""The ``eps_monitor`` node: the reversal phenomenon as events on the ROS graph.

It knows the system from ``eps/description`` (transient_local, so it may
start before or after the simulator) and follows every new revision; it
listens to ``eps/state`` and, where the group has a pose, ``eps/odom``.  A real
body's sensor is watched instead with ``input.type`` and ``input.topic``
(sensor_msgs/Imu, ...): the system is then the node's own catalog parameters
(:class:`eps_ros.host.sensor_model.SensorModel`) and the frame ``sensor.rotation``.
It publishes one DiagnosticStatus per event on ``eps/events`` (stamped with the
sim time of the state that triggered it) and its health on ``/diagnostics``.
The detection is :class:`eps_ros.dynamics.reversal.ReversalDetector`; this
module maps messages onto it and its events onto messages.
"""

from __future__ import annotations

import json
import math
import struct
import sys
import time
from collections import Counter, deque

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidTopicNameException
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.validate_topic_name import validate_topic_name
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

from ..dynamics.description import DescriptionError, SteadyLines, read_description
from ..dynamics.forecast import HORIZON, Forecaster, ForecastScore, marks
from ..dynamics.reversal import POSE_GROUPS, ReversalDetector
from ..dynamics.state_queue import NO_POSE, StateQueue
from ..event_report import event_values, sentence
from ..host.forecast_worker import ForecastWorker
from ..host.parameter_policy import (
    MONITOR_PARAMETERS,
    ParameterPolicy,
    ParameterRefused,
    check,
)
from ..host.repeated_log import RepeatedLog
from ..host.sensor_model import SensorModel
from ..host.stamps import seconds, sim_time
from ..recordings import RecordingError, cdr
from ..recordings.sensor import IMU, INPUT_TYPES, SensorFrame, SensorMessages, check_rotation
from .graph import (
    LATCHED,
    LOG_INTERVAL,
    SENSOR,
    STREAM,
    Sender,
    close_mirror,
    leveled,
    open_mirror,
    status_name,
)
from .messages import diagnostic_status, diagnostics, stamp
from .parameters import declare_all, parameter_value, resolve_custom_file, value_of
from .runner import run_node

NODE_NAME = "eps_monitor"
#: /diagnostics turns WARN when no state arrived for this long [s].
SILENCE = 2.0
#: Event lines are logged this often [s], off the message callbacks.
LOG_PERIOD = 0.05
#: Events waiting for their forecast are looked at this often [s] (a forecast takes ms),
#: and the sensor messages queued since the last look are tracked.
POLL_PERIOD = 0.005
#: A sensor whose messages come this close [s] (over 2 kHz) is tracked in blocks: its
#: messages queue raw and go to the detector together, every POLL_PERIOD or
#: SENSOR_BLOCK messages.  A slower one is tracked message by message, at once.
FAST_PERIOD = 5e-4
SENSOR_BLOCK = 256
#: No state for GAP_PERIODS of the stream's own period, and at least GAP_MIN seconds, is a
#: gap (a partition, a stalled publisher): tracking restarts and a transit under way is
#: not measured across it.  GAP_MIN is well above this kind of machine's stalls (50-200 ms).
GAP_PERIODS = 5.0
GAP_MIN = 1.0
#: States that do not match the description are normal for a moment (a new simulator's
#: first states overtake its latched description); only this long a run is a problem [s].
UNMATCHED_GRACE = 1.0
#: Wall seconds an event waits for its forecast; then it goes out and the forecast follows.
FORECAST_WAIT = 10.0
#: The message class of each sensor input.type.
SENSOR_MESSAGES = {"joint_state": JointState, "imu": Imu, "twist": TwistStamped,
                   "odometry": Odometry, "twist_covariance": TwistWithCovarianceStamped}


class MonitorNode(Node):
    """Watch the simulator's state and report stability-reversal events."""

    def __init__(self):
        self._log_lines = deque()   # first: destroy_node may run if construction fails
        self._inbox = []            # raw sensor messages not yet tracked
        self.detector = None        # made with the first usable description
        self.mirror = self.log = self._worker = None
        super().__init__(NODE_NAME)
        declare_all(self, MONITOR_PARAMETERS)
        self.params = {spec.name: parameter_value(self, spec.name) for spec in MONITOR_PARAMETERS}
        self.add_on_set_parameters_callback(self._on_set_parameters)
        # forecasts run on a worker thread: the state stream never waits for one
        self._worker = ForecastWorker()
        self.forecaster = Forecaster(self.params["forecast.horizon"] or HORIZON,
                                     self.params["forecast.members"], self._worker)
        self.score = ForecastScore()
        self.simulator_paused = False
        self._unmatched_since = None
        self.states = 0
        self.events = 0
        self.sensor_blocks = 0      # sensor messages tracked together, more than one at once
        self.ignored = Counter()
        self._ignored_log = RepeatedLog(self.get_logger().warning, LOG_INTERVAL)
        self._last_state_wall = None
        self._last_state_t = None   # sim time of the last state tracked
        # its stamp (before any, the description's sim time; before that, 0): /diagnostics
        # is on sim time, as the simulator's
        self._last_stamp = Time()
        self._period = None         # wall seconds between states, smoothed
        self._silence_reported = False
        self._started = time.monotonic()
        self.log = leveled(self.get_logger())
        self.mirror = open_mirror("monitor", self.params, NODE_NAME, self.log)
        self.sender = Sender(self.get_logger())

        self.pub_events = self.create_publisher(DiagnosticArray, "eps/events", STREAM)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._odom = self.model = None
        # the first eigenvalue call loads code (~20 ms), the first forecast its compiled
        # path (~0.4 s): before any input, not on the first event
        SteadyLines.warm_up()
        Forecaster.warm_up()
        if self.params["input.type"] == "state":
            self.create_subscription(String, "eps/description", self._on_description, LATCHED)
            self.create_subscription(JointState, "eps/state", self._on_state, STREAM)
            waiting = "waiting for eps/description"
        else:
            waiting = self._watch_sensor()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.create_timer(LOG_PERIOD, self._every_log_period, clock=steady)
        # events whose forecast the worker has done go out within POLL_PERIOD (the
        # EventsExecutor has no guard conditions for the worker to wake it with), and
        # a fast sensor's queued messages are tracked
        self.create_timer(POLL_PERIOD, self._every_poll_period, clock=steady)
        self.get_logger().info(
            f"{waiting}; angle_tolerance {self.params['angle_tolerance']:g} "
            f"rad, dwell_time {self.params['dwell_time']:g} s")

    def _watch_sensor(self):
        """Watch input.topic, a sensor of input.type, as the system of this node's parameters."""
        kind, topic = self.params["input.type"], self.params["input.topic"]
        if not topic.strip():
            raise ParameterRefused("input.topic", f"input.type {kind} watches a sensor's topic: "
                                                  "set input.topic (e.g. /imu/data)")
        try:
            validate_topic_name(topic)
        except InvalidTopicNameException as exc:
            # rclpy's reason is its first line (the rest points at the character)
            reason = str(exc).splitlines()[0].rstrip(":")
            raise ParameterRefused("input.topic", f"input.topic {topic!r}: {reason} (a ROS "
                                   "topic name, e.g. /imu/data)") from None
        declare_all(self, SensorModel.PARAMETERS)
        self.params.update({spec.name: parameter_value(self, spec.name)
                            for spec in SensorModel.PARAMETERS})
        self.model = SensorModel(ParameterPolicy(resolve_custom_file), self.params)
        self._follow(self.model.description())
        lines = self.lines
        self.sensor = SensorMessages(INPUT_TYPES[kind], lines.labels, lines.group,
                                     f"{topic} ({kind})")
        self.frame = SensorFrame(check_rotation(self.params["sensor.rotation"])
                                 if self.params["sensor.rotation"] else None, lines.group)
        if self.frame.R is not None and lines.n != 3:
            raise ParameterRefused("sensor.rotation", f"sensor.rotation turns an angular "
                                   f"velocity of 3 components; {lines.name} has n = {lines.n}")
        # raw: the callback only queues a message (a 10 kHz IMU leaves no time for more);
        # the queue is read and tracked as one block (:meth:`_track_sensor`)
        self.create_subscription(SENSOR_MESSAGES[kind], topic, self._on_sensor, SENSOR,
                                 raw=True)
        return f"watching {topic} ({kind}) as {lines.name}, from this node's parameters"

    @property
    def lines(self):
        """The SteadyLines of the description followed (None before the first)."""
        return self.detector.lines if self.detector is not None else None

    # -- parameters -----------------------------------------------------------
    def _on_set_parameters(self, request):
        try:
            changes = {p.name: check(p.name, value_of(p)) for p in request
                       if p.name in self.params}
        except ParameterRefused as exc:
            self.get_logger().error(f"parameter change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        if self.model is not None and set(changes) & {s.name for s in SensorModel.PARAMETERS}:
            try:
                rebuilt = self.model.change(changes)
            except ParameterRefused as exc:
                self.get_logger().error(f"parameter change refused: {exc}")
                return SetParametersResult(successful=False, reason=str(exc))
            if rebuilt:
                if self._inbox:
                    self._track_sensor()    # the messages that came under the old model
                self._follow(self.model.description())
        self.params.update(changes)
        self.forecaster.horizon = self.params["forecast.horizon"] or HORIZON
        self.forecaster.members = self.params["forecast.members"]
        if self.detector is not None:
            self.detector.angle_tolerance = self.params["angle_tolerance"]
            self.detector.dwell_time = self.params["dwell_time"]
            self.detector.forecaster = self._forecasting()
        return SetParametersResult(successful=True)

    def _forecasting(self):
        """Return the forecaster the detector uses (None when forecast.horizon is 0)."""
        return self.forecaster if self.params["forecast.horizon"] > 0.0 else None

    # -- input ----------------------------------------------------------------
    def _ignore(self, what, reason):
        """Count an input that cannot be used; log each reason once per LOG_INTERVAL."""
        self.ignored[what] += 1
        self._ignored_log.log(reason, f"ignoring {what}: {reason} (counted on /diagnostics)")

    def _unmatched(self, names):
        """Count a state the current description does not cover; warn if that goes on."""
        self.ignored["unmatched_state"] += 1
        now = time.monotonic()
        if self._unmatched_since is None:
            self._unmatched_since = now
        elif now - self._unmatched_since > UNMATCHED_GRACE:
            labels = list(self.lines.labels) if self.lines is not None else None
            self._ignore("state", f"eps/state names {list(names)} do not match the "
                                  f"description's labels {labels} (for over "
                                  f"{UNMATCHED_GRACE:g} s)")

    def _on_description(self, msg):
        try:
            doc = json.loads(msg.data)
        except (ValueError, RecursionError) as exc:
            return self._ignore("description", f"eps/description is not JSON ({exc})")
        return self._follow(doc)

    def _follow(self, doc):
        """Follow a description document (the simulator's, or the sensor model's)."""
        try:
            lines = read_description(doc)
        except DescriptionError as exc:
            return self._ignore("description", str(exc))
        old = self.lines
        if old is not None and old.recording_id == lines.recording_id and \
                lines.revision <= old.revision:
            return               # a repeat of what we follow
        self.simulator_paused = doc.get("paused") is True
        again = []
        if self.detector is None:
            self.detector = ReversalDetector(lines, self.params["angle_tolerance"],
                                             self.params["dwell_time"], self._forecasting())
            self.detector.forecast_wait = FORECAST_WAIT
        else:
            again = self.detector.set_lines(lines)
        self._unmatched_since = None
        described = doc.get("sim_time")
        if self._last_state_t is None and isinstance(described, (int, float)) and \
                math.isfinite(described) and 0.0 <= described < 2.0 ** 31:
            self._last_stamp = stamp(float(described))   # reports before any state
        self._follow_odom(lines.group in POSE_GROUPS)
        if self.mirror is not None:
            self._mirror_description(lines, doc)
        stabilities = "; ".join([f"line {h.line} half {h.half}: {h.stability}"
                                 for h in lines.halves] +
                                [f"family {k}" for k in range(len(lines.families))])
        if lines.pending:
            note = "steady lines not known yet (the simulator is still searching them): " \
                "no events until a revision brings them"
        elif lines.trackable:
            note = stabilities
        elif lines.search_failed:
            note = f"the steady-motion search failed ({lines.search_failed}): no events"
        elif lines.undecomposed:
            note = (f"the steady set is not fully decomposed ({lines.undecomposed} singular "
                    "witness point(s) on no family found): no events")
        else:
            note = "no isolated steady line and no real family (every motion is steady or " \
                "the spectra are degenerate): no events"
        self.get_logger().info(f"{lines.name} revision {lines.revision}: {note}")
        self._publish(again, None)      # the new trajectory's states that came first
        return None

    def _mirror_description(self, lines, doc):
        """Join the simulator's recording; a file that cannot be written stops the mirror."""
        sim_time = doc.get("sim_time", 0.0)
        try:
            self.mirror.describe(doc, lines)
        except (OSError, RuntimeError, ValueError) as exc:
            self.get_logger().error(f"cannot mirror into Rerun: {exc}; the monitor goes on "
                                    "without a recording")
            self.mirror = None
            return
        self.mirror.note(sim_time, f"revision {lines.revision}: " + "; ".join(
            f"line {h.line} half {h.half}: {h.stability}" for h in lines.halves))

    def _follow_odom(self, wanted):
        if wanted and self._odom is None:
            # raw: decoding every Odometry costs more than all the monitoring (recordings.cdr
            # reads the stamp, and the orientation where it is needed)
            self._odom = self.create_subscription(Odometry, "eps/odom", self._on_odom, STREAM,
                                                  raw=True)
        elif not wanted and self._odom is not None:
            self.destroy_subscription(self._odom)
            self._odom = None

    def _arrived(self):
        """Count a state and smooth the period between states (for the silence check)."""
        self.states += 1
        now = time.monotonic()
        if self._last_state_wall is not None and not self._silence_reported:
            step = now - self._last_state_wall
            self._period = step if self._period is None else \
                self._period + 0.05 * (step - self._period)
        self._last_state_wall, self._silence_reported = now, False

    def _on_state(self, msg):
        self._arrived()
        lines = self.lines
        names = tuple(msg.name)
        if lines is None or names != lines.labels:
            return self._unmatched(names)
        self._unmatched_since = None
        return self._track(sim_time(msg), msg.velocity, msg.header.stamp, "eps/state velocity")

    def _on_sensor(self, data):
        self._arrived()
        self._inbox.append(data)
        if len(self._inbox) >= SENSOR_BLOCK or self._period is None or \
                self._period > FAST_PERIOD:
            self._track_sensor()

    def _sensor_sample(self, data):
        """Return (stamp, omega in the body frame, pose or None) of one sensor message.

        The pose is a function (the attitude is turned into the body frame only if the
        detector asks for it); None: the message has no usable attitude.

        An Imu is read where its fields lie (:func:`eps_ros.recordings.cdr.imu`); the
        other types are deserialised.  Raises RecordingError for a message that
        cannot be used.
        """
        sensor = self.sensor
        try:
            if sensor.msgtype == IMU:
                sec, nanosec, angular, quaternion = cdr.imu(data)
                when = Time(sec=sec, nanosec=nanosec)
                omega = list(angular)
                pose = None if quaternion is None else sensor.attitude(quaternion)
            else:
                msg = deserialize_message(data, SENSOR_MESSAGES[self.params["input.type"]])
                when, omega, pose = msg.header.stamp, sensor.omega(msg), sensor.pose(msg)
        except (struct.error, IndexError, ValueError) as exc:
            raise RecordingError(f"{sensor.source}: a message that is not a serialized "
                                 f"{sensor.msgtype} ({exc})") from None
        frame = self.frame
        return when, frame.omega(omega), None if pose is None else \
            (lambda: frame.attitude(pose))

    def _track_sensor(self):
        """Track the sensor messages queued since the last time, as one block."""
        inbox, self._inbox = self._inbox, []
        if self.detector is None:
            return
        self.sensor_blocks += len(inbox) > 1
        queue, stamps = StateQueue(), {}
        for data in inbox:
            try:
                when, omega, pose = self._sensor_sample(data)
            except RecordingError as exc:
                self._ignore("state", str(exc))
                continue
            if not self._usable(omega, f"{self.sensor.source} omega"):
                continue
            t = seconds(when)
            stamps[t] = when
            queue.add(t, omega, NO_POSE if pose is None else pose)
            self._last_state_t, self._last_stamp = t, when
        # a state without an attitude: its arrival is complete without one (release)
        self._publish(queue.feed(self.detector, release=True), stamps)
        if self.mirror is not None and self.detector.last is not None:
            self.mirror.angle(self._last_state_t, self.detector.last[1])

    def _usable(self, omega, what):
        """Return whether omega has the system's n finite values (else count it ignored)."""
        lines = self.lines
        if len(omega) != lines.n:
            self._ignore("state", f"{what} has {len(omega)} values; {lines.name} has "
                                  f"n = {lines.n}")
            return False
        if not all(map(math.isfinite, omega)):
            self._ignore("state", f"{what} contains NaN or inf")
            return False
        return True

    def _track(self, t, omega, header_stamp, what):
        """Give one state to the detector; return False if it cannot be used."""
        if not self._usable(omega, what):
            return False
        self._last_state_t, self._last_stamp = t, header_stamp
        self._publish(self.detector.observe_state(t, omega), {t: header_stamp})
        if self.mirror is not None and self.detector.last is not None:
            self.mirror.angle(t, self.detector.last[1])
        return True

    def _on_odom(self, data):
        if self.detector is None:
            return
        group = self.lines.group

        def pose():
            x, y, z, w = quaternion = cdr.odometry_orientation(data)
            if not all(map(math.isfinite, quaternion)):
                self._ignore("pose", "eps/odom orientation contains NaN or inf")
                return None
            return 2.0 * math.atan2(z, w) if group == "se2" else quaternion

        self._publish(self.detector.observe_pose(cdr.stamp(data), pose), None)

    # -- output ---------------------------------------------------------------
    def _publish(self, events, stamps):
        """Publish (and log, and mirror) events; ``stamps``: {t: the state's header stamp}."""
        for event in events:
            self.events += 1
            self.score.add(event)
            text = sentence(event, self.lines.name)
            status = diagnostic_status(f"{self.get_name()}: {event.kind}", event.level, text,
                                       self.lines.name, event_values(event))
            # the triggering state's own stamp where we have it: exact, no float round trip
            when = stamps.get(event.t) if stamps else None
            when = when if when is not None and seconds(when) == event.t else stamp(event.t)
            self.sender.send(self.pub_events, diagnostics(when, status))
            if self.mirror is not None:
                self.mirror.event(seconds(when), event.kind, event.level, text, event.angle,
                                  marks(event.values))
            # a log line costs ~0.6 ms here (console and /rosout): written from a timer,
            # not while the next state and its eps/odom wait
            self._log_lines.append((event.level, text))

    def destroy_node(self):
        """Write the event lines still queued, then destroy the node."""
        if self._inbox:
            self._track_sensor()        # the last messages of a fast sensor
        if self.detector is not None:
            self._publish(self.detector.end(), None)   # a turn seen crossing, not arrived
        if self._worker is not None:
            self._worker.shutdown()
        self._flush_log()
        self.mirror = close_mirror(self.mirror, self.log)
        super().destroy_node()

    def _check_silence(self):
        """Report a gap once when states stop coming while the simulator is not paused."""
        if self.detector is None or self._silence_reported or self.simulator_paused or \
                self._period is None or self._last_state_t is None:
            return
        silent = time.monotonic() - self._last_state_wall
        if silent > max(GAP_PERIODS * self._period, GAP_MIN):
            self._silence_reported = True
            self._publish(self.detector.gap(self._last_state_t), None)

    def _every_poll_period(self):
        if self._inbox:
            self._track_sensor()
        if self.detector is not None and self.detector.waiting:
            self._publish(self.detector.poll(), None)

    def _every_log_period(self):
        self._check_silence()
        self._flush_log()

    def _flush_log(self):
        if self.mirror is not None:
            self.mirror.flush()
        while self._log_lines:
            self.log(*self._log_lines.popleft())

    def _publish_diagnostics(self):
        self._ignored_log.flush()
        self.sender.drops.flush()
        now = time.monotonic()
        silent = now - (self._last_state_wall or self._started)
        values = {"system": "", "revision": -1}
        if self.lines is None:
            level, message = "WARN", "waiting for eps/description"
        else:
            values.update(system=self.lines.name, revision=self.lines.revision)
            last = self.detector.last
            if last is not None:
                half, angle, energy = last
                values.update(line=half.line, half=half.half, angle=angle,
                              stability=half.stability, energy=energy,
                              near=self.detector.near is not None)
                if half.family is not None:
                    values["family"] = half.family
            if self.simulator_paused:
                level, message = "OK", "the simulator is paused"
            elif silent > SILENCE:
                level, message = "WARN", f"no eps/state for {silent:.1f} s"
            elif self.lines.pending:
                level, message = "OK", "steady lines not known yet: the simulator is searching"
            elif not self.lines.trackable and self.lines.search_failed:
                level, message = "WARN", "the steady-motion search failed: nothing to report"
            elif not self.lines.trackable and self.lines.undecomposed:
                level, message = "WARN", "the steady set is not fully decomposed: nothing " \
                    "to report"
            elif not self.lines.trackable:
                level, message = "OK", "no isolated steady line: nothing to report"
            elif last is not None and last[0].family is not None and \
                    last[1] < self.params["angle_tolerance"]:
                level, message = "OK", f"tracking: on steady family {last[0].family}"
            else:
                level, message = "OK", "tracking"
        values.update(events=self.events, states=self.states,
                      sim_time=self._last_state_t if self._last_state_t is not None else -1.0,
                      ignored_states=self.ignored["state"],
                      ignored_descriptions=self.ignored["description"],
                      ignored_poses=self.ignored["pose"],
                      unmatched_states=self.ignored["unmatched_state"],
                      angle_tolerance=self.params["angle_tolerance"],
                      dwell_time=self.params["dwell_time"])
        values["dropped_messages"] = self.sender.dropped
        values["sensor_blocks"] = self.sensor_blocks
        values.update(self.score.values(), forecast_horizon=self.params["forecast.horizon"],
                      held_events=self.detector.waiting if self.detector is not None else 0)
        # stamped with the sim time of the last state tracked (before any, the description's),
        # so every stamp of both nodes is on the one clock, with or without use_sim_time
        self.sender.send(self.pub_diagnostics, diagnostics(
            self._last_stamp,
            diagnostic_status(f"{status_name(self)}: tracking", level, message,
                              values["system"], values)))


def main(args=None):
    """Run the monitor until SIGINT or SIGTERM; exit status 0, 1 on a bad parameter."""
    return run_node(MonitorNode, NODE_NAME, args)


if __name__ == "__main__":
    sys.exit(main())

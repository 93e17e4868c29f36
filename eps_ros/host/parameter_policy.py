"""The simulator's parameter rules, without ROS: what each value may be and what a change does.

One table per node (:data:`SIMULATOR_PARAMETERS`: the catalog's physics and
:data:`NODE_PARAMETERS`; :data:`MONITOR_PARAMETERS`) gives every name, default,
type, range and description; :func:`check` is the one validation of a value
(type, range, choices), and :class:`ParameterPolicy` decides what a change
does: which model it rebuilds, whether the running state is kept, and that
every system a changed value feeds still builds (so a value is refused when
it is set, not when a later ``system`` switch would use it).  The node only
carries out the :class:`Change`; the rules run in milliseconds in tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..cluster import scheduler_address
from ..dynamics import catalog
from ..dynamics.catalog import Parameter, build, check_scalar, systems_using
from ..dynamics.errors import ModelError
from ..dynamics.forecast import HORIZON, MAX_HORIZON, MAX_MEMBERS, MEMBERS
from ..dynamics.integrators import METHODS
from ..dynamics.noise import MAX_NOISE, MAX_SEED
from ..dynamics.reversal import MAX_ANGLE_TOLERANCE, MAX_DWELL_TIME
from ..dynamics.simulation import Simulation
from ..recordings.sensor import INPUT_TYPES, ROTATION_NORM_TOLERANCE, check_rotation
from .rerun_settings import DEFAULT_URL, MODES, viewer_address

#: More integration steps than this per wall second can never run in real time here:
#: the cheapest step (rk4, p = 2) costs ~3 us on the CI kind of machine.
MAX_STEPS_PER_SECOND = 2e5
#: Most integration steps one eps/step call takes.
MAX_LOCKSTEP = 10 ** 6
#: Longest string value (frame ids, file paths).
MAX_STRING = 4096
#: Longest array value (the largest catalog array, suslov_son.mass_tensor, has 64).
MAX_ARRAY = 4096

NODE_PARAMETERS = (
    Parameter("publish_rate", 100.0, "double",
              "rate of eps/state, eps/odom and /clock [Hz], in [0.1, 2000]; a change takes "
              "effect at the next tick (0.1 Hz keeps the node answering within 10 s, 2 kHz "
              "is what one core sustains)", 0.1, 2000.0),
    Parameter("real_time_factor", 1.0, "double",
              "sim seconds per wall second, in [0.01, 100]; real_time_factor / integration.dt"
              f" must stay <= {MAX_STEPS_PER_SECOND:g} steps per wall second", 0.01, 100.0),
    Parameter("publish_clock", True, "bool",
              "publish sim time on /clock, so consumers can run with use_sim_time "
              "(read-only: set it at start)"),
    Parameter("publish_tf", True, "bool",
              "broadcast odom -> base_link on /tf for SO(3) and E(2) systems (where tf2_msgs "
              "is importable; read-only: set it at start)"),
    Parameter("frame_id", "odom", "string", "eps/odom header frame"),
    Parameter("child_frame_id", "base_link", "string", "eps/odom child frame (the body)"),
    Parameter("perturbation.magnitude", 0.05, "double",
              "eps/kick size relative to |omega|, in [0, 10]", 0.0, 10.0),
    Parameter("seed", 0, "integer",
              "seed of the eps/kick random directions (reseeded on eps/reset), >= 0",
              0, 2**31 - 1),
    Parameter("steady_search.scheduler", "", "string",
              "the Dask scheduler (tcp://HOST:PORT) that searches the steady motions of a "
              "large system (p > 8) in the background; empty = in this process; checked at "
              "start (read-only)"),
    Parameter("step.count", 1, "integer",
              f"integration steps one eps/step call advances a paused simulation, in "
              f"[1, {MAX_LOCKSTEP:g}]", 1, MAX_LOCKSTEP),
    Parameter("noise.process", 0.0, "double",
              "intensity sigma of a white generalized force added to the command (one draw "
              f"N(0, sigma^2 / dt) per coordinate and step), in [0, {MAX_NOISE:g}]; 0 = none",
              0.0, MAX_NOISE),
    Parameter("noise.measurement", 0.0, "double",
              "standard deviation of the Gaussian error eps/measurement adds to omega, in "
              f"[0, {MAX_NOISE:g}]", 0.0, MAX_NOISE),
    Parameter("noise.seed", 0, "integer",
              "seed of both noise streams (restarted by eps/reset and by a change of it), in "
              "[0, 2^63 - 1]; 0 = a fresh one from the OS, logged and put in eps/description",
              0, MAX_SEED),
    Parameter("effort.timeout", 0.5, "double",
              "an eps/effort command acts for this many sim seconds unless a newer one comes, "
              "then u = 0 (the cmd_vel watchdog); 0 = until the next command; in [0, 3600]; "
              "a change applies to the next command", 0.0, 3600.0),
    Parameter("effort.max", 1000.0, "double",
              "largest |u_i| an eps/effort command may have (refused above it), in (0, 1e12]",
              0.0, 1e12, True),
)

MONITOR_PARAMETERS = (
    Parameter("angle_tolerance", 0.05, "double",
              "a motion is near a steady half-line when its kinetic-energy angle to it is "
              f"below this [rad], in (0, {MAX_ANGLE_TOLERANCE:g}]", 0.0, MAX_ANGLE_TOLERANCE,
              True),
    Parameter("dwell_time", 0.0, "double",
              "sim seconds a motion must stay near a half-line before it counts, in "
              f"[0, {MAX_DWELL_TIME:g}]", 0.0, MAX_DWELL_TIME),
    Parameter("forecast.horizon", HORIZON, "double",
              "each unstable_steady, departure and first state is forecast (the model "
              "integrated to its next turn) this many sim seconds ahead at most [s], in "
              f"[0, {MAX_HORIZON:g}]; 0: no forecasts", 0.0, MAX_HORIZON),
    Parameter("forecast.members", MEMBERS, "integer",
              "the ensemble of a forecast when the description has process noise "
              f"(noise.process), in [1, {MAX_MEMBERS}]; 1: the noise-free continuation only",
              1, MAX_MEMBERS),
    Parameter("input.type", "state", "string",
              "what is watched: state (the simulator's eps/state, eps/odom and "
              "eps/description), or a sensor's topic input.topic of type " +
              ", ".join(f"{k} ({v.replace('/msg/', '/')})" for k, v in INPUT_TYPES.items()) +
              "; for a sensor the system is this node's own system parameters, as the "
              "simulator's (read-only: set it at start)"),
    Parameter("input.topic", "", "string",
              "the sensor's topic (needed when input.type is not state; read-only)"),
    Parameter("sensor.rotation", [], "double_array",
              "the rotation from the sensor's frame to the model's body frame: a unit "
              f"quaternion x, y, z, w (norm 1 within {ROTATION_NORM_TOLERANCE:g}); empty = "
              "the same frame (read-only)"),
)

#: Both nodes' Rerun mirror (docs/rerun.md); set at start.
RERUN_PARAMETERS = (
    Parameter("rerun.mode", "off", "string",
              "mirror into Rerun: off, save (a file at rerun.path), connect (a viewer at "
              "rerun.url), spawn (start a viewer here); read-only: set it at start"),
    Parameter("rerun.path", "", "string",
              "save: the .rrd file; empty = recordings/<system>-<UTC time>-<node>.rrd "
              "(read-only)"),
    Parameter("rerun.url", DEFAULT_URL, "string",
              "connect/spawn: the viewer's gRPC URL, rerun+http://HOST:PORT/proxy (read-only)"),
)

SIMULATOR_PARAMETERS = catalog.PARAMETERS + NODE_PARAMETERS + RERUN_PARAMETERS
MONITOR_PARAMETERS = MONITOR_PARAMETERS + RERUN_PARAMETERS
BY_NAME = {p.name: p for p in SIMULATOR_PARAMETERS + MONITOR_PARAMETERS}
READ_ONLY = frozenset({"publish_clock", "publish_tf", "steady_search.scheduler",
                       "input.type", "input.topic", "sensor.rotation"} |
                      {p.name for p in RERUN_PARAMETERS})
#: Parameters that define the model: a change rebuilds the system.
PHYSICS = frozenset(p.name for p in catalog.PARAMETERS) - {
    "initial.omega", "integration.method", "integration.dt"}
CHOICES = {"system": catalog.SYSTEMS, "integration.method": tuple(METHODS), "rerun.mode": MODES,
           "input.type": ("state",) + tuple(INPUT_TYPES)}


class ParameterRefused(ModelError):
    """A value that is not allowed; ``name`` is the parameter, the message says what is."""

    def __init__(self, name, message):
        super().__init__(message)
        self.name = name


def type_name(value):
    """Return the ROS parameter type name of a Python value (as ``ros2 param`` shows it)."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "double"
    if isinstance(value, str):
        return "string"
    if isinstance(value, (bytes, bytearray)):
        return "byte_array"
    if isinstance(value, (list, tuple)):
        kinds = {type_name(v) for v in value}
        return f"{kinds.pop()}_array" if len(kinds) == 1 else "array"
    return type(value).__name__


def _article(word):
    return "an" if word[:1] in "aeiou" else "a"


def _shown(value):
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def coerce(spec, value):
    """Return ``value`` as the type ``spec`` declares, or raise ParameterRefused.

    An integer is a double where a double is declared (``-p publish_rate:=100``);
    an empty array of any type is the empty double array (rclpy types ``[]`` as bytes).
    """
    kind, number = spec.kind, (int, float)
    ok = {
        "bool": isinstance(value, bool),
        "integer": isinstance(value, int) and not isinstance(value, bool),
        "double": isinstance(value, number) and not isinstance(value, bool),
        "string": isinstance(value, str),
        "double_array": isinstance(value, (list, tuple, bytes, bytearray)) and (
            len(value) == 0 or all(isinstance(v, number) and not isinstance(v, bool)
                                   for v in value)),
    }[kind]
    if not ok:
        given = type_name(value)
        raise ParameterRefused(spec.name, f"{spec.name} must be {_article(kind)} {kind}; got "
                                          f"{_article(given)} {given} ({_shown(value)})")
    if kind == "double":
        return float(value)
    if kind == "double_array":
        if len(value) > MAX_ARRAY:
            raise ParameterRefused(spec.name, f"{spec.name} has {len(value)} values; at most "
                                              f"{MAX_ARRAY}")
        return [float(v) for v in value]
    if kind == "string" and len(value) > MAX_STRING:
        raise ParameterRefused(spec.name, f"{spec.name} is {len(value)} characters long; "
                                          f"at most {MAX_STRING}")
    return value


def check(name, value):
    """Return the value of parameter ``name`` in canonical form, or raise ParameterRefused.

    The one validation of a single value: type, range and choices.  What a value
    means in a model (an SPD inertia, a constraint of the right length) is
    checked by building the model (:meth:`ParameterPolicy.change`).
    """
    spec = BY_NAME[name]
    if name == "rerun.mode" and value is False:
        value = "off"       # YAML 1.1 reads an unquoted off as false: -p rerun.mode:=off
    value = coerce(spec, value)
    try:
        if spec.kind in ("double", "integer") and spec.minimum is not None:
            check_scalar(spec, value)
        if spec.kind == "double_array" and not all(map(math.isfinite, value)):
            raise ModelError(f"{name} must be finite; it contains NaN or inf")
    except ModelError as exc:
        raise ParameterRefused(name, str(exc)) from None
    allowed = CHOICES.get(name)
    if allowed is not None and value not in allowed:
        raise ParameterRefused(name, f"{name} {value!r} is not known; allowed: "
                                     f"{', '.join(allowed)}")
    if name in ("frame_id", "child_frame_id") and not value.strip():
        raise ParameterRefused(name, f"{name} must be a non-empty frame name")
    if name == "steady_search.scheduler" and value:
        try:
            scheduler_address(value)
        except ModelError as exc:
            raise ParameterRefused(name, f"{name}: {exc} (or empty: search in this "
                                         "process)") from None
    if name == "rerun.url":
        try:
            viewer_address(value)
        except ValueError as exc:
            raise ParameterRefused(name, str(exc)) from None
    if name == "sensor.rotation" and value:
        try:
            check_rotation(value)
        except ModelError as exc:
            raise ParameterRefused(name, f"{name}: {exc} (or empty: the same frame)") from None
    return value


def check_pacing(params, name="integration.dt"):
    """Raise ParameterRefused if real_time_factor / dt steps per wall second can never run."""
    steps = params["real_time_factor"] / params["integration.dt"]
    if steps > MAX_STEPS_PER_SECOND:
        raise ParameterRefused(
            name, f"integration.dt = {params['integration.dt']!r} s at real_time_factor = "
                  f"{params['real_time_factor']!r} needs {steps:.3g} steps per wall second; "
                  f"at most {MAX_STEPS_PER_SECOND:g} can run (one step costs at least ~3 us): "
                  "raise integration.dt or lower real_time_factor")


def check_frames(params, name="child_frame_id"):
    """Raise ParameterRefused if eps/odom and /tf would name one frame as its own child."""
    if params["frame_id"] == params["child_frame_id"]:
        raise ParameterRefused(
            name, f"frame_id and child_frame_id are both {params['frame_id']!r}; /tf needs "
                  "two frames (the world's, e.g. odom, and the body's, e.g. base_link)")


def start_omega(model, params):
    """Return the initial omega the model starts from: initial.omega, or [] for the default.

    An initial.omega of another length is a start left over from another
    system (set before a ``system`` switch): the new one takes its default start.
    """
    omega = params["initial.omega"]
    return omega if len(omega) == model.system.n else []


def check_initial(model, params, omega=None):
    """Raise ParameterRefused unless initial.omega is empty or a state that can be integrated.

    Beyond length and finiteness: every component is at most simulation.MAX_OMEGA and one
    step of the chosen method from it stays finite, so eps/reset never restarts
    into a halt.
    """
    omega = params["initial.omega"] if omega is None else omega
    if len(omega) == 0:
        return
    try:
        Simulation(model, params["integration.method"], params["integration.dt"],
                   initial_omega=omega).check_step()
    except ModelError as exc:
        raise ParameterRefused("initial.omega", str(exc)) from None


def _blamed(exc, names):
    """Return ParameterRefused for a model error, on the parameter its message names."""
    text = str(exc)
    for name in names:
        if name in text:
            return ParameterRefused(name, text)
    # EPSSystem says "inertia", not "suslov.inertia": name the parameter for the user
    return ParameterRefused(names[0], f"{names[0]}: {text}")


@dataclass
class Change:
    """What an accepted parameter change does; the node carries it out."""

    params: dict          # every parameter after the change
    changed: frozenset    # the names whose value changed
    model: object = None  # the rebuilt catalog Model, None if the model stays
    keep_state: bool = True   # a rebuilt model takes over the running state

    def touches(self, *names):
        """Return True if any of ``names`` changed."""
        return bool(self.changed.intersection(names))


class ParameterPolicy:
    """Validate parameter sets and changes of the simulator; build the models they ask for.

    ``resolve_path`` maps ``custom.file`` to the file to read (the node looks
    under share/eps_ros for a relative path).
    """

    def __init__(self, resolve_path=None):
        self.resolve_path = resolve_path or (lambda path: path)

    def physics(self, params, system=None):
        """Return the catalog's flat parameters of ``params`` (custom.file resolved)."""
        out = {name: params[name] for name in catalog.PARAMETER_BY_NAME}
        out["custom.file"] = self.resolve_path(out["custom.file"])
        if system is not None:
            out["system"] = system
        return out

    def build(self, params, system=None):
        """Return the catalog Model ``params`` select (or of ``system``), ModelError if none."""
        return build(self.physics(params, system))

    def start(self, params):
        """Return the Change that starts from ``params`` (every value checked).

        Checked exactly as a live change would be: a value for a system that is
        not running (``euler_top.inertia`` while the Suslov top runs) is built
        into that system now, so a bad one stops the start with its name.
        """
        params = {name: check(name, params[name]) for name in BY_NAME if name in params}
        check_pacing(params)
        check_frames(params)
        try:
            model = self.build(params)
        except ModelError as exc:
            raise ParameterRefused("system", str(exc)) from None
        defaults = catalog.defaults()
        for name in sorted(PHYSICS):
            if name in params and params[name] != defaults[name]:
                try:
                    self._build_others(params, name)
                except ModelError as exc:
                    raise _blamed(exc, [name]) from None
        check_initial(model, params)
        return Change(params, frozenset(params), model, keep_state=False)

    def _build_others(self, params, name):
        """Build every system but the selected one that parameter ``name`` feeds."""
        for system in systems_using(name):
            if system != params["system"] and not (system == "custom" and not params[name]):
                self.build(params, system)

    def change(self, params, changes, running, rebuild=False):
        """Return the Change that ``changes`` make to ``params``, or raise ParameterRefused.

        ``running`` is the Model the node integrates; names this policy does not
        own (rclpy's ``use_sim_time``) are not its business and pass unchanged.
        """
        checked = {}
        for name, value in changes.items():
            if name not in BY_NAME:
                continue
            if name in READ_ONLY:
                raise ParameterRefused(name, f"{name} is read-only: set it at start")
            checked[name] = check(name, value)
        new = {**params, **checked}
        # setting initial.omega restarts from it even when the value is the same
        changed = frozenset(k for k, v in checked.items()
                            if v != params.get(k) or k == "initial.omega")
        if changed & {"frame_id", "child_frame_id"}:
            check_frames(new, "child_frame_id" if "child_frame_id" in changed else "frame_id")
        if changed & {"integration.dt", "real_time_factor"}:
            check_pacing(new, "integration.dt" if "integration.dt" in changed
                         else "real_time_factor")
        physics = PHYSICS & changed
        try:
            # a value for a system that is not running is refused now, not at the switch
            for name in physics:
                self._build_others(new, name)
            rebuild = rebuild or "system" in changed or any(
                new["system"] in systems_using(name) for name in physics)
            model = self.build(new) if rebuild else running
            if "initial.omega" in changed:
                check_initial(model, new)
            elif rebuild or changed & {"integration.method", "integration.dt"}:
                check_initial(model, new, start_omega(model, new))
        except ParameterRefused:
            raise
        except ModelError as exc:
            raise _blamed(exc, sorted(physics) or sorted(changed) or ["system"]) from None
        keep = rebuild and "system" not in changed and "initial.omega" not in changed and \
            model.system.n == running.system.n
        return Change(new, changed, model if rebuild else None, keep_state=keep)

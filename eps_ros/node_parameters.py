"""The nodes' ROS parameters: the catalog's physics, the simulator's and the monitor's settings.

One table per node (:data:`ALL_PARAMETERS` for the simulator: the catalog's and
:data:`NODE_PARAMETERS`; :data:`MONITOR_PARAMETERS`) gives every name, default,
range and description; :func:`declare_all` turns a table into declared parameters
with descriptors, so ``ros2 param describe`` shows the same text as the README.
"""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter as RosParameter

from .dynamics.catalog import PARAMETERS, Parameter, check_scalar

NODE_PARAMETERS = (
    Parameter("publish_rate", 100.0, "double",
              "rate of eps/state and eps/odom [Hz], in (0, 2000]", 0.0, 2000.0, True),
    Parameter("real_time_factor", 1.0, "double",
              "sim seconds per wall second, in (0, 100]", 0.0, 100.0, True),
    Parameter("publish_clock", False, "bool",
              "publish sim time on /clock (read-only: set it at start)"),
    Parameter("frame_id", "odom", "string", "eps/odom header frame"),
    Parameter("child_frame_id", "base_link", "string", "eps/odom child frame (the body)"),
    Parameter("perturbation.magnitude", 0.05, "double",
              "eps/kick size relative to |omega|, in [0, 10]", 0.0, 10.0),
    Parameter("seed", 0, "integer",
              "seed of the eps/kick random directions (reseeded on eps/reset), >= 0",
              0, 2**31 - 1),
)

MONITOR_PARAMETERS = (
    Parameter("angle_tolerance", 0.05, "double",
              "a motion is near a steady half-line when its kinetic-energy angle to it is "
              "below this [rad], in (0, 0.5]", 0.0, 0.5, True),
    Parameter("dwell_time", 0.0, "double",
              "sim seconds a motion must stay near a half-line before it counts, in [0, 3600]",
              0.0, 3600.0),
)

READ_ONLY = frozenset({"publish_clock"})

ALL_PARAMETERS = PARAMETERS + NODE_PARAMETERS
BY_NAME = {p.name: p for p in ALL_PARAMETERS + MONITOR_PARAMETERS}

_TYPES = {
    "bool": RosParameter.Type.BOOL,
    "integer": RosParameter.Type.INTEGER,
    "double": RosParameter.Type.DOUBLE,
    "string": RosParameter.Type.STRING,
    "double_array": RosParameter.Type.DOUBLE_ARRAY,
}


def descriptor(spec):
    """Return the ParameterDescriptor of one parameter (type, text, range, read-only)."""
    d = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind].value,
                            description=spec.description,
                            read_only=spec.name in READ_ONLY)
    if spec.kind == "double" and spec.minimum is not None and spec.maximum is not None:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
    elif spec.kind == "integer" and spec.minimum is not None and spec.maximum is not None:
        d.integer_range = [IntegerRange(
            from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)]
    return d


def declare_all(node, specs=ALL_PARAMETERS):
    """Declare the parameters ``specs`` on ``node``; an empty array default is typed but unset.

    rclpy infers the type of an empty list as a byte array, so the array parameters
    whose default is "empty" (``initial.omega``, ``suslov_son.mass_tensor``) are
    declared by type and read back as [] while unset.
    """
    for spec in specs:
        default = spec.default
        if spec.kind == "double_array" and len(default) == 0:
            default = _TYPES["double_array"]
        elif spec.kind == "double":
            default = float(default)
        node.declare_parameter(spec.name, default, descriptor(spec))


def read(node, name):
    """Return the value of a declared parameter, [] for an unset array."""
    try:
        return value_of(node.get_parameter(name))
    except ParameterUninitializedException:
        return []


def value_of(param):
    """Return a set request's value in the catalog's form (arrays as lists, unset as [])."""
    spec = BY_NAME.get(param.name)
    if spec is not None and spec.kind == "double_array":
        return [] if param.value is None else [float(v) for v in param.value]
    return param.value


def check_node_value(name, value):
    """Raise ModelError unless ``value`` is allowed for a node-only parameter."""
    spec = BY_NAME[name]
    if spec.kind == "double":
        check_scalar(spec, value)

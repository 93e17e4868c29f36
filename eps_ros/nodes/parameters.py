"""The parameter tables of :mod:`eps_ros.host.parameter_policy` as declared ROS parameters.

:func:`declare_all` gives every parameter a descriptor (so ``ros2 param
describe`` shows the manual's text and range) and a value (so ``ros2 param
dump`` and GetParameters work for every name, the empty arrays included).
Start values are read untyped first and checked by the policy, so
``-p publish_rate:=100`` is the double 100.0 and a string where a number
belongs is one line naming the parameter and both types, not an rclpy
traceback; a live set of an integer where a double is declared is converted
the same way before rclpy's type check.
"""

from __future__ import annotations

import os

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.parameter import Parameter as RosParameter

from ..host.parameter_policy import BY_NAME, READ_ONLY, check, coerce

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


def declare_all(node, specs):
    """Declare ``specs`` on ``node``: start values coerced, then typed with descriptors.

    Raises ParameterRefused (one line: the name, what was given, what is allowed)
    for a start value of the wrong type or out of its range.
    """
    untyped = ParameterDescriptor(dynamic_typing=True)
    for spec in specs:
        given = node.declare_parameter(spec.name, None, untyped).value
        node.undeclare_parameter(spec.name)
        value = check(spec.name, spec.default if given is None else given)
        if value != []:
            node.declare_parameter(spec.name, value, descriptor(spec), ignore_override=True)
            continue
        # rclpy types a literal [] as a byte array: declare the type, then set the empty
        # double array by type (a read-only one before it is made read-only)
        writable = descriptor(spec)
        writable.read_only = False
        node.declare_parameter(spec.name, _TYPES[spec.kind], writable, ignore_override=True)
        node.set_parameters([ros_parameter(spec, [])])
        if spec.name in READ_ONLY:
            node.set_descriptor(spec.name, descriptor(spec))
    node.add_pre_set_parameters_callback(typed_as_declared)


def typed_as_declared(parameters):
    """Return a set request with integers turned into doubles where doubles are declared."""
    out = []
    for param in parameters:
        spec = BY_NAME.get(param.name)
        if spec is not None and spec.kind in ("double", "double_array") and \
                param.type_ != _TYPES[spec.kind]:
            try:
                param = RosParameter(param.name, _TYPES[spec.kind], coerce(spec, param.value))
            except ValueError:
                pass    # left to rclpy's type check, which names both types
        out.append(param)
    return out


def ros_parameter(spec, value):
    """Return an rclpy Parameter of ``spec``'s declared type (an empty array included)."""
    return RosParameter(spec.name, _TYPES[spec.kind], value)


def parameter_value(node, name):
    """Return the value of a declared parameter in the policy's form (arrays as lists)."""
    return value_of(node.get_parameter(name))


def value_of(param):
    """Return a parameter's value in the policy's form (arrays as lists of floats)."""
    spec = BY_NAME.get(param.name)
    if spec is not None and spec.kind == "double_array":
        return [] if param.value is None else [float(v) for v in param.value]
    return param.value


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

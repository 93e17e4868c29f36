"""Read ROS 2 parameter files (``--params-file``) and ``--set NAME=VALUE`` without ROS.

A ROS parameter file maps a node name (or ``/**``) to ``ros__parameters``, with
dotted names written as nested mappings.  The result is the flat dict the
catalog takes.
"""

from __future__ import annotations

from .dynamics.bounded_yaml import load_yaml, parse_yaml
from .dynamics.errors import ModelError

NODE_NAMES = ("/**", "eps_simulator", "/eps_simulator", "**")


def flatten(tree, prefix=""):
    """Return {'a.b': v} from {'a': {'b': v}}."""
    out = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def load_params_file(path):
    """Return the flat parameters for the simulator node from a ROS parameter file."""
    doc = load_yaml(path, "params file") or {}
    params = {}
    for node in NODE_NAMES:
        section = doc.get(node) if isinstance(doc, dict) else None
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            params.update(flatten(section["ros__parameters"]))
    if not params and isinstance(doc, dict) and doc:
        raise ModelError(
            f"params file {path!r} has no '/**' or 'eps_simulator' section with ros__parameters")
    return params


def check_params_file(path):
    """Raise ModelError (what is wrong with which file) unless rcl can read ``path``.

    A ROS parameter file is a YAML mapping of node names (or ``/**``) to
    ``{ros__parameters: {...}}``.  rcl's own parser ends ``rclpy.init`` with an
    RCLError and a traceback; the nodes check their ``--params-file`` arguments
    with this first.
    """
    doc = load_yaml(path, "--params-file")
    if not isinstance(doc, dict):
        kind = "empty" if doc is None else f"a YAML {type(doc).__name__}"
        raise ModelError(f"--params-file {path}: the file is {kind}; a parameter file maps "
                         "node names (or /**) to {ros__parameters: {name: value}}")
    for node, section in doc.items():
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise ModelError(f"--params-file {path}: {node!r} must map to "
                             "{ros__parameters: {name: value}}")


def parse_assignment(text):
    """Return (name, value) from 'NAME=VALUE' where VALUE is YAML."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise ModelError(f"--set expects NAME=VALUE (VALUE in YAML); got {text!r}")
    return name.strip(), parse_yaml(value, f"--set {name}: value")

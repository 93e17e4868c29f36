"""The house's floors: no module of eps_ros imports itself back round a circle, and no
floor imports one above it (the layers of docs/architecture.md), counting the imports
made inside functions too (they run just the same, only later)."""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "eps_ros"

#: Each floor may import the floors below it, never one above.  A module not listed is
#: on the floor of its package (``eps_ros.host.x``: host).
FLOORS = [
    {"eps_ros.dynamics", "eps_ros.interrupt", "eps_ros.params_file"},
    {"eps_ros.recordings", "eps_ros.scene", "eps_ros.event_report", "eps_ros.cluster"},
    {"eps_ros.host"},
    {"eps_ros.mirror", "eps_ros.paper"},
    {"eps_ros.nodes", "eps_ros.command_system", "eps_ros.commands",
     "eps_ros.recording_commands", "eps_ros.launcher", "eps_ros.cli"},
]


def module_name(path):
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules():
    return {module_name(p): p for p in PACKAGE.rglob("*.py")}


def imports(name, path, known):
    """Return the eps_ros modules that ``name`` imports (anywhere in its code)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[:len(up) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base
                       for a in node.names]
        else:
            continue
        out.update(t for t in targets if t in known and t != name)
    return out


def graph():
    """Return {module: the eps_ros modules it imports}."""
    known = modules()
    return {name: imports(name, path, known) for name, path in known.items()}


def floor(name):
    for level, names in enumerate(FLOORS):
        if any(name == n or name.startswith(n + ".") for n in names):
            return level
    raise AssertionError(f"{name} is on no floor of FLOORS")


def test_no_module_imports_itself_back_round_a_circle():
    g = graph()
    # a package's __init__ that re-exports its modules is not a circle with them
    for name, targets in g.items():
        if (PACKAGE.parent / name.replace(".", "/") / "__init__.py").exists():
            targets.difference_update({t for t in targets if t.startswith(name + ".")})
    try:
        tuple(graphlib.TopologicalSorter(g).static_order())
    except graphlib.CycleError as exc:
        raise AssertionError(f"an import circle: {' -> '.join(exc.args[1])}") from None


def test_no_floor_imports_one_above_it():
    up = sorted((a, b) for a, targets in graph().items() for b in targets
                if floor(b) > floor(a))
    assert not up, up

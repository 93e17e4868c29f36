"""Events in words and key/values: what eps/events, the log and ``eps-ros monitor`` print.

The one place an :class:`eps_ros.dynamics.reversal.Event` becomes text, shared by the
monitor node and the offline monitor of recordings (no ROS here).
"""

from __future__ import annotations

import math


def place(half):
    """Return where a motion is: a half of a steady line, or a member of a family."""
    if half.family is not None:
        member = ", ".join(f"{x:.4g}" for x in half.direction)
        return f"member ({member}) of steady family {half.family}"
    return f"half {half.half} of steady line {half.line}"


def sentence(event, system):
    """Return the one readable line that describes ``event`` (logged and sent as message)."""
    v, where = event.values, place(event.half)
    if event.kind == "unstable_steady":
        return (f"{system} is near the unstable {where} (angle {event.angle:.3g} rad); "
                f"it leaves with e-folding time {v['e_folding_time']:.4g} s")
    if event.kind == "departure":
        return f"{system} left the unstable {where} at t = {event.t:.6g} s"
    if event.kind == "gap":
        after = "" if math.isnan(v["resumed_at"]) else \
            f" until t = {v['resumed_at']:.6g} s ({v['gap_seconds']:.4g} s)"
        why = "sim time jumped" if v["reason"] == "sim_time_jump" else "no eps/state came"
        dropped = "; the departure under way is not measured" if v["transit_dropped"] else ""
        return f"{system}: states missing after t = {event.t:.6g} s{after} ({why}){dropped}"
    if event.kind == "stability_changed":
        return f"the {where} that {system} is near changed from {v['old']} to {v['new']}"
    left = f"family {v['from_family']}" if "from_family" in v else \
        f"half {v['from_half']} of line {v['from_line']}"
    came = f"{v['duration']:.4g} s after leaving {left}"
    if "heading_change" in v:
        came += f"; the heading turned {v['heading_change']:+.4g} rad"
    if "axis_turn" in v:
        came += f"; the body axis swung {v['axis_turn']:.4g} rad in space"
    verb = {"reversal": "reversed onto the asymptotically stable",
            "flip": f"flipped onto the {event.half.stability}",
            "transition": f"moved to the {event.half.stability}"}[event.kind]
    return f"{system} {verb} {where}, {came}"


def event_values(event):
    """Return the KeyValue contents of an event (docs/monitor.md), in order."""
    values = {
        "kind": event.kind,
        "sim_time": event.t,
        "revision": event.revision,
        "line": event.half.line,
        "half": event.half.half,
        "stability": event.half.stability,
        "angle": event.angle,
        "energy": event.energy,
    }
    if event.half.family is not None:
        values["family"] = event.half.family
    values.update(event.values)
    return values


def value_text(value):
    """Return a value as eps/events carries it: floats as ``repr`` (round-trips), true/false."""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)

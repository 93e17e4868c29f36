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
    return _said(event, system) + _forecast_said(event.values) + _score_said(event.values)


def _said(event, system):
    v, where = event.values, place(event.half)
    if event.kind == "forecast" and "forecast_of" in v:
        return f"{system}: the forecast from the {v['forecast_of']} at t = {event.t:.6g} s, " \
            "late"
    if event.kind == "forecast":
        return f"{system} is tracked from t = {event.t:.6g} s, near the {event.half.stability} " \
            f"{where} (angle {event.angle:.3g} rad)"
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
    if "duration" in v:
        came = f"{v['duration']:.4g} s after leaving {left}"
    elif v.get("departed") is False:
        came = f"from {left}, on whose side it was first seen"
    else:
        came = f"from {left}"
    if v.get("arrived") is False:
        came += (f"; it crossed at t = {v['crossing_time']:.6g} s and the stream ended (or "
                 "broke) before it arrived")
    if "heading_change" in v:
        came += f"; the heading turned {v['heading_change']:+.4g} rad"
    if "axis_turn" in v:
        came += f"; the body axis swung {v['axis_turn']:.4g} rad in space"
    verb = {"reversal": "reversed onto the asymptotically stable",
            "flip": f"flipped onto the {event.half.stability}",
            "transition": f"moved to the {event.half.stability}"}[event.kind]
    return f"{system} {verb} {where}, {came}"


def _forecast_said(v):
    """Return what a forecast says, as the end of an event's sentence ('' without one)."""
    if "forecast_failed" in v:
        return f"; no forecast: {v['forecast_failed']}"
    if "forecast_late" in v:
        return "; its forecast follows (the forecaster is busy)"
    if "forecast_superseded" in v:
        return "; not forecast (the forecaster was busy: a newer state's forecast replaced it)"
    if "forecast_crossing" not in v:
        return ""
    crossing = v["forecast_crossing"]
    if math.isinf(crossing):
        settled = " (it has settled)" if v.get("forecast_settled") else ""
        return f"; forecast: no turn within {v['forecast_horizon']:.4g} s{settled}"
    where = f"family {v['forecast_family']}" if "forecast_family" in v else \
        f"half {v['forecast_half']} of line {v['forecast_line']}"
    text = f"; forecast: a {v['forecast_kind']} onto {where}, crossing at t = {crossing:.6g} s"
    if "forecast_low" in v:
        text += f" (90 % within {v['forecast_low']:.6g} to {v['forecast_high']:.6g} s, " \
            f"{v['forecast_members']} members)"
    if "forecast_axis_turn" in v:
        text += f", the axis swinging {v['forecast_axis_turn']:.4g} rad"
    if "forecast_heading_change" in v:
        text += f", the heading turning {v['forecast_heading_change']:+.4g} rad"
    return text


def _score_said(v):
    """Return how a turn compares with its forecast ('' when none was made of it)."""
    if "forecast_missed" in v:
        return "; the forecast saw no turn within its horizon" + (
            ": it missed this one" if v["forecast_missed"] else ", rightly")
    if "forecast_landed" not in v:
        return ""
    text = "; " + ("as forecast" if v["forecast_landed"] else "not where forecast")
    if "forecast_error" in v:
        text += f", crossing {v['forecast_error']:+.3g} s from the forecast"
    if "forecast_inside" in v:
        text += " (inside its interval)" if v["forecast_inside"] else " (outside its interval)"
    return text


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

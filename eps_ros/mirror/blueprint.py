"""The default layout sent with a recording: what a user sees without arranging panels."""

from __future__ import annotations

from dataclasses import dataclass

import rerun.blueprint as rrb

from ..host.stamps import nanoseconds

#: Entities drawn as trails: every segment up to the time cursor stays visible.
PHASE_TRAIL = "/phase/trajectory"
AXIS_TRAIL = "/world/axis_trace"
CONTACT_TRAIL = "/plane/ground/contact_path"
MASS_TRAIL = "/plane/ground/com_path"


@dataclass(frozen=True)
class Views:
    """Which views a system has: its group's picture, a phase portrait, a reaction."""

    group: str            # 'so3', 'se2' or anything without a picture
    phase: bool           # the reduced phase space fits in 3D
    constrained: bool     # A is not empty: the reaction is worth a plot
    energy: float         # of the initial condition: the energy axis spans [0, 1.25 T]
    trajectory_start: float = 0.0   # sim time the trails begin at [s]
    recorded: bool = False  # a recording monitored offline: no command, noise or reaction
    noise: bool = False     # the plant has process noise (noise.process > 0)


def views_of(doc, lines, space):
    """Return the Views of a description: both nodes' files carry the same layout for it.

    ``lines`` is read_description(doc), ``space`` its phase space (or None).  A
    recording monitored offline (``doc["recorded"]``: ``{"poses": bool}``) has its
    states and, where it recorded them, its poses; nothing else.
    """
    recorded = doc.get("recorded")
    group = str(doc.get("group", "none"))
    if recorded is not None and not recorded.get("poses"):
        group = "none"          # no attitude recorded: no body to draw
    noise = float((doc.get("parameters") or {}).get("noise.process") or 0.0) > 0.0
    return Views(group, space is not None,
                 lines.system.n_constraints > 0 and recorded is None, float(doc["energy"]),
                 float(doc.get("trajectory_start", 0.0)), recorded is not None,
                 noise and recorded is None)


def _trails(start, *paths):
    """Return overrides that draw ``paths`` from sim time ``start`` up to the time cursor.

    A trail begins where the trajectory does: after an eps/reset the new one is
    drawn on its own.  (Rerun's Clear does not reach the range queries of a visible
    time range, so the layout, not the data, ends the old trail.)
    """
    begin = rrb.TimeRangeBoundary.absolute(nanos=nanoseconds(start)) if start > 0.0 else \
        rrb.TimeRangeBoundary.infinite()
    trail = rrb.VisibleTimeRanges(timeline="sim_time", start=begin,
                                  end=rrb.TimeRangeBoundary.cursor_relative())
    return {path: trail for path in paths}


def _series(origin, name, axis_y=None):
    """Return a time series view that shows the whole run up to the time cursor."""
    whole_run = rrb.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                      end=rrb.TimeRangeBoundary.cursor_relative()))
    return rrb.TimeSeriesView(origin=origin, name=name, axis_x=whole_run, axis_y=axis_y)


def default_blueprint(views: Views):
    """Return the Blueprint of a system with these ``views``."""
    top = []
    if views.phase:
        top.append(rrb.Spatial3DView(
            origin="/phase", name="phase space: energy level (white on the constraint), "
                                  "steady lines and families (green asymptotically stable, blue "
                                  "stable, red unstable, grey degenerate), trajectory (yellow)",
            overrides=_trails(views.trajectory_start, PHASE_TRAIL)))
    if views.group == "so3":
        top.append(rrb.Spatial3DView(
            origin="/world", name="the body and the trace of its rotation axis in space",
            overrides=_trails(views.trajectory_start, AXIS_TRAIL)))
    elif views.group == "se2":
        top.append(rrb.Spatial2DView(
            origin="/plane", name="the sleigh from above: its blade at O (blue) and the path of "
                                  "O, its centre of mass (yellow) and its path",
            overrides=_trails(views.trajectory_start, CONTACT_TRAIL, MASS_TRAIL)))
    # (view, share of the column): omega, the angle and the energy get the room; the
    # command u (empty until an eps/effort comes) and the process noise (only with
    # noise.process) share one small row as tabs
    plots = [(_series("/plots/omega", "quasi-velocities omega"), 3)]
    if not views.recorded:
        inputs = [_series("/plots/effort", "command u on eps/effort (generalized force)")]
        if views.noise:
            inputs.append(_series("/plots/noise", "process noise beside u (noise.process)"))
        plots.append((rrb.Tabs(*inputs) if len(inputs) > 1 else inputs[0], 1))
    plots.append((_series("/plots/angle", "angle to the nearest steady half-line [rad], events"),
                  3))
    if views.constrained:
        plots.append((_series("/plots/reaction", "constraint reaction A^T lambda"), 2))
    # from 0: a conserved energy is a flat line, not its rounding (1e-15) blown up
    plots.append((_series("/plots/energy", "kinetic energy T",
                          rrb.ScalarAxis(range=(0.0, 1.25 * views.energy))), 2))
    side = rrb.Vertical(rrb.TextLogView(origin="/log", name="events, commands, changes"),
                        rrb.TextDocumentView(origin="/description", name="the system"),
                        row_shares=[1, 1])
    column = rrb.Vertical(*[view for view, _ in plots], row_shares=[k for _, k in plots])
    bottom = rrb.Horizontal(column, side, column_shares=[3, 2])
    layout = rrb.Vertical(rrb.Horizontal(*top), bottom, row_shares=[1, 1]) if top else bottom
    return rrb.Blueprint(layout, collapse_panels=True)

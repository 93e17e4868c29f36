"""The simulator's half of a recording: what eps/state, eps/odom and eps/description carried.

Rows are kept as they were published and sent in batches (``send_columns``,
one call per entity every ``Recording.batch_period`` of wall time): at 1 kHz
one log call per sample and entity would cost more than the integration.  Every published
row reaches the time series; only the 3D geometry (trails, the body, the
sleigh) is thinned to GEOMETRY_RATE rows per wall second.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import rerun as rr

from .. import scene
from ..dynamics.description import read_description
from ..dynamics.group import quat_to_matrix
from ..host.rerun_settings import default_path
from ..host.stamps import nanoseconds
from .blueprint import (
    AXIS_TRAIL,
    CONTACT_TRAIL,
    MASS_TRAIL,
    PHASE_TRAIL,
    default_blueprint,
    views_of,
)
from .document import markdown
from .recording import LEVELS, Recording, set_time, time_column

#: Geometry rows (trails, body, sleigh) per wall second at most (per second of a
#: recording's own clock when it is replayed).
GEOMETRY_RATE = 60.0
FAINT = (120, 120, 140, 90)
#: Distinct colours of the components of omega and of the reaction (matplotlib's tab10).
SERIES_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40),
                 (148, 103, 189), (140, 86, 75), (227, 119, 194), (127, 127, 127),
                 (188, 189, 34), (23, 190, 207))
TRAIL = (255, 210, 60)


class SimulatorMirror:
    """Mirror what the simulator publishes into a Recording."""

    @classmethod
    def open(cls, params, recording_id, system, node, log, started=None):
        """Return the mirror the ``rerun.*`` parameters ask for, or None when it is off.

        ``started`` (:func:`settings.start_stamp`) names the default file.  Raises
        OSError or RuntimeError when the file cannot be written.
        """
        mode = params["rerun.mode"]
        if mode == "off":
            return None
        path = params["rerun.path"] or default_path(system, node, started)
        return cls(Recording(mode, recording_id, path=path, url=params["rerun.url"], log=log),
                   named=not params["rerun.path"])

    def __init__(self, recording: Recording, named=False, replay=False):
        self.recording = recording
        self.named = named      # the file name is the default one (not a rerun.path)
        # a recording replayed offline is thinned on its own clock, not on the wall's
        self.replay = replay
        self.stream = recording.stream
        self.rows = []          # (t_ns, omega, reaction, pose values) as published
        self.doc = self.lines = self.space = self.views = None
        self._phase_drawn = set()   # the phase entities the last description drew
        self._last_flush = time.monotonic()

    # -- input from the node ------------------------------------------------
    def describe(self, doc):
        """Take a new eps/description: layout, geometry and the text page at its sim time."""
        self.flush(force=True)
        lines = read_description(doc)
        space = scene.phase_space(lines)
        views = views_of(doc, lines, space)
        self.doc, self.lines, self.space = doc, lines, space
        if views != self.views:
            self.views = views
            self.recording.send_blueprint(default_blueprint(views))
        if self.recording.live:
            self._draw(nanoseconds(doc["sim_time"]))

    def state(self, t, omega, reaction, pose=None, effort=None, noise=None):
        """Keep one published state (sim time [s], omega, A^T lambda, pose values or None).

        ``effort`` is the command u acting on it (None: u = 0), ``noise`` the process
        noise force beside it (None: none).  The vectors are kept as given, not
        copied: the node hands over the arrays it has just published and makes new
        ones for the next message.
        """
        self.rows.append((nanoseconds(t), omega, reaction, pose, effort, noise))
        now = time.monotonic()
        if now - self._last_flush >= self.recording.batch_period:
            self.flush(now=now)

    def note(self, t, text, level="INFO"):
        """Log a line of the simulator (a command, a change, a refusal) at sim time ``t``."""
        if self.recording.live:
            set_time(self.stream, nanoseconds(t))
            self.stream.log("log/simulator", rr.TextLog(text, level=LEVELS[level]))

    def close(self):
        """Send what is kept and close the recording."""
        self.flush(force=True)
        self.recording.close()

    @property
    def file(self):
        """Return the file this mirror saves to, or "" when it does not save."""
        return self.recording.path if self.recording.mode == "save" else ""

    def saved(self):
        """Return the line naming the file saved under its default name, or None."""
        if self.named and self.file and os.path.isfile(self.file):
            return f"Rerun recording: {self.file}"
        return None

    # -- output ---------------------------------------------------------------
    def flush(self, now=None, force=False):
        """Send the kept rows as one batch per entity."""
        now = time.monotonic() if now is None else now
        if self.recording.poll(now) and self.doc is not None:
            self._draw(self.rows[0][0] if self.rows else nanoseconds(self.doc["sim_time"]))
        if not self.rows or (not force and now - self._last_flush < self.recording.batch_period):
            return
        elapsed, self._last_flush = now - self._last_flush, now
        rows, self.rows = self.rows, []
        if not self.recording.live or self.lines is None:
            return
        ns = np.array([r[0] for r in rows], dtype=np.int64)
        omega = np.array([r[1] for r in rows], dtype=float)
        times = time_column(ns)
        send = self.stream.send_columns
        # one entity of n series per quantity: a chunk per batch costs ~1.4 kB on disk
        send("plots/omega", times, rr.Scalars.columns(scalars=omega))
        zero = (0.0,) * omega.shape[1]
        if not self.views.recorded:
            send("plots/effort", times, rr.Scalars.columns(
                scalars=np.array([zero if r[4] is None else r[4] for r in rows], dtype=float)))
        if any(r[5] is not None for r in rows):
            send("plots/noise", times, rr.Scalars.columns(
                scalars=np.array([zero if r[5] is None else r[5] for r in rows], dtype=float)))
        if self.views.constrained:
            send("plots/reaction", times, rr.Scalars.columns(
                scalars=np.array([r[2] for r in rows], dtype=float)))
        energy = 0.5 * np.einsum("ij,jk,ik->i", omega, self.lines.inertia, omega)
        send("plots/energy", times, rr.Scalars.columns(scalars=energy))
        if self.replay:
            elapsed = 1e-9 * float(ns[-1] - ns[0])
        keep = np.unique(np.linspace(0, len(rows) - 1, max(1, math.ceil(
            elapsed * GEOMETRY_RATE))).round().astype(int))
        self._geometry(ns[keep], omega[keep], [rows[i][3] for i in keep])

    def _geometry(self, ns, omega, poses):
        """Send the thinned rows of the 3D pictures: trails, the current state, the body."""
        times, send = time_column(ns), self.stream.send_columns
        if self.space is not None:
            points = rr.Points3D.columns(positions=self.space.coordinates(omega))
            send(PHASE_TRAIL, times, points)
            send("phase/state", times, points)
        if poses[-1] is None:
            return
        if self.views.group == "so3":
            quats = np.array(poses, dtype=float)
            send("world/body", times, rr.Transform3D.columns(quaternion=quats))
            spatial = np.einsum("kij,kj->ki", np.array([quat_to_matrix(q) for q in quats]),
                                omega)
            norms = np.linalg.norm(spatial, axis=1, keepdims=True)
            axes = spatial / np.where(norms > 0, norms, 1.0)
            send(AXIS_TRAIL, times, rr.Points3D.columns(positions=axes))
            send("world/rotation_axis", times, rr.Arrows3D.columns(vectors=1.15 * axes))
        elif self.views.group == "se2":
            xi, eta = self._sleigh_geometry()
            x, y, yaw = (np.array(c, dtype=float) for c in zip(*poses))
            c, s = np.cos(yaw), np.sin(yaw)
            zero = np.zeros_like(x)
            send("plane/ground/sleigh", times, rr.Transform3D.columns(
                translation=np.stack([x, y, zero], axis=1),
                quaternion=np.stack([zero, zero, np.sin(0.5 * yaw), np.cos(0.5 * yaw)], axis=1)))
            send(CONTACT_TRAIL, times, rr.Points2D.columns(positions=np.stack([x, y], axis=1)))
            send(MASS_TRAIL, times, rr.Points2D.columns(positions=np.stack(
                [x + c * xi - s * eta, y + s * xi + c * eta], axis=1)))

    def _sleigh_geometry(self):
        params = self.doc.get("parameters") or {}
        return float(params.get("sleigh.xi", 0.0)), float(params.get("sleigh.eta", 0.0))

    def _draw(self, ns):
        """Log the description's page and geometry at ``ns`` (they hold until the next one)."""
        doc, lines, space, stream = self.doc, self.lines, self.space, self.stream
        set_time(stream, ns)
        stream.log("description", rr.TextDocument(markdown(doc), media_type="text/markdown"))
        names = [str(label) for label in lines.labels]
        colors = [SERIES_COLORS[k % len(SERIES_COLORS)] for k in range(len(names))]
        stream.log("plots/omega", rr.SeriesLines(names=names, colors=colors))
        stream.log("plots/reaction", rr.SeriesLines(names=names, colors=colors))
        stream.log("plots/effort", rr.SeriesLines(names=names, colors=colors))
        stream.log("plots/noise", rr.SeriesLines(names=names, colors=colors))
        stream.log("plots/energy", rr.SeriesLines(names="T"), static=True)
        # the last description's geometry goes (a line or a family the new one lacks):
        # a flat clear per entity drawn, as Rerun documents since recursive clears went
        for entity in self._phase_drawn:
            stream.log(entity, rr.Clear(recursive=False))
        self._phase_drawn = set()
        if space is not None:
            two_t = 2.0 * float(doc["energy"])
            self._draw_phase(space, lines, two_t)
        if self.views.group == "so3":
            stream.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            stream.log("world/sphere", rr.LineStrips3D(scene.unit_sphere_wireframe(),
                                                        colors=[FAINT], radii=0.002))
            half, axes, moments = scene.body_box(lines.inertia)
            stream.log("world/body/principal", rr.Transform3D(mat3x3=axes))
            stream.log("world/body/principal/box", rr.Boxes3D(
                half_sizes=[half], colors=[(170, 170, 190, 120)], fill_mode="solid"))
            stream.log("world/body/principal/axes", rr.Arrows3D(
                vectors=np.diag(half + 0.15), colors=[(230, 80, 80), (80, 200, 80),
                                                      (80, 120, 230)],
                labels=[f"I{k + 1} = {m:.3g}" for k, m in enumerate(moments)]))
            stream.log(AXIS_TRAIL, rr.Points3D.from_fields(radii=0.01, colors=[TRAIL]),
                       static=True)
            stream.log("world/rotation_axis", rr.Arrows3D.from_fields(
                colors=[TRAIL], labels=["rotation axis"]), static=True)
        elif self.views.group == "se2":
            stream.log("plane/ground", rr.Transform3D(mat3x3=np.diag([1.0, -1.0, 1.0])),
                       static=True)   # a 2D view draws y down: flip it back up
            hull, blade = scene.sleigh_outline(*self._sleigh_geometry())
            xi, eta = self._sleigh_geometry()
            stream.log("plane/ground/sleigh/hull", rr.LineStrips2D(
                [hull], colors=[(200, 200, 210)], radii=0.01))
            stream.log("plane/ground/sleigh/blade", rr.LineStrips2D(
                [blade], colors=[(80, 150, 255)], radii=0.03))
            stream.log("plane/ground/sleigh/centre_of_mass", rr.Points2D(
                [[xi, eta]], radii=0.04, colors=[TRAIL]))
            stream.log(CONTACT_TRAIL, rr.Points2D.from_fields(
                radii=0.01, colors=[(80, 150, 255)]), static=True)
            stream.log(MASS_TRAIL, rr.Points2D.from_fields(radii=0.01, colors=[TRAIL]),
                       static=True)

    def _draw_phase(self, space, lines, two_t):
        drawn = self._phase_drawn

        def log(entity, *args, **kwargs):
            drawn.add(entity)
            self.stream.log(entity, *args, **kwargs)

        # sizes in units of the level's longest semi-axis: a racquet's omega of 30 rad/s
        # and the Suslov top's of 1 rad/s are drawn alike
        size = math.sqrt(two_t / space_scale(space))
        if space.surface is not None:
            log("phase/energy_level", rr.LineStrips3D(
                scene.ellipsoid_wireframe(space.surface, two_t), colors=[FAINT],
                radii=0.002 * size))
        if space.curve is not None:
            metric, basis = space.curve
            # no label: a closed curve's label sits at its centre, on the lines' labels
            log("phase/constraint", rr.LineStrips3D(
                [scene.ellipse(metric, two_t, basis)], colors=[(200, 200, 210)],
                radii=0.005 * size))
        for k, (label, segment, stability) in enumerate(
                scene.half_line_segments(lines, space, two_t / 2.0)):
            log(f"phase/steady/{k}", rr.LineStrips3D(
                [segment], colors=[scene.STABILITY_COLORS[stability]], radii=0.012 * size,
                labels=[label]))
        for k, (label, strip, stability) in enumerate(
                scene.family_curves(lines, space, two_t / 2.0)):
            log(f"phase/family/{k}", rr.LineStrips3D(
                [strip], colors=[scene.STABILITY_COLORS[stability]], radii=0.01 * size,
                labels=[label]))
        log(PHASE_TRAIL, rr.Points3D.from_fields(radii=0.01 * size, colors=[TRAIL]), static=True)
        log("phase/state", rr.Points3D.from_fields(radii=0.03 * size, colors=[TRAIL]),
            static=True)
        log("phase/axes", rr.Arrows3D(
            vectors=np.eye(3)[:len(space.names)] * math.sqrt(two_t / space_scale(space)),
            labels=list(space.names), colors=[(140, 140, 150)]))


def space_scale(space):
    """Return the smallest eigenvalue of the drawn metric (sqrt(2T / it): longest semi-axis)."""
    metric = space.surface if space.surface is not None else space.curve[0]
    return float(np.linalg.eigvalsh(metric).min())

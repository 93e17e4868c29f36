"""The commands of ``eps-ros`` on recordings: ``monitor`` (the events) and ``fit`` (the inertia)."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from .dynamics.arguments import real, whole
from .dynamics.errors import ModelError
from .dynamics.forecast import HORIZON, MAX_HORIZON, MAX_MEMBERS, MEMBERS, Forecaster, marks
from .event_report import event_values, sentence, value_text
from .recordings import open_recording
from .recordings.sensor import check_rotation
from .recordings.watch import parse_window, watch, window_text

#: The parameter holding the model's inertia matrix, per system (what --output rewrites).
INERTIA_PARAMETER = {"suslov": "suslov.inertia", "euler_top": "euler_top.inertia"}


class _Model:
    """The system of a params file (--params-file, --set), built and analysed once, lazily."""

    def __init__(self, args):
        self.args = args
        self._sim = self._doc = None

    @property
    def given(self):
        return bool(self.args.params_file or self.args.set)

    @property
    def simulation(self):
        if self._sim is None:
            from .command_system import simulation_from_args
            self._sim, self.params = simulation_from_args(self.args)
        return self._sim

    @property
    def description(self):
        if self._doc is None and self.given:
            from .command_system import given_parameters
            from .dynamics.description import describe
            from .host.parameter_policy import check
            # the plant's noise too, as eps/description carries it: a forecast's ensemble
            noise = given_parameters(self.args).get("noise.process", 0.0)
            self._doc = describe(self.simulation, parameters={
                **self.params, "noise.process": check("noise.process", noise)})
        return self._doc

    def reading(self):
        """Return (labels, group) a recording is read with: the params file's, or None."""
        if not self.given:
            return None, None
        return self.simulation.system.labels, self.simulation.model.group

    def rotation(self):
        """Return the sensor rotation matrix (--sensor-rotation, else sensor.rotation), or None."""
        from .command_system import given_parameters
        values = self.args.sensor_rotation
        if values is None:
            values = given_parameters(self.args).get("sensor.rotation")
        if isinstance(values, str):
            # X,Y,Z,W or X Y Z W, or as YAML writes a list: [X, Y, Z, W]
            items = values.strip().removeprefix("[").removesuffix("]").replace(",", " ").split()
            values = [float(x) for x in items] if items and all(map(_number, items)) else values
        return None if values is None else check_rotation(values)


def _number(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


@dataclass
class Report:
    """What the monitor found in one recording: plain values, so a Dask worker can send it.

    ``events`` holds (window, kind, t, level, sentence, angle, values as eps/events'
    texts); ``trace`` the (t, omega, angle, pose) of every state tracked when asked
    (``--rerun``); ``description`` the system's document; ``error`` the one line of a
    bad recording.
    """

    path: str
    error: str = None
    description: dict = None
    events: list = field(default_factory=list)
    notes: list = field(default_factory=list)     # what the reader chose, said once
    trace: list = field(default_factory=list)


def report(path, labels, group, topic, description, windows, rotation, trace=False,
           forecast=(HORIZON, MEMBERS), clock="auto"):
    """Return the Report of the recording at ``path`` (the task of one Dask worker).

    ``forecast``: (horizon [s], members) of the forecasts (:mod:`forecast`); horizon 0:
    none.
    """
    out = Report(path)
    horizon, members = forecast
    forecaster = Forecaster(horizon, members) if horizon else None
    try:
        recording = open_recording(path, labels=labels, group=group, topic=topic, clock=clock)
        out.notes = list(getattr(recording, "notes", ()))
        doc = recording.description if recording.description is not None else description
        # a recording is reported whole or not at all: its events wait for its end
        for window, event, lines in watch(recording, description, windows, rotation,
                                          trace=out.trace if trace else None,
                                          forecaster=forecaster):
            out.events.append((window, event.kind, event.t, event.level,
                               sentence(event, lines.name), event.angle,
                               {k: value_text(v) for k, v in event_values(event).items()}))
    except ModelError as exc:
        # a bad recording, or a bad description in it: this recording's one line, and the
        # others are still reported
        text = str(exc)
        return Report(path, error=text if text.startswith(str(path)) else f"{path}: {text}")
    out.description = doc
    return out


def monitor(args):
    """Print the events of each recording (``eps-ros monitor``); 2 on a bad recording.

    With ``--workers`` or ``--scheduler`` the recordings are read on Dask, one task
    each (the paths must be readable there); the output is the same, in the same order.
    """
    from .cluster import chunk_runner
    model = _Model(args)
    labels, group = model.reading()
    forecast = (real("--horizon", HORIZON if args.horizon is None else args.horizon, 0.0,
                     MAX_HORIZON),
                whole("--members", MEMBERS if args.members is None else args.members, 1,
                      MAX_MEMBERS))
    task = partial(report, labels=labels, group=group, topic=args.topic, clock=args.time,
                   description=model.description,
                   windows=[parse_window(w) for w in args.window or []],
                   rotation=model.rotation(), trace=bool(args.rerun), forecast=forecast)
    mirror = None
    status = 0
    with chunk_runner(args.workers, args.scheduler) as runner:
        reports = runner(task, args.recordings) if runner is not None else \
            map(task, args.recordings)
        for found in reports:
            for note in found.notes:
                print(f"eps-ros: note: {note}", file=sys.stderr)
            if found.error is not None:
                print(f"eps-ros: error: {found.error}", file=sys.stderr)
                status = 2
                continue
            if args.rerun and found.events:
                mirror = _mirror(args.rerun, found, mirror)
            _print(found, args.json)
    if mirror is not None:
        print(f"eps-ros: the monitor's recording is {', '.join(mirror.files)} (open it with: "
              f"rerun {' '.join(mirror.files)})", file=sys.stderr)
    return status


def _print(found, as_json):
    for window, kind, t, _, text, _, values in found.events:
        whole = window == (-math.inf, math.inf)
        if as_json:
            print(json.dumps({**values, "recording": found.path,
                              "window": None if whole else window_text(window)}))
        else:
            where = "" if whole else f" [{window_text(window)}]"
            print(f"{found.path}{where}: t = {t:.6g} s: {kind}: {text}")


def _mirror(path, found, mirror):
    """Add one recording's states and events to the Rerun files at ``path``."""
    from .mirror.replay_mirror import ReplayMirror
    mirror = mirror or ReplayMirror(path)
    mirror.add(found.path, found.description, found.trace,
               [(t, kind, level, text, angle, marks(values))
                for _, kind, t, level, text, angle, values in found.events])
    return mirror


def fit(args):
    """Identify the inertia from recordings (``eps-ros fit``)."""
    from .dynamics.identification import fit_inertia
    model = _Model(args)
    if not model.given:
        raise ModelError("eps-ros fit needs --params-file (the system, whose inertia's trace "
                         "sets the scale a free body's motion cannot show)")
    windows = [parse_window(w) for w in args.window or []] or [(-math.inf, math.inf)]
    rotation = model.rotation()
    system = model.simulation.system
    runs = []
    for path in args.recordings:
        labels, group = model.reading()
        recording = open_recording(path, labels=labels, group=group, topic=args.topic,
                                   clock=args.time)
        for note in getattr(recording, "notes", ()):
            print(f"eps-ros: note: {note}", file=sys.stderr)
        runs += _runs(recording, windows, rotation)
    try:
        result = fit_inertia(system, runs)
    except ModelError as exc:
        # which recordings the motion was: the one, or all of them together
        which = args.recordings[0] if len(args.recordings) == 1 else \
            f"all {len(args.recordings)} recordings"
        raise ModelError(f"{which}: {exc}") from None
    doc = {"inertia": result.inertia.tolist(), "inertia_std": result.inertia_std.tolist(),
           "residual": result.residual, "samples": result.samples,
           "intervals": result.intervals,
           "principal_moments": np.linalg.eigvalsh(result.inertia).tolist()}
    if result.dissipation is not None:
        doc.update(dissipation=result.dissipation.tolist(),
                   dissipation_std=result.dissipation_std.tolist())
    if args.output:
        _write_params(args, model, result)
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"{system.name}: {result.samples} samples, {result.intervals} intervals, residual "
          f"{result.residual:.3g} N m s; the scale is the params file's (trace "
          f"{np.trace(system.inertia):.6g}): a free motion cannot show it")
    for row, err in zip(result.inertia, result.inertia_std):
        print("  " + "  ".join(f"{x:+.6g} ± {e:.2g}" for x, e in zip(row, err)))
    print("principal moments " + ", ".join(f"{x:.6g}" for x in doc["principal_moments"]))
    if args.output:
        print(f"wrote {args.output}")
    return 0


def _runs(recording, windows, rotation):
    """Return the (t, omega) arrays of each window and segment of a recording."""
    runs, current = [], {w: ([], []) for w in windows}

    def close(w):
        t, omega = current[w]
        if len(t) > 1:
            runs.append((np.array(t), np.array(omega)))
        current[w] = ([], [])
    for kind, t, value in recording.items():
        if kind == "segment":
            for w in windows:
                close(w)
        elif kind == "state":
            omega = value if rotation is None else rotation @ np.asarray(value, float)
            for w in windows:
                if w[0] <= t <= w[1]:
                    current[w][0].append(t)
                    current[w][1].append(list(omega))
    for w in windows:
        close(w)
    return runs


def _write_params(args, model, result):
    """Write a params file: the given one with the fitted inertia (and dissipation)."""
    import yaml
    name = model.simulation.model.name
    if name not in INERTIA_PARAMETER:
        raise ModelError(f"--output writes the inertia parameter of "
                         f"{' or '.join(INERTIA_PARAMETER)}; {name}'s inertia is not one "
                         "matrix parameter (print it with --json instead)")
    from .command_system import given_parameters
    # the params file's own parameters and the --set ones, not every default
    params = given_parameters(args)
    params["system"] = name
    params[INERTIA_PARAMETER[name]] = [float(x) for x in result.inertia.ravel()]
    tree = {}
    for key, value in params.items():
        node = tree
        *path, leaf = key.split(".")
        for part in path:
            node = node.setdefault(part, {})
        node[leaf] = value.tolist() if hasattr(value, "tolist") else value
    with open(args.output, "w", encoding="utf-8") as out:
        out.write(f"# fitted by eps-ros fit from {', '.join(args.recordings)}\n")
        yaml.safe_dump({"/**": {"ros__parameters": tree}}, out, sort_keys=False)

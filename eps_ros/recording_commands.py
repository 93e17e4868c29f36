"""The commands of ``eps-ros`` on recordings: ``monitor`` (the events) and ``fit`` (the inertia)."""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from .dynamics.errors import ModelError
from .event_report import event_values, sentence, value_text
from .params_file import load_params_file, parse_assignment
from .recordings import RecordingError, open_recording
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
            from .commands import simulation_from_args
            self._sim, self.params = simulation_from_args(self.args)
        return self._sim

    @property
    def description(self):
        if self._doc is None and self.given:
            from .dynamics.description import describe
            self._doc = describe(self.simulation, parameters=self.params)
        return self._doc

    def rotation(self):
        """Return the sensor rotation matrix (--sensor-rotation, else sensor.rotation), or None."""
        values = self.args.sensor_rotation
        if values is None and self.args.params_file:
            values = load_params_file(self.args.params_file).get("sensor.rotation")
        for text in self.args.set or []:
            name, value = parse_assignment(text)
            if name == "sensor.rotation":
                values = value
        if isinstance(values, str):
            values = [float(x) for x in values.replace(",", " ").split()] \
                if all(_number(x) for x in values.replace(",", " ").split()) else values
        return None if values is None else check_rotation(values)


def _number(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def _open(path, model, topic):
    """Open a recording, with the params file's labels and group when there is one."""
    labels = group = None
    if model.given:
        labels, group = model.simulation.system.labels, model.simulation.model.group
    recording = open_recording(path, labels=labels, group=group, topic=topic)
    return recording


def monitor(args):
    """Print the events of each recording (``eps-ros monitor``); 2 on a bad recording."""
    model = _Model(args)
    windows = [parse_window(w) for w in args.window or []]
    rotation = model.rotation()
    mirror = None
    status = 0
    for path in args.recordings:
        try:
            recording = _open(path, model, args.topic)
            description = None if recording.description is not None else model.description
            # a recording is reported whole or not at all: its events wait for its end
            found = list(watch(recording, description, windows, rotation))
        except RecordingError as exc:
            print(f"eps-ros: error: {exc}", file=sys.stderr)
            status = 2
            continue
        if args.rerun and found:
            mirror = _mirror(args.rerun, recording, description, found, mirror)
        for window, event, lines in found:
            if args.json:
                values = {k: value_text(v) for k, v in event_values(event).items()}
                values.update(recording=path, window=None if window == (-math.inf, math.inf)
                              else window_text(window))
                print(json.dumps(values))
            else:
                where = "" if window == (-math.inf, math.inf) else f" [{window_text(window)}]"
                print(f"{path}{where}: t = {event.t:.6g} s: {event.kind}: "
                      f"{sentence(event, lines.name)}")
    if mirror is not None:
        mirror.close()
        print(f"eps-ros: the monitor's recording is {args.rerun}", file=sys.stderr)
    return status


def _mirror(path, recording, description, found, mirror):
    """Write the events (and the angle of each) into a Rerun file on the recording's clock."""
    from .mirror.monitor_mirror import MonitorMirror
    doc = recording.description if recording.description is not None else description
    if mirror is None:
        mirror = MonitorMirror("save", path, "", "eps-ros monitor", lambda *a: None)
    lines = found[0][2]
    mirror.describe(doc, lines)
    for _, event, lines in found:
        mirror.angle(event.t, event.angle)
        mirror.event(event.t, event.kind, event.level, sentence(event, lines.name),
                     event.angle)
    mirror.flush(force=True)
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
        recording = _open(path, model, args.topic)
        runs += _runs(recording, windows, rotation)
    result = fit_inertia(system, runs)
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
    # the params file's own parameters and the --set ones, not every default
    params = load_params_file(args.params_file) if args.params_file else {}
    for text in args.set or []:
        key, value = parse_assignment(text)
        params[key] = value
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

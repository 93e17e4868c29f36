"""Read Rerun recordings back the way a user's tools would: RrdReader and the rerun CLI."""

from __future__ import annotations

import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pyarrow as pa
from rerun.chunk import RrdReader

RERUN = str(Path(sys.executable).with_name("rerun"))


def rerun_cli(*args, timeout=60):
    """Run ``rerun ARGS``; return the CompletedProcess (output captured)."""
    return subprocess.run([RERUN, *args], capture_output=True, text=True, timeout=timeout)


def verify(*paths):
    """Assert that ``rerun rrd verify`` accepts every file."""
    done = rerun_cli("rrd", "verify", *map(str, paths))
    assert done.returncode == 0, done.stdout + done.stderr


class Recording:
    """The rows of one .rrd file: ``rows[entity]`` = [(time ns or None, {component: value})].

    ``timeline``: the one whose times the rows carry (the nodes' ``sim_time``).
    """

    def __init__(self, path, timeline="sim_time"):
        reader = RrdReader(str(path))
        self.stores = [(s.application_id, s.recording_id) for s in reader.recordings()]
        self.blueprints = len(reader.blueprints())
        self.rows = defaultdict(list)
        self.static = defaultdict(dict)
        for chunk in reader.stream():
            batch = chunk.to_record_batch()
            columns = {}
            for field in batch.schema:
                if field.name.startswith("rerun.controls"):
                    continue
                column = batch.column(field.name)
                if pa.types.is_duration(column.type) or pa.types.is_timestamp(column.type):
                    column = column.cast(pa.int64())
                columns[field.name] = column.to_pylist()
            times = columns.pop(timeline, None)
            columns.pop("log_time", None)
            columns.pop("log_tick", None)
            for i in range(chunk.num_rows):
                values = {k: v[i] for k, v in columns.items() if v[i] is not None}
                if chunk.is_static:
                    self.static[chunk.entity_path].update(values)
                else:
                    self.rows[chunk.entity_path].append((None if times is None else times[i],
                                                         values))
        for entity in self.rows:
            self.rows[entity].sort(key=lambda row: row[0])

    def series(self, entity, component="Scalars:scalars"):
        """Return [(sim_time ns, value)] of one component of an entity, in time order."""
        return [(t, v[component]) for t, v in self.rows[entity] if component in v]

    def texts(self, entity):
        """Return [(sim_time ns, level, text)] of a TextLog entity."""
        return [(t, v.get("TextLog:level"), v["TextLog:text"]) for t, v in self.rows[entity]
                if "TextLog:text" in v]

"""Read a user's YAML file with bounded cost: size, nesting and alias expansion checked first.

PyYAML's ``safe_load`` builds no objects it should not, but it will spend
seconds on a megabyte file, recurse until RecursionError on deep nesting and
let a few aliases stand for billions of nodes (a "billion laughs" file).  Here
the file's size is checked before reading, its text must be UTF-8, and the event
stream (PyYAML's parser is iterative) is scanned for depth and for the number of
nodes the aliases would expand to before anything is composed.
"""

from __future__ import annotations

import os

import yaml

from .errors import ModelError

#: Largest file [bytes]: an so(6) system written out in full is ~20 kB.
MAX_BYTES = 256 * 1024
#: Deepest nesting of lists and mappings (a structure-constant tensor needs 4).
MAX_DEPTH = 32
#: Most nodes the document may stand for once every alias is expanded.
MAX_NODES = 200_000


def load_yaml(path, what):
    """Return the parsed document of the YAML file ``path``; ModelError names ``what`` and why."""
    try:
        size = os.path.getsize(path)
        if size > MAX_BYTES:
            raise ModelError(f"{what} {path!r} is {size} bytes; at most {MAX_BYTES} are read")
        with open(path, "rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ModelError(f"{what} {path!r} cannot be read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{what} {path!r} is not UTF-8 text (byte {exc.start})") from None
    return parse_yaml(text, f"{what} {path!r}")


def parse_yaml(text, where):
    """Return the document of YAML ``text`` after the bounds checks; ModelError otherwise."""
    try:
        _check_events(text, where)
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ModelError(f"{where} is not valid YAML: {exc}") from None
    except RecursionError:
        raise ModelError(f"{where} is nested too deeply") from None


def _check_events(text, where):
    depth, nodes = 0, 0
    anchored = {}      # anchor -> number of nodes it stands for
    open_nodes = []    # (anchor, nodes before it) of the collections being read
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, yaml.AliasEvent):
            nodes += anchored.get(event.anchor, 1)
        elif isinstance(event, yaml.ScalarEvent):
            nodes += 1
            if event.anchor is not None:
                anchored[event.anchor] = 1
        elif isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_DEPTH:
                raise ModelError(f"{where} is nested more than {MAX_DEPTH} levels deep")
            open_nodes.append((event.anchor, nodes))
            nodes += 1
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1
            anchor, before = open_nodes.pop()
            if anchor is not None:
                anchored[anchor] = nodes - before
        if nodes > MAX_NODES:
            raise ModelError(f"{where} stands for more than {MAX_NODES} values once its "
                             "aliases (*name) are expanded")

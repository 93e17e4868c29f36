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
import stat

import yaml

from .errors import ModelError

#: Largest file [bytes]: an so(6) system written out in full is ~20 kB.
MAX_BYTES = 256 * 1024
#: Deepest nesting of lists and mappings (a structure-constant tensor needs 4).
MAX_DEPTH = 32
#: Most nodes the document may stand for once every alias is expanded.
MAX_NODES = 200_000


#: What a path is when it is not a regular file, for the refusal.
_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"))


def irregular(mode):
    """Return what a file of stat mode ``mode`` is when it is not a regular file, else None."""
    if stat.S_ISREG(mode):
        return None
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def _refuse_irregular(mode, path, what):
    kind = irregular(mode)
    if kind is not None:
        raise ModelError(f"{what} {path!r} is {kind}; only a regular file is read")


def _read_regular(path, what):
    """Return at most MAX_BYTES + 1 bytes of the regular file ``path``.

    Opening a FIFO waits for a writer and a device never ends, so the path is
    checked before the open, and the opened file again (non-blocking, so that a
    FIFO swapped in between cannot block either).
    """
    _refuse_irregular(os.stat(path).st_mode, path, what)
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    with os.fdopen(fd, "rb") as fh:
        info = os.fstat(fd)
        _refuse_irregular(info.st_mode, path, what)
        if info.st_size > MAX_BYTES:
            raise ModelError(f"{what} {path!r} is {info.st_size} bytes; at most {MAX_BYTES} "
                             "are read")
        return fh.read(MAX_BYTES + 1)


def load_yaml(path, what):
    """Return the parsed document of the YAML file ``path``; ModelError names ``what`` and why.

    Only a regular file is opened (not a FIFO, device, socket or directory).
    """
    try:
        raw = _read_regular(path, what)
    except ModelError:
        raise
    except OSError as exc:
        raise ModelError(f"{what} {path!r} cannot be read: {exc.strerror}") from None
    except (TypeError, ValueError) as exc:      # a path with a NUL byte, not a str
        raise ModelError(f"{what} {path!r} is not a file name: {exc}") from None
    if len(raw) > MAX_BYTES:
        raise ModelError(f"{what} {path!r} is more than {MAX_BYTES} bytes; at most "
                         f"{MAX_BYTES} are read")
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

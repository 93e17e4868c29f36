"""The Rerun mirror's settings, checked without importing rerun: modes, URLs, file names.

They live with the host, below the mirror, because the parameter rules and the
running system use them too (the mirror imports them from here).
"""

from __future__ import annotations

import os
import shlex
from datetime import datetime, timezone
from urllib.parse import urlparse

APPLICATION_ID = "eps_ros"
#: ``off``: no mirror; ``save``: a file at rerun.path; ``connect``: a viewer at rerun.url;
#: ``spawn``: start a viewer on this machine and connect to it.
MODES = ("off", "save", "connect", "spawn")
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"


def start_stamp(when=None):
    """Return the UTC time of a recording's start as its file names carry it (20261218T095133Z)."""
    return f"{when or datetime.now(timezone.utc):%Y%m%dT%H%M%SZ}"


def default_path(system, node, started=None):
    """Return ``recordings/<system>-<started>-<node>.rrd`` (``started``: a :func:`start_stamp`).

    Both nodes of one run name their files with the simulator's start (the
    description carries it), so one glob, ``<system>-<started>-*.rrd``, opens the pair.
    """
    return os.path.join("recordings", f"{system}-{started or start_stamp()}-{node}.rrd")


def open_command(paths):
    """Return the line that names a run's saved recordings and the command that opens them."""
    return ("Rerun recordings: " + ", ".join(paths) + "; open them together with: rerun " +
            " ".join(shlex.quote(path) for path in paths))


def viewer_address(url):
    """Return (host, port) of a Rerun gRPC URL, or raise ValueError saying what is allowed."""
    parsed = urlparse(url)
    if parsed.scheme not in ("rerun", "rerun+http", "rerun+https") or not parsed.hostname:
        raise ValueError(f"rerun.url {url!r} is not a Rerun gRPC URL; expected "
                         "rerun+http://HOST:PORT/proxy")
    try:
        port = parsed.port or 9876
    except ValueError:
        raise ValueError(f"rerun.url {url!r} has an invalid port") from None
    return parsed.hostname, port

"""The Rerun mirror's settings, checked without importing rerun (the parameter rules use them)."""

from __future__ import annotations

import os
from datetime import datetime, timezone
from urllib.parse import urlparse

APPLICATION_ID = "eps_ros"
#: ``off``: no mirror; ``save``: a file at rerun.path; ``connect``: a viewer at rerun.url;
#: ``spawn``: start a viewer on this machine and connect to it.
MODES = ("off", "save", "connect", "spawn")
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"


def default_path(system, node, when=None):
    """Return ``recordings/<system>-<UTC time>-<node>.rrd``."""
    when = when or datetime.now(timezone.utc)
    return os.path.join("recordings", f"{system}-{when:%Y%m%dT%H%M%SZ}-{node}.rrd")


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

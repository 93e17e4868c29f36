"""Ctrl-C for the command line: one flag that the parser's module and the commands share.

Stdlib only (``eps-ros`` installs the handler before numpy and scipy load, so an early
Ctrl-C is an interrupt too), and below both :mod:`eps_ros.cli` and
:mod:`eps_ros.commands`, so ``python -m eps_ros.cli`` and the ``eps-ros`` script see
the same flag.
"""

from __future__ import annotations

import threading

#: Set by Ctrl-C.  SIGINT raises KeyboardInterrupt as Python's own handler does, and is
#: remembered too: an interrupt that lands inside a library's callback can be swallowed
#: there (a Dask search once ran on to its end, exit 0), so a long search's progress
#: report and the command line's ``main`` check the flag as well.
INTERRUPTED = threading.Event()


def on_sigint(signum, frame):
    """Handle SIGINT: set :data:`INTERRUPTED` and raise KeyboardInterrupt."""
    INTERRUPTED.set()
    raise KeyboardInterrupt

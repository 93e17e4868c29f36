"""``eps-ros run``: the simulator and the monitor as two processes, stopped by one Ctrl-C.

This is what ``make run`` calls on a machine without ``ros2 launch``.  In a
terminal the two nodes run in a process group of their own that is made the
terminal's foreground group (as a shell does for a job), so Ctrl-C reaches the
nodes and this supervisor but not ``make``: both nodes shut down cleanly and
the command exits 0.  The terminal is handed back on exit.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

from .host.rerun_settings import default_path, open_command, start_stamp
from .params_file import load_params_file

#: Seconds a node may take to exit after SIGINT before it is killed.
STOP_TIMEOUT = 5.0
#: Seconds a node gets to act on a Ctrl-C that reached it before it is sent one.
SIGNAL_GRACE = 2.0


def executable(name):
    """Return the installed node executable ``name`` (beside this console script, or on PATH)."""
    here = Path(sys.argv[0]).resolve().parent / name
    if here.is_file() and os.access(here, os.X_OK):
        return str(here)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"the {name!r} executable is not installed (pip install -e .)")
    return found


@contextmanager
def foreground_job():
    """Become the terminal's foreground process group for the duration, if we are on one."""
    try:
        fd = sys.stdin.fileno()
        owner = os.tcgetpgrp(fd) if os.isatty(fd) else None
    except (OSError, ValueError):
        owner = None
    if owner is None or owner != os.getpgrp():
        yield
        return
    os.setpgid(0, 0)
    # a background group may not set the foreground without ignoring SIGTTOU
    old = signal.signal(signal.SIGTTOU, signal.SIG_IGN)
    try:
        os.tcsetpgrp(fd, os.getpgrp())
        yield
    finally:
        os.tcsetpgrp(fd, owner)
        signal.signal(signal.SIGTTOU, old)


def _stop(proc, grace):
    """Return the exit status of ``proc``, sending SIGINT only if it is still up after ``grace``.

    A terminal's Ctrl-C reaches the nodes themselves; a second SIGINT during their
    interpreter's shutdown would kill them, so they get ``grace`` seconds first.
    """
    try:
        return proc.wait(grace)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(STOP_TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def recording_paths(params_file, folder, ros_args=(), when=None):
    """Return {node: .rrd path} under ``folder`` for this run, or {} when nothing is recorded.

    Nothing is recorded when ``folder`` is empty or the ROS arguments set
    ``rerun.mode`` themselves (the user chose another mirror).
    """
    if not folder or any("rerun.mode" in arg for arg in ros_args):
        return {}
    system = load_params_file(params_file).get("system", "suslov")
    started = start_stamp(when)
    return {node: os.path.join(folder, os.path.basename(default_path(system, node, started)))
            for node in ("eps_simulator", "eps_monitor")}


def _mirror_args(path):
    return ["-p", "rerun.mode:=save", "-p", f"rerun.path:={path}"] if path else []


def run_nodes(params_file, ros_args=(), recordings="recordings"):
    """Run the monitor and the simulator until Ctrl-C (or one of them ends); return 0 if clean.

    Both nodes save their Rerun recordings under ``recordings``; the paths and
    the command that opens them together are printed at the end.
    """
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    paths = recording_paths(params_file, recordings, ros_args)
    with foreground_job():
        monitor = subprocess.Popen([executable("monitor"), "--ros-args", *ros_args,
                                    *_mirror_args(paths.get("eps_monitor"))])
        simulator = subprocess.Popen([executable("simulator"), "--ros-args", "--params-file",
                                      str(params_file), *ros_args,
                                      *_mirror_args(paths.get("eps_simulator"))])
        nodes = {"eps_monitor": monitor, "eps_simulator": simulator}
        while not stop and all(p.poll() is None for p in nodes.values()):
            try:
                simulator.wait(0.2)
            except subprocess.TimeoutExpired:
                pass
        statuses = {name: _stop(proc, SIGNAL_GRACE if stop else 0.0)
                    for name, proc in nodes.items()}
    print("; ".join(f"{name} exited with status {rc}" for name, rc in statuses.items()),
          file=sys.stderr)
    saved = [path for path in paths.values() if os.path.isfile(path)]
    if saved:
        print(open_command(saved), file=sys.stderr)
    return 0 if all(rc == 0 for rc in statuses.values()) else 1

"""Start, spin and stop a node process the same way for the simulator and the monitor.

rclpy's own signal handlers shut the context down under a running callback, so
SIGINT, SIGTERM and SIGHUP (a closed terminal) only set a flag here and the
loop ends at the next turn (during the node's construction they end it); the
process exits 0 (1 when the node cannot be built from its parameters).
"""

from __future__ import annotations

import gc
import signal
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from ..dynamics.errors import ModelError
from ..host.thread_pools import limit_thread_pools
from ..params_file import check_params_file
from .graph import RCLError

#: Longest wait of the default loop, so a signal is seen within it [s].
SPIN_TIMEOUT = 0.1


def _params_files(argv):
    """Return the paths after each ``--params-file`` in a command line."""
    return [argv[k + 1] for k, arg in enumerate(argv[:-1]) if arg == "--params-file"]


def run_node(make_node, name, args=None, loop=None):
    """Build the node with ``make_node()``, spin it until a signal; return the exit status.

    ``loop(executor, node, stopped)`` replaces the default loop (``spin_once``
    until ``stopped()``); the simulator passes its deadline loop.
    """
    def cannot_start(reason):
        print(f"[{name}] cannot start: {' '.join(str(reason).split())}", file=sys.stderr)
        return 1

    try:
        pools = limit_thread_pools()    # noqa: F841 (held for the life of the node)
        for path in _params_files(sys.argv if args is None else args):
            check_params_file(path)
    except ValueError as exc:           # ModelError is one
        return cannot_start(exc)
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:             # what rcl refuses beyond the checks above
        return cannot_start(str(exc).splitlines()[0] if str(exc) else repr(exc))
    stop = []

    def on_signal(*_):
        if building:
            raise KeyboardInterrupt     # a signal while the node is built ends the build
        stop.append(True)

    building = [True]
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, on_signal)
    try:
        node = make_node()
    except (ModelError, ParameterException) as exc:
        # ParameterException: rclpy's own refusal of a start value
        rclpy.try_shutdown()
        return cannot_start(exc)
    except KeyboardInterrupt:
        rclpy.try_shutdown()
        return 0
    building.clear()
    # the events executor costs ~30% less CPU at 1 kHz; its spin() ignores signals
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()
    executor.add_node(node)
    # the ~10^5 objects of numpy/scipy/rclpy never die: keep the collector off them
    gc.freeze()
    rclpy.get_default_context().on_shutdown(lambda: stop.append(True))

    def stopped():
        return bool(stop)

    try:
        if loop is None:
            while not stopped():
                executor.spin_once(timeout_sec=SPIN_TIMEOUT)
        else:
            loop(executor, node, stopped)
    except ExternalShutdownException:
        pass
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0

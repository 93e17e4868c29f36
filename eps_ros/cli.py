"""``eps-ros``: analyse and simulate the catalog's systems without ROS."""

from __future__ import annotations

import argparse
import os
import signal
import sys

from .interrupt import INTERRUPTED, on_sigint


def build_parser():
    """Return the argument parser of ``eps-ros``."""
    ap = argparse.ArgumentParser(prog="eps-ros", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    for name, helptext in (("analyze", "steady motions, stability and indices of a system"),
                           ("simulate", "integrate as fast as possible and write CSV"),
                           ("run", "print the analysis, then run the simulator and monitor "
                                   "nodes until Ctrl-C (needs the ROS packages)")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("--params-file", help="ROS 2 parameter YAML (e.g. config/suslov.yaml)")
        p.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="override a parameter; VALUE is YAML, e.g. suslov.constraint=[0,1,1]")
        p.add_argument("--workers", type=int, default=0, metavar="N",
                       help="search the steady motions of a large system (p > 8) on N local "
                            "worker processes (Dask, on 127.0.0.1); 0 = in this process")
        p.add_argument("--scheduler", metavar="ADDRESS",
                       help="search them on the Dask cluster at ADDRESS, e.g. "
                            "tcp://HOST:8786")
    for name in ("analyze", "simulate"):
        sub.choices[name].add_argument(
            "file", nargs="?", metavar="FILE",
            help="a custom system file (as custom.file) or a params file (as --params-file), "
                 "told apart by their content")
    sub.choices["analyze"].add_argument("--json", action="store_true", help="print JSON")
    sub.choices["run"].set_defaults(json=False)
    sub.choices["run"].add_argument("--recordings", default="recordings", metavar="DIR",
                                    help="folder of the two nodes' Rerun files (default "
                                         "recordings); '' records nothing")
    sub.choices["run"].add_argument("--ros-args", nargs=argparse.REMAINDER, default=[],
                                    dest="ros_args",
                                    help="ROS arguments for both nodes, e.g. -p "
                                         "real_time_factor:=5.0 -r __ns:=/robot1")
    for name, helptext in (("monitor", "the monitor's events on recordings (bags, phyphox, "
                                       "CSV)"),
                           ("fit", "identify the inertia from recordings of the motion")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("recordings", nargs="+", metavar="RECORDING",
                       help="a rosbag2 bag (sqlite3 or MCAP), a phyphox export or a CSV file")
        p.add_argument("--params-file", help="the system, when a recording carries none")
        p.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="override a parameter; VALUE is YAML")
        p.add_argument("--topic", help="the bag topic of the motion (JointState, Imu, "
                                       "TwistStamped or Odometry); default eps/state")
        p.add_argument("--time", choices=("auto", "header", "receive"), default="auto",
                       help="a bag's clock: the header stamps, the bag's receive times, or "
                            "auto: the header stamps where they advance (default)")
        p.add_argument("--window", action="append", metavar="START:END",
                       help="only this time span of the recording's clock [s], tracked on its "
                            "own (a toss's flight); repeatable; START may be negative or "
                            "-inf (--window -1:0.5), an empty side is open (--window :5)")
        p.add_argument("--sensor-rotation", metavar="X,Y,Z,W",
                       help="unit quaternion from the sensor's frame to the model's body frame "
                            "(default: the params file's sensor.rotation, else none)")
        p.add_argument("--json", action="store_true",
                       help="one JSON object per event (monitor) or the fit as JSON")
        p.set_defaults(workers=0, scheduler=None)
    sub.choices["monitor"].add_argument("--rerun", metavar="FILE.rrd",
                                        help="also write the monitor's Rerun recording")
    # the defaults are the library's (eps_ros.dynamics.forecast), given there: numpy loads
    # only after the Ctrl-C handler
    sub.choices["monitor"].add_argument("--horizon", type=float, metavar="SECONDS",
                                        help="forecast each turn at most this far ahead "
                                             "(default 30 s; 0: no forecasts)")
    sub.choices["monitor"].add_argument("--members", type=int, metavar="N",
                                        help="the ensemble of a forecast under the model's "
                                             "process noise (default 50)")
    sub.choices["monitor"].add_argument("--workers", type=int, default=0, metavar="N",
                                        help="read the recordings on N local worker processes "
                                             "(Dask, on 127.0.0.1), one task each; 0 = here")
    sub.choices["monitor"].add_argument("--scheduler", metavar="ADDRESS",
                                        help="read them on the Dask cluster at ADDRESS, e.g. "
                                             "tcp://HOST:8786 (the paths must be readable "
                                             "there)")
    sub.choices["fit"].add_argument("--output", metavar="FITTED.yaml",
                                    help="write a params file with the fitted inertia")
    sim = sub.choices["simulate"]
    sim.add_argument("--duration", type=float, required=True, help="simulated seconds")
    sim.add_argument("--output", help="CSV file (default: standard output)")
    sim.add_argument("--output-rate", type=float, default=100.0,
                     help="rows per simulated second (0 = every step); default 100")
    return ap


def _windows_joined(argv):
    """Return argv with ``--window -1:0.5`` written ``--window=-1:0.5``.

    argparse takes a value that starts with '-' for an option; a window that starts
    before 0 (or at -inf) is a value.
    """
    out, argv = [], list(argv)
    for k, arg in enumerate(argv):
        if k and argv[k - 1] == "--window" and arg.startswith("-") and ":" in arg:
            out[-1] = f"--window={arg}"
            continue
        out.append(arg)
    return out


def main(argv=None):
    """Run the command line; errors print one line and exit with status 2, Ctrl-C 130.

    A closed pipe (``eps-ros simulate ... | head``) ends it quietly with 141.
    """
    args = build_parser().parse_args(_windows_joined(sys.argv[1:] if argv is None else argv))
    # a run started in the background inherits SIGINT ignored: it stays so
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, on_sigint)
    try:
        status = _main(args)
    except KeyboardInterrupt:
        INTERRUPTED.set()
    except BrokenPipeError:
        # the reader went away (| head): nothing more to say, and no traceback at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141      # 128 + SIGPIPE, as a shell reports a writer it stopped
    if INTERRUPTED.is_set():
        print("eps-ros: interrupted", file=sys.stderr)
        return 130
    return status


def _main(args):
    # numpy and scipy load here, after the handler: Ctrl-C while they load is an interrupt
    from .command_system import check_options
    from .commands import COMMANDS
    from .dynamics.errors import ModelError
    try:
        check_options(args)
        return COMMANDS[args.command](args)
    except ModelError as exc:
        print(f"eps-ros: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

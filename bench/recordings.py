"""make bench (recordings part): eps-ros monitor on a 1 kHz bag, against reading it alone.

A Suslov-top run at 1 kHz (eps/state, eps/odom, eps/description, as a simulator
records them) is written with rosbags (MCAP) for two lengths.  For each, the same
command measures the wall time of rosbags iterating the messages' bytes alone (the
floor of any reader built on it) and deserialising each; of reading every item as
the monitor does (the fields it needs, decoded where they lie); and of the whole
offline monitor (:func:`watch`: reading, detection, events), with its real-time
factor (recorded seconds per wall second) and the peak of Python's allocations
(tracemalloc) for both lengths: streaming means the peak does not grow with the
recording.  Then the same monitor with its forecasts (the default of ``eps-ros
monitor``: each unstable_steady and departure integrates the model, at the
recording's dt of 1 ms, to its turn).

Then, as a user runs it: a 1 kHz sensor_msgs/Imu MCAP bag of a racquet flipping about
its middle axis (bench/sensor.py's toss, ``--imu-seconds`` and four times that), and
two whole processes on it in the same command: ``eps-ros monitor BAG --params-file
config/racquet.yaml`` (forecasts at their defaults) and a bare rosbags read that
deserialises every message; their wall times, the monitor's real-time factor and the
peak resident memory of each (flat: the same for the longer bag).
Writes bench/results/recordings.json.
Usage: python bench/recordings.py [--seconds 60] [--imu-seconds 120]
"""

import argparse
import json
import os
import platform
import sys
import tempfile
import time
import tracemalloc

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "test"))

from test_recordings import stamped, write_bag  # noqa: E402

from eps_ros.dynamics import catalog  # noqa: E402
from eps_ros.dynamics.description import describe  # noqa: E402
from eps_ros.dynamics.forecast import Forecaster  # noqa: E402
from eps_ros.dynamics.simulation import Simulation  # noqa: E402
from eps_ros.recordings import open_recording  # noqa: E402
from eps_ros.recordings.watch import watch  # noqa: E402


def make_bag(folder, seconds):
    """Write a 1 kHz Suslov-top run of ``seconds`` into ``folder``/run; return its path."""
    import numpy as np
    sim = Simulation(catalog.build({"system": "suslov"}), dt=0.001)
    doc = describe(sim)

    def messages(types):
        from test_recordings import _header, odometry
        yield ("/eps/description", "std_msgs/msg/String", 0.0,
               types["std_msgs/msg/String"](data=json.dumps(doc)))
        for _ in range(int(seconds * 1000)):
            t, omega, q = stamped(sim.t), sim.omega.copy(), tuple(sim.pose.q)
            yield ("/eps/state", "sensor_msgs/msg/JointState", t,
                   types["sensor_msgs/msg/JointState"](
                       header=_header(types, t), name=["wx", "wy", "wz"],
                       position=np.zeros(0), velocity=omega, effort=np.zeros(3)))
            yield ("/eps/odom", "nav_msgs/msg/Odometry", t + 1e-5, odometry(types, t, omega, q))
            sim.step()
    return write_bag(os.path.join(folder, f"run{seconds}"), "mcap", messages)


def read_alone(path):
    """Read every item of the bag as the monitor does (the floor for the monitor)."""
    recording = open_recording(path)
    count = 0
    for _ in recording.items():
        count += 1
    return count


def rosbags_floor(path, deserialize):
    """Iterate the bag's messages with rosbags alone (and deserialise each, if asked)."""
    from pathlib import Path

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_KILTED)) as r:
        for connection, _, raw in r.messages():
            if deserialize:
                r.deserialize(raw, connection.msgtype)


def measure(path, seconds):
    out = {"recorded_s": seconds}
    for key, deserialize in (("rosbags_bytes_s", False), ("rosbags_deserialize_s", True)):
        started = time.perf_counter()
        rosbags_floor(path, deserialize)
        out[key] = time.perf_counter() - started
    started = time.perf_counter()
    out["items"] = read_alone(path)
    out["read_alone_s"] = time.perf_counter() - started
    started = time.perf_counter()
    events = list(watch(open_recording(path)))
    out["monitor_s"] = time.perf_counter() - started
    out["events"] = [e.kind for _, e, _ in events]
    out["monitor_over_read"] = out["monitor_s"] / out["read_alone_s"]
    out["real_time_factor"] = seconds / out["monitor_s"]
    started = time.perf_counter()
    forecast = list(watch(open_recording(path), forecaster=Forecaster()))
    out["monitor_forecasting_s"] = time.perf_counter() - started
    out["forecasts"] = sum("forecast_crossing" in e.values for _, e, _ in forecast)
    out["forecasting_over_monitor"] = out["monitor_forecasting_s"] / out["monitor_s"]
    tracemalloc.start()
    list(watch(open_recording(path)))
    out["peak_alloc_MiB"] = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    return out


def make_imu_bag(folder, seconds):
    """Write ``seconds`` of a 1 kHz racquet toss as sensor_msgs/Imu on /imu; return its path."""
    from sensor import EPOCH, toss
    t, omega, _ = toss(seconds, 1000.0)

    def messages(types):
        from test_recordings import _header
        Imu, Vector3 = types["sensor_msgs/msg/Imu"], types["geometry_msgs/msg/Vector3"]
        Quaternion = types["geometry_msgs/msg/Quaternion"]
        import numpy as np
        unknown = np.zeros(9)
        unknown[0] = -1.0           # no orientation estimate (REP-145)
        for tk, w in zip(EPOCH + t, omega):
            tk = stamped(tk)
            yield ("/imu", "sensor_msgs/msg/Imu", tk, Imu(
                header=_header(types, tk), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=unknown,
                angular_velocity=Vector3(x=float(w[0]), y=float(w[1]), z=float(w[2])),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=Vector3(x=0.0, y=0.0, z=0.0),
                linear_acceleration_covariance=np.zeros(9)))
    return write_bag(os.path.join(folder, f"imu{seconds:g}"), "mcap", messages)


BARE_READ = """
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS2_KILTED)) as r:
    for connection, _, raw in r.messages():
        r.deserialize(raw, connection.msgtype)
"""


def whole_process(cmd):
    """Return (wall seconds, peak resident MiB, stdout) of one process.

    The peak is the process's own VmHWM, read from /proc while it runs (a child's
    ru_maxrss counts the parent's pages it was forked with).
    """
    import subprocess
    import threading
    started = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    peak = [0.0]

    def follow():
        while proc.poll() is None:
            try:
                with open(f"/proc/{proc.pid}/status") as status:
                    for line in status:
                        if line.startswith("VmHWM:"):
                            peak[0] = max(peak[0], int(line.split()[1]) / 1024.0)
            except OSError:
                return
            time.sleep(0.02)

    watcher = threading.Thread(target=follow)
    watcher.start()
    out = proc.stdout.read()
    proc.wait()
    watcher.join()
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd} exited {proc.returncode}")
    return time.perf_counter() - started, peak[0], out


def imu_bag(folder, seconds):
    """Time eps-ros monitor and a bare rosbags read on a 1 kHz Imu bag, whole processes."""
    path = make_imu_bag(folder, seconds)
    bindir = os.path.dirname(sys.executable)
    monitor_s, monitor_mib, out = whole_process(
        [os.path.join(bindir, "eps-ros"), "monitor", path, "--params-file",
         os.path.join(HERE, "..", "config", "racquet.yaml"), "--json"])
    bare_s, bare_mib, _ = whole_process([sys.executable, "-c", BARE_READ, path])
    events = [json.loads(line) for line in out.splitlines()]
    return {"recorded_s": seconds, "monitor_s": monitor_s, "bare_read_s": bare_s,
            "over_bare": monitor_s / bare_s, "real_time_factor": seconds / monitor_s,
            "monitor_peak_MiB": monitor_mib, "bare_peak_MiB": bare_mib,
            "flips": sum(e["kind"] == "flip" for e in events),
            "forecasts": sum("forecast_crossing" in e for e in events)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--imu-seconds", type=float, default=120.0)
    args = ap.parse_args()
    results = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} "
                          f"cores, Python {platform.python_version()}", "runs": []}
    with tempfile.TemporaryDirectory() as folder:
        for seconds in (args.seconds / 2, args.seconds):
            run = measure(make_bag(folder, seconds), seconds)
            results["runs"].append(run)
            print(f"{seconds:g} s at 1 kHz: rosbags bytes only {run['rosbags_bytes_s']:.2f} s "
                  f"({seconds / run['rosbags_bytes_s']:.0f} x real time), rosbags deserialising "
                  f"{run['rosbags_deserialize_s']:.2f} s; read alone {run['read_alone_s']:.2f} s, "
                  f"monitor "
                  f"{run['monitor_s']:.2f} s ({run['monitor_over_read']:.2f} x reading, "
                  f"{run['real_time_factor']:.0f} x real time), peak allocations "
                  f"{run['peak_alloc_MiB']:.1f} MiB, events {run['events']}; with its "
                  f"{run['forecasts']} forecasts {run['monitor_forecasting_s']:.2f} s "
                  f"({run['forecasting_over_monitor']:.2f} x the monitor without)")
        results["imu_bag"] = []
        for seconds in (args.imu_seconds, 4 * args.imu_seconds):
            run = imu_bag(folder, seconds)
            results["imu_bag"].append(run)
            print(f"{seconds:g} s Imu bag at 1 kHz, whole processes: eps-ros monitor "
                  f"{run['monitor_s']:.2f} s ({run['real_time_factor']:.0f} x real time, "
                  f"{run['flips']} flips, {run['forecasts']} forecasts), bare rosbags read "
                  f"{run['bare_read_s']:.2f} s: {run['over_bare']:.2f} x; peak resident "
                  f"{run['monitor_peak_MiB']:.0f} MiB (bare {run['bare_peak_MiB']:.0f} MiB)")
    with open(os.path.join(HERE, "results", "recordings.json"), "w") as out:
        json.dump(results, out, indent=2)


if __name__ == "__main__":
    main()

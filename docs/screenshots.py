"""make screenshots: record the default run of three systems and picture what Rerun shows.

For the Suslov top, the Chaplygin sleigh, the Euler top and a symmetric top (its family
of steady motions drawn on the energy level), and a toss of the example recording
monitored offline (``eps-ros monitor --rerun``): both nodes run with
``rerun.mode save`` (faster than real time, so each run is a few wall seconds), are
stopped with SIGINT, and their two files are opened together in a headless Rerun
viewer; once everything has loaded (a file is loaded chunk by chunk) the viewer
with its default blueprint is written to docs/images/<system>.png.  Needs a
software Vulkan driver on a machine without a GPU (Debian: mesa-vulkan-drivers).

Usage: python docs/screenshots.py [--systems suslov ...] [--keep DIR]
"""

import argparse
import glob
import os
import signal
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
BIN = os.path.dirname(sys.executable)
#: system -> (extra ROS parameters, wall seconds): each run shows its phenomenon
RUNS = {
    "suslov": (["real_time_factor:=5.0"], 6.0),               # reversal at t ~ 19 s
    "chaplygin_sleigh": (["system:=chaplygin_sleigh", "real_time_factor:=2.0"], 6.0),
    # the default start lies on the separatrix (one flip, then ever closer to the saddle);
    # off it, the top flips between the middle axis' halves every half period, ~19.5 s
    "euler_top": (["system:=euler_top", "initial.omega:=[0.01,1.0,0.01]",
                   "real_time_factor:=10.0"], 8.0),
    # a family of steady motions: the equatorial plane, drawn on the energy level
    "symmetric_top": (["system:=euler_top",
                       "euler_top.inertia:=[1.0,0.0,0.0,0.0,1.0,0.0,0.0,0.0,2.0]",
                       "initial.omega:=[1.0,0.0,0.03]", "real_time_factor:=20.0"], 8.0),
}


#: Recordings monitored offline (eps-ros monitor --rerun): name -> its arguments
OFFLINE = {
    # the example export's first toss, its flight only
    "racquet_toss": ["examples/data/racquet", "--params-file", "config/racquet.yaml",
                     "--window", "0:1.1"],
}


def record_offline(name, folder):
    """Monitor a shipped recording with ``eps-ros monitor --rerun``; return its file."""
    path = os.path.join(folder, f"{name}.rrd")
    subprocess.run([os.path.join(BIN, "eps-ros"), "monitor", *OFFLINE[name], "--rerun", path],
                   cwd=os.path.dirname(HERE), check=True, stdout=subprocess.DEVNULL)
    return [path]


def record(system, folder):
    """Run both nodes for ``system``; return their two .rrd files."""
    if system in OFFLINE:
        return record_offline(system, folder)
    params, seconds = RUNS[system]
    files = [os.path.join(folder, f"{system}-{node}.rrd") for node in ("simulator", "monitor")]
    namespace = f"/shots{os.getpid()}"
    procs = []
    for exe, path, extra in (("monitor", files[1], []), ("simulator", files[0], params)):
        args = [os.path.join(BIN, exe), "--ros-args", "-r", f"__ns:={namespace}",
                "-p", "rerun.mode:=save", "-p", f"rerun.path:={path}"]
        procs.append(subprocess.Popen(args + [a for p in extra for a in ("-p", p)],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    time.sleep(seconds)
    for proc in reversed(procs):
        proc.send_signal(signal.SIGINT)
        proc.wait(15)
    return files


def picture(files, out, port=9879):
    """Open ``files`` in a headless viewer; write the whole window to ``out`` when loaded."""
    from rerun.experimental import ViewerClient
    icd = sorted(glob.glob("/usr/share/vulkan/icd.d/lvp_icd*.json"))
    if icd:
        os.environ.setdefault("VK_ICD_FILENAMES", icd[0])
    with ViewerClient.spawn(headless=True, port=port, hide_welcome_screen=True,
                            executable_path=os.path.join(BIN, "rerun")) as viewer:
        for path in files:
            viewer.open(os.path.abspath(path))
        viewer.set_time(play_state="following")
        end = time.monotonic() + 30.0
        while viewer.get_state().loading and time.monotonic() < end:
            time.sleep(0.5)
        time.sleep(3.0)             # the views fetch their chunks after the index arrived
        viewer.save_screenshot(os.path.abspath(out))
        viewer.quit()


def main():
    """Record and picture every chosen system."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--systems", nargs="+", default=[*RUNS, *OFFLINE],
                        choices=[*RUNS, *OFFLINE])
    parser.add_argument("--keep", help="also keep the recordings in this folder")
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or tmp
        os.makedirs(folder, exist_ok=True)
        for system in args.systems:
            out = os.path.join(HERE, "images", f"{system}.png")
            picture(record(system, folder), out)
            print(f"wrote {os.path.relpath(out)}")


if __name__ == "__main__":
    sys.exit(main())

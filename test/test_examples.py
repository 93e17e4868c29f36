"""What a newcomer runs first: ``make run`` (both nodes, one Ctrl-C) and the examples."""

import os
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from recordings import Recording, verify

from eps_ros.host.stamps import sim_time

REPO = Path(__file__).resolve().parents[1]


class Output:
    """A process's merged output, read in the background."""

    def __init__(self, proc):
        self.text = ""
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc):
        for line in proc.stdout:
            self.text += line

    def seen(self, needle, timeout, start=0):
        """Return True once ``needle`` is in the output from ``start``; False after ``timeout``."""
        end = time.monotonic() + timeout
        while needle not in self.text[start:]:
            if time.monotonic() >= end:
                return False
            time.sleep(0.05)
        return True

    def wait_for(self, needle, timeout, start=0):
        assert self.seen(needle, timeout, start), f"no {needle!r} after {timeout} s:\n{self.text}"


def start_example(name, namespace, *args):
    """Start examples/``name`` on ``namespace`` in its own process group; return it, its Output."""
    proc = subprocess.Popen([sys.executable, str(REPO / "examples" / name), *args, "--ros-args",
                             "-r", f"__ns:={namespace}"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    return proc, Output(proc)


def ctrl_c(proc, timeout=10.0):
    """Send SIGINT to the whole process group, as a terminal does; return the exit status."""
    os.killpg(proc.pid, signal.SIGINT)
    return proc.wait(timeout)


def test_make_run_shows_the_reversal_and_one_ctrl_c_stops_both_nodes(probe, tmp_path):
    """In a terminal (a pseudo-terminal here), Ctrl-C is the character the driver turns into
    SIGINT for the foreground process group: exactly what a user's keyboard does."""
    import pty
    venv = Path(sys.prefix)
    assert (venv / ".installed").exists(), "run the suite through `make test` (it builds .venv)"
    namespace = f"/makerun{os.getpid()}"
    pid, fd = pty.fork()
    if pid == 0:                                            # the child: a shell's `make run`
        os.chdir(REPO)
        os.execvp("make", ["make", "--no-print-directory", "run", f"VENV={venv}",
                           f"RECORDINGS={tmp_path}",
                           f"ROS_ARGS=-p real_time_factor:=10.0 -r __ns:={namespace}"])
    text = ""

    def read_until(needle, timeout):
        nonlocal text
        end = time.monotonic() + timeout
        while needle not in text:
            assert time.monotonic() < end, f"no {needle!r} after {timeout} s:\n{text}"
            ready, _, _ = select.select([fd], [], [], 0.1)
            if ready:
                try:
                    text += os.read(fd, 65536).decode(errors="replace")
                except OSError:                             # the terminal closed
                    break
    try:
        read_until("SLSM 0", 60)                            # the analysis comes first
        # on a loaded machine the monitor may find eps/state only after the default start
        # has left the unstable half (10x real time): restart the run once it is tracking
        read_until("revision 0", 60)
        from std_srvs.srv import Trigger
        assert probe.call(Trigger, f"{namespace}/eps/reset").success
        read_until("reversed onto the asymptotically stable half", 60)
        os.write(fd, b"\x03")                               # Ctrl-C
        read_until("open them together with: rerun", 15)
    except BaseException:
        os.killpg(pid, signal.SIGKILL)                      # a failure must not hang the suite
        subprocess.run(["pkill", "-9", "-f", f"__ns:={namespace}"])
        raise
    finally:
        _, status = os.waitpid(pid, 0)
        os.close(fd)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0, text
    assert "eps_monitor exited with status 0; eps_simulator exited with status 0" in text
    assert "Traceback" not in text and "Interrupt" not in text
    left = subprocess.run(["pgrep", "-f", f"__ns:={namespace}"], capture_output=True)
    assert left.returncode == 1, left.stdout                # no node left running
    # the two recordings it names are valid files of one recording, opened by one command
    command = text.split("open them together with: ", 1)[1].splitlines()[0].split()
    files = sorted(tmp_path.glob("suslov-*.rrd"))
    assert command[0] == "rerun" and sorted(map(Path, command[1:])) == files and len(files) == 2
    verify(*files)
    stores = [Recording(f).stores for f in files]
    assert stores[0] == stores[1] and stores[0][0][0] == "eps_ros"


def test_example_listener_prints_energy_and_events(probe, start_simulator, start_monitor):
    # 0.1 sim s between states is plenty for the energies and the monitor's events, and
    # three processes at 500 Hz took a core of the suite's two
    sim = start_simulator(params={"publish_rate": 100.0, "real_time_factor": 10.0})
    mon = start_monitor(namespace=sim.namespace)
    proc, out = start_example("listener.py", sim.namespace)
    try:
        out.wait_for("system suslov (revision 0)", 30)
        # the monitor's events and the listener must have found each other (a loaded
        # machine takes a while) before the run that must be seen starts
        events = sim.topic("eps/events")
        probe.spin_until(lambda: probe.node.count_publishers(events) > 0 and
                         probe.node.count_subscribers(events) > 0, what="eps/events matched")
        # the listener joined at some point of the run: restart it from the default start.
        # The graph shows both ends before DDS has matched them; a run whose first event
        # (unstable_steady, at the restart itself) did not reach the listener is run
        # again: its reversal arrived, so the next one is matched from its start.  So is a
        # run whose reversal did not reach it (once, beside a busy core, the listener got
        # no state and no event for 50 s of wall time, then all of them again)
        from std_srvs.srv import Trigger
        whole = False
        for _ in range(3):
            assert probe.call(Trigger, sim.topic("eps/reset")).success
            after_reset = len(out.text)
            if not out.seen("event reversal", 30, start=after_reset):   # ~3 s here
                continue
            out.wait_for("energy = ", 10, start=after_reset)
            if "event unstable_steady" in out.text[after_reset:]:
                whole = True
                break
        assert whole, f"no whole run in 3 resets:\n{out.text}\nmonitor:\n{mon.log()}"
    finally:
        rc = ctrl_c(proc)
    assert rc == 0, out.text
    energies = [float(line.rsplit("energy = ", 1)[1]) for line in out.text.splitlines()
                if "energy = " in line]
    assert energies and all(abs(e - 1.0) < 1e-9 for e in energies), out.text   # T = 1
    assert "event unstable_steady" in out.text[after_reset:]
    assert "event departure" in out.text[after_reset:]


def hold(probe, watch, monitor):
    """Run examples/hold_unstable.py --hold 60; return the sim times it held from and let go."""
    proc, out = start_example("hold_unstable.py", watch.ns, "--hold", "60")
    try:
        probe.spin_until(lambda: "released at t = " in out.text, timeout=120,
                         what=f"the release ({out.text})")
        assert proc.wait(10) == 0, out.text
    finally:
        if proc.poll() is None:
            ctrl_c(proc)
    start = float(out.text.split("from t = ", 1)[1].split()[0])
    release = float(out.text.split("released at t = ", 1)[1].split()[0])
    assert release - start >= 60.0 - 1e-3         # the release is printed to 1 ms
    watch.wait_monitored(monitor, release)
    return start, release


@pytest.mark.realtime
def test_example_hold_unstable_holds_the_top_then_lets_it_reverse(probe, start_simulator,
                                                                   start_monitor):
    """examples/hold_unstable.py --hold 60 at rtf 10: within 0.01 rad of the unstable half.

    Held, the monitor reports no departure; released, it reports the departure
    and the reversal with the numbers of a free run (eps.reversal_events of the
    default start: 15.13 s from departure to arrival, the axis turned 2.836 rad).
    Realtime: the loop runs through DDS at 10 x real time, and its delay counts.
    """
    from monitor_graph import Watch, events_of, kinetic_angle

    from eps_ros import dynamics as eps
    sim = start_simulator(params={"real_time_factor": 10.0})
    mon = start_monitor(namespace=sim.namespace)
    watch = Watch(probe, sim.namespace)
    watch.wait_tracking(mon)
    doc = watch.description()
    inertia = np.array(doc["inertia"])
    line = doc["steady_motions"][0]
    unstable = -np.array(line["direction"]) if line["stability"][1] == "unstable" else \
        np.array(line["direction"])
    # a stall of this VM (once, on an idle machine, the held top drifted to 0.016 rad) can
    # fall into one hold; one the loop itself causes comes every time: a hold over the bound
    # is run once more (the example pauses and resets the simulator itself; sim time goes
    # on, so each hold is the states between its own start and release)
    for _ in range(2):
        start, release = hold(probe, watch, mon)
        held = [m for m in watch.state.messages() if start - 1e-10 <= sim_time(m) <= release]
        assert len(held) > 500
        angles = [kinetic_angle(m.velocity, unstable, inertia) for m in held]
        if max(angles) < 0.01:
            break
    assert max(angles) < 0.01, max(angles)
    during = [e for e in events_of(watch.events) if start <= e.stamp <= release]
    assert "departure" not in [e.kind for e in during], during
    probe.spin_until(lambda: "reversal" in [e.kind for e in events_of(watch.events)
                                            if e.stamp > release],
                     timeout=60, what=f"the reversal after the release ({mon.log()})")
    after = [e for e in events_of(watch.events) if e.stamp > release]
    assert [e.kind for e in after][:2] == ["departure", "reversal"]
    free = {e.kind: e for e in eps.reversal_events(
        eps.trajectory(eps.catalog_model("suslov"), 25.0))}["reversal"]
    reversal = after[1]
    assert abs(reversal.f("duration") - free.values["duration"]) <= 0.25
    assert abs(reversal.f("axis_turn") - free.values["axis_turn"]) <= 0.05


def test_example_lockstep_damps_the_top_at_the_dampers_rate(start_simulator):
    """examples/lockstep.py: 300 read-command-step rounds; T falls as exp(-2 c t).

    The damper u = -c I omega under the zero-order hold: T_k = T_0 (1 - c dt)^(2k),
    off the continuous law by ~c^2 dt t (test_effort derives both); sim time moved
    by exactly 300 dt, whatever the round trip cost.
    """
    sim = start_simulator(params={"system": "euler_top"})
    proc = subprocess.run([sys.executable, str(REPO / "examples" / "lockstep.py"), "--steps",
                           "300", "--gain", "0.5", "--ros-args", "-r",
                           f"__ns:={sim.namespace}"], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    first, second = proc.stdout.splitlines()
    assert first.startswith("lockstep: 300 steps, 3 sim s (dt 0.01 s per call) in "), first
    t0, t1 = (float(x) for x in second.split("energy ", 1)[1].split(" J;")[0].split(" -> "))
    assert t1 == pytest.approx(t0 * (1.0 - 0.5 * 0.01) ** 600, rel=1e-9)


def test_example_hold_unstable_stopped_with_ctrl_c_under_process_noise_falls_and_reverses(
        probe, start_simulator, start_monitor):
    """noise.process > 0: stopped, the held top is pushed off its unstable rotation.

    Without noise a top held to the last bit would stay (nothing grows below the
    floats' resolution); with a white force of 1e-4 it departs and reverses once
    the command's watchdog (effort.timeout) has run out.  At 2 x real time the loop's
    delay on a loaded machine is far from a departure (0.05 rad; the hold above, at
    10 x, stays within 0.01 rad), so it runs with the parallel part.
    """
    from monitor_graph import Watch, events_of
    sim = start_simulator(params={"real_time_factor": 2.0, "noise.process": 1e-4,
                                  "noise.seed": 5})
    mon = start_monitor(namespace=sim.namespace)
    watch = Watch(probe, sim.namespace)
    watch.wait_tracking(mon)
    proc, out = start_example("hold_unstable.py", watch.ns)
    try:
        out.wait_for("holding suslov on its unstable half-line from t = ", timeout=120)
        start = float(out.text.split("from t = ", 1)[1].split()[0])
        probe.spin_until(lambda: watch.state.messages() and
                         sim_time(watch.state.messages()[-1]) > start + 10.0, timeout=60,
                         what="10 sim seconds of the hold")
        assert ctrl_c(proc) == 0, out.text
        stopped = sim_time(watch.state.messages()[-1])
    finally:
        if proc.poll() is None:
            proc.kill()
    held = [e for e in events_of(watch.events) if start <= e.stamp <= stopped]
    assert "departure" not in [e.kind for e in held], held
    # no loop to keep up with now: the ~30 sim s of the fall and the reversal at 5 x
    assert probe.set_one(sim.node, "real_time_factor", 5.0).successful
    probe.spin_until(lambda: "reversal" in [e.kind for e in events_of(watch.events)
                                            if e.stamp > stopped],
                     timeout=120, what=f"the reversal after Ctrl-C ({mon.log()})")
    after = [e.kind for e in events_of(watch.events) if e.stamp > stopped]
    assert after[:2] == ["departure", "reversal"], after

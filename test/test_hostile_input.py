"""Hostile input, fourth round: commands, custom files, the cluster options and the library.

Each test is at the lowest layer that shows the behaviour: the running system on
``SimulationHost`` in process (the node is a thin map onto it), the library's
functions, ``eps_ros.cli.main`` in process for its one-line refusals and a real
``eps-ros`` process where signals and exit statuses are the point.
"""

import concurrent.futures
import math
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from large_systems import so6_system_file
from test_simulation_host import change, host_of, run_for

from eps_ros import cli
from eps_ros import dynamics as eps
from eps_ros.cluster import WORKERS_PER_CPU, check_workers, greet, max_workers
from eps_ros.dynamics.arguments import MAX_STEPS
from eps_ros.host.parameter_policy import ParameterRefused
from eps_ros.host.repeated_log import MAX_TEXT


# -- 1. a command the state cannot take is refused; a halt's reset drops the command ----
@pytest.mark.parametrize("method,dt,size", [("gauss4", 0.01, 1e12), ("rk4", 0.01, 1e12),
                                            ("gauss4", 0.1, 1e9)])
def test_a_command_the_state_cannot_take_is_refused_and_the_previous_one_stays(method, dt, size):
    host, out, wall = host_of(**{"effort.max": 1e12, "effort.timeout": 0.0,
                                 "integration.method": method, "integration.dt": dt})
    run_for(host, wall, 0.1)
    assert host.effort(["wz"], [0.25])
    run_for(host, wall, 0.1)
    t = host.sim.t
    assert not host.effort(["wx", "wy"], [size, size])
    (text,) = [text for level, text in out.lines if "eps/effort refused" in text]
    assert "the state cannot take this command: the step it acts in fails even in 4096 " \
           f"substeps of dt = {dt!r} s" in text and "the previous command stays" in text, text
    assert host.commands == 1 and host.sim.effort.u == (0.0, 0.0, 0.25)
    assert run_for(host, wall, 0.2) > 0 and host.halted is None and host.sim.t > t
    assert host.sim.applied_effort.u == (0.0, 0.0, 0.25) and host.sim.is_finite()


@pytest.mark.parametrize("method", ["rk4", "gauss4"])
def test_the_check_of_a_command_leaves_no_trace_in_the_trajectory(method):
    """A command checked twice per step (the second on the step after the one computed)."""
    model = eps.catalog_model("euler_top")
    held = eps.trajectory(model, 1.0, effort=lambda t, omega: -0.1 * omega, method=method)
    sim = eps.Simulation(model, method=method)
    for k in range(1, 101):
        sim.command(-0.1 * sim.omega)
        sim.command(-0.1 * sim.omega)
        sim.step()
        np.testing.assert_array_equal(sim.omega, held.omega[k])
    assert sim.steps == 100 and sim.substeps == 0


def test_after_a_halt_reset_drops_the_command_and_restarts():
    # a command the state takes at first, under which omega grows until no substep holds
    # (|omega| ~ 2e5 at t ~ 2 s here): sim time then stands still, so the watchdog cannot help
    host, out, wall = host_of(system="euler_top", **{
        "effort.max": 1e12, "effort.timeout": 0.0, "integration.method": "rk4",
        "integration.dt": 0.1})
    assert host.effort(["wx", "wy"], [1e5, 1e5])
    for _ in range(100):
        if host.halted:
            break
        run_for(host, wall, 0.5)
    assert host.halted and "call eps/reset" in host.halted
    assert host.reset().success, host.halted
    assert host.halted is None and host.sim.effort is None and host.sim.applied_effort is None
    energy = host.sim.energy
    assert run_for(host, wall, 0.5) > 0 and host.sim.energy == pytest.approx(energy, rel=1e-4)


# -- 2. only regular files are read --------------------------------------------------
def special_files(tmp_path):
    """Return [(path, what it is)] of files that are not regular, and the socket to close."""
    fifo = tmp_path / "system.fifo"
    os.mkfifo(fifo)
    # a socket's path must be short (108 bytes): not under pytest's long tmp_path
    place = tempfile.mkdtemp(prefix="eps_sock_")
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(os.path.join(place, "s"))
    return [(str(fifo), "a FIFO (named pipe)"), ("/dev/zero", "a character device"),
            (os.path.join(place, "s"), "a socket"), (str(tmp_path), "a directory")], sock


def test_custom_model_reads_only_regular_files(tmp_path):
    files, sock = special_files(tmp_path)
    with sock:
        for path, kind in files:
            with pytest.raises(eps.ModelError,
                               match=re.escape(f"is {kind}; only a regular file is read")):
                eps.custom_model(path)


def test_custom_file_set_to_a_fifo_is_refused_and_the_system_keeps_running(tmp_path):
    host, out, wall = host_of()
    run_for(host, wall, 0.1)
    files, sock = special_files(tmp_path)
    with sock:
        for path, kind in files:
            with pytest.raises(ParameterRefused, match=re.escape(f"is {kind}; only a regular")):
                change(host, system="custom", custom__file=path)
    assert host.params["system"] == "suslov" and run_for(host, wall, 0.1) > 0


# -- 3. --workers is bounded by the machine ----------------------------------------------
def test_workers_beyond_what_the_machine_holds_are_refused_in_one_line(capsys):
    bound, why = max_workers()
    assert 1 <= bound <= WORKERS_PER_CPU * os.cpu_count()
    check_workers(bound)
    for workers in (bound + 1, 1000, 99999999999):
        assert cli.main(["analyze", "--workers", str(workers)]) == 2
        err = capsys.readouterr().err
        assert err == f"eps-ros: error: --workers {workers} is more than this machine can " \
                      f"hold: at most {bound} ({why})\n"
    assert cli.main(["analyze", "--workers", "-1"]) == 2
    assert "--workers must be >= 0" in capsys.readouterr().err


# -- 4, 5. scheduler addresses: the form, then a Dask greeting within the timeout --------
BAD_ADDRESSES = ["nope", "tcp://", "tcp://127.0.0.1", "http://127.0.0.1:8786", "inproc://x",
                 "ucx://127.0.0.1:1", "tls://127.0.0.1:8786", "tcp://127.0.0.1:0",
                 "tcp://127.0.0.1:65536", "\u00fcber://127.0.0.1:1", "tcp://h\u00f6st:1",
                 "tcp://127.0.0.1:1 ", "tcp://127.0.0.1:1/x"]


@pytest.mark.parametrize("address", BAD_ADDRESSES)
def test_a_bad_scheduler_address_is_refused_in_one_line_for_every_p(address, capsys):
    # suslov (p = 2) is searched here: the address is refused all the same
    assert cli.main(["analyze", "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("eps-ros: error: --scheduler: ") and \
        "is not a Dask scheduler address: expected tcp://HOST:PORT" in err, err
    with pytest.raises(ParameterRefused, match="expected tcp://HOST:PORT"):
        host_of(**{"steady_search.scheduler": address})


@pytest.fixture
def silent_server():
    """A loopback socket that accepts connections and never answers."""
    server = socket.create_server(("127.0.0.1", 0))
    accepted = []

    def accept():
        while True:
            try:
                accepted.append(server.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    server.close()
    for conn in accepted:
        conn.close()


def test_a_socket_that_never_answers_is_not_a_scheduler_after_the_timeout(silent_server):
    with pytest.raises(eps.ModelError, match="accepts connections but did not greet as a Dask "
                                             r"scheduler within 1 s \(it sent nothing, even "
                                             r"to an HTTP request\): not a Dask scheduler"):
        greet(silent_server, timeout=1.0)


@pytest.fixture
def http_server():
    """``python -m http.server`` on loopback: open, and not a Dask scheduler."""
    port = socket.create_server(("127.0.0.1", 0))
    address = port.getsockname()[1]
    port.close()
    proc = subprocess.Popen([sys.executable, "-m", "http.server", "--bind", "127.0.0.1",
                             str(address)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    deadline = time.monotonic() + 60
    while True:
        try:
            socket.create_connection(("127.0.0.1", address), timeout=1).close()
            break
        except OSError:
            assert time.monotonic() < deadline and proc.poll() is None, "no http.server"
            time.sleep(0.05)
    yield f"tcp://127.0.0.1:{address}"
    proc.kill()
    proc.wait()


def test_an_http_server_at_the_address_stops_the_cli_and_the_simulator_start(http_server,
                                                                              capsys):
    def simulator_start():
        with pytest.raises(ParameterRefused, match="steady_search.scheduler: something at .* "
                                                   "an HTTP server"):
            host_of(**{"steady_search.scheduler": http_server})

    # each waits out the 10 s greeting: side by side, not one after the other
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        simulator = pool.submit(simulator_start)
        assert cli.main(["analyze", "--scheduler", http_server]) == 2
        simulator.result()
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--scheduler: something at {http_server} accepts " \
        "connections but did not greet as a Dask scheduler within 10 s (it answered an HTTP " \
        "request with b'HTTP/1.0 " in err and "an HTTP server): not a Dask scheduler" in err, err


# -- 6. the library's front door -----------------------------------------------------
TOP = eps.catalog_model("euler_top")


@pytest.mark.parametrize("call,message", [
    (lambda: eps.trajectory(TOP, 1e300),
     r"duration / dt = 1e\+302 steps; one call takes at most 1e\+09"),
    (lambda: eps.trajectory(TOP, 1e7), r"trajectory would keep 1e\+09 samples"),
    (lambda: eps.trajectory(TOP, 10.0, dt=1e-300), r"one call takes at most 1e\+09"),
    (lambda: eps.trajectory(TOP, 10.0, dt=math.inf), r"dt must be finite and > 0; got inf"),
    (lambda: eps.trajectory(TOP, 10.0, dt=0.0), r"dt must be finite and > 0; got 0.0"),
    (lambda: eps.trajectory(TOP, 1.0, dt=5.0), "not one step fits"),
    (lambda: eps.trajectory(TOP, -1.0), r"duration must be finite and >= 0; got -1.0"),
    (lambda: eps.trajectory(TOP, math.nan), "duration must be finite"),
    (lambda: eps.trajectory(TOP, "10"), "duration must be a number; got '10'"),
    (lambda: eps.trajectory(TOP, 1.0, every=0), r"every must be >= 1; got 0"),
    (lambda: eps.trajectory(TOP, 1.0, every=-5), r"every must be >= 1; got -5"),
    (lambda: eps.trajectory(TOP, 1.0, every=2.5), "every must be a whole number; got 2.5"),
    (lambda: eps.trajectory(TOP, 1.0, every=math.nan), "every must be a whole number"),
    (lambda: eps.trajectory(TOP.system, 1.0), "model must be a Model .* got an EPSSystem"),
    (lambda: eps.trajectory(TOP, 1.0, method=["rk4"]), "unknown integration method"),
    (lambda: eps.trajectory(TOP, 1.0, initial_omega=[1.0, 2.0]), "must have n = 3 values"),
    (lambda: eps.trajectory(TOP, 1.0, effort=[1e13, 0, 0]), r"\|u_i\| <= 1e\+12"),
    (lambda: eps.ensemble(TOP.system, [[1e300, 0, 0]], 1.0), r"initial_omegas\[0\] must have "
                                                             r"every \|value\| <= 1e\+06"),
    (lambda: eps.ensemble(TOP.system, [[math.nan, 0, 0]], 1.0, method="rk4"),
     r"initial_omegas\[0\] must be finite"),
    (lambda: eps.ensemble(TOP.system, [[math.inf, 0, 0]], 1.0), "must be finite"),
    (lambda: eps.ensemble(TOP.system, [[0.1, 0.2, 0.3]], 100.0, method="rk4",
                          effort=[1e12, 1e12, 0]), r"member\(s\) \[0\] of the ensemble left "
                                                   "the floats"),
    (lambda: eps.ensemble(TOP.system, [[0.1, 0.2, 0.3]], -1.0), "duration must be finite and"),
    (lambda: eps.ensemble(TOP.system, [[0.1, 0.2, 0.3]], 1.0, dt=-0.01), "dt must be finite"),
    (lambda: eps.ensemble(TOP.system, [], 1.0), r"shape \(B, n = 3\) with B >= 1"),
    (lambda: eps.ensemble(TOP.system, [[1.0, 2.0]], 1.0), r"got shape \(1, 2\)"),
    (lambda: eps.ensemble(TOP.system, [[[1.0, 2.0, 3.0]]], 1.0), r"got shape \(1, 1, 3\)"),
    (lambda: eps.ensemble(TOP.system, "abc", 1.0), "initial_omegas must be an array"),
    (lambda: eps.ensemble(TOP, [[0.1, 0.2, 0.3]], 1.0), "system must be an EPSSystem"),
    (lambda: eps.reversal_events(eps.trajectory(TOP, 0.1), angle_tolerance=math.nan),
     r"angle_tolerance must be in \(0, 0.5\]; got nan"),
    (lambda: eps.reversal_events(eps.trajectory(TOP, 0.1), angle_tolerance=-1),
     r"angle_tolerance must be in \(0, 0.5\]; got -1"),
    (lambda: eps.reversal_events(eps.trajectory(TOP, 0.1), dwell_time=-1.0),
     r"dwell_time must be in \[0, 3600\]"),
    (lambda: eps.reversal_events(TOP), "trajectory must be a Trajectory"),
    (lambda: eps.steady_motions(TOP), "system must be an EPSSystem"),
    (lambda: eps.steady_motions(TOP.system, seed=-1), r"seed must be in \[0, "),
    (lambda: eps.catalog_model(3), "name must be a system's name"),
    (lambda: eps.catalog_model("suslov", [1, 2]), "parameters must be a dict"),
    (lambda: eps.model_of(TOP), "system must be an EPSSystem"),
    (lambda: eps.custom_model(None), "path must be a str or PathLike"),
])
def test_a_bad_argument_is_a_value_error_that_says_what_is_allowed(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def allowed_steps(duration, dt, every):
    """Return the steps of an allowed grid, or None: the ranges the docstrings give."""
    def finite(x):
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
    if not (finite(duration) and duration >= 0 and finite(dt) and dt > 0 and finite(every)
            and float(every).is_integer() and every >= 1):
        return None
    steps = duration / dt
    if steps > MAX_STEPS or (round(steps) == 0 and duration > 0):
        return None
    return round(steps)


NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-3, 300),
                    st.booleans(), st.text(max_size=2), st.none())


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(duration=NUMBERS, dt=NUMBERS, every=NUMBERS)
def test_any_grid_is_run_or_refused_as_a_value_error_never_another_exception(duration, dt,
                                                                              every):
    """Fuzzed: an allowed grid of at most 300 steps runs to finite values, the rest raise.

    An allowed dt may still be one the state cannot be integrated at (dt = 1000 s): that
    too is a ValueError that says so, never NaN.
    """
    steps = allowed_steps(duration, dt, every)
    if steps is None:
        with pytest.raises(ValueError, match="duration|dt|every"):
            eps.trajectory(TOP, duration, dt=dt, every=every, method="rk4")
    elif steps <= 300:
        try:
            path = eps.trajectory(TOP, duration, dt=dt, every=every, method="rk4")
        except ValueError as exc:
            assert "cannot be integrated at integration.dt" in str(exc) and dt > 0.1, exc
            return
        assert len(path.t) == steps // int(every) + 1 and np.isfinite(path.omega).all()


# -- 7. frames, early Ctrl-C, untrusted text in the log --------------------------------
def test_a_frame_that_is_its_own_child_is_refused():
    with pytest.raises(ParameterRefused, match="frame_id and child_frame_id are both 'odom'"):
        host_of(child_frame_id="odom")
    host, out, wall = host_of()
    with pytest.raises(ParameterRefused, match="both 'base_link'") as refused:
        change(host, frame_id="base_link")
    assert refused.value.name == "frame_id" and host.params["frame_id"] == "odom"
    change(host, frame_id="map", child_frame_id="odom")         # together: two frames


def test_a_command_of_a_thousand_names_is_refused_in_a_short_line():
    host, out, wall = host_of()
    names = [f"joint_{k}_" + "x" * 50 for k in range(1000)]
    assert not host.effort(names, [0.0] * 1000)
    (text,) = [text for level, text in out.lines if "eps/effort refused" in text]
    assert len(text) <= MAX_TEXT + 40 and "(1000 in all)" in text, text


def test_ctrl_c_while_eps_ros_imports_exits_130_without_a_traceback(tmp_path):
    # -X importtime prints a line as each module is imported: SIGINT at the first numpy
    # line lands while the command's modules load (the search of p = 13 would follow)
    path = so6_system_file(tmp_path / "so6.yaml", 13)
    proc = subprocess.Popen(
        [sys.executable, "-X", "importtime", "-m", "eps_ros.cli", "analyze", "--set",
         "system=custom", "--set", f"custom.file={path}"], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for line in proc.stderr:
        if "numpy" in line:
            break
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    err = "\n".join(line for line in err.splitlines() if not line.startswith("import time:"))
    assert proc.returncode == 130 and err.strip() == "eps-ros: interrupted", err

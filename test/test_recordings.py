"""The monitor and the fit on recordings: racquet tosses, phyphox exports, CSV logs, bags.

The tosses are an independent computation (test/tosses.py: Euler's equations with
drag, integrated by scipy's DOP853, a sensor 3 degrees off, gyroscope noise); the
crossings they are checked against are the exact solution's roots of omega_2 = 0.
"""

import csv
import json
import math

import numpy as np
import pytest
from tosses import MOMENTS, cut_short, middle_angle, middle_axis_crossings, reachable, toss

from eps_ros import dynamics as eps
from eps_ros.cli import main
from eps_ros.dynamics.description import describe
from eps_ros.dynamics.identification import fit_inertia
from eps_ros.dynamics.simulation import Simulation
from eps_ros.recordings import RecordingError, open_recording  # noqa: F401
from eps_ros.recordings.watch import watch

RATE = 100.0
SAMPLE = 1.0 / RATE


def racquet(inertia=None):
    """Return the description of the free body with ``inertia`` (default: the principal one)."""
    inertia = np.diag(MOMENTS) if inertia is None else inertia
    model = eps.model_of(eps.EPSSystem(eps.LieAlgebra.so(3), inertia, None, name="racquet"),
                         name="racquet")
    return json.loads(json.dumps(describe(Simulation(model))))


def write_csv(path, t, omega, header=("t", "wx", "wy", "wz")):
    with open(path, "w", newline="", encoding="utf-8") as out:
        writer = csv.writer(out)
        if header:
            writer.writerow(header)
        for ti, w in zip(t, omega):
            writer.writerow([repr(float(ti)), *(repr(float(x)) for x in w)])
    return str(path)


def events_of(path, description, rotation=None):
    return [e for _, e, _ in watch(open_recording(path), description, rotation=rotation)]


def test_every_flip_of_100_noisy_tosses_is_found_within_one_sample_and_none_invented(tmp_path):
    """Tosses about the middle axis: each reported crossing_time is an exact crossing within
    one sample (the sensor frame given, or not), and every crossing after which the motion
    is held by the opposite half within the flight is reported (arrived, or cut short by
    the catch: ``arrived`` false); the defaults, no tuning."""
    rng = np.random.default_rng(2026)
    principal = racquet()
    found = needed = 0
    worst = {"given": 0.0, "unknown": 0.0}
    for k in range(100):
        item = toss(rng, axis=1)
        path = write_csv(tmp_path / f"toss{k}.csv", item.t, item.omega)
        exact = middle_axis_crossings(item)
        must = reachable(item, exact, item.t[-1])
        needed += len(must)
        for frame, description, rotation in (("given", principal, item.sensor.T),
                                             ("unknown", principal, None)):
            events = events_of(path, description, rotation)
            assert {e.kind for e in events} <= {"departure", "flip", "unstable_steady"}, k
            flips = [e.values["crossing_time"] for e in events if e.kind == "flip"]
            errors = [min(abs(c - x) for x in exact) for c in flips]
            worst[frame] = max([worst[frame], *errors])
            assert all(err <= SAMPLE for err in errors), (k, frame, flips, exact)
            assert all(any(abs(c - x) <= SAMPLE for c in flips) for x in must), (k, frame)
            found += len(flips) if frame == "given" else 0
    assert needed >= 100 and found >= needed
    # the sensor frame given (its rotation undone), the crossing is where the exact one is
    # to a tenth of a sample or so: what is left is the noise, 0.03 rad/s over |d omega_2/dt|
    # of 30-120 rad/s^2 at a crossing, up to 1 ms (a tenth of a sample) per sigma
    assert worst["given"] <= 0.15 * SAMPLE


@pytest.mark.parametrize("axis", [0, 2])
def test_tosses_about_the_two_stable_axes_report_nothing(tmp_path, axis):
    rng = np.random.default_rng(axis)
    principal = racquet()
    for k in range(50):
        item = toss(rng, axis=axis)
        path = write_csv(tmp_path / f"toss{k}.csv", item.t, item.omega)
        assert events_of(path, principal) == [], k


def test_an_inertia_given_in_the_sensor_frame_finds_the_principal_axes_itself(tmp_path):
    """The model's inertia written in the sensor's frame (R I R^T): the same crossings as
    the principal inertia with the rotation undone."""
    item = toss(np.random.default_rng(7), axis=1)
    path = write_csv(tmp_path / "toss.csv", item.t, item.omega)
    in_sensor = racquet(item.sensor @ np.diag(MOMENTS) @ item.sensor.T)
    rotated = events_of(path, racquet(), item.sensor.T)
    direct = events_of(path, in_sensor)
    assert [e.kind for e in direct] == [e.kind for e in rotated]
    for a, b in zip(direct, rotated):
        if a.kind == "flip":
            assert abs(a.values["crossing_time"] - b.values["crossing_time"]) <= 1e-6


def runs_of(tosses):
    return [(item.t, item.omega) for item in tosses]


def test_fit_of_20_noisy_tosses_gives_the_principal_ratios_within_1_percent():
    """Ten seeded bodies, 20 tosses each (one sensor 3 degrees off per body): the ratios of
    the fitted principal moments within 1 %, the trace the model's (the scale a free body
    cannot show), and the true entries (sensor frame) within 2 reported standard
    deviations for at least 85 % of them."""
    system = eps.EPSSystem(eps.LieAlgebra.so(3), np.diag(MOMENTS) * 1.3, None)  # scale off
    within, entries = 0, 0
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        first = toss(rng, axis=1)
        tosses = [first] + [toss(rng, axis=1, sensor=first.sensor) for _ in range(19)]
        fit = fit_inertia(system, runs_of(tosses))
        moments = np.linalg.eigvalsh(fit.inertia)
        np.testing.assert_allclose(moments / moments[0], MOMENTS / MOMENTS[0], rtol=0.01)
        assert np.trace(fit.inertia) == pytest.approx(np.trace(system.inertia), rel=1e-12)
        truth = first.sensor @ np.diag(MOMENTS) @ first.sensor.T
        truth *= np.trace(system.inertia) / np.trace(truth)
        upper = np.triu_indices(3)
        z = (np.abs(fit.inertia - truth) / fit.inertia_std)[upper]
        within, entries = within + int(np.sum(z <= 2.0)), entries + len(z)
    assert within >= 0.85 * entries


def test_a_spin_about_one_axis_is_refused_as_not_identifying_the_inertia():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 1.0, SAMPLE)
    omega = np.tile([0.0, 0.0, 10.0], (len(t), 1)) + rng.normal(scale=0.03, size=(len(t), 3))
    system = eps.EPSSystem(eps.LieAlgebra.so(3), np.diag(MOMENTS), None)
    with pytest.raises(eps.ModelError, match="does not identify the inertia.*left free"):
        fit_inertia(system, [(t, omega)])


def test_fit_on_a_constrained_system_projects_the_reaction_out():
    """The Suslov top (constraint w3 = 0): the reaction torque is unknown and projected out.
    From the engine's motion of a top whose inertia the model has 20 % off (the same trace),
    the fit finds the true entries; I33 no motion on w3 = 0 can feel keeps the model's."""
    true = eps.catalog_model("suslov").system
    path = eps.trajectory(eps.model_of(true), 20.0, dt=0.01)
    guess = true.inertia * np.array([[1.2, 0.8, 1.1], [0.8, 0.9, 1.3], [1.1, 1.3, 1.0]])
    guess[2, 2] = true.inertia[2, 2]
    guess[0, 0] += np.trace(true.inertia) - np.trace(guess)
    fit = fit_inertia(eps.EPSSystem(true.algebra, guess, true.constraints), [
        (path.t, path.omega)])
    np.testing.assert_allclose(fit.inertia, true.inertia, rtol=1e-3, atol=1e-4)
    assert fit.inertia_std[2, 2] == 0.0


# -- the readers ------------------------------------------------------------------------
def phyphox_export(folder, parts):
    """Write a phyphox export: ``parts`` are (t, omega) runs; each run after the first
    begins with a START whose experiment time is the previous run's last (a pause)."""
    (folder / "meta").mkdir(parents=True)
    rows, events, offset = [], [("START", 0.0)], 0.0
    for k, (t, omega) in enumerate(parts):
        if k:
            events += [("PAUSE", offset), ("START", offset)]
        for ti, w in zip(t - t[0] + offset, omega):
            rows.append([f"{ti:.9E}", *(f"{x:.9E}" for x in w), f"{np.linalg.norm(w):.9E}"])
        offset = float(t[-1] - t[0] + offset) + SAMPLE
    events.append(("PAUSE", offset))
    with open(folder / "Raw Data.csv", "w", newline="", encoding="utf-8") as out:
        writer = csv.writer(out, quoting=csv.QUOTE_NONNUMERIC)
        writer.writerow(["Time (s)", "Gyroscope x (rad/s)", "Gyroscope y (rad/s)",
                         "Gyroscope z (rad/s)", "Absolute (rad/s)"])
        out.writelines(",".join(row) + "\n" for row in rows)
    with open(folder / "meta" / "time.csv", "w", newline="", encoding="utf-8") as out:
        writer = csv.writer(out, quoting=csv.QUOTE_NONNUMERIC)
        writer.writerow(["event", "experiment time", "system time", "system time text"])
        for name, at in events:
            writer.writerow([name, at, 1.7e9 + at, "2026-12-21 10:00:00.000 UTC+00:00"])
    return folder


def test_a_phyphox_export_with_pauses_is_monitored_part_by_part(tmp_path, capsys):
    """Three tosses with pauses between them: each part is tracked on its own (as three
    CSV files would be), and the CLI prints them as JSON lines on the export's clock."""
    rng = np.random.default_rng(21)
    items = [toss(rng, axis=1) for _ in range(3)]
    for item in items:       # as phyphox writes them: 10 digits
        item.omega = np.vectorize(lambda x: float(f"{x:.9E}"))(item.omega)
    folder = phyphox_export(tmp_path / "racquet", [(i.t, i.omega) for i in items])
    principal = racquet()
    expected, offset = [], 0.0
    for k, item in enumerate(items):
        t = np.vectorize(lambda x: float(f"{x:.9E}"))(item.t + offset)
        path = write_csv(tmp_path / f"part{k}.csv", t, item.omega)
        expected += [(e.kind, e.values.get("crossing_time")) for e in events_of(path, principal)]
        offset += item.t[-1] + SAMPLE
    got = events_of(str(folder), principal)
    assert [e.kind for e in got] == [k for k, _ in expected]
    for e, (_, crossing) in zip(got, expected):
        if crossing is not None:
            assert e.values["crossing_time"] == pytest.approx(crossing, abs=1e-6)
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n")
    assert main(["monitor", str(folder), "--params-file", str(params), "--json"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    # the CLI forecasts too: each part's first state, and each unstable_steady and departure
    assert [x["kind"] for x in lines if x["kind"] != "forecast"] == [k for k, _ in expected]
    assert [float(x["sim_time"]) for x in lines if x["kind"] == "forecast"] == \
        [float(f"{offset:.9E}") for offset in np.cumsum([0.0] + [i.t[-1] + SAMPLE
                                                                  for i in items[:-1]])]
    assert all("forecast_crossing" in x for x in lines if x["kind"] in
               ("forecast", "unstable_steady", "departure"))
    assert all(x["recording"] == str(folder) and x["window"] is None for x in lines)


def test_windows_restrict_a_recording_to_the_flight_and_are_tracked_on_their_own(tmp_path):
    item = toss(np.random.default_rng(4), axis=1)
    path = write_csv(tmp_path / "toss.csv", item.t, item.omega)
    whole = events_of(path, racquet())
    late = [e for w, e, _ in watch(open_recording(path), racquet(), [(0.4, math.inf)])]
    assert late and all(e.t >= 0.4 for e in late)
    # the window's first state starts tracking afresh, on its way from the half on whose
    # side it is: its first turn is from there, not seen departing
    assert late[0].kind == "flip" and late[0].values["departed"] is False
    assert "duration" not in late[0].values and len(late) < len(whole)


def _mid_swing(item, crossing):
    """Return the first time before ``crossing`` the exact motion is 0.7 rad off its half."""
    s = np.linspace(item.t[0], crossing, 4000)
    sign = -math.copysign(1.0, float(item.solution(crossing + 1e-6)[1]))
    away = middle_angle(item, s, sign)
    return float(s[np.argmax(away >= 0.7)])


def test_a_window_begun_mid_swing_or_ended_after_a_crossing_reports_every_crossing_in_it(
        tmp_path):
    """Tosses 0.1-0.3 and 0.3-0.6 rad off the middle axis, each watched in windows that begin
    mid-swing (0.7 rad from the half it is leaving, before the first crossing) and that end
    after a crossing, before the arrival: every crossing inside a window after which the
    motion is held by the opposite half is reported, at the exact crossing within one
    sample; a window's first is ``departed`` false, a cut one ``arrived`` false."""
    rng = np.random.default_rng(48)
    principal = racquet()
    begun = cut = 0
    for k in range(40):
        item = toss(rng, axis=1, off=(0.1, 0.3) if k % 2 else (0.3, 0.6))
        path = write_csv(tmp_path / f"toss{k}.csv", item.t, item.omega)
        exact = middle_axis_crossings(item)
        if not exact:
            continue
        windows = [(_mid_swing(item, exact[0]), math.inf)]
        end = cut_short(item, exact[0])
        if end is not None:
            windows.append((-math.inf, end))
        for a, b in windows:
            events = [e for _, e, _ in watch(open_recording(path), principal, [(a, b)],
                                             rotation=item.sensor.T)]
            flips = [e for e in events if e.kind == "flip"]
            crossings = [e.values["crossing_time"] for e in flips]
            assert all(min(abs(c - x) for x in exact) <= SAMPLE for c in crossings), \
                (k, a, b, crossings, exact)
            must = reachable(item, [c for c in exact if c > a], min(b, item.t[-1]))
            assert all(any(abs(c - x) <= SAMPLE for c in crossings) for x in must), \
                (k, a, b, crossings, must)
            if math.isfinite(a) and must and exact[0] in must:
                assert flips[0].values["departed"] is False, (k, flips[0].values)
                begun += 1
            if math.isfinite(b) and exact[0] in must:
                assert flips[-1].values["arrived"] is False, (k, flips[-1].values)
                assert "duration" not in flips[-1].values
                cut += 1
    assert begun >= 20 and cut >= 10, (begun, cut)


@pytest.mark.parametrize("content, message", [
    ("", "the file is empty"),
    ("t,wx,wy,wz\n", "no rows of numbers"),
    ("t,wx,wy,wz\n0.0,1,2\n", ": 3 columns; 4 expected"),
    ("t,wx,wy,wz\n0.0,1,2,x3\n", "'x3' is not a number"),
    ("t,wx,wy,wz\n0.0,1,2,3\n0.02,1,2,3\n0.01,1,2,3\n", "line 4: time goes back"),
    ("t,wx,wy,wz\n0.0,1,2,nan\n", ": NaN or inf"),
    ("t,wx,wy\n0.0,1,2\n", "2 columns after the time; the system has n = 3"),
    ("t,wx,wy,wz\n0.0,1,2," + "3" * 5000 + "\n", "a cell holds at most 1000 characters"),
])
def test_a_bad_csv_is_refused_in_one_line_with_no_event_reported(tmp_path, capsys, content,
                                                                 message):
    path = tmp_path / "bad.csv"
    # a good toss first: nothing of what was read before the bad row is reported
    item = toss(np.random.default_rng(1), axis=1)
    good = "".join(f"{t!r},{w[0]!r},{w[1]!r},{w[2]!r}\n"
                   for t, w in zip(item.t.tolist(), item.omega.tolist()))
    if content.count("\n") > 1 and "time goes back" not in message and "columns after" \
            not in message:
        head, rest = content.split("\n", 1)
        last = float(item.t[-1])
        rest = "\n".join(",".join([repr(float(r.split(",")[0]) + last + 1), *r.split(",")[1:]])
                         for r in rest.strip().split("\n")) + "\n"
        content = head + "\n" + good + rest
    path.write_text(content)
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n")
    assert main(["monitor", str(path), "--params-file", str(params), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and message in err and str(path) in err


def test_bad_arguments_are_refused_in_one_line(tmp_path, capsys):
    path = write_csv(tmp_path / "toss.csv", [0.0, 0.01], [[1, 2, 3], [1, 2, 3]])
    for argv, message in [
        (["monitor", path], "carries no eps/description; give the system with --params-file"),
        (["monitor", path, "--set", "system=euler_top", "--window", "2:1"], "START < END"),
        (["monitor", path, "--set", "system=euler_top", "--sensor-rotation", "0,0,0,2"],
         "has norm 2; a rotation is a unit quaternion"),
        (["monitor", str(tmp_path / "none.csv"), "--set", "system=euler_top"],
         "no such file or folder"),
        (["monitor", path, "--set", "system=euler_top", "--topic", "/imu"],
         "--topic applies to a bag"),
        (["fit", path], "eps-ros fit needs --params-file"),
        # what a user may type for a rotation that is none: words, a mapping
        (["monitor", path, "--set", "system=euler_top", "--sensor-rotation", "a,b,c,d"],
         "must be a quaternion x, y, z, w (4 finite numbers); got 'a,b,c,d'"),
        (["monitor", path, "--set", "system=euler_top", "--set", "sensor.rotation=abc"],
         "must be a quaternion x, y, z, w (4 finite numbers); got 'abc'"),
        (["monitor", path, "--set", "system=euler_top", "--set", "sensor.rotation={a: 1}"],
         "must be a quaternion x, y, z, w (4 finite numbers); got {'a': 1}"),
        (["fit", path, "--set", "system=euler_top", "--sensor-rotation", "a,b,c,d"],
         "must be a quaternion"),
    ]:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, (argv, err)


# -- bags -------------------------------------------------------------------------------
def _stamp(types, t):
    sec = math.floor(t)
    return types["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((t - sec) * 1e9)))


def _header(types, t, frame=""):
    header = types["std_msgs/msg/Header"]
    if "seq" in header.__dataclass_fields__:      # ROS 1's
        return header(seq=0, stamp=_stamp(types, t), frame_id=frame)
    return header(stamp=_stamp(types, t), frame_id=frame)


def _vector(types, x, y, z):
    return types["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def _quaternion(types, q):
    x, y, z, w = map(float, q)
    return types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)


def odometry(types, t, omega, q):
    """Return the eps/odom message of an SO(3) state: attitude q, body twist omega."""
    pose = types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
        orientation=_quaternion(types, q))
    twist = types["geometry_msgs/msg/Twist"](linear=_vector(types, 0, 0, 0),
                                             angular=_vector(types, *omega))
    return types["nav_msgs/msg/Odometry"](
        header=_header(types, t, "odom"), child_frame_id="base_link",
        pose=types["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=types["geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                              covariance=np.zeros(36)))


def write_bag(path, storage, messages):
    """Write (topic, msgtype, t, message) with rosbags, log time = t."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_KILTED)
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        connections = {}
        for topic, msgtype, t, message in messages(store.types):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[topic], int(round(t * 1e9)),
                         store.serialize_cdr(message, msgtype))
    return str(path)


def stamped(t):
    sec = math.floor(t)
    return sec + 1e-9 * int(round((t - sec) * 1e9))


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_bag_of_a_simulator_run_gives_the_detectors_events_key_by_key(tmp_path, storage):
    """eps/description, eps/state and eps/odom of the Suslov top's reversal, as a simulator
    run records them: the recorded description is the system, the odometry the pose
    (axis_turn), the stamps the clock; the events are those of the detector fed the same."""
    from eps_ros.dynamics import catalog
    from eps_ros.dynamics.description import read_description
    from eps_ros.dynamics.reversal import ReversalDetector
    sim = Simulation(catalog.build({"system": "suslov"}), dt=0.01)
    doc = describe(sim)
    samples = []
    for _ in range(2500):
        samples.append((stamped(sim.t), sim.omega.copy(), tuple(sim.pose.q)))
        sim.step()

    def messages(types):
        yield ("/robot/eps/description", "std_msgs/msg/String", 0.0,
               types["std_msgs/msg/String"](data=json.dumps(doc)))
        for t, omega, q in samples:
            yield ("/robot/eps/state", "sensor_msgs/msg/JointState", t,
                   types["sensor_msgs/msg/JointState"](
                       header=_header(types, t), name=["wx", "wy", "wz"],
                       position=np.zeros(0), velocity=np.asarray(omega, float),
                       effort=np.zeros(3)))
            yield ("/robot/eps/odom", "nav_msgs/msg/Odometry", t + 1e-4,
                   odometry(types, t, omega, q))
    bag = write_bag(tmp_path / "run", storage, messages)
    detector = ReversalDetector(read_description(json.loads(json.dumps(doc))))
    expected = []
    for t, omega, q in samples:
        expected += detector.observe_state(t, omega)
        expected += detector.observe_pose(t, q)
    expected += detector.release()
    got = [e for _, e, _ in watch(open_recording(bag), None)]
    assert [e.kind for e in expected] == ["unstable_steady", "departure", "reversal"]
    assert [(e.kind, e.t, e.values) for e in got] == [(e.kind, e.t, e.values) for e in expected]
    assert "axis_turn" in got[-1].values


def test_an_imu_bag_is_the_same_motion_as_its_csv(tmp_path, capsys):
    """sensor_msgs/Imu (no orientation: covariance[0] = -1) of a toss, read with --topic:
    the events of the CSV of the same samples, key by key, through eps-ros monitor."""
    item = toss(np.random.default_rng(8), axis=1)
    t = np.array([stamped(x) for x in item.t])

    def messages(types):
        for ti, w in zip(t, item.omega):
            cov = np.zeros(9)
            yield ("/imu/data", "sensor_msgs/msg/Imu", ti, types["sensor_msgs/msg/Imu"](
                header=_header(types, ti, "imu"),
                orientation=_quaternion(types, (0, 0, 0, 1)),
                orientation_covariance=np.array([-1.0, *cov[1:]]),
                angular_velocity=_vector(types, *w), angular_velocity_covariance=cov,
                linear_acceleration=_vector(types, 0, 0, 0),
                linear_acceleration_covariance=cov))
    bag = write_bag(tmp_path / "imu", "mcap", messages)
    path = write_csv(tmp_path / "toss.csv", t, item.omega)
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n")
    outputs = []
    for recording, extra in ((bag, ["--topic", "/imu/data"]), (path, [])):
        assert main(["monitor", recording, "--params-file", str(params), "--json", *extra]) == 0
        out = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
        outputs.append([{k: v for k, v in x.items() if k != "recording"} for x in out])
    assert outputs[0] == outputs[1] and any(x["kind"] == "flip" for x in outputs[0])


def test_fit_writes_a_params_file_the_monitor_and_the_simulator_accept(tmp_path, capsys):
    """eps-ros fit on the shipped example data (three simulated tosses, sensor 3 degrees
    off): --output gives the racquet's inertia in the sensor's frame; monitoring with it
    finds the flips; the simulator's parameter checks accept every value in the file."""
    from eps_ros.dynamics import catalog
    from eps_ros.host.parameter_policy import check
    from eps_ros.params_file import load_params_file
    out = tmp_path / "fitted.yaml"
    assert main(["fit", "examples/data/racquet", "--params-file", "config/racquet.yaml",
                 "--output", str(out), "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    moments = np.array(fit["principal_moments"])
    np.testing.assert_allclose(moments / moments[0], MOMENTS / MOMENTS[0], rtol=0.01)
    params = load_params_file(str(out))
    assert params["system"] == "euler_top" and len(params["euler_top.inertia"]) == 9
    # the simulator's checks of each value, and its model (sensor.rotation is the monitor's)
    catalog.build({k: check(k, v) for k, v in params.items() if k in catalog.PARAMETER_BY_NAME})
    assert main(["monitor", "examples/data/racquet", "--params-file", str(out),
                 "--json"]) == 0
    flips = [x for x in map(json.loads, capsys.readouterr().out.splitlines())
             if x["kind"] == "flip"]
    # four arrive; two are cut short by the catch that ends their toss (arrived false): the
    # first toss's third flip crosses 25 ms before its segment ends, the last toss's 0.19 s
    assert [x.get("arrived") for x in flips] == [None, None, "false", None, None, "false"]


def _kinetic_angle_to_nearest(omega, description):
    """The angle of omega to the nearest described steady half-line, written out here."""
    inertia = np.array(description["inertia"])
    best = math.pi
    for motion in description["steady_motions"]:
        d = np.array(motion["direction"])
        for half in (d, -d):
            c = omega @ inertia @ half / math.sqrt((omega @ inertia @ omega) *
                                                  (half @ inertia @ half))
            best = min(best, math.acos(max(-1.0, min(1.0, c))))
    return best


def test_rerun_draws_every_state_and_event_of_each_recording_on_its_clock(tmp_path, capsys):
    """--rerun on two tosses: one file each, on the recording's clock; the angle of every
    state (against the kinetic angle written out here), omega as recorded, the energy,
    a marker per event at its time and angle, and no command, noise or reaction panel."""
    from recordings import Recording, verify
    rng = np.random.default_rng(12)
    items = [toss(rng, axis=1, misalignment_deg=0.0) for _ in range(2)]
    paths = [write_csv(tmp_path / f"toss{k}.csv", item.t, item.omega)
             for k, item in enumerate(items)]
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n")
    out = tmp_path / "tosses.rrd"
    assert main(["monitor", *paths, "--params-file", str(params), "--json",
                 "--rerun", str(out)]) == 0
    printed = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    files = [out, tmp_path / "tosses-2.rrd"]
    verify(*files)
    principal = racquet()
    for item, path, rrd in zip(items, paths, files):
        rec = Recording(rrd)
        assert len(rec.stores) == 1 and rec.blueprints == 1
        ns = [int(round(t * 1e9)) for t in item.t]
        angle = rec.series("/plots/angle")
        assert [t for t, _ in angle] == ns
        expected = [_kinetic_angle_to_nearest(w, principal) for w in item.omega]
        np.testing.assert_allclose([v[0] for _, v in angle], expected, rtol=1e-9, atol=1e-12)
        omega = rec.series("/plots/omega")
        np.testing.assert_array_equal([v for _, v in omega], item.omega)
        energy = [v[0] for _, v in rec.series("/plots/energy")]
        np.testing.assert_allclose(energy, 0.5 * np.einsum("ij,j,ij->i", item.omega, MOMENTS,
                                                           item.omega), rtol=1e-12)
        events = [x for x in printed if x["recording"] == path]
        assert any(x["kind"] == "flip" for x in events)
        for x in events:
            marks = rec.series(f"/plots/angle/{x['kind']}")
            assert (int(round(float(x["sim_time"]) * 1e9)), [float(x["angle"])]) in marks, x
        # each forecast turn at its forecast time, at the model's angle then
        forecast = [x for x in events if math.isfinite(float(x.get("forecast_crossing",
                                                                       "nan")))]
        assert forecast
        turns = rec.series("/plots/angle/forecast_turn")
        for x in forecast:
            assert (int(round(float(x["forecast_crossing"]) * 1e9)),
                    [float(x["forecast_angle"])]) in turns, x
        assert not rec.series("/plots/angle/forecast_low")      # no noise: no interval
        for empty in ("/plots/effort", "/plots/noise", "/plots/reaction"):
            assert not rec.series(empty), empty
        assert len(rec.rows["/phase/trajectory"]) > 0


def test_a_noisy_models_forecast_interval_is_drawn_at_its_ends(tmp_path, capsys):
    """A params file with noise.process: the departures' forecasts are ensembles; --rerun
    draws each forecast turn at its median time and its interval's ends at the 5 % and
    95 % times, at the model's angle."""
    from recordings import Recording
    rng = np.random.default_rng(5)
    item = toss(rng, axis=1, misalignment_deg=0.0)
    path = write_csv(tmp_path / "toss.csv", item.t, item.omega)
    params = tmp_path / "noisy.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n"
                      "    noise:\n      process: 1.0e-5\n")
    out = tmp_path / "toss.rrd"
    assert main(["monitor", path, "--params-file", str(params), "--json", "--members", "19",
                 "--rerun", str(out)]) == 0
    printed = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    noisy = [x for x in printed if "forecast_low" in x and
             math.isfinite(float(x["forecast_high"]))]
    assert noisy and all(x["forecast_members"] == "19" for x in noisy)
    rec = Recording(out)
    for name, key in (("forecast_turn", "forecast_crossing"), ("forecast_low", "forecast_low"),
                      ("forecast_high", "forecast_high")):
        marks = rec.series(f"/plots/angle/{name}")
        for x in noisy:
            assert (int(round(float(x[key]) * 1e9)), [float(x["forecast_angle"])]) in marks, \
                (name, x)
    for x in noisy:
        assert float(x["forecast_low"]) <= float(x["forecast_crossing"]) <= \
            float(x["forecast_high"])


def _imu_messages(item, stamps=None):
    """Return a bag's messages(types) of a toss as sensor_msgs/msg/Imu on /imu (no orientation).

    ``stamps``: the header stamps (default: the sample times, which are the log times).
    """
    stamps = item.t if stamps is None else stamps

    def messages(types):
        unknown = np.zeros(9)
        unknown[0] = -1.0
        for t, stamp, w in zip(item.t, stamps, item.omega):
            yield ("/imu", "sensor_msgs/msg/Imu", stamped(t), types["sensor_msgs/msg/Imu"](
                header=_header(types, stamped(stamp)),
                orientation=_quaternion(types, (0.0, 0.0, 0.0, 1.0)),
                orientation_covariance=unknown, angular_velocity=_vector(types, *w),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=_vector(types, 0.0, 0.0, 0.0),
                linear_acceleration_covariance=np.zeros(9)))
    return messages


def _flips(events):
    return [e["crossing_time"] if isinstance(e, dict) else e.values["crossing_time"]
            for e in events if (e["kind"] if isinstance(e, dict) else e.kind) == "flip"]


def test_a_bag_whose_header_stamps_are_all_zero_is_read_on_its_receive_times(tmp_path, capsys):
    """An IMU driver that leaves every header stamp 0 (an ROV's BNO085 bag, sqlite3): the
    stamps do not advance, so the bag's receive times are the clock, said once on stderr;
    the flips are those of the same samples stamped right.  --time header refuses it in
    one line; no event is ever at one instant."""
    item = toss(np.random.default_rng(11), axis=1)
    principal = racquet()
    zero = write_bag(tmp_path / "zero", "sqlite3", _imu_messages(item, np.zeros(len(item.t))))
    right = write_bag(tmp_path / "right", "sqlite3", _imu_messages(item))
    seen = events_of(right, principal)
    expected = _flips(seen)
    exact = middle_axis_crossings(item)
    assert expected and all(min(abs(c - x) for x in exact) <= SAMPLE for c in expected)
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n")
    assert main(["monitor", zero, "--params-file", str(params), "--json", "--horizon", "0"]) == 0
    out, err = capsys.readouterr()
    lines = [json.loads(x) for x in out.splitlines()]
    assert [float(x) for x in _flips(lines)] == pytest.approx(expected, abs=1e-9)
    # the same events at the same times as the bag stamped right: none at one instant
    assert [(x["kind"], float(x["sim_time"])) for x in lines] == \
        [(e.kind, pytest.approx(e.t, abs=1e-9)) for e in seen] and len(seen) >= 3
    notes = [x for x in err.splitlines() if "do not advance" in x]
    assert len(notes) == 1 and "receive times" in notes[0] and zero in notes[0], err
    assert main(["monitor", zero, "--params-file", str(params), "--time", "header"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--time receive" in err and zero in err, err


def test_old_type_names_ros1_bags_and_topics_without_messages_are_read(tmp_path):
    """A Dashing-era sqlite3 bag whose type is 'sensor_msgs/Imu' (no /msg/), a ROS 1 .bag of
    sensor_msgs/Imu, and a bag that lists two more sensor topics than it has messages on:
    each gives the flips of the same samples in a plain bag (the one topic with messages
    chosen by itself)."""
    from pathlib import Path

    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    item = toss(np.random.default_rng(12), axis=1)
    principal = racquet()
    expected = _flips(events_of(write_bag(tmp_path / "plain", "mcap", _imu_messages(item)),
                                principal))
    assert expected
    # as Dashing wrote them: the short type name, no message definition in the bag
    dashing = write_bag(tmp_path / "dashing", "sqlite3", _imu_messages(item))
    import sqlite3
    with sqlite3.connect(next(Path(dashing).glob("*.db3"))) as db:
        db.execute("UPDATE topics SET type = 'sensor_msgs/Imu'")
        db.execute("DELETE FROM message_definitions")
    metadata = Path(dashing) / "metadata.yaml"
    metadata.write_text(metadata.read_text().replace("sensor_msgs/msg/Imu", "sensor_msgs/Imu"))
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    with Writer1(tmp_path / "old.bag") as out:
        imu = out.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=ros1)
        for _, _, t, message in _imu_messages(item)(ros1.types):
            out.write(imu, int(round(t * 1e9)), ros1.serialize_ros1(message,
                                                                   "sensor_msgs/msg/Imu"))

    def with_empty_topics(types):
        yield ("/odom", "nav_msgs/msg/Odometry", None, None)
        yield ("/twist", "geometry_msgs/msg/TwistStamped", None, None)
        yield from _imu_messages(item)(types)
    store2 = get_typestore(Stores.ROS2_KILTED)
    with Writer(tmp_path / "listed", version=9, storage_plugin=StoragePlugin.MCAP) as out:
        connections = {}
        for topic, msgtype, t, message in with_empty_topics(store2.types):
            if topic not in connections:
                connections[topic] = out.add_connection(topic, msgtype, typestore=store2)
            if message is not None:
                out.write(connections[topic], int(round(t * 1e9)),
                          store2.serialize_cdr(message, msgtype))
    for path in (tmp_path / "dashing", tmp_path / "old.bag", tmp_path / "listed"):
        assert _flips(events_of(str(path), principal)) == pytest.approx(expected, abs=1e-9), path


def test_an_imu_orientation_that_is_no_rotation_is_refused_in_one_line(tmp_path, capsys):
    """Orientations of norm 4 and 0 (a driver's garbage; 0 with a sensor rotation made scipy
    raise): not normalised, refused in one line naming the file and what is allowed."""
    item = toss(np.random.default_rng(13), axis=1)
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n"
                      "    sensor:\n      rotation: [0.0, 0.0, 0.0, 1.0]\n")
    for name, q in (("four", (0.0, 0.0, 0.0, 4.0)), ("zero", (0.0, 0.0, 0.0, 0.0))):
        def messages(types, q=q):
            for topic, msgtype, t, message in _imu_messages(item)(types):
                message.orientation = _quaternion(types, q)
                message.orientation_covariance = np.zeros(9)    # an estimate, it says
                yield topic, msgtype, t, message
        path = write_bag(tmp_path / name, "mcap", messages)
        assert main(["monitor", path, "--params-file", str(params), "--horizon", "0"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and path in err and "unit quaternion" in err, err
        assert f"norm {np.linalg.norm(q):g}" in err and "Traceback" not in err, err


def test_an_mcap_bag_with_service_events_is_read_for_its_sensor_topic(tmp_path):
    """Jazzy's `ros2 bag record --all` keeps service events, whose schema rosbags' own
    high-level reader cannot open (a 19-line dump); the monitor reads the bag's standard
    messages with the distribution's types, so the Imu topic gives the flips of the same
    samples in a plain bag."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    item = toss(np.random.default_rng(14), axis=1)
    principal = racquet()
    expected = _flips(events_of(write_bag(tmp_path / "plain", "mcap", _imu_messages(item)),
                                principal))
    sep = "=" * 80 + "\n"
    event_schema = (
        "service_msgs/ServiceEventInfo info\n"
        "example_interfaces/srv/AddTwoInts_Request[<=1] request\n"
        "example_interfaces/srv/AddTwoInts_Response[<=1] response\n"
        + sep + "MSG: service_msgs/ServiceEventInfo\nuint8 REQUEST_SENT = 0\nuint8 event_type\n"
        "builtin_interfaces/Time stamp\nchar[16] client_gid\nint64 sequence_number\n"
        + sep + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
        + sep + "MSG: example_interfaces/srv/AddTwoInts_Request\nint64 a\nint64 b\n"
        + sep + "MSG: example_interfaces/srv/AddTwoInts_Response\nint64 sum\n")
    store = get_typestore(Stores.ROS2_KILTED)
    path = tmp_path / "with_services"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as out:
        service = out.add_connection("/add_two_ints/_service_event",
                                     "example_interfaces/srv/AddTwoInts_Event",
                                     msgdef=event_schema, rihs01="RIHS01_" + "0" * 64)
        out.write(service, 1, b"\x00\x01\x00\x00" + bytes(60))
        imu = None
        for topic, msgtype, t, message in _imu_messages(item)(store.types):
            imu = imu or out.add_connection(topic, msgtype, typestore=store)
            out.write(imu, int(round(t * 1e9)), store.serialize_cdr(message, msgtype))
    with pytest.raises((KeyError, AnyReaderError)):    # what the monitor met before
        with AnyReader([path], default_typestore=store):
            pass
    assert expected and _flips(events_of(str(path), principal)) == pytest.approx(expected,
                                                                                 abs=1e-9)


def test_fit_refuses_a_planar_or_resting_motion_naming_the_file_and_what_it_lacks(tmp_path,
                                                                                 capsys):
    """A planar odometry's omega (0, 0, w_z) turns no moment but those about z, and a
    wheel at rest turns none: the fit is refused (not the prior passed off as identified,
    with standard deviation 0), in one line naming the recording (or all of them) and the
    entries the motion never shows.  The Suslov top's I33, which no motion within its
    constraint can show, keeps the prior instead (the Suslov fit test above)."""
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n")
    t = np.arange(0.0, 2.0, SAMPLE)
    planar = write_csv(tmp_path / "planar.csv", t,
                       np.column_stack([0 * t, 0 * t, 0.5 + 0.1 * np.sin(3.0 * t)]))
    rest = write_csv(tmp_path / "rest.csv", t, np.zeros((len(t), 3)))
    for paths, which, hidden in (
            ([planar], planar, ["I11", "I12", "I22"]),
            ([rest], rest, ["I11", "I12", "I13", "I22", "I23", "I33"]),
            ([planar, rest], "all 2 recordings", ["I11", "I12", "I22"])):
        assert main(["fit", *paths, "--params-file", str(params)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and which in err and "never show" in err, err
        named = err.split("inertia: ")[1].split(" never")[0].split(", ")
        assert named == hidden, err


def test_a_twist_with_covariance_bag_is_read_as_a_twist(tmp_path):
    """geometry_msgs/TwistWithCovarianceStamped (a GNSS receiver's or a car's velocity) is read
    as its twist: the flips of the same samples sent as TwistStamped."""
    item = toss(np.random.default_rng(15), axis=1)
    principal = racquet()

    def messages(kind):
        def write(types):
            for t, w in zip(item.t, item.omega):
                twist = types["geometry_msgs/msg/Twist"](
                    linear=_vector(types, 0.0, 0.0, 0.0), angular=_vector(types, *w))
                if kind == "geometry_msgs/msg/TwistStamped":
                    message = types[kind](header=_header(types, stamped(t)), twist=twist)
                else:
                    message = types[kind](header=_header(types, stamped(t)), twist=types[
                        "geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                                 covariance=np.zeros(36)))
                yield "/velocity", kind, stamped(t), message
        return write
    flips = [_flips(events_of(write_bag(tmp_path / name.split("/")[-1], "mcap", messages(name)),
                              principal))
             for name in ("geometry_msgs/msg/TwistStamped",
                          "geometry_msgs/msg/TwistWithCovarianceStamped")]
    assert flips[0] and flips[1] == flips[0]


def test_a_sensor_clock_stuck_after_a_good_start_is_refused_in_one_line(tmp_path, capsys):
    """Header stamps that advance for a while, then stand still (a driver's clock stuck): the
    bag is refused in one line that names it and offers --time receive, which reads it."""
    item = toss(np.random.default_rng(16), axis=1)
    stamps = np.minimum(item.t, item.t[20])          # stuck from the 21st message on
    path = write_bag(tmp_path / "stuck", "mcap", _imu_messages(item, stamps))
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n")
    assert main(["monitor", path, "--params-file", str(params), "--horizon", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and path in err and "stand still" in err, err
    assert "--time receive" in err
    assert main(["monitor", path, "--params-file", str(params), "--horizon", "0",
                 "--time", "receive"]) == 0


def test_a_fifo_or_device_as_a_recording_is_refused_before_it_is_opened(tmp_path):
    """A FIFO named x.db3, x.mcap, x.csv or a phyphox export's Raw Data.csv (and /dev/zero)
    would block the reader or never end: each is refused in one line that names it, with
    exit status 2, long before a writer could come."""
    import os
    import subprocess
    import sys
    cases = []
    for name in ("x.db3", "x.mcap", "x.csv"):
        os.mkfifo(tmp_path / name)
        cases.append(str(tmp_path / name))
    export = tmp_path / "export"
    export.mkdir()
    os.mkfifo(export / "Raw Data.csv")
    cases += [str(export), "/dev/zero"]
    cli = "import sys; from eps_ros.cli import main; sys.exit(main(sys.argv[1:]))"
    for path in cases:
        run = subprocess.run([sys.executable, "-c", cli, "monitor", path, "--set",
                              "system=euler_top"], capture_output=True, text=True, timeout=120)
        err = run.stderr.strip()
        assert run.returncode == 2 and len(err.splitlines()) == 1, (path, run.returncode, err)
        assert "regular files only" in err and ("FIFO" in err or "device" in err), err


def test_a_sensor_rotation_written_as_a_yaml_list_is_read(tmp_path, capsys):
    """--sensor-rotation [0,0,0,1] (as YAML writes a list) is the identity: the same events
    as no rotation."""
    item = toss(np.random.default_rng(17), axis=1)
    path = write_csv(tmp_path / "toss.csv", item.t, item.omega)
    inertia = f"euler_top.inertia={[float(x) for x in np.diag(MOMENTS).ravel()]}"
    outputs = []
    for rotation in (["--sensor-rotation", "[0,0,0,1]"], []):
        assert main(["monitor", path, "--set", "system=euler_top", "--set", inertia,
                     *rotation, "--horizon", "0", "--json"]) == 0
        outputs.append([json.loads(x) for x in capsys.readouterr().out.splitlines()])
    assert any(x["kind"] == "flip" for x in outputs[0]) and outputs[0] == outputs[1]


def test_a_phyphox_time_cell_of_2000_characters_is_refused_in_one_line(tmp_path, capsys):
    """meta/time.csv with a 2000-character cell: one line naming the file and the bound."""
    import shutil
    export = tmp_path / "racquet"
    shutil.copytree("examples/data/racquet", export)
    lines = (export / "meta" / "time.csv").read_text().splitlines()
    lines[1] = lines[1].rsplit(",", 1)[0] + ',"' + "x" * 2000 + '"'
    (export / "meta" / "time.csv").write_text("\n".join(lines) + "\n")
    assert main(["monitor", str(export), "--params-file", "config/racquet.yaml",
                 "--horizon", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "time.csv" in err and "1000 characters" in err, err


def test_a_window_that_starts_before_zero_is_taken_as_written(capsys):
    """--window -1:0.5 and --window -inf:inf (argparse would take them for options) are the
    windows --window=-1:0.5 and no window at all give."""
    base = ["monitor", "examples/data/racquet", "--params-file", "config/racquet.yaml",
            "--horizon", "0", "--json"]
    outputs = []
    for window in (["--window", "-1:0.5"], ["--window=-1:0.5"], ["--window", "-inf:inf"], []):
        assert main(base + window) == 0, window
        outputs.append([{k: v for k, v in json.loads(x).items() if k != "window"}
                        for x in capsys.readouterr().out.splitlines()])
    assert outputs[0] == outputs[1] and outputs[2] == outputs[3]
    assert 0 < len(outputs[0]) < len(outputs[3])


def test_one_bad_recording_among_many_loses_none_of_the_others(tmp_path, capsys):
    """A bag whose eps/description is no description, given before a good recording: its one
    error line names it, the good one's events are all printed, and the status is 2."""
    item = toss(np.random.default_rng(18), axis=1)
    good = write_csv(tmp_path / "good.csv", item.t, item.omega)

    def messages(types):
        yield ("/eps/description", "std_msgs/msg/String", 0.0,
               types["std_msgs/msg/String"](data=json.dumps({"schema": "nope"})))
        for t, w in zip(item.t, item.omega):
            yield ("/eps/state", "sensor_msgs/msg/JointState", stamped(t),
                   types["sensor_msgs/msg/JointState"](
                       header=_header(types, stamped(t)), name=["wx", "wy", "wz"],
                       position=np.zeros(0), velocity=np.asarray(w, float),
                       effort=np.zeros(0)))
    bad = write_bag(tmp_path / "bad", "mcap", messages)
    params = tmp_path / "racquet.yaml"
    params.write_text("/**:\n  ros__parameters:\n    system: euler_top\n    euler_top:\n"
                      f"      inertia: {[float(x) for x in np.diag(MOMENTS).ravel()]}\n")
    assert main(["monitor", good, "--params-file", str(params), "--horizon", "0",
                 "--json"]) == 0
    alone = capsys.readouterr().out.splitlines()
    assert any(json.loads(x)["kind"] == "flip" for x in alone)
    assert main(["monitor", bad, good, "--params-file", str(params), "--horizon", "0",
                 "--json"]) == 2
    out, err = capsys.readouterr()
    assert out.splitlines() == alone
    err = err.strip()
    assert len(err.splitlines()) == 1 and bad in err and "schema" in err, err

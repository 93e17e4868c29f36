"""The eps-ros command line, run as a user would (a subprocess, the installed script)."""

import csv
import glob
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXE = shutil.which("eps-ros", path=os.path.dirname(sys.executable)) or "eps-ros"


def run(*args, check=True):
    return subprocess.run([EXE, *args], cwd=ROOT, capture_output=True, text=True, check=check,
                          timeout=120)


SCHEMA = {"system", "n", "p", "labels", "structure_constants", "inertia", "constraints",
          "dissipation", "steady_motions", "index_sum", "euler_characteristic"}


@pytest.mark.parametrize("config", sorted(glob.glob(os.path.join(ROOT, "config", "*.yaml"))))
def test_every_shipped_config_analyzes(config):
    doc = json.loads(run("analyze", "--params-file", config, "--json").stdout)
    assert SCHEMA <= set(doc)
    n, p = doc["n"], doc["p"]
    assert len(doc["labels"]) == n and np.shape(doc["structure_constants"]) == (n, n, n)
    assert np.shape(doc["inertia"]) == (n, n)
    inertia = np.array(doc["inertia"])
    for s in doc["steady_motions"]:
        d = np.array(s["direction"])
        assert len(d) == n and len(s["eigenvalues"]) == p
        assert abs(0.5 * d @ inertia @ d - 1.0) < 1e-12          # energy T = 1
        assert s["unstable"] + s["stable"] <= p
    assert doc["euler_characteristic"] == 1 + (-1) ** (p + 1)


def test_analyze_set_overrides_and_text_output():
    doc = json.loads(run("analyze", "--set", "suslov.constraint=[0.3,0.5,1]", "--json").stdout)
    a = np.array([0.3, 0.5, 1.0])
    inertia = np.array(doc["inertia"])
    d = np.array(doc["steady_motions"][0]["direction"])
    assert np.abs(np.cross(d, np.cross(a, inertia @ a))).max() < 1e-12
    text = run("analyze", "--set", "system=euler_top").stdout
    assert "index sum 2" in text and text.count("SLSM") == 3


def test_analyze_error_is_one_line_and_status_2():
    res = run("analyze", "--set", "suslov.inertia=[1,0,0,0,-1,0,0,0,1]", check=False)
    assert res.returncode == 2
    assert "positive definite" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize("option,value,reason", [
    ("--horizon", "-1", "--horizon must be in [0, 3600]; got -1.0"),
    ("--horizon", "nan", "--horizon must be in [0, 3600]; got nan"),
    ("--horizon", "4000", "--horizon must be in [0, 3600]; got 4000.0"),
    ("--members", "0", "--members must be in [1, 10000]; got 0"),
])
def test_monitors_forecast_options_are_checked_in_one_line(option, value, reason):
    res = run("monitor", "examples/data/racquet", "--params-file", "config/racquet.yaml",
              option, value, check=False)
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.strip() == f"eps-ros: error: {reason}", res.stderr


def test_analyze_and_simulate_take_a_custom_system_file_or_a_params_file_by_content(tmp_path):
    """`eps-ros analyze FILE` as a new user types it: a custom system file is custom.file, a
    params file --params-file (the same JSON either way); neither is one line, status 2."""
    system = "config/systems/free_so4.yaml"
    named = run("analyze", "--set", "system=custom", "--set", f"custom.file={system}", "--json")
    assert run("analyze", system, "--json").stdout == named.stdout
    assert run("analyze", "config/suslov.yaml", "--json").stdout == \
        run("analyze", "--params-file", "config/suslov.yaml", "--json").stdout
    out = tmp_path / "so4.csv"
    run("simulate", system, "--duration", "0.1", "--output", str(out))
    with open(out) as fh:
        assert next(csv.reader(fh))[1:7] == ["w12", "w13", "w14", "w23", "w24", "w34"]
    (tmp_path / "other.yaml").write_text("publish_rate: 100\n")
    for path, says in ((tmp_path / "other.yaml", "(a YAML dict) is neither a params file"),
                       ("README.md", "(not valid YAML) is neither"),
                       (tmp_path / "none.yaml", "no such file")):
        res = run("analyze", str(path), check=False)
        assert res.returncode == 2 and res.stderr.count("\n") == 1 and says in res.stderr, \
            res.stderr


def test_a_reader_that_closes_the_pipe_ends_simulate_quietly():
    """`eps-ros simulate ... | head -1`: no traceback, the status a shell gives a writer
    whose pipe closed (141)."""
    proc = subprocess.Popen([EXE, "simulate", "--duration", "1000", "--output-rate", "0"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline().startswith(b"t,wx")
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 141 and b"Traceback" not in err, err


def test_simulate_csv(tmp_path):
    out = tmp_path / "traj.csv"
    run("simulate", "--params-file", "config/chaplygin_sleigh.yaml", "--duration", "20",
        "--output", str(out))
    rows = list(csv.reader(out.open()))
    assert rows[0] == ["t", "u", "v", "omega", "energy", "x", "y", "yaw"]
    data = np.array(rows[1:], dtype=float)
    assert len(data) == 2001 and abs(data[-1, 0] - 20.0) < 1e-9
    np.testing.assert_allclose(data[:, 4], data[0, 4], rtol=1e-12)     # energy conserved
    assert np.abs(data[:, 2]).max() == 0.0                            # v = 0 exactly
    # the default start is just off the unstable half-line: the sleigh turns around
    assert data[0, 1] * data[-1, 1] < 0


def test_simulate_so3_columns(tmp_path):
    out = tmp_path / "traj.csv"
    run("simulate", "--set", "system=euler_top", "--duration", "2", "--output", str(out))
    rows = list(csv.reader(out.open()))
    assert rows[0][-4:] == ["qx", "qy", "qz", "qw"]
    q = np.array(rows[-1][-4:], dtype=float)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-14


@pytest.mark.parametrize("payload,reason", [(b"name: \xff\n", "not UTF-8"),
                                            (b"[" * 20000 + b"]" * 20000, "nested more than")])
def test_a_hostile_custom_file_is_one_line(tmp_path, payload, reason):
    path = tmp_path / "system.yaml"
    path.write_bytes(payload)
    res = run("analyze", "--set", "system=custom", "--set", f"custom.file={path}", check=False)
    assert res.returncode == 2 and reason in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_a_long_search_shows_its_progress(tmp_path):
    """p = 9 (over the p <= 8 of a quick search): a line before and after on a pipe; a bar
    up to 100 % on a terminal."""
    import fcntl
    import pty
    import struct
    import termios

    from large_systems import so6_system_file
    path = so6_system_file(tmp_path / "so6_p9.yaml", 9, seed=10)
    args = ("analyze", "--set", "system=custom", "--set", f"custom.file={path}")
    piped = run(*args)
    assert piped.stderr.splitlines() == [
        "so6_p9: p = 9, tracking 256 paths for its steady motions",
        piped.stderr.splitlines()[1]]
    assert piped.stderr.splitlines()[1].startswith("so6_p9: ")
    lines = int(piped.stderr.splitlines()[1].split()[1])
    assert piped.stdout.count("SLSM ") == lines > 0
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc = subprocess.Popen([EXE, *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=follower)
    os.close(follower)
    shown = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:        # the terminal closed with the process
            break
        if not chunk:
            break
        shown += chunk
    assert proc.wait(timeout=120) == 0
    os.close(leader)
    text = shown.decode(errors="replace")
    assert "steady motions (256 paths):" in text and "100%" in text, text

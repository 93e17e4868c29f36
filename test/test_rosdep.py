"""The shipped rosdep source file, resolved by rosdep itself (PyPI ``rosdep``).

rosdep reads its sources from ROSDEP_SOURCE_PATH and the distribution from
ROSDISTRO_INDEX_URL; both point into the test's own folder (no network: a
rosdistro index with one distribution, kilted, and no packages), so what is
checked is exactly what the shipped file says.
"""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SOURCE = REPO / "rosdep" / "eps_ros.yaml"
ROSDEP = str(Path(sys.executable).with_name("rosdep"))
#: What each key must resolve to: (installer, packages) on the platforms ROS 2 kilted targets.
EXPECTED = {
    ("python3-threadpoolctl", "ubuntu:noble"): ("apt", ["python3-threadpoolctl"]),
    ("python3-threadpoolctl", "debian:bookworm"): ("apt", ["python3-threadpoolctl"]),
    ("python3-rerun-sdk-pip", "ubuntu:noble"): ("pip", ["rerun-sdk"]),
    ("python3-rerun-sdk-pip", "debian:bookworm"): ("pip", ["rerun-sdk"]),
    ("python3-rosbags-pip", "ubuntu:noble"): ("pip", ["rosbags"]),
    ("python3-rosbags-pip", "debian:bookworm"): ("pip", ["rosbags"]),
}


@pytest.fixture(scope="module")
def rosdep_env(tmp_path_factory):
    """Return the environment of a rosdep that knows the shipped file and nothing else."""
    root = tmp_path_factory.mktemp("rosdep")
    (root / "sources").mkdir()
    (root / "sources" / "50-eps-ros.list").write_text(f"yaml {SOURCE.as_uri()}\n")
    (root / "kilted").mkdir()
    (root / "kilted" / "distribution.yaml").write_text(
        "%YAML 1.1\n---\nrelease_platforms:\n  ubuntu: [noble]\nrepositories: {}\n"
        "type: distribution\nversion: 2\n")
    (root / "index-v4.yaml").write_text(
        "%YAML 1.1\n---\ndistributions:\n  kilted:\n    distribution: "
        "[kilted/distribution.yaml]\n    distribution_status: active\n"
        "    distribution_type: ros2\n    python_version: 3\ntype: index\nversion: 4\n")
    env = dict(os.environ, ROSDEP_SOURCE_PATH=str(root / "sources"), ROS_HOME=str(root / "home"),
               ROSDISTRO_INDEX_URL=(root / "index-v4.yaml").as_uri(), ROS_DISTRO="kilted",
               ROS_PYTHON_VERSION="3")
    done = subprocess.run([ROSDEP, "update", "--rosdistro", "kilted"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"Hit {SOURCE.as_uri()}" in done.stdout
    return env


def test_every_key_the_file_defines_resolves(rosdep_env):
    keys = yaml.safe_load(SOURCE.read_text())
    assert set(keys) == {key for key, _ in EXPECTED}
    for (key, os_name), (installer, packages) in EXPECTED.items():
        done = subprocess.run([ROSDEP, "resolve", key, f"--os={os_name}",
                               "--rosdistro=kilted"], env=rosdep_env, capture_output=True,
                              text=True, timeout=60)
        assert done.returncode == 0, done.stdout + done.stderr
        assert done.stdout.split() == [f"#{installer}", *packages], (key, os_name, done.stdout)


def test_the_file_defines_keys_package_xml_uses():
    """No stray key: each one the file defines is a dependency of the package."""
    depends = {e.text for e in ET.parse(REPO / "package.xml").getroot()
               if e.tag.endswith("depend")}
    assert set(yaml.safe_load(SOURCE.read_text())) <= depends


def test_a_key_the_file_does_not_define_is_not_found(rosdep_env):
    """The check has teeth: rosdep without rosdistro's own files knows no other key."""
    done = subprocess.run([ROSDEP, "resolve", "python3-numpy", "--os=ubuntu:noble",
                           "--rosdistro=kilted"], env=rosdep_env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode != 0 and "python3-numpy" in done.stdout + done.stderr

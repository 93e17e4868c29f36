"""The `ros2 run` / `ros2 launch` contract of the colcon-built package.

There is no ros2 CLI or launch_ros wheel here, so the launch file is checked the
way ros2 launch would read it: its executables must exist in the install space,
its parameter files must exist for every system and hold only declared names, and
the command it describes must start a node with those parameter values.
"""

import ast
import json
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml
from ros_graph import LATCHED
from std_msgs.msg import String

from eps_ros.dynamics.catalog import SYSTEMS
from eps_ros.host.parameter_policy import BY_NAME, MONITOR_PARAMETERS, SIMULATOR_PARAMETERS, check
from eps_ros.params_file import load_params_file

REPO = Path(__file__).resolve().parents[1]
DECLARED = {"simulator": {p.name for p in SIMULATOR_PARAMETERS},
            "monitor": {p.name for p in MONITOR_PARAMETERS}}


@pytest.fixture(scope="module")
def share(ros_install):
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory("eps_ros"))


def test_install_space_has_executables_configs_and_launch(ros_install, share, simulator_exe,
                                                          monitor_exe):
    assert Path(simulator_exe).parent == ros_install / "lib" / "eps_ros"
    assert Path(monitor_exe).parent == ros_install / "lib" / "eps_ros"
    assert (share / "package.xml").is_file()
    for system in SYSTEMS:
        assert (share / "config" / f"{system}.yaml").is_file(), system
    assert (share / "config" / "systems" / "heisenberg_sleigh.yaml").is_file()
    assert (share / "launch" / "eps.launch.xml").is_file()


def substitute(text, share, args):
    text = text.replace("$(find-pkg-share eps_ros)", str(share))
    return re.sub(r"\$\(var (\w+)\)", lambda m: str(args[m.group(1)]), text)


def launch_nodes(share):
    root = ET.parse(share / "launch" / "eps.launch.xml").getroot()
    args = {a.get("name"): a.get("default") for a in root.iter("arg")}
    return root, args, list(root.iter("node"))


def test_launch_file_matches_installed_executables_and_parameters(ros_install, share):
    root, args, nodes = launch_nodes(share)
    assert args["system"] in SYSTEMS
    assert [n.get("exec") for n in nodes] == ["simulator", "monitor"]
    # the monitor can be left out: <node if="$(var monitor)">, default true
    assert nodes[1].get("if") == "$(var monitor)" and args["monitor"] == "true"
    for system in SYSTEMS:
        for node in nodes:
            assert node.get("pkg") == "eps_ros"
            assert (ros_install / "lib" / "eps_ros" / node.get("exec")).is_file()
            for param in node.iter("param"):
                if param.get("from"):
                    path = Path(substitute(param.get("from"), share, {**args,
                                                                     "system": system}))
                    assert path.is_file(), path
                    names = load_params_file(path)
                    declared = DECLARED[node.get("exec")]
                    assert set(names) <= declared, set(names) - declared
                else:
                    assert param.get("name") in DECLARED[node.get("exec")], param.get("name")
                    # what the node makes of the value as ros2 launch passes it (YAML)
                    value = check(param.get("name"),
                                  yaml.safe_load(substitute(param.get("value"), share, args)))
                    assert isinstance(value, type(BY_NAME[param.get("name")].default))


def launch_command(node, share, args):
    """Return (params file, overrides) of one launch <node>, substituted as ros2 launch would."""
    params_file = None
    overrides = {}
    for param in node.iter("param"):
        if param.get("from"):
            params_file = substitute(param.get("from"), share, args)
        else:
            overrides[param.get("name")] = yaml.safe_load(substitute(param.get("value"),
                                                                     share, args))
    return params_file, overrides


def test_launch_file_command_starts_the_nodes_with_their_parameters(
        probe, start_simulator, start_monitor, share):
    root, args, (sim_node, mon_node) = launch_nodes(share)
    args = {**args, "system": "euler_top", "publish_rate": "250.0", "angle_tolerance": "0.08"}
    params_file, overrides = launch_command(sim_node, share, args)
    sim = start_simulator(params_file=params_file, params=overrides)
    params_file, overrides = launch_command(mon_node, share, args)
    mon = start_monitor(namespace=sim.namespace, params_file=params_file, params=overrides)
    inbox = probe.listen(String, sim.topic("eps/description"), LATCHED)
    probe.spin_until(lambda: len(inbox) > 0, timeout=30, what="eps/description")
    assert json.loads(inbox.last().data)["system"] == "euler_top"
    assert probe.get(sim.node, "publish_rate", "real_time_factor", "system") == \
        [250.0, 1.0, "euler_top"]
    assert probe.get(mon.node, "angle_tolerance", "dwell_time") == [0.08, 0.0]


#: rosdep keys of the Python packages eps_ros imports (module name -> key)
PYTHON_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
               "threadpoolctl": "python3-threadpoolctl", "tqdm": "python3-tqdm",
               "rerun": "python3-rerun-sdk-pip", "rosbags": "python3-rosbags-pip"}
#: imported only by the extras 'figures' (make figures), 'fast' (compiled ensembles) and
#: 'cluster' (the steady-motion search on Dask: --workers, steady_search.scheduler)
OPTIONAL = {"matplotlib", "numba", "dask", "distributed"}


def test_package_xml_names_every_package_the_code_imports():
    package = ET.parse(REPO / "package.xml").getroot()
    depends = {e.text for e in package.iter("exec_depend")}
    imported = set()
    for path in (REPO / "eps_ros").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                imported |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                imported.add(node.module.split(".")[0])
    third_party = imported - set(sys.stdlib_module_names) - {"eps_ros"} - OPTIONAL
    missing = [name for name in sorted(third_party)
               if PYTHON_KEYS.get(name, name) not in depends]
    assert not missing, f"imported but not an exec_depend of package.xml: {missing}"

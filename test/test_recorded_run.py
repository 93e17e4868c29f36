"""A live simulator run recorded as a rosbag2 bag and monitored offline: the events are
those the live monitor published, key by key (both storage formats)."""

from __future__ import annotations

import json
import time

from monitor_graph import STREAM, Watch, events_of
from nav_msgs.msg import Odometry
from ros_graph import LATCHED
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from eps_ros.cli import main

RATE, RTF = 250.0, 10.0


class Recorder:
    """The probe's raw subscriptions to a namespace's eps/ topics, as ``ros2 bag record``
    keeps them: the serialized message and its arrival time."""

    TOPICS = {"eps/state": (JointState, "sensor_msgs/msg/JointState", STREAM),
              "eps/odom": (Odometry, "nav_msgs/msg/Odometry", STREAM),
              "eps/description": (String, "std_msgs/msg/String", LATCHED)}

    def __init__(self, probe, namespace):
        self.namespace, self.messages = namespace, []
        self._subs = [probe.node.create_subscription(
            cls, f"{namespace}/{topic}", self._keep(topic), qos, raw=True)
            for topic, (cls, _, qos) in self.TOPICS.items()]

    def _keep(self, topic):
        def keep(data):
            self.messages.append((time.monotonic_ns(), topic, bytes(data)))
        return keep

    def write(self, path, storage):
        """Write what arrived as a bag (log time = arrival); return its path."""
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
        store = get_typestore(Stores.ROS2_KILTED)
        plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
        with Writer(path, version=9, storage_plugin=plugin) as writer:
            connections = {topic: writer.add_connection(f"{self.namespace}/{topic}", msgtype,
                                                        typestore=store)
                           for topic, (_, msgtype, _) in self.TOPICS.items()}
            for ns, topic, data in self.messages:
                writer.write(connections[topic], ns, data)
        return str(path)


def test_a_recorded_simulator_run_gives_the_live_monitors_events(
        tmp_path, probe, start_simulator, start_monitor, capsys):
    """The Suslov top from its default start, recorded while the live monitor watches it:
    `eps-ros monitor` on the bag (sqlite3 and MCAP) prints the events of eps/events, every
    key and value, up to the last state the live monitor reported tracking."""
    sim = start_simulator(params={"publish_rate": RATE, "real_time_factor": RTF})
    recorder = Recorder(probe, sim.namespace)
    mon = start_monitor(namespace=sim.namespace)
    watch = Watch(probe, sim.namespace, state=False)
    # the monitor and the recorder may join at different states: the run that counts is
    # the one restarted once both listen (a new trajectory, which restarts tracking)
    watch.wait_tracking(mon)
    probe.spin_until(lambda: any(topic == "eps/state" for _, topic, _ in recorder.messages),
                     what="the recorder's first state")
    before = watch.description()["revision"]
    omega = [float(x) for x in watch.description()["initial_omega"]]
    assert probe.set_one(sim.node, "initial.omega", omega).successful
    revision = probe.description_after(sim.namespace, before, {"initial.omega": omega},
                                       why=sim.log())["revision"]
    watch.wait_events(["unstable_steady", "departure", "reversal"], revision, monitor=mon)
    status = watch.wait_monitored(mon, events_of(watch.events, revision)[-1].stamp + 2.0)
    seen = float(status["sim_time"])
    live = [e.values for e in events_of(watch.events, revision) if e.stamp <= seen]
    for storage in ("sqlite3", "mcap"):
        bag = recorder.write(tmp_path / storage, storage)
        assert main(["monitor", bag, "--json"]) == 0
        offline = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
        offline = [{k: v for k, v in x.items() if k not in ("recording", "window")}
                   for x in offline if int(x["revision"]) == revision and
                   float(x["sim_time"]) <= seen]
        assert offline == live, storage
    assert [v["kind"] for v in live][:3] == ["unstable_steady", "departure", "reversal"]
    assert "axis_turn" in live[2]


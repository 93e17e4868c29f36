"""Test harness: the simulator as a real subprocess, an rclpy probe node in this process.

Nothing of ROS is mocked.  Every node runs under its own namespace on this test
run's own ROS_DOMAIN_ID (set in conftest.py), with discovery kept on localhost.
"""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import time

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import String

from eps_ros.nodes.graph import LATCHED  # noqa: F401 (the tests' one latched profile)

_names = itertools.count()

#: Wall seconds a node may take to end on a signal and still count as "at once": over
#: 10x the ~0.3 s it takes here, so that a loaded machine never fails it, while a node
#: that ignores the signal (and would be killed after ``stop``'s timeout) always does.
PROMPT_EXIT = 10.0


class NodeProcess:
    """An installed executable (``lib/eps_ros/<exe>``) started with ROS arguments; output logged."""

    node_name = "node"

    def __init__(self, exe, log_dir, params=None, params_file=None, namespace=None,
                 cwd=None, env=None, preexec_fn=None):
        self.namespace = namespace or f"/t{os.getpid()}_{next(_names)}"
        args = [exe, "--ros-args", "-r", f"__ns:={self.namespace}"]
        if params_file:
            args += ["--params-file", str(params_file)]
        for name, value in (params or {}).items():
            args += ["-p", f"{name}:={_ros_arg(value)}"]
        self.log_path = os.path.join(
            log_dir, f"{self.namespace.strip('/')}-{self.node_name}-{next(_names)}.log")
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                     cwd=cwd, env=env or dict(os.environ),
                                     preexec_fn=preexec_fn)

    def topic(self, name):
        """Return the absolute name of a relative topic or service."""
        return f"{self.namespace}/{name}"

    @property
    def node(self):
        """Return the fully qualified node name."""
        return f"{self.namespace}/{self.node_name}"

    @property
    def status_name(self):
        """Return the node's name in /diagnostics statuses (no leading '/')."""
        return self.node.lstrip("/")

    def statuses(self, inbox):
        """Return (status, {key: value}) of each of its statuses in a /diagnostics inbox."""
        return [(status, {kv.key: kv.value for kv in status.values})
                for msg in inbox.messages() for status in msg.status
                if status.name.startswith(self.status_name + ":")]

    def log(self):
        """Return what the node printed so far."""
        if not self._log.closed:
            self._log.flush()
        with open(self.log_path) as fh:
            return fh.read()

    def stop(self, sig=signal.SIGINT, timeout=30.0):
        """Send ``sig``; return (exit status, seconds to exit).

        A node ends in well under a second; :data:`PROMPT_EXIT` is the bound the tests
        hold it to (blocked means it would not end at all, or only when killed).
        """
        if self.proc.poll() is not None:
            return self.proc.returncode, 0.0
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        self._log.close()
        return rc, time.monotonic() - t0


class SimulatorProcess(NodeProcess):
    """The ``eps_simulator`` node."""

    node_name = "eps_simulator"

    def description(self, probe, revision=0):
        """Return its latched eps/description once the revision is >= ``revision``."""
        return probe.description(self.namespace, revision, why=f"({self.log()})")


class MonitorProcess(NodeProcess):
    """The ``eps_monitor`` node."""

    node_name = "eps_monitor"


def _ros_arg(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_ros_arg(v) for v in value) + "]"
    return str(value)


class Probe:
    """An rclpy node in the test process that listens, calls services and sets parameters."""

    def __init__(self):
        self.node = rclpy.create_node(f"probe_{os.getpid()}_{next(_names)}")
        self._clients = {}
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def close(self):
        """Destroy the probe node."""
        self.executor.remove_node(self.node)
        self.node.destroy_node()

    def listen(self, msg_type, topic, qos=10):
        """Return an Inbox that fills while the probe spins."""
        return Inbox(self.node, msg_type, topic, qos)

    def spin(self, seconds):
        """Spin for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def spin_until(self, condition, timeout=15.0, what="condition"):
        """Spin until ``condition()`` is true; fail after ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, srv_type, name, request=None, timeout=15.0):
        """Call a service and return its response.

        Clients are kept: a new client's response reader may not be matched yet when
        the server answers (rmw: "failed to send response (timeout)"), so a new one
        waits a moment after the service is ready, once.
        """
        client = self._clients.get((srv_type, name))
        if client is None:
            client = self.node.create_client(srv_type, name)
            self.spin_until(client.service_is_ready, timeout, f"service {name}")
            # service_is_ready sees the server's request reader; whether the server's
            # response writer has matched our reader is not observable from here, and
            # every service of the simulator changes its state, so a probe call that could
            # be lost cannot be sent instead: the one remaining fixed wait of the suite
            self.spin(0.3)
            self._clients[(srv_type, name)] = client
        future = client.call_async(request if request is not None else srv_type.Request())
        self.spin_until(future.done, timeout, f"response of {name}")
        return future.result()

    def description(self, namespace, revision=0, why=""):
        """Return the latched eps/description of ``namespace`` once its revision >= ``revision``."""
        inbox = self.listen(String, f"{namespace}/eps/description", LATCHED)
        self.spin_until(lambda: any(json.loads(m.data)["revision"] >= revision
                                    for m in inbox.messages()), timeout=30,
                        what=f"eps/description revision {revision} {why}")
        doc = json.loads(inbox.last().data)
        inbox.close()
        return doc

    def description_after(self, namespace, before, values, why=""):
        """Return the first eps/description after revision ``before`` that carries ``values``.

        A change is described when it takes effect (a switch may wait for its
        steady motions): the document wanted is the first newer revision whose
        parameters include every value set and whose running system is the one
        they name.
        """
        inbox = self.listen(String, f"{namespace}/eps/description", LATCHED)
        found = []

        def carried(doc):
            params = doc.get("parameters", {})
            return doc["revision"] > before and doc["system"] == params.get("system") and \
                all(params.get(k) == v for k, v in values.items())

        def arrived():
            found.extend(d for d in (json.loads(m.data) for m in inbox.messages())
                         if carried(d))
            inbox.clear()
            return bool(found)

        self.spin_until(arrived, timeout=30,
                        what=f"eps/description after revision {before} with {values} {why}")
        inbox.close()
        return found[0]

    def set_parameters(self, node, values):
        """Set parameters (a dict) one by one through ``node``/set_parameters; return results."""
        request = SetParameters.Request()
        request.parameters = [ParameterMsg(name=k, value=Parameter(k, value=v)
                                           .get_parameter_value()) for k, v in values.items()]
        return self.call(SetParameters, f"{node}/set_parameters", request).results

    def set_one(self, node, name, value):
        """Set one parameter; return its SetParametersResult."""
        return self.set_parameters(node, {name: value})[0]

    def get(self, node, *names):
        """Return the values of parameters as python objects."""
        request = GetParameters.Request(names=list(names))
        values = self.call(GetParameters, f"{node}/get_parameters", request).values
        return [Parameter.from_parameter_msg(ParameterMsg(name=n, value=v)).value
                for n, v in zip(names, values, strict=True)]


class Inbox:
    """Messages received on one subscription, as (arrival monotonic time, message)."""

    def __init__(self, node, msg_type, topic, qos):
        self.items = []
        self._node = node
        self._sub = node.create_subscription(msg_type, topic, self._receive, qos)

    def _receive(self, msg):
        self.items.append((time.monotonic(), msg))

    def __len__(self):
        return len(self.items)

    def messages(self):
        """Return the messages only."""
        return [m for _, m in self.items]

    def last(self):
        """Return the newest message."""
        return self.items[-1][1]

    def clear(self):
        """Forget what arrived so far."""
        self.items.clear()

    def close(self):
        """Destroy the subscription."""
        self._node.destroy_subscription(self._sub)

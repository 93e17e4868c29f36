"""Two "hosts" on one machine: network namespaces joined by a veth pair (root only).

Each namespace has its own loopback and one end of the pair (10.<k>.0.1 and
.2/24) with a multicast route, so DDS discovery with
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET finds the other side and nothing else: the
traffic never leaves the pair.  Partitions and slow links are tc token
buckets.  ``close`` kills every process left in either
namespace and deletes both (the veth pair goes with them).
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

PREFIX = f"epsns{os.getpid()}x"
_count = itertools.count()
PROBE = str(Path(__file__).with_name("netns_probe.py"))


def ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


def leftover_namespaces():
    """Return the namespaces of this test run that still exist."""
    return [n.split()[0] for n in ip("netns", "list").stdout.splitlines()
            if n.startswith(PREFIX)]


def unavailable():
    """Return why network namespaces cannot be made here, or None."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    missing = [tool for tool in ("ip", "tc") if shutil.which(tool) is None]
    if missing:
        return f"{' and '.join(missing)} (iproute2) not installed"
    probe = f"{PREFIX}probe"
    made = ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"ip netns add failed: {made.stderr.strip()}"
    ip("netns", "del", probe)
    return None


def require():
    """Skip without root (no network namespaces); as root, fail when they cannot be made.

    As root (CI; `make test` installs iproute2) anything else that stops them is a
    failure of this machine, not a reason to skip.
    """
    import pytest
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root")
    why = unavailable()
    assert why is None, f"two hosts cannot be made here: {why}"


class Hosts:
    """Namespaces ``a`` and ``b`` and the link between them."""

    def __init__(self):
        k = next(_count)
        self.names = {"a": f"{PREFIX}{k}a", "b": f"{PREFIX}{k}b"}
        self.links = {"a": f"ev{os.getpid() % 10000}{k}a", "b": f"ev{os.getpid() % 10000}{k}b"}
        self.procs = []
        subnet = self.subnet = 10 + k % 200
        for host in "ab":
            ip("netns", "add", self.names[host])
        ip("link", "add", self.links["a"], "type", "veth", "peer", "name", self.links["b"])
        for n, host in enumerate("ab", start=1):
            ns, dev = self.names[host], self.links[host]
            ip("link", "set", dev, "netns", ns)
            ip("-n", ns, "addr", "add", f"10.{subnet}.0.{n}/24", "dev", dev)
            ip("-n", ns, "link", "set", "lo", "up")
            ip("-n", ns, "link", "set", dev, "multicast", "on")
            ip("-n", ns, "link", "set", dev, "up")
            ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)

    def address(self, host):
        """Return the address of ``host``'s end of the pair (10.<k>.0.1 for a, .2 for b)."""
        return f"10.{self.subnet}.0.{1 if host == 'a' else 2}"

    def env(self):
        """The environment of a process on either host: discovery over the pair only."""
        return {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}

    def start(self, host, args, log_path):
        """Start ``args`` inside ``host``; its output goes to ``log_path``."""
        log = open(log_path, "w")
        proc = subprocess.Popen(["ip", "netns", "exec", self.names[host], *map(str, args)],
                                stdout=log, stderr=subprocess.STDOUT, env=self.env())
        proc.log_path = log_path
        self.procs.append(proc)
        return proc

    def link(self, up):
        """Cut the link (a partition) or restore it (heal).

        Cut = a token bucket on both ends whose bucket holds no packet, so every
        packet is dropped while both interfaces stay up and running, as when a
        cable is cut further along the path.  (Taking a veth end down instead
        hides the interface from a DDS participant created meanwhile, which then
        never uses it: measured, a simulator restarted during such a partition
        was never found after the heal.)
        """
        for host in "ab":
            tc = ["ip", "netns", "exec", self.names[host], "tc", "qdisc"]
            if up:
                subprocess.run([*tc, "del", "dev", self.links[host], "root"],
                               capture_output=True)
            else:
                subprocess.run([*tc, "replace", "dev", self.links[host], "root", "tbf", "rate",
                                "8bit", "burst", "64", "limit", "64"],
                               check=True, capture_output=True)

    def limit(self, rate):
        """Limit what host a sends to ``rate`` (tc syntax, e.g. 2mbit) with a token bucket."""
        subprocess.run(["ip", "netns", "exec", self.names["a"], "tc", "qdisc", "add", "dev",
                        self.links["a"], "root", "tbf", "rate", rate, "burst", "32kbit",
                        "latency", "100ms"], check=True, capture_output=True)

    def pids(self, host):
        """Return the processes running inside ``host``."""
        found = ip("netns", "pids", self.names[host], check=False).stdout.split()
        return [int(p) for p in found]

    def call(self, host, service):
        """Call a std_srvs/Trigger from inside ``host``; return the answer as a dict."""
        done = subprocess.run(["ip", "netns", "exec", self.names[host], sys.executable, PROBE,
                               "call", service], capture_output=True, text=True, timeout=60,
                              env=self.env())
        return json.loads(done.stdout.strip().splitlines()[-1])

    def close(self):
        """Stop what runs inside, delete both namespaces, whatever state they are in."""
        for proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        end = time.monotonic() + 5.0
        for proc in self.procs:
            try:
                proc.wait(max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for host in "ab":
            for pid in self.pids(host):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            ip("netns", "del", self.names[host], check=False)


class Record:
    """The JSON lines a ``netns_probe.py record`` process wrote so far."""

    def __init__(self, proc):
        self.proc = proc

    def lines(self, topic=None):
        with open(self.proc.log_path) as fh:
            rows = []
            for line in fh:
                if line.startswith("{"):
                    try:
                        rows.append(json.loads(line))
                    except ValueError:      # a line being written
                        pass
        return [r for r in rows if topic is None or r["topic"] == topic]

    def events(self):
        return [dict(s["values"], stamp=r["stamp"], message=s["message"])
                for r in self.lines("events") for s in r["statuses"]]

    def kinds(self, revision=None):
        """The kinds of the events of ``revision`` (all: None), the forecasts left out."""
        return [e["kind"] for e in self.events()
                if (revision is None or int(e["revision"]) == revision) and
                e["kind"] != "forecast"]

    def descriptions(self):
        return [r["doc"] for r in self.lines("description")]

    def states(self):
        rows = self.lines("states")
        return rows[-1] if rows else {"count": 0, "stamp": None}


def wait(condition, timeout, what):
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)

"""Hold the Suslov top on its unstable rotation by feedback on eps/effort, against the reversal.

Run it beside the simulator and the monitor (``make run`` starts both)::

    python3 examples/hold_unstable.py                 # until Ctrl-C
    python3 examples/hold_unstable.py --hold 60       # 60 sim seconds, then let go

It pauses the simulator, resets it to its default start (just off the unstable
half of a straight line of steady motions), and holds it there with linear
state feedback; with ``--hold`` it lets go after that many sim seconds, and the
reversal follows.  Held long enough, the top sits on the half-line to the last
bit, where a step's increment is below the resolution of the floats and nothing
grows; letting go therefore gives it a nudge of ``--nudge`` rad along the
unstable direction (on eps/perturb), the kind of disturbance a real top
always has.  Everything it needs comes from ``eps/description``: the
structure constants, inertia and constraints give the reduced field (4.1) and
its Jacobian (4.6) on the half-line, whose direction the description lists
with its stability (Kozlov, *The phenomenon of reversal in the
Euler-Poincare-Suslov nonholonomic systems*).

The law, in the reduced coordinates z (omega = N z, N an orthonormal basis of
ker A, M = N^T I N): the motion's own point on the half-line at its energy is
r = sqrt(T) d; the error e = z - r obeys de/dt = J(r) e + b to first order,
with b = M^-1 N^T u what the command adds (eps/effort).  For each eigenvalue
lambda of J(r) with Re lambda > 0, with right and left eigenvectors v, w,
b = -(lambda + k) v (w^H e) / (w^H v) moves it to -k and leaves the others
where they are; u = I N b gives exactly that b.
"""

import argparse
import json
import math
import signal
import sys

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)


class ReducedSystem:
    """The reduced field (4.1) and its Jacobian (4.6), built from an eps/description."""

    def __init__(self, doc):
        c = np.array(doc["structure_constants"], dtype=float)      # c[i, j, k] = c_ij^k
        self.inertia = np.array(doc["inertia"], dtype=float)
        n = self.inertia.shape[0]
        A = np.array(doc["constraints"], dtype=float).reshape(-1, n)
        # (ad*_omega I omega)_i = sum_jl C[i, j, l] omega_j omega_l, C_ijl = sum_k c_ji^k I_kl
        C = np.einsum("jik,kl->ijl", c, self.inertia)
        self.C = C + C.transpose(0, 2, 1)       # d/domega of the quadratic form
        # an orthonormal basis of ker A: the right singular vectors past the rank
        self.N = np.linalg.svd(A)[2][A.shape[0]:].T if A.size else np.eye(n)
        self.M = self.N.T @ self.inertia @ self.N

    def reduce(self, omega):
        """Return z = N^T omega (omega on the constraints)."""
        return self.N.T @ omega

    def jacobian(self, z):
        """Return dv/dz (4.6) at z: M^-1 N^T (dF/domega) N."""
        dF = np.einsum("ijl,j->il", self.C, self.N @ z)
        return np.linalg.solve(self.M, self.N.T @ dF @ self.N)

    def energy(self, z):
        """Return T = 1/2 z.M z (1.5)."""
        return 0.5 * z @ self.M @ z


def unstable_half(doc):
    """Return the full-omega direction (at T = 1) of the first unstable half-line."""
    for line in doc["steady_motions"]:
        for sign, stability in zip((1.0, -1.0), line["stability"]):
            if stability == "unstable":
                return sign * np.array(line["direction"], dtype=float)
    raise SystemExit(f"{doc['system']} has no unstable steady half-line to hold")


def feedback(system, d, z, k):
    """Return the command u (n values) that moves the unstable eigenvalues at r to -k."""
    r = np.sqrt(system.energy(z)) * d
    e = z - r
    lam, right = np.linalg.eig(system.jacobian(r))
    along = np.linalg.solve(right, e)       # w_i^H e / w_i^H v_i: e in the eigenvectors
    b = np.zeros(len(z), dtype=complex)
    for i in np.flatnonzero(lam.real > 0.0):
        b -= (lam[i] + k) * along[i] * right[:, i]
    return system.inertia @ system.N @ b.real


def nudge(system, d, z, size):
    """Return delta omega (n values) of ``size`` rad along the unstable eigenvector at z."""
    r = np.sqrt(system.energy(z)) * d
    lam, right = np.linalg.eig(system.jacobian(r))
    v = right[:, int(np.argmax(lam.real))].real
    v -= (v @ system.M @ r) / (r @ system.M @ r) * r      # across the line, not along it
    return system.N @ (size * np.linalg.norm(r) * v / np.linalg.norm(v))


class Holder(Node):
    """Pause, reset, then answer every eps/state with a command on eps/effort."""

    def __init__(self, gain, hold, nudge):
        super().__init__("eps_hold_unstable")
        self.gain, self.hold, self.nudge = gain, hold, nudge
        self.doc = self.system = self.direction = None
        self.start = None         # sim time the hold began
        self.released = False
        self.let_go = False       # the released top has moved off the line (or no nudge)
        self.effort = self.create_publisher(JointState, "eps/effort", 10)
        self.perturb = self.create_publisher(Float64MultiArray, "eps/perturb", 10)
        self.create_subscription(String, "eps/description", self.on_description, LATCHED)
        self.create_subscription(JointState, "eps/state", self.on_state, 10)
        self.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 10)
        self.simulator = self.get_namespace().rstrip("/") + "/eps_simulator"
        self.pause = self.create_client(SetBool, "eps/pause")
        self.reset = self.create_client(Trigger, "eps/reset")
        self.commands = None      # the simulator's count of commands taken

    def on_description(self, msg):
        """Rebuild the reduced system and the direction to hold from a new revision."""
        doc = json.loads(msg.data)
        if doc["pending"]:
            return
        self.doc, self.system = doc, ReducedSystem(doc)
        self.direction = self.system.reduce(unstable_half(doc))

    def on_diagnostics(self, msg):
        """Keep the simulator's count of commands taken (it shows one has arrived)."""
        for status in msg.status:
            if status.name == f"{self.simulator.lstrip('/')}: simulation":
                values = {kv.key: kv.value for kv in status.values}
                self.commands = int(values.get("effort_commands", 0))

    def command(self, msg):
        """Publish the feedback for the state ``msg``; return its sim time."""
        omega = np.array(msg.velocity, dtype=float)
        u = feedback(self.system, self.direction, self.system.reduce(omega), self.gain)
        self.effort.publish(JointState(header=msg.header, name=list(msg.name),
                                       effort=u.tolist()))
        return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec

    def angle(self, msg):
        """Return the kinetic-energy angle of the state ``msg`` to the held half-line [rad]."""
        z = self.system.reduce(np.array(msg.velocity, dtype=float))
        d, M = self.direction, self.system.M
        return float(np.arccos(np.clip(z @ M @ d / np.sqrt((z @ M @ z) * (d @ M @ d)), -1, 1)))

    def on_state(self, msg):
        """Hold: one command per state, until ``hold`` sim seconds have passed."""
        if self.start is None or self.system is None:
            return
        if len(msg.velocity) != self.system.inertia.shape[0]:
            return
        if self.released:
            self.let_go = self.let_go or self.angle(msg) >= 0.5 * self.nudge
            return
        t = self.command(msg)
        if self.hold and t - self.start >= self.hold:
            self.released = True
            if self.nudge:
                z = self.system.reduce(np.array(msg.velocity, dtype=float))
                delta = nudge(self.system, self.direction, z, self.nudge)
                self.perturb.publish(Float64MultiArray(data=delta.tolist()))
            else:
                self.let_go = True
            self.get_logger().info(f"released at t = {t:.3f} s after {t - self.start:.3f} "
                                   f"sim seconds held, nudged by {self.nudge:g} rad")


def call(node, client, request, stop):
    """Call a service and return its response (None if stopped first)."""
    while not client.wait_for_service(timeout_sec=0.5):
        if stop:
            return None
    future = client.call_async(request)
    while not future.done() and not stop:
        rclpy.spin_once(node, timeout_sec=0.1)
    return future.result() if future.done() else None


def begin(node, stop):
    """Pause, reset to the default start, send the first command, resume.

    The first command is sent while paused, and the run resumes once the
    simulator's /diagnostics count it: the top never moves without feedback.
    """
    def wait(condition):
        while not condition() and not stop:
            rclpy.spin_once(node, timeout_sec=0.1)
        return not stop

    if not wait(lambda: node.system is not None and node.commands is not None):
        return False
    states = []
    listen = node.create_subscription(JointState, "eps/state", states.append, 10)
    started = node.doc["trajectory_start"]
    call(node, node.pause, SetBool.Request(data=True), stop)
    reset = call(node, node.reset, Trigger.Request(), stop)
    if reset is None or not reset.success:
        return False
    node.get_logger().info(reset.message)
    # the reset is a new trajectory_start; while paused its state is published one
    # nanosecond later (the state before it keeps the trajectory_start stamp)
    if not wait(lambda: node.doc["trajectory_start"] > started and states and
                _ns(states[-1]) > _stamp_ns(node.doc["trajectory_start"])):
        return False
    node.destroy_subscription(listen)
    taken = node.commands
    node.start = node.command(states[-1])
    if not wait(lambda: node.commands > taken):
        return False
    call(node, node.pause, SetBool.Request(data=False), stop)
    node.get_logger().info(f"holding {node.doc['system']} on its unstable half-line from "
                           f"t = {node.start:.9f} s, closed-loop rate -{node.gain:g} 1/s")
    return True


def _ns(msg):
    """Return a message's stamp in integer nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _stamp_ns(t):
    """Return sim time t [s] in integer nanoseconds, rounded as the simulator stamps it."""
    sec = math.floor(t)
    return sec * 1_000_000_000 + round((t - sec) * 1e9)


def main(argv=None):
    """Hold until Ctrl-C, or for ``--hold`` sim seconds; exit 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gain", type=float, default=1.0,
                        help="closed-loop rate k the unstable eigenvalue is moved to, -k [1/s]")
    parser.add_argument("--hold", type=float, default=0.0,
                        help="sim seconds to hold, then let go and exit (0: until Ctrl-C)")
    parser.add_argument("--nudge", type=float, default=1e-3,
                        help="angle [rad] of the nudge along the unstable direction at the "
                             "release (0: none)")
    args, ros_args = parser.parse_known_args(argv)
    rclpy.init(args=[sys.argv[0]] + ros_args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda number, _frame: stop.append(number))
    node = Holder(args.gain, args.hold, args.nudge)
    try:
        began = begin(node, stop)
        while began and not stop and not node.let_go:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

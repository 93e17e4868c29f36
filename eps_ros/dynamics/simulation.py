"""A running trajectory: reduced state, pose on the group, time, and the user's actions.

One object serves both the offline ``eps-ros simulate`` and the ROS simulator
node, so the two integrate identically.
"""

from __future__ import annotations

import numpy as np

from .errors import ModelError
from .group import MatrixPose, hermite_nodes, magnus4, make_pose
from .integrators import make_method
from .steady_motions import steady_motions

#: Relative distance of the default start from the unstable half-line.
DEFAULT_OFFSET = 1e-2


def default_initial_z(system, steady):
    """Return a start at energy 1 just off the unstable half-line of the first SLSM.

    The offset is along the most unstable eigenvector there, so the reversal
    begins on its own.  Without an SLSM that has an unstable half-line the start
    is the first reduced coordinate axis.
    """
    for line in steady.lines:
        for z in (line.z, -line.z):
            A = system.jacobian(z)
            eig, vec = np.linalg.eig(A)
            k = int(np.argmax(eig.real))
            if eig[k].real > 1e-9 * max(1.0, np.abs(eig).max()):
                d = vec[:, k].real if np.linalg.norm(vec[:, k].real) > 1e-8 else vec[:, k].imag
                z0 = z + DEFAULT_OFFSET * np.linalg.norm(z) * d / np.linalg.norm(d)
                return z0 / np.sqrt(system.energy(z0))
    z0 = np.zeros(system.p)
    z0[0] = 1.0
    return z0 / np.sqrt(system.energy(z0))


class Simulation:
    """Integrate one model with a fixed-step method and reconstruct its pose."""

    def __init__(self, model, method="gauss4", dt=1e-3, initial_omega=None, steady=None):
        self.model = model
        self.system = model.system
        self._t0, self._k, self.dt = 0.0, 0, float(dt)
        self.set_integration(method, dt)
        self.steady = steady if steady is not None else steady_motions(self.system)
        if initial_omega is None or len(initial_omega) == 0:
            self.z_initial = self.default_z_initial()
        else:
            w0 = self.check_omega(initial_omega, "initial.omega")
            self.z_initial = self.system.reduce_omega(w0)
        self.reset()

    def default_z_initial(self):
        """Return the default start: just off the unstable half-line of the first SLSM."""
        return default_initial_z(self.system, self.steady)

    # -- state ----------------------------------------------------------------
    def reset(self):
        """Return to the initial condition, t = 0 and the identity pose."""
        self.steps = 0
        self._t0, self._k = 0.0, 0
        self.set_z(self.z_initial.copy())
        self.pose = make_pose(self.model.group, self.system.algebra)
        self.energy_reference = self.energy

    def continue_from(self, other):
        """Take over another Simulation's time, pose and omega (projected onto our constraints).

        Used when a parameter changes but the dimension n does not: the motion goes
        on under the new system; the energy reference restarts at the new energy.
        """
        if other.system.n != self.system.n:
            raise ModelError(f"cannot continue a state of dimension {other.system.n} "
                             f"in a system of dimension {self.system.n}")
        self.steps = other.steps
        self._t0, self._k = other.t, 0
        if other.model.group == self.model.group and self.pose is not None:
            if isinstance(self.pose, MatrixPose):
                if other.pose.g.shape == self.pose.g.shape:
                    self.pose.g = other.pose.g
            else:
                self.pose = other.pose
        self.set_z(self.system.reduce_omega(other.omega))
        self.energy_reference = self.energy

    def set_integration(self, method, dt):
        """Switch integrator and step; the state goes on unchanged."""
        self.method = make_method(method, self.system)
        self._t0, self._k = self.t, 0
        self.dt = float(dt)

    def set_z(self, z):
        """Replace the reduced state (keeps t and pose)."""
        self.z = np.asarray(z, dtype=float)
        self._f = self.system.field(self.z)

    def check_omega(self, omega, what):
        """Return omega as an array of length n, or raise ModelError saying what is wrong."""
        try:
            w = np.asarray(omega, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ModelError(f"{what} must be a list of {self.system.n} numbers") from None
        if w.size != self.system.n:
            raise ModelError(
                f"{what} must have n = {self.system.n} values ({', '.join(self.system.labels)}); "
                f"got {w.size}")
        if not np.all(np.isfinite(w)):
            raise ModelError(f"{what} contains NaN or inf")
        return w

    @property
    def t(self):
        """Sim time [s]: counted in steps of dt, so it does not accumulate rounding."""
        return self._t0 + self._k * self.dt

    @property
    def omega(self):
        """Full omega (n values), on the constraints."""
        return self.system.full_omega(self.z)

    @property
    def energy(self):
        """Kinetic energy T, eq. (1.5)."""
        return float(self.system.energy(self.z))

    @property
    def reaction(self):
        """Constraint reaction A^T lambda (n values)."""
        return self.system.reaction(self.z)

    @property
    def energy_drift(self):
        """Relative energy change since the last reset, perturbation or parameter change."""
        ref = self.energy_reference
        return (self.energy - ref) / ref if ref else 0.0

    # -- evolution ------------------------------------------------------------
    def step(self, steps=1):
        """Advance by ``steps`` steps of dt; the pose follows by a Magnus step on the group."""
        sysm, h = self.system, self.dt
        for _ in range(int(steps)):
            z1 = self.method.step(self.z, h)
            f1 = sysm.field(z1)
            if self.pose is not None:
                # Hermite is linear: interpolate in z, then map both nodes to omega at once
                wa, wb = sysm.full_omega(hermite_nodes(self.z, z1, self._f, f1, h))
                self.pose.advance(magnus4(sysm.algebra, wa, wb, h))
            self.z, self._f = z1, f1
            self.steps += 1
            self._k += 1
        return self.z

    def reverse(self):
        """Omega -> -omega: the paper's experiment (the steady motion changes stability)."""
        self.set_z(-self.z)

    def perturb(self, delta_omega):
        """Add delta-omega (n values), projected onto the constraints in the kinetic metric."""
        d = self.check_omega(delta_omega, "perturbation")
        self.set_z(self.z + self.system.reduce_omega(d))
        # the drift measures the integrator, not what the user did
        self.energy_reference = self.energy

    def is_finite(self):
        """Return False once the state has overflowed."""
        return bool(np.all(np.isfinite(self.z)))

"""Many initial conditions of one system stepped together: the engine of :func:`ensemble`.

The reduced equations (4.1) on a batch (B, p) of states, no pose.  Under process
noise each member takes its own white force, drawn as the plant draws it
(:mod:`eps_ros.dynamics.noise`): u ~ N(0, sigma^2 / dt) per coordinate and step,
held over the step, through the admissible projection M^-1 N^T u (1.3).  Members
can be dropped between steps (a forecast stops following those whose turn is done).
"""

from __future__ import annotations

import numpy as np

from .effort import MAX_EFFORT, Effort
from .errors import ModelError
from .integrators import make_method


class EnsembleRun:
    """A batch of states of one system, stepped with one method and step.

    Parameters
    ----------
    system : EPSSystem
        The system.
    starts : numpy.ndarray
        (B, n) full omegas, already checked (:func:`simulation.starting_omegas`).
    method : str
        As in :func:`trajectory`.
    dt : float
        Step [s].
    effort : array_like, optional
        A generalized force u (n values) held on every member.
    sigma : float
        Process noise intensity (0: none).
    rng : numpy.random.Generator, optional
        The noise stream (needed when sigma > 0).

    """

    def __init__(self, system, starts, method, dt, effort=None, sigma=0.0, rng=None):
        self.system, self.dt = system, float(dt)
        self.stepper = make_method(method, system)
        held = None if effort is None else Effort.on(system, effort)
        self.command = None if held is None else np.array(held.u)
        if held is not None:
            self.stepper.force(held.reduced)
        self.sigma, self.rng = float(sigma), rng
        # the admissible projection of a force, M^-1 N^T (p x n), as Effort.on makes it
        self._reduce = system.effort_map[:system.p]
        self.z = system.reduce_omega(starts)
        self.steps = 0

    @property
    def omega(self):
        """The members' full omegas now, (B, n)."""
        return self.system.full_omega(self.z)

    def keep(self, members):
        """Go on with these members only (an index array or mask over the current batch)."""
        self.z = self.z[members]

    def advance(self, steps):
        """Take ``steps`` steps of every member; raise ModelError if one leaves the floats."""
        # a member that leaves the floats is reported below, by name: not as a warning
        with np.errstate(over="ignore", invalid="ignore"):
            if self.sigma > 0.0:
                for _ in range(int(steps)):
                    self.stepper.force_each(self._noise_force())
                    self.z = self.stepper.step_batch(self.z, self.dt)
            else:
                self.z = self.stepper.integrate(self.z, self.dt, steps)
        self.steps += int(steps)
        self._check_finite()

    def path(self, steps):
        """Take ``steps`` steps of every member and return their states, (B, steps + 1, p).

        The whole run is one call (:meth:`FixedStepMethod.path`): the noise of every
        step is drawn first, in the order :meth:`advance` draws it step by step, so
        the members are the same to rounding.
        """
        steps = int(steps)
        noise = self._noise_forces(steps) if self.sigma > 0.0 else None
        with np.errstate(over="ignore", invalid="ignore"):
            out = self.stepper.path(self.z, self.dt, steps, noise)
        self.z = out[:, -1]
        self.steps += steps
        self._check_finite()
        return out

    def _check_finite(self):
        """Raise ModelError naming the members that left the floats (never return NaN)."""
        if not np.isfinite(self.z).all():
            # an explicit method does not know it has left the solution
            bad = np.flatnonzero(~np.isfinite(self.z).all(axis=1))
            raise ModelError(f"member(s) {bad[:5].tolist()}{' ...' if bad.size > 5 else ''} of "
                             f"the ensemble left the floats before t = {self.steps * self.dt:.6g}"
                             f" s with {self.stepper.name} at dt = {self.dt!r} s: lower dt, "
                             "|omega| or the effort")

    def _noise_forces(self, steps):
        """Return each member's reduced force over the next ``steps`` steps, (B, steps, p).

        Its draw plus the command; drawn step-major, so one call for k steps takes
        the numbers k calls for one step take.
        """
        u = self.rng.standard_normal((steps, self.z.shape[0], self.system.n)) * \
            (self.sigma / np.sqrt(self.dt))
        if self.command is not None:
            u += self.command
        # a draw beyond the force bound is held at it, as the plant holds it
        return (np.clip(u, -MAX_EFFORT, MAX_EFFORT) @ self._reduce.T).transpose(1, 0, 2)

    def _noise_force(self):
        """Return each member's reduced force over the next step, (B, p)."""
        return self._noise_forces(1)[:, 0]

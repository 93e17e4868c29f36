"""A running trajectory: reduced state, pose on the group, time, and the user's actions.

One object serves both the offline ``eps-ros simulate`` and the ROS simulator
node, so the two integrate identically.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import arguments
from .effort import MAX_EFFORT, Effort
from .errors import ModelError
from .group import MagnusStep, MatrixPose, hermite
from .integrators import make_method
from .noise import MAX_NOISE, MAX_SEED, ProcessNoise, chosen_seed, streams
from .steady_motions import SteadySet, lines_by_newton
from .steady_search import find_steady_motions

#: Relative distance of the default start from the unstable half-line.
DEFAULT_OFFSET = 1e-2
#: A time within this fraction of dt of a grid point is that grid point: wall-clock sums
#: such as t0 + (w1 - w0) miss 0.01 by ~1e-12 and must not show a step early or twice.
GRID_SNAP = 1e-6
#: Largest |omega_i| a user may set or perturb to [rad/s]: far beyond any mechanism, and
#: its energy (<= 1e12 x 1e12 with the model's bounded inertia) is a float.
MAX_OMEGA = 1e6
#: A step is taken as 2, 4, ... up to 2^MAX_HALVINGS substeps when one step of dt is too
#: large for the state; beyond that the state cannot be integrated at this dt (refused).
MAX_HALVINGS = 12
#: A step is too large when it is not finite, its stage equations do not converge, or it
#: changes the energy by more than this fraction (K = 0; with friction: raises it by more).
ENERGY_JUMP = 1e-6


def check_omega(system, omega, what):
    """Return omega as an array of n finite values <= MAX_OMEGA, or raise ModelError."""
    w = arguments.vector(system, omega, what)
    if not np.all(np.isfinite(w)):
        raise ModelError(f"{what} must be finite; it contains NaN or inf")
    if np.abs(w).max() > MAX_OMEGA:
        raise ModelError(f"{what} must have every |value| <= {MAX_OMEGA:g} rad/s; "
                         f"got {float(np.abs(w).max())!r}")
    return w


def default_initial_z(system, steady):
    """Return a start at energy 1 just off the unstable half-line of the first SLSM.

    The offset is along the most unstable eigenvector there, so the reversal
    begins on its own.  Without an SLSM that has an unstable half-line, the first
    unstable sample point of a family (the free so(4) body's rotation in the
    plane e13) stands in for it; without either the start is the first reduced
    coordinate axis.
    """
    points = [line.z for line in steady.lines] + [
        system.reduce_omega(w) for family in steady.families
        for w, here, there in zip(family.points, family.stability, family.stability_reversed)
        if "unstable" in (here, there)]
    for point in points:
        for z in (point, -point):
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
    """Integrate one model with a fixed-step method and reconstruct its pose.

    The reduced equations (4.1) on a grid t_n = t0 + n dt, the pose by a
    Lie-group method; the state can be read at any time in between
    (:meth:`advance_to`): omega from the cubic Hermite interpolant of the step
    (order 4, like gauss4; rescaled onto the energy level when K = 0) and the
    pose from a Magnus step over the part of the step done.
    So the publish rate and dt are independent, and sim time is never rounded to dt.
    The user's actions of the ROS node are here too: :meth:`reset`,
    :meth:`reverse` (omega -> -omega, the paper's experiment), :meth:`perturb`,
    :meth:`kick`, and :meth:`command`, a generalized force held over the steps
    (zero-order hold, :class:`Effort`).  For a whole sampled run,
    :func:`trajectory` is simpler.

    Parameters
    ----------
    model : Model
        What to integrate.
    method : str
        ``gauss4``, ``gauss6`` (energy conserved to rounding), ``rk4`` or ``rk8``.
    dt : float
        Step [s].
    initial_omega : sequence of float, optional
        n values, projected onto the constraints; default: just off the
        unstable half-line of the first SLSM, at energy 1.
    steady : SteadySet, optional
        The model's steady motions if known (else searched when first needed).

    Attributes
    ----------
    t : float
        Sim time [s].
    omega : numpy.ndarray
        omega now (n) [rad/s on SO(3)].
    reaction : numpy.ndarray
        The constraint reaction A^T lambda now (n).
    energy : float
        T = 1/2 omega . I omega [J] (eq. 1.5).
    pose : object
        The group element now (``values()`` gives its columns), or None.

    """

    def __init__(self, model, method="gauss4", dt=1e-2, initial_omega=None, steady=None):
        """Build the trajectory of ``model`` from ``initial_omega`` (empty: the default start).

        ``steady``: the model's SteadySet if the caller has it, ``SteadySet(p,
        pending=True)`` while a :class:`steady_search.SteadySearch` still runs (the
        default start then comes from :func:`steady_motions.lines_by_newton`), or
        None: searched for when first needed (the default start, :attr:`steady`).
        """
        self.model = model
        self.system = model.system
        self.t, self.dt = 0.0, float(dt)
        self._magnus = MagnusStep(self.system)
        self.method = make_method(method, self.system)
        self._steady = steady
        # the last command given, the one the next step takes up, the one held over the
        # current step, and the force the method integrates (that command plus the noise)
        self.effort = self._pending = self._command = self._held = None
        self.noise = None       # a noise.ProcessNoise, drawn once per step, or None
        self.noise_u = None     # the noise force held over the current step (n values)
        self._noise_before = None   # the noise stream's state before the computed step
        self.set_initial(initial_omega)
        self.reset()

    def set_initial(self, initial_omega):
        """Set the initial condition used by :meth:`reset` (empty/None = the default start)."""
        default = initial_omega is None or len(initial_omega) == 0
        if default and self.model.default_start is not None:
            z0 = self.system.reduce_omega(self.model.default_start)
            self.z_initial = z0 / np.sqrt(self.system.energy(z0))
        elif default:
            steady = self.steady
            if steady.pending:
                steady = SteadySet(self.system.p, lines_by_newton(self.system))
            self.z_initial = default_initial_z(self.system, steady)
        else:
            w0 = self.check_omega(initial_omega, "initial.omega")
            self.z_initial = self.system.reduce_omega(w0)

    @property
    def steady(self):
        """The model's SteadySet (pending while a background search runs)."""
        if self._steady is None:
            self._steady = find_steady_motions(self.system)
        return self._steady

    def set_steady(self, steady):
        """Take the SteadySet a background search found; the initial condition stays."""
        self._steady = steady

    # -- state ----------------------------------------------------------------
    def reset(self, t=None):
        """Return to the initial condition and the identity pose at time t.

        The default is the current time: the trajectory restarts, the clock does
        not go back (a new Simulation starts at t = 0).
        """
        self.steps = self.substeps = 0
        if t is not None:
            self.t = float(t)
        self.trajectory_start = self.t
        self._restart(self.z_initial, self.model.initial_pose())
        self.energy_reference = self.energy

    def continue_from(self, other):
        """Take over another Simulation's time, pose and omega (projected onto our constraints).

        Used when a parameter changes but the dimension n does not: the motion goes
        on under the new system; the energy reference restarts at the new energy.
        """
        if other.system.n != self.system.n:
            raise ModelError(f"cannot continue a state of dimension {other.system.n} "
                             f"in a system of dimension {self.system.n}")
        self.steps, self.substeps, self.t = other.steps, other.substeps, other.t
        self.trajectory_start = other.trajectory_start
        pose = self.model.initial_pose()
        if other.model.pose is self.model.pose and pose is not None:
            if not isinstance(pose, MatrixPose) or other.pose.g.shape == pose.g.shape:
                pose = other.pose.copy()
        self._restart(self.system.reduce_omega(other.omega), pose)
        self.energy_reference = self.energy

    def take_effort(self, other):
        """Hold the command ``other`` (a Simulation of the same n) holds, from the next step."""
        if other.effort is not None:
            self.effort = self._pending = other.effort.moved_to(self.system)

    def set_integration(self, method, dt):
        """Switch integrator and step; the state goes on from the current time."""
        self.method = make_method(method, self.system)
        self.dt = float(dt)
        # the command is held by the new method from the next step
        self._pending, self._command, self._held = self._pending or self._command, None, None
        self._restart(self.z, self.pose)

    def command(self, u, hold=math.inf):
        """Apply the generalized force u (n values) from the next step boundary on.

        It holds until the next command or for ``hold`` sim seconds (inf or 0:
        until the next command), after which u = 0 (:class:`Effort`).  ModelError
        (nothing changes) if u has the wrong length or is not finite, or if the
        state cannot take it: the step it first acts in fails even in
        2^MAX_HALVINGS substeps (the rule every step is taken by), so an
        accepted command never halts the integration at once.
        """
        effort = Effort.on(self.system, u, self.t, hold)
        if self._next is not None and self.t == self._grid_time(self._k):
            self._drop_lookahead()          # at a grid point the next boundary is now
        try:
            if self._next is None:
                self._take_up(effort)           # it acts in the step from the grid point
            else:
                self._try_step(effort, self._next[0])   # in the step after the computed one
                self._pending = effort
        except (ModelError, ValueError, OverflowError, ZeroDivisionError):
            raise ModelError(
                f"the state cannot take this command: the step it acts in fails even in "
                f"{1 << MAX_HALVINGS} substeps of dt = {self.dt!r} s from |omega| = "
                f"{float(np.abs(self.omega).max()):.3g} (largest |u_i| "
                f"{float(np.abs(effort.u).max()):.3g}); give a smaller command or lower "
                "integration.dt") from None
        self.effort = effort

    @property
    def applied_effort(self):
        """The command the current step integrates (an :class:`Effort`), or None (u = 0).

        The process noise acting beside it is ``noise_u``.
        """
        return self._command

    def clear_effort(self):
        """Drop every command: u = 0 from the next step on (what eps/reset does after a halt)."""
        self.effort = self._pending = self._command = None
        if self._held is not None:
            self._held = None
            self._drop_lookahead()
            self.method.force(None)
            self._f_grid = self.method.field_tuple(self._z_grid)

    def shift_time(self, seconds):
        """Move the clock on by ``seconds`` without integrating: the state stays as shown.

        The paused simulator uses it so that a changed state gets a stamp of its
        own; the step grid restarts at the new time.
        """
        pose = self.pose
        self.t += float(seconds)
        self._restart(self._z_now, pose)

    def align(self):
        """Make the state shown a grid point, so that whole steps start from it (eps/step).

        Nothing changes when it is one already (after :meth:`step`, or a paused change).
        """
        if self.t != self._grid_time(self._k):
            self._restart(self._z_now, self.pose)

    def set_z(self, z):
        """Replace the reduced state at the current time (keeps t and pose)."""
        self._restart(z, self.pose)

    def _restart(self, z, pose):
        """Start the step grid at the current time from state z and ``pose``.

        The grid point t_k holds ``_z_grid``, ``_f_grid`` (the field there) and
        ``_pose_grid``; what is shown at ``self.t`` (between t_k and t_k+1) is
        ``_z_now`` and ``_pose_now``.
        """
        zt = tuple(np.asarray(z, dtype=float).tolist())
        self._t0, self._k = self.t, 0
        self._z_grid, self._f_grid, self._pose_grid = zt, self.method.field_tuple(zt), pose
        self._drop_lookahead()
        self._set_current(zt, pose)

    def _set_current(self, zt, pose, partial=None):
        # the stepping runs on tuples (generated kernels), the rest on numpy; ``partial``
        # (z0, z1, f0, f1, theta, h): the pose is that part of the step past ``pose``, made
        # only when asked for (an SO(n) step is a matrix exponential, and no topic
        # carries that pose)
        self._z_now, self._pose_now, self._partial = zt, pose, partial

    @property
    def pose(self):
        """The pose on the group at the current time (None where there is none)."""
        if self._partial is not None:
            z0, z1, f0, f1, theta, h = self._partial
            pose = self._pose_now.copy()
            try:
                pose.right_multiply_exp(self._magnus(z0, z1, f0, f1, h, theta))
            except (ValueError, OverflowError, ZeroDivisionError):
                raise ModelError(f"the pose became non-finite near t = {self.t:.6g} s") from None
            self._pose_now, self._partial = pose, None
        return self._pose_now

    def check_omega(self, omega, what):
        """Return omega as an array of length n, or raise ModelError saying what is wrong."""
        return check_omega(self.system, omega, what)

    @property
    def z(self):
        """Reduced state (p values) at the current time."""
        return np.array(self._z_now)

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
        """Constraint reaction A^T lambda (n values), with the applied command's share."""
        return self.reaction_under(None if self._held is None else self._held.u)

    def reaction_under(self, u):
        """Return the reaction A^T lambda now if the force u (n values, or None) acts."""
        return self.system.reaction(self.z, u)

    def sample(self):
        """Return (omega, reaction) as tuples of floats: the publishers' fast path."""
        reaction = self.system.reaction_tuple(self._z_now)
        if self._held is not None:
            reaction = tuple(a + b for a, b in zip(reaction, self._held.reaction))
        return self._magnus.full(self._z_now), reaction

    @property
    def energy_drift(self):
        """Relative energy change since the last reset, perturbation or parameter change."""
        ref = self.energy_reference
        return (self.energy - ref) / ref if ref else 0.0

    # -- evolution ------------------------------------------------------------
    def _grid_time(self, k):
        # counted in steps from the grid's start, so it does not accumulate rounding
        return self._t0 + k * self.dt

    def _lookahead(self):
        """Return (z1, f1, pose steps, substates) of the step from the grid point (once).

        The pose steps are the Magnus steps to right-multiply by: one, or one per
        substep when the step had to be split (:meth:`_grid_step`).
        """
        if self._next is None:
            if self.noise is not None:
                self._noise_before = self.noise.saved()
            self._hold_effort()
            self._next = self._grid_step(self._z_grid, self._f_grid)
        return self._next

    def set_noise(self, noise):
        """Draw the process noise from ``noise`` (a ``noise.ProcessNoise``, or None) on.

        One draw per step taken: a step computed ahead and then dropped (a command,
        a reset) gives its draw back.
        """
        from .noise import ProcessNoise
        if noise is not None:
            arguments.instance("noise", noise, ProcessNoise, "noise.ProcessNoise(sigma, rng)")
        self._drop_lookahead()
        self.noise, self._noise_before = noise, None

    def _drop_lookahead(self):
        """Forget the step computed from the grid point, and its noise draw (not taken)."""
        self._next = None
        if self._noise_before is not None:
            self.noise.restore(self._noise_before)
            self._noise_before = None

    def _hold_effort(self):
        """Put the force that acts over the step from the grid point into the method.

        Zero-order hold: a command given since the last grid point starts here, and
        one whose time ran out (``expires``) stops here.  The process noise is drawn
        here, once per step, and added to the command.  ``_held`` is always what the
        method integrates, ``_command`` the command part of it.
        """
        command = self._pending if self._pending is not None else self._command
        self._pending = None
        if command is not None and \
                self._grid_time(self._k) >= command.expires - GRID_SNAP * self.dt:
            command = None
        self._command = acting = command
        if self.noise is not None and self.noise.sigma > 0.0:
            self.noise_u = self.noise.draw(self.system.n, self.dt)
            total = self.noise_u if command is None else self.noise_u + command.u
            # a draw beyond the force bound (sigma / sqrt(dt) ~ 1e9 beside a 1e12 command) is
            # held at the bound: what the floats of one step can take
            acting = Effort.on(self.system, np.clip(total, -MAX_EFFORT, MAX_EFFORT),
                               self._grid_time(self._k))
        else:
            self.noise_u = None
        if acting is not self._held:
            self._held = acting
            self.method.force(None if acting is None else acting.reduced)
            self._f_grid = self.method.field_tuple(self._z_grid)

    def _take_up(self, effort):
        """Compute the step from the grid point under ``effort`` (kept for the step), or raise.

        The step it acts in is the next one: computed once here, it is the step the
        integration then takes.  On an error nothing has changed.
        """
        saved = (self._pending, self._command, self._held, self.noise_u, self._f_grid,
                 self.substeps)
        self._pending = effort
        try:
            self._lookahead()
        except BaseException:
            (self._pending, self._command, self._held, self.noise_u, self._f_grid,
             self.substeps) = saved
            self._drop_lookahead()              # the step was not taken: nor was its draw
            self.method.force(None if self._held is None else self._held.reduced)
            raise

    def _try_step(self, effort, z0):
        """Raise unless a step from z0 (where the step computed already ends) takes ``effort``."""
        held, substeps = self._held, self.substeps
        self._held = effort
        self.method.force(effort.reduced)
        try:
            self._grid_step(z0, self.method.field_tuple(z0), posed=False)
        finally:
            self._held, self.substeps = held, substeps
            self.method.force(None if held is None else held.reduced)

    def _grid_step(self, z0, f0, posed=True):
        """Return (z1, f1, pose steps, substates) of one step of dt, split if it must be.

        ``substates`` is None for one step, else the (z, f) at every substep
        boundary (n + 1 of them), for the state and pose between grid points.

        One step of dt is kept when it is finite and keeps the energy (K = 0) or
        does not raise it (K != 0) to ENERGY_JUMP; otherwise the same interval is
        taken as 2, 4, ... 2^MAX_HALVINGS equal substeps (counted in ``substeps``),
        so a state that one step cannot take (|omega| dt >> 1, or a Gauss stage
        iteration that does not converge) is still integrated on the same grid.
        """
        method, magnus = self.method, self._magnus
        posed = posed and self._pose_grid is not None
        for halvings in range(MAX_HALVINGS + 1):
            n = 1 << halvings
            h, z, f, steps, states = self.dt / n, z0, f0, [], [(z0, f0)]
            for _ in range(n):
                try:
                    z1 = method.step_tuple(z, h)
                    f1 = method.field_tuple(z1)
                except (ModelError, ValueError, OverflowError, ZeroDivisionError,
                        FloatingPointError, np.linalg.LinAlgError):
                    break
                if not self._acceptable(z, z1, h):
                    break
                if posed:
                    steps.append(magnus(z, z1, f, f1, h))
                z, f = z1, f1
                states.append((z, f))
            else:
                self.substeps += n - 1
                return z, f, steps, (states if n > 1 else None)
        raise ModelError(f"the state cannot be integrated at integration.dt = {self.dt!r} s: "
                         f"even {1 << MAX_HALVINGS} substeps fail from |omega| = "
                         f"{float(np.abs(self.system.full_omega(z0)).max()):.3g}; lower "
                         "integration.dt or |omega|")

    def _energies(self, reference, z):
        """Return T(reference), T(z) and the scale s they are taken at, without under- or overflow.

        T is quadratic, so their ratio is the same on both states divided by
        s = max |reference|: a state of 1e-300 rad/s has T ~ 1e-600, which is 0 in
        floats.  s = 1 where T(reference) is a comfortable float.
        """
        energy = self.system.energy_tuple
        e0 = energy(reference)[0]
        size = max(map(abs, reference))
        if 1e-200 < e0 < 1e200 or not 0.0 < size < math.inf:
            return e0, energy(z)[0], 1.0
        return (energy(tuple(x / size for x in reference))[0],
                energy(tuple(x / size for x in z))[0], size)

    def _acceptable(self, z0, z1, h):
        """Return True when the step z0 -> z1 is finite and keeps the energy balance as it must.

        Unforced: T is kept (K = 0) or does not rise (K != 0) to ENERGY_JUMP.  Under a
        command the change of T must also match the work of the step, h (omega.u)
        averaged over its ends, within half that work: a step that has left the
        solution changes T by far more.
        """
        if not all(map(math.isfinite, z1)):
            return False
        e0, e1, scale = self._energies(z0, z1)
        work = 0.0
        if self._held is not None:
            # on the scale of the energies: omega.u is linear in omega, so it takes 1/scale^2
            work = 0.5 * h * (self._held.power_at(z0) + self._held.power_at(z1)) / scale ** 2
        if not e0 > 0.0 and work == 0.0:
            return True                 # at rest: nothing to keep
        if not math.isfinite(e1):
            return False
        excess, tolerance = e1 - e0 - work, ENERGY_JUMP * e0 + 0.5 * abs(work)
        if self.system.conservative:
            return abs(excess) <= tolerance
        return excess <= tolerance

    def _commit(self, steps, deadline=None):
        """Take ``steps`` grid steps, or fewer if time.monotonic() passes ``deadline``.

        Return True if all were taken.
        """
        done, steps = 0, int(steps)
        try:
            while done < steps:
                z1, f1, pose_steps, _ = self._lookahead()
                for omega_step in pose_steps:
                    self._pose_grid.right_multiply_exp(omega_step)
                self._z_grid, self._f_grid, self._next = z1, f1, None
                self._k += 1
                done += 1
                if self._held is not None:
                    # the drift measures the integrator, not the work of a command
                    self.energy_reference = self.system.energy_tuple(z1)[0]
                if deadline is not None and time.monotonic() >= deadline:
                    break
        except ModelError:
            raise                       # it says why (no substep could take the state)
        except (ValueError, OverflowError):
            # math.sin(inf) and friends: the state has left the floats
            raise ModelError(f"the state became non-finite near t = {self.t:.6g} s") from None
        finally:
            self.steps += done
        return done == steps

    def step(self, steps=1):
        """Advance by ``steps`` whole steps of dt (on the grid); return z."""
        self._commit(steps)
        self.t = self._grid_time(self._k)
        self._set_current(self._z_grid, self._pose_grid)
        return self.z

    def advance_to(self, t, latest_step=False, deadline=None):
        """Integrate up to time t (>= the current time) and show the state at t itself.

        With ``latest_step``, a call that completed a step shows that step (at its
        own time, <= t) instead of interpolating: the cheap choice when steps are
        at least as frequent as the calls.  With ``deadline`` (a time.monotonic()
        value) the integration stops at the last step done by then and shows it.
        Return True if t was reached, False if the deadline came first.
        """
        k = self._k
        while self._grid_time(k + 1) <= t + GRID_SNAP * self.dt:
            k += 1
        stepped = k > self._k
        reached = self._commit(k - self._k, deadline)
        t_n = self._grid_time(self._k)
        theta = (t - t_n) / self.dt
        if not reached or theta <= GRID_SNAP or (latest_step and stepped):
            self.t = t_n
            self._set_current(self._z_grid, self._pose_grid)
            return reached
        self.t = float(t)
        try:
            z1, f1, pose_steps, substates = self._lookahead()
            (z0, f0), (z1, f1), pose, h, theta = self._within(theta, z1, f1, pose_steps,
                                                              substates)
            z = hermite(z0, z1, f0, f1, h, theta)
            if self.system.conservative and self._held is None:
                z = self._on_energy_level(z)
        except ModelError:
            raise                       # it says why (no substep could take the state)
        except (ValueError, OverflowError, ZeroDivisionError):
            raise ModelError(f"the state became non-finite near t = {t:.6g} s") from None
        partial = None if pose is None else (z0, z1, f0, f1, theta, h)
        self._set_current(z, pose, partial)
        return True

    def _within(self, theta, z1, f1, pose_steps, substates):
        """Return the (sub)step that holds the fraction theta of the step from the grid point.

        ((z0, f0), (z1, f1), the pose at its start, its length, theta within it): the
        step itself, or, when it was split, the substep theta falls in, with the pose
        moved by the substeps before it.
        """
        if substates is None:
            return (self._z_grid, self._f_grid), (z1, f1), self._pose_grid, self.dt, theta
        n = len(substates) - 1
        j = min(int(theta * n), n - 1)
        pose = self._pose_grid
        if pose is not None and j:
            pose = pose.copy()
            for omega_step in pose_steps[:j]:
                pose.right_multiply_exp(omega_step)
        return substates[j], substates[j + 1], pose, self.dt / n, theta * n - j

    def _on_energy_level(self, z):
        """Return z rescaled onto the grid's energy level (K = 0), without underflow."""
        e_grid, e_z, _ = self._energies(self._z_grid, z)
        if not e_z > 0.0:
            return z
        scale = math.sqrt(e_grid / e_z)
        return tuple(scale * x for x in z)

    def reverse(self):
        """Omega -> -omega: the paper's experiment (the steady motion changes stability)."""
        self.set_z(-self.z)

    def perturb(self, delta_omega):
        """Add delta-omega (n values), projected onto the constraints in the kinetic metric.

        Refused (ModelError, state unchanged) if the result is out of bounds or
        cannot be integrated with the current dt.
        """
        d = self.check_omega(delta_omega, "perturbation")
        z = self.z + self.system.reduce_omega(d)
        self.check_omega(self.system.full_omega(z), "the perturbed omega")
        before, pose, reference = self._z_now, self.pose, self.energy_reference
        self.set_z(z)
        try:
            self.check_step()
        except ModelError as exc:
            self._restart(before, pose)
            self.energy_reference = reference
            raise ModelError(str(exc)) from None     # the caller says "refused"
        # the drift measures the integrator, not what the user did
        self.energy_reference = self.energy

    def kick(self, rng, magnitude):
        """Add a random delta-omega on the constraints, magnitude x abs(omega) long; return it."""
        direction = self.system.project(rng.standard_normal(self.system.n))
        scale = magnitude * max(np.linalg.norm(self.omega), 1e-12)
        delta = scale * direction / np.linalg.norm(direction)
        self.perturb(delta)
        return delta

    def check_step(self):
        """Raise ModelError unless one step from the current state stays finite."""
        try:
            z1 = self._lookahead()[0]
        except ModelError:
            raise                       # no substep could take it: the message says so
        except (ValueError, OverflowError, ZeroDivisionError):
            z1 = (math.nan,)
        if not all(map(math.isfinite, z1)):
            raise ModelError(f"the state cannot be integrated: one {self.method.name} step of "
                             f"dt = {self.dt!r} s from omega = {self.omega.tolist()} is not "
                             "finite (a smaller |omega| or integration.dt is needed)")

    def is_finite(self):
        """Return False once the state has overflowed."""
        return all(map(math.isfinite, self._z_now))


@dataclass
class Trajectory:
    """One sampled trajectory: what :func:`trajectory` returns.

    Attributes
    ----------
    t : numpy.ndarray
        Sim times [s], shape (N,).
    omega : numpy.ndarray
        The algebra coordinates omega at those times, shape (N, n): body angular
        velocity [rad/s] on SO(3), (u, v, omega) [m/s, m/s, rad/s] on E(2).
    reaction : numpy.ndarray
        The constraint reaction A^T lambda (eqs. 1.3-1.4), shape (N, n).
    energy : numpy.ndarray
        T = 1/2 omega . I omega (1.5) [J], shape (N,).
    pose : numpy.ndarray
        The group element's columns (``pose_columns``), shape (N, k); k = 0 for
        a model without a pose.
    pose_columns : tuple of str
        ``qx qy qz qw`` (SO(3), unit quaternion body to world), ``x y yaw``
        (E(2), [m, m, rad]) or the matrix entries ``g11 ..``.
    labels : tuple of str
        The names of the omega components.
    effort : numpy.ndarray
        The generalized force u acting from each sample time on (zero-order hold),
        shape (N, n); zeros without a command.
    noise : numpy.ndarray
        The process noise force acting over the step from each sample time, beside
        the command (shape (N, n); zeros without noise and at the last sample).
    description : dict
        The system's description at the start (the document of
        ``eps-ros analyze --json``): its steady motions, for
        :func:`reversal_events`.

    """

    t: np.ndarray
    omega: np.ndarray
    reaction: np.ndarray
    energy: np.ndarray
    pose: np.ndarray
    pose_columns: tuple
    labels: tuple
    effort: np.ndarray
    noise: np.ndarray
    description: dict = field(repr=False)


def trajectory(model, duration, initial_omega=None, method="gauss4", dt=0.01, every=1,
               effort=None, process_noise=0.0, seed=0):
    """Integrate one model for ``duration`` seconds and sample it every ``every`` steps.

    The reduced equations (4.1) on a fixed grid with the chosen method, the pose
    by a Lie-group method (dg/dt = g sum omega_i E_i; eq. 2.5_12 on E(2)).

    Parameters
    ----------
    model : Model
        From :func:`catalog_model`, :func:`custom_model` or :func:`model_of`.
    duration : float
        Sim time to integrate [s].
    initial_omega : sequence of float, optional
        n values, projected onto the constraints in the kinetic-energy metric;
        default: just off the unstable half-line of the first SLSM at energy 1,
        so the reversal begins on its own.
    method : str
        ``gauss4`` or ``gauss6`` (Gauss-Legendre, energy conserved to rounding),
        ``rk4`` or ``rk8``.
    dt : float
        Step [s].
    every : int
        Keep every ``every``-th step (1: all of them).
    effort : array_like or callable, optional
        A generalized force u on the right of the momentum equation (1.3): n
        values held throughout, or a feedback ``effort(t, omega) -> u`` called at
        every step and held over it (zero-order hold, :class:`Effort`).
    process_noise : float
        Intensity sigma of a white generalized force added to the command: one draw
        N(0, sigma^2 / dt) per coordinate and step (``eps_ros.dynamics.noise``); 0: none.
    seed : int
        Seed of the noise (0: a fresh one; the same seed gives the same trajectory).

    Returns
    -------
    Trajectory
        Times, omega, reaction, energy, pose and effort at the kept steps, the
        first at t = 0.

    """
    from .catalog import Model
    from .description import describe
    arguments.instance("model", model, Model, "from catalog_model, custom_model or model_of")
    steps, every = arguments.grid(duration, dt, every)
    n, k = model.system.n, len(model.pose.columns) if model.pose is not None else 0
    # per kept sample: the row's tuple, its three arrays and floats, then the result's copy
    arguments.fits(steps // every + 1, 600 + 8 * (6 * n + 2 * k), "trajectory")
    sigma = arguments.real("process_noise", process_noise, 0.0, MAX_NOISE)
    seed = arguments.whole("seed", seed, 0, MAX_SEED)
    sim = Simulation(model, method=method, dt=dt, initial_omega=initial_omega)
    if sigma > 0.0:
        sim.set_noise(ProcessNoise(sigma, streams(chosen_seed(seed))[0]))
    feedback = effort if callable(effort) else None
    if effort is not None and feedback is None:
        sim.command(effort)
    rows, zero = [], np.zeros(sim.system.n)
    for k in range(steps + 1):
        if feedback is not None:
            sim.command(feedback(sim.t, sim.omega))
        if k % every == 0:
            if k < steps:
                sim._lookahead()        # the step from here, its noise drawn (then taken)
            pose = sim.pose.values() if sim.pose is not None else ()
            u = np.asarray(sim.effort.u) if sim.effort is not None else zero
            noise_u = sim.noise_u if sim.noise_u is not None and k < steps else zero
            rows.append((sim.t, sim.omega, sim.reaction_under(u + noise_u), sim.energy, pose,
                         u, noise_u))
        if k < steps:
            sim.step()
    t, omega, reaction, energy, pose, u, noise_u = zip(*rows)
    columns = tuple(sim.pose.columns) if sim.pose is not None else ()
    return Trajectory(np.array(t), np.array(omega), np.array(reaction), np.array(energy),
                      np.array(pose, dtype=float).reshape(len(rows), len(columns)), columns,
                      tuple(model.system.labels), np.array(u, dtype=float),
                      np.array(noise_u, dtype=float),
                      # the plant's noise, as eps/description carries it (a forecast's ensemble)
                      describe(sim, {"noise.process": sigma} if sigma > 0.0 else None))


def ensemble(system, initial_omegas, duration, method="gauss4", dt=0.01, every=1, effort=None,
             process_noise=0.0, seed=0):
    """Integrate many initial conditions of one system at once (vectorised over the batch).

    The reduced equations (4.1) only, no pose: a pose needs one :func:`trajectory`
    each.

    Parameters
    ----------
    system : EPSSystem
        The system (``model.system``).
    initial_omegas : array_like
        Shape (B, n): B initial conditions, each projected onto the constraints.
    duration : float
        Sim time [s].
    method : str
        As in :func:`trajectory`.
    dt : float
        Step [s].
    every : int
        Keep every ``every``-th step.
    effort : array_like, optional
        A generalized force u (n values) held on every member throughout (1.3).
    process_noise : float
        Intensity sigma of a white generalized force on each member, its own draw
        N(0, sigma^2 / dt) per coordinate and step, as in :func:`trajectory`; 0: none.
    seed : int
        Seed of the noise (0: a fresh one; the same seed gives the same ensemble).

    Returns
    -------
    t : numpy.ndarray
        Sim times [s], shape (N,).
    omega : numpy.ndarray
        Shape (N, B, n).

    """
    from .batch import EnsembleRun
    from .eps_system import EPSSystem
    arguments.instance("system", system, EPSSystem, "a model's .system")
    steps, every = arguments.grid(duration, dt, every)
    sigma = arguments.real("process_noise", process_noise, 0.0, MAX_NOISE)
    seed = arguments.whole("seed", seed, 0, MAX_SEED)
    # the size first: projecting 10^7 starts onto the constraints takes most of a minute
    members = len(initial_omegas) if hasattr(initial_omegas, "__len__") else 1
    arguments.fits(steps // every + 1, 16 * members * system.n + 8, "ensemble")
    starts = starting_omegas(system, initial_omegas)
    rng = streams(chosen_seed(seed))[0] if sigma > 0.0 else None
    run = EnsembleRun(system, starts, method, dt, effort, sigma, rng)
    times, omegas = [0.0], [run.omega]
    while run.steps < steps:
        run.advance(min(every, steps - run.steps))
        times.append(run.steps * dt)
        omegas.append(run.omega)
    return np.array(times), np.array(omegas)


def starting_omegas(system, initial_omegas):
    """Return ``initial_omegas`` as a (B, n) array of starts, each checked as initial.omega."""
    try:
        starts = np.atleast_2d(np.asarray(initial_omegas, dtype=float))
    except (TypeError, ValueError):
        raise ModelError(f"initial_omegas must be an array of shape (B, n = {system.n}) of "
                         f"numbers; got {arguments.shown(initial_omegas)}") from None
    if starts.ndim != 2 or starts.shape[0] == 0 or starts.shape[1] != system.n:
        raise ModelError(f"initial_omegas must have shape (B, n = {system.n}) with B >= 1; got "
                         f"shape {starts.shape}")
    for k, omega in enumerate(starts):
        check_omega(system, omega, f"initial_omegas[{k}]")
    return starts

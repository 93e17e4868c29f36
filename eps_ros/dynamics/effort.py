"""A generalized force held on a system: the command input.

The momentum equation (1.3) with an external generalized force u (n values,
one per algebra coordinate) on its right-hand side::

    dm/dt = ad*_omega m - K omega + u + A^T lambda,   A omega = 0.

The reduction (4.1) keeps the part of u the constraints admit, N^T u: with
omega = N z,

    dz/dt = v(z) + b,   b = M^-1 N^T u,

and the reaction takes up the rest: A^T lambda gains (I N M^-1 N^T - 1) u.  The
force does work at the rate omega . u = z . (N^T u), so the energy balance (1.5)
becomes dT/dt = omega . u - omega . K omega.

A command is held constant over whole steps (zero-order hold): given between
two grid points it takes effect at the next one, and it holds until the next
command or until ``expires`` (sim time; the watchdog of a ``cmd_vel``-style
input), after which u = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .arguments import vector
from .errors import ModelError

#: Largest |u_i| any command may have: with the model's bounded inertia (entries <= 1e12)
#: and |omega| <= 1e6, the power and one step's energy change stay far inside the floats.
MAX_EFFORT = 1e12


def check_effort(system, u, maximum=MAX_EFFORT, what="effort", bound="the largest allowed"):
    """Return u as an array of n finite values of size <= ``maximum``, or raise ModelError.

    ``bound`` names the bound in the message (a parameter's name).
    """
    u = vector(system, u, what)
    if not np.all(np.isfinite(u)):
        bad = ", ".join(f"{label} = {x!r}" for label, x in zip(system.labels, u.tolist())
                        if not math.isfinite(x))
        raise ModelError(f"{what} must be finite; got {bad}")
    big = float(np.abs(u).max(initial=0.0))
    if big > min(maximum, MAX_EFFORT):
        raise ModelError(f"{what} must have every |u_i| <= {min(maximum, MAX_EFFORT):g} "
                         f"({bound}); got {big!r}")
    return u


def _few(names, shown=5):
    """Return the first ``shown`` names, each cut to 42 characters, and how many there are."""
    text = ", ".join(repr(name)[:42] for name in names[:shown])
    return text + (f", ... ({len(names)} in all)" if len(names) > shown else "")


def labelled_effort(system, names, values, maximum=MAX_EFFORT, bound="the largest allowed"):
    """Return u (n values) from a labelled command, or raise ModelError saying what is wrong.

    ``names`` empty: ``values`` are all n components in the order of the labels.
    Otherwise each name is one of the system's labels, at most once, with its
    value at the same position; the components not named are 0.
    """
    names, values = list(names), list(values)
    labels = list(system.labels)
    if not names:
        if len(values) != system.n:
            raise ModelError(f"effort has {len(values)} values and no names; without names it "
                             f"needs n = {system.n} ({', '.join(labels)})")
        return check_effort(system, values, maximum, bound=bound)
    if len(values) != len(names):
        raise ModelError(f"effort has {len(values)} values for {len(names)} names; give one "
                         "value per name")
    unknown = [name for name in names if name not in labels]
    if unknown:
        raise ModelError(f"unknown name(s) {_few(unknown)}; {system.name} has "
                         f"{', '.join(labels)}")
    if len(set(names)) != len(names):
        twice = sorted({name for name in names if names.count(name) > 1})
        raise ModelError(f"name(s) {_few(twice)} given twice")
    u = np.zeros(system.n)
    try:
        u[[labels.index(name) for name in names]] = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ModelError("effort values must be numbers") from None
    return check_effort(system, u, maximum, bound=bound)


@dataclass(frozen=True)
class Effort:
    """One command: the force u and what it means for one system.

    Attributes
    ----------
    u : tuple of float
        The generalized force (n values), as given.
    reduced : tuple of float
        b = M^-1 N^T u (p values): what it adds to dz/dt.
    power : tuple of float
        N^T u (p values): omega . u = z . power.
    reaction : tuple of float
        (I N M^-1 N^T - 1) u (n values): its share of the reaction A^T lambda.
    received : float
        Sim time it was given [s].
    expires : float
        Sim time from which it no longer acts [s] (inf: held until the next command).

    """

    u: tuple
    reduced: tuple
    power: tuple
    reaction: tuple
    received: float
    expires: float

    @classmethod
    def on(cls, system, u, received=0.0, hold=math.inf):
        """Return the command u on ``system``, given at ``received`` and held ``hold`` seconds."""
        u = check_effort(system, u)
        hold = math.inf if hold is None or hold <= 0.0 else float(hold)
        p = system.p
        parts = (system.effort_map @ u).tolist()
        return cls(tuple(u.tolist()), tuple(parts[:p]), tuple(parts[p:2 * p]),
                   tuple(parts[2 * p:]), float(received), float(received) + hold)

    def moved_to(self, system):
        """Return the same command on another system of the same dimension n."""
        return Effort.on(system, self.u, self.received, self.expires - self.received)

    def power_at(self, z):
        """Return omega . u at the reduced state z (a tuple or array)."""
        return math.fsum(a * b for a, b in zip(z, self.power))

"""Seeded noise for a controller test bench: a white force on the plant, an error on its sensor.

**Process noise** of intensity sigma: a white generalized force, drawn once per
integration step of dt as u ~ N(0, sigma^2 / dt) per coordinate and held over the
step (the zero-order hold of a command, :class:`~eps_ros.dynamics.effort.Effort`).
It is added to the command in the momentum equation (1.3), so it goes through the
same admissible projection (only M^-1 N^T u enters (4.1)) and the energy balance
dT = omega . u dt of each step holds with u including it.  On average it heats
the body at Ito's rate: with omega = N z and M = N^T I N,

    E[dT/dt] = sigma^2 / 2 * tr(N^T N M^-1) - E[omega . K omega],

the trace of M^-1 on the admissible directions (:func:`ito_heating`).

**Measurement noise** of standard deviation s: omega + N(0, s^2) per coordinate,
one draw per measured state.

One integer seed makes both streams (numpy's SeedSequence spawns two independent
PCG64 generators from it), so a seed, the same parameters and the same inputs
give the same draws, bit for bit.  Seed 0 asks for a fresh one from the OS; the
seed actually used is what :func:`chosen_seed` returns, and replays the run.
"""

from __future__ import annotations

import os

import numpy as np

from . import arguments

#: Largest seed: a ROS integer parameter is a signed 64-bit integer.
MAX_SEED = 2 ** 63 - 1
#: Largest noise intensity or standard deviation (SI units of the force, of omega).
MAX_NOISE = 1e6


def chosen_seed(seed):
    """Return ``seed``, or a fresh seed in [1, MAX_SEED] from the OS when it is 0."""
    while not seed:
        seed = int.from_bytes(os.urandom(8), "little") & MAX_SEED
    return int(seed)


def streams(seed):
    """Return the (process, measurement) generators of ``seed`` (> 0), started afresh."""
    process, measurement = np.random.SeedSequence(seed).spawn(2)
    return np.random.Generator(np.random.PCG64(process)), \
        np.random.Generator(np.random.PCG64(measurement))


class ProcessNoise:
    """A white generalized force of intensity ``sigma``, drawn from ``rng`` once per step."""

    def __init__(self, sigma, rng):
        self.sigma = arguments.real("sigma", sigma, 0.0, MAX_NOISE)
        arguments.instance("rng", rng, np.random.Generator, "numpy.random.default_rng(seed)")
        self.rng = rng

    def draw(self, n, dt):
        """Return the force u held over one step of ``dt`` (n values, N(0, sigma^2 / dt))."""
        return self.rng.standard_normal(n) * (self.sigma / np.sqrt(dt))

    def saved(self):
        """Return the generator's state (to undo a draw for a step that was not taken)."""
        return self.rng.bit_generator.state

    def restore(self, state):
        """Set the generator's state back to one :meth:`saved` returned."""
        self.rng.bit_generator.state = state


def measured(omega, sigma, rng):
    """Return omega plus N(0, sigma^2) per coordinate (a new array; omega itself if sigma = 0)."""
    if sigma == 0.0:
        return omega
    omega = np.asarray(omega, dtype=float)
    return omega + sigma * rng.standard_normal(omega.shape)


def ito_heating(system, sigma):
    """Return sigma^2 / 2 tr(N^T N M^-1): the mean rate [J/s] process noise adds to T."""
    N = system.N
    return 0.5 * sigma ** 2 * float(np.trace(N.T @ N @ np.linalg.inv(system.M)))

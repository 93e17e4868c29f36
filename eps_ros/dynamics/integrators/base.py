"""The interface every fixed-step method implements."""

from __future__ import annotations


class FixedStepMethod:
    """A one-step method for dz/dt = v(z) on the reduced space (eq. 4.1).

    Subclasses set ``name`` (the ``integration.method`` value), ``order`` and
    implement :meth:`step`, which must accept one state (p,) or a batch (B, p).
    """

    name = ""
    order = 0

    def __init__(self, system):
        self.system = system

    def step(self, z, h):
        """Return the state one step of size h after z."""
        raise NotImplementedError

    def integrate(self, z, h, steps):
        """Return the state after ``steps`` steps (no intermediate output)."""
        for _ in range(int(steps)):
            z = self.step(z, h)
        return z

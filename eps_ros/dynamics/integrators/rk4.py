"""Classic fourth-order Runge-Kutta."""

from __future__ import annotations

from .base import FixedStepMethod


class RK4(FixedStepMethod):
    """Explicit RK4: cheap, order 4, but energy drifts (slowly) even when K = 0."""

    name = "rk4"
    order = 4

    def step_batch(self, z, h):
        """Return the batch one step of size h after z."""
        f = self.system.field
        k1 = f(z)
        k2 = f(z + 0.5 * h * k1)
        k3 = f(z + 0.5 * h * k2)
        k4 = f(z + h * k3)
        return z + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    def advance(self, z, h):
        """Return the tuple state one step of size h after the tuple z."""
        f, hh = self.field1, 0.5 * h
        k1 = f(z)
        k2 = f([a + hh * b for a, b in zip(z, k1)])
        k3 = f([a + hh * b for a, b in zip(z, k2)])
        k4 = f([a + h * b for a, b in zip(z, k3)])
        h6 = h / 6.0
        return tuple(a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
                     for a, b1, b2, b3, b4 in zip(z, k1, k2, k3, k4))

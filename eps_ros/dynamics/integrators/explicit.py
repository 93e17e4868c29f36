"""Explicit Runge-Kutta methods from their Butcher tableau: RK4 and an eighth-order formula.

Cheap per step but not symplectic: the energy of a conservative system drifts,
slowly (rk4: -6.6e-10 relative over 10^6 steps of 0.01 on the Euler top,
docs/benchmarks.md).  ``rk8`` uses the 12-stage,
order-8 formula of Dormand and Prince that scipy's DOP853 is built on, taken
from scipy itself, at a fixed step: the method of choice for large ensembles.
"""

from __future__ import annotations

import numpy as np

from ..kernels import compile_kernel, step_combination
from .base import FixedStepMethod
from .compiled import MIN_WORK, ensemble_kernel


def explicit_step_source(A, b, p):
    """Return the source of step(z, h, f) -> tuple: one step of the tableau (A, b), unrolled."""
    s, combo = len(b), step_combination
    lines = ["def step(z, h, f):", "    k0 = f(z)"]
    for i in range(1, s):
        lines.append(f"    k{i} = f(({', '.join(combo(q, A[i, :i]) for q in range(p))},))")
    lines.append(f"    return ({', '.join(combo(q, b) for q in range(p))},)")
    return "\n".join(lines) + "\n"


class ExplicitRungeKutta(FixedStepMethod):
    """An explicit method given by its tableau (A strictly lower triangular, b)."""

    A = np.zeros((0, 0))
    b = np.zeros(0)

    def __init__(self, system):
        super().__init__(system)
        self._step = compile_kernel(explicit_step_source(self.A, self.b, system.p), "step")

    def force(self, reduced):
        """Hold the reduced force (or None); the compiled batch loop is made for it anew."""
        super().force(reduced)
        self._ensemble = None

    def step_tuple(self, z, h):
        """Return the tuple state one step of size h after the tuple z."""
        return self._step(z, h, self.field_tuple)

    def integrate(self, z, h, steps):
        """Return the state after ``steps`` steps; a large batch as one compiled loop.

        A batch of at least MIN_WORK state-steps runs in :mod:`.compiled` when numba
        is installed (the same method, to rounding); everything else as the base class.
        """
        z = np.asarray(z, dtype=float)
        if z.ndim == 2 and z.shape[0] * int(steps) >= MIN_WORK:
            if self._ensemble is None:
                self._ensemble = ensemble_kernel(self) or False     # False: no numba
            if self._ensemble:
                return self._ensemble(np.ascontiguousarray(z), float(h), int(steps))
        return super().integrate(z, h, steps)

    def step_batch(self, Z, h):
        """Return the batch (B, p) one step of size h after Z."""
        f, s = self.field, len(self.b)
        K = np.empty((s,) + Z.shape)
        K[0] = f(Z)
        flat = K.reshape(s, -1)
        for i in range(1, s):
            K[i] = f(Z + (h * self.A[i, :i] @ flat[:i]).reshape(Z.shape))
        return Z + (h * self.b @ flat).reshape(Z.shape)


class RK4(ExplicitRungeKutta):
    """Classic fourth-order Runge-Kutta."""

    name = "rk4"
    order = 4
    A = np.array([[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0],
                  [0.0, 0.0, 1.0, 0.0]])
    b = np.array([1.0, 2.0, 2.0, 1.0]) / 6.0


def _dop853_tableau():
    from scipy.integrate._ivp import dop853_coefficients as dp
    s = dp.N_STAGES
    return dp.A[:s, :s].copy(), dp.B.copy()


class RK8(ExplicitRungeKutta):
    """Dormand-Prince order 8 (12 stages, the propagating formula of DOP853), fixed step."""

    name = "rk8"
    order = 8

    def __init__(self, system):
        # read from scipy when first used: importing scipy.integrate costs a node ~0.2 s
        if not RK8.b.size:
            RK8.A, RK8.b = _dop853_tableau()
        super().__init__(system)

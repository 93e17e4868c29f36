"""The interface every fixed-step method implements."""

from __future__ import annotations

from functools import partial

import numpy as np


class FixedStepMethod:
    """A one-step method for dz/dt = v(z) on the reduced space (eq. 4.1).

    Subclasses set ``name`` (the ``integration.method`` value), ``order`` and
    implement :meth:`step_batch`, one step of a batch (B, p) of numpy states, and
    :meth:`step_tuple`, the same step for one state held as a tuple of floats on
    code generated beside it (the node's and the single trajectory's path: no
    numpy call per step).  :meth:`step` takes either.  :meth:`force` holds a
    generalized force over the steps that follow (zero-order hold): both paths
    then integrate dz/dt = v(z) + b, with b constant over a step.
    """

    name = ""
    order = 0
    #: Batch rows integrated together by :meth:`integrate`.
    chunk = 1024

    def __init__(self, system):
        self.system = system
        self.force(None)

    def force(self, reduced):
        """Hold the reduced force (p values, :meth:`EPSSystem.reduced_force`), or None.

        Unforced, the steps call the system's own field: a zero force costs nothing.
        """
        system = self.system
        if reduced is None:
            self.forcing = None
            self.field_tuple, self.field = system.field_tuple, system.field
        else:
            self.forcing = tuple(float(x) for x in reduced)
            self.field_tuple = partial(system.forced_field_tuple, b=self.forcing)
            self.field = partial(system.field, b=np.array(self.forcing))

    def force_each(self, reduced):
        """Hold one reduced force per member of a batch, (B, p), over the batch steps that follow.

        A noisy ensemble's members each take their own draw.  Every batch field
        call of a step is made on whole copies of the batch, member index inner
        (stage-major), so the force is tiled onto the rows.  The one-state path
        is not forced this way: :meth:`force` is that path's.
        """
        system, b = self.system, np.asarray(reduced, dtype=float)
        tiled = {1: b}      # the force on k copies of the batch, made once per k

        def field(Z):
            copies = Z.shape[0] // b.shape[0]
            if copies not in tiled:
                tiled[copies] = np.tile(b, (copies, 1))
            return system.field(Z) + tiled[copies]

        self.forcing, self.field_tuple, self.field = None, None, field

    def step(self, z, h):
        """Return the state one step of size h after z (one state (p,) or a batch (B, p))."""
        z = np.asarray(z, dtype=float)
        if z.ndim == 1:
            return np.array(self.step_tuple(tuple(z.tolist()), h))
        return self.step_batch(z, h)

    def step_batch(self, Z, h):
        """Return the batch (B, p) one step of size h after Z (numpy)."""
        raise NotImplementedError

    def step_tuple(self, z, h):
        """Return the state (a tuple) one step of size h after the tuple z."""
        raise NotImplementedError

    def path(self, z, h, steps, noise=None, compiled=True):
        """Return every state of ``steps`` steps from each row of z: (B, steps + 1, p).

        ``noise`` (B, steps, p), optional: a reduced force per row and step, added to
        the held one (:meth:`force`), as a noisy ensemble draws it.  With numba
        installed (and ``compiled``) the whole run is one compiled loop
        (:mod:`.path_kernel`, the same method to rounding); otherwise, or when its
        sweeps stop contracting, the method's own steps, one call per step.
        """
        Z = np.array(z, dtype=float, ndmin=2)
        steps = int(steps)
        if noise is not None:
            noise = np.ascontiguousarray(noise, dtype=float).reshape(Z.shape[0], steps, -1)
        kernel = self._path_kernel() if compiled else None
        if kernel is not None:
            held = np.zeros(Z.shape[1]) if self.forcing is None else np.array(self.forcing)
            out, row, _ = kernel(np.ascontiguousarray(Z), float(h), steps, self.A, self.b,
                                 bool(np.triu(self.A).any()), self.system.Q_pairs,
                                 *(np.ascontiguousarray(i) for i in self.system.pairs),
                                 self.system.D, held, np.zeros((0, 0, 0)) if noise is None
                                 else noise, getattr(self, "max_sweeps", 0))
            if row < 0:
                return out
        return self._python_path(Z, float(h), steps, noise)

    def _path_kernel(self):
        """Return the compiled path of this method's tableau, or None (no numba, no tableau)."""
        from .compiled import path_kernel
        return path_kernel() if getattr(self, "A", None) is not None else None

    def _python_path(self, Z, h, steps, noise):
        """Return :meth:`path` by the method's own steps (one Python call per step)."""
        out = np.empty((Z.shape[0], steps + 1, Z.shape[1]))
        out[:, 0] = Z
        held = self.forcing
        base = 0.0 if held is None else np.array(held)
        single = Z.shape[0] == 1 and noise is None
        zt = tuple(Z[0].tolist())
        try:
            for k in range(steps):
                if single:
                    zt = self.step_tuple(zt, h)
                    out[0, k + 1] = zt
                    continue
                if noise is not None:
                    self.force_each(noise[:, k] + base)
                Z = self.step_batch(Z, h)
                out[:, k + 1] = Z
        finally:
            if noise is not None:
                self.force(held)
        return out

    def integrate(self, z, h, steps):
        """Return the state after ``steps`` steps (no intermediate output)."""
        z = np.asarray(z, dtype=float)
        if z.ndim == 1:
            zt, step = tuple(z.tolist()), self.step_tuple
            for _ in range(int(steps)):
                zt = step(zt, h)
            return np.array(zt)
        # a cache-sized chunk at a time: arrays of ~10^4 states cost more in fresh
        # memory than in arithmetic
        out = np.empty_like(z)
        for start in range(0, z.shape[0], self.chunk):
            zc = z[start:start + self.chunk]
            for _ in range(int(steps)):
                zc = self.step_batch(zc, h)
            out[start:start + self.chunk] = zc
        return out

"""Theorems 1-3 and Corollaries 1-2 on random systems, and completeness of the SLSM search."""

import numpy as np
import pytest
from random_systems import random_system

from eps_ros.dynamics.steady_motions import steady_motions


def newton_lines(sysm, rng, starts=300):
    """Independent search: damped Newton on [v(z) = 0, |z| = 1] from random starts."""
    found = []
    for _ in range(starts):
        z = rng.standard_normal(sysm.p)
        z /= np.linalg.norm(z)
        for _ in range(60):
            res = np.concatenate([sysm.field(z), [z @ z - 1]])
            J = np.vstack([sysm.jacobian(z), 2 * z])
            dz = np.linalg.lstsq(J, -res, rcond=None)[0]
            z = z + dz
            if np.abs(dz).max() < 1e-14:
                break
        if np.abs(sysm.field(z)).max() < 1e-10:
            z /= np.linalg.norm(z)
            if not any(min(np.linalg.norm(z - f), np.linalg.norm(z + f)) < 1e-6 for f in found):
                found.append(z)
    return found


@pytest.mark.parametrize("p", [2, 3, 4, 5, 6])
def test_theorems_on_random_systems(p):
    rng = np.random.default_rng(100 + p)
    for trial in range(4):
        sysm = random_system(rng, p)
        steady = steady_motions(sysm)
        lines = steady.lines
        for line in lines:
            # each line really is steady and has energy 1 at its direction
            assert np.abs(sysm.field(line.z)).max() < 1e-10 * (1 + np.abs(sysm.Q).max())
            assert abs(sysm.energy(line.z) - 1.0) < 1e-12
            # (4.6): A z0 = 0
            assert np.abs(sysm.jacobian(line.z) @ line.z).max() < 1e-9
            # Theorem 2: the spectrum at mu z0 is mu times the spectrum at z0
            for mu in (2.5, -0.7):
                eig_mu = np.sort_complex(np.linalg.eigvals(sysm.jacobian(mu * line.z)))
                np.testing.assert_allclose(eig_mu, np.sort_complex(mu * line.eigenvalues),
                                           atol=1e-9)
            assert (line.unstable_reversed, line.stable_reversed) == (line.stable, line.unstable)
        if p == 2:
            assert steady.all_steady or len(lines) == 1          # Theorem 1
        if steady.index_sum is not None:
            assert steady.index_sum == 1 + (-1) ** (p + 1)       # Theorem 3
        if p % 2 == 1:
            assert len(lines) >= 1                               # Corollary 1
            if steady.index_sum is not None:
                assert len(lines) % 2 == 1                       # Corollary 2
                assert len(lines) <= 2 ** (p - 1) - 1
        # completeness: an independent Newton search finds nothing the homotopy missed
        if p <= 4:
            for z in newton_lines(sysm, rng):
                assert any(min(np.linalg.norm(z - s.z / np.linalg.norm(s.z)),
                               np.linalg.norm(z + s.z / np.linalg.norm(s.z))) < 1e-6
                           for s in lines), f"p={p} trial={trial}: missed SLSM {z}"


def test_three_slsms_occur_for_p3():
    """p = 3 has one or three SLSMs; an asymmetric Euler top has three (Section 4)."""
    from eps_ros.dynamics.eps_system import EPSSystem
    from eps_ros.dynamics.lie_algebra import LieAlgebra
    rng = np.random.default_rng(5)
    a = rng.standard_normal((3, 3))
    q, _ = np.linalg.qr(a)
    inertia = q @ np.diag([1.0, 2.5, 4.0]) @ q.T     # principal axes off the coordinates
    steady = steady_motions(EPSSystem(LieAlgebra.so(3), inertia))
    assert len(steady.lines) == 3
    axes = np.linalg.eigh(inertia)[1].T
    for line in steady.lines:
        d = line.omega / np.linalg.norm(line.omega)
        assert min(1 - abs(d @ ax) for ax in axes) < 1e-12

"""Random conservative EPS systems on several Lie algebras, for property tests."""

import numpy as np

from eps_ros.dynamics.eps_system import EPSSystem
from eps_ros.dynamics.lie_algebra import LieAlgebra


def se3_algebra():
    """e(3): rotations and translations of R^3 as 4x4 homogeneous matrices."""
    from eps_ros.dynamics.lie_algebra import hat3
    mats = []
    for e in np.eye(3):
        m = np.zeros((4, 4))
        m[:3, :3] = hat3(e)
        mats.append(m)
    for i in range(3):
        m = np.zeros((4, 4))
        m[i, 3] = 1.0
        mats.append(m)
    return LieAlgebra.from_basis(mats, name="se3")


def random_spd(rng, n):
    a = rng.standard_normal((n, n))
    return a @ a.T + 0.5 * np.eye(n)


ALGEBRAS = {
    3: [lambda: LieAlgebra.so(3), LieAlgebra.se2],
    6: [lambda: LieAlgebra.so(4), se3_algebra],
    10: [lambda: LieAlgebra.so(5)],
}


def random_system(rng, p, algebra=None):
    """A random conservative EPS system with p degrees of freedom."""
    if algebra is None:
        n = min(k for k in ALGEBRAS if k > p)
        choices = ALGEBRAS[n]
        algebra = choices[rng.integers(len(choices))]()
    n = algebra.n
    A = rng.standard_normal((n - p, n)) if n > p else None
    return EPSSystem(algebra, random_spd(rng, n), A)

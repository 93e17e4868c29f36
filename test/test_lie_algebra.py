import numpy as np
import pytest

from eps_ros.dynamics.errors import ModelError
from eps_ros.dynamics.lie_algebra import LieAlgebra


def test_se2_structure_constants_are_eq_2_1():
    c = LieAlgebra.se2().c  # order (xi, eta, phi)
    expected = np.zeros((3, 3, 3))
    expected[0, 2, 1], expected[2, 0, 1] = -1.0, 1.0   # [X_xi, X_phi] = -X_eta
    expected[1, 2, 0], expected[2, 1, 0] = 1.0, -1.0   # [X_eta, X_phi] = X_xi
    np.testing.assert_array_equal(c, expected)         # [X_xi, X_eta] = 0


def test_so3_is_the_cross_product():
    alg = LieAlgebra.so(3)
    rng = np.random.default_rng(1)
    for _ in range(10):
        x, y = rng.standard_normal((2, 3))
        np.testing.assert_allclose(alg.bracket(x, y), np.cross(x, y), atol=1e-14)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_son_dimension_and_jacobi(n):
    alg = LieAlgebra.so(n)
    assert alg.n == n * (n - 1) // 2
    assert np.abs(alg.jacobi_residual()).max() < 1e-13
    # matrix commutator of coordinates equals the bracket from the structure constants
    rng = np.random.default_rng(n)
    x, y = rng.standard_normal((2, alg.n))
    X, Y = alg.matrix(x), alg.matrix(y)
    np.testing.assert_allclose(alg.matrix(alg.bracket(x, y)), X @ Y - Y @ X, atol=1e-13)


def test_jacobi_violation_is_named():
    c = np.zeros((3, 3, 3))
    # antisymmetric but not Lie: [e1,e2] = e1, [e2,e3] = e2, [e3,e1] = e3 -> Jacobi fails
    for (i, j, k) in [(0, 1, 0), (1, 2, 1), (2, 0, 2)]:
        c[i, j, k], c[j, i, k] = 1.0, -1.0
    with pytest.raises(ModelError, match="Jacobi"):
        LieAlgebra(c)


def test_antisymmetry_violation_is_named():
    c = np.zeros((2, 2, 2))
    c[0, 1, 0] = 1.0
    with pytest.raises(ModelError, match="antisymmetric"):
        LieAlgebra(c)


def test_non_closed_basis_is_refused():
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0, 0.0], [1.0, 0.0]])   # [a, b] = diag(1, -1) is outside span{a, b}
    with pytest.raises(ModelError, match="not closed"):
        LieAlgebra.from_basis([a, b])


def test_dependent_basis_is_refused():
    a = np.array([[0.0, 1.0], [-1.0, 0.0]])
    with pytest.raises(ModelError, match="linearly dependent"):
        LieAlgebra.from_basis([a, 2 * a])

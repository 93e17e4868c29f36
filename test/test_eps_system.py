"""The engine's field against the paper's explicit equations, at random points."""

import numpy as np
import pytest

from eps_ros.dynamics import catalog
from eps_ros.dynamics.eps_system import EPSSystem
from eps_ros.dynamics.lie_algebra import LieAlgebra
from eps_ros.paper.systems import sleigh


def test_euler_equations_from_1_3(rng):
    for _ in range(5):
        a = rng.standard_normal((3, 3))
        inertia = a @ a.T + np.eye(3)
        sysm = EPSSystem(LieAlgebra.so(3), inertia)
        w = rng.standard_normal(3)
        # Euler: I dw/dt = (I w) x w
        expected = np.linalg.solve(inertia, np.cross(inertia @ w, w))
        np.testing.assert_allclose(sysm.full_omega(sysm.field(sysm.reduce_omega(w))), expected,
                                   rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("eta", [0.0, 0.23, -0.4])
def test_chaplygin_sleigh_is_eq_2_5(rng, eta):
    m, J0, xi = 1.7, 0.35, 0.6
    sysm = sleigh(J0, xi, eta, m).system
    J = J0 + m * (xi**2 + eta**2)
    for _ in range(10):
        u, w = rng.standard_normal(2)
        # (2.5): du - eta dw = xi w^2 ; J dw - m eta du = -m xi u w
        M = np.array([[1.0, -eta], [-m * eta, J]])
        du, dw = np.linalg.solve(M, [xi * w * w, -m * xi * u * w])
        omega = np.array([u, 0.0, w])
        got = sysm.full_omega(sysm.field(sysm.reduce_omega(omega)))
        np.testing.assert_allclose(got, [du, 0.0, dw], rtol=1e-12, atol=1e-13)
        # the multiplier from the second equation of (2.4):
        # d/dt(dT/dv) = -w dT/du + lambda,  dT/dv = m (v + w xi), dT/du = m (u - w eta)
        lam = m * xi * dw + w * m * (u - w * eta)
        np.testing.assert_allclose(sysm.reaction(sysm.reduce_omega(omega)), [0.0, lam, 0.0],
                                   atol=1e-12)
        np.testing.assert_allclose(sysm.multipliers(sysm.reduce_omega(omega)), [lam], atol=1e-12)


@pytest.mark.parametrize("eta", [0.0, 0.3])
def test_friction_sleigh_is_eq_3_2(rng, eta):
    m, J0, xi, k = 1.3, 0.4, -0.5, 2.5
    sysm = sleigh(J0, xi, eta, m, friction=k).system
    J = J0 + m * (xi**2 + eta**2)
    for _ in range(10):
        u, v, w = rng.standard_normal(3)
        M = np.array([[1.0, 0.0, -eta], [0.0, 1.0, xi], [-eta, xi, J / m]])
        rhs = [w * v + xi * w * w, -w * u + eta * w * w - k / m * v, -w * (xi * u + eta * v)]
        expected = np.linalg.solve(M, rhs)
        got = sysm.field(np.array([u, v, w]))
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-13)
        z = np.array([u, v, w])
        np.testing.assert_allclose(sysm.dissipation_rate(z), -k * v * v, rtol=1e-12)
        # dT/dt along the field equals -k v^2 (Section 3)
        np.testing.assert_allclose(z @ sysm.M @ sysm.field(z), -k * v * v, rtol=1e-10)


def test_reaction_is_normal_to_constraints_and_batch_matches_single(rng):
    from random_systems import random_system
    sysm = random_system(rng, 3)
    Z = rng.standard_normal((20, sysm.p))
    R = sysm.reaction(Z)
    # A^T lambda lies in the row space of A: orthogonal to ker A
    np.testing.assert_allclose(R @ sysm.N, 0.0, atol=1e-11)
    for k in range(3):
        np.testing.assert_allclose(sysm.field(Z)[k], sysm.field(Z[k]), rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(sysm.jacobian(Z)[k], sysm.jacobian(Z[k]), atol=1e-13)
    # energy conserved by the field (1.5): z.M v(z) = 0
    np.testing.assert_allclose(np.einsum("bi,ij,bj->b", Z, sysm.M, sysm.field(Z)), 0.0,
                               atol=1e-11)


def test_jacobian_is_the_derivative(rng):
    from random_systems import random_system
    sysm = random_system(rng, 4)
    z = rng.standard_normal(sysm.p)
    h = 1e-6
    fd = np.array([(sysm.field(z + h * e) - sysm.field(z - h * e)) / (2 * h)
                   for e in np.eye(sysm.p)]).T
    np.testing.assert_allclose(sysm.jacobian(z), fd, rtol=1e-7, atol=1e-8)


def test_projection_is_the_impulse_response():
    sysm = catalog.build({"system": "suslov"}).system
    w = np.array([0.3, -0.2, 0.9])
    wp = sysm.project(w)
    assert abs(sysm.constraints @ wp).max() < 1e-14
    # the momentum jump I (wp - w) is a constraint impulse A^T mu
    jump = sysm.inertia @ (wp - w)
    np.testing.assert_allclose(np.cross(jump, sysm.constraints[0]), 0.0, atol=1e-14)

"""The paper's systems: each printed result checked against the general engine.

Where the printed statement does not hold under the paper's own equations the
test encodes the derived one (docs/paper.md has the derivations).
"""

import numpy as np
import pytest

from eps_ros.dynamics import catalog
from eps_ros.dynamics.eps_system import EPSSystem
from eps_ros.dynamics.lie_algebra import LieAlgebra
from eps_ros.dynamics.simulation import Simulation
from eps_ros.dynamics.steady_motions import steady_motions
from eps_ros.paper.claims import friction_polynomial, printed_polynomial, random_suslov
from eps_ros.paper.systems import sleigh as sleigh_model
from eps_ros.paper.systems import suslov


def test_suslov_steady_set_is_eq_1_8(rng):
    for _ in range(10):
        inertia, a = random_suslov(rng)
        steady = steady_motions(suslov(inertia, a).system)
        assert len(steady.lines) == 1
        d = np.cross(a, inertia @ a)
        w = steady.lines[0].omega
        # omega_0 = mu a x Ia
        np.testing.assert_allclose(np.cross(w, d), 0.0, atol=1e-12 * np.linalg.norm(d))
        mu = (w @ d) / (d @ d)
        nonzero = max(steady.lines[0].eigenvalues, key=abs).real
        # printed: unstable for mu > 0.  Under (1.6) itself the half-line mu > 0 is
        # the asymptotically stable one: the eigenvalue has the sign of -mu.
        assert steady.lines[0].asymptotically_stable
        assert np.sign(nonzero) == -np.sign(mu)


def test_suslov_eigenvalue_closed_form():
    # I = [[I1,0,I13],[0,I2,I23],[I13,I23,I3]], a = e3: lambda = -mu (I13^2/I1 + I23^2/I2)
    I1, I2, I3, I13, I23 = 2.0, 3.0, 4.0, 1.0, 0.8
    inertia = np.array([[I1, 0, I13], [0, I2, I23], [I13, I23, I3]])
    line = steady_motions(suslov(inertia, [0, 0, 1]).system).lines[0]
    mu = line.omega[1] / I13          # omega_0 = mu (-I23, I13, 0)
    np.testing.assert_allclose(line.omega[0], -mu * I23, rtol=1e-13)
    expected = -mu * (I13**2 / I1 + I23**2 / I2)
    np.testing.assert_allclose(max(line.eigenvalues, key=abs).real, expected, rtol=1e-12)


def test_suslov_asymptotics_eq_1_7(rng):
    inertia, a = random_suslov(rng)
    model = suslov(inertia, a)
    w_stable = steady_motions(model.system).lines[0].omega
    w0 = model.system.project(rng.standard_normal(3))
    fwd = Simulation(model, dt=0.01, initial_omega=w0)
    bwd = Simulation(model, dt=-0.01, initial_omega=w0)
    fwd.step(20000)
    bwd.step(20000)
    # same energy on the whole orbit: the limits are +-omega_0 scaled to T(w0)
    scale = np.sqrt(fwd.energy)
    np.testing.assert_allclose(fwd.omega, scale * w_stable, atol=1e-8)
    np.testing.assert_allclose(bwd.omega, -scale * w_stable, atol=1e-8)


def test_suslov_degenerate_case_all_motions_steady():
    inertia = np.diag([1.0, 2.0, 3.0])
    model = suslov(inertia, [0, 0, 1])     # I a = 3 a
    steady = steady_motions(model.system)
    assert steady.all_steady and steady.lines == [] and steady.index_sum is None
    sim = Simulation(model, dt=0.01, initial_omega=[0.3, -0.7, 0.0])
    sim.step(1000)
    np.testing.assert_allclose(sim.omega, [0.3, -0.7, 0.0], atol=1e-15)



@pytest.mark.parametrize("xi,eta", [(0.4, 0.0), (-0.6, 0.3), (0.5, -0.25)])
def test_sleigh_stability_sign(xi, eta):
    m, J0 = 1.3, 0.3
    line = steady_motions(sleigh_model(J0, xi, eta, m).system).lines[0]
    u0 = line.omega[0]
    np.testing.assert_allclose(line.omega[1:], 0.0, atol=1e-14)   # u = u0, omega = 0
    assert line.asymptotically_stable and xi * u0 > 0             # stable iff xi u0 > 0
    nonzero = max(line.eigenvalues, key=abs).real
    np.testing.assert_allclose(nonzero, -m * xi * u0 / (J0 + m * xi**2), rtol=1e-12)


@pytest.mark.parametrize("J0,xi,eta", [(0.3, 0.4, 0.0), (0.3, 0.4, 0.15), (1.0, -0.5, 0.4)])
def test_sleigh_total_turn_is_pi_A(J0, xi, eta):
    m = 1.0
    model = sleigh_model(J0, xi, eta, m)
    # start on the unstable half-line (xi u < 0) with a tiny turning rate
    sim = Simulation(model, dt=0.01, initial_omega=[-np.sign(xi), 0.0, 1e-9])
    sim.step(12000)
    A = np.sqrt(1.0 + J0 / (m * xi**2))
    assert sim.omega[0] * xi > 0                         # it turned itself around
    np.testing.assert_allclose(abs(sim.pose.yaw), np.pi * A, rtol=1e-7)




@pytest.mark.parametrize("eta", [0.0, 0.35])
def test_friction_characteristic_polynomial(eta):
    m, J0, xi, k = 1.3, 0.4, 0.5, 3.0
    sysm = sleigh_model(J0, xi, eta, m, friction=k).system
    for u0 in (1.2, -0.8):
        eig = np.linalg.eigvals(sysm.jacobian(np.array([u0, 0.0, 0.0])))
        roots = np.roots(friction_polynomial(m, J0, xi, u0, k))
        np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(roots), atol=1e-12)
        printed = np.roots(printed_polynomial(m, J0, xi, u0, k))
        assert np.abs(np.sort_complex(eig) - np.sort_complex(printed)).max() > 0.1
        # stable iff xi u0 > 0, as printed
        assert (np.max(eig.real) > 1e-12) == (xi * u0 < 0)


def test_friction_large_k_limits():
    m, J0, xi, u0 = 1.3, 0.4, 0.5, 1.1
    lam2_limit = -m * xi * u0 / (J0 + m * xi**2)       # (3.5)
    prev = None
    for k in (1e2, 1e3, 1e4):
        sysm = sleigh_model(J0, xi, 0.0, m, friction=k).system
        eig = np.sort(np.linalg.eigvals(sysm.jacobian(np.array([u0, 0.0, 0.0]))).real)
        lam3, lam2, lam1 = eig
        assert abs(lam1) < 1e-9
        err = abs(lam2 - lam2_limit)
        assert err < 5.0 / k                           # O(1/k)
        if prev is not None:
            assert err < prev / 5
        prev = err
        # lambda_3 = -(J0 + m xi^2) k / (J0 m) + O(1)
        assert abs(lam3 + (J0 + m * xi**2) * k / (J0 * m)) < 5.0
    # the nonholonomic sleigh's eigenvalue is the limit (3.5)
    line = steady_motions(sleigh_model(J0, xi, 0.0, m).system).lines[0]
    scale = u0 / line.omega[0]
    np.testing.assert_allclose(scale * max(line.eigenvalues, key=abs).real, lam2_limit,
                               rtol=1e-12)


def test_euler_top_three_slsms_and_indices():
    I1, I2, I3 = 1.0, 2.0, 3.0
    steady = steady_motions(EPSSystem(LieAlgebra.so(3), np.diag([I1, I2, I3])))
    assert len(steady.lines) == 3
    by_axis = {int(np.argmax(np.abs(s.omega))): s for s in steady.lines}
    assert set(by_axis) == {0, 1, 2}
    # rotation about the middle axis is a saddle: real pair +-w sqrt((I2-I1)(I3-I2)/(I1 I3))
    mid = by_axis[1]
    w = np.sqrt(2.0 / I2)
    lam = w * np.sqrt((I2 - I1) * (I3 - I2) / (I1 * I3))
    np.testing.assert_allclose(sorted(mid.eigenvalues.real), [-lam, 0.0, lam], atol=1e-12)
    assert (mid.unstable, mid.stable, mid.index) == (1, 1, -2)
    for axis in (0, 2):
        s = by_axis[axis]
        assert (s.unstable, s.stable, s.index) == (0, 0, 2)   # centres
        assert np.abs(s.eigenvalues.real).max() < 1e-12
    assert steady.index_sum == 2 == steady.euler_characteristic


@pytest.mark.parametrize("n", [4, 5])
def test_n_dimensional_suslov_reversal(n):
    model = catalog.build({"system": "suslov_son", "suslov_son.n": n})
    sysm = model.system
    assert sysm.p == n - 1
    steady = steady_motions(sysm)
    line = steady.lines[0]
    assert line.asymptotically_stable and line.unstable_reversed == n - 2
    # start just off the unstable half-line -omega_0; it turns itself around to +omega_0
    rng = np.random.default_rng(n)
    w0 = -line.omega + 1e-3 * sysm.project(rng.standard_normal(sysm.n))
    sim = Simulation(model, dt=0.05, initial_omega=w0)
    sim.step(12000)
    scale = np.sqrt(sim.energy)
    np.testing.assert_allclose(sim.omega, scale * line.omega, atol=1e-6)
    assert sim.pose.drift() < 1e-12


def test_the_euler_tops_default_start_is_off_the_separatrix_and_keeps_flipping():
    """|m|^2 / 2T differs from I_2 (the separatrix), and the top flips again and again.

    On the separatrix the motion would approach the opposite middle-axis rotation and
    stay there but for rounding; near it the orbit is periodic: a flip every half period.
    """
    from eps_ros import dynamics as eps
    model = eps.catalog_model("euler_top")
    inertia = model.system.inertia
    path = eps.trajectory(model, 120.0)
    w = path.omega[0]
    ratio = (w @ inertia @ inertia @ w) / (w @ inertia @ w)
    assert abs(ratio - 2.0) > 1e-5
    flips = [e for e in eps.reversal_events(path) if e.kind == "flip"]
    assert len(flips) >= 5
    assert all(e.half.stability == "unstable" for e in flips)

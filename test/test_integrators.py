"""Energy conservation, convergence order and group drift of the integrators."""

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from eps_ros.dynamics import catalog
from eps_ros.dynamics.errors import ModelError
from eps_ros.dynamics.group import quat_to_matrix
from eps_ros.dynamics.integrators import METHODS, make_method
from eps_ros.dynamics.integrators.compiled import MIN_WORK, ensemble_kernel
from eps_ros.dynamics.simulation import Simulation

REPO = Path(__file__).resolve().parents[1]
CONSERVATIVE = ["suslov", "chaplygin_sleigh", "euler_top", "suslov_son", "custom"]


def model(name):
    params = {"system": name}
    if name == "custom":
        params["custom.file"] = "config/systems/heisenberg_sleigh.yaml"
    return catalog.build(params)


@pytest.mark.parametrize("name", CONSERVATIVE)
def test_gauss_conserves_energy_over_1e5_steps(name):
    sysm = model(name).system
    rng = np.random.default_rng(7)
    z = rng.standard_normal((4, sysm.p))
    z /= np.sqrt(sysm.energy(z))[:, None]
    method = make_method("gauss4", sysm)
    # 1e5 steps, each exact to rounding: drift is a random walk of ~eps per step; on the
    # single-state path the node runs (its numpy twin is the same to rounding: test_kernels),
    # and 1e4 steps of the batch path on all four at once
    state = tuple(map(float, z[0]))
    for _ in range(100_000):
        state = method.step_tuple(state, 0.01)
    assert abs(sysm.energy(np.array(state)) - 1.0) < 1e-12
    z = method.integrate(z, 0.01, 10_000)
    assert np.abs(sysm.energy(z) - 1.0).max() < 1e-12


def reference(sysm, z0, T):
    sol = solve_ivp(lambda t, z: sysm.field(z), (0, T), z0, method="DOP853",
                    rtol=1e-13, atol=1e-15)
    return sol.y[:, -1]


@pytest.mark.parametrize("method,order", [("gauss4", 4), ("rk4", 4), ("gauss6", 6), ("rk8", 8)])
def test_convergence_order(method, order):
    sysm = model("euler_top").system
    z0 = np.array([0.3, 1.0, 0.4])
    T = 4.0
    ref = reference(sysm, z0, T)
    # step sizes in the asymptotic range, above rounding
    hs = {4: [0.2, 0.1, 0.05], 6: [0.4, 0.2, 0.1], 8: [0.8, 0.4, 0.2]}[order]
    errs = []
    for h in hs:
        z = make_method(method, sysm).integrate(z0, h, round(T / h))
        errs.append(np.abs(z - ref).max())
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(rates - order) < 0.35), (errs, rates)


def test_every_method_is_documented_and_an_unknown_one_is_refused_with_the_list():
    # the parameter's description and the manual's table name exactly the methods there are
    described = catalog.PARAMETER_BY_NAME["integration.method"].description
    manual = next(line for line in (REPO / "docs" / "ros.md").read_text().splitlines()
                  if line.startswith("| `integration.method`"))
    for text in (described, manual):
        assert set(re.findall(r"\b(?:gauss|rk)\d\b", text)) == set(METHODS), text
    with pytest.raises(ModelError) as info:
        make_method("rk45", model("suslov").system)
    assert all(name in str(info.value) for name in METHODS)


def test_batch_equals_single():
    sysm = model("suslov_son").system
    rng = np.random.default_rng(3)
    Z = rng.standard_normal((5, sysm.p))
    for name in METHODS:
        m = make_method(name, sysm)
        batch = m.step(Z, 0.05)
        for k in range(5):
            np.testing.assert_allclose(batch[k], m.step(Z[k], 0.05), rtol=1e-13, atol=1e-15)


def test_large_step_falls_back_to_newton():
    sysm = model("euler_top").system
    z0 = np.array([3.0, 10.0, 4.0])
    m = make_method("gauss4", sysm)
    z1 = m.step(z0, 0.15)   # h L ~ 2: the fixed-point sweep cannot contract
    assert abs(sysm.energy(z1) - sysm.energy(z0)) < 1e-12 * sysm.energy(z0)


def attitude_reference(sysm, w0, T):
    """Integrate omega and the rotation matrix together with tight tolerances."""
    def rhs(t, y):
        w, R = y[:3], y[3:].reshape(3, 3)
        wx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        return np.concatenate([sysm.field(w), (R @ wx).ravel()])
    sol = solve_ivp(rhs, (0, T), np.concatenate([w0, np.eye(3).ravel()]), method="DOP853",
                    rtol=1e-13, atol=1e-15)
    return sol.y[3:, -1].reshape(3, 3)


def test_attitude_reconstruction_is_fourth_order():
    m = model("euler_top")
    w0 = np.array([0.3, 1.0, 0.4])
    T = 4.0
    R_ref = attitude_reference(m.system, w0, T)
    errs = []
    for h in (0.2, 0.1, 0.05):
        sim = Simulation(m, method="gauss4", dt=h, initial_omega=w0)
        sim.step(round(T / h))
        errs.append(np.abs(quat_to_matrix(sim.pose.q) - R_ref).max())
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(rates - 4) < 0.4), (errs, rates)


def test_planar_pose_matches_eq_2_5_12():
    m = model("chaplygin_sleigh")
    sysm = m.system
    w0 = np.array([-1.0, 0.0, 0.5])
    T = 6.0

    def rhs(t, y):
        z, phi = y[:2], y[4]
        u, _, w = sysm.full_omega(z)
        return np.concatenate([sysm.field(z), [u * np.cos(phi), u * np.sin(phi), w]])
    z0 = sysm.reduce_omega(w0)
    sol = solve_ivp(rhs, (0, T), np.concatenate([z0, [0, 0, 0]]), method="DOP853",
                    rtol=1e-13, atol=1e-15)
    sim = Simulation(m, dt=0.01, initial_omega=w0)
    sim.step(600)
    np.testing.assert_allclose(sim.pose.values(), sol.y[2:, -1], atol=1e-8)


@pytest.mark.parametrize("name", ["suslov", "euler_top", "suslov_son"])
def test_group_drift_below_1e_12(name):
    sim = Simulation(model(name), dt=0.01)
    sim.step(20_000)
    assert sim.pose.drift() < 1e-12



def test_state_between_steps_is_interpolated_to_order_4_on_the_energy_level():
    m = model("euler_top")
    w0 = np.array([0.3, 1.0, 0.4])
    sysm = m.system
    sol = solve_ivp(lambda t, z: sysm.field(z), (0, 3.0), w0, method="DOP853", rtol=1e-13,
                    atol=1e-14, dense_output=True)
    sampled = Simulation(m, dt=0.01, initial_omega=w0)
    gridded = Simulation(m, dt=0.01, initial_omega=w0)
    energy = sampled.energy
    for t in np.arange(0.0013, 3.0, 0.0173):
        sampled.advance_to(t)
        assert sampled.t == t
        np.testing.assert_allclose(sampled.omega, sol.sol(t), atol=1e-9)
        assert abs(sampled.energy - energy) < 1e-14
        assert sampled.pose.drift() < 1e-15
    # latest_step: a call that completes a step shows that step, at its own time
    other = Simulation(m, dt=0.01, initial_omega=w0)
    other.advance_to(0.0137, latest_step=True)
    assert other.t == 0.01
    other.advance_to(0.0161, latest_step=True)            # no step completed: interpolated
    assert other.t == 0.0161
    # sampling does not disturb the grid: same state as whole steps, bit for bit
    sampled.advance_to(3.0)
    gridded.step(300)
    assert sampled.t == gridded.t == 3.0
    np.testing.assert_array_equal(sampled.z, gridded.z)
    assert sampled.pose.values() == gridded.pose.values()


def test_pose_between_steps_follows_the_reference_attitude():
    m = model("euler_top")
    w0 = np.array([0.3, 1.0, 0.4])
    sim = Simulation(m, dt=0.01, initial_omega=w0)
    for t in (0.505, 1.2345, 2.0071):
        sim.advance_to(t)
        R = attitude_reference(m.system, w0, t)
        np.testing.assert_allclose(quat_to_matrix(sim.pose.q), R, atol=1e-9)


@pytest.mark.parametrize("name", ["rk4", "rk8"])
@pytest.mark.parametrize("system", ["euler_top", "caratheodory_sleigh", "suslov_son"])
def test_compiled_ensemble_is_the_numpy_batch_to_rounding(name, system):
    """The numba loop (integrators/compiled.py) against step_batch, with friction too."""
    sysm = catalog.build(catalog.defaults() | {"system": system}).system
    method = make_method(name, sysm)
    kernel = ensemble_kernel(method)
    assert kernel is not None                       # numba is in the test extra
    Z = np.random.default_rng(2).standard_normal((64, sysm.p))
    expected = Z.copy()
    for _ in range(50):
        expected = method.step_batch(expected, 0.02)
    np.testing.assert_allclose(kernel(Z, 0.02, 50), expected, rtol=1e-12, atol=1e-13)
    # integrate() takes the compiled loop for large batches: the same numbers again
    big = np.tile(Z, (700, 1))
    steps = -(-MIN_WORK // len(big))
    out = method.integrate(big, 0.001, steps)
    np.testing.assert_allclose(out[:64], method.integrate(Z, 0.001, steps), rtol=1e-12,
                               atol=1e-13)


def test_between_grid_points_a_substepped_step_is_read_on_its_substeps():
    """|omega| dt ~ 25 with rk4: each step of 0.01 s is split; a time between grid points is
    read off the substep that holds it (state and pose), against a fine grid of 1e-5 s.

    Read off the whole step instead, the state was 18 % and the quaternion 0.68 away.
    """
    m = model("suslov")
    w0 = [2000.0, 1500.0, 0.0]
    coarse = Simulation(m, method="rk4", dt=0.01, initial_omega=w0)
    fine = Simulation(m, method="rk4", dt=1e-5, initial_omega=w0)
    for t in np.arange(0.0037, 0.05, 0.0073):
        coarse.advance_to(t)
        fine.advance_to(t)
        assert coarse.t == t and abs(fine.t - t) < 1e-15
        scale = np.abs(fine.omega).max()
        np.testing.assert_allclose(coarse.omega, fine.omega, atol=1e-3 * scale)
        np.testing.assert_allclose(coarse.pose.q, fine.pose.q, atol=1e-3)
        assert coarse.pose.drift() < 1e-12
    assert coarse.substeps > 5 * 20


def test_quaternion_from_a_rotation_matrix_is_scipys_and_inverts_quat_to_matrix():
    from scipy.spatial.transform import Rotation

    from eps_ros.dynamics.group import quat_from_matrix
    rotations = list(Rotation.random(200, random_state=7).as_matrix()) + [
        np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]),
        np.diag([-1.0, -1.0, 1.0])]
    for R in rotations:
        q = np.array(quat_from_matrix(R))
        assert abs(np.linalg.norm(q) - 1.0) < 1e-15 and q[3] >= 0.0
        np.testing.assert_allclose(quat_to_matrix(q), R, atol=1e-15)
        ref = Rotation.from_matrix(R).as_quat()
        assert min(np.abs(q - ref).max(), np.abs(q + ref).max()) < 1e-15


@pytest.mark.parametrize("name", sorted(METHODS))
@pytest.mark.parametrize("system", ["euler_top", "caratheodory_sleigh", "suslov_son"])
def test_a_compiled_path_is_the_methods_own_steps(name, system):
    """FixedStepMethod.path as one compiled loop gives every state the method's own
    steps give, one Python call each (the path without numba), to rounding: unforced
    on one state, and on a batch with a held force and a force per member and step."""
    sysm = model(system).system
    method = make_method(name, sysm)
    rng = np.random.default_rng(3)
    z = rng.standard_normal((3, sysm.p))
    scale = 1.0 + np.abs(z).max()
    one = method.path(z[0], 0.01, 400)
    assert one.shape == (1, 401, sysm.p)
    np.testing.assert_allclose(one, method.path(z[0], 0.01, 400, compiled=False),
                               rtol=0, atol=1e-13 * scale)
    method.force(0.3 * rng.standard_normal(sysm.p))
    noise = 0.5 * rng.standard_normal((3, 200, sysm.p))
    many = method.path(z, 0.01, 200, noise)
    np.testing.assert_allclose(many, method.path(z, 0.01, 200, noise, compiled=False),
                               rtol=0, atol=1e-12 * scale)
    # the held force is kept after a noisy path
    np.testing.assert_allclose(method.path(z, 0.01, 5)[:, -1], method.integrate(z, 0.01, 5),
                               rtol=0, atol=1e-13 * scale)


def test_a_path_whose_sweeps_stall_is_taken_by_newton():
    """A step too large for the fixed-point sweeps: the compiled path hands the run to the
    method's own steps, whose Newton fallback solves the stage equations."""
    sysm = model("euler_top").system
    method = make_method("gauss4", sysm)
    z = np.array([3.0, 10.0, 4.0])      # h L ~ 2 (test_large_step_falls_back_to_newton)
    path = method.path(z, 0.15, 3)
    expected = z
    for k in range(3):
        expected = method.step_batch(expected[None, :], 0.15)[0]
        np.testing.assert_allclose(path[0, k + 1], expected, rtol=1e-12)

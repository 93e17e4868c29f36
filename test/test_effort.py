"""The command input in the engine: a generalized force u on the right of (1.3), held per step.

Expected values come from physical laws and closed forms, not from the engine:
the energy balance dT/dt = omega . u (integrated by scipy's spline quadrature),
the reaction lying in the span of the constraint covectors, and the damping
torque u = -c I omega, under which T(t) = T(0) exp(-2 c t) (and, held per step,
exactly T(0) (1 - c h)^(2k) on the reduced flow's energy, see below).
"""

import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from eps_ros import dynamics as eps
from eps_ros.dynamics.effort import Effort, labelled_effort
from eps_ros.dynamics.errors import ModelError

SEGMENT = 0.5       # a time-varying command changes every SEGMENT sim seconds


def work_by_segments(t, omega, u, segment):
    """Return the integral of omega . u over [t0, t_end] for u constant on each segment.

    Within a segment omega is smooth: a cubic spline through its samples
    (scipy) integrates omega . u to ~h^4; the segments are summed.
    """
    total, start = 0.0, 0
    power = np.einsum("ij,ij->i", omega, u)
    bounds = [k for k in range(1, len(t)) if np.any(u[k] != u[k - 1])] + [len(t)]
    for stop in bounds:
        # the step that starts at t[stop - 1] still carries the old command
        last = min(stop, len(t) - 1)
        ts, ps = t[start:last + 1], np.append(power[start:last], omega[last] @ u[start])
        total += CubicSpline(ts, ps).integrate(ts[0], ts[-1]) if len(ts) > 3 else \
            np.trapezoid(ps, ts)
        start = stop
    return total


@pytest.mark.parametrize("name", ["euler_top", "chaplygin_sleigh", "suslov"])
@pytest.mark.parametrize("method", ["gauss4", "gauss6", "rk4", "rk8"])
@pytest.mark.parametrize("varying", [False, True], ids=["constant", "varying"])
def test_the_energy_changes_by_the_work_of_the_command(name, method, varying):
    """T(t1) - T(t0) = integral of omega . u dt (rtol 1e-6 at the default dt)."""
    model = eps.catalog_model(name)
    n = model.system.n
    base = np.linspace(0.4, -0.3, n)
    if varying:
        def effort(t, omega):
            j = math.floor(t / SEGMENT + 1e-9)
            return base * math.cos(1.3 * j) + 0.2 * math.sin(0.7 * j)
    else:
        effort = base
    path = eps.trajectory(model, 6.0, method=method, effort=effort)
    work = work_by_segments(path.t, path.omega, path.effort, SEGMENT)
    change = path.energy[-1] - path.energy[0]
    assert abs(work) > 0.1
    assert change == pytest.approx(work, rel=1e-6)


def test_a_damping_command_takes_the_energy_down_as_exp_minus_2ct():
    """u = -c I omega: M dz/dt = N^T F(Nz) - c M z, so dT/dt = -2 c T, T = T(0) e^(-2ct).

    Held per step (zero-order hold) the step multiplies the reduced state's
    own decay by (1 - c h): T_k = T(0) (1 - c h)^(2k) to O(h^2), and it differs
    from the continuous law by exp(-c^2 h t) - 1 ~ -c^2 h t.
    """
    model = eps.catalog_model("suslov")
    inertia, c, h = model.system.inertia, 0.2, 1e-3
    path = eps.trajectory(model, 10.0, dt=h, effort=lambda t, omega: -c * inertia @ omega)
    k = np.round(path.t / h)
    continuous = path.energy[0] * np.exp(-2.0 * c * path.t)
    held = path.energy[0] * (1.0 - c * h) ** (2 * k)
    assert np.max(np.abs(path.energy / held - 1.0)) < 1e-9
    bound = c * c * h * path.t + 1e-12
    assert np.all(np.abs(path.energy / continuous - 1.0) <= 1.01 * bound)
    assert path.energy[-1] == pytest.approx(path.energy[0] * math.exp(-4.0), rel=5e-3)


@pytest.mark.parametrize("name", ["suslov", "chaplygin_sleigh"])
def test_the_constraints_take_up_what_they_forbid(name):
    """A omega = 0 under any u, and A^T lambda stays in the span of the constraint rows."""
    model = eps.catalog_model(name)
    system = model.system
    u = np.arange(1.0, system.n + 1.0)
    path = eps.trajectory(model, 2.0, effort=u, dt=1e-3)
    A = system.constraints
    assert np.max(np.abs(path.omega @ A.T)) < 1e-12
    coefficients = np.linalg.lstsq(A.T, path.reaction.T, rcond=None)[0]
    assert np.max(np.abs(A.T @ coefficients - path.reaction.T)) < 1e-10
    # the momentum equation (1.3) closes: I domega/dt = F(omega) + u + A^T lambda
    rate = np.gradient(path.omega, path.t, axis=0, edge_order=2)[5:-5]
    force = system.unconstrained_force(path.omega) + u + path.reaction
    np.testing.assert_allclose(rate @ system.inertia.T, force[5:-5], atol=1e-4)


def test_a_command_given_between_grid_points_acts_from_the_next_one():
    """Zero-order hold: a command at t = 0.005 changes nothing before t = 0.01."""
    model = eps.catalog_model("euler_top")
    u = [0.5, -0.2, 0.3]
    given = eps.Simulation(model)
    given.advance_to(0.005)
    given.command(u)
    given.step()
    untouched = eps.Simulation(model)
    untouched.step()
    assert given.t == untouched.t == pytest.approx(0.01)
    assert given.z.tolist() == untouched.z.tolist()
    on_grid = eps.Simulation(model)
    on_grid.step()
    on_grid.command(u)
    given.step()
    on_grid.step()
    assert given.z.tolist() == on_grid.z.tolist()
    assert given.applied_effort.u == tuple(u)


def test_the_watchdog_sets_u_to_zero_at_the_first_step_after_the_timeout():
    """hold = 0.255 s: steps starting at 0, ..., 0.25 are forced, the energy is kept after."""
    model = eps.catalog_model("euler_top")
    sim = eps.Simulation(model)
    sim.command([0.5, -0.2, 0.3], hold=0.255)
    energies = []
    for _ in range(60):
        sim.step()
        energies.append(sim.energy)
        if sim.t < 0.255:
            assert sim.applied_effort is not None
    assert sim.applied_effort is None and sim.effort.expires == pytest.approx(0.255)
    forced, free = energies[:26], energies[26:]
    assert abs(forced[-1] - forced[0]) > 1e-3
    assert max(free) - min(free) < 1e-14 * free[0]


def test_a_new_command_replaces_the_old_and_restarts_the_watchdog():
    """Each command holds for its own timeout from when it was given."""
    sim = eps.Simulation(eps.catalog_model("euler_top"))
    sim.command([1.0, 0.0, 0.0], hold=0.1)
    sim.advance_to(0.05)
    sim.command([0.0, 1.0, 0.0], hold=0.1)
    sim.advance_to(0.1)
    assert sim.applied_effort.u == (0.0, 1.0, 0.0)
    assert sim.effort.expires == pytest.approx(0.15)
    sim.advance_to(0.2)
    assert sim.applied_effort is None


@pytest.mark.parametrize("method", ["gauss4", "rk4", "rk8"])
def test_the_batch_path_takes_the_command_as_the_single_one(method):
    """ensemble(effort=u) equals trajectory(effort=u) member by member, to rounding."""
    model = eps.catalog_model("suslov")
    starts = np.array([[0.3, 0.9, 0.0], [1.0, -0.2, 0.0], [-0.5, 0.4, 0.0]])
    u = [0.2, -0.1, 0.7]
    t, omega = eps.ensemble(model.system, starts, 3.0, method=method, effort=u)
    for b, start in enumerate(starts):
        single = eps.trajectory(model, 3.0, initial_omega=start, method=method, effort=u)
        np.testing.assert_allclose(omega[:, b], single.omega, rtol=0, atol=1e-12)


def test_the_published_reaction_carries_the_command_share():
    """Simulation.sample() (the node's path) equals reaction(z, u) of the numpy twin."""
    model = eps.catalog_model("suslov")
    sim = eps.Simulation(model)
    sim.command([0.3, 0.1, -2.0])
    sim.step(3)
    omega, reaction = sim.sample()
    expected = model.system.reaction(sim.z, [0.3, 0.1, -2.0])
    np.testing.assert_allclose(reaction, expected, rtol=0, atol=1e-13)
    np.testing.assert_allclose(omega, sim.omega, rtol=0, atol=1e-15)


def test_a_zero_command_integrates_as_none():
    """u = 0 gives the unforced trajectory exactly (to the last bit on gauss4)."""
    model = eps.catalog_model("suslov")
    plain = eps.trajectory(model, 2.0)
    zero = eps.trajectory(model, 2.0, effort=np.zeros(3))
    np.testing.assert_allclose(zero.omega, plain.omega, rtol=0, atol=1e-15)


@pytest.mark.parametrize("names, values, says", [
    ([], [1.0, 2.0], "needs n = 3"),
    (["wx", "wy"], [1.0], "2 names"),
    (["wx", "spin"], [1.0, 2.0], "unknown name(s) 'spin'; suslov has wx, wy, wz"),
    (["wx", "wx"], [1.0, 2.0], "given twice"),
    (["wy"], [math.nan], "finite"),
    ([], [0.0, math.inf, 0.0], "finite"),
    (["wz"], [2000.0], "<= 1000 (effort.max)"),
])
def test_a_bad_command_says_what_is_wrong(names, values, says):
    """Each refusal names what is wrong and what is allowed."""
    system = eps.catalog_model("suslov").system
    with pytest.raises(ModelError) as err:
        labelled_effort(system, names, values, 1000.0, bound="effort.max")
    assert says in str(err.value)


def test_named_components_land_on_their_labels():
    """A subset of names: the other components are 0."""
    system = eps.catalog_model("chaplygin_sleigh").system
    u = labelled_effort(system, ["omega", "u"], [0.5, -1.0])
    assert dict(zip(system.labels, u.tolist())) == {"u": -1.0, "v": 0.0, "omega": 0.5}


def test_a_command_moves_to_a_system_of_the_same_dimension():
    """moved_to keeps u, the time it was given and its expiry, and recomputes the rest."""
    a = eps.catalog_model("suslov").system
    b = eps.catalog_model("euler_top").system
    effort = Effort.on(a, [1.0, 2.0, 3.0], received=1.0, hold=0.5)
    moved = effort.moved_to(b)
    assert (moved.u, moved.received, moved.expires) == (effort.u, 1.0, 1.5)
    np.testing.assert_allclose(moved.reduced, np.linalg.solve(b.inertia, [1.0, 2.0, 3.0]))

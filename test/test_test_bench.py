"""The simulator as a controller test bench: lockstep steps, seeded noise, bit-for-bit replays.

The logic on ``SimulationHost`` in process (the node maps eps/step, eps/measurement
and the noise parameters onto it) and in the library; the ROS contract of the
same through DDS is test_lockstep_node.py.  Expected values: the library's own
trajectory with the same commands (to the last bit), the energy balance
dT = omega . u dt with u including the noise, Ito's mean heating
sigma^2 / 2 tr(N^T N M^-1) from rest, and the Gaussian law of the sensor error.
"""

import copy
import math

import numpy as np
import pytest
from test_simulation_host import change, host_of, run_for

from eps_ros import dynamics as eps
from eps_ros.dynamics.noise import ProcessNoise, ito_heating, streams
from eps_ros.host.parameter_policy import ParameterRefused


def paused_host(**params):
    """Return a host paused just after a reset (the state shown is a grid point)."""
    host, out, wall = host_of(**params)
    run_for(host, wall, 0.2)
    host.pause(True)
    assert host.reset().success
    run_for(host, wall, 0.05)           # publishes the reset state, 1 ns later
    return host, out, wall


COMMANDS = [np.array([0.1 * math.sin(k), 0.05 * math.cos(k), 0.02]) for k in range(61)]


@pytest.mark.parametrize("system", ["euler_top", "suslov"])
def test_k_steps_are_k_dt_and_the_states_are_the_librarys_to_the_last_bit(system):
    host, out, wall = paused_host(system=system, **{"effort.timeout": 0.0})
    t0, dt = host.sim.t, host.sim.dt
    states = []
    for k in range(60):
        assert host.effort([], COMMANDS[k])
        answer = host.step()
        assert answer.success and answer.message.endswith(f"to t = {t0 + (k + 1) * dt!r}")
        assert host.sim.t == t0 + (k + 1) * dt
        states.append(host.sim.omega)
    model = eps.catalog_model(system)
    library = eps.trajectory(model, 60 * dt, initial_omega=host.params["initial.omega"] or None,
                             effort=lambda t, omega: COMMANDS[round(t / dt)])
    np.testing.assert_array_equal(np.array(states), library.omega[1:])
    change(host, step__count=40)
    assert host.step().success and host.sim.t == t0 + 60 * dt + 40 * dt


def test_step_is_refused_unless_paused_and_the_watchdog_counts_its_sim_time():
    host, out, wall = host_of(system="euler_top", **{"effort.timeout": 0.05})
    answer = host.step()
    assert not answer.success and "call eps/pause with data: true first" in answer.message
    host.pause(True)
    run_for(host, wall, 0.05)
    assert host.effort(["wx"], [0.3])
    t0 = host.sim.t
    change(host, step__count=3)
    assert host.step().success and host.sim.applied_effort.u == (0.3, 0.0, 0.0)
    assert not [text for _, text in out.lines if "no command for effort.timeout" in text]
    change(host, step__count=10)
    assert host.step().success and host.sim.applied_effort is None
    (lapse,) = [text for _, text in out.lines if "no command for effort.timeout" in text]
    assert lapse.endswith(f"u = 0 from t = {t0 + 0.05:.6g} s"), lapse
    assert host.sim.t == pytest.approx(t0 + 13 * 0.01, abs=1e-12)


@pytest.mark.parametrize("params,expected", [
    ({"step.count": 0}, "step.count must be in [1, 1e6]"),
    ({"step.count": 2_000_000}, "step.count must be in [1, 1e6]"),
    ({"noise.process": -0.1}, "noise.process must be in [0, 1e6]"),
    ({"noise.process": math.nan}, "noise.process must be in [0, 1e6]"),
    ({"noise.measurement": math.inf}, "noise.measurement must be in [0, 1e6]"),
    ({"noise.seed": -1}, "noise.seed must be in [0, "),
    ({"noise.seed": 2 ** 63}, "noise.seed must be in [0, ")])
def test_bad_bench_values_are_refused_and_the_state_is_kept(params, expected):
    host, out, wall = host_of()
    run_for(host, wall, 0.1)
    omega, before = host.sim.omega.copy(), dict(host.params)
    with pytest.raises(ParameterRefused) as refused:
        host.check(params)
    assert expected in str(refused.value), refused.value
    assert host.params == before and np.array_equal(host.sim.omega, omega)


def noisy_states(seed, steps=30, **params):
    host, out, wall = paused_host(system="euler_top", **{
        "noise.process": 0.2, "noise.measurement": 0.01, "noise.seed": seed,
        "effort.timeout": 0.0, **params})
    states, measured = [], []
    for k in range(steps):
        assert host.effort([], COMMANDS[k])
        assert host.step().success
        states.append(host.sim.omega)
        measured.append(host.measured(host.sim.omega))
    return host, out, np.array(states), np.array(measured)


def test_a_seed_replays_bit_for_bit_and_a_reset_restarts_its_stream():
    host, out, states, measured = noisy_states(42)
    _, _, again, measured_again = noisy_states(42)
    np.testing.assert_array_equal(states, again)
    np.testing.assert_array_equal(measured, measured_again)
    assert host.description()["noise_seed"] == 42
    # the reset starts the same draws again: the same states from the start
    assert host.reset().success
    replay = []
    for k in range(30):
        assert host.effort([], COMMANDS[k])
        assert host.step().success
        replay.append(host.sim.omega)
    np.testing.assert_array_equal(np.array(replay), states)
    # the noise acted: without it the states differ
    _, _, quiet, _ = noisy_states(42, **{"noise.process": 0.0})
    assert np.abs(quiet - states).max() > 1e-3


def test_seed_zero_takes_a_fresh_seed_says_which_and_it_replays():
    a, out_a, states_a, _ = noisy_states(0)
    b, out_b, states_b, _ = noisy_states(0)
    assert a.noise_seed != b.noise_seed and 0 < a.noise_seed < 2 ** 63
    assert np.abs(states_a - states_b).max() > 1e-6              # two unseeded runs differ
    assert any(f"the noise runs from seed {a.noise_seed}" in text for _, text in out_a.lines)
    assert a.description()["noise_seed"] == a.noise_seed
    _, _, replay, _ = noisy_states(a.noise_seed)
    np.testing.assert_array_equal(replay, states_a)


def test_a_run_without_noise_says_nothing_of_its_seed_until_noise_is_switched_on():
    """The default run logs no seed (it has no noise); the description still carries it.
    Switching noise on later logs the seed it runs from, once."""
    host, out, _ = host_of()
    said = [text for _, text in out.lines if "the noise runs from seed" in text]
    assert not said and host.description()["noise_seed"] == host.noise_seed > 0
    change(host, noise__measurement=0.01)
    change(host, noise__process=0.1)
    said = [text for _, text in out.lines if "the noise runs from seed" in text]
    assert said == [f"noise.seed 0: the noise runs from seed {host.noise_seed} (set noise.seed "
                    "to it to replay this run)"]


def test_the_sensor_error_has_the_standard_deviation_asked_for():
    host, out, wall = paused_host(**{"noise.measurement": 0.02, "noise.seed": 3})
    errors = []
    for _ in range(2000):
        assert host.step().success
        errors.append(host.measured(host.sim.omega) - host.sim.omega)
    errors = np.array(errors)
    assert np.std(errors) == pytest.approx(0.02, rel=0.1)
    assert abs(np.mean(errors)) < 0.1 * 0.02
    assert host.health()[2]["noise_seed"] == 3


@pytest.mark.parametrize("name", ["euler_top", "suslov", "chaplygin_sleigh"])
def test_the_energy_balance_holds_with_the_noise_in_u(name):
    """Each step: T(t+dt) - T(t) = the trapezoid of omega . (u + noise) (its error ~1e-4)."""
    dt = 0.01
    path = eps.trajectory(eps.catalog_model(name), 2.0, dt=dt, process_noise=0.3, seed=5,
                          effort=[0.1, 0.0, 0.05])
    u = path.effort + path.noise
    work = 0.5 * dt * np.einsum("ij,ij->i", path.omega[:-1] + path.omega[1:], u[:-1])
    assert np.abs(path.noise[:-1]).min() > 0.0 and not path.noise[-1].any()
    assert np.abs(np.diff(path.energy) - work).max() < 1e-3 * np.abs(work).max()
    assert path.energy[-1] - path.energy[0] == pytest.approx(work.sum(), rel=1e-3)


@pytest.mark.parametrize("name", ["euler_top", "suslov"])
def test_from_rest_the_noise_heats_the_body_at_itos_rate(name):
    """E T(t) = sigma^2 / 2 tr(N^T N M^-1) t from rest (conservative): 200 seeds, 10 %.

    The library's Simulation, as trajectory() runs it (which also describes each run's
    steady motions: 200 times the same search).
    """
    model, sigma, steps = eps.catalog_model(name), 0.05, 100
    rest = [0.0] * model.system.n
    gains = []
    for seed in range(1, 201):
        sim = eps.Simulation(model, initial_omega=rest)
        sim.set_noise(ProcessNoise(sigma, streams(seed)[0]))
        sim.step(steps)
        gains.append(sim.energy)
    assert np.mean(gains) / (steps * sim.dt) == pytest.approx(ito_heating(model.system, sigma),
                                                              rel=0.1)


@pytest.mark.parametrize("params, count", [
    ({"system": "custom"}, 10 ** 6),                  # so(6), p = 12: ~minutes of steps
    ({"noise.process": 1e6}, 10 ** 5),                 # every step in many substeps
])
def test_an_eps_step_too_long_for_one_call_is_refused_and_the_state_kept(tmp_path, params,
                                                                          count):
    """The node answers nothing else during a call: one that would take minutes is refused
    with its measured cost and the count that fits; the state is the one before; a count
    that fits is then taken, bit for bit as the library's steps."""
    from large_systems import so6_system_file
    if params.get("system") == "custom":
        params = {**params, "custom.file": str(so6_system_file(tmp_path / "so6.yaml", 12))}
    host, out, wall = paused_host(**params, **{"step.count": count})
    before = (host.sim.t, host.sim.omega.copy())
    answer = host.step()
    assert not answer.success and "eps/step refused" in answer.message, answer.message
    assert "set step.count to at most" in answer.message and "unchanged" in answer.message
    assert (host.sim.t, list(host.sim.omega)) == (before[0], list(before[1]))
    fits = int(answer.message.split("at most ")[1].split()[0])
    assert 1 <= fits < count
    reference = copy.deepcopy(host.sim)
    change(host, step__count=min(fits, 10))
    assert host.step().success
    reference.step(min(fits, 10))
    np.testing.assert_array_equal(host.sim.omega, reference.omega)

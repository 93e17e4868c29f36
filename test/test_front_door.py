"""Hardening IV at the library's front door: sizes judged relative to the body, integers
compared as integers, arguments checked before they reach the internals, and a size
refused before any work."""

from __future__ import annotations

import numpy as np
import pytest

from eps_ros import dynamics as eps
from eps_ros.dynamics import catalog
from eps_ros.dynamics.errors import ModelError
from eps_ros.dynamics.noise import MAX_SEED, ProcessNoise
from eps_ros.dynamics.simulation import Simulation
from eps_ros.host.parameter_policy import ParameterRefused, check


@pytest.mark.parametrize("scale", [1e-12, 1e-200, 1e-300])
def test_a_tiny_body_has_the_principal_axes_of_its_shape(scale):
    """diag(1, 2, 3) x scale (a MEMS body in SI units, and far below): the free top's three
    principal axes, the middle one unstable, index sum 2, exactly as at scale 1."""
    system = eps.EPSSystem(eps.LieAlgebra.so(3), np.diag([1.0, 2.0, 3.0]) * scale)
    steady = eps.steady_motions(system)
    axes = sorted(int(np.argmax(np.abs(line.omega))) for line in steady.lines)
    assert axes == [0, 1, 2] and steady.index_sum == 2
    for line in steady.lines:
        d = line.omega / np.linalg.norm(line.omega)
        k = int(np.argmax(np.abs(d)))
        assert np.abs(np.abs(d) - np.eye(3)[k]).max() < 1e-12
        assert line.unstable == (1 if k == 1 else 0)
    model = catalog.build({"system": "euler_top",
                           "euler_top.inertia": list((np.diag([1.0, 2.0, 3.0]) * 1e-12).ravel())})
    assert model.system.inertia[2, 2] == 3e-12


@pytest.mark.parametrize("inertia, says", [
    (np.diag([1.0, 2.0, 1e-11]), "too ill-conditioned"),
    (np.diag([1.0, 2.0, 1e-11]) * 1e-12, "too ill-conditioned"),
    (np.diag([1.0, 2.0, 3.0]) * 1e-306, "below the absolute floor 1e-305"),
])
def test_conditioning_is_relative_and_the_one_absolute_floor_is_named(inertia, says):
    with pytest.raises(ModelError, match=says):
        eps.EPSSystem(eps.LieAlgebra.so(3), inertia)


def test_the_documented_top_seed_is_taken_and_integers_are_compared_as_integers():
    assert check("noise.seed", MAX_SEED) == MAX_SEED == 2 ** 63 - 1
    for value in (2 ** 63, 10 ** 400, -1):
        with pytest.raises(ParameterRefused, match=r"noise.seed must be in \[0, 9e18\]"):
            check("noise.seed", value)
    model = catalog.build({"system": "suslov"})
    a = eps.trajectory(model, 0.05, process_noise=0.1, seed=MAX_SEED)
    b = eps.trajectory(model, 0.05, process_noise=0.1, seed=MAX_SEED)
    np.testing.assert_array_equal(a.omega, b.omega)
    with pytest.raises(ModelError, match=r"seed must be in \[0, "):
        eps.trajectory(model, 0.05, seed=2 ** 63)
    with pytest.raises(ModelError, match="every must be a whole number"):
        eps.trajectory(model, 0.05, every=2.5)


@pytest.mark.parametrize("noise", [5, "x", 0.1])
def test_set_noise_takes_a_process_noise_only(noise):
    sim = Simulation(catalog.build({"system": "suslov"}))
    with pytest.raises(ModelError, match="noise must be a ProcessNoise"):
        sim.set_noise(noise)
    sim.step()              # the simulation is untouched


@pytest.mark.parametrize("sigma, rng, says", [
    (float("nan"), np.random.default_rng(0), "sigma must be in"),
    (-0.1, np.random.default_rng(0), "sigma must be in"),
    (0.1, 5, "rng must be a Generator"),
])
def test_a_process_noise_of_no_intensity_is_refused_not_silently_none(sigma, rng, says):
    with pytest.raises(ModelError, match=says):
        ProcessNoise(sigma, rng)


@pytest.mark.parametrize("argument, says", [
    ({"stats": 5}, "stats must be a Tracking"),
    ({"run_chunks": 5}, "run_chunks must be a chunk runner"),
    ({"progress": 5}, "progress must be a function"),
])
def test_steady_motions_checks_its_arguments_at_the_door(argument, says):
    system = catalog.build({"system": "euler_top"}).system
    with pytest.raises(ModelError, match=says):
        eps.steady_motions(system, **argument)


def test_an_ensemble_too_large_is_refused_before_any_work():
    """10^9 members as a broadcast view (no memory): the size is refused before the starts
    are projected onto the constraints, which would take 24 GB and minutes."""
    model = catalog.build({"system": "suslov"})
    starts = np.broadcast_to(np.array([0.1, 0.2, 0.0]), (10 ** 9, 3))
    with pytest.raises(ModelError, match="ensemble would keep"):
        eps.ensemble(model.system, starts, 10.0)

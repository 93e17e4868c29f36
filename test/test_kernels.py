"""The generated pure-Python kernels agree with the numpy implementation to rounding."""

import linecache
import traceback

import numpy as np
import pytest
from random_systems import random_system

from eps_ros.dynamics.catalog import build
from eps_ros.dynamics.group import GAUSS_NODES, MagnusStep
from eps_ros.dynamics.integrators import METHODS


def systems(rng):
    out = [random_system(rng, p) for p in (2, 3, 4, 5, 6)]
    out += [build({"system": s}).system for s in ("caratheodory_sleigh", "suslov_son")]
    # large enough for the numpy form (kernels.LARGE_FORM)
    out.append(build({"system": "suslov_son", "suslov_son.n": 8}).system)
    return out


def test_field_kernel_equals_numpy_field(rng):
    for sysm in systems(rng):
        f = sysm.field_tuple
        for z in rng.standard_normal((20, sysm.p)):
            np.testing.assert_allclose(f(tuple(z)), sysm.field(z), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("method", sorted(METHODS))
@pytest.mark.parametrize("h", [1e-3, 0.05, -0.02])
def test_tuple_step_equals_batch_step(rng, method, h):
    for sysm in systems(rng):
        m = METHODS[method](sysm)
        Z = rng.standard_normal((5, sysm.p))
        batch = m.step_batch(Z, h)
        for z, z1 in zip(Z, batch):
            np.testing.assert_allclose(m.step_tuple(tuple(z), h), z1, rtol=1e-13, atol=1e-14)


def test_magnus_step_from_an_independent_hermite_interpolant(rng):
    for sysm in systems(rng)[:3]:
        z0, z1 = rng.standard_normal((2, sysm.p))
        f0, f1 = sysm.field(z0), sysm.field(z1)
        h = 0.07
        # cubic through (0, z0, f0) and (h, z1, f1), solved as a linear system
        V = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [1, h, h**2, h**3], [0, 1, 2 * h, 3 * h**2]])
        coef = np.linalg.solve(V, np.array([z0, f0, z1, f1]))
        nodes = [sysm.N @ (np.array([1, t, t**2, t**3]) @ coef)
                 for t in (h * c for c in GAUSS_NODES)]
        expected = 0.5 * h * (nodes[0] + nodes[1]) + \
            np.sqrt(3) / 12 * h * h * sysm.algebra.bracket(nodes[0], nodes[1])
        got = MagnusStep(sysm)(tuple(z0), tuple(z1), tuple(f0), tuple(f1), h)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_reaction_kernel_equals_numpy_reaction(rng):
    for sysm in systems(rng) + [build({"system": "euler_top"}).system]:
        r = sysm.reaction_tuple
        for z in rng.standard_normal((10, sysm.p)):
            scale = np.abs(sysm.inertia).max() * np.abs(z).max() ** 2
            np.testing.assert_allclose(r(tuple(z)), sysm.reaction(z), rtol=1e-12,
                                       atol=1e-13 * scale)
        if sysm.n_constraints == 0:
            assert r(tuple(z)) == (0.0,) * sysm.n      # no constraint, no reaction


def test_energy_kernel_equals_numpy_energy(rng):
    for sysm in systems(rng):
        for z in rng.standard_normal((10, sysm.p)):
            np.testing.assert_allclose(sysm.energy_tuple(tuple(z)), [sysm.energy(z)], rtol=1e-13)


def test_a_traceback_through_generated_code_shows_the_generated_line(rng):
    sysm = random_system(rng, 3)
    field = sysm.field_tuple
    with pytest.raises(IndexError) as info:
        field((1.0, 2.0))                       # one component short
    frame = info.traceback[-1]
    assert frame.path == field.__code__.co_filename
    # the line the traceback shows is the generated return statement, from linecache
    shown = linecache.getline(field.__code__.co_filename, frame.lineno + 1)
    assert shown.strip().startswith("return (") and "z[2]" in shown
    assert shown == field.source.splitlines(True)[frame.lineno]
    assert "z[2]" in "".join(traceback.format_exception(info.value))

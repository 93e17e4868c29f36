"""Hardening IV on the steady motions: badly scaled and degenerate systems get the answer
their closed forms give."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eps_ros import dynamics as eps


@pytest.mark.parametrize("moments", [(1.0, 1e4, 1e8), (1e-4, 1.0, 1e4)])
@pytest.mark.parametrize("turn", [0, 3, 7])
def test_an_ill_conditioned_top_has_its_three_principal_axes(moments, turn):
    """The free top with moments twelve orders apart (and the same turned by a random R):
    the three principal axes, isolated, the middle one unstable, index sum 2, no family;
    every line steady to 1e-9 relative."""
    R = Rotation.random(random_state=turn).as_matrix() if turn else np.eye(3)
    system = eps.EPSSystem(eps.LieAlgebra.so(3), R @ np.diag(moments) @ R.T)
    steady = eps.steady_motions(system)
    assert steady.families == [] and len(steady.lines) == 3 and steady.index_sum == 2
    found = {}
    for line in steady.lines:
        d = R.T @ line.omega / np.linalg.norm(line.omega)
        k = int(np.argmax(np.abs(d)))
        assert np.abs(np.abs(d) - np.eye(3)[k]).max() < 1e-9, d
        assert system.steady_residual(system.reduce_omega(line.omega)) <= 1e-9
        found[k] = line.unstable
    assert found == {0: 0, 1: 1, 2: 0}


def test_an_ill_conditioned_top_started_off_its_middle_axis_is_reported():
    """1e-6 off e2: omega_2 reverses within 4 s, and the monitor sees it leave the unstable
    half (before: no line there, so no event at all)."""
    system = eps.EPSSystem(eps.LieAlgebra.so(3), np.diag([1.0, 1e4, 1e8]))
    path = eps.trajectory(eps.model_of(system), 4.0, initial_omega=[1e-6, 1.0, 1e-6],
                          dt=1e-4)
    assert path.omega[:, 1].min() < -0.99
    kinds = [e.kind for e in eps.reversal_events(path)]
    assert kinds[:2] == ["unstable_steady", "departure"] and len(kinds) > 2


def test_a_round_body_with_a_damper_has_one_plane_of_steady_motions():
    """I = 2 Id, K = diag(0.4, 0, 0): every omega with omega_x = 0 is steady (the quadratic
    part vanishes and K omega = 0 there): one linear family, the plane omega_x = 0, each
    member asymptotically stable across it at the rate K_x / I_x = 0.2."""
    system = eps.EPSSystem(eps.LieAlgebra.so(3), 2.0 * np.eye(3), None,
                           dissipation=np.diag([0.4, 0.0, 0.0]))
    steady = eps.steady_motions(system)
    assert steady.lines == [] and steady.index_sum is None
    (family,) = steady.families
    assert (family.dimension, family.linear) == (1, True)
    np.testing.assert_allclose(family.span @ family.span.T, np.diag([0.0, 1.0, 1.0]),
                               atol=1e-12)
    assert len(family.points) >= 2 and set(family.stability) == {"asymptotically_stable"}
    for eig in family.eigenvalues:
        np.testing.assert_allclose(eig, [-0.2], atol=1e-12)


def heisenberg_with_a_damper():
    """The Heisenberg algebra (X, Y, Z: [X, Y] = Z) plus R^2, I = Id, and a damper whose
    kernel is span((X + Z) / sqrt 2, R1, R2): there Q(omega, omega) = (0, s^2 / 2, 0, 0, 0)
    with s the (X + Z) coordinate, so the steady set is the plane s = 0, doubled."""
    c = np.zeros((5, 5, 5))
    c[0, 1, 2], c[1, 0, 2] = 1.0, -1.0
    E = np.eye(5)
    w = (E[0] - E[2]) / np.sqrt(2.0)
    return eps.EPSSystem(eps.LieAlgebra(c), np.eye(5), None,
                         dissipation=np.outer(E[1], E[1]) + np.outer(w, w))


def test_a_doubled_plane_of_steady_motions_is_counted_and_the_index_sum_withheld():
    steady = eps.steady_motions(heisenberg_with_a_damper())
    assert steady.undecomposed > 0 and steady.index_sum is None
    assert steady.euler_characteristic == 2
    assert "not fully decomposed" in steady.theorem3

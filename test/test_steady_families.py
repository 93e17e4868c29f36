"""Families of steady motions against closed forms (docs/paper.md, "Families of steady motions").

The expected components are derived by hand: the symmetric top's plane w3 = 0, the
free so(n) body's [J, Omega^2] = 0 (so(4): the two so(3) ideals and three coordinate
planes; so(5): ten ideals, fifteen planes and the complex cone Omega^2 = 0), the round
body where everything is steady.  Stability along the coordinate planes is the Euler
top's of each so(3) subalgebra (closed form); everywhere else the transverse spectrum
is checked against the full spectrum of (4.6), computed independently.
"""

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest
from random_systems import random_system

from eps_ros import dynamics as eps
from eps_ros.dynamics import EPSSystem, LieAlgebra
from eps_ros.dynamics.catalog import SYSTEMS
from eps_ros.dynamics.description import describe, read_description
from eps_ros.dynamics.homotopy import real_projective_solutions
from eps_ros.dynamics.simulation import Simulation
from eps_ros.dynamics.steady_motions import _reduced_problem

J4 = np.array([1.0, 2.0, 3.5, 5.0])
J5 = np.array([1.0, 2.0, 3.5, 5.0, 7.5])


def free_body(J):
    """The free so(n) body M = J Omega + Omega J: inertia J_i + J_j on E_ij (i < j)."""
    n = len(J)
    pairs = list(itertools.combinations(range(n), 2))
    return EPSSystem(LieAlgebra.so(n), np.diag([J[i] + J[j] for i, j in pairs]),
                     name=f"free_so{n}"), pairs


def coordinate(pairs, *terms):
    """Return sum of sign * E_ij over terms (sign, i, j) with 0-based i < j, as a vector."""
    v = np.zeros(len(pairs))
    for sign, i, j in terms:
        v[pairs.index((i, j))] += sign
    return v


def projector(rows):
    Q = np.linalg.qr(np.asarray(rows, float).T)[0]
    return Q @ Q.T


def assert_same_spans(found, expected):
    """Each expected span is the span of exactly one family, and nothing else is found."""
    got = [projector(f.span.T) for f in found]
    for rows in expected:
        P = projector(rows)
        assert sum(np.abs(G - P).max() < 1e-9 for G in got) == 1, rows
    assert len(found) == len(expected)


def full_spectrum_check(system, family):
    """The transverse spectrum plus dimension + 1 zeros is the spectrum of (4.6)."""
    for w, eig in zip(family.points, family.eigenvalues):
        z = system.reduce_omega(w)
        assert abs(system.energy(z) - 1.0) < 1e-12
        assert np.abs(system.field(z)).max() < 1e-12       # a steady motion
        full = np.linalg.eigvals(system.jacobian(z))
        mine = np.concatenate([eig, np.zeros(family.dimension + 1)])
        # pair each eigenvalue with its nearest: zeros of Jordan blocks move by ~sqrt(eps)
        for lam in full:
            assert np.abs(mine - lam).min() < 1e-6, (lam, mine)


def test_symmetric_top_has_the_e3_line_and_the_equatorial_plane():
    top = EPSSystem(LieAlgebra.so(3), np.diag([1.0, 1.0, 2.0]))
    steady = eps.steady_motions(top)
    assert len(steady.lines) == 1
    np.testing.assert_allclose(np.abs(steady.lines[0].omega), [0, 0, 1],   # T = I3 w3^2 / 2
                               atol=1e-12)
    (family,) = steady.families
    assert (family.dimension, family.degree, family.linear) == (1, 1, True)
    np.testing.assert_allclose(family.span, np.eye(3)[:, :2], atol=1e-12)
    assert len(family.points) >= family.dimension + 1
    assert np.linalg.matrix_rank(family.points) == 2
    np.testing.assert_allclose(family.points[:, 2], 0.0, atol=1e-12)
    # w3 perturbations drift along the plane, linearly in time: A = [[0,0,0],[0,0,1],[0,0,0]]
    # at w = e1, a nilpotent Jordan block, so every member is degenerate
    assert set(family.stability) == {"degenerate"}
    full_spectrum_check(top, family)
    assert steady.index_sum is None and "not isolated" in steady.theorem3


def test_free_so4_body_has_the_two_ideals_and_three_planes_and_no_isolated_line():
    body, pairs = free_body(J4)
    steady = eps.steady_motions(body)
    assert steady.lines == [] and steady.index_sum is None
    ideals = [f for f in steady.families if f.dimension == 2]
    planes = [f for f in steady.families if f.dimension == 1]
    assert all(f.degree == 1 and f.linear for f in steady.families)
    e = [0, 1, 2, 3]
    # so(4) = so(3)+ (+) so(3)-: E12 +- E34, E13 -+ E24, E14 +- E23
    assert_same_spans(ideals, [
        [coordinate(pairs, (1, e[0], e[1]), (s, e[2], e[3])),
         coordinate(pairs, (1, e[0], e[2]), (-s, e[1], e[3])),
         coordinate(pairs, (1, e[0], e[3]), (s, e[1], e[2]))] for s in (1, -1)])
    assert_same_spans(planes, [[coordinate(pairs, (1, *a)), coordinate(pairs, (1, *b))]
                               for a, b in (((0, 1), (2, 3)), ((0, 2), (1, 3)),
                                            ((0, 3), (1, 2)))])
    for family in steady.families:
        full_spectrum_check(body, family)
        for w in family.points:         # [J, Omega^2] = 0 at every real point
            Om = body.algebra.matrix(w)
            J = np.diag(J4)
            assert np.abs(J @ Om @ Om - Om @ Om @ J).max() < 1e-12


def ordered(eig):
    """Return eigenvalues sorted by (real, imaginary) rounded: rounding-free pairing."""
    eig = np.asarray(eig, complex)
    return eig[np.lexsort((np.round(eig.imag, 9), np.round(eig.real, 9)))]


def euler_rates(J, i, j, omega):
    """The transverse spectrum at omega E_ij: the Euler top of each so(3) on {i, j, k}.

    Rotation about the axis of moment B = J_i + J_j, the others A = J_i + J_k and
    C = J_j + J_k: lambda^2 = omega^2 (A - B)(B - C) / (A C) = omega^2 (J_k - J_j)(J_i - J_k)
    / (A C); real (unstable) exactly when J_k lies between J_i and J_j.
    """
    out = []
    for k in set(range(len(J))) - {i, j}:
        lam2 = omega**2 * (J[k] - J[j]) * (J[i] - J[k]) / ((J[i] + J[k]) * (J[j] + J[k]))
        root = np.sqrt(complex(lam2))
        out += [root, -root]
    return ordered(out)


def test_coordinate_rotations_of_the_free_so4_body_have_the_euler_top_spectra():
    body, pairs = free_body(J4)
    for family in eps.steady_motions(body).families:
        if family.dimension != 1:
            continue
        for w, eig, stability in zip(family.points, family.eigenvalues, family.stability):
            (where,) = np.flatnonzero(np.abs(w) > 1e-12) if np.sum(np.abs(w) > 1e-12) == 1 \
                else (None,)
            if where is None:
                continue                 # a combination of two rotations
            i, j = pairs[where]
            expected = euler_rates(J4, i, j, w[where])
            np.testing.assert_allclose(ordered(eig), expected, atol=1e-12)
            between = any(min(J4[i], J4[j]) < J4[k] < max(J4[i], J4[j]) for k in range(4))
            assert stability == ("unstable" if between else "stable")


def test_free_so5_body_families_and_its_complex_nilpotent_cone():
    body, pairs = free_body(J5)
    steady = eps.steady_motions(body)
    assert steady.lines == []
    by_dim = {d: [f for f in steady.families if f.dimension == d] for d in (1, 2, 3)}
    # planes span(E_ij, E_kl), {i, j} and {k, l} disjoint: 5 * 3 = 15
    disjoint = [(a, b) for a, b in itertools.combinations(pairs, 2) if not set(a) & set(b)]
    assert_same_spans(by_dim[1], [[coordinate(pairs, (1, *a)), coordinate(pairs, (1, *b))]
                                  for a, b in disjoint])
    # the two so(3) ideals of each so(4) on four of the five indices: 10
    ideals = []
    for e in itertools.combinations(range(5), 4):
        for s in (1, -1):
            ideals.append([coordinate(pairs, (1, e[0], e[1]), (s, e[2], e[3])),
                           coordinate(pairs, (1, e[0], e[2]), (-s, e[1], e[3])),
                           coordinate(pairs, (1, e[0], e[3]), (s, e[1], e[2]))])
    assert_same_spans(by_dim[2], ideals)
    # {Omega in so(5, C): Omega^2 = 0}, the closure of the minimal nilpotent orbit: dimension
    # 4 as a cone, 3 as lines, degree 8 (the Veronese image of P^3 under sp(4) = so(5)); real
    # skew Omega with Omega^2 = -Omega^T Omega = 0 is 0, so it has no real point
    (cone,) = by_dim[3]
    assert (cone.degree, cone.linear, len(cone.points)) == (8, False, 0)
    W, _ = _reduced_problem(body)
    for y in cone.component.points:
        Om = np.einsum("i,ijk->jk", W @ y, body.algebra.basis)
        assert np.abs(Om @ Om).max() < 1e-9 * np.abs(Om).max() ** 2
    assert len(steady.families) == 26


@pytest.mark.parametrize("J", [J4, J5], ids=["so4", "so5"])
def test_every_sample_point_is_a_generic_member_of_its_family(J):
    """At each reported point the steady set has its family's dimension: the Jacobian of the
    reduced field (4.6) drops rank by exactly dimension + 1 (a point where two families
    meet drops it by more, and its transverse spectrum is not the family's)."""
    body, _ = free_body(J)
    steady = eps.steady_motions(body)
    checked = 0
    for family in steady.families:
        for w in family.points:
            sv = np.linalg.svd(body.jacobian(body.reduce_omega(w)), compute_uv=False)
            assert body.p - np.sum(sv > 1e-8 * sv[0]) == family.dimension + 1, \
                (family.dimension, w)
            checked += 1
    assert checked >= 20


@pytest.mark.parametrize("p", [3, 4])
def test_round_body_and_suslov_with_ia_rho_a_are_one_family_of_everything(p):
    if p == 3:
        system = EPSSystem(LieAlgebra.so(3), 2.5 * np.eye(3))
    else:
        system = EPSSystem(LieAlgebra.so(4), 1.5 * np.eye(6), np.eye(6)[:2])
    steady = eps.steady_motions(system)
    assert steady.all_steady and steady.lines == [] and steady.index_sum is None
    (family,) = steady.families
    assert (family.dimension, family.degree, family.linear) == (system.p - 1, 1, True)
    np.testing.assert_allclose(family.span @ family.span.T, system.N @ system.N.T, atol=1e-12)
    assert set(family.stability) == {"stable"}


@pytest.mark.parametrize("name", SYSTEMS)
def test_catalog_systems_have_no_family(name):
    params = {"custom.file": "config/systems/heisenberg_sleigh.yaml"} if name == "custom" else {}
    steady = eps.steady_motions(eps.catalog_model(name, params).system)
    assert steady.families == [] and steady.theorem3 is None


def test_generic_systems_have_no_family_and_the_same_lines_as_the_isolated_search():
    rng = np.random.default_rng(30)
    for _ in range(50):
        system = random_system(rng, int(rng.integers(2, 6)))
        steady = eps.steady_motions(system)
        assert steady.families == []
        W, P = _reduced_problem(system)
        alone = [W @ y for y in real_projective_solutions(P)]
        assert len(alone) == len(steady.lines)
        for line in steady.lines:
            d = line.z / np.linalg.norm(line.z)
            assert min(min(np.linalg.norm(d - z), np.linalg.norm(d + z)) for z in alone) < 1e-9


def test_description_carries_families_and_old_documents_still_read(tmp_path):
    top = eps.model_of(EPSSystem(LieAlgebra.so(3), np.diag([1.0, 1.0, 2.0]), name="top"))
    doc = json.loads(json.dumps(describe(Simulation(top))))
    assert doc["schema"] == "eps_ros/description/2"
    (entry,) = doc["families"]
    assert set(entry) >= {"dimension", "degree", "linear", "span", "real_points", "stability"}
    assert doc["index_sum"] is None and doc["theorem3"] and doc["undecomposed_points"] == 0
    lines = read_description(doc)
    half, angle, _ = lines.nearest([0.3, 0.9, 0.0])       # on the plane: angle 0
    assert half.family == 0 and angle < 1e-15
    half, angle, _ = lines.nearest([1.0, 0.0, 0.1])
    # kinetic angle to the plane: atan(sqrt(I3) w3 / (sqrt(I1) w1))
    assert abs(angle - np.arctan(np.sqrt(2.0) * 0.1)) < 1e-12 and half.family == 0
    old = {k: v for k, v in doc.items() if k not in ("families", "theorem3")}
    old["schema"] = "eps_ros/description/1"
    assert read_description(old).families == ()


def test_monitor_events_on_the_free_so4_body_match_the_euler_top_rate():
    body, pairs = free_body(J4)
    path = eps.trajectory(eps.model_of(body), 60.0)
    events = eps.reversal_events(path)
    first = events[0]
    assert first.kind == "unstable_steady" and first.half.family is not None
    (where,) = np.flatnonzero(np.abs(first.half.direction) > 0.5 * np.abs(
        first.half.direction).max())
    i, j = pairs[where]
    assert (i, j) == (0, 2)                      # the start: 1 % off the rotation E13
    omega = np.sqrt(2.0 * first.energy / (J4[i] + J4[j]))
    rate = euler_rates(J4, i, j, omega).real.max()
    assert abs(first.values["e_folding_time"] - 1.0 / rate) < 1e-3 / rate
    kinds = [e.kind for e in events]
    assert kinds[:3] == ["unstable_steady", "departure", "flip"]
    assert events[2].values["from_family"] == first.half.family == events[2].half.family


def test_analyze_a_custom_symmetric_top_prints_the_family_and_no_index_sum(tmp_path):
    spec = tmp_path / "top.yaml"
    spec.write_text("name: symmetric_top\nlabels: [wx, wy, wz]\n"
                    "structure_constants:\n"
                    "  - [[0, 0, 0], [0, 0, 1], [0, -1, 0]]\n"
                    "  - [[0, 0, -1], [0, 0, 0], [1, 0, 0]]\n"
                    "  - [[0, 1, 0], [-1, 0, 0], [0, 0, 0]]\n"
                    "inertia: [[1, 0, 0], [0, 1, 0], [0, 0, 2]]\n")
    args = [sys.executable, "-m", "eps_ros.cli", "analyze", "--set", "system=custom",
            "--set", f"custom.file={spec}"]
    text = subprocess.run(args, capture_output=True, text=True, check=True).stdout
    assert "family 0: dimension 1 (as a set of lines), degree 1, linear" in text
    assert "Theorem 3 (index sum) does not apply" in text and "index sum 2" not in text
    doc = json.loads(subprocess.run(args + ["--json"], capture_output=True, text=True,
                                    check=True).stdout)
    assert doc["index_sum"] is None and len(doc["families"]) == 1
    np.testing.assert_allclose(doc["families"][0]["span"], np.eye(3)[:2], atol=1e-12)


def test_the_shipped_free_so4_config_starts_near_its_unstable_rotation():
    """config/free_so4.yaml is the free so(4) body and starts 1 % off the unstable E13."""
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    model = eps.custom_model(root / "config" / "systems" / "free_so4.yaml")
    body, pairs = free_body(J4)
    np.testing.assert_array_equal(model.system.inertia, body.inertia)
    np.testing.assert_allclose(model.system.algebra.c, body.algebra.c)
    sim = Simulation(model)
    w = sim.system.full_omega(sim.z_initial)
    e13 = coordinate(pairs, (1, 0, 2))
    assert 0.005 < np.arccos(abs(w @ body.inertia @ e13) / np.sqrt(
        (w @ body.inertia @ w) * (e13 @ body.inertia @ e13))) < 0.02


def test_a_multiple_component_is_counted_not_decomposed():
    """y0^2 = 0 (twice): the line y0 = 0 of P^2 taken twice, whose witness point is singular.

    A non-reduced component is not decomposed (that needs deflation); it is counted, and
    steady_motions says so (``undecomposed``), rather than reporting nothing silently.
    """
    from eps_ros.dynamics.witness_sets import decompose
    P = np.zeros((2, 3, 3))
    P[0, 0, 0], P[1, 0, 0] = 1.0, 2.0
    decomposition = decompose(P)
    assert decomposition.components == [] and decomposition.singular_points == 1
    reduced = np.zeros((2, 3, 3))
    reduced[0, 0, 0], reduced[1, 0, 1] = 1.0, 1.0      # y0^2 = y0 y1 = 0: the line, reduced
    # (decompose symmetrizes the quadrics: y0 y1 is given by one entry)
    (line,) = decompose(reduced).components
    assert (line.dimension, line.degree) == (1, 1)
    np.testing.assert_allclose(np.abs(line.span[0]), 0.0, atol=1e-12)   # y0 = 0

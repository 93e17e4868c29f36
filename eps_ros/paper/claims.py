"""Every checkable statement of the paper, each with the computation that checks it.

A :class:`Claim` says where the paper makes it (equation, theorem, figure), what
it says, the verdict once checked against the general engine (``holds``,
``holds with a correction`` — the corrected form is what is measured — or
``does not hold``: the printed form, measured to show it), the test of the
suite that asserts it, and ``measure()``: the residual of this run.
:mod:`.report` turns a run of them into docs/paper.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from ..dynamics import catalog
from ..dynamics.eps_system import EPSSystem
from ..dynamics.lie_algebra import LieAlgebra
from ..dynamics.simulation import Simulation
from ..dynamics.steady_motions import steady_motions
from .systems import sleigh, suslov

HOLDS, CORRECTED, FAILS = "holds", "holds with a correction", "does not hold"


@dataclass
class Claim:
    """One statement of the paper and how it is checked."""

    where: str
    statement: str
    verdict: str
    test: str
    measure: callable = field(repr=False)
    correction: str = ""      # the heading of the derivation in docs/paper.md


def friction_polynomial(m, J0, xi, u0, k):
    """Return det(lambda M - R) of (3.2) linearised at (u0, 0, 0), derived (coefficients)."""
    return np.array([J0 / m, k * (J0 + m * xi**2) / m**2, xi * u0 * k / m, 0.0])


def printed_polynomial(m, J0, xi, u0, k):
    """Return (3.4) as printed: its linear coefficient lacks the factor k."""
    return np.array([J0 / m, (J0 + m * xi**2) / m**2, xi * u0 * k / m, 0.0])


def _rng(seed):
    return np.random.default_rng(seed)


def random_suslov(rng):
    """Return a random SPD inertia and constraint vector of a Suslov top."""
    b = rng.standard_normal((3, 3))
    return b @ b.T + np.eye(3), rng.standard_normal(3)


# -- Section 1 -----------------------------------------------------------------------
def _euler_equations():
    """(1.3) on so(3) with E_i = hat(e_i) is Euler's I w' = I w x w (1.6 without a)."""
    rng = _rng(1)
    inertia = np.diag([1.0, 2.0, 3.5])
    sysm = EPSSystem(LieAlgebra.so(3), inertia)
    worst = 0.0
    for _ in range(20):
        w = rng.standard_normal(3)
        lhs = inertia @ sysm.full_omega(sysm.field(sysm.reduce_omega(w)))
        worst = max(worst, np.abs(lhs - np.cross(inertia @ w, w)).max() / (w @ w))
    return worst


def _energy_first_integral():
    """(1.5): dT/dt = w.I w' = 0 along (1.4) when K = 0 (relative to |w|^3)."""
    worst = 0.0
    for name in ("suslov", "chaplygin_sleigh", "euler_top", "suslov_son"):
        sysm = catalog.build(catalog.defaults() | {"system": name}).system
        M = sysm.N.T @ sysm.inertia @ sysm.N
        z = _rng(2).standard_normal((50, sysm.p))
        rate = np.einsum("bi,ij,bj->b", z, M, sysm.field(z))
        scale = np.abs(M).max() * np.abs(sysm.Q).max() * np.linalg.norm(z, axis=1) ** 3
        worst = max(worst, float(np.max(np.abs(rate) / scale)))
    return worst


def _suslov_steady_set():
    """(1.8): the steady rotations are omega_0 = mu a x Ia (sine of the angle)."""
    rng, worst = _rng(3), 0.0
    for _ in range(10):
        inertia, a = random_suslov(rng)
        lines = steady_motions(suslov(inertia, a).system).lines
        if len(lines) != 1:
            return math.inf
        d, w = np.cross(a, inertia @ a), lines[0].omega
        worst = max(worst, np.linalg.norm(np.cross(w, d)) / (np.linalg.norm(w) *
                                                              np.linalg.norm(d)))
    return worst


def _suslov_stability_sign():
    """After (1.8), corrected: the half mu > 0 is stable, eigenvalue -mu (I13^2/I1 + I23^2/I2)."""
    I1, I2, I3, I13, I23 = 2.0, 3.0, 4.0, 1.0, 0.8
    inertia = np.array([[I1, 0, I13], [0, I2, I23], [I13, I23, I3]])
    line = steady_motions(suslov(inertia, [0, 0, 1]).system).lines[0]
    mu = line.omega[1] / I13
    expected = -mu * (I13**2 / I1 + I23**2 / I2)
    got = max(line.eigenvalues, key=abs).real
    return abs(got - expected) / abs(expected) if mu > 0 and got < 0 else math.inf


def _suslov_printed_sign():
    """After (1.8), as printed: mu > 0 unstable. The fraction of random tops where it holds."""
    rng, agree = _rng(4), 0
    for _ in range(10):
        inertia, a = random_suslov(rng)
        line = steady_motions(suslov(inertia, a).system).lines[0]
        d = np.cross(a, inertia @ a)
        mu = line.omega @ d / (d @ d)
        agree += (max(line.eigenvalues, key=abs).real > 0) == (mu > 0)
    return agree / 10


def _suslov_limits():
    """(1.7): omega(t) -> +-omega_0 as t -> +-infinity (at the orbit's energy)."""
    inertia, a = random_suslov(_rng(5))
    model = suslov(inertia, a)
    w_stable = steady_motions(model.system).lines[0].omega
    w0 = model.system.project(_rng(6).standard_normal(3))
    worst = 0.0
    for dt, sign in ((0.01, 1.0), (-0.01, -1.0)):
        sim = Simulation(model, dt=dt, initial_omega=w0)
        sim.step(20000)
        target = sign * np.sqrt(sim.energy) * w_stable
        worst = max(worst, np.abs(sim.omega - target).max() / np.linalg.norm(target))
    return worst


def _suslov_degenerate():
    """Ia = rho a: every omega is steady (the reduced field vanishes)."""
    model = suslov(np.diag([1.0, 2.0, 3.0]), [0, 0, 1])
    if not steady_motions(model.system).all_steady:
        return math.inf
    sim = Simulation(model, dt=0.01, initial_omega=[0.3, -0.7, 0.0])
    sim.step(1000)
    return float(np.abs(sim.omega - [0.3, -0.7, 0.0]).max())


# -- Section 2 -----------------------------------------------------------------------
def _se2_brackets():
    """(2.1): [X_xi, X_phi] = -X_eta, [X_eta, X_phi] = X_xi, [X_xi, X_eta] = 0."""
    c = LieAlgebra.se2().c
    want = np.zeros((3, 3, 3))
    want[0, 2, 1], want[2, 0, 1] = -1.0, 1.0
    want[1, 2, 0], want[2, 1, 0] = 1.0, -1.0
    return float(np.abs(c - want).max())


def _sleigh_equations():
    """(2.5) against the engine's reduced field, eta = 0 and eta != 0."""
    rng, worst = _rng(7), 0.0
    m, J0, xi = 1.7, 0.35, 0.6
    for eta in (0.0, 0.23, -0.4):
        sysm = sleigh(J0, xi, eta, m).system
        J = J0 + m * (xi**2 + eta**2)
        M = np.array([[1.0, -eta], [-m * eta, J]])
        for _ in range(10):
            u, w = rng.standard_normal(2)
            du, dw = np.linalg.solve(M, [xi * w * w, -m * xi * u * w])
            f = sysm.full_omega(sysm.field(sysm.reduce_omega(np.array([u, 0.0, w]))))
            worst = max(worst, abs(f[0] - du), abs(f[2] - dw))
    return worst


def _sleigh_stability():
    """Straight motions stable iff xi u0 > 0; eigenvalue -m xi u0 / (J0 + m xi^2)."""
    m, J0, worst = 1.3, 0.3, 0.0
    for xi, eta in ((0.4, 0.0), (-0.6, 0.3), (0.5, -0.25)):
        line = steady_motions(sleigh(J0, xi, eta, m).system).lines[0]
        u0 = line.omega[0]
        if not (line.asymptotically_stable and xi * u0 > 0):
            return math.inf
        want = -m * xi * u0 / (J0 + m * xi**2)
        worst = max(worst, abs(max(line.eigenvalues, key=abs).real - want) / abs(want))
    return worst


def _sleigh_turn_eta():
    """Measure the Proposition: with eta != 0 the turn is still pi A (O1 keeps the yaw)."""
    from .sleigh_turns import run
    worst = 0.0
    for A, eta in ((2.0, 0.15), (3.0, -0.3)):
        r = run(A, eta=eta)
        worst = max(worst, abs(abs(r["yaw"][-1] - r["yaw"][0]) - math.pi * A) / (math.pi * A))
    return worst


# -- Section 3 -----------------------------------------------------------------------
def _friction_equations():
    """(3.2) against the engine (eta = 0 and eta != 0)."""
    rng, worst = _rng(8), 0.0
    m, J0, xi, k = 1.3, 0.4, 0.5, 2.5
    for eta in (0.0, 0.3):
        sysm = sleigh(J0, xi, eta, m, friction=k).system
        inertia = sysm.inertia
        for _ in range(10):
            w = rng.standard_normal(3)
            u, v, om = w
            # (3.1) in e(2): dP/dt = (om * P_v, -om * P_u - k v, v P_u - u P_v)
            P = inertia @ w
            rhs = np.array([om * P[1], -om * P[0] - k * v, v * P[0] - u * P[1]])
            dw = sysm.full_omega(sysm.field(sysm.reduce_omega(w)))
            worst = max(worst, np.abs(inertia @ dw - rhs).max())
    return worst


def _friction_polynomial(printed=False):
    """(3.4): the characteristic polynomial at (u0, 0, 0) against the engine's spectrum."""
    m, J0, xi, k = 1.3, 0.4, 0.5, 3.0
    worst = 0.0
    for eta in (0.0, 0.35):
        sysm = sleigh(J0, xi, eta, m, friction=k).system
        for u0 in (1.2, -0.8):
            eig = np.sort_complex(np.linalg.eigvals(sysm.jacobian(np.array([u0, 0.0, 0.0]))))
            poly = (printed_polynomial if printed else friction_polynomial)(m, J0, xi, u0, k)
            roots = np.sort_complex(np.roots(poly))
            worst = max(worst, np.abs(eig - roots).max())
    return worst


def _friction_limits():
    """(3.5): lambda_2 -> -m xi u0 / (J0 + m xi^2) as k -> infinity (error at k = 1e4)."""
    m, J0, xi, u0, k = 1.3, 0.4, 0.5, 1.1, 1e4
    sysm = sleigh(J0, xi, 0.0, m, friction=k).system
    lam3, lam2, _ = np.sort(np.linalg.eigvals(sysm.jacobian(np.array([u0, 0.0, 0.0]))).real)
    limit = -m * xi * u0 / (J0 + m * xi**2)
    return abs(lam2 - limit) / abs(limit)


def _friction_turn_limit():
    """Measure Section 3's limit: the friction sleigh's turn against the Chaplygin sleigh's."""
    return _figure("friction_limit")


# -- Section 4 -----------------------------------------------------------------------
@cache
def _random_sets():
    """Random conservative systems p = 2..8 and their steady sets (shared by Section 4)."""
    rng = _rng(9)
    out = []
    for p in range(2, 9):
        n = 3 if p < 3 else 6 if p < 6 else 10
        algebra = LieAlgebra.so({3: 3, 6: 4, 10: 5}[n])
        for _ in range(4):
            a = rng.standard_normal((n, n))
            sysm = EPSSystem(algebra, a @ a.T + 0.5 * np.eye(n),
                             rng.standard_normal((n - p, n)) if n > p else None)
            out.append((sysm, steady_motions(sysm)))
    return out


def _theorem1():
    """Theorem 1: for p = 2 there is one SLSM (unless every motion is steady); misses."""
    return float(sum(not (s.all_steady or len(s.lines) == 1)
                     for sysm, s in _random_sets() if sysm.p == 2))


def _theorem2():
    """Theorem 2: the spectrum of (4.6) at mu z0 is mu times that at z0."""
    worst = 0.0
    for sysm, s in _random_sets():
        for line in s.lines:
            for mu in (2.5, -0.7):
                eig = np.sort_complex(np.linalg.eigvals(sysm.jacobian(mu * line.z)))
                want = np.sort_complex(mu * line.eigenvalues)
                worst = max(worst, np.abs(eig - want).max() / (1 + np.abs(want).max()))
    return worst


def _theorem3():
    """Theorem 3: the index sum is chi(S^{p-1}) = 1 + (-1)^{p+1}; systems where it is not."""
    return float(sum(s.index_sum is not None and s.index_sum != 1 + (-1) ** (sysm.p + 1)
                     for sysm, s in _random_sets()))


def _corollaries():
    """Corollaries 1-2: odd p has an odd number (>= 1) of SLSMs; systems where not."""
    return float(sum(s.index_sum is not None and len(s.lines) % 2 == 0
                     for sysm, s in _random_sets() if sysm.p % 2 == 1))


def _euler_top():
    """Measure the Euler top's lines: on the principal axes, indices 2, -2, 2."""
    return _figure("euler_top_lines")


def _suslov_son():
    """Measure (1.7) in SO(n), n = 4, 5: omega -> +omega_0 from near -omega_0."""
    return _figure("suslov_son_reversal")


#: Checks of the full-size figures made in this process (name -> checks).
_figure_checks = {}


def remember_figure(name, checks):
    """Keep the checks of a full-size figure just made, so the claims do not redo it."""
    _figure_checks[name] = checks


def figure_checks(name):
    """Return the checks of the full-size figure ``name`` (computed once per process)."""
    if name not in _figure_checks:
        from . import FIGURES
        module = {m.NAME: m for m in FIGURES}[name]
        _figure_checks[name] = module.checks(module.compute())
    return _figure_checks[name]


def _figure(name, index=None):
    checks = figure_checks(name)
    return max(c["residual"] for c in (checks if index is None else [checks[index]]))


CLAIMS = [
    Claim("(1.3), (1.6)", "on so(3) the EPS equations are Euler's I ω̇ + ω × Iω = 0 (plus λa)",
          HOLDS, "test_eps_system.py::test_euler_equations_from_1_3", _euler_equations),
    Claim("(1.5)", "the energy T = ½ ω·Iω is a first integral when K = 0", HOLDS,
          "test_integrators.py::test_gauss_conserves_energy_over_1e5_steps",
          _energy_first_integral),
    Claim("(1.8)", "Suslov's steady rotations are ω₀ = μ a × Ia", HOLDS,
          "test_paper_systems.py::test_suslov_steady_set_is_eq_1_8", _suslov_steady_set),
    Claim("after (1.8)", "ω₀ = μ a × Ia is unstable for μ > 0, stable for μ < 0 (share of 10 "
          "random tops where it holds)", FAILS,
          "test_paper_systems.py::test_suslov_steady_set_is_eq_1_8",
          _suslov_printed_sign, "The Suslov top's direction of stability"),
    Claim("after (1.8), corrected", "the half μ > 0 is asymptotically stable, eigenvalue "
          "−μ(I₁₃²/I₁ + I₂₃²/I₂) (a = e₃)", CORRECTED,
          "test_paper_systems.py::test_suslov_eigenvalue_closed_form", _suslov_stability_sign,
          "The Suslov top's direction of stability"),
    Claim("(1.7)", "ω(t) → ±ω₀ as t → ±∞: the top turns itself around", HOLDS,
          "test_paper_systems.py::test_suslov_asymptotics_eq_1_7", _suslov_limits),
    Claim("Section 1", "if Ia = ρa every motion is steady (ω = const)", HOLDS,
          "test_paper_systems.py::test_suslov_degenerate_case_all_motions_steady",
          _suslov_degenerate),
    Claim("Fig. 1", "the motion stays on the energy ellipsoid ...", HOLDS,
          "test_paper_figures.py::test_figures_and_their_claims", lambda: _figure(
              "fig1_suslov_portrait", 0)),
    Claim("Fig. 1", "... and on the constraint plane", HOLDS,
          "test_paper_figures.py::test_figures_and_their_claims", lambda: _figure(
              "fig1_suslov_portrait", 1)),
    Claim("Fig. 1", "the flow runs from the unstable to the stable point and piles up there "
          "(no invariant measure with summable density): largest final angle [rad]", HOLDS,
          "test_paper_figures.py::test_figures_and_their_claims", lambda: _figure(
              "fig1_suslov_portrait", 2)),
    Claim("(2.1)", "[X_ξ, X_φ] = −X_η, [X_η, X_φ] = X_ξ, [X_ξ, X_η] = 0", HOLDS,
          "test_lie_algebra.py::test_se2_structure_constants_are_eq_2_1", _se2_brackets),
    Claim("(2.5)", "the sleigh's equations u̇ − ηω̇ = ξω², (J₀ + mξ² + mη²)ω̇ − mηu̇ = −mξuω",
          HOLDS, "test_eps_system.py::test_chaplygin_sleigh_is_eq_2_5", _sleigh_equations),
    Claim("Fig. 2", "G = (ξ, η) and J₀ as the model is built; the blade is v = 0 (2.2)", HOLDS,
          "test_paper_figures.py::test_figures_and_their_claims",
          lambda: _figure("fig2_sleigh_geometry")),
    Claim("Section 2", "straight motions are stable iff ξu₀ > 0, eigenvalue −mξu₀/(J₀ + mξ²)",
          HOLDS, "test_paper_systems.py::test_sleigh_stability_sign", _sleigh_stability),
    Claim("Section 2, Fig. 3", "the total turn is Δφ = πA, A² = 1 + J₀/(mξ²), whatever the "
          "start (A = 1.5, 2, 3, 5)", HOLDS,
          "test_paper_figures.py::test_figures_and_their_claims",
          lambda: _figure("fig3_sleigh_turns")),
    Claim("Proposition (Section 2)", "with η ≠ 0 the O₁ frame moves as η = 0: the turn is "
          "still πA", HOLDS, "test_paper_systems.py::test_sleigh_total_turn_is_pi_A",
          _sleigh_turn_eta),
    Claim("(3.2)", "the friction sleigh's equations", HOLDS,
          "test_eps_system.py::test_friction_sleigh_is_eq_3_2", _friction_equations),
    Claim("(3.4)", "the characteristic polynomial λ[λ²J₀/m + λ(J₀ + mξ²)/m² + ξu₀k/m]: "
          "largest distance of its roots from the spectrum", FAILS,
          "test_paper_systems.py::test_friction_characteristic_polynomial",
          lambda: _friction_polynomial(printed=True), "The friction sleigh's polynomial (3.4)"),
    Claim("(3.4), corrected", "λ[λ²J₀/m + λk(J₀ + mξ²)/m² + ξu₀k/m] (η = 0 and η ≠ 0)",
          CORRECTED, "test_paper_systems.py::test_friction_characteristic_polynomial",
          _friction_polynomial, "The friction sleigh's polynomial (3.4)"),
    Claim("(3.5)", "λ₂ → −mξu₀/(J₀ + mξ²) as k → ∞ (relative error at k = 10⁴; it is O(1/k))",
          HOLDS, "test_paper_systems.py::test_friction_large_k_limits", _friction_limits),
    Claim("Section 3", "as k → ∞ the friction sleigh becomes the Chaplygin sleigh: its total "
          "turn → the Chaplygin sleigh's (relative difference at k = 300)", HOLDS,
          "test_paper_figures.py::test_figures_and_their_claims", _friction_turn_limit),
    Claim("Section 3", "(3.1) is a closed system on the algebra e(3)", CORRECTED,
          "test_eps_system.py::test_friction_sleigh_is_eq_3_2",
          lambda: None, "Section 3's algebra"),
    Claim("Theorem 1", "p = 2: exactly one SLSM (or all motions steady); random systems "
          "where not", HOLDS, "test_steady_motions.py::test_theorems_on_random_systems",
          _theorem1),
    Claim("Theorem 2", "the spectrum of (4.6) at μz₀ is μ times the spectrum at z₀", HOLDS,
          "test_steady_motions.py::test_theorems_on_random_systems", _theorem2),
    Claim("Theorem 3", "the index sum (4.7) is χ(S^{p−1}) = 1 + (−1)^{p+1}; random "
          "systems p = 2..8 where not", HOLDS,
          "test_steady_motions.py::test_theorems_on_random_systems", _theorem3),
    Claim("Corollaries 1, 2", "odd p: an odd number (≥ 1) of SLSMs; systems where not",
          HOLDS, "test_steady_motions.py::test_theorems_on_random_systems", _corollaries),
    Claim("Section 4", "Euler top: three SLSMs along the principal axes, indices 2, 2, −2",
          HOLDS, "test_paper_systems.py::test_euler_top_three_slsms_and_indices", _euler_top),
    Claim("Section 1, SO(n)", "(1.7) for Suslov's problem in SO(n) (n = 4, 5)", HOLDS,
          "test_paper_systems.py::test_n_dimensional_suslov_reversal", _suslov_son),
]


def run():
    """Return [(claim, residual or None)] for every claim, measured now (None: a reading)."""
    out = []
    for claim in CLAIMS:
        r = claim.measure()
        out.append((claim, None if r is None else float(r)))
    return out

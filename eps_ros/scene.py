"""The geometry the pictures draw, from a description document (numpy only).

Shared by the Rerun mirror, the RViz markers of eps/markers and the paper's figures.

The reduced phase space is drawn where it fits in 3D: in omega itself when
n = 3 (the Suslov top, the sleighs, the Euler top), in the coordinates
z = N^T omega of ker A (N orthonormal) when p <= 3 otherwise.  Energy levels
are T = 1/2 omega.I omega (eq. 1.5); an SLSM (eq. 4.3) is drawn as its two
half-lines up to that level, each coloured by its own stability; a family of
steady motions (a plane of them for n = 3) as its curve on that level, each
piece coloured by the stability of its members.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .dynamics.description import FamilyMember, SteadyLines

#: RGB of each half-line stability (description "stability").
STABILITY_COLORS = {
    "asymptotically_stable": (60, 200, 110),
    "stable": (80, 150, 255),
    "neutral": (150, 150, 150),
    "degenerate": (150, 150, 150),
    "unstable": (235, 70, 60),
}


@dataclass
class PhaseSpace:
    """How omega is drawn: its coordinates and the energy level in them.

    ``surface`` is the metric of the level ellipsoid x.surface.x = 2T (None when
    the coordinates are those of a plane); ``curve`` is (M, B) when the motion is
    confined to a plane (p = 2): the level ellipse x = B u, u.M.u = 2T.
    """

    basis: np.ndarray       # n x k: coordinates = omega @ basis, k = 2 or 3
    names: tuple
    surface: np.ndarray = None
    curve: tuple = None

    def coordinates(self, omega):
        """Return the drawn 3D coordinates of omega (rows of an array or one vector)."""
        x = np.asarray(omega, dtype=float) @ self.basis
        if x.shape[-1] == 2:
            x = np.concatenate([x, np.zeros(x.shape[:-1] + (1,))], axis=-1)
        return x


def phase_space(lines: SteadyLines):
    """Return the PhaseSpace of a described system, or None when it has no 3D picture."""
    system = lines.system
    n, p, N = system.n, system.p, system.N
    reduced = N.T @ system.inertia @ N      # the metric of (4.1) in z = N^T omega
    if n == 3:
        return PhaseSpace(np.eye(3), tuple(lines.labels), system.inertia,
                          (reduced, N) if p == 2 else None)
    if p == 3:
        return PhaseSpace(N, ("z1", "z2", "z3"), reduced)
    if p == 2:
        return PhaseSpace(N, ("z1", "z2"), None, (reduced, np.eye(3)[:, :2]))
    return None


def ellipse(metric2, two_t, basis, points=96):
    """Return the closed curve x = basis u with u.metric2.u = 2T (u in R^2)."""
    L = np.linalg.cholesky(metric2)
    s = np.linspace(0.0, 2.0 * np.pi, points)
    circle = np.stack([np.cos(s), np.sin(s)], axis=1) * math.sqrt(two_t)
    u = np.linalg.solve(L.T, circle.T).T
    return u @ basis.T


def ellipsoid_wireframe(metric, two_t, rings=9, points=72):
    """Return meridians and parallels of x.metric.x = 2T, a list of (k, 3) strips."""
    L = np.linalg.cholesky(metric)
    r = math.sqrt(two_t)

    def to_level(unit):
        return np.linalg.solve(L.T, (unit * r).T).T

    s = np.linspace(0.0, 2.0 * np.pi, points)
    strips = []
    for lat in np.linspace(-np.pi / 2, np.pi / 2, rings + 2)[1:-1]:
        strips.append(to_level(np.stack([np.cos(lat) * np.cos(s), np.cos(lat) * np.sin(s),
                                         np.full_like(s, np.sin(lat))], axis=1)))
    half = np.linspace(-np.pi / 2, np.pi / 2, points // 2)
    for lon in np.linspace(0.0, np.pi, rings, endpoint=False):
        strips.append(to_level(np.stack([np.cos(half) * np.cos(lon), np.cos(half) * np.sin(lon),
                                         np.sin(half)], axis=1)))
    return strips


def half_line_segments(lines: SteadyLines, space: PhaseSpace, energy):
    """Return [(label, segment (2, 3), stability)] of every half-line up to energy T."""
    out = []
    for half in lines.halves:
        d = half.direction / math.sqrt(half.direction @ lines.inertia @ half.direction)
        end = space.coordinates(d * math.sqrt(2.0 * energy))
        sign = "+" if half.sign > 0 else "-"
        out.append((f"line {half.line}{sign}: {half.stability.replace('_', ' ')}",
                    np.stack([np.zeros(3), end]), half.stability))
    return out


def family_curves(lines: SteadyLines, space: PhaseSpace, energy, points=120):
    """Return [(label, strip (k, 3), stability)] of each drawn family on the level T.

    A linear family of dimension 1 is a plane of steady motions: its curve on the
    level is the ellipse omega(s) = sqrt(2T) (cos s u1 + sin s u2) (u I-orthonormal),
    cut into strips where the stability of its members changes.  A non-linear
    family is drawn through its real points; one that fills the space (every motion
    is steady) is not drawn.
    """
    out = []
    scale = math.sqrt(2.0 * energy)
    for k in range(len(lines.families)):
        U, real = lines.family_geometry(k)
        if U is not None and U.shape[1] == 2:
            s = np.linspace(0.0, 2.0 * np.pi, points)
            curve = scale * (np.outer(np.cos(s), U[:, 0]) + np.outer(np.sin(s), U[:, 1]))
        elif U is None and len(real):
            curve = scale * real
        else:
            continue
        kinds = [FamilyMember(lines, k, w / scale).stability for w in curve]
        start = 0
        for j in range(1, len(curve) + 1):
            if j == len(curve) or kinds[j] != kinds[start]:
                out.append((f"family {k}: {kinds[start].replace('_', ' ')}",
                            space.coordinates(curve[start:min(j + 1, len(curve))]), kinds[start]))
                start = j
    return out


def unit_sphere_wireframe(rings=7, points=72):
    """Return parallels and meridians of the unit sphere (the space of axis directions)."""
    return ellipsoid_wireframe(np.eye(3), 1.0, rings, points)


def body_box(inertia):
    """Return (half sizes, principal axes as columns, principal moments) of a box with inertia I.

    A homogeneous box with half sizes a_i has I_i = m/3 (a_j^2 + a_k^2), so
    a_i^2 is proportional to I_j + I_k - I_i; the box is scaled to fit in the
    unit sphere the rotation axis is traced on.  An inertia that breaks the
    triangle inequality I_i <= I_j + I_k (the catalog's Suslov top does) belongs
    to no rigid body: its box gets the thinnest side drawn, 0.04.
    """
    moments, axes = np.linalg.eigh(np.asarray(inertia, dtype=float).reshape(3, 3))
    total = moments.sum()
    squares = np.maximum(total - 2.0 * moments, 0.0)
    half = np.sqrt(squares / squares.max()) if squares.max() > 0 else np.ones(3)
    half = np.maximum(half, 0.08) * 0.5
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return half, axes, moments


def sleigh_outline(xi, eta):
    """Return (hull, blade) in the sleigh's frame at O: a plank around O and (xi, eta)."""
    size = max(abs(xi), abs(eta), 0.25)
    x0, x1 = min(0.0, xi) - 0.35 * size, max(0.0, xi) + 0.35 * size
    y0, y1 = min(0.0, eta) - 0.25 * size, max(0.0, eta) + 0.25 * size
    hull = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
    blade = np.array([[-0.3 * size, 0.0], [0.3 * size, 0.0]])
    return hull, blade


def planar(points, x, y, yaw):
    """Return body-frame 2D points placed at pose (x, y, yaw)."""
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.asarray(points, dtype=float)
    return np.stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]], axis=1)

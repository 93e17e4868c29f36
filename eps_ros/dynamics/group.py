"""Reconstruction on the group: dg/dt = g * sum_i omega_i E_i (left-invariant fields, eq. 1.2).

Each step is one right multiplication by an exact group element exp(Omega),
with Omega from the fourth-order Magnus expansion on the two Gauss nodes of the
step, so g stays on the group to rounding: a unit quaternion for SO(3), an
(x, y, yaw) pose for E(2) (eqs. 2.5_12), an orthogonal matrix for SO(n).
"""

from __future__ import annotations

import math

import numpy as np

from .kernels import compile_kernel, linear_map, terms

#: The two Gauss nodes on [0, 1], where the Magnus step samples omega.
GAUSS_NODES = (0.5 - math.sqrt(3.0) / 6.0, 0.5 + math.sqrt(3.0) / 6.0)


def hermite_weights(s):
    """Return the weights of (w0, h f0, w1, h f1) in the cubic Hermite at s in [0, 1]."""
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2)


def hermite(z0, z1, f0, f1, h, s, weights=None):
    """Return the cubic Hermite interpolant of a step (z0, f0) -> (z1, f1) at fraction s."""
    a, b, c, d = weights or hermite_weights(s)
    b, d = b * h, d * h
    return [a * x + b * f + c * y + d * g for x, y, f, g in zip(z0, z1, f0, f1)]


class MagnusStep:
    """Omega with g(t + theta h) = g(t) exp(Omega) to O(h^5) along one step of the reduced state.

    The full omega at the two Gauss nodes of [t, t + theta h] comes from the cubic
    Hermite interpolant of the step (z0, f0) -> (z1, f1), mapped by N; then, for
    right multiplication, Omega = k/2 (a + b) + sqrt(3)/12 k^2 [a, b] with
    k = theta h (the commutator term has the opposite sign of the usual
    dY/dt = A Y form).  Pure Python on generated kernels: one state, no numpy call.
    """

    def __init__(self, system):
        self.full = linear_map(system.N, "full_omega")
        self._magnus = compile_kernel(magnus_source(system.N, system.algebra), "magnus")

    def __call__(self, z0, z1, f0, f1, h, theta=1.0):
        """Return Omega (a tuple of n floats) for the part theta of the step z0 -> z1."""
        return self._magnus(z0, z1, f0, f1, h, theta)


def magnus_source(N, algebra):
    """Return the source of magnus(z0, z1, f0, f1, h, theta) -> tuple, the step of MagnusStep.

    With a, b the cubic Hermite values of the step (z0, f0) -> (z1, f1) of length h
    at the Gauss nodes theta c1, theta c2, and A = N a, B = N b, the result is
    k/2 (A + B) + sqrt(3)/12 k^2 [A, B], k = theta h.
    """
    n, p = N.shape
    lines = ["def magnus(z0, z1, f0, f1, h, theta):", "    k = theta * h"]
    for w, c in zip("pr", GAUSS_NODES):
        # cubic Hermite weights at s = theta c (see hermite_weights)
        lines += [f"    s = theta * {c!r}", "    s2 = s * s", "    s3 = s2 * s",
                  f"    {w}0 = 2.0 * s3 - 3.0 * s2 + 1.0", f"    {w}1 = (s3 - 2.0 * s2 + s) * h",
                  f"    {w}2 = 3.0 * s2 - 2.0 * s3", f"    {w}3 = (s3 - s2) * h"]
    lines += ["    half = 0.5 * k", f"    q = {math.sqrt(3.0) / 12.0!r} * k * k"]
    for j in range(p):
        lines.append(f"    a{j} = p0 * z0[{j}] + p1 * f0[{j}] + p2 * z1[{j}] + p3 * f1[{j}]")
        lines.append(f"    b{j} = r0 * z0[{j}] + r1 * f0[{j}] + r2 * z1[{j}] + r3 * f1[{j}]")
    for name, src in (("A", "a"), ("B", "b")):
        for i in range(n):
            lines.append(f"    {name}{i} = {terms(N[i], [f'{src}{j}' for j in range(p)])}")
    products = [f"A{i} * B{j}" for i in range(n) for j in range(n)]
    rows = []
    for k in range(n):
        bracket = algebra.c[:, :, k].ravel()
        rows.append(f"half * (A{k} + B{k})"
                    + (f" + q * ({terms(bracket, products)})" if np.any(bracket) else ""))
    lines.append(f"    return ({', '.join(rows)},)")
    return "\n".join(lines) + "\n"


def quat_multiply(q, r):
    """Hamilton product of quaternions stored as (x, y, z, w)."""
    x1, y1, z1, w1 = q
    x2, y2, z2, w2 = r
    return ([
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    ])


def _sinc_half(angle):
    """Return sin(angle/2) / angle, accurate for small angles."""
    if angle < 1e-4:
        return 0.5 - angle * angle / 48.0
    return math.sin(0.5 * angle) / angle


def quat_exp(v):
    """Return the unit quaternion of the rotation by the vector v (angle |v|)."""
    x, y, z = v
    angle = math.sqrt(x * x + y * y + z * z)
    k = _sinc_half(angle)
    return (k * x, k * y, k * z, math.cos(0.5 * angle))


def quat_rotate(q, v):
    """Return R(q) v for a unit quaternion (x, y, z, w): v + 2 w (u x v) + 2 u x (u x v)."""
    x, y, z, w = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty, vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx)


def quat_to_matrix(q):
    """Return the rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_matrix(R):
    """Return the unit quaternion (x, y, z, w), w >= 0, of a rotation matrix.

    Shepperd's method: the largest of w, x, y, z is found from the trace and the
    diagonal first and the others divided by it, so no square root of a tiny number.
    """
    R = np.asarray(R, dtype=float)
    t = np.trace(R)
    k = int(np.argmax([t, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        r = math.sqrt(1.0 + t)
        q = (0.5 * (R[2, 1] - R[1, 2]) / r, 0.5 * (R[0, 2] - R[2, 0]) / r,
             0.5 * (R[1, 0] - R[0, 1]) / r, 0.5 * r)
    else:
        i, j, m = k - 1, k % 3, (k + 1) % 3
        r = math.sqrt(1.0 + R[i, i] - R[j, j] - R[m, m])
        v = [0.0, 0.0, 0.0]
        v[i] = 0.5 * r
        v[j] = 0.5 * (R[j, i] + R[i, j]) / r
        v[m] = 0.5 * (R[m, i] + R[i, m]) / r
        q = (*v, 0.5 * (R[m, j] - R[j, m]) / r)
    q = np.array(q)
    return tuple(map(float, q if q[3] >= 0.0 else -q))


class Pose:
    """A group element moved by right multiplication; subclasses fix the representation."""

    #: The group's name in the description ('so3', 'se2', 'matrix').
    group = ""
    #: Names of the pose columns written by ``eps-ros simulate``.
    columns: tuple = ()

    @classmethod
    def identity(cls, algebra):
        """Return the identity of the group whose Lie algebra is ``algebra``."""
        return cls()

    def right_multiply_exp(self, omega_step):
        """Move to g exp(sum_i omega_step_i E_i) (right multiplication)."""
        raise NotImplementedError

    def values(self):
        """Return the pose columns as floats."""
        raise NotImplementedError

    def drift(self):
        """Return how far the stored element is from the group (0 up to rounding)."""
        return 0.0

    def copy(self):
        """Return an independent copy."""
        raise NotImplementedError


class Attitude(Pose):
    """SO(3) attitude as a unit quaternion (x, y, z, w), body to world."""

    group = "so3"
    columns = ("qx", "qy", "qz", "qw")

    def __init__(self, q=(0.0, 0.0, 0.0, 1.0)):
        self.q = tuple(float(c) for c in q)

    def right_multiply_exp(self, omega_step):
        """Move to g exp(omega_step); omega_step is a body rotation vector."""
        x, y, z, w = quat_multiply(self.q, quat_exp(omega_step))
        # renormalising removes only rounding: both factors are unit quaternions
        k = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
        self.q = (k * x, k * y, k * z, k * w)

    def values(self):
        """Return (qx, qy, qz, qw)."""
        return self.q

    def copy(self):
        """Return an independent copy."""
        return Attitude(self.q)

    def drift(self):
        """Return |1 - |q||."""
        return abs(1.0 - math.sqrt(sum(c * c for c in self.q)))

    def matrix(self):
        """Return the rotation matrix."""
        return quat_to_matrix(self.q)


class PlanarPose(Pose):
    """E(2) pose (x, y, yaw) of the moving frame's origin O, eqs. (2.5_12)."""

    group = "se2"
    columns = ("x", "y", "yaw")

    def __init__(self, x=0.0, y=0.0, yaw=0.0):
        self.x, self.y, self.yaw = float(x), float(y), float(yaw)

    def right_multiply_exp(self, omega_step):
        """Move to g exp(omega_step); omega_step is a body twist (a, b, theta) of se(2)."""
        a, b, th = (float(c) for c in omega_step)
        # exp of the twist: translation V(theta) (a, b) in the body frame
        if abs(th) < 1e-4:
            s = 1.0 - th * th / 6.0
            cm = th / 2.0 - th**3 / 24.0
        else:
            s = math.sin(th) / th
            cm = (1.0 - math.cos(th)) / th
        dx = s * a - cm * b
        dy = cm * a + s * b
        c0, s0 = math.cos(self.yaw), math.sin(self.yaw)
        self.x += c0 * dx - s0 * dy
        self.y += s0 * dx + c0 * dy
        # yaw is kept unwrapped so the total turn (pi*A for the sleigh) is readable
        self.yaw += th

    def values(self):
        """Return (x, y, yaw)."""
        return (self.x, self.y, self.yaw)

    def copy(self):
        """Return an independent copy."""
        return PlanarPose(self.x, self.y, self.yaw)


class MatrixPose(Pose):
    """A general matrix group element g (d x d), e.g. SO(n) or a custom matrix group."""

    group = "matrix"

    @classmethod
    def identity(cls, algebra):
        """Return the identity matrix of the group of ``algebra`` (given by its basis)."""
        return cls(algebra)

    def __init__(self, algebra, g=None):
        self.algebra = algebra
        d = algebra.basis.shape[1]
        self.g = np.eye(d) if g is None else np.asarray(g, dtype=float)
        self.columns = tuple(f"g{i + 1}{j + 1}" for i in range(d) for j in range(d))
        self.orthogonal = bool(np.allclose(algebra.basis + algebra.basis.transpose(0, 2, 1), 0))
        # imported here, before the first step: scipy.linalg is 0.2 s of import that the
        # systems without a matrix pose (most) should not pay at every start
        from scipy.linalg import expm
        self._expm = expm

    def right_multiply_exp(self, omega_step):
        """Move to g expm(sum_i omega_step_i E_i)."""
        g = self.g @ self._expm(self.algebra.matrix(omega_step))
        if self.orthogonal:
            # one Newton step of the polar decomposition removes the rounding drift
            g = 0.5 * g @ (3.0 * np.eye(g.shape[0]) - g.T @ g)
        self.g = g

    def copy(self):
        """Return an independent copy."""
        return MatrixPose(self.algebra, self.g.copy())

    def values(self):
        """Return the entries of g, row-major."""
        return tuple(float(v) for v in self.g.ravel())

    def drift(self):
        """Return max |g^T g - 1| for an orthogonal group, else 0."""
        if not self.orthogonal:
            return 0.0
        return float(np.abs(self.g.T @ self.g - np.eye(self.g.shape[0])).max())


def magnus_path(system, Z, h):
    """Return the Magnus steps Omega (steps x n) of a whole path Z (steps + 1 x p) of step h.

    The same fourth-order step as :class:`MagnusStep` (the cubic Hermite of each step at
    its two Gauss nodes, then k/2 (A + B) + sqrt(3)/12 k^2 [A, B]), for every step at once.
    """
    Z = np.asarray(Z, dtype=float)
    F = system.field(Z)
    z0, z1, f0, f1 = Z[:-1], Z[1:], F[:-1], F[1:]
    nodes = []
    for c in GAUSS_NODES:
        w0, w1, w2, w3 = hermite_weights(c)
        nodes.append(system.full_omega(w0 * z0 + w1 * h * f0 + w2 * z1 + w3 * h * f1))
    A, B = nodes
    n = A.shape[1]
    # [A, B]_k = sum_ij c_ij^k A_i B_j, as one product (a three-operand einsum is slow)
    bracket = (A[:, :, None] * B[:, None, :]).reshape(-1, n * n) @ \
        system.algebra.c.reshape(n * n, n)
    return 0.5 * h * (A + B) + (math.sqrt(3.0) / 12.0 * h * h) * bracket


def attitude_path(q0, steps_omega):
    """Return the attitudes (steps + 1 x 4) q0, q0 exp(Omega_1), ... of Magnus steps Omega.

    The products are formed as a prefix scan (log2(steps) passes over the whole
    path) and each renormalised, so the path is the sequential one to rounding.
    """
    Q = np.vstack([np.asarray(q0, dtype=float)[None, :],
                   _quat_exps(np.asarray(steps_omega, dtype=float))])
    shift = 1
    while shift < len(Q):
        Q[shift:] = _quat_products(Q[:-shift], Q[shift:])
        shift *= 2
    return Q / np.linalg.norm(Q, axis=1)[:, None]


class AttitudePath:
    """The attitudes along one stretch of a path, each computed only when asked for.

    ``start`` is the attitude before the stretch (x, y, z, w), or the AttitudePath
    before it; ``steps_omega`` its Magnus steps.  Indexing gives a function
    returning the attitude after that step (what :meth:`ReversalDetector.observe_pose`
    takes): a forecast needs the pose of two states of thousands, so the prefix
    scan runs only on a stretch that holds one of them, and a stretch's last
    attitude is its steps' product (a pairwise reduction).
    """

    def __init__(self, start, steps_omega):
        self._start, self._omega = start, np.asarray(steps_omega, dtype=float)
        self._all = self._last = None

    def __len__(self):
        """Return the number of steps."""
        return len(self._omega)

    def __getitem__(self, k):
        """Return the function giving the attitude after step k (a list for a slice)."""
        if isinstance(k, slice):
            return [self[j] for j in range(*k.indices(len(self)))]
        return lambda: tuple(self.attitudes()[k].tolist())

    def _first(self):
        start = self._start
        return start.last() if isinstance(start, AttitudePath) else np.asarray(start, float)

    def attitudes(self):
        """Return every attitude of the stretch (steps x 4)."""
        if self._all is None:
            self._all = attitude_path(self._first(), self._omega)[1:]
        return self._all

    def last(self):
        """Return the attitude after the last step."""
        if self._all is not None:
            return self._all[-1]
        if self._last is None:
            Q = _quat_exps(self._omega)
            while len(Q) > 1:
                odd = Q[-1:] if len(Q) % 2 else Q[:0]
                Q = np.vstack([_quat_products(Q[0:-1:2] if len(Q) % 2 else Q[0::2],
                                              Q[1::2]), odd])
            q = _quat_products(self._first()[None, :], Q)[0] if len(Q) else self._first()
            self._last = q / np.linalg.norm(q)
        return self._last


def _quat_exps(v):
    """Return the unit quaternions exp(v_i / 2) of rotation vectors v (steps x 3)."""
    angle = np.sqrt(np.einsum("ij,ij->i", v, v))
    small = angle < 1e-4
    k = np.where(small, 0.5 - angle * angle / 48.0,
                 np.sin(0.5 * angle) / np.where(small, 1.0, angle))
    return np.column_stack([k[:, None] * v, np.cos(0.5 * angle)])


def _quat_products(q, r):
    """Return the Hamilton products q_i r_i of two arrays of quaternions (x, y, z, w)."""
    x1, y1, z1, w1 = q.T
    x2, y2, z2, w2 = r.T
    return np.column_stack([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])

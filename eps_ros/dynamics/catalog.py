"""The system catalog: parameter names, defaults, and the systems of the paper.

Parameter names here are the ones the ROS node declares.  ``build(params)``
takes a flat dict (``{"system": "suslov", "suslov.inertia": [...], ...}``;
missing names take their defaults) and returns a :class:`Model`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .arguments import instance, real, shown
from .custom_system import load_custom
from .eps_system import EPSSystem, check_spd
from .errors import ModelError
from .group import Attitude, MatrixPose, PlanarPose, Pose
from .lie_algebra import LieAlgebra


@dataclass(frozen=True)
class Parameter:
    """A catalog parameter: name, default, type and what it means."""

    name: str
    default: object
    kind: str              # 'string', 'double', 'integer', 'bool', 'double_array'
    description: str
    minimum: float = None  # inclusive; for doubles and integers
    maximum: float = None
    positive: bool = False  # strictly > minimum (minimum is 0 then)


SYSTEMS = ("suslov", "chaplygin_sleigh", "caratheodory_sleigh", "euler_top", "suslov_son",
           "custom")

PARAMETERS = (
    Parameter("system", "suslov", "string", "which EPS system: " + ", ".join(SYSTEMS)),
    Parameter("suslov.inertia", [2.0, 0.0, 1.0, 0.0, 3.0, 0.8, 1.0, 0.8, 4.0], "double_array",
              "Suslov top inertia tensor I, 9 values row-major, symmetric positive definite"),
    Parameter("suslov.constraint", [0.0, 0.0, 1.0], "double_array",
              "Suslov constraint vector a (body frame), (a, omega) = 0, eq. 1.6; nonzero"),
    Parameter("euler_top.inertia", [1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 3.0],
              "double_array", "Euler top inertia tensor, 9 values row-major, SPD"),
    Parameter("sleigh.mass", 1.0, "double", "sleigh mass m [kg], in (0, 1e6]", 0.0, 1e6, True),
    Parameter("sleigh.inertia", 0.3, "double",
              "sleigh moment of inertia J0 about the centre of mass [kg m^2], in (0, 1e6]",
              0.0, 1e6, True),
    Parameter("sleigh.xi", 0.4, "double",
              "centre of mass along the blade, xi [m] (eq. 2.3), in [-100, 100]; 0 makes every "
              "motion steady", -100.0, 100.0),
    Parameter("sleigh.eta", 0.0, "double",
              "centre of mass across the blade, eta [m], in [-100, 100]", -100.0, 100.0),
    Parameter("sleigh.friction", 5.0, "double",
              "viscous friction k on the lateral velocity (caratheodory_sleigh, eq. 3.1), "
              "in [0, 1e6]", 0.0, 1e6),
    Parameter("suslov_son.n", 4, "integer", "dimension n of SO(n), 3..8", 3, 8),
    Parameter("suslov_son.mass_tensor", [], "double_array",
              "mass tensor J, n*n values row-major, SPD; inertia operator Omega -> J Omega + "
              "Omega J; empty = a default asymmetric J"),
    Parameter("custom.file", "", "string", "YAML file of a custom system (see docs/custom.md)"),
    Parameter("initial.omega", [], "double_array",
              "initial full omega (n values), projected onto the constraints; empty = just off "
              "the unstable half-line of the first steady motion (the Euler top: off its "
              "middle axis towards the minor one, so it keeps flipping)"),
    Parameter("integration.method", "gauss4", "string",
              "integrator: gauss4, gauss6 (implicit, energy-conserving), rk4, rk8 (explicit)"),
    Parameter("integration.dt", 1e-2, "double",
              "integration step [s], in [1e-6, 0.1]; the state is interpolated between steps",
              1e-6, 0.1),
)

PARAMETER_BY_NAME = {p.name: p for p in PARAMETERS}


def defaults():
    """Return the default value of every catalog parameter."""
    return {p.name: (list(p.default) if isinstance(p.default, list) else p.default)
            for p in PARAMETERS}


@dataclass(eq=False)
class Model:
    """A system ready to run: its name, the EPSSystem and how its pose is reconstructed.

    Parameters
    ----------
    name : str
        The catalog name (``suslov``, ...) or the custom system's.
    system : EPSSystem
        (g, I, A, K), eqs. (1.3), (1.4), (3.1).
    pose : type or None
        The pose class: a unit quaternion on SO(3), (x, y, yaw) on E(2) (eq.
        2.5_12), a matrix for other matrix groups, None without a group.
    default_start : numpy.ndarray or None
        The full omega a run starts from when ``initial.omega`` is empty (scaled
        to T = 1); None: just off the unstable half-line of the first SLSM.

    """

    name: str
    system: EPSSystem
    pose: type[Pose] | None     # how the pose is reconstructed (None: no group to move on)
    default_start: np.ndarray | None = None

    @property
    def group(self) -> str:
        """Return the group's name in the description ('so3', 'se2', 'matrix' or 'none')."""
        return self.pose.group if self.pose is not None else "none"

    def initial_pose(self) -> Pose | None:
        """Return the identity pose (None if the model has no pose)."""
        return self.pose.identity(self.system.algebra) if self.pose is not None else None


def _vector(params, name, length):
    v = np.asarray(params[name], dtype=float).ravel()
    if v.size != length:
        raise ModelError(f"{name} must have {length} values; got {v.size}")
    if not np.all(np.isfinite(v)):
        raise ModelError(f"{name} must be finite; it contains NaN or inf")
    return v


def check_scalar(spec, value):
    """Return ``value`` as a float, or raise ModelError saying which range it must be in."""
    return real(spec.name, value, spec.minimum, spec.maximum, spec.positive, numbers_only=False)


def _scalar(params, name):
    return check_scalar(PARAMETER_BY_NAME[name], params[name])


def systems_using(name):
    """Return the catalog systems whose model depends on parameter ``name``."""
    prefix = name.split(".")[0]
    if prefix == "sleigh":
        return ("caratheodory_sleigh",) if name == "sleigh.friction" else \
            ("chaplygin_sleigh", "caratheodory_sleigh")
    return tuple(s for s in SYSTEMS if s == prefix)


def sleigh_inertia(m, J0, xi, eta):
    """Return the inertia matrix of T in (2.3), coordinates (u, v, omega)."""
    return np.array([[m, 0.0, -m * eta],
                     [0.0, m, m * xi],
                     [-m * eta, m * xi, J0 + m * (xi * xi + eta * eta)]])


def son_default_mass_tensor(n):
    """Return a fixed SPD, fully asymmetric mass tensor for SO(n) (eigenvectors off-axis).

    Eigenvalues 0.25 * 2^k, mixed by a fixed rotation so that no constraint lies
    along an eigenvector; from the default start the reversal takes ~20 s of sim
    time for n = 3..6 (a flatter J makes it minutes).
    """
    d = np.diag(0.25 * 2.0 ** np.arange(n))
    rot = np.eye(n)
    for i in range(n - 1):
        c, s = np.cos(0.7 + 0.1 * i), np.sin(0.7 + 0.1 * i)
        g = np.eye(n)
        g[i, i], g[i, i + 1], g[i + 1, i], g[i + 1, i + 1] = c, -s, s, c
        rot = rot @ g
    return rot @ d @ rot.T


def suslov_son_system(n, J):
    """Return the n-dimensional Suslov problem of Section 1 on so(n).

    Inertia operator Omega -> J Omega + Omega J; T = 1/4 tr(Omega^T (J Omega + Omega J)),
    so I_ab = 1/2 tr(E_a^T (J E_b + E_b J)).  Constraints Omega_ij = 0, 2 <= i < j <= n
    leave the p = n - 1 velocities Omega_1k.
    """
    alg = LieAlgebra.so(n, angular_velocity=False)
    E = alg.basis
    inertia = 0.5 * np.einsum("aji,jk,bki->ab", E, J, E) + \
        0.5 * np.einsum("aji,bjk,ki->ab", E, E, J)
    rows = []
    for k, label in enumerate(alg.labels):
        i, j = int(label[1]), int(label[2])
        if i >= 2 and j >= 2:
            row = np.zeros(alg.n)
            row[k] = 1.0
            rows.append(row)
    return EPSSystem(alg, inertia, rows or None, name="suslov_son")


#: How far the Euler top's default start is off its middle axis, towards the minor one.
EULER_OFFSET = 1e-2


def euler_top_start(inertia):
    """Return the Euler top's default start: near the middle axis, off the separatrix.

    The general default start (along the unstable eigenvector of (4.6)) lies on
    the unstable manifold, which for the free top is the separatrix itself:
    |m|^2 = 2 T I_2, a pair of planes through the middle axis.  A motion on it
    creeps towards the opposite axis and stays there but for rounding: one flip.
    A start tilted by EULER_OFFSET towards the axis of least inertia is on a
    periodic orbit close to the separatrix: it flips back and forth (every ~21 s
    for diag(1, 2, 3)).
    """
    _, axes = np.linalg.eigh(inertia)
    return axes[:, 1] + EULER_OFFSET * axes[:, 0]


def build(params) -> Model:
    """Return the Model selected by ``params`` (flat dict; missing names take defaults).

    Every failure is a ModelError: linear algebra that cannot finish on the
    values given says so instead of escaping as LinAlgError.
    """
    try:
        # values near the floats' limits are refused by the checks, with a reason, not
        # announced by numpy's overflow warnings on the way
        with np.errstate(over="ignore", invalid="ignore"):
            return _build(params)
    except (np.linalg.LinAlgError, FloatingPointError, OverflowError) as exc:
        raise ModelError(f"system {params.get('system', 'suslov')!r} cannot be built from "
                         f"these values: {exc}") from None


def catalog_model(name="suslov", parameters=None) -> Model:
    """Return one of the paper's systems, as the simulator node would run it.

    Parameters
    ----------
    name : str
        ``suslov`` (eq. 1.6), ``chaplygin_sleigh`` (eqs. 2.2-2.5),
        ``caratheodory_sleigh`` (eqs. 3.1-3.2), ``euler_top``, ``suslov_son``
        (Section 1) or ``custom`` (with ``custom.file``).
    parameters : dict, optional
        Catalog parameters by their ROS names, e.g. ``{"sleigh.xi": 0.4}``;
        missing ones take their defaults (docs/ros.md, "Parameters"; inertia in
        kg m^2, masses in kg, lengths in m, friction k in kg/s).

    Returns
    -------
    Model
        ``name``, ``system`` (the :class:`EPSSystem`) and ``pose`` (how its
        group element is reconstructed).

    Raises
    ------
    ModelError
        A value that builds no valid system, with what is allowed.

    """
    if not isinstance(name, str):
        raise ModelError(f"name must be a system's name, one of {', '.join(SYSTEMS)}; got "
                         f"{shown(name)}")
    if parameters is not None and not isinstance(parameters, dict):
        raise ModelError("parameters must be a dict of catalog parameters by their ROS names, "
                         f"e.g. {{'sleigh.xi': 0.4}}; got {shown(parameters)}")
    return build({**(parameters or {}), "system": name})


def model_of(system, name=None) -> Model:
    """Return a :class:`Model` for an :class:`EPSSystem` built from arrays.

    Parameters
    ----------
    system : EPSSystem
        The system (g, I, A, K) of eqs. (1.3), (1.4), (3.1).
    name : str, optional
        The model's name (default: the system's).

    Returns
    -------
    Model
        With a matrix-group pose when the algebra was given by basis matrices
        (g moves by dg/dt = g sum omega_i E_i), no pose otherwise.

    """
    instance("system", system, EPSSystem, "EPSSystem(LieAlgebra(...), inertia, constraints)")
    if name is not None and not isinstance(name, str):
        raise ModelError(f"name must be a str or None; got {shown(name)}")
    pose = MatrixPose if system.algebra.basis is not None else None
    return Model(name or system.name, system, pose)


def custom_model(path) -> Model:
    """Return the system of a custom YAML file (format: docs/custom.md), validated.

    Parameters
    ----------
    path : str or os.PathLike
        The file: basis matrices or structure constants, inertia, constraints,
        dissipation.

    Returns
    -------
    Model
        As :func:`model_of` gives it.

    Raises
    ------
    ModelError
        What is wrong with the file (antisymmetry, Jacobi identity, SPD inertia, rank).

    """
    instance("path", path, (str, os.PathLike), "a file name")
    return model_of(load_custom(os.fspath(path)), name="custom")


def _build(params) -> Model:
    full = defaults()
    unknown = set(params) - set(full)
    if unknown:
        raise ModelError(f"unknown parameters {sorted(unknown)}; known: {sorted(full)}")
    full.update(params)
    name = full["system"]
    if name == "suslov":
        inertia = _vector(full, "suslov.inertia", 9).reshape(3, 3)
        a = _vector(full, "suslov.constraint", 3)
        if np.linalg.norm(a) == 0.0:
            raise ModelError("suslov.constraint must be a nonzero vector a")
        return Model(name, EPSSystem(LieAlgebra.so(3), inertia, [a], name=name), Attitude)
    if name == "euler_top":
        inertia = _vector(full, "euler_top.inertia", 9).reshape(3, 3)
        system = EPSSystem(LieAlgebra.so(3), inertia, None, name=name)
        return Model(name, system, Attitude, euler_top_start(system.inertia))
    if name in ("chaplygin_sleigh", "caratheodory_sleigh"):
        m = _scalar(full, "sleigh.mass")
        J0 = _scalar(full, "sleigh.inertia")
        xi = _scalar(full, "sleigh.xi")
        eta = _scalar(full, "sleigh.eta")
        inertia = sleigh_inertia(m, J0, xi, eta)
        if name == "chaplygin_sleigh":
            sysm = EPSSystem(LieAlgebra.se2(), inertia, [[0.0, 1.0, 0.0]], name=name)
        else:
            k = _scalar(full, "sleigh.friction")
            sysm = EPSSystem(LieAlgebra.se2(), inertia, None, np.diag([0.0, k, 0.0]), name=name)
        return Model(name, sysm, PlanarPose)
    if name == "suslov_son":
        n = full["suslov_son.n"]
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 3 <= n <= 8:
            raise ModelError(f"suslov_son.n must be an integer in 3..8; got {n!r}")
        if len(full["suslov_son.mass_tensor"]) == 0:
            J = son_default_mass_tensor(n)
        else:
            J = _vector(full, "suslov_son.mass_tensor", n * n).reshape(n, n)
            J = check_spd(J, "suslov_son.mass_tensor")
        return Model(name, suslov_son_system(n, J), MatrixPose)
    if name == "custom":
        path = full["custom.file"]
        if not path:
            raise ModelError("system 'custom' needs custom.file: the path of a system YAML")
        return model_of(load_custom(path), name)
    raise ModelError(f"unknown system {name!r}; allowed: {', '.join(SYSTEMS)}")

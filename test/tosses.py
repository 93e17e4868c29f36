"""Hand tosses of a racquet-like rigid body, as a phone's gyroscope would record them.

An independent computation: Euler's equations with a small drag torque, written out
here and integrated by scipy's DOP853 (not the engine), in the principal frame; the
recorded omega is rotated into a sensor frame a few degrees off the principal axes
and gets white gyroscope noise.  The exact crossings of the middle axis's hyperplane
(omega_2 = 0 in the principal frame) come from the dense output's root.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

#: Principal moments of a racquet-like body [kg m^2]: the handle axis small, two close.
MOMENTS = np.array([1.0, 9.0, 10.0]) * 1e-3
#: Drag torque -DRAG I omega [1/s]: |omega| loses a few percent per second.
DRAG = 0.03


@dataclass
class Toss:
    """One toss: the recorded samples and what really happened."""

    t: np.ndarray            # sample times [s]
    omega: np.ndarray        # recorded, sensor frame, with noise [rad/s]
    exact: np.ndarray        # true omega in the principal frame at t [rad/s]
    sensor: np.ndarray       # rotation matrix: sensor components = sensor @ principal
    axis: int                # the principal axis it was spun about
    solution: object         # scipy's dense output (principal frame)


def euler_field(_, w, moments=MOMENTS, drag=DRAG):
    """Return d omega / dt of the free body with a linear drag torque (principal frame)."""
    i1, i2, i3 = moments
    return np.array([(i2 - i3) * w[1] * w[2] / i1, (i3 - i1) * w[2] * w[0] / i2,
                     (i1 - i2) * w[0] * w[1] / i3]) - drag * w


def toss(rng, axis=1, rate=100.0, noise=0.03, misalignment_deg=3.0, sensor=None,
         off=(0.1, 0.3)):
    """Return a :class:`Toss` about principal ``axis`` (0, 1, 2), drawn from ``rng``.

    |omega| 8-15 rad/s, the start ``off`` rad (kinetic angle, drawn in that range) off
    the axis in a random direction, a flight of 0.8-1.2 s sampled at ``rate``, the sensor turned
    ``misalignment_deg`` about a random axis (or the rotation matrix ``sensor``: one
    body, one sensor), gyroscope noise of std ``noise``.
    """
    speed = rng.uniform(8.0, 15.0)
    off = rng.uniform(*off)
    flight = rng.uniform(0.8, 1.2)
    # in x = sqrt(I) omega the kinetic angle is Euclidean: tilt the axis by `off` there
    x_axis = np.eye(3)[axis]
    side = rng.normal(size=3)
    side -= side @ x_axis * x_axis
    side /= np.linalg.norm(side)
    x = math.cos(off) * x_axis + math.sin(off) * side
    w0 = x / np.sqrt(MOMENTS)
    w0 *= speed / np.linalg.norm(w0)
    t = np.arange(0.0, flight, 1.0 / rate)
    sol = solve_ivp(euler_field, (0.0, t[-1]), w0, method="DOP853", rtol=1e-12,
                    atol=1e-12, dense_output=True)
    exact = sol.sol(t).T
    if sensor is None:
        sensor = Rotation.from_rotvec(
            math.radians(misalignment_deg) * _unit(rng.normal(size=3))).as_matrix()
    omega = exact @ sensor.T + rng.normal(scale=noise, size=exact.shape)
    return Toss(t, omega, exact, sensor, axis, sol.sol)


def _unit(v):
    return v / np.linalg.norm(v)


def middle_axis_crossings(item):
    """Return the exact times omega_2 = 0 (principal frame) within the toss's samples."""
    f = lambda s: item.solution(s)[1]      # noqa: E731
    grid = np.linspace(item.t[0], item.t[-1], 20 * len(item.t))
    values = f(grid)
    return [brentq(f, a, b, xtol=1e-13) for a, b, fa, fb in
            zip(grid, grid[1:], values, values[1:]) if fa * fb < 0.0]


def required(item, crossings):
    """Return the crossings whose arrival the recording shows: the exact solution's closest
    approach to the opposite half comes at least 0.1 s before the flight ends."""
    out = []
    for c in crossings:
        s = np.linspace(c, item.t[-1], 2000)
        x = np.sqrt(MOMENTS)[:, None] * item.solution(s)
        angle = np.arccos(np.abs(x[1]) / np.linalg.norm(x, axis=0))
        j = int(np.argmin(angle))
        if j < len(s) - 1 and s[j] < item.t[-1] - 0.1:
            out.append(c)
    return out


#: The monitor holds a motion by a half within this kinetic angle (reversal.HOLD_ANGLE).
HOLD = 0.5


def middle_angle(item, s, sign):
    """Return the exact motion's kinetic angle at times s to the half sign * e_2 [rad]."""
    x = np.sqrt(MOMENTS)[:, None] * item.solution(s)
    return np.arccos(np.clip(sign * x[1] / np.linalg.norm(x, axis=0), -1.0, 1.0))


def reachable(item, crossings, end, margin=0.05):
    """Return the crossings the monitor must report within a window that ends at ``end``.

    After the crossing the exact motion comes within HOLD - margin of the opposite half
    of the middle axis, two samples before ``end``: it is held there, so the turn is
    reported, arrived or not.  The margin keeps out the cases the gyroscope noise
    decides (a closest approach at the hold bound itself).
    """
    step = item.t[1] - item.t[0]
    out = []
    for c in crossings:
        if c > end - 2 * step:
            continue
        s = np.linspace(c, end - 2 * step, 2000)
        sign = math.copysign(1.0, float(item.solution(c + 1e-6)[1]))
        if middle_angle(item, s, sign).min() < HOLD - margin:
            out.append(c)
    return out


def ambiguous(item, crossings, end, margin=0.05):
    """Return the crossings whose closest approach before ``end`` is within margin of HOLD."""
    step = item.t[1] - item.t[0]
    out = []
    for c in crossings:
        if c > end - 2 * step:
            out.append(c)
            continue
        s = np.linspace(c, end, 2000)
        sign = math.copysign(1.0, float(item.solution(c + 1e-6)[1]))
        if abs(middle_angle(item, s, sign).min() - HOLD) <= margin:
            out.append(c)
    return out


def cut_short(item, crossing):
    """Return a time after ``crossing`` when the motion is held by the opposite half (three
    samples within 0.42 rad) but has not reached its closest approach there, or None."""
    step = item.t[1] - item.t[0]
    s = np.linspace(crossing, item.t[-1], 4000)
    sign = math.copysign(1.0, float(item.solution(crossing + 1e-6)[1]))
    angle = middle_angle(item, s, sign)
    inside = np.flatnonzero(angle < 0.42)
    if not inside.size:
        return None
    end = float(s[inside[0]]) + 3 * step
    return end if end < float(s[np.argmin(angle)]) - step else None

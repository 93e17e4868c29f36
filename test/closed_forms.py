"""Closed forms the monitor's tests compare against (derived in docs/monitor.md)."""

import math

import numpy as np
from scipy.special import ellipk


def suslov_rate(inertia, energy):
    """K of chi' = K sin(chi) for the Suslov top with a = e3, I12 = 0: the unstable eigenvalue."""
    I1, I2, I13, I23 = inertia[0, 0], inertia[1, 1], inertia[0, 2], inertia[1, 2]
    return math.sqrt(2 * energy * (I13**2 / I1 + I23**2 / I2) / (I1 * I2))


def suslov_transit(rate, angle_from, angle_to):
    """Time for chi' = K sin chi from angle_from past chi = 0 to angle_to before chi = pi."""
    return math.log(1.0 / (math.tan(angle_from / 2) * math.tan(angle_to / 2))) / rate


def euler_half_period(inertia, omega):
    """T/2 of the Euler top's omega(t) (Landau and Lifshitz, Mechanics, section 37)."""
    I1, I2, I3 = inertia
    h = 0.5 * np.sum(inertia * omega**2)
    M2 = np.sum((inertia * omega) ** 2)
    if M2 > 2 * h * I2:
        lam = math.sqrt((I3 - I2) * (M2 - 2 * h * I1) / (I1 * I2 * I3))
        k2 = (I2 - I1) * (2 * h * I3 - M2) / ((I3 - I2) * (M2 - 2 * h * I1))
    else:
        lam = math.sqrt((I2 - I1) * (2 * h * I3 - M2) / (I1 * I2 * I3))
        k2 = (I3 - I2) * (M2 - 2 * h * I1) / ((I2 - I1) * (2 * h * I3 - M2))
    return 2 * ellipk(k2) / lam

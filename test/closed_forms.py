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


def euler_crossing_time(inertia, omega):
    """Time from omega until omega_2 next vanishes, for the free Euler top I1 < I2 < I3.

    Landau and Lifshitz, Mechanics, section 37.  For M^2 > 2 h I2: omega_1 = A1 cn(tau),
    omega_2 = A2 sn(tau), omega_3 = A3 dn(tau); for M^2 < 2 h I2 the suffixes 1 and 3
    trade places (omega_1 = A1 dn, omega_3 = A3 cn, and lambda, k^2 with them);
    tau = lambda t.  Each parametrization runs forward with its dn component positive
    and omega_2 rising through 0; two symmetries of Euler's equations that keep the
    zeros of omega_2 bring a state there: (w1, w2, w3) -> (-w1, w2, -w3) and
    (w1, -w2, -w3) (and their product).  From the amplitude phi0 of the state
    (sn = sin phi0, cn = cos phi0, 0 < phi0 < pi), the next zero of sn is at
    tau = 2 K(k): the time is (2 K - F(phi0, k)) / lambda.
    """
    from scipy.special import ellipkinc
    I1, I2, I3 = inertia
    w = np.array(omega, float)
    h = 0.5 * np.sum(np.array(inertia) * w**2)
    M2 = np.sum((np.array(inertia) * w) ** 2)
    dn, cn = (2, 0) if M2 > 2 * h * I2 else (0, 2)
    if w[dn] < 0:
        w = w * [-1.0, 1.0, -1.0]
    if w[1] < 0:        # the symmetry (their product) that keeps the dn component
        w = w * ([-1.0, -1.0, 1.0] if dn == 2 else [1.0, -1.0, -1.0])
    if M2 > 2 * h * I2:
        lam = math.sqrt((I3 - I2) * (M2 - 2 * h * I1) / (I1 * I2 * I3))
        k2 = (I2 - I1) * (2 * h * I3 - M2) / ((I3 - I2) * (M2 - 2 * h * I1))
        A2 = math.sqrt((2 * h * I3 - M2) / (I2 * (I3 - I2)))
        Acn = math.sqrt((2 * h * I3 - M2) / (I1 * (I3 - I1)))
    else:
        lam = math.sqrt((I2 - I1) * (2 * h * I3 - M2) / (I1 * I2 * I3))
        k2 = (I3 - I2) * (M2 - 2 * h * I1) / ((I2 - I1) * (2 * h * I3 - M2))
        A2 = math.sqrt((M2 - 2 * h * I1) / (I2 * (I2 - I1)))
        Acn = math.sqrt((M2 - 2 * h * I1) / (I3 * (I3 - I1)))
    phi0 = math.atan2(w[1] / A2, w[cn] / Acn)
    return (2 * ellipk(k2) - ellipkinc(phi0, k2)) / lam

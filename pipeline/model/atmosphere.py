"""The air the simulated aircraft flies in: the ISA and vertical Dryden turbulence."""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_discrete_lyapunov
from scipy.signal import cont2discrete, lfilter, ss2tf, tf2ss

__all__ = ["isa", "true_airspeed_mps", "dryden_gust"]


def isa(alt_ft: float) -> tuple[float, float]:
    """ISA troposphere / lower stratosphere: (density kg/m^3, speed of sound m/s).

    Parameters
    ----------
    alt_ft : float
        Pressure altitude, ft.

    Returns
    -------
    rho : float
        Air density, kg/m^3.
    a : float
        Speed of sound, m/s.
    """
    h = float(alt_ft) * 0.3048
    if h <= 11000.0:
        T = 288.15 - 0.0065 * h
        rho = 1.225 * (T / 288.15) ** 4.2559
    else:
        T = 216.65
        rho = 0.36392 * math.exp(-(h - 11000.0) / 6341.6)
    return rho, math.sqrt(1.4 * 287.053 * T)


def true_airspeed_mps(mach: float, alt_ft: float) -> float:
    """True airspeed V (m/s) at (``mach``, ``alt_ft``) in the ISA."""
    return float(mach) * isa(alt_ft)[1]


def dryden_gust(rng: np.random.Generator, n: int, h: float, V: float, sigma: float, L: float,
                state: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Vertical Dryden gust w_g (m/s) on a grid of step ``h``, held per step.

    Shaping filter ``H(s) = (1 + sqrt(3) tau s) / (1 + tau s)^2``, ``tau = L / V``
    (MIL-F-8785C form), discretised with the hold and driven by unit white noise
    per step, then scaled so that the stationary rms is exactly ``sigma`` (the
    stationary variance of the discrete filter from a Lyapunov equation).  The
    filter state (lfilter's ``zi``) is returned so that a following chunk goes on
    seamlessly; without one, a warm-up of 15 tau makes the start stationary.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the white noise (the warm-up draws come first).
    n : int
        Number of steps.
    h : float
        Step, s.
    V : float
        True airspeed, m/s.
    sigma : float
        Gust intensity, m/s rms.
    L : float
        Scale length, m.
    state : ndarray or None
        The filter state returned by the previous chunk; ``None`` starts afresh.

    Returns
    -------
    w_g : ndarray, shape (n,)
        The gust, m/s.
    state : ndarray
        The filter state at the end, for the next chunk.
    """
    tau = L / V
    A, B, C, D = tf2ss([math.sqrt(3.0) * tau, 1.0], [tau * tau, 2 * tau, 1.0])
    Ad, Bd, Cd, _, _ = cont2discrete((A, B, C, D), h, method="zoh")
    P = solve_discrete_lyapunov(Ad, Bd @ Bd.T)
    k = sigma / math.sqrt(float((Cd @ P @ Cd.T)[0, 0]))
    b, a = ss2tf(Ad, Bd, Cd, np.zeros((1, 1)))
    b = b[0]
    if state is None:
        m = int(15 * tau / h) + 10
        _, state = lfilter(b, a, rng.standard_normal(m), zi=np.zeros(len(a) - 1))
    w, zf = lfilter(b, a, rng.standard_normal(n), zi=np.asarray(state, dtype=float))
    return k * w, zf

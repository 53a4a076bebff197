"""The paper's seven short-period parameters of a linearised JSBSim airframe, and how well they hold it.

The linearised longitudinal model (:class:`~pipeline.jsbsim.model.Longitudinal`: speed, alpha,
theta, q) has more structure than eqs. 2-4: the phugoid, and an Nz numerator whose zeros may be
complex (``(s + z_h2)(s + z_h3)`` cannot hold those).  The parameters are therefore **fitted**:
least squares on the relative complex error of q/elevon and Nz/elevon over ``w_rad_s`` (the band
the margins live in), started from the (alpha, q) truncation; the fit residual (rms relative
error over the band and both channels) is reported with them, and whether the model's own Nz
zeros are complex.

Where those zeros are complex the paper's form can hold the airframe only as a compromise that
moves *every* parameter (the shared denominator ``a``, ``b`` and ``z_th2`` absorb the Nz misfit:
tens of percent on the F-16), so the general form of Method IV
(:class:`~pipeline.model.aircraft.NzQuadratic`, the Nz numerator ``K_nz (s^2 + nz_sum s +
nz_prod)``) is fitted too (:func:`fit_general`), started from the (alpha, q) truncation, which it
holds exactly: an aircraft file carries both (``[model.<cfg>.general]``), Method III's start and
bounds from the first, Method IV's prior and bounds for the general form from the second.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.aircraft import NzQuadratic, ShortPeriod
from .model import Longitudinal

#: the band of the fit, rad/s: 0.5-40 rad/s (about 0.08-6.4 Hz), where the crossovers of a pitch law lie
FIT_BAND_RAD_S = (0.5, 40.0)


@dataclass(frozen=True)
class ShortPeriodFit:
    """The paper's parameters fitted to one grid point's linear model."""

    sp: ShortPeriod
    residual: float  #: rms relative error of q/elevon and Nz/elevon over the band (0.01 = 1 %)
    complex_nz_zeros: bool  #: the model's own Nz/elevon zeros (short-period truncation) are complex
    nz_zeros: tuple[complex, complex]  #: those zeros, 1/s (roots of the numerator)
    general: NzQuadratic | None = None  #: the general form fitted to the same model (:func:`fit_general`)
    general_residual: float = float("nan")  #: its rms relative error over the band, as ``residual``


def _paper(x: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    K_q, z_th2, a, b, K_nz, z_h2, z_h3 = x
    den = s * s + a * s + b
    return K_q * (s + z_th2) / den, K_nz * (s + z_h2) * (s + z_h3) / den


def _general(x: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    K_q, z_th2, a, b, K_nz, nz_sum, nz_prod = x
    den = s * s + a * s + b
    return K_q * (s + z_th2) / den, K_nz * (s * s + nz_sum * s + nz_prod) / den


def _relative_fit(model, lon: Longitudinal, x0: np.ndarray, band_rad_s: tuple[float, float], n: int):
    """Least squares of ``model``'s relative complex error to ``lon`` over the band; ``(x, rms residual)``."""
    from scipy.optimize import least_squares

    w = np.geomspace(band_rad_s[0], band_rad_s[1], n)
    hq, hn = lon.freqresp(w)
    s = 1j * w

    def resid(x):
        mq, mn = model(x, s)
        eq, en = (mq - hq) / np.abs(hq), (mn - hn) / np.abs(hn)
        return np.concatenate([eq.real, eq.imag, en.real, en.imag])

    sol = least_squares(resid, x0, x_scale=np.maximum(np.abs(x0), 1e-3), method="lm", xtol=1e-12, ftol=1e-12)
    return sol.x, float(np.sqrt(np.mean(resid(sol.x) ** 2) * 2))  # per complex value: re^2 + im^2


def _block(lon: Longitudinal) -> tuple[float, float, float, float, tuple[float, float, float]]:
    """The (alpha, q) block's transfer functions: ``(K_q, z_th2, a, b, (n2, n1, n0))`` with
    ``q/d = K_q (s + z_th2) / den`` and ``Nz/d = (n2 s^2 + n1 s + n0) / den``, ``den = s^2 + a s + b``."""
    i = [1, 3]
    A, B = lon.A[np.ix_(i, i)], lon.B[i, 0]
    Cn, Dn = lon.C[1, i], lon.D[1, 0]
    a, b = -np.trace(A), np.linalg.det(A)
    # q/d = (Md s + (Ma Zd - Za Md)) / den; Nz/d = Dn + Cn adj(sI - A) B / den
    Za, Zq, Ma, Mq = A[0, 0], A[0, 1], A[1, 0], A[1, 1]
    Zd, Md = B
    # adj(sI - A) = [[s - Mq, Zq], [Ma, s - Za]]
    n1 = Dn * a + Cn[0] * Zd + Cn[1] * Md
    n0 = Dn * b + Cn[0] * (-Mq * Zd + Zq * Md) + Cn[1] * (Ma * Zd - Za * Md)
    return Md, (Ma * Zd - Za * Md) / Md, a, b, (Dn, n1, n0)


def truncation(lon: Longitudinal) -> tuple[np.ndarray, tuple[complex, complex]]:
    """Start values from the (alpha, q) block, and the Nz numerator's zeros of that block."""
    K_q, z_th2, a, b, (n2, n1, n0) = _block(lon)
    zeros = np.roots([n2, n1, n0]) if abs(n2) > 1e-12 else np.array([np.nan, np.nan])
    r = -zeros  # (s + z) form: z = -root
    if np.all(np.isreal(r)):
        z2, z3 = sorted(np.real(r))
    else:  # complex: the real pair with the same product and sum as near as a real pair can be
        mag = float(np.sqrt(abs(n0 / n2)))
        z2 = z3 = mag
    return np.array([K_q, z_th2, a, b, n2, z2, z3], dtype=float), (complex(zeros[0]), complex(zeros[1]))


def truncation_general(lon: Longitudinal) -> np.ndarray:
    """The (alpha, q) block exactly, in :class:`~pipeline.model.aircraft.NzQuadratic`'s parameters."""
    K_q, z_th2, a, b, (n2, n1, n0) = _block(lon)
    return np.array([K_q, z_th2, a, b, n2, n1 / n2, n0 / n2], dtype=float)


def fit_general(lon: Longitudinal, *, band_rad_s: tuple[float, float] = FIT_BAND_RAD_S,
                n: int = 60) -> tuple[NzQuadratic, float]:
    """The general form fitted to ``lon`` over the band as eqs. 2-4 are; ``(parameters, rms residual)``.

    Raises ``ValueError`` for a model without elevon feedthrough to Nz (``K_nz = 0``: the general
    numerator's leading coefficient, which this form divides by)."""
    if abs(lon.D[1, 0]) < 1e-12:
        raise ValueError("no elevon feedthrough to Nz (K_nz = 0): the general Nz numerator is not monic")
    x, rms = _relative_fit(_general, lon, truncation_general(lon), band_rad_s, n)
    return NzQuadratic.from_vector(x), rms


def fit_short_period(lon: Longitudinal, *, band_rad_s: tuple[float, float] = FIT_BAND_RAD_S,
                     n: int = 60) -> ShortPeriodFit:
    """Fit eqs. 2-4 to ``lon`` over ``band_rad_s`` (module docstring), and the general form beside them."""
    x0, zeros = truncation(lon)
    x, rms = _relative_fit(_paper, lon, x0, band_rad_s, n)
    if x[5] > x[6]:  # z_h2 <= z_h3, as the tables are written
        x[5], x[6] = x[6], x[5]
    try:
        general, g_rms = fit_general(lon, band_rad_s=band_rad_s, n=n)
    except ValueError:
        general, g_rms = None, float("nan")
    return ShortPeriodFit(ShortPeriod.from_vector(x), rms, bool(np.iscomplex(zeros[0]) and abs(zeros[0].imag) > 1e-9),
                          zeros, general, g_rms)


__all__ = ["ShortPeriodFit", "fit_short_period", "fit_general", "truncation", "truncation_general", "FIT_BAND_RAD_S"]

"""The "flight" airframe: the design table's short period, off by a few percent in its physics.

The design parameters are realised as physical derivatives with
:func:`pipeline.model.loop.physical_derivatives` (the same relations that
:func:`pipeline.model.loop.airframe_ss` uses), perturbed, and converted back
with :func:`short_period_from_derivatives`.
"""
from __future__ import annotations

import math

import numpy as np

from ..model.aircraft import ShortPeriod
from ..model.loop import physical_derivatives

__all__ = ["physical_derivatives", "short_period_from_derivatives", "flight_aircraft", "offset_aircraft"]


def short_period_from_derivatives(d: dict[str, float], K_nz: float) -> ShortPeriod:
    """Forward relations (scripts/design_aircraft.py ``physical()``) from derivatives.

    ``K_nz`` is passed in (it is ``-(V/g)(pi/180) Z_d``; the caller scales it).
    The Nz zeros are the roots of ``s^2 - M_q s + (Z_a M_d / Z_d - M_a)``.

    Parameters
    ----------
    d : dict
        ``{"Z_a", "Z_d", "M_a", "M_q", "M_d"}`` as from :func:`physical_derivatives`.
    K_nz : float
        The Nz gain, g per deg.

    Returns
    -------
    ShortPeriod
    """
    Za, Zd, Ma, Mq, Md = d["Z_a"], d["Z_d"], d["M_a"], d["M_q"], d["M_d"]
    a = -(Za + Mq)
    b = Za * Mq - Ma
    z = np.sort(-np.roots([1.0, -Mq, Za * Md / Zd - Ma]).real)
    return ShortPeriod(Md, (Ma * Zd - Za * Md) / Md, a, b, K_nz, float(z[0]), float(z[1]))


def flight_aircraft(design_sp: ShortPeriod, rng: np.random.Generator, mismatch_pct: float) -> ShortPeriod:
    """The "flight" airframe: the design one with each physical derivative off by a few percent.

    The design parameters are realised as physical derivatives
    (:func:`physical_derivatives`), each derivative is multiplied by
    ``1 + N(0, mismatch_pct / 100)``, and the result is converted back to a
    consistent :class:`ShortPeriod` (``K_nz`` scales with ``Z_d`` since
    ``K_nz = -(V/g)(pi/180) Z_d`` at fixed V; the Nz zeros follow from the
    derivatives).  Whatever small inconsistency the design table itself has
    (rounding, interpolation) is carried over additively, so ``mismatch_pct = 0``
    returns the design airframe exactly.  The perturbation is redrawn (up to 100
    times) if it would make the airframe stable (``b >= 0``).

    Parameters
    ----------
    design_sp : ShortPeriod
        The design table's airframe at the test point.
    rng : numpy.random.Generator
        Draws five standard normals per attempt.
    mismatch_pct : float
        1-sigma relative error of each derivative, %.

    Returns
    -------
    ShortPeriod
        The airframe flown (``design_sp`` itself if 100 attempts all fail).
    """
    d0 = physical_derivatives(design_sp)
    sp0 = short_period_from_derivatives(d0, design_sp.K_nz)
    resid = design_sp.as_vector() - sp0.as_vector()  # table inconsistency, ~1e-6
    names = ("Z_a", "Z_d", "M_a", "M_q", "M_d")
    sig = float(mismatch_pct) / 100.0
    for _ in range(100):
        f = 1.0 + sig * rng.standard_normal(len(names))
        d = {n: d0[n] * fi for n, fi in zip(names, f)}
        sp = short_period_from_derivatives(d, design_sp.K_nz * d["Z_d"] / d0["Z_d"])
        out = ShortPeriod.from_vector(sp.as_vector() + resid)
        if out.b < 0 and all(math.isfinite(v) for v in out.as_vector()):
            return out
    return design_sp


def offset_aircraft(design_sp: ShortPeriod, rng: np.random.Generator, *, min_pct: float, max_pct: float,
                    bounds: tuple[np.ndarray, np.ndarray] | None, accept=None,
                    denominator_pct: tuple[float, float] | None = None) -> ShortPeriod:
    """A far-from-table airframe: each parameter off the table by ``min_pct``-``max_pct`` %, random sign.

    The airframe keeps the paper's structure (any parameter vector with ``M_a != 0`` has a
    physical realisation, :func:`physical_derivatives`).  A draw is kept only when it lies
    strictly inside ``bounds`` (Method III's XLB, XUB; None: anywhere), stays unstable in the open loop
    (``b < 0``) and passes ``accept`` (e.g. a stable closed loop); otherwise it is redrawn
    (up to 200 times, then the design airframe is returned).

    Parameters
    ----------
    design_sp : ShortPeriod
        The design table's airframe at the test point.
    rng : numpy.random.Generator
        Draws 14 numbers per attempt (the magnitudes, then the signs).
    min_pct, max_pct : float
        Range of the relative offset of each parameter, %.
    bounds : (ndarray, ndarray) or None
        Method III's bounds about ``design_sp``; None: the draw may lie beyond them.
    accept : callable, optional
        ``accept(sp) -> bool``, a further condition on the draw.
    denominator_pct : (float, float), optional
        The offset range of ``a`` and ``b`` instead, % (the same draws, mapped onto this range).
    """
    v0 = design_sp.as_vector()
    lo, hi = bounds if bounds is not None else (np.full(len(v0), -np.inf), np.full(len(v0), np.inf))
    for _ in range(200):
        mag = rng.uniform(min_pct, max_pct, len(v0)) / 100.0
        if denominator_pct is not None:  # the same draws, on the denominator's own range
            u = (mag[2:4] * 100.0 - min_pct) / max(max_pct - min_pct, 1e-12)
            mag[2:4] = (denominator_pct[0] + u * (denominator_pct[1] - denominator_pct[0])) / 100.0
        sign = np.where(rng.random(len(v0)) < 0.5, -1.0, 1.0)
        v = v0 * (1.0 + sign * mag)
        if np.all((v > lo) & (v < hi)) and v[3] < 0:
            sp = ShortPeriod.from_vector(v)
            if accept is None or accept(sp):
                return sp
    return design_sp

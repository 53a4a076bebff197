"""Method IV, the product's estimator: the closed-loop responses from P1, weighted by the noise in each bin.

Why not Method III's fit.  Method III fits ``H_q = Q/P2`` and ``H_nz = NZ/P2``.
In closed loop P2 carries the sensor noise and the turbulence fed back through
the controller, so those ratios are errors-in-variables estimates, and the
paper's cost treats bins whose noise differs by orders of magnitude (and two
channels whose responses differ by two orders) alike.  Method IV instead:

1. **fits the closed-loop responses from P1.**  P1 is the stick through the
   stick filter, computed in the flight computer: free of sensor noise and
   uncorrelated with the turbulence.  For parameters X the exact sampled-data
   plant ``H_q(X), H_nz(X)`` (actuator, hold, delay: :mod:`pipeline.model.loop`)
   and the known control law give ``beta = C_q H_q + C_nz H_nz`` and the
   predicted outputs ``Q = H_q/(1 + beta) P1``, ``NZ = H_nz/(1 + beta) P1``; the
   residuals ``Q - Q(X)``, ``NZ - NZ(X)`` are then the noise alone (output error);
2. **weights each bin by the noise actually present in it**: the first fit's
   residuals, smoothed over the neighbouring bins (``smooth_bins`` each side, the
   bin itself left out), give each bin's 2x2 noise covariance of (q, Nz): each
   channel's power and their cross-spectrum (turbulence enters at the elevon and
   moves both channels at once), the latter shrunk by ``channel_correlation``; the
   fit is repeated with the residuals whitened by it (``iterations`` times).  That
   makes the cost the (Whittle) likelihood of Gaussian noise of that spectrum, and
   every bin of the band is used: a bin in a null of the input weighs nothing
   because its residual is noise only;
3. **leans weakly on the design table**: each parameter has a Gaussian prior about
   the table value with a 1-sigma of ``prior_scatter`` times half its bound width
   (20 % of the table value with the paper's bounds): a parameter the data do not
   identify stays near the table, one they identify follows the data
   (maximum a posteriori).  The benchmark flies airframes 10-15 % off their table
   to check that this does not make the estimate lean on the table
   (``benchmarks/estimators.py``);
4. **tests its own structure**: the final whitened residuals must be white across frequency;
   when they are not, the estimate carries the note ``unmodelled`` (``ok; unmodelled: …``):
   the model does not hold all of the data (:mod:`pipeline.estimate.structure`);
5. **says how well it knows**: the posterior covariance ``s^2 (J'J)^-1`` through
   the exact margins gives each margin's interval
   (:mod:`pipeline.estimate.intervals`), with Student-t ends on ``4 smooth_bins``
   degrees of freedom (the real residuals each noise estimate rests on).

The fitted loop's margins come from the exact loop as for Method III
(:func:`pipeline.estimate.margins.loop_margins`), bounds, ``on bound`` and the
closed-loop check included.  The candidates measured before this one was chosen
are in ``benchmarks/results/estimators.md``.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import least_squares

from ..model.aircraft import PARAM_NAMES, Aircraft, ShortPeriod
from ..model.modal import ModalPlant
from .config import EstimatorConfig, MethodConfig
from .fitting import StackedResiduals
from .intervals import gauss_newton_cov, loop_maker, model_interval, smoothed_power
from .margins import Margins, loop_margins
from .robust import robust_margins
from .status import Issue, Status
from .structure import whiteness
from .timing import timed

#: the method's name in margins.csv
NAME = "IV"


class _ClosedLoop:
    """Predicted Q and NZ spectra from P1 for parameters X (the exact plant and the known law)."""

    def __init__(self, aircraft: Aircraft, sp, gear_down: bool, mach: float, alt_ft: float):

        ctl = aircraft.controller(gear_down, mach, alt_ft)
        self.f = sp.f_hz
        self.cq = ctl.q.discrete(aircraft.dt).freqresp(self.f, aircraft.dt)
        self.cn = ctl.nz.discrete(aircraft.dt).freqresp(self.f, aircraft.dt)
        self.plant = ModalPlant(aircraft)  # the exact P2 -> (q, Nz) response of X, as Method III's
        self.P1 = sp.P1

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted (Q, NZ) for ``x`` or a stack ``(k, 7)`` of vectors (then ``(k, n_f)`` each)."""
        hq, hn = self.plant(x, self.f)
        s = self.P1 / (1.0 + self.cq * hq + self.cn * hn)
        return hq * s, hn * s


def _noise(e: np.ndarray, half_width: int) -> np.ndarray:
    """A channel's noise standard deviation per bin from its neighbours' residuals (floored: never a zero weight).

    Leave-one-out: a bin's own residual is left out of its noise estimate, or a bin whose
    residual happens to be large would weigh itself down and the fit's scatter would be
    underestimated (the intervals too narrow)."""
    p = smoothed_power(e, half_width, leave_out=True)
    floor = max(float(np.max(p)) * 1e-10, 1e-300) if p.size else 1e-300
    return np.sqrt(np.maximum(p, floor))


def _whitener(eq: np.ndarray, en: np.ndarray, half_width: int, rho: float):
    """Per bin, the Cholesky factor ``(l11, l21, l22)`` of the 2x2 noise covariance of (q, Nz).

    The diagonal is each channel's leave-one-out smoothed residual power (:func:`_noise`); the
    off-diagonal the smoothed cross-spectrum ``<e_q conj(e_nz)>`` times ``rho`` (shrunk towards
    independence: a smoothed estimate of a correlation is biased away from zero).  Whitened
    residuals are ``w1 = e_q / l11``, ``w2 = (e_nz - l21 w1) / l22``.
    """
    sq, sn = _noise(eq, half_width), _noise(en, half_width)
    if rho <= 0:
        return sq, np.zeros(len(eq), complex), sn
    c = eq * np.conj(en)
    cross = rho * (_smooth(c.real, half_width) + 1j * _smooth(c.imag, half_width))
    l21 = np.conj(cross) / sq
    l22 = np.sqrt(np.maximum(sn ** 2 - np.abs(l21) ** 2, 1e-3 * sn ** 2))
    return sq, l21, l22


def _smooth(x: np.ndarray, half_width: int) -> np.ndarray:
    """Leave-one-out running mean of a real sequence over ``half_width`` bins each side."""
    ker = np.ones(2 * half_width + 1)
    ker[half_width] = 0.0
    return np.convolve(x, ker, "same") / np.convolve(np.ones_like(x), ker, "same")


def _fit(sp, model: _ClosedLoop, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, c: EstimatorConfig):
    """The reweighted MAP fit; ``(solution, residual function, number of data residuals, passes)``."""
    Q, NZ = sp.Q, sp.NZ
    n = len(Q)
    half = 0.5 * (hi - lo)
    prior_sd = c.prior_scatter * half if c.prior_scatter > 0 else None
    # the first pass weights each channel by its mean output power: unit-free, channels on a par
    W = (np.full(n, math.sqrt(float(np.mean(np.abs(Q) ** 2))) or 1.0), np.zeros(n, complex),
         np.full(n, math.sqrt(float(np.mean(np.abs(NZ) ** 2))) or 1.0))

    def make(W):
        l11, l21, l22 = W

        def resid(X):  # a stack of vectors (k, 7) -> (k, m): StackedResiduals
            pq, pn = model(X)
            w1 = (Q - pq) / l11
            w2 = (NZ - pn - l21 * w1) / l22
            r = [w1.real, w1.imag, w2.real, w2.imag]
            if prior_sd is not None:
                r.append((X - x0) / prior_sd)
            return np.concatenate(r, axis=-1)
        return StackedResiduals(resid, lo, hi)

    x = np.clip(x0, lo, hi)
    sol = resid = None
    for k in range(c.iterations + 1):
        resid = make(W)
        sol = least_squares(resid.fun, x, jac=resid.jac, bounds=(lo, hi), x_scale=hi - lo, method="trf",
                            max_nfev=c.max_nfev,
                            xtol=1e-10, ftol=1e-10)
        x = sol.x
        if k < c.iterations:
            pq, pn = model(x)
            W = _whitener(Q - pq, NZ - pn, c.smooth_bins, c.channel_correlation)
    return sol, resid, 4 * n, c.iterations + 1


#: relative rms misfit of the fit below which the whiteness test is not run: a misfit of 1e-4 of the
#: response moves a margin by about 1e-3 dB (20 log10(1 + 1e-4)); noise-free data fit that closely,
#: and their residual is the record's numerical remainder, never white and never of consequence
NEGLIGIBLE_MISFIT = 1e-4


def _whiteness_note(sp, model: _ClosedLoop, x: np.ndarray, fun: np.ndarray, n_data: int,
                    c: EstimatorConfig) -> Issue | None:
    """The ``unmodelled`` note of the final pass's whitened residuals ``fun`` (:func:`_fit`'s layout), or None.

    Only after a reweighting pass are the residuals whitened by the noise measured in each bin, and
    only a misfit above :data:`NEGLIGIBLE_MISFIT` of the response is tested."""
    if c.iterations == 0:
        return None
    pq, pn = model(x)
    rel = max(float(np.linalg.norm(d - p) / (np.linalg.norm(d) or 1.0)) for d, p in ((sp.Q, pq), (sp.NZ, pn)))
    if rel < NEGLIGIBLE_MISFIT:
        return None
    n = n_data // 4
    w = (fun[:n] + 1j * fun[n:2 * n], fun[2 * n:3 * n] + 1j * fun[3 * n:4 * n])
    return whiteness(w, lags=c.whiteness_lags, alpha=c.whiteness_alpha).issue()


def method_iv(sp, aircraft: Aircraft, *, x0: ShortPeriod, gear_down: bool, mach: float, alt_ft: float,
              config: MethodConfig = MethodConfig(), f_dense_hz: np.ndarray | None = None):
    """Method IV on one source's spectra: the fitted loop's margins and their intervals.

    Parameters
    ----------
    sp
        Segment spectra (:class:`pipeline.estimate.methods.Spectra`): every bin of the band is used.
    x0
        Design-table parameters at the segment's condition: the prior's centre, the
        centre of the bounds and the starting point.
    gear_down, mach, alt_ft
        The segment's configuration and condition (the control law flown).

    Returns
    -------
    MethodResult
        ``method = "IV"``, with ``fit`` and ``interval``.
    """
    from .methods import FitResult, MethodResult

    nyq = 0.5 * aircraft.sample_rate_hz
    if f_dense_hz is None:
        f_dense_hz = np.geomspace(0.05, 0.999 * nyq, 600)
    nan_beta = np.full(len(f_dense_hz), np.nan + 0j)
    nan_m = Margins(*(math.nan,) * 6, (), None)
    need = max(config.min_bins, 4)
    if len(sp.f_hz) < need:
        why = f"too few bins in the band ({len(sp.f_hz)}; need {need})"
        return MethodResult(NAME, nan_m, f_dense_hz, nan_beta, (Issue(Status.TOO_SHORT, why),))
    lo, hi = aircraft.bounds.around(x0)
    xv = x0.as_vector()
    model = _ClosedLoop(aircraft, sp, gear_down, mach, alt_ft)
    try:
        sol, resid, n_data, _ = _fit(sp, model, xv, lo, hi, config.iv)
    except (ValueError, np.linalg.LinAlgError) as exc:  # e.g. X without a physical (alpha, q) realisation
        return MethodResult(NAME, nan_m, f_dense_hz, nan_beta,
                            (Issue(Status.INTERNAL_ERROR, f"Method IV fit failed: {exc}"),))
    loop_of = loop_maker(aircraft, gear_down, mach, alt_ft)
    loop = loop_of(sol.x)
    m = loop_margins(loop, zone=config.zone, subject="the fitted model's")
    cov = gauss_newton_cov(sol.jac, sol.fun, n_data)
    # the weights are noise variances estimated from 2 (2 smooth_bins) real residuals each: Student-t ends
    dof = float(4 * config.iv.smooth_bins) if config.iv.iterations > 0 and config.iv.smooth_bins > 0 else None
    with timed("intervals"):
        iv = model_interval(loop_of, sol.x, m, cov, width=hi - lo, nyquist_hz=nyq, level=config.confidence,
                            method="posterior covariance of the noise-weighted fit through the exact margins"
                                   + (f", Student-t with {dof:g} degrees of freedom" if dof else ""), dof=dof)
    on_bound = tuple(n for n, v, a, b in zip(PARAM_NAMES, sol.x, lo, hi) if min(v - a, b - v) <= 1e-3 * (b - a))
    notes = ((Issue(Status.ON_BOUND, ", ".join(on_bound)),) if on_bound else ()) + tuple(
        i for i in [_whiteness_note(sp, model, sol.x, sol.fun, n_data, config.iv)] if i is not None)
    m = dataclasses.replace(m, issues=m.issues + notes)
    hq, hn = model.plant(sol.x, sp.f_hz)
    fit = FitResult(ShortPeriod.from_vector(sol.x), x0, lo, hi, float(np.sqrt(np.sum(sol.fun[:n_data] ** 2))),
                    float(np.sqrt(np.sum(resid(np.clip(xv, lo, hi))[:n_data] ** 2))), len(sp.f_hz), len(sp.f_hz),
                    on_bound, int(sol.nfev), hq, hn, loop_of(lo).freqresp(f_dense_hz), loop_of(hi).freqresp(f_dense_hz),
                    f_dense_hz)
    with timed("robust"):
        rob = robust_margins(loop, m)
    return MethodResult(NAME, m, f_dense_hz, loop.freqresp(f_dense_hz), m.issues, fit, iv, rob)


__all__ = ["method_iv", "NAME", "EstimatorConfig"]

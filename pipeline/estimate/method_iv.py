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
   (``benchmarks/estimators.py``).  Where it fits the general Nz form (:func:`_structure`) the prior
   and bounds are those of the file's general-form table when it has one
   (``[model.<cfg>.general]``, written by ``margins aircraft from-jsbsim``);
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
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares

from ..model.aircraft import NZQ_NAMES, PARAM_NAMES, Aircraft, NzQuadratic, ShortPeriod
from ..model.loop import LoopFactory
from ..model.modal import ModalPlant
from .config import EstimatorConfig, MethodConfig
from .fitting import StackedResiduals
from .intervals import gauss_newton_cov, model_interval, smoothed_power
from .margins import Margins, loop_margins
from .robust import robust_margins
from .status import Issue, Status
from .structure import whiteness
from .timing import timed

#: the method's name in margins.csv
NAME = "IV"


class _ClosedLoop:
    """Predicted Q and NZ spectra from P1 for parameters X (the exact plant and the known law)."""

    def __init__(self, aircraft: Aircraft, sp, gear_down: bool, mach: float, alt_ft: float, nz_form: str = "zeros"):

        ctl = aircraft.controller(gear_down, mach, alt_ft)
        self.f = sp.f_hz
        self.cq = ctl.q.discrete(aircraft.dt).freqresp(self.f, aircraft.dt)
        self.cn = ctl.nz.discrete(aircraft.dt).freqresp(self.f, aircraft.dt)
        self.plant = ModalPlant(aircraft, nz_form=nz_form)  # the exact P2 -> (q, Nz) response of X, as III's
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


def _fit(sp, model: _ClosedLoop, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, c: EstimatorConfig,
         weights=None, x_start: np.ndarray | None = None):
    """The reweighted MAP fit; ``(solution, residual function, number of data residuals, weights)``.

    ``weights``: the whitener ``(l11, l21, l22)`` of a previous fit, kept fixed (one pass, no
    reweighting: two models compared on the same noise); ``x_start``: where to start (default ``x0``)."""
    Q, NZ = sp.Q, sp.NZ
    n = len(Q)
    half = 0.5 * (hi - lo)
    prior_sd = c.prior_scatter * half if c.prior_scatter > 0 else None
    # the first pass weights each channel by its mean output power: unit-free, channels on a par
    W = (np.full(n, math.sqrt(float(np.mean(np.abs(Q) ** 2))) or 1.0), np.zeros(n, complex),
         np.full(n, math.sqrt(float(np.mean(np.abs(NZ) ** 2))) or 1.0)) if weights is None else weights
    passes = c.iterations if weights is None else 0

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

    x = np.clip(x0 if x_start is None else x_start, lo, hi)
    sol = resid = None
    for k in range(passes + 1):
        resid = make(W)
        sol = least_squares(resid.fun, x, jac=resid.jac, bounds=(lo, hi), x_scale=hi - lo, method="trf",
                            max_nfev=c.max_nfev,
                            xtol=1e-10, ftol=1e-10)
        x = sol.x
        if k < passes:
            pq, pn = model(x)
            W = _whitener(Q - pq, NZ - pn, c.smooth_bins, c.channel_correlation)
    return sol, resid, 4 * n, W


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


class _Structure(NamedTuple):
    """The fit Method IV keeps: its model form, solution, residuals, bounds, loops and the note saying so."""

    form: str  #: "zeros" (the paper's) or "coefficients" (the general Nz numerator)
    sol: object  #: scipy's least-squares result
    resid: StackedResiduals
    model: _ClosedLoop
    x0: np.ndarray  #: prior centre (the table) in the form's parameters
    lo: np.ndarray
    hi: np.ndarray
    names: tuple[str, ...]
    note: Issue | None


def _general_bounds(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the general numerator's (nz_sum, nz_prod) from the paper's on (z_h2, z_h3): their sums and the
    extreme corner products (the same box of zeros, closed under complex pairs of that size)."""
    corners = [lo[5] * lo[6], lo[5] * hi[6], hi[5] * lo[6], hi[5] * hi[6]]
    return np.r_[lo[:5], lo[5] + lo[6], min(corners)], np.r_[hi[:5], hi[5] + hi[6], max(corners)]


def _general_prior(aircraft: Aircraft, cond: tuple, x0: ShortPeriod, lo, hi,
                   general_table: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """The general form's prior centre and bounds, and whether they are the file's ``[model.<cfg>.general]``
    table (where it has one and ``general_table``).

    That table is the general form fitted to the airframe (``margins aircraft from-jsbsim``); the paper's table
    of an airframe with complex Nz zeros is a compromise in which all seven parameters moved (the F-16's
    ``a`` and ``z_th2`` by 20-35 %), and bounds built from it can exclude the airframe.  Without one, the
    paper's table in the general parameters and the box of its zeros (:func:`_general_bounds`)."""
    gear_down, mach, alt_ft = cond
    g = aircraft.general_model_at(mach, alt_ft, gear_down) if general_table else None
    if g is None:
        return (NzQuadratic.of(x0).as_vector(), *_general_bounds(lo, hi), False)
    return (g.as_vector(), *aircraft.bounds.around_general(g), True)


def _structure(sp, aircraft: Aircraft, cond: tuple, x0: ShortPeriod, lo, hi, c: EstimatorConfig,
               general_table: bool = True) -> _Structure:
    """Fit the paper's form; with ``nz_structure = "auto"`` test it against the general Nz numerator.

    The test is a likelihood ratio on the **same** noise weights (the paper fit's final whitener,
    kept fixed while the general form is fitted from the paper's solution): with each model's own
    weights the whitened costs are both about the number of residuals (the weights are estimated
    from the residuals), and no ratio would show.  ``LR = J_paper - J_general`` of the data
    residuals; the general form has no more parameters but reaches complex zero pairs, so under the
    paper's form LR is at most about chi-squared with 1 dof: the general form is kept when
    ``LR > chi2_1(1 - nz_alpha)`` and its zeros are complex, and then refitted with its own weights.

    An aircraft file with a general-form table (``[model.<cfg>.general]``) says by its design data
    what the paper's form cannot hold: there the general form, which holds the paper's real zeros
    too with as many parameters, is fitted directly about that table (no test: in turbulence the
    data alone cannot reject the paper's compromise, whose margins then move with the noise
    weights: ``benchmarks/JSBSIM.md``).
    """
    gx0, glo, ghi, from_table = _general_prior(aircraft, cond, x0, lo, hi, general_table)
    if c.nz_structure == "auto" and from_table:
        gmodel = _ClosedLoop(aircraft, sp, *cond, nz_form="coefficients")
        gsol, gresid, _, _ = _fit(sp, gmodel, gx0, glo, ghi, c)
        q = NzQuadratic.from_vector(gsol.x)
        note = _complex_note(q, "about the aircraft file's general table") if q.complex_zeros else None
        return _Structure("coefficients", gsol, gresid, gmodel, gx0, glo, ghi, NZQ_NAMES, note)
    xv = x0.as_vector()
    model = _ClosedLoop(aircraft, sp, *cond)
    sol, resid, n_data, W = _fit(sp, model, xv, lo, hi, c)
    paper = _Structure("zeros", sol, resid, model, xv, lo, hi, PARAM_NAMES, None)
    s2_min = 0.0 if glo[5] <= 0.0 <= ghi[5] else min(glo[5] ** 2, ghi[5] ** 2)
    if c.nz_structure == "paper" or s2_min >= 4.0 * ghi[6]:  # or the bounds admit no complex pair
        return paper
    gmodel = _ClosedLoop(aircraft, sp, *cond, nz_form="coefficients")
    start = np.clip(NzQuadratic.of(ShortPeriod.from_vector(sol.x)).as_vector(), glo, ghi)
    fixed, _, _, _ = _fit(sp, gmodel, gx0, glo, ghi, c, weights=W, x_start=start)
    lr = float(np.sum(sol.fun[:n_data] ** 2) - np.sum(fixed.fun[:n_data] ** 2))
    if not (lr > chi2_1_quantile(1.0 - c.nz_alpha) and NzQuadratic.from_vector(fixed.x).complex_zeros):
        return paper
    gsol, gresid, _, _ = _fit(sp, gmodel, gx0, glo, ghi, c, x_start=fixed.x)
    q = NzQuadratic.from_vector(gsol.x)
    if not q.complex_zeros:  # the reweighted fit went back to real zeros: the paper's form holds them
        return paper
    note = _complex_note(q, f"(likelihood ratio {lr:.1f} against the paper's real zeros)")
    return _Structure("coefficients", gsol, gresid, gmodel, gx0, glo, ghi, NZQ_NAMES, note)


def _complex_note(q: NzQuadratic, how: str) -> Issue:
    """The ``structure`` note of a general-form fit with complex Nz zeros: the zeros, and ``how`` it was chosen."""
    z = q.nz_zeros[0]
    return Issue(Status.STRUCTURE, f"Nz zeros complex ({z.real:.3g} ± {abs(z.imag):.3g}j 1/s): the general Nz "
                                   f"numerator fitted {how}")


def chi2_1_quantile(p: float) -> float:
    """Quantile of chi-squared with 1 degree of freedom (the square of a normal quantile)."""
    from scipy.special import ndtri

    return float(ndtri(0.5 + 0.5 * p) ** 2)


def _interval(loop_of: LoopFactory, sol, m: Margins, n_data: int, lo, hi, nyq: float, config: MethodConfig):
    """The margins' intervals from the fit's posterior covariance, and each margin's sd under the prior alone."""
    cov = gauss_newton_cov(sol.jac, sol.fun, n_data)
    # the weights are noise variances estimated from 2 (2 smooth_bins) real residuals each: Student-t ends
    dof = float(4 * config.iv.smooth_bins) if config.iv.iterations > 0 and config.iv.smooth_bins > 0 else None
    # the prior's covariance (as _fit's prior rows): its margin sds let fusion count the table once
    prior_cov = np.diag((config.iv.prior_scatter * 0.5 * (hi - lo)) ** 2) if config.iv.prior_scatter > 0 else None
    return model_interval(loop_of, sol.x, m, cov, width=hi - lo, nyquist_hz=nyq, level=config.confidence,
                          method="posterior covariance of the noise-weighted fit through the exact margins"
                                 + (f", Student-t with {dof:g} degrees of freedom" if dof else ""), dof=dof,
                          prior_cov=prior_cov)


def method_iv(sp, aircraft: Aircraft, *, x0: ShortPeriod, gear_down: bool, mach: float, alt_ft: float,
              config: MethodConfig = MethodConfig(), f_dense_hz: np.ndarray | None = None, general_table: bool = True):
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
    general_table
        Fit the general Nz form about the aircraft file's general table where it has one (False: the
        data were flown by the paper's table, as the replay is).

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
    try:
        st = _structure(sp, aircraft, (gear_down, mach, alt_ft), x0, lo, hi, config.iv, general_table)
    except (ValueError, np.linalg.LinAlgError) as exc:  # e.g. X without a physical (alpha, q) realisation
        return MethodResult(NAME, nan_m, f_dense_hz, nan_beta,
                            (Issue(Status.INTERNAL_ERROR, f"Method IV fit failed: {exc}"),))
    sol, resid, n_data, model, lo, hi = st.sol, st.resid, 4 * len(sp.f_hz), st.model, st.lo, st.hi
    loop_of = LoopFactory(aircraft, gear_down, mach=mach, alt_ft=alt_ft, nz_form=st.form)
    loop = loop_of(sol.x)
    m = loop_margins(loop, zone=config.zone, subject="the fitted model's")
    with timed("intervals"):
        iv = _interval(loop_of, sol, m, n_data, lo, hi, nyq, config)
    on_bound = tuple(n for n, v, a, b in zip(st.names, sol.x, lo, hi) if min(v - a, b - v) <= 1e-3 * (b - a))
    notes = ((Issue(Status.ON_BOUND, ", ".join(on_bound)),) if on_bound else ()) + tuple(
        i for i in [st.note, _whiteness_note(sp, model, sol.x, sol.fun, n_data, config.iv)] if i is not None)
    m = dataclasses.replace(m, issues=m.issues + notes)
    hq, hn = model.plant(sol.x, sp.f_hz)
    kind = NzQuadratic if st.form == "coefficients" else ShortPeriod
    fit = FitResult(kind.from_vector(sol.x), kind.from_vector(st.x0), lo, hi, float(np.sqrt(np.sum(sol.fun[:n_data] ** 2))),
                    float(np.sqrt(np.sum(resid(np.clip(st.x0, lo, hi))[:n_data] ** 2))), len(sp.f_hz), len(sp.f_hz),
                    on_bound, int(sol.nfev), hq, hn, loop_of(lo).freqresp(f_dense_hz), loop_of(hi).freqresp(f_dense_hz),
                    f_dense_hz)
    with timed("robust"):
        rob = robust_margins(loop, m)
    return MethodResult(NAME, m, f_dense_hz, loop.freqresp(f_dense_hz), m.issues, fit, iv, rob)


__all__ = ["method_iv", "NAME", "EstimatorConfig"]

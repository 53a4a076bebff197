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
   residuals ``Q - Q(X)``, ``NZ - NZ(X)`` are then the noise alone (output error;
   the model: :class:`~pipeline.estimate.methods.closed_loop.ClosedLoop`);
2. **weights each bin by the noise actually present in it**: the first fit's
   residuals, smoothed over the neighbouring bins (``smooth_bins`` each side, the
   bin itself left out), give each bin's 2x2 noise covariance of (q, Nz): each
   channel's power and their cross-spectrum (turbulence enters at the elevon and
   moves both channels at once), the latter shrunk by ``channel_correlation``; the
   fit is repeated with the residuals whitened by it (``iterations`` times).  That
   makes the cost the (Whittle) likelihood of Gaussian noise of that spectrum, and
   every bin of the band is used: a bin in a null of the input weighs nothing
   because its residual is noise only;
3. **leans weakly on the design table, and is never fenced in by it**: each parameter has a
   Gaussian prior about the table value with a 1-sigma of ``prior_scatter`` times half its
   width in the table's ``[bounds]`` box (20 % of the table value with the paper's bounds): a
   parameter the data do not identify stays near the table, one they identify follows the
   data (maximum a posteriori).  The box is Method III's bounds; Method IV's bounds are
   physical only (:func:`~pipeline.estimate.methods.prior.physical_bounds`: signs, a broad factor).  The prior is tested
   against the data (:func:`~pipeline.estimate.methods.prior.prior_conflict`): where the fit's displacement from the table is
   larger than the table's scatter explains, the prior is released, the fit follows the data
   alone, and the status says ``off table: K_q +41 % (…)``.  The benchmark flies airframes 10-15 % and 30-50 % off their table
   (``benchmarks/estimators.py``).  Where it fits the general Nz form (:func:`_structure`) the prior
   is that of the file's general-form table when it has one
   (``[model.<cfg>.general]``, written by ``margins aircraft from-jsbsim``);
4. **tests its own structure**: the final whitened residuals must be white across frequency;
   when they are not, the estimate carries the note ``unmodelled`` (``ok; unmodelled: …``):
   the model does not hold all of the data (:mod:`pipeline.estimate.methods.structure`);
5. **says how well it knows**: the posterior covariance ``s^2 (J'J)^-1`` through
   the exact margins gives each margin's interval
   (:mod:`pipeline.estimate.margins.intervals`), with Student-t ends on ``4 smooth_bins``
   degrees of freedom (the real residuals each noise estimate rests on); and stores the noise it
   measured: the weights' covariance of the final fit's residuals as a power spectral density
   (:func:`~pipeline.estimate.methods.weights.measured_noise`), the noise model of a test planner.

The fitted loop's margins come from the exact loop as for Method III
(:func:`pipeline.estimate.margins.classical.loop_margins`), bounds, ``on bound`` and the
closed-loop check included.  The candidates measured before this one was chosen
are in ``benchmarks/results/estimators.md``.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares

from ...model.aircraft import NZQ_NAMES, PARAM_NAMES, Aircraft, NzQuadratic, ShortPeriod
from ...model.loop import LoopFactory
from ..config import EstimatorConfig, MethodConfig
from .closed_loop import ClosedLoop
from .fitting import StackedResiduals
from ..margins.intervals import gauss_newton_cov, model_interval, widened
from .prior import (RELEASED, Conflict, PriorForm, general_bounds, identified_model, physical_bounds, prior_conflict,
                    prior_form)
from ..margins.classical import Margins, loop_margins
from .results import FitResult, MethodResult
from ..margins.robust import robust_margins
from ..status import Issue, Status
from .structure import chi2_1_quantile, fit_whiteness
from ..timing import timed
from .weights import measured_noise, whitener

#: the method's name in margins.csv
NAME = "IV"


def _fit(sp, model: ClosedLoop, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, c: EstimatorConfig, *,
         prior_sd: np.ndarray | None, scale: np.ndarray, weights=None, x_start: np.ndarray | None = None):
    """The reweighted MAP fit; ``(solution, residual function, number of data residuals, weights)``.

    ``lo, hi``: the physical bounds; ``prior_sd``: the prior's 1-sigma per parameter about ``x0`` (None: no
    prior); ``scale``: the parameters' typical scale (the table's box width: the solver's ``x_scale``).
    ``weights``: the whitener ``(l11, l21, l22)`` of a previous fit, kept fixed (one pass, no
    reweighting: two models compared on the same noise); ``x_start``: where to start (default ``x0``)."""
    Q, NZ = sp.Q, sp.NZ
    n = len(Q)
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
        sol = least_squares(resid.fun, x, jac=resid.jac, bounds=(lo, hi), x_scale=scale, method="trf",
                            max_nfev=c.max_nfev,
                            xtol=1e-10, ftol=1e-10)
        x = sol.x
        if k < passes:
            pq, pn = model(x)
            W = whitener(Q - pq, NZ - pn, c.smooth_bins, c.channel_correlation)
    return sol, resid, 4 * n, W


class _Structure(NamedTuple):
    """The fit Method IV keeps: its model form, solution, residuals, bounds, prior, loops and the note saying so."""

    form: str  #: "zeros" (the paper's) or "coefficients" (the general Nz numerator)
    sol: object  #: scipy's least-squares result
    resid: StackedResiduals
    model: ClosedLoop
    x0: np.ndarray  #: prior centre (the table) in the form's parameters
    lo: np.ndarray  #: physical lower bounds (:func:`physical_bounds`)
    hi: np.ndarray  #: physical upper bounds
    prior_sd: np.ndarray | None  #: the prior's 1-sigma per parameter (None: no prior)
    scale: np.ndarray  #: the table's box width per parameter (the solver's scale, the gradients' step)
    names: tuple[str, ...]
    note: Issue | None
    released: np.ndarray | None = None  #: the parameters whose prior the conflict test released (bool)


def _general_form(aircraft: Aircraft, cond: tuple, x0: ShortPeriod, box, c: EstimatorConfig,
                  general_table: bool = True) -> tuple[PriorForm, bool]:
    """The general form's prior and bounds, and whether they are about the file's ``[model.<cfg>.general]``
    table (where it has one and ``general_table``).

    That table is the general form fitted to the airframe (``margins aircraft from-jsbsim``); the paper's table
    of an airframe with complex Nz zeros is a compromise in which all seven parameters moved (the F-16's
    ``a`` and ``z_th2`` by 20-35 %), and a prior built from it can exclude the airframe.  Without one, the
    paper's table in the general parameters, the box of its zeros for the prior and of their physical bounds
    for the bounds (:func:`~pipeline.estimate.methods.prior.general_bounds`)."""
    gear_down, mach, alt_ft = cond
    g = aircraft.general_model_at(mach, alt_ft, gear_down) if general_table else None
    if g is None:
        xv = x0.as_vector()
        return prior_form(NzQuadratic.of(x0).as_vector(), general_bounds(*box),
                          general_bounds(*physical_bounds(xv, c.bound_factor)), c), False
    gv = g.as_vector()
    return prior_form(gv, aircraft.bounds.around_general(g), physical_bounds(gv, c.bound_factor), c), True


def _fit_form(sp, model: ClosedLoop, f: PriorForm, c: EstimatorConfig, **kw):
    """:func:`_fit` with a form's prior and bounds."""
    return _fit(sp, model, f.x0, f.lo, f.hi, c, prior_sd=f.prior_sd, scale=f.scale, **kw)


def _structure(sp, aircraft: Aircraft, cond: tuple, x0: ShortPeriod, box, c: EstimatorConfig,
               general_table: bool = True) -> _Structure:
    """Fit the paper's form; with ``nz_structure = "auto"`` test it against the general Nz numerator.

    ``box``: the table's ``[bounds]`` box about ``x0`` (the prior's width).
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
    gf, from_table = _general_form(aircraft, cond, x0, box, c, general_table)
    if c.nz_structure == "auto" and from_table:
        gmodel = ClosedLoop(aircraft, sp, *cond, nz_form="coefficients")
        gsol, gresid, _, _ = _fit_form(sp, gmodel, gf, c)
        q = NzQuadratic.from_vector(gsol.x)
        note = _complex_note(q, "about the aircraft file's general table") if q.complex_zeros else None
        return _Structure("coefficients", gsol, gresid, gmodel, *gf, NZQ_NAMES, note)
    xv = x0.as_vector()
    pf = prior_form(xv, box, physical_bounds(xv, c.bound_factor), c)
    model = ClosedLoop(aircraft, sp, *cond)
    sol, resid, n_data, W = _fit_form(sp, model, pf, c)
    paper = _Structure("zeros", sol, resid, model, *pf, PARAM_NAMES, None)
    glo, ghi = gf.lo, gf.hi
    s2_min = 0.0 if glo[5] <= 0.0 <= ghi[5] else min(glo[5] ** 2, ghi[5] ** 2)
    if c.nz_structure == "paper" or s2_min >= 4.0 * ghi[6]:  # or the bounds admit no complex pair
        return paper
    gmodel = ClosedLoop(aircraft, sp, *cond, nz_form="coefficients")
    start = np.clip(NzQuadratic.of(ShortPeriod.from_vector(sol.x)).as_vector(), glo, ghi)
    fixed, _, _, _ = _fit_form(sp, gmodel, gf, c, weights=W, x_start=start)
    lr = float(np.sum(sol.fun[:n_data] ** 2) - np.sum(fixed.fun[:n_data] ** 2))
    if not (lr > chi2_1_quantile(1.0 - c.nz_alpha) and NzQuadratic.from_vector(fixed.x).complex_zeros):
        return paper
    gsol, gresid, _, _ = _fit_form(sp, gmodel, gf, c, x_start=fixed.x)
    q = NzQuadratic.from_vector(gsol.x)
    if not q.complex_zeros:  # the reweighted fit went back to real zeros: the paper's form holds them
        return paper
    note = _complex_note(q, f"(likelihood ratio {lr:.1f} against the paper's real zeros)")
    return _Structure("coefficients", gsol, gresid, gmodel, *gf, NZQ_NAMES, note)


def _release(sp, st: _Structure, c: EstimatorConfig) -> tuple[_Structure, Conflict | None, Issue | None]:
    """Test the fit's prior against its data; when they conflict, release the whole prior and refit.

    When the test rejects at ``prior_alpha``, the table's declared scatter is wrong for this airframe, in the
    directions the data inform and so, for all one knows, in those they do not: every parameter loses its
    prior (1-sigma x :data:`RELEASED`) and the fit is repeated, reweighted, from where it was; its
    intervals are then the data's alone.  (Releasing only the parameters in conflict left the others pulled
    towards a table already shown wrong: in the benchmark's very-far world the margins' 95 % intervals
    covered 0.65-0.75 of the truths that way, 0.83 with the whole prior released.)  Returns the kept fit, the
    test, and the ``off table`` note naming the parameters in conflict (those whose own ``|z|`` exceeds the
    Bonferroni quantile, at least the largest) and their distance from their table values."""
    from statistics import NormalDist

    if st.prior_sd is None or c.iterations == 0:
        return st, None, None
    n_data = 4 * len(sp.f_hz)
    k = len(st.x0)
    cf = prior_conflict(st.sol.jac, st.sol.fun, n_data, st.sol.x, st.x0, st.prior_sd)
    if not (cf.p < c.prior_alpha) or not cf.dof:
        return st, cf, None
    zc = NormalDist().inv_cdf(1.0 - 0.5 * c.prior_alpha / cf.dof)
    az = np.where(np.isfinite(cf.z), np.abs(cf.z), 0.0)
    named = (az > zc) | ((az == az.max()) & (az > 0))
    released = np.ones(k, bool)
    sol, resid, _, _ = _fit(sp, st.model, st.x0, st.lo, st.hi, c, prior_sd=RELEASED * st.prior_sd, scale=st.scale,
                            x_start=st.sol.x)
    table_sd = st.prior_sd
    st = st._replace(sol=sol, resid=resid, prior_sd=RELEASED * st.prior_sd, released=released)
    parts = []
    for i in np.flatnonzero(named):
        x, x0 = st.sol.x[i], st.x0[i]
        rel = f"{100.0 * (x - x0) / abs(x0):+.0f} %" if x0 != 0 else f"{x - x0:+.3g}"
        parts.append(f"{st.names[i]} {rel} ({abs(x - x0) / table_sd[i]:.1f} σ of the table's scatter, "
                     f"conflict z = {cf.z[i]:.1f})")
    lead = ", ".join(parts) + ": " if parts else ""
    note = Issue(Status.OFF_TABLE, lead + f"the data conflict with the design table (χ² {cf.chi2:.1f} on {cf.dof} "
                                          f"dof, p = {cf.p:.1g}); its prior released, the estimate follows the data")
    return st, cf, note


def _complex_note(q: NzQuadratic, how: str) -> Issue:
    """The ``structure`` note of a general-form fit with complex Nz zeros: the zeros, and ``how`` it was chosen."""
    z = q.nz_zeros[0]
    return Issue(Status.STRUCTURE, f"Nz zeros complex ({z.real:.3g} ± {abs(z.imag):.3g}j 1/s): the general Nz "
                                   f"numerator fitted {how}")


def interval_dof(config: MethodConfig) -> float | None:
    """Degrees of freedom of the intervals' Student-t ends (None: normal ends): the weights are noise variances
    estimated from 2 (2 smooth_bins) real residuals each."""
    return float(4 * config.iv.smooth_bins) if config.iv.iterations > 0 and config.iv.smooth_bins > 0 else None


def _identified(st: _Structure, cov: np.ndarray | None, conflict: Conflict | None, config: MethodConfig) -> tuple:
    """The identified model of the kept fit (:func:`~pipeline.estimate.methods.prior.identified_model`)."""
    from ..margins.intervals import t_of, z_of

    dof = interval_dof(config)
    q = z_of(config.confidence) if dof is None else t_of(config.confidence, dof)
    k = len(st.x0)
    released = st.released if st.released is not None else np.zeros(k, bool)
    table_sd = (np.where(released, st.prior_sd / RELEASED, st.prior_sd) if st.prior_sd is not None
                else np.full(k, math.nan))
    return identified_model(st.names, st.sol.x, st.x0, table_sd, released, cov,
                            conflict.z if conflict is not None else np.full(k, math.nan), q)


def _interval(loop_of: LoopFactory, sol, m: Margins, cov: np.ndarray | None, st: _Structure, nyq: float,
              config: MethodConfig):
    """The margins' intervals from the fit's posterior covariance, and each margin's sd under the prior alone."""
    dof = interval_dof(config)
    # the prior's covariance (as _fit's prior rows, a released one flat): its margin sds let fusion count the
    # table once
    prior_cov = np.diag(st.prior_sd ** 2) if st.prior_sd is not None else None
    return model_interval(loop_of, sol.x, m, cov, width=st.scale, nyquist_hz=nyq, level=config.confidence,
                          method="posterior covariance of the noise-weighted fit through the exact margins"
                                 + (f", Student-t with {dof:g} degrees of freedom" if dof else ""), dof=dof,
                          prior_cov=prior_cov)


def _qualified(sp, st: _Structure, m: Margins, iv, off: Issue | None, config: MethodConfig):
    """``(parameters on a bound, the notes, the interval)`` of the kept fit: ``on bound``, ``structure``, the
    whiteness test's ``unmodelled`` (whose misfit widens the interval: it is not the noise only) and ``off
    table``."""
    sol, n_data = st.sol, 4 * len(sp.f_hz)
    on_bound = tuple(n for n, v, a, b in zip(st.names, sol.x, st.lo, st.hi) if min(v - a, b - v) <= 1e-3 * (b - a))
    wh = fit_whiteness((sp.Q, sp.NZ), st.model(sol.x), sol.fun, n_data, config.iv)
    if wh is not None and not wh.white:
        iv = widened(iv, m, math.sqrt(wh.variance_inflation()))
    notes = ((Issue(Status.ON_BOUND, ", ".join(on_bound)),) if on_bound else ()) + tuple(
        i for i in [st.note, None if wh is None else wh.issue(), off] if i is not None)
    return on_bound, notes, iv


def _bound_beta(loop_of: LoopFactory, x: np.ndarray, f_hz: np.ndarray) -> np.ndarray:
    """beta of the loop at a bound vector ``x``; NaN where that corner has no physical realisation (a corner of
    the physical bounds need not be an airframe)."""
    try:
        return loop_of(x).freqresp(f_hz)
    except (ValueError, np.linalg.LinAlgError):
        return np.full(len(f_hz), np.nan + 0j)


def method_iv(sp, aircraft: Aircraft, *, x0: ShortPeriod, gear_down: bool, mach: float, alt_ft: float,
              config: MethodConfig = MethodConfig(), f_dense_hz: np.ndarray | None = None, general_table: bool = True):
    """Method IV on one source's spectra: the fitted loop's margins and their intervals.

    Parameters
    ----------
    sp
        Segment spectra (:class:`pipeline.estimate.methods.paper.Spectra`): every bin of the band is used.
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
    nyq = 0.5 * aircraft.sample_rate_hz
    if f_dense_hz is None:
        f_dense_hz = np.geomspace(0.05, 0.999 * nyq, 600)
    nan_beta = np.full(len(f_dense_hz), np.nan + 0j)
    nan_m = Margins(*(math.nan,) * 6, (), None)
    need = max(config.min_bins, 4)
    if len(sp.f_hz) < need:
        why = f"too few bins in the band ({len(sp.f_hz)}; need {need})"
        return MethodResult(NAME, nan_m, f_dense_hz, nan_beta, (Issue(Status.TOO_SHORT, why),))
    box = aircraft.bounds.around(x0)  # the table's stated scatter: the prior's width, not a bound
    try:
        st = _structure(sp, aircraft, (gear_down, mach, alt_ft), x0, box, config.iv, general_table)
        st, conflict, off = _release(sp, st, config.iv)
    except (ValueError, np.linalg.LinAlgError) as exc:  # e.g. X without a physical (alpha, q) realisation
        return MethodResult(NAME, nan_m, f_dense_hz, nan_beta,
                            (Issue(Status.INTERNAL_ERROR, f"Method IV fit failed: {exc}"),))
    sol, resid, n_data, model, lo, hi = st.sol, st.resid, 4 * len(sp.f_hz), st.model, st.lo, st.hi
    loop_of = LoopFactory(aircraft, gear_down, mach=mach, alt_ft=alt_ft, nz_form=st.form)
    loop = loop_of(sol.x)
    m = loop_margins(loop, zone=config.zone, subject="the fitted model's")
    cov = gauss_newton_cov(sol.jac, sol.fun, n_data)
    with timed("intervals"):
        iv = _interval(loop_of, sol, m, cov, st, nyq, config)
    on_bound, notes, iv = _qualified(sp, st, m, iv, off, config)
    m = dataclasses.replace(m, issues=m.issues + notes)
    hq, hn = model.plant(sol.x, sp.f_hz)
    kind = NzQuadratic if st.form == "coefficients" else ShortPeriod
    fit = FitResult(kind.from_vector(sol.x), kind.from_vector(st.x0), lo, hi, float(np.sqrt(np.sum(sol.fun[:n_data] ** 2))),
                    float(np.sqrt(np.sum(resid(np.clip(st.x0, lo, hi))[:n_data] ** 2))), len(sp.f_hz), len(sp.f_hz),
                    on_bound, int(sol.nfev), hq, hn, _bound_beta(loop_of, lo, f_dense_hz), _bound_beta(loop_of, hi, f_dense_hz),
                    f_dense_hz, _identified(st, cov, conflict, config), conflict,
                    measured_noise(sp, model(sol.x), config.iv))  # the noise model, as the weights measure it
    with timed("robust"):
        rob = robust_margins(loop, m)
    return MethodResult(NAME, m, f_dense_hz, loop.freqresp(f_dense_hz), m.issues, fit, iv, rob)


__all__ = ["method_iv", "interval_dof", "NAME", "EstimatorConfig"]

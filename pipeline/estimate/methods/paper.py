"""Methods I, II and III of the paper (DESIGN.md §3).

* Method I  — closed loop: ``G = P2/P1``, ``beta = 1/G - 1``.
* Method II — open loop with the known controller: ``H_q = q/P2``,
  ``H_nz = Nz/P2``, ``beta = C_q(z) H_q + C_nz(z) H_nz``.
* Method III — fit the short-period parameters X to Method II's ``H_q`` and
  ``H_nz`` (bins where the P2 spectrum is above the q / Nz cut-offs), with the
  actuator, the hold and the computation delay cascaded *exactly* as in the
  sampled-data loop (:mod:`pipeline.model.loop`), inside the bounds of the aircraft's
  rules; beta is then the exact loop of the fitted model.

Each method returns a :class:`~pipeline.estimate.methods.results.MethodResult`; a method that cannot
produce a margin says why in ``status`` and its margins are NaN.  No plotting here.  Method IV, the
product's, is :mod:`pipeline.estimate.methods.method_iv`; :mod:`pipeline.estimate.methods.run_all` runs all four.

The ``[methods]`` settings table, :class:`MethodConfig`, is defined in :mod:`pipeline.estimate.config`
(importable without numpy or scipy, for :mod:`pipeline.settings`) and re-exported here.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ...model.aircraft import PARAM_NAMES, Aircraft, ShortPeriod
from ...model.loop import broken_loop
from ...model.modal import ModalPlant
from ..config import MethodConfig
from .fitting import StackedResiduals
from ..margins.intervals import loop_maker, model_interval, sandwich_cov, smoothed_power
from ..margins.classical import Margins, frd_margins, loop_margins
from .results import FitResult, MethodResult  # MethodResult: pipeline.results.build imports it from here too
from ..margins.robust import robust_margins
from ..status import Issue, Status
from ..timing import timed
from ..spectra.transform import SpectrumConfig, cutoff_masks, db_rel_peak, debias, spectrum


@dataclass(frozen=True)
class SegmentSignals:
    """The de-biased signals of one analysis window (deg, deg/s, g)."""

    fs: float  #: sample rate, Hz
    p1: np.ndarray
    p2: np.ndarray
    q: np.ndarray
    nz: np.ndarray
    input_start_s: float  #: time of the 3-2-1-1 start from the window start, s

    @classmethod
    def from_window(cls, *, fs: float, p1, p2, q, nz, input_start_s: float,
                    config: SpectrumConfig = SpectrumConfig()) -> "SegmentSignals":
        kw = dict(fs=fs, trim_end_s=input_start_s, trim_s=config.trim_s)
        return cls(fs, debias(p1, **kw), debias(p2, **kw), debias(q, **kw), debias(nz, **kw), input_start_s)


@dataclass(frozen=True)
class Spectra:
    """Segment spectra over the band (complex, unit x s) and the P2 level."""

    f_hz: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Q: np.ndarray
    NZ: np.ndarray
    p2_db: np.ndarray  #: P2 level, dB re its band peak
    q_bins: np.ndarray  #: bool mask: P2 above the q cut-off
    nz_bins: np.ndarray  #: bool mask: P2 above the Nz cut-off
    #: the analysis window's length ``n dt``, s (None: not known): a bin's ``E|X|^2`` over it is the two-sided
    #: power spectral density (:func:`pipeline.estimate.methods.weights.noise_psd`)
    window_s: float | None = None

    @property
    def H_q(self) -> np.ndarray:
        return self.Q / self.P2

    @property
    def H_nz(self) -> np.ndarray:
        return self.NZ / self.P2


def segment_spectra(sig: SegmentSignals, config: MethodConfig = MethodConfig()) -> Spectra:
    """Spectra of P1, P2, q, Nz over the band and the cut-off masks."""
    c = config.spectrum
    f, P1 = spectrum(sig.p1, fs=sig.fs, config=c)
    _, P2 = spectrum(sig.p2, fs=sig.fs, config=c)
    _, Q = spectrum(sig.q, fs=sig.fs, config=c)
    _, NZ = spectrum(sig.nz, fs=sig.fs, config=c)
    lvl = db_rel_peak(P2)
    return Spectra(f, P1, P2, Q, NZ, lvl, *cutoff_masks(lvl, q_cutoff_db=config.q_cutoff_db,
                                                        nz_cutoff_db=config.nz_cutoff_db), window_s=len(sig.q) / sig.fs)


def method_i(sp: Spectra, config: MethodConfig = MethodConfig()) -> MethodResult:
    """Closed loop: beta = P1/P2 - 1 at every bin of the band."""
    with np.errstate(divide="ignore", invalid="ignore"):
        beta = sp.P1 / sp.P2 - 1.0
    m = frd_margins(sp.f_hz, beta, zone=config.zone)
    return MethodResult("I", m, sp.f_hz, beta, m.issues)


def method_ii(sp: Spectra, aircraft: Aircraft, gear_down: bool, config: MethodConfig = MethodConfig(), *,
              mach: float, alt_ft: float) -> MethodResult:
    """Open loop with the known (digital) controller at z = exp(j w T).

    The controller is the law flown at the segment's condition (``mach``, ``alt_ft``:
    :meth:`Aircraft.controller`, scheduled if the aircraft has a gain schedule).
    """
    ctl = aircraft.controller(gear_down, mach, alt_ft)
    dt = aircraft.dt
    cq, cn = ctl.q.discrete(dt), ctl.nz.discrete(dt)
    beta = cq.freqresp(sp.f_hz, dt) * sp.H_q + cn.freqresp(sp.f_hz, dt) * sp.H_nz
    m = frd_margins(sp.f_hz, beta, zone=config.zone)
    return MethodResult("II", m, sp.f_hz, beta, m.issues)


def _residuals(sp: Spectra, model: ModalPlant, iq: np.ndarray, inz: np.ndarray, weighted: bool):
    """The residual vector of J(X) (DESIGN.md §3) over the q and Nz bins, as a function of a stack of
    vectors X (``(k, 7)`` -> ``(k, m)``; :class:`~pipeline.estimate.methods.fitting.StackedResiduals`)."""
    fq, fn = sp.f_hz[iq], sp.f_hz[inz]
    Hq_m, Hn_m = sp.H_q[iq], sp.H_nz[inz]
    f_all = np.concatenate([fq, fn])
    if weighted:
        wq, wn = 1.0 / np.mean(np.abs(Hq_m)), 1.0 / np.mean(np.abs(Hn_m))
    else:
        wq = wn = 1.0

    def resid(X):
        Hq, Hn = model(X, f_all)
        eq = (Hq_m - Hq[..., : len(fq)]) * wq
        en = (Hn_m - Hn[..., len(fq):]) * wn
        return np.concatenate([eq.real, eq.imag, en.real, en.imag], axis=-1)
    return resid


def _fitted(sol, sp: Spectra, aircraft: Aircraft, x0: ShortPeriod, lo, hi, xs, resid, model, n_bins, gear_down,
            config: MethodConfig, f_dense_hz, cond: dict[str, float]) -> MethodResult:
    """Method III's result from the optimum: margins of the fitted loop, bound models, status."""
    x = ShortPeriod.from_vector(sol.x)
    on_bound = tuple(n for n, v, a, b in zip(PARAM_NAMES, sol.x, lo, hi)
                     if min(v - a, b - v) <= 1e-3 * (b - a))
    loop_of = loop_maker(aircraft, gear_down, cond["mach"], cond["alt_ft"])
    loop = loop_of(x)
    # closed-loop stability (and its issue) come with the margins, as for the linear model
    m = loop_margins(loop, zone=config.zone, subject="the fitted model's")
    beta = loop.freqresp(f_dense_hz)
    beta_lo = loop_of(lo).freqresp(f_dense_hz)
    beta_hi = loop_of(hi).freqresp(f_dense_hz)
    Hq_fit, Hn_fit = model(sol.x, sp.f_hz)
    cost = float(np.sqrt(np.sum(resid(sol.x) ** 2)))
    cost0 = float(np.sqrt(np.sum(resid(xs) ** 2)))
    fit = FitResult(x, x0, lo, hi, cost, cost0, n_bins[0], n_bins[1], on_bound, int(sol.nfev),
                    Hq_fit, Hn_fit, beta_lo, beta_hi, f_dense_hz)
    with timed("intervals"):
        iv = model_interval(loop_of, sol.x, m,
                            _iii_cov(sol, n_bins), width=hi - lo, nyquist_hz=0.5 * aircraft.sample_rate_hz,
                            level=config.confidence, method="sandwich covariance of the unweighted fit "
                            "(per-bin residual variance) through the exact margins")
    if on_bound:
        m = dataclasses.replace(m, issues=m.issues + (Issue(Status.ON_BOUND, ", ".join(on_bound)),))
    with timed("robust"):
        rob = robust_margins(loop, m)
    return MethodResult("III", m, f_dense_hz, beta, m.issues, fit, iv, rob)


def _iii_cov(sol, n_bins: tuple[int, int], half_width: int = 4) -> np.ndarray | None:
    """Method III's parameter covariance: the sandwich with each bin's residual variance.

    The residual vector is ``[Re e_q, Im e_q, Re e_nz, Im e_nz]``; each channel's
    per-bin variance is its smoothed ``|e|^2`` (:func:`smoothed_power`), half in
    the real part and half in the imaginary part.
    """
    nq, nn = n_bins
    r = sol.fun
    eq = r[:nq] + 1j * r[nq:2 * nq]
    en = r[2 * nq:2 * nq + nn] + 1j * r[2 * nq + nn:]
    vq, vn = 0.5 * smoothed_power(eq, half_width), 0.5 * smoothed_power(en, half_width)
    return sandwich_cov(sol.jac, np.concatenate([vq, vq, vn, vn]))


def method_iii(sp: Spectra, aircraft: Aircraft, *, x0: ShortPeriod, gear_down: bool, mach: float, alt_ft: float,
               config: MethodConfig = MethodConfig(), f_dense_hz: np.ndarray | None = None) -> MethodResult:
    """Bounded least-squares fit of X (eqs. 2-4) to Method II's H_q and H_nz.

    Parameters
    ----------
    sp
        Segment spectra (bins, cut-off masks).
    x0
        Design-table parameters at the segment's Mach and altitude: the
        centre of the bounds and the starting point.
    mach, alt_ft
        The segment's flight condition: the control law of the fitted loop's
        margins (the gain schedule at that condition).
    """
    nyq = 0.5 * aircraft.sample_rate_hz
    if f_dense_hz is None:
        f_dense_hz = np.geomspace(0.05, 0.999 * nyq, 600)
    lo, hi = aircraft.bounds.around(x0)
    nan_m = Margins(*(math.nan,) * 6, (), None)
    nan_beta = np.full(len(f_dense_hz), np.nan + 0j)
    iq, inz = np.nonzero(sp.q_bins)[0], np.nonzero(sp.nz_bins)[0]
    if len(iq) < config.min_bins or len(inz) < config.min_bins:
        why = (f"too few excited bins (q: {len(iq)}, Nz: {len(inz)}; need {config.min_bins}) "
               f"above the {config.q_cutoff_db:g}/{config.nz_cutoff_db:g} dB cut-offs")
        return MethodResult("III", nan_m, f_dense_hz, nan_beta, (Issue(Status.TOO_SHORT, why),))
    model = ModalPlant(aircraft)
    resid = StackedResiduals(_residuals(sp, model, iq, inz, config.weighted), lo, hi)
    # scale by the bound widths so every parameter moves on the same footing
    xs = np.clip(x0.as_vector(), lo, hi)
    try:
        sol = least_squares(resid.fun, xs, jac=resid.jac, bounds=(lo, hi), x_scale=hi - lo, method="trf",
                            max_nfev=config.max_nfev, xtol=1e-8, ftol=1e-8)
    except (ValueError, np.linalg.LinAlgError) as exc:  # e.g. X without a physical (alpha, q) realisation
        return MethodResult("III", nan_m, f_dense_hz, nan_beta,
                            (Issue(Status.INTERNAL_ERROR, f"Method III fit failed: {exc}"),))
    return _fitted(sol, sp, aircraft, x0, lo, hi, xs, resid, model, (len(iq), len(inz)), gear_down, config,
                   f_dense_hz, {"mach": mach, "alt_ft": alt_ft})

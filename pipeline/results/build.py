"""Results records from the estimation's objects (the one place that converts them).

The estimation works with numpy arrays and dataclasses
(:mod:`pipeline.estimate`); the results model (:mod:`pipeline.results.schema`)
is what is written, read back and reported.  Each function here converts one
kind of object, field by field.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..estimate.margins.intervals import Interval
from ..estimate.margins.classical import Margins
from ..estimate.margins.robust import RobustMargins
from ..estimate.methods.paper import MethodResult
from ..estimate.methods.paper import Spectra as SpectraArrays
from ..estimate.methods.results import NoiseDensity
from ..estimate.quality.grade import SegmentQuality
from ..estimate.segments.label import Segment
from ..estimate.status import Issue as StatusIssue
from ..estimate.status import ordered, status_text, usable
from ..estimate.clearance.verdict import RequirementConfig, flight_verdict, point_verdict, verdict
from . import schema as rm
from .quality import ExcitationRecord, IdealFitRecord, Quality, ScoreTermsRecord, SegmentInfo


def _num(v: float) -> float | None:
    return float(v) if v is not None and np.isfinite(v) else None


def interval_record(iv: Interval | None) -> rm.MarginInterval | None:
    """A :class:`~pipeline.results.schema.MarginInterval` from an estimator's :class:`Interval`."""
    if iv is None:
        return None
    ends = {f"{k}_{e}": _num(v) for k, pair in (("gm_db", iv.gm_db), ("gm_lower_db", iv.gm_lower_db),
                                                ("pm_deg", iv.pm_deg)) for e, v in zip(("lo", "hi"), pair)}
    prior = {f"{k}_prior_sd": _num(v) for k, v in zip(("gm_db", "gm_lower_db", "pm_deg"), iv.prior_sd)}
    return rm.MarginInterval(level=iv.level, method=iv.method, **ends, **prior)


def robust_record(r: RobustMargins | None) -> rm.RobustSet | None:
    """A :class:`~pipeline.results.schema.RobustSet` from disk and delay margins (infinite: None, status says)."""
    if r is None:
        return None
    d, t = r.disk, r.delay
    return rm.RobustSet(disk_alpha=_num(d.alpha), disk_gm_db=_num(d.gm_db), disk_pm_deg=_num(d.pm_deg),
                        disk_f_hz=_num(d.f_hz), delay_margin_ms=_num(t.dm_ms), delay_f_hz=_num(t.f_hz),
                        status=r.status)


def margin_set(m: Margins, flags: dict[str, str] | None = None, *, interval: Interval | None = None,
               robust: RobustMargins | None = None) -> rm.MarginSet:
    """A :class:`~pipeline.results.schema.MarginSet` from computed margins (per-margin ``flags``, interval, disk)."""
    z = m.zone
    return rm.MarginSet(
        gm_db=m.gm_db, wpc_hz=m.wpc_hz, gm_lower_db=m.gm_lower_db, wpc_lower_hz=m.wpc_lower_hz, pm_deg=m.pm_deg,
        wgc_hz=m.wgc_hz,
        crossings=[rm.CrossingRecord(kind=c.kind, f_hz=c.f_hz, gain_db=c.gain_db, phase_deg=c.phase_deg)
                   for c in m.crossings],
        zone=None if z is None else rm.ZoneCheckRecord(passed=z.passed, min_metric=z.min_metric, f_hz=z.f_hz,
                                                 gain_db=z.gain_db, phase_deg=z.phase_deg),
        closed_loop_stable=m.closed_loop_stable, interval=interval_record(interval), robust=robust_record(robust),
        **(flags or {}))


def issues(items) -> list[rm.IssueRecord]:
    return [rm.IssueRecord(code=i.code, detail=i.detail) for i in items]


def estimate(source: str, r: MethodResult, *, fit_plant: tuple[np.ndarray, np.ndarray] | None = None,
             qualifiers: tuple[dict[str, str], list[StatusIssue]] = ({}, [])) -> rm.Estimate:
    """One method's estimate.

    ``fit_plant``: the fitted model's (H_q, H_nz) on the fit's dense grid; ``qualifiers``: per-margin
    flags and the issues that go with them (:mod:`pipeline.estimate.clearance.qualifiers`).
    """
    fit = None
    if r.fit is not None:
        f = r.fit
        hq, hn = fit_plant
        fit = rm.Fit(x=f.x.as_dict(), x0=f.x0.as_dict(), lower=np.asarray(f.lower), upper=np.asarray(f.upper),
                     cost=f.cost, cost0=f.cost0, n_q=f.n_q, n_nz=f.n_nz, on_bound=list(f.on_bound), nfev=f.nfev,
                     beta_lower=rm.FreqResponse.of(f.f_dense_hz, f.beta_lower),
                     beta_upper=rm.FreqResponse.of(f.f_dense_hz, f.beta_upper),
                     H_q=rm.FreqResponse.of(f.f_dense_hz, hq), H_nz=rm.FreqResponse.of(f.f_dense_hz, hn),
                     identified=[identified(i) for i in f.identified] or None,
                     conflict=None if f.conflict is None else rm.PriorConflict(
                         chi2=f.conflict.chi2, dof=f.conflict.dof, p=f.conflict.p,
                         released=[i.name for i in f.identified if i.released]),
                     noise=noise_spectrum(f.noise))
    flags, extra = qualifiers
    all_issues = ordered(list(r.issues) + list(extra))
    return rm.Estimate(source=source, method=r.method, status=status_text(all_issues), issues=issues(all_issues),
                       usable=usable(all_issues),
                       margins=margin_set(r.margins, flags, interval=r.interval, robust=r.robust),
                       beta=rm.FreqResponse.of(r.f_hz, r.beta), fit=fit)


def noise_spectrum(n: NoiseDensity | None) -> rm.NoiseSpectrum | None:
    """Method IV's measured noise density (:class:`pipeline.estimate.methods.results.NoiseDensity`), its
    cross-density split into real and imaginary parts."""
    if n is None:
        return None
    s_qn = np.asarray(n.s_qn, dtype=complex)
    return rm.NoiseSpectrum(f_hz=np.asarray(n.f_hz, dtype=float), s_qq=np.asarray(n.s_qq, dtype=float),
                            s_nn=np.asarray(n.s_nn, dtype=float), s_qn_re=s_qn.real, s_qn_im=s_qn.imag)


def identified(i) -> rm.IdentifiedParameter:
    """One parameter of an identified model (:class:`pipeline.estimate.methods.paper.Identified`)."""
    t = i.table
    ends = sorted((i.lo / t, i.hi / t)) if t else (None, None)
    return rm.IdentifiedParameter(name=i.name, value=i.value, table=t, lo=i.lo, hi=i.hi,
                                  ratio=i.ratio, ratio_lo=ends[0], ratio_hi=ends[1],
                                  table_sd=i.table_sd, conflict_z=i.z, released=i.released)


def failed_estimate(source: str, method: str, issue: StatusIssue) -> rm.Estimate:
    """The estimate of a method that could not run on a failed segment: no margins, the reason."""
    return rm.Estimate(source=source, method=method, status=status_text([issue]), issues=issues([issue]),
                       usable=usable([issue]),
                       margins=rm.MarginSet(gm_db=None, wpc_hz=None, gm_lower_db=None, wpc_lower_hz=None,
                                            pm_deg=None, wgc_hz=None))


def spectra(sp: SpectraArrays, fit=None, *, n_avg: int | None = None) -> rm.SpectraRecord:
    """Segment spectra, the measured responses and the bins used (and the fit at those bins); with
    ``n_avg``, the coherence and random errors of the measured responses
    (:func:`pipeline.estimate.spectra.coherence.method_responses_quality`)."""
    coh = []
    if n_avg is not None:
        from ..estimate.spectra.coherence import method_responses_quality

        coh = [rm.ResponseCoherence(response=k, n_avg=q.n_avg, coherence=q.coherence, gain_error_db=q.gain_error_db,
                                    phase_error_deg=q.phase_error_deg)
               for k, q in method_responses_quality(sp, n_avg=n_avg).items()]
    return rm.SpectraRecord(coherence=coh,
        f_hz=sp.f_hz, p1=np.abs(sp.P1), p2=np.abs(sp.P2), q=np.abs(sp.Q), nz=np.abs(sp.NZ), p2_db=sp.p2_db,
        q_bins=sp.q_bins, nz_bins=sp.nz_bins, H_q=rm.FreqResponse.of(sp.f_hz, sp.H_q),
        H_nz=rm.FreqResponse.of(sp.f_hz, sp.H_nz),
        H_q_fit=None if fit is None else rm.FreqResponse.of(sp.f_hz, fit.H_q),
        H_nz_fit=None if fit is None else rm.FreqResponse.of(sp.f_hz, fit.H_nz))


def signals(w: dict[str, np.ndarray]) -> rm.Signals:
    """A window of signals (keys ``time_s``, ``stick`` optional; ``p1``, ``p2``, ``q``, ``nz``)."""
    return rm.Signals(**{k: np.asarray(v) for k, v in w.items()})


def linear(params: dict[str, float], m: Margins, *, f_hz=None, beta=None, H_q=None, H_nz=None,
           robust: RobustMargins | None = None) -> rm.LinearModel:
    """The design-table model at the segment's condition: parameters, margins (disk and delay too), responses."""
    fr = (lambda z: None if z is None else rm.FreqResponse.of(f_hz, z))
    return rm.LinearModel(params=params, margins=margin_set(m, robust=robust), beta=fr(beta), H_q=fr(H_q),
                          H_nz=fr(H_nz))


def segment_info(seg: Segment) -> SegmentInfo:
    """The labelled segment."""
    d = dataclasses.asdict(seg)
    d["pulses"] = [tuple(p) for p in seg.pulses]
    d["flags"] = list(seg.flags)
    return SegmentInfo(**d)


def _ideal_fit(f) -> IdealFitRecord:
    return IdealFitRecord(**{k.name: getattr(f, k.name) for k in dataclasses.fields(f)})


def quality(q: SegmentQuality) -> Quality:
    """Input quality of a segment."""
    d = {k.name: getattr(q, k.name) for k in dataclasses.fields(q) if k.name != "name"}
    d["stick_fit"], d["p1_fit"] = _ideal_fit(q.stick_fit), _ideal_fit(q.p1_fit)
    d["excitation_gc"] = ExcitationRecord(**dataclasses.asdict(q.excitation_gc))
    d["excitation_pc"] = ExcitationRecord(**dataclasses.asdict(q.excitation_pc))
    d["terms"] = ScoreTermsRecord(**dataclasses.asdict(q.terms))
    return Quality(**d)


__all__ = ["margin_set", "issues", "estimate", "noise_spectrum", "failed_estimate", "spectra", "signals", "linear", "segment_info",
           "quality", "with_verdicts", "flight_verdict_of", "with_flight_verdict"]


def with_verdicts(res: rm.SegmentResult, requirement: RequirementConfig) -> rm.SegmentResult:
    """The segment with the verdict of every estimate and the test point's (its headline method, flight data)."""
    ests = []
    lin = res.linear.margins.gm_lower_db if res.linear is not None else None
    for e in res.estimates:
        m = e.margins
        iv = m.interval
        ends = None if iv is None else {"gm_db": (iv.gm_db_lo, iv.gm_db_hi),
                                        "gm_lower_db": (iv.gm_lower_db_lo, iv.gm_lower_db_hi),
                                        "pm_deg": (iv.pm_deg_lo, iv.pm_deg_hi), "level": iv.level}
        v, why = verdict(usable=e.usable, status=e.status, gm_db=m.gm_db, gm_lower_db=m.gm_lower_db,
                         pm_deg=m.pm_deg, interval=ends, zone_passed=None if m.zone is None else m.zone.passed,
                         zone_metric=None if m.zone is None else m.zone.min_metric,
                         zone_f_hz=None if m.zone is None else m.zone.f_hz, issues=e.issues or (),
                         model_gm_lower_db=lin, requirement=requirement)
        ests.append(e.model_copy(update={"verdict": v, "verdict_reason": why}))
    v, why = point_verdict((e.source, e.method, e.verdict, e.verdict_reason) for e in ests)
    return res.model_copy(update={"estimates": ests, "verdict": v, "verdict_reason": why})


def flight_verdict_of(segments: list[rm.SegmentResult]) -> rm.FlightVerdict:
    """The flight's verdict over its segments' (test points') verdicts, by the one rule
    (:func:`pipeline.estimate.clearance.verdict.flight_verdict`)."""
    a = flight_verdict((s.segment.name, s.verdict) for s in segments)
    return rm.FlightVerdict(verdict=a.verdict, reason=a.reason, counts=a.counts, members=a.members)


def with_flight_verdict(results: rm.FlightResults) -> rm.FlightResults:
    """``results`` with its flight verdict made anew from its segments (after the segments were replaced)."""
    return results.model_copy(update={"verdict": flight_verdict_of(results.segments)})

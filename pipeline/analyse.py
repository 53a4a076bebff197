"""One segment: linear-model margins, input quality, Methods I-IV on the flight data and on the replay.

The per-segment unit of ``margins run``, ``margins campaign`` (through :func:`pipeline.run.run_flight`)
and ``margins watch``: :func:`segment_outcome` analyses one segment and gives it its verdict, an internal
error kept to that segment.  :func:`analyse_segment` returns the segment's results record
(:class:`pipeline.results.schema.SegmentResult`).  A segment whose data cannot
support the analysis (a bad span of the log in its window, P1 not following the
stick, too few samples) fails alone: its rows say why, with NaN margins.  Any
other exception is a bug and propagates (the caller reports it as an internal
error).
"""
from __future__ import annotations

import dataclasses
import logging
import time
import zlib
from dataclasses import dataclass, field

import numpy as np

from .errors import SegmentError
from .estimate.methods.run_all import METHODS, run_methods
from .estimate.margins.classical import loop_margins
from .estimate.methods.paper import SegmentSignals, segment_spectra
from .estimate.clearance.qualifiers import (extrapolation, identified_band, model_response, sign_band_min_hz, table_edge,
                               too_short)
from .estimate.timing import collect, timed
from .estimate.quality.grade import SegmentQuality, grade_segment
from .estimate.margins.robust import robust_margins
from .estimate.segments.label import Segment
from .estimate.status import Issue, Status
from .io.flightlog import Flight
from .io.plausibility import check_window
from .model.aircraft import Aircraft
from .model.loop import broken_loop
from .plan.advice import next_manoeuvre
from .results import build
from .results.schema import SegmentResult, SourceData
from .settings import Settings

log = logging.getLogger(__name__)

#: the log channels of an analysis window, and their names in the results
WINDOW_CHANNELS = {"time_s": "time_s", "stick_pitch": "stick", "p1_deg": "p1", "p2_deg": "p2", "q_dps": "q",
                   "nz_g": "nz"}
#: fewer samples than this in a window: nothing can be identified
MIN_WINDOW_SAMPLES = 8


@dataclass
class SegmentOutcome:
    """One segment's results record and what the flight's summary needs of it."""

    segment: Segment
    result: SegmentResult
    failed: str | None = None  #: why the whole segment failed (None: analysed)
    quality: SegmentQuality | None = None  #: the flight input's quality, for the ranking
    elapsed_s: float = 0.0  #: wall time of the segment's estimation, s
    #: its parts' exclusive wall times, flight and replay together (pipeline.estimate.timing): Methods
    #: "I", "II", "III", "IV" (each fit with its classical margins), "intervals", "robust" (disk and delay), s
    timings_s: dict[str, float] = field(default_factory=dict)


@dataclass
class Timer:
    """Seconds per stage, accumulated over the segments."""

    seconds: dict[str, float] = field(default_factory=dict)

    def add(self, stage: str, t0: float) -> None:
        self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - t0


def window(flight: Flight, seg: Segment) -> dict[str, np.ndarray]:
    """The log samples of the segment's analysis window (results names: ``time_s``, ``stick``, ``p1`` ...)."""
    d = flight.data
    t = d["time_s"].to_numpy()
    sel = (t >= seg.win_start_s - 1e-9) & (t <= seg.win_end_s + 1e-9)
    return {name: d[c].to_numpy()[sel] for c, name in WINDOW_CHANNELS.items()}


def _sources(settings: Settings) -> tuple[str, ...]:
    return ("flight", "replay") if settings.run.replay else ("flight",)


def failed_result(seg: Segment, lin, settings: Settings, issue: Issue) -> SegmentResult:
    """The results record of a segment that could not be analysed: ``issue`` on every row, NaN margins."""
    est = [build.failed_estimate(s, m, issue) for s in _sources(settings) for m in METHODS]
    return SegmentResult(segment=build.segment_info(seg), failed=issue.detail, linear=lin, estimates=est)


def _replay(flight: Flight, aircraft: Aircraft, seg: Segment, lin_sp, w, settings: Settings) -> dict:
    """The segment's recorded stick through the design model at its flight condition."""
    from .sim import SimConfig, simulate_closed_loop

    # the design model at this flight condition, the recorded stick about its trim, the
    # simulator's default sensor noise (the ELS's instrumented sensors), still air by default
    r = settings.run
    seed = zlib.crc32(f"{flight.flight}:{seg.name}:{r.replay_seed}".encode())
    rp = simulate_closed_loop(aircraft, lin_sp, gear_down=seg.gear_down, stick=w["stick"] - seg.stick_trim,
                              mach=seg.mach, alt_ft=seg.alt_ft, config=SimConfig(), rng=np.random.default_rng(seed),
                              turbulence=r.replay_turbulence, noise=r.replay_noise)
    return {"p1": rp["p1_deg"], "p2": rp["p2_deg"], "q": rp["q_dps"], "nz": rp["nz_g"]}


def _spectra(w: dict, fs: float, input_start_s: float, settings: Settings):
    """The window's spectra and cut-off bins (one computation for the quality grading and the methods)."""
    # Nz is logged total (trim included): the de-biasing of SegmentSignals removes the trim
    sig = SegmentSignals.from_window(fs=fs, p1=w["p1"], p2=w["p2"], q=w["q"], nz=w["nz"],
                                     input_start_s=input_start_s, config=settings.methods.spectrum)
    return segment_spectra(sig, settings.methods)


def _estimate_source(source: str, w: dict, sp, aircraft: Aircraft, seg: Segment, lin_sp, settings: Settings,
                     timer: Timer, table_issues: list[Issue], window_issues: list[Issue]):
    """Methods I-IV on one source's spectra ``sp``; ``(SourceData, estimates, Method III's dense grid)``.

    ``table_issues``: the flight condition beyond the tables (Methods III and IV); ``window_issues``: the window
    cut short by the log's ends (every method)."""
    t0 = time.perf_counter()
    # the replay flies the paper's table (the design model): Method IV's general table is not its airframe
    results = run_methods(sp, aircraft, x0=lin_sp, gear_down=seg.gear_down, mach=seg.mach, alt_ft=seg.alt_ft,
                          config=settings.methods, general_table=source != "replay")
    timer.add("methods", t0)
    iii = next(r for r in results if r.method == "III")  # its fit and dense grid draw the figures' model curves
    fit = iii.fit
    ests = []
    for r in results:
        plant = None
        if r.fit is not None:  # the fitted model's q/P2 and Nz/P2 on the dense grid (Fig. 8)
            plant = broken_loop(aircraft, r.fit.x, seg.gear_down, mach=seg.mach,
                                alt_ft=seg.alt_ft).plant_freqresp(r.fit.f_dense_hz)
        quals = ({}, list(window_issues))  # a window cut short: every method's row carries it
        if r.method in ("III", "IV"):  # a fitted model's margins beyond the identified band are extrapolations
            quals = extrapolation(r.margins, identified_band(sp))
            quals[1].extend(table_issues + window_issues)
        ests.append(build.estimate(source, r, fit_plant=plant, qualifiers=quals))
    data = SourceData(source=source, window=build.signals(w),
                      spectra=build.spectra(sp, fit, n_avg=settings.methods.spectrum.coherence_n_avg))
    return data, ests, iii.f_hz


def _quality(seg: Segment, w: dict, fs: float, lin, flight_spectra, settings: Settings) -> SegmentQuality:
    return grade_segment(seg.name, t=w["time_s"], stick=w["stick"], p1=w["p1"], p2=w["p2"], fs=fs,
                         start_s=seg.start_s, end_s=seg.end_s, config=settings.quality, methods=settings.methods,
                         bins=(flight_spectra.q_bins, flight_spectra.nz_bins),
                         wgc_hz=lin.wgc_hz, wpc_hz=lin.wpc_hz)


def analyse_segment(flight: Flight, aircraft: Aircraft, seg: Segment, *, settings: Settings,
                    timer: Timer) -> SegmentOutcome:
    """Linear-model margins, input quality, Methods I-IV on flight data and replay for one segment."""
    lin_sp = aircraft.model_at(seg.mach, seg.alt_ft, seg.gear_down)
    t0 = time.perf_counter()
    lin_loop = broken_loop(aircraft, lin_sp, seg.gear_down, mach=seg.mach, alt_ft=seg.alt_ft)
    lin_m = loop_margins(lin_loop, zone=settings.methods.zone)
    with timed("robust"):
        lin_r = robust_margins(lin_loop, lin_m)
    timer.add("linear", t0)
    lin = build.linear(lin_sp.as_dict(), lin_m, robust=lin_r)
    bad = seg.problem or flight.span_is_clean(seg.win_start_s, seg.win_end_s)
    if bad:
        bad = bad.replace(f"{flight.path}: ", "")  # the rows are in this flight's files already
        return SegmentOutcome(seg, failed_result(seg, lin, settings, Issue(Status.BAD_DATA, bad)), failed=bad)
    edge = table_edge(aircraft, seg)
    if edge and settings.run.table_edge == "refuse":
        return SegmentOutcome(seg, failed_result(seg, lin, settings, Issue(Status.BAD_DATA, edge)), failed=edge)
    w = window(flight, seg)
    short = too_short(seg, segments=settings.segments, spectrum=settings.methods.spectrum)
    if short is None and len(w["time_s"]) < MIN_WINDOW_SAMPLES:
        short = f"{len(w['time_s'])} samples in the window (need {MIN_WINDOW_SAMPLES})"
    if short:
        return SegmentOutcome(seg, failed_result(seg, lin, settings, Issue(Status.TOO_SHORT, short)), failed=short)
    implausible = check_window(t=w["time_s"], p1=w["p1"], p2=w["p2"], q=w["q"], nz=w["nz"], stick=w["stick"],
                               config=settings.data, path=None, dtypes=flight.stored_dtypes,
                               model=model_response(w, lin_loop, aircraft.stick_filter, dt=1.0 / aircraft.sample_rate_hz,
                                                    f_min_hz=sign_band_min_hz(lin_sp)))
    if implausible:  # frozen sensors, q in rad/s, an Nz trim far from 1 g: this segment cannot be trusted
        why = "; ".join(implausible)
        return SegmentOutcome(seg, failed_result(seg, lin, settings, Issue(Status.BAD_DATA, why)), failed=why)
    try:
        return _analyse(flight, aircraft, seg, w, lin_sp, lin_loop, (lin_m, lin_r), settings, timer)
    except SegmentError as exc:
        issue = Issue(Status(exc.status), str(exc))
        return SegmentOutcome(seg, failed_result(seg, lin, settings, issue), failed=str(exc))


def _analyse(flight, aircraft, seg, w, lin_sp, lin_loop, lin_mr, settings: Settings, timer: Timer) -> SegmentOutcome:
    lin_m, lin_r = lin_mr
    edge = table_edge(aircraft, seg)
    table_issues = [Issue(Status.EXTRAPOLATED, edge)] if edge else []
    cut = [Issue(Status.WINDOW_CUT, seg.cut)] if seg.cut else []
    if edge:
        seg = dataclasses.replace(seg, flags=seg.flags + (edge,))
    fs = flight.sample_rate_hz
    input_start = seg.start_s - seg.win_start_s
    t0 = time.perf_counter()
    spectra = {"flight": _spectra(w, fs, input_start, settings)}
    q = _quality(seg, w, fs, lin_m, spectra["flight"], settings)
    timer.add("quality", t0)
    sources, estimates, f_dense = [], [], None
    windows = {"flight": w}
    if settings.run.replay:
        t0 = time.perf_counter()
        windows["replay"] = _replay(flight, aircraft, seg, lin_sp, w, settings)
        timer.add("replay", t0)
    for source, sw in windows.items():
        t0 = time.perf_counter()
        sp = spectra.get(source) or _spectra(sw, fs, input_start, settings)
        timer.add("methods", t0)
        data, ests, f_dense = _estimate_source(source, sw, sp, aircraft, seg, lin_sp, settings, timer, table_issues,
                                               cut)
        sources.append(data)
        estimates += ests
    hq, hn = lin_loop.plant_freqresp(f_dense)
    lin = build.linear(lin_sp.as_dict(), lin_m, f_hz=f_dense, beta=lin_loop.freqresp(f_dense), H_q=hq, H_nz=hn,
                       robust=lin_r)
    res = SegmentResult(segment=build.segment_info(seg), linear=lin, quality=build.quality(q), sources=sources,
                        estimates=estimates)
    return SegmentOutcome(seg, res, quality=q)




def segment_outcome(flight: Flight, aircraft: Aircraft, seg, *, settings: Settings, timer: Timer,
                    debug: bool = False) -> SegmentOutcome:
    """One segment analysed and given its verdict: what ``margins run`` and ``margins watch`` both do."""
    t_seg = time.perf_counter()
    parts = {}
    try:
        with collect() as parts:
            o = analyse_segment(flight, aircraft, seg, settings=settings, timer=timer)
    except Exception as exc:  # a bug inside one segment: that segment is an internal error, the rest go on
        if debug:
            raise
        why = f"{type(exc).__name__}: {exc}"
        log.error("%s: %s: internal error: %s (run with --debug for the traceback)", flight.path, seg.name, why)
        o = _internal(flight, aircraft, seg, settings, why)
    o.result = build.with_verdicts(o.result, settings.requirement)
    if o.result.verdict == "inconclusive":  # what to fly next, from this manoeuvre's measured noise
        o.result = o.result.model_copy(update={"next": next_manoeuvre(aircraft, o.result, settings)})
    o.elapsed_s = time.perf_counter() - t_seg
    o.timings_s = dict(parts)
    return o


def _internal(flight, aircraft, seg, settings: Settings, why: str) -> SegmentOutcome:
    from .estimate.margins.classical import Margins

    lin = build.linear(aircraft.model_at(seg.mach, seg.alt_ft, seg.gear_down).as_dict(), Margins(*(float("nan"),) * 6))
    return SegmentOutcome(seg, failed_result(seg, lin, settings, Issue(Status.INTERNAL_ERROR, why)), failed=why)


__all__ = ["analyse_segment", "segment_outcome", "failed_result", "SegmentOutcome", "Timer", "window",
           "WINDOW_CHANNELS"]

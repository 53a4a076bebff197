"""One flight, end to end: the stages, in order.

    ingest -> segments -> quality -> methods (flight) -> replay -> methods (replay)
    -> linear-model margins -> results (margins.csv, results.json) -> report

Results are written atomically (temporary file then rename): a failure never
leaves a half-written ``margins.csv``.  Numbers go through :mod:`pipeline.fmt`
so that the CSV, the JSON and the report agree digit for digit.
"""
from __future__ import annotations

import csv
import io
import math
import os
import time
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .results import fmt
from .model.aircraft import Aircraft, AircraftConfigError
from .io.flightlog import Flight, FlightLogError, read_flight
from .model.loop import broken_loop
from .estimate.margins import Margins, loop_margins
from .estimate.methods import MethodConfig, MethodResult, SegmentSignals, Spectra, run_methods
from .estimate.quality import grade_segment, rank_segments
from .estimate.segments import Segment, SegmentConfig, SegmentOverrideError, find_segments

#: margins.csv columns: DESIGN.md §5 first (the contract), then the product's own.
CSV_COLUMNS = [
    "segment", "start_s", "end_s", "mach", "alt_ft", "gear_down", "source", "method",
    "gm_db", "wpc_hz", "gm_lower_db", "pm_deg", "wgc_hz", "linear_gm_db", "linear_pm_deg", "status",
    "linear_gm_lower_db", "linear_wpc_hz", "linear_wgc_hz", "n_gain_crossings", "n_phase_crossings",
    "zone_pass", "zone_min_metric", "on_bound",
]

#: The stages, in order (names used in timings and the per-flight log row).
STAGES = ("ingest", "segments", "quality", "methods", "replay", "linear", "results", "report")


@dataclass(frozen=True)
class RunConfig:
    """Settings of one run (typed defaults)."""

    methods: MethodConfig = field(default_factory=MethodConfig)  #: Methods I-III settings
    segments: SegmentConfig = field(default_factory=SegmentConfig)  #: labelling settings
    replay: bool = True  #: re-inject each segment's stick into the design model
    replay_noise: bool = True  #: sensor noise in the replay (the ELS had instrumented sensors)
    replay_turbulence: bool = False  #: the ELS replay flies in still air
    replay_seed: int = 0  #: base seed of the replay noise
    overrides_dir: Path = Path("configs/segments")  #: manual segment overrides


@dataclass
class SegmentOutcome:
    """Everything computed for one segment."""

    segment: Segment
    rows: list[dict]
    detail: dict
    failed: str | None = None
    quality: object | None = None  #: pipeline.quality.SegmentQuality of the flight input
    elapsed_s: float = 0.0  #: wall time of the whole estimation of this segment, s


@dataclass
class FlightOutcome:
    """One flight's run: the per-flight log row and the outputs."""

    flight: int
    out_dir: Path
    segments: list[SegmentOutcome]
    timings_s: dict[str, float]
    error: str | None = None
    files: list[Path] = field(default_factory=list)
    report_timings_s: dict[str, float] = field(default_factory=dict)  #: figures / html / pdf
    warnings: list[str] = field(default_factory=list)  #: the log's warnings (NaN runs, gaps ... outside segments)

    @property
    def n_failed(self) -> int:
        return sum(1 for s in self.segments if s.failed) + (1 if self.error else 0)

    def log_row(self) -> str:
        if self.error:
            return f"flight {self.flight:3d}: FAILED: {self.error}"
        n = len(self.segments)
        rows = sum(len(s.rows) for s in self.segments)
        t = sum(self.timings_s.values())
        note = (" (no 3-2-1-1 found: add segments by hand in configs/segments/"
                f"flight_{self.flight:03d}.toml)") if n == 0 else ""
        warn = f", {len(self.warnings)} log warnings" if self.warnings else ""
        return (f"flight {self.flight:3d}: {n} segments, {rows} margin rows, {self.n_failed} failed{warn}, "
                f"{t:.1f} s -> {self.out_dir}{note}")


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _margin_dict(m: Margins | None) -> dict:
    if m is None:
        return {k: math.nan for k in ("gm_db", "wpc_hz", "gm_lower_db", "pm_deg", "wgc_hz")}
    return {"gm_db": m.gm_db, "wpc_hz": m.wpc_hz, "gm_lower_db": m.gm_lower_db,
            "wpc_lower_hz": m.wpc_lower_hz, "pm_deg": m.pm_deg, "wgc_hz": m.wgc_hz}


def _crossings(m: Margins) -> list[dict]:
    return [asdict(c) for c in m.crossings]


def _zone(m: Margins) -> dict | None:
    return asdict(m.zone) if m.zone is not None else None


def _method_detail(r: MethodResult) -> dict:
    d = {"method": r.method, "status": r.status, "margins": _margin_dict(r.margins),
         "crossings": _crossings(r.margins), "zone": _zone(r.margins),
         "beta": fmt.complex_array(r.f_hz, r.beta)}
    if r.fit is not None:
        f = r.fit
        d["fit"] = {"x": f.x.as_dict(), "x0": f.x0.as_dict(), "lower": list(map(float, f.lower)),
                    "upper": list(map(float, f.upper)), "cost": f.cost, "cost0": f.cost0,
                    "n_q": f.n_q, "n_nz": f.n_nz, "on_bound": list(f.on_bound), "nfev": f.nfev,
                    "beta_lower": fmt.complex_array(f.f_dense_hz, f.beta_lower),
                    "beta_upper": fmt.complex_array(f.f_dense_hz, f.beta_upper)}
    return d


def _spectra_detail(sp: Spectra, fit_hq=None, fit_hnz=None) -> dict:
    d = {"f_hz": sp.f_hz, "p1": np.abs(sp.P1), "p2": np.abs(sp.P2), "q": np.abs(sp.Q), "nz": np.abs(sp.NZ),
         "p2_db": sp.p2_db, "q_bins": sp.q_bins.astype(int), "nz_bins": sp.nz_bins.astype(int),
         "H_q": fmt.complex_array(sp.f_hz, sp.H_q), "H_nz": fmt.complex_array(sp.f_hz, sp.H_nz)}
    if fit_hq is not None:
        d["H_q_fit"] = fmt.complex_array(sp.f_hz, fit_hq)
        d["H_nz_fit"] = fmt.complex_array(sp.f_hz, fit_hnz)
    return d


def _rows(seg: Segment, source: str, results: list[MethodResult], lin: Margins) -> list[dict]:
    rows = []
    for r in results:
        m = r.margins
        rows.append({
            "segment": seg.name, "start_s": seg.start_s, "end_s": seg.end_s, "mach": seg.mach,
            "alt_ft": seg.alt_ft, "gear_down": seg.gear_down, "source": source, "method": r.method,
            "gm_db": m.gm_db, "wpc_hz": m.wpc_hz, "gm_lower_db": m.gm_lower_db, "pm_deg": m.pm_deg,
            "wgc_hz": m.wgc_hz, "linear_gm_db": lin.gm_db, "linear_pm_deg": lin.pm_deg,
            "status": r.status, "linear_gm_lower_db": lin.gm_lower_db, "linear_wpc_hz": lin.wpc_hz,
            "linear_wgc_hz": lin.wgc_hz, "n_gain_crossings": m.n_gain_crossings,
            "n_phase_crossings": m.n_phase_crossings,
            "zone_pass": (m.zone.passed if m.zone is not None else ""),
            "zone_min_metric": (m.zone.min_metric if m.zone is not None else math.nan),
            "on_bound": " ".join(r.fit.on_bound) if r.fit is not None else "",
        })
    return rows


def _window(flight: Flight, seg: Segment) -> dict[str, np.ndarray]:
    d = flight.data
    t = d["time_s"].to_numpy()
    sel = (t >= seg.win_start_s - 1e-9) & (t <= seg.win_end_s + 1e-9)
    return {c: d[c].to_numpy()[sel] for c in ("time_s", "stick_pitch", "p1_deg", "p2_deg", "q_dps", "nz_g")}


def analyse_segment(flight: Flight, aircraft: Aircraft, seg: Segment, *, config: RunConfig,
                    timings: dict[str, float]) -> SegmentOutcome:
    """Quality, Methods I-III on flight data and replay, linear-model margins for one segment."""
    bad = seg.problem or flight.span_is_clean(seg.win_start_s, seg.win_end_s)
    if bad and bad.startswith(f"{flight.path}: "):  # the row is in this flight's file already
        bad = bad[len(f"{flight.path}: "):]
    lin_sp = aircraft.model_at(seg.mach, seg.alt_ft, seg.gear_down)
    t0 = time.perf_counter()
    lin_loop = broken_loop(aircraft, lin_sp, seg.gear_down)
    lin = loop_margins(lin_loop, zone=config.methods.zone)
    timings["linear"] = timings.get("linear", 0.0) + time.perf_counter() - t0
    detail = {"segment": asdict(seg), "linear": {"params": lin_sp.as_dict(), "margins": _margin_dict(lin),
                                                 "crossings": _crossings(lin), "zone": _zone(lin)}}
    if bad:
        row = {k: math.nan for k in CSV_COLUMNS}
        rows = []
        for source in (("flight", "replay") if config.replay else ("flight",)):
            for meth in ("I", "II", "III"):
                r = dict(row)
                r.update(segment=seg.name, start_s=seg.start_s, end_s=seg.end_s, mach=seg.mach,
                         alt_ft=seg.alt_ft, gear_down=seg.gear_down, source=source, method=meth,
                         linear_gm_db=lin.gm_db, linear_pm_deg=lin.pm_deg, linear_gm_lower_db=lin.gm_lower_db,
                         linear_wpc_hz=lin.wpc_hz, linear_wgc_hz=lin.wgc_hz, status=f"bad data: {bad}",
                         n_gain_crossings=0, n_phase_crossings=0, zone_pass="", on_bound="")
                rows.append(r)
        return SegmentOutcome(seg, rows, detail, failed=bad)

    w = _window(flight, seg)
    fs = flight.sample_rate_hz
    input_start = seg.start_s - seg.win_start_s
    t0 = time.perf_counter()
    q = grade_segment(seg.name, t=w["time_s"], stick=w["stick_pitch"], p1=w["p1_deg"], p2=w["p2_deg"],
                      fs=fs, start_s=seg.start_s, end_s=seg.end_s, wgc_hz=lin.wgc_hz, wpc_hz=lin.wpc_hz)
    timings["quality"] = timings.get("quality", 0.0) + time.perf_counter() - t0
    detail["quality"] = fmt.jsonable(q)
    detail["window"] = {"time_s": w["time_s"], "stick": w["stick_pitch"], "p1": w["p1_deg"], "p2": w["p2_deg"],
                        "q": w["q_dps"], "nz": w["nz_g"]}

    rows: list[dict] = []
    # Nz is logged total (trim included): the de-biasing of SegmentSignals removes the trim
    sources = [("flight", w["p1_deg"], w["p2_deg"], w["q_dps"], w["nz_g"])]
    if config.replay:
        from .sim import SimConfig, simulate_closed_loop

        # the design model at this flight condition, the recorded stick about its trim, the
        # simulator's default sensor noise (the ELS's instrumented sensors), still air by default
        t0 = time.perf_counter()
        seed = zlib.crc32(f"{flight.flight}:{seg.name}:{config.replay_seed}".encode())
        rp = simulate_closed_loop(aircraft, lin_sp, gear_down=seg.gear_down, stick=w["stick_pitch"] - seg.stick_trim,
                                  mach=seg.mach, alt_ft=seg.alt_ft, config=SimConfig(),
                                  rng=np.random.default_rng(seed), turbulence=config.replay_turbulence,
                                  noise=config.replay_noise)
        timings["replay"] = timings.get("replay", 0.0) + time.perf_counter() - t0
        sources.append(("replay", rp["p1_deg"], rp["p2_deg"], rp["q_dps"], rp["nz_g"]))
        detail["replay_window"] = {"p1": rp["p1_deg"], "p2": rp["p2_deg"], "q": rp["q_dps"], "nz": rp["nz_g"]}
    for source, p1, p2, qq, nz in sources:
        t0 = time.perf_counter()
        sig = SegmentSignals.from_window(fs=fs, p1=p1, p2=p2, q=qq, nz=nz, input_start_s=input_start,
                                         config=config.methods.spectrum)
        sp, results = run_methods(sig, aircraft, x0=lin_sp, gear_down=seg.gear_down, config=config.methods)
        timings["methods"] = timings.get("methods", 0.0) + time.perf_counter() - t0
        fit = results[2].fit
        detail[source] = {"spectra": _spectra_detail(sp, fit.H_q if fit else None, fit.H_nz if fit else None),
                          "methods": [_method_detail(r) for r in results]}
        if fit is not None:  # the fitted model's q/P2 and Nz/P2 on the dense grid (Fig. 8)
            hq, hn = broken_loop(aircraft, fit.x, seg.gear_down).plant_freqresp(fit.f_dense_hz)
            detail[source]["fit_plant"] = {"H_q": fmt.complex_array(fit.f_dense_hz, hq),
                                           "H_nz": fmt.complex_array(fit.f_dense_hz, hn)}
        rows += _rows(seg, source, results, lin)
    f_dense = results[2].f_hz
    hq, hn = lin_loop.plant_freqresp(f_dense)
    detail["linear"]["beta"] = fmt.complex_array(f_dense, lin_loop.freqresp(f_dense))
    detail["linear"]["H_q"] = fmt.complex_array(f_dense, hq)
    detail["linear"]["H_nz"] = fmt.complex_array(f_dense, hn)
    return SegmentOutcome(seg, rows, detail, quality=q)


def csv_bytes(rows: list[dict]) -> bytes:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: fmt.csv_value(r.get(k, ""), k) for k in CSV_COLUMNS})
    return buf.getvalue().encode("utf-8")


def run_flight(flight_no: int, *, data_dir: Path = Path("data"), out_dir: Path = Path("reports"),
               aircraft_dir: Path = Path("configs/aircraft"), config: RunConfig = RunConfig(),
               report: bool = True) -> FlightOutcome:
    """Run one flight: ``<data_dir>/flight_<NNN>.parquet`` -> ``<out_dir>/flight_<NNN>/``.

    Raises
    ------
    FlightLogError, AircraftConfigError
        For a log or aircraft that breaks the contract (nothing is written).
    """
    timings = {s: 0.0 for s in STAGES}
    path = Path(data_dir) / f"flight_{flight_no:03d}.parquet"
    t0 = time.perf_counter()
    flight = read_flight(path, aircraft_dir=aircraft_dir)
    aircraft = flight.aircraft_def
    timings["ingest"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    segs = find_segments(flight, config=config.segments, overrides_dir=config.overrides_dir)
    timings["segments"] = time.perf_counter() - t0
    outcomes = []
    for seg in segs:
        t_seg = time.perf_counter()
        try:
            o = analyse_segment(flight, aircraft, seg, config=config, timings=timings)
        except (ValueError, np.linalg.LinAlgError) as exc:  # one segment fails, the rest go on
            o = SegmentOutcome(seg, [], {"segment": asdict(seg)}, failed=f"analysis failed: {exc}")
        o.elapsed_s = time.perf_counter() - t_seg
        outcomes.append(o)
    graded = [o.quality for o in outcomes if o.quality is not None]
    ranking = [{"segment": n, "score": s, "rank": r} for n, s, r in rank_segments(graded)] if graded else []
    t0 = time.perf_counter()
    flight_dir = Path(out_dir) / f"flight_{flight_no:03d}"
    flight_dir.mkdir(parents=True, exist_ok=True)
    rows = [r for o in outcomes for r in o.rows]
    results = {
        "flight": flight_no, "aircraft": aircraft.name, "input_file": str(path.name),
        "input_sha256": flight.sha256, "sample_rate_hz": flight.sample_rate_hz,
        "warnings": list(flight.warnings),
        "config": fmt.jsonable(config),
        "segments": [o.detail | {"failed": o.failed} for o in outcomes],
        "ranking": ranking,
    }
    files = [flight_dir / "margins.csv", flight_dir / "results.json"]
    _atomic_write(files[0], csv_bytes(rows))
    _atomic_write(files[1], fmt.json_bytes(results))
    timings["results"] = time.perf_counter() - t0
    outcome = FlightOutcome(flight_no, flight_dir, outcomes, timings, files=files, warnings=list(flight.warnings))
    if report:
        t0 = time.perf_counter()
        from .report.html import write_report

        outcome.files += write_report(results, rows, flight_dir, aircraft=aircraft, flight=flight,
                                      timings=outcome.report_timings_s)
        timings["report"] = time.perf_counter() - t0
    return outcome


__all__ = ["RunConfig", "run_flight", "FlightOutcome", "CSV_COLUMNS", "STAGES",
           "FlightLogError", "AircraftConfigError", "SegmentOverrideError"]

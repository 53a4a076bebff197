"""One flight, end to end: the stages, in order.

    ingest -> segments -> quality -> methods (flight) -> replay -> methods (replay)
    -> linear-model margins -> results (margins.csv, results.json) -> report

:func:`run_flight` builds the flight's :class:`~pipeline.results.schema.FlightResults`
once; ``margins.csv``, ``results.json`` and the report are derived from it.  It
raises a :class:`~pipeline.errors.MarginsError` (its ``stage`` set) for a fault
of the flight as a whole; a segment that cannot be analysed fails alone.
:func:`process_flight` is the batch layer's entry point: it never raises for a
flight's fault and returns a typed :class:`FlightRecord` instead.

Results are written atomically (temporary file then rename): a failure never
leaves a half-written ``margins.csv``.
"""
from __future__ import annotations

import logging
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from .version import __version__, git_commit
from .analyse import SegmentOutcome, Timer, segment_outcome
from .text import plural
from .errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, InternalError, MarginsError, ReportError, exit_code
from .estimate.quality.grade import rank_segments
from .estimate.segments.label import find_segments
from .estimate.status import Status
from .io.atomic import atomic_write
from .io.flightlog import Flight, read_flight
from .io.outdir import check_output_dir, publish, staged
from .io.overrides import override_path
from .model.aircraft import Aircraft
from .results import build
from .results.io import results_json
from .results.schema import FileRef, FlightResults, Provenance, RankEntry
from .results.table import csv_bytes
from .record import FlightRecord, flight_log_path
from .settings import Settings, sha256_file
from .threads import single_blas_thread

log = logging.getLogger(__name__)

#: The stages, in order (names used in timings, errors and the per-flight log row).
STAGES = ("ingest", "segments", "quality", "methods", "replay", "linear", "results", "report")


@dataclass
class FlightOutcome:
    """One flight's run: its results, the files written, timings, the per-flight log row."""

    flight: int
    out_dir: Path
    results: FlightResults
    segments: list[SegmentOutcome]
    timings_s: dict[str, float]
    files: list[Path] = field(default_factory=list)
    report_timings_s: dict[str, float] = field(default_factory=dict)  #: figures / html / pdf
    inputs: dict[str, Path | None] = field(default_factory=dict)  #: settings, aircraft, overrides files used

    @property
    def warnings(self) -> list[str]:
        """The log's warnings (NaN runs, gaps ... outside segments)."""
        return list(self.results.warnings)

    @property
    def n_method_errors(self) -> int:
        """Segments that ran but one of whose methods ended in an internal error (its rows say ``internal
        error: …``): counted as failed, so that the log row and the exit code say it."""
        return sum(1 for s in self.segments if not s.failed and any(
            i.code is Status.INTERNAL_ERROR for e in s.result.estimates for i in (e.issues or ())))

    @property
    def n_failed(self) -> int:
        """Segments that failed, or ran with a method's internal error (:attr:`n_method_errors`)."""
        return sum(1 for s in self.segments if s.failed) + self.n_method_errors

    def record(self, elapsed_s: float) -> FlightRecord:
        """This run as the batch layer records it (``ok``, or ``partial`` when a segment failed)."""
        return FlightRecord(self.flight, "partial" if self.n_failed else "ok", EXIT_FAILED if self.n_failed else EXIT_OK,
                            self.log_row(), n_segments=len(self.segments), n_failed_segments=self.n_failed,
                            elapsed_s=elapsed_s, out_dir=str(self.out_dir))

    def log_row(self) -> str:
        n = len(self.segments)
        rows = sum(len(s.result.estimates) for s in self.segments)
        t = sum(self.timings_s.values())
        note = (" (no 3-2-1-1 found: add segments by hand in an override file flight_"
                f"{self.flight:03d}.toml, see configs/segments/README.md)") if n == 0 else ""
        warn = f", {len(self.warnings)} log warnings" if self.warnings else ""
        errs = f" ({self.n_method_errors} with a method's internal error)" if self.n_method_errors else ""
        return (f"flight {self.flight:3d}: {plural(n, 'segment')}, {plural(rows, 'margin row')}, "
                f"{self.n_failed} failed{errs}{warn}, "
                f"{t:.1f} s -> {self.out_dir}{note}")


def _ref(path: Path | FileRef | None, sha: str | None = None) -> FileRef | None:
    # the file's name, not where it lies: a relative and an absolute path, or another working directory, give
    # the same results and report (the SHA-256 says which file it is); a FileRef is taken as it is (the
    # evidence pack's run records its settings copy under the original file's name)
    if path is None or isinstance(path, FileRef):
        return path
    return FileRef(path=Path(path).name, sha256=sha or sha256_file(path))


def _overrides_file(flight_no: int, settings: Settings) -> Path | None:
    od = settings.run.overrides_dir
    if od is None:
        return None
    p = override_path(flight_no, od)
    return p if p.is_file() else None


def _results(flight: Flight, aircraft: Aircraft, outcomes: list[SegmentOutcome], settings: Settings,
             inputs: dict[str, Path | None]) -> FlightResults:
    graded = [o.quality for o in outcomes if o.quality is not None]
    ranking = [RankEntry(segment=n, score=s, rank=r) for n, s, r in rank_segments(graded)] if graded else []
    prov = Provenance(version=__version__, commit=git_commit(), input=_ref(flight.path, flight.sha256),
                      aircraft_file=_ref(aircraft.path), settings_file=_ref(inputs.get("settings")),
                      overrides_file=_ref(inputs.get("overrides")))
    from .fusion.flight import flight_fused
    from .trace import recorded

    segments = [o.result for o in outcomes]
    return FlightResults(flight=flight.flight, aircraft=aircraft.name, sample_rate_hz=flight.sample_rate_hz,
                         provenance=prov, settings=recorded(settings), warnings=list(flight.warnings),
                         segments=segments, ranking=ranking, verdict=build.flight_verdict_of(segments),
                         fused=flight_fused(segments, flight=flight.flight, settings=settings))


def _segments(flight: Flight, aircraft: Aircraft, settings: Settings, timer: Timer, debug: bool):
    t0 = time.perf_counter()
    segs = find_segments(flight, config=settings.segments, overrides_dir=settings.run.overrides_dir)
    timer.add("segments", t0)
    return [segment_outcome(flight, aircraft, seg, settings=settings, timer=timer, debug=debug) for seg in segs]


def run_flight(flight_no: int, *, data_dir: Path, out_dir: Path, aircraft_dir: Path | None = None,
               settings: Settings | None = None, settings_file: Path | None = None, report: bool = True,
               debug: bool = False) -> FlightOutcome:
    """Run one flight: ``<data_dir>/flight_<NNN>.parquet`` -> ``<out_dir>/flight_<NNN>/``.

    Parameters
    ----------
    aircraft_dir
        Where the aircraft named by the log is looked up (default: the packaged aircraft).
    settings, settings_file
        The run settings and the file they were read from (recorded in the results).
    report
        Also write the HTML / PDF report and the figures.
    debug
        Let an unexpected exception inside a segment propagate (for its traceback).

    Raises
    ------
    MarginsError
        For a fault of the flight as a whole (its ``stage`` says where).  The outputs are
        written into a staging directory that replaces the flight's directory as a whole
        (:mod:`pipeline.io.outdir`): a failure leaves the previous complete results.
    """
    settings = settings or Settings()
    timer = Timer({s: 0.0 for s in STAGES})
    stage = "ingest"
    try:
        check_output_dir(out_dir)
        with single_blas_thread():
            t0 = time.perf_counter()
            flight = read_flight(flight_log_path(data_dir, flight_no), aircraft_dir=aircraft_dir,
                                 plausibility=settings.data, extra_columns=False)
            aircraft = flight.aircraft_def
            timer.add("ingest", t0)
            stage = "segments"
            inputs = {"settings": settings_file, "aircraft": aircraft.path,
                      "overrides": _overrides_file(flight.flight, settings)}
            outcomes = _segments(flight, aircraft, settings, timer, debug)
            t0 = time.perf_counter()
            results = _results(flight, aircraft, outcomes, settings, inputs)
            del flight  # the whole log: not needed for the outputs (a 2-hour log is ~100 MB in memory)
        flight_dir = Path(out_dir) / f"flight_{flight_no:03d}"
        outcome = FlightOutcome(flight_no, flight_dir, results, outcomes, timer.seconds, inputs=inputs)
        stage = "results"
        try:
            _write(outcome, aircraft, report, timer, t0)
        except ReportError as exc:  # the rest was written: the caller may still say the verdict
            exc.outcome = outcome
            raise
        return outcome
    except MarginsError as exc:
        exc.stage = exc.stage or stage
        raise
    except Exception as exc:
        if debug:
            raise
        raise InternalError(f"flight {flight_no}: internal error in stage {stage}: {type(exc).__name__}: {exc} "
                            "(run with --debug for the traceback)", stage=stage) from exc


def _write(outcome: FlightOutcome, aircraft: Aircraft, report: bool, timer: Timer, t0: float) -> None:
    """All the outputs of the flight into a staging directory, then in place of the previous ones."""
    final = outcome.out_dir
    with staged(final) as d:
        names = [atomic_write(d / "margins.csv", csv_bytes(outcome.results)).name,
                 atomic_write(d / "results.json", results_json(outcome.results)).name]
        timer.add("results", t0)
        failure = None
        if report:
            t0 = time.perf_counter()
            from .report.html import write_report

            try:
                names += [str(p.relative_to(d)) for p in write_report(outcome.results, d, aircraft=aircraft,
                                                                       timings=outcome.report_timings_s)]
            except ReportError as exc:  # e.g. no PDF without Pango: the rest of the report is kept
                exc.stage = "report"
                failure = exc
            timer.add("report", t0)
        names = [n for n in names if (d / n).exists()] + [p.name for p in d.iterdir() if p.is_file()
                                                           and p.name not in names]
        publish(d, final)
    outcome.files = [final / n for n in dict.fromkeys(names)]
    if failure is not None:
        raise failure


def failure_record(flight_no: int, exc: MarginsError, *, elapsed_s: float = 0.0) -> FlightRecord:
    """The :class:`FlightRecord` of a flight that failed with ``exc`` (its row ``flight N: FAILED at <stage>: …``)."""
    return FlightRecord(flight_no, "failed", EXIT_FAILED, f"flight {flight_no:3d}: FAILED at {exc.stage}: {exc}",
                        stage=exc.stage, kind=exc.kind, elapsed_s=elapsed_s)


def process_flight(flight_no: int, *, data_dir: Path, out_dir: Path, aircraft_dir: Path | None = None,
                   settings: Settings | None = None, settings_file: Path | None = None, report: bool = True,
                   debug: bool = False) -> FlightRecord:
    """:func:`run_flight` for the batch layer: a :class:`FlightRecord`, whatever happens to the flight."""
    t0 = time.perf_counter()
    try:
        o = run_flight(flight_no, data_dir=data_dir, out_dir=out_dir, aircraft_dir=aircraft_dir, settings=settings,
                       settings_file=settings_file, report=report, debug=debug)
    except MarginsError as exc:
        if debug and isinstance(exc, InternalError):
            traceback.print_exception(exc)
        return failure_record(flight_no, exc, elapsed_s=time.perf_counter() - t0)
    return o.record(time.perf_counter() - t0)


def _record(args, *, settings, settings_file, rec) -> None:
    """``margins run``'s stamp and ``runs.jsonl`` record, as the campaign writes them (a campaign then skips
    the flight when nothing changed); a record that cannot be written is a warning, not the run's failure."""
    from .stamp import current_stamp, new_run_id, record_flight

    try:
        stamp = current_stamp(args.flight, data=Path(args.data), aircraft_dir=args.aircraft_dir, settings=settings,
                              settings_file=settings_file, report=not args.no_report)
        if Path(args.out).is_dir():
            record_flight(Path(args.out), rec, stamp=stamp, run_id=new_run_id())
    except OSError as exc:
        log.warning("%s: the run's stamp could not be written (%s): a campaign will "
                                            "recompute this flight", args.out, exc)


def run_command(args, *, settings, settings_file, say) -> int:
    """``margins run``: the flight, its stamp, what it wrote, its verdict (``say`` prints unless --quiet)."""
    from .console import flight_verdict_lines

    t0 = time.perf_counter()
    try:
        o = run_flight(args.flight, data_dir=args.data, out_dir=args.out, aircraft_dir=args.aircraft_dir,
                       settings=settings, settings_file=settings_file, report=not args.no_report, debug=args.debug)
    except MarginsError as exc:
        if exit_code(exc) != EXIT_USAGE:  # the flight failed (a usage or configuration error leaves nothing)
            _record(args, settings=settings, settings_file=settings_file,
                    rec=failure_record(args.flight, exc, elapsed_s=time.perf_counter() - t0))
        outcome = getattr(exc, "outcome", None)  # a report that could not be completed: the rest was written
        if outcome is not None:
            for line in flight_verdict_lines(outcome.results, where=outcome.out_dir / "margins.csv"):
                say(line)
        raise
    log.info("aircraft file: %s; overrides file: %s", o.inputs.get("aircraft"), o.inputs.get("overrides") or "none")
    for w in o.warnings:
        log.warning("%s", w)
    for s in o.segments:
        if s.failed:
            log.error("%s: %s", s.segment.name, s.result.estimates[0].status if s.result.estimates else s.failed)
    _record(args, settings=settings, settings_file=settings_file, rec=o.record(time.perf_counter() - t0))
    say(o.log_row())
    where = o.out_dir / ("margins.csv" if args.no_report else "report.html")
    for line in flight_verdict_lines(o.results, where=where):
        say(line)
    return EXIT_FAILED if o.n_failed else EXIT_OK


__all__ = ["STAGES", "run_flight", "process_flight", "failure_record", "run_command", "FlightOutcome", "FlightRecord", "flight_log_path", "exit_code"]

"""The verdict on the console: the last lines of ``margins run`` and ``margins campaign``.

Each command ends with one line per test point that is not cleared, its reason in the words of
margins.csv's ``verdict_reason``, and a last line with the verdict, the counts and where to read more::

      F8_seg3  NOT CLEARED — lower gain margin -3.40 dB, the requirement is ≤ -6.00 dB
    flight 8: NOT CLEARED: 3 of 5 test points cleared, 1 not cleared, 1 inconclusive -> reports/flight_008/report.html
    campaign: NOT CLEARED: 10 of 12 test points cleared, 2 not cleared; 1 flight failed -> reports/index.html

Only words here.  The verdict word itself is never decided here: a flight's is
:func:`pipeline.report.front.verdict_summary`'s, a campaign's
:func:`pipeline.batch.overview.campaign_verdict`'s; this module counts the test points for the sentence.
"""
from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

#: at most this many not-cleared test points are listed on the console; the rest are counted
MAX_POINTS = 20
#: the verdict words of a test point, in the order the counts are said
ORDER = ("cleared", "not cleared", "inconclusive")


def plural(n: int, word: str) -> str:
    """``1 test point``, ``2 test points``."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def counts_phrase(verdicts: Iterable[str]) -> str:
    """``3 of 5 test points cleared, 1 not cleared, 1 inconclusive`` (``no test point`` when empty)."""
    counts: dict[str, int] = {}
    for v in verdicts:
        counts[v] = counts.get(v, 0) + 1
    n = sum(counts.values())
    if n == 0:
        return "no test point"
    words = sorted(counts, key=lambda k: (ORDER.index(k) if k in ORDER else len(ORDER), k))
    head = f"{counts.get('cleared', 0)} of {plural(n, 'test point')} cleared"
    return ", ".join([head] + [f"{counts[k]} {k}" for k in words if k != "cleared"])


def point_line(name: str, verdict: str, reason: str | None) -> str:
    """``  F8_seg3  NOT CLEARED — <reason>``: a test point that is not cleared, as ``margins watch`` says it."""
    return f"  {name}  {verdict.upper()} — {reason or verdict}"


def point_lines(points: list[tuple[str, str, str | None]], *, where: Path | str) -> list[str]:
    """:func:`point_line` of each ``(name, verdict, reason)`` (at most :data:`MAX_POINTS`, then a count)."""
    lines = [point_line(*p) for p in points[:MAX_POINTS]]
    if len(points) > MAX_POINTS:
        lines.append(f"  … and {len(points) - MAX_POINTS} more test points not cleared (see {where})")
    return lines


def flight_verdict_lines(results, *, where: Path | str) -> list[str]:
    """The not-cleared test points of one flight and its verdict line, pointing at ``where`` (its report, or
    its margins.csv without one)."""
    from .report.front import verdict_summary

    word = verdict_summary(results)["word"]
    bad = [(s.segment.name, s.verdict, s.verdict_reason) for s in results.segments if s.verdict != "cleared"]
    return point_lines(bad, where=where) + [
        f"flight {results.flight}: {word}: {counts_phrase(s.verdict for s in results.segments)} -> {where}"]


def campaign_verdict_lines(overview, *, where: Path | str) -> list[str]:
    """The not-cleared test points of a campaign (``overview``: its
    :class:`~pipeline.batch.overview.CampaignOverview`) and its verdict line, pointing at ``where``."""
    bad = [(f"flight {p.flight} {p.segment}", p.verdict, p.verdict_reason) for p in overview.not_cleared]
    verdicts = [v for k, n in overview.counts.items() for v in [k] * n]
    failed = f"; {plural(len(overview.failures), 'flight')} failed" if overview.failures else ""
    return point_lines(bad, where=where) + [
        f"campaign: {overview.verdict}: {counts_phrase(verdicts)}{failed} -> {where}"]





def _record(args, *, settings, settings_file, rec) -> None:
    """``margins run``'s stamp and ``runs.jsonl`` record, as the campaign writes them (a campaign then skips
    the flight when nothing changed); a record that cannot be written is a warning, not the run's failure."""
    import logging

    from .batch.campaign import current_stamp, new_run_id, record_flight

    try:
        stamp = current_stamp(args.flight, data=Path(args.data), aircraft_dir=args.aircraft_dir, settings=settings,
                              settings_file=settings_file, report=not args.no_report)
        if Path(args.out).is_dir():
            record_flight(Path(args.out), rec, stamp=stamp, run_id=new_run_id())
    except OSError as exc:
        logging.getLogger(__name__).warning("%s: the run's stamp could not be written (%s): a campaign will "
                                            "recompute this flight", args.out, exc)


def run_command(args, *, settings, settings_file, say) -> int:
    """``margins run``: the flight, its stamp, what it wrote, its verdict (``say`` prints unless --quiet)."""
    import logging
    import time

    from .errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, MarginsError, exit_code
    from .run import failure_record, run_flight

    log = logging.getLogger(__name__)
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
__all__ = ["counts_phrase", "point_line", "point_lines", "flight_verdict_lines", "campaign_verdict_lines", "plural",
           "run_command"]

"""``margins.csv``: one row per segment × source × method, derived from the results model.

The columns are DESIGN.md §5's contract first, in its order, then the product's
own; a column is only ever added at the end (``docs/results.md`` documents each).
Numbers go through :mod:`pipeline.results.fmt`, so the CSV, the JSON and the
report agree digit for digit.
"""
from __future__ import annotations

import csv
import io
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: CSV_COLUMNS is read without the results model (numpy, pydantic)
    from .schema import Estimate, FlightResults, SegmentResult

#: margins.csv columns: the contract first, then the product's own (append only).
CSV_COLUMNS = [
    "segment", "start_s", "end_s", "mach", "alt_ft", "gear_down", "source", "method",
    "gm_db", "wpc_hz", "gm_lower_db", "pm_deg", "wgc_hz", "linear_gm_db", "linear_pm_deg", "status",
    "linear_gm_lower_db", "linear_wpc_hz", "linear_wgc_hz", "n_gain_crossings", "n_phase_crossings",
    "zone_pass", "zone_min_metric", "on_bound", "gm_flag", "gm_lower_flag", "pm_flag", "verdict", "verdict_reason",
    "settings_hash", "input_hash",
    "ci_level", "gm_db_lo", "gm_db_hi", "gm_lower_db_lo", "gm_lower_db_hi", "pm_deg_lo", "pm_deg_hi",
    "disk_alpha", "disk_gm_db", "disk_pm_deg", "delay_margin_ms",
    "linear_disk_gm_db", "linear_disk_pm_deg", "linear_delay_margin_ms",
    "gm_db_prior_sd", "gm_lower_db_prior_sd", "pm_deg_prior_sd",
]

#: the columns of an estimate's interval record, in CSV order (empty / NaN for a method that gives no interval)
INTERVAL_COLUMNS = ("gm_db_lo", "gm_db_hi", "gm_lower_db_lo", "gm_lower_db_hi", "pm_deg_lo", "pm_deg_hi",
                    "gm_db_prior_sd", "gm_lower_db_prior_sd", "pm_deg_prior_sd")


def extras(e: Estimate, lin) -> dict:
    """The interval and disk / delay columns of one estimate (and the linear model's disk / delay)."""
    iv, rb, lr = e.margins.interval, e.margins.robust, lin.margins.robust
    out = {"ci_level": None if iv is None else iv.level}
    out.update({k: None if iv is None else getattr(iv, k) for k in INTERVAL_COLUMNS})
    out.update({k: None if rb is None else getattr(rb, k)
                for k in ("disk_alpha", "disk_gm_db", "disk_pm_deg", "delay_margin_ms")})
    out.update({f"linear_{k}": None if lr is None else getattr(lr, k)
                for k in ("disk_gm_db", "disk_pm_deg", "delay_margin_ms")})
    return out


def row(seg: SegmentResult, e: Estimate) -> dict:
    """The CSV row of one estimate (values unformatted; ``None`` for a missing number)."""
    g, m, lin = seg.segment, e.margins, seg.linear.margins
    return {
        "segment": g.name, "start_s": g.start_s, "end_s": g.end_s, "mach": g.mach, "alt_ft": g.alt_ft,
        "gear_down": g.gear_down, "source": e.source, "method": e.method,
        "gm_db": m.gm_db, "wpc_hz": m.wpc_hz, "gm_lower_db": m.gm_lower_db, "pm_deg": m.pm_deg, "wgc_hz": m.wgc_hz,
        "linear_gm_db": lin.gm_db, "linear_pm_deg": lin.pm_deg, "status": e.status,
        "linear_gm_lower_db": lin.gm_lower_db, "linear_wpc_hz": lin.wpc_hz, "linear_wgc_hz": lin.wgc_hz,
        "n_gain_crossings": m.n_gain_crossings, "n_phase_crossings": m.n_phase_crossings,
        "zone_pass": "" if m.zone is None else m.zone.passed,
        "zone_min_metric": None if m.zone is None else m.zone.min_metric,
        "on_bound": " ".join(e.fit.on_bound) if e.fit is not None else "",
        "gm_flag": m.gm_flag, "gm_lower_flag": m.gm_lower_flag, "pm_flag": m.pm_flag,
        "verdict": e.verdict, "verdict_reason": e.verdict_reason,
    }


def rows(results: FlightResults) -> list[dict]:
    """Every row of the flight, segments in time order, then source and method as estimated.

    Each row ends with what traces it (:mod:`pipeline.trace`): the settings hash and the input
    hash of the run (with ``start_s`` / ``end_s``, the segment's window in the log).
    """
    from ..trace import input_hash, settings_hash

    trace = {"settings_hash": settings_hash(results.settings), "input_hash": input_hash(results)}
    return [{**row(s, e), **trace, **extras(e, s.linear)} for s in results.segments for e in s.estimates]


def csv_bytes(results: FlightResults) -> bytes:
    """``margins.csv`` of a flight, as bytes."""
    from . import fmt  # numpy: imported when a CSV is written

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows(results):
        w.writerow({k: fmt.csv_value(v, k) for k, v in r.items()})
    return buf.getvalue().encode("utf-8")


__all__ = ["CSV_COLUMNS", "INTERVAL_COLUMNS", "row", "rows", "csv_bytes"]

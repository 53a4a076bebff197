"""What the batch layer gets back from one flight's run: :class:`FlightRecord`; where a flight's log is.

A module of its own, importing nothing heavy, so that the campaign runner can plan,
hash and skip up-to-date flights without importing the numerical stages.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class FlightRecord:
    """What the batch layer keeps of one flight's run (never an exception)."""

    flight: int  #: flight number
    status: str  #: "ok", "partial" (some segment failed) or "failed"
    exit_code: int  #: the flight's exit code (pipeline.errors)
    message: str  #: the per-flight log row, or the failure in words
    stage: str | None = None  #: the stage that failed (None: none)
    kind: str | None = None  #: what kind of fault (pipeline.errors.MarginsError.kind)
    n_segments: int = 0
    n_failed_segments: int = 0
    elapsed_s: float = 0.0
    out_dir: str | None = None


def flight_number(text: str) -> int:
    """A flight number as the command line takes it: ASCII digits only, 0 to 999999 (``int`` alone also took
    ``+1_0`` and Arabic-Indic digits as 10, naming a log the user did not write)."""
    import argparse

    if not re.fullmatch(r"[0-9]{1,6}", text):
        raise argparse.ArgumentTypeError(f"{text!r} is not a flight number (digits 0-9 only, at most 6)")
    return int(text)


def flight_log_path(data_dir: Path, flight_no: int) -> Path:
    """``<data_dir>/flight_<NNN>.parquet``."""
    return Path(data_dir) / f"flight_{int(flight_no):03d}.parquet"


__all__ = ["FlightRecord", "flight_log_path", "flight_number"]

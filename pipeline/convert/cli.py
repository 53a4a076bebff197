"""The command line's side of the conversions: ``margins import`` and ``margins simulate --format``."""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

from ..errors import EXIT_OK, UsageError
from ..io.channels import CHANNELS
from ..record import flight_number

log = logging.getLogger("pipeline.cli")

FORMAT_CHOICES = ("parquet", "csv", "mat", "mat73", "h5", "mf4")

IMPORT_TEXT = """MAP.toml (docs/import.md has a worked map for each format):
  [time]                 from = "<source path>", unit = "s" | "ms" | "us"; jitter = 0.25 (frames absorbed),
                         gap = {gap:g} (frames: a longer hole is a gap, NaN in the log)
  [channels.<column>]    for each of {columns}:
                         from = "<source path>", unit = "<unit>"; optional sign = -1, scale, offset (in this
                         order, after the unit's conversion), time = "<path>" (its own time base: a channel at
                         another rate), full_scale (with unit "percent"), check = false (no range check);
                         gear_down may be value = true | false instead
  [metadata]             flight, aircraft, sample_rate_hz (default: the aircraft's FCS rate); --flight and
                         --aircraft win
  [csv]                  delimiter, skip_rows, units_row
A source path is a CSV column, a MATLAB variable (struct.field), an HDF5 dataset (/group/name) or an MDF
channel name (its time: its channel group's master).

units (per column):
{units}

time base: the log's grid is k / sample_rate_hz; a channel at the log's rate whose stamps lie within
jitter frames of it is taken sample for sample; any other is fitted to its own uniform frame (stamps
within jitter of it, else an error) and resampled: a faster one low-passed first (zero-phase Kaiser FIR,
pass to {lowpass:g} of the log's Nyquist frequency, {stop:g} dB from it on), then a cubic spline; a slower one a
cubic spline; gear_down holds its last sample. A hole longer than gap frames stays a gap (NaN samples:
the run's own gap rules apply); a shorter one is bridged. Nothing is extrapolated.

checks at the door: a channel whose values do not fit its physical range in the declared unit (q in
rad/s declared deg/s, Nz in m/s² declared g, Nz's sign reversed), a missing channel, a time base that
is not finite and strictly increasing, a unit the file states otherwise: each an error naming the
source file, the path and the time; then the log's own contract checks. Nothing is written on an
error: the log and DIR/flight_<NNN>.import.json are written together, or neither.

exit codes:
  0  the log and its summary were written
  1  the source does not hold what the map says (a data error: missing channel, bad time base, a unit
     the values do not fit, a log that would break the contract)
  2  usage or configuration: the command line, a missing source file, an unknown format, the map, the
     aircraft, a missing optional package (pip install 'stability-margins[import]')
"""


#: what ``--help`` says without importing the numerical modules (tests/convert/test_cli.py keeps it in step with
#: them: :func:`pipeline.convert.units.units_of`, the time base's filter, the contract's gap factor)
HELP_UNITS = {"stick_pitch": "stick, percent", "p1_deg": "deg, rad", "p2_deg": "deg, rad", "q_dps": "deg/s, rad/s",
              "nz_g": "g, m/s², ft/s²", "mach": "kt, m/s, ft/s, 1", "alt_ft": "ft, m", "gear_down": "bool"}
HELP_LOWPASS, HELP_STOPBAND_DB, HELP_GAP = 0.9, 80.0, 1.5


def import_text() -> str:
    """The epilog of ``margins import --help``: the map's keys, the unit table, the time base, the checks."""
    rows = [f"  {ch:<12} {units}" for ch, units in HELP_UNITS.items()]
    return IMPORT_TEXT.format(gap=HELP_GAP, columns=", ".join(CHANNELS[1:]), units="\n".join(rows),
                              lowpass=HELP_LOWPASS, stop=HELP_STOPBAND_DB)


def add_import_parser(sub, kw: dict) -> None:
    """``margins import SRC --map MAP.toml --out DIR [--flight N] [--aircraft NAME] [--aircraft-dir DIR]``."""
    i = sub.add_parser(
        "import", help="a flight-test file (CSV, MATLAB, HDF5, MDF) into a contract flight log",
        description="Convert SRC (.csv, .mat v5 or v7.3, .h5/.hdf5, .mf4/.mdf) into DIR/flight_<NNN>.parquet by the "
                    "channel map MAP.toml (docs/import.md): each channel's source path, unit, sign, scale and offset; "
                    "every channel resampled onto the log's uniform grid (jitter absorbed, anti-aliased when faster, "
                    "gaps kept as NaN); a unit the values do not fit, a missing channel or a time base that is not "
                    "strictly increasing is an error naming the file, path and time. Prints a summary per channel "
                    "and writes it beside the log (DIR/flight_<NNN>.import.json); writes nothing on an error. HDF5, "
                    "MATLAB v7.3 and MDF need pip install 'stability-margins[import]'.", **{**kw, "epilog": import_text()})
    i.add_argument("src", type=Path, metavar="SRC", help="the source file")
    i.add_argument("--map", type=Path, required=True, metavar="MAP.toml", help="its channel map (docs/import.md)")
    i.add_argument("--out", type=Path, required=True, metavar="DIR", help="where flight_<NNN>.parquet is written")
    i.add_argument("--flight", type=flight_number, default=None, metavar="N",
                   help="the flight number (default: the map's [metadata] flight)")
    i.add_argument("--aircraft", default=None, metavar="NAME",
                   help="the aircraft's name, the log's 'aircraft' (default: the map's [metadata] aircraft)")
    i.add_argument("--aircraft-dir", type=Path, default=None, metavar="DIR",
                   help="where NAME.toml is looked up: its FCS rate is the log's (default: the packaged aircraft)")


def add_format_options(s: argparse.ArgumentParser) -> None:
    """``margins simulate --format FMT [--jitter-ms X] [--rate CHANNEL=HZ ...]``."""
    g = s.add_argument_group("other file formats (the round trip of margins import)")
    g.add_argument("--format", choices=FORMAT_CHOICES, default="parquet",
                   help="parquet: the contract's logs (default); csv, mat (MATLAB v5), mat73 (MATLAB v7.3), h5, mf4: "
                        "each flight as a data unit's file flight_<NNN>.<ext> with other channel names and units and a "
                        "time base of its own, its flight_<NNN>.map.toml beside it for margins import")
    g.add_argument("--jitter-ms", type=float, default=0.0, metavar="X",
                   help="with --format: each time stamp off its frame by up to X ms (uniformly; default 0)")
    g.add_argument("--rate", action="append", default=None, metavar="CHANNEL=HZ",
                   help="with --format: the contract channel CHANNEL recorded at HZ (band-limited from the log), e.g. "
                        "q_dps=200 (repeat for several)")


def export_style(args):
    """The :class:`~pipeline.convert.export.Style` of ``--jitter-ms`` and ``--rate`` (None: ``--format parquet``)."""
    from .export import Style

    if args.format == "parquet":
        if args.jitter_ms or args.rate:
            raise UsageError("--jitter-ms and --rate go with --format csv|mat|mat73|h5|mf4")
        return None
    if not 0.0 <= args.jitter_ms < 5.0:
        raise UsageError(f"--jitter-ms must be in [0, 5) ms, got {args.jitter_ms:g}")
    rates = {}
    for item in args.rate or []:
        ch, _, hz = item.partition("=")
        try:
            rate = float(hz)
        except ValueError:
            rate = float("nan")
        if ch not in CHANNELS[1:] or not 1.0 <= rate <= 10000.0:
            raise UsageError(f"--rate {item!r}: expected CHANNEL=HZ, CHANNEL one of {', '.join(CHANNELS[1:])}, HZ "
                             "in 1..10000")
        rates[ch] = rate
    return Style(jitter_s=args.jitter_ms * 1e-3, rates=rates, seed=args.seed)


def import_command(args, *, say) -> int:
    """``margins import``: the exit code; the summary said by ``say`` (which prints unless --quiet)."""
    from ..io.outdir import check_output_dir
    from .importer import import_flight

    check_output_dir(args.out)
    imp = import_flight(args.src, args.map, args.out, flight=args.flight, aircraft=args.aircraft,
                        aircraft_dir=args.aircraft_dir)
    for line in imp.lines:
        say(line)
    for w in imp.warnings:
        log.warning("%s", w)
    say(f"-> {imp.log} (summary: {imp.summary_path})")
    return EXIT_OK


__all__ = ["FORMAT_CHOICES", "IMPORT_TEXT", "HELP_UNITS", "HELP_LOWPASS", "HELP_STOPBAND_DB", "HELP_GAP",
           "import_text", "add_import_parser", "add_format_options", "export_style", "import_command"]

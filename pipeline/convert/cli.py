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
                    "MATLAB v7.3 and MDF need pip install 'stability-margins[import]'.", **kw)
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


__all__ = ["FORMAT_CHOICES", "add_import_parser", "add_format_options", "export_style", 
           "import_command"]

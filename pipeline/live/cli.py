"""The command line of the live mode: ``margins watch`` and ``margins simulate --live``."""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from ..record import flight_number

log = logging.getLogger("pipeline.cli")


def add_watch_parser(sub, kw: dict) -> None:
    """``margins watch --stream SOURCE [--aircraft-dir DIR] [--out DIR] [--config FILE]``."""
    w = sub.add_parser("watch", help="margins on the console as the telemetry of a flight arrives",
                       description="Read flight-test telemetry as it arrives (an Arrow IPC stream of the flight-log "
                                   "contract, from standard input or a file a recorder appends to), print one line "
                                   "per 3-2-1-1 as soon as its settling time has passed (segment, flight condition, "
                                   "margins, verdict and why), record every batch to OUT/flight_<NNN>.parquet and, at "
                                   "the end of the stream, write OUT/flight_<NNN>/ as `margins run` would.", **kw)
    w.add_argument("--stream", required=True, metavar="SOURCE",
                   help="'-' (standard input) or a file followed as it grows until the stream's end-of-stream marker")
    w.add_argument("--out", type=Path, default=Path("reports"), metavar="DIR",
                   help="output directory: the recorded log and flight_<NNN>/ (default: reports/)")
    w.add_argument("--aircraft-dir", type=Path, default=None, metavar="DIR",
                   help="aircraft definitions <name>.toml (default: the packaged aircraft)")
    w.add_argument("--config", type=Path, default=None, metavar="FILE",
                   help="run settings TOML (default: the packaged configs/methods.toml)")
    w.add_argument("--no-report", action="store_true", help="at the end, write margins.csv and results.json only")
    w.add_argument("--no-page", action="store_true",
                   help="do not keep OUT/live.html (the self-refreshing page of the test points so far)")
    w.add_argument("--idle-timeout", type=float, default=None, metavar="S",
                   help="with a file SOURCE: stop waiting after S seconds without new data (default: wait for the "
                        "end-of-stream marker)")


def add_live_options(s: argparse.ArgumentParser) -> None:
    """``margins simulate --live --flight N [--speed X] [--stream FILE]``."""
    g = s.add_argument_group("live telemetry (margins watch)")
    g.add_argument("--live", action="store_true",
                   help="play one simulated flight as a telemetry stream instead of writing log files")
    g.add_argument("--flight", type=flight_number, default=None, metavar="N", help="with --live: the campaign's flight N")
    g.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="with --live: X times real time (default 1; 0: as fast as the reader takes it)")
    g.add_argument("--stream", default="-", metavar="FILE",
                   help="with --live: write the stream to FILE (default '-': standard output)")


def watch_command(args, settings, settings_file) -> int:
    from ..errors import EXIT_FAILED, EXIT_OK
    from ..threads import single_blas_thread
    from .stream import open_source
    from .watch import watch

    fh = open_source(args.stream, idle_timeout_s=args.idle_timeout)
    say = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    with single_blas_thread():
        r = watch(fh, name=args.stream, out=args.out, settings=settings, aircraft_dir=args.aircraft_dir,
                  settings_file=settings_file, report=not args.no_report, say=say, page=not args.no_page)
    if r.error:
        print(f"margins watch: {r.error}", file=sys.stderr)
        return EXIT_FAILED
    if r.outcome is not None and not args.quiet:
        from ..console import flight_verdict_lines

        print(r.outcome.log_row(), flush=True)
        page = f"; live page: {Path(args.out) / 'live.html'}" if not args.no_page else ""
        print(f"recorded log: {r.log_path}{page}", flush=True)
        where = r.outcome.out_dir / ("margins.csv" if args.no_report else "report.html")
        for line in flight_verdict_lines(r.outcome.results, where=where):  # the batch run's verdict, as `run`'s
            print(line, flush=True)
    bad = r.refused or any(v.verdict is None for v in r.verdicts) or (r.outcome is not None and r.outcome.n_failed)
    return EXIT_FAILED if bad else EXIT_OK


def simulate_live(args, *, say=print) -> int:
    """``margins simulate --live``: flight N as an Arrow IPC stream on stdout or into ``--stream FILE``; the last
    line says what was written (``say``, on stdout, for a file; on stderr for a stream on stdout)."""
    from ..errors import EXIT_OK, UsageError
    from ..io.aircraft_file import load_aircraft
    from ..resources import default_aircraft_dir, default_campaign_path
    from ..sim import load_campaign
    from ..sim.config import sim_config_from
    from ..sim.flight import simulate_flight
    from ..threads import single_blas_thread
    from .stream import write_stream

    if args.flight is None:
        raise UsageError("--live needs --flight N")
    camp = load_campaign(args.campaign or default_campaign_path())
    ac = load_aircraft(camp["aircraft"], args.aircraft_dir or default_aircraft_dir())
    if not any(int(s["flight"]) == args.flight for s in camp["segment"]):
        have = sorted({int(s["flight"]) for s in camp["segment"]})
        raise UsageError(f"the campaign has no flight {args.flight} (its flights are {', '.join(map(str, have))})")
    with single_blas_thread():
        df, _ = simulate_flight(ac, args.flight, camp["segment"], config=sim_config_from(camp.get("simulator", {})),
                                seed=args.seed)
    sink = sys.stdout.buffer if args.stream == "-" else open(args.stream, "wb")
    try:
        write_stream(df, sink, flight=args.flight, aircraft=ac.name, sample_rate_hz=ac.sample_rate_hz,
                     speed=args.speed or None)
    except BrokenPipeError:
        return EXIT_OK
    finally:
        if sink is not sys.stdout.buffer:
            sink.close()
    what = f"flight {args.flight}: {len(df)} samples ({df['time_s'].iloc[-1] - df['time_s'].iloc[0]:.1f} s) streamed"
    if args.stream == "-":
        logging.getLogger(__name__).info("%s to standard output", what)
    else:
        say(f"{args.stream} ({what})")
    return EXIT_OK


__all__ = ["add_watch_parser", "add_live_options", "watch_command", "simulate_live"]

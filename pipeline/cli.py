"""Command line: ``margins`` (also ``python -m pipeline``); documented in ``docs/cli.md``.

Every command takes ``--version``, ``--quiet``, ``--verbose`` and ``--debug``.
Errors are one message naming the file (and key, channel, time), never a
traceback, unless ``--debug`` (or ``MARGINS_DEBUG=1``) asks for one.  Exit codes
follow the one rule of :mod:`pipeline.errors`.
"""
from __future__ import annotations

import argparse
import logging
import sys
import traceback
from pathlib import Path

from .errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, MarginsError, UsageError, debug_enabled, exit_code
from .record import flight_log_path, flight_number
from .version import __version__


log = logging.getLogger("pipeline")

EXIT_TEXT = """exit codes:
  0  everything was produced
  1  something failed and the rest was produced: a flight log that breaks the contract, a segment,
     the report (e.g. no PDF without Pango), an output, an internal error
  2  usage or configuration error: the command line, the settings file, the aircraft file or the
     segment overrides ('campaign': only its own command line or settings file, before any flight
     runs; a flight that fails for any reason is recorded and gives 1, also on a later campaign that
     does not run it again because nothing changed)
A verdict is a result, not a failure: 'run' and 'campaign' end with the test points not cleared and a
line 'CLEARED | NOT CLEARED | INCONCLUSIVE: k of n test points cleared, ... -> report.html (index.html)'
whatever the exit code (not with --quiet); a NOT CLEARED verdict alone exits 0.

Configuration is never read from the current directory unless named: without --config the packaged
settings (the paper's) are used, without --aircraft-dir the packaged aircraft, and segment overrides
only from --overrides-dir or the settings' [run] overrides_dir.  --debug (or MARGINS_DEBUG=1) shows
the traceback of an internal error instead of a one-line message."""


def _common(default) -> argparse.ArgumentParser:
    # the sub-commands' copies default to SUPPRESS, so that `margins -q run` keeps the -q
    c = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    g = c.add_argument_group("output and diagnostics")
    g.add_argument("-q", "--quiet", action="store_true", default=default, help="print errors only")
    g.add_argument("-v", "--verbose", action="store_true", default=default,
                   help="also print the details of every stage")
    g.add_argument("--debug", action="store_true", default=default,
                   help="show the traceback of an internal error instead of a one-line message (or MARGINS_DEBUG=1)")
    g.add_argument("--version", action="version", version=f"%(prog)s (stability-margins) {__version__}",
                   help="print the software version and exit")
    return c


def _inputs(p: argparse.ArgumentParser, *, out: str = "reports",
            out_help: str = "output directory; each flight writes OUT/flight_<NNN>/", report: bool = True) -> None:
    """The options every command that runs flights takes (``report``: also ``--no-report``)."""
    p.add_argument("--data", type=Path, default=Path("data"), metavar="DIR",
                   help="directory of flight logs flight_<NNN>.parquet (default: data/)")
    p.add_argument("--out", type=Path, default=Path(out), metavar="DIR", help=f"{out_help} (default: {out}/)")
    p.add_argument("--aircraft-dir", type=Path, default=None, metavar="DIR",
                   help="aircraft definitions <name>.toml (default: the packaged aircraft)")
    p.add_argument("--config", type=Path, default=None, metavar="FILE",
                   help="run settings TOML (default: the packaged configs/methods.toml, the paper's settings)")
    p.add_argument("--overrides-dir", type=Path, default=None, metavar="DIR",
                   help="manual segment overrides flight_<NNN>.toml (default: the settings' [run] overrides_dir; "
                        "unset: none)")
    if report:
        p.add_argument("--no-report", action="store_true",
                       help="write margins.csv and results.json only (no HTML, PDF or figures)")


def parser() -> argparse.ArgumentParser:
    """The ``margins`` argument parser (abbreviated options refused)."""
    p = argparse.ArgumentParser(
        prog="margins", allow_abbrev=False, parents=[_common(False)], epilog=EXIT_TEXT,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Stability margins of an unstable fly-by-wire aircraft from piloted 3-2-1-1 inputs "
                    "(Methods I–IV: I–III of Patel, Deodhare & Chetty, AIAA 2002-5820, and IV, this tool's noise-weighted "
                    "estimator, the headline).")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    kw = dict(parents=[_common(argparse.SUPPRESS)], allow_abbrev=False, epilog=EXIT_TEXT, formatter_class=argparse.RawDescriptionHelpFormatter)
    s = sub.add_parser("simulate", help="write the default synthetic campaign (flight logs + truth sidecars)",
                       description="Simulate a flight-test campaign (default: the paper's Table 1, flights 6, 7, 8 "
                                   "and 10) into flight logs and truth sidecars.", **kw)
    s.add_argument("--out", type=Path, default=Path("data"), metavar="DIR", help="output directory (default: data/)")
    s.add_argument("--seed", type=int, default=0, help="random seed (default: 0); the same seed gives identical files")
    s.add_argument("--campaign", type=Path, default=None, metavar="FILE",
                   help="campaign definition TOML (default: the packaged configs/campaign/default.toml); with "
                        "--n-flights, the base whose test points, durations and [simulator] table are used")
    s.add_argument("--aircraft-dir", type=Path, default=None, metavar="DIR",
                   help="aircraft definitions (default: the packaged aircraft)")
    s.add_argument("--n-flights", type=int, default=None, metavar="N",
                   help="instead of the campaign file's flights, generate N flights numbered 1..N, each with "
                        "test points drawn from the seed inside the envelope of the campaign file's points")
    s.add_argument("--segments-per-flight", default=None, metavar="N|MIN:MAX",
                   help="with --n-flights: test points per flight, drawn uniformly in MIN:MAX or exactly N "
                        "(default: 3:8; e.g. 79 for one ~2-hour flight)")
    s.add_argument("--write-campaign", type=Path, default=None, metavar="FILE",
                   help="with --n-flights: write the generated campaign as a campaign TOML FILE and stop (no logs); "
                        "'--campaign FILE' with the same --seed then writes the same logs")
    from .convert.cli import add_format_options, add_import_parser
    from .evidence.cli import add_evidence_parsers
    from .jsbsim.cli import add_aircraft_parser, add_engine_options
    from .live.cli import add_live_options, add_watch_parser
    from .plan.cli import add_plan_parser

    add_live_options(s)
    add_engine_options(s)
    add_format_options(s)
    add_aircraft_parser(sub, kw)
    r = sub.add_parser("run", help="one flight: segments, quality, Methods I–IV, margins, replay, report",
                       description="Process one flight log: label the 3-2-1-1 segments, grade the inputs, run "
                                   "Methods I–IV on the flight data and on a replay, and write margins.csv, "
                                   "results.json and the HTML/PDF report into OUT/flight_<NNN>/ (and the stamp "
                                   "'margins campaign' reads). Ends with each test point not cleared and the "
                                   "flight's verdict, with the report's path.", **kw)
    r.add_argument("--flight", type=flight_number, required=True, metavar="N", help="flight number N (reads flight_<NNN>.parquet)")
    _inputs(r)
    _campaign_parser(sub, kw)
    add_evidence_parsers(sub, kw, inputs=_inputs)
    add_watch_parser(sub, kw)
    add_plan_parser(sub, kw)
    add_import_parser(sub, kw)
    return p


def _campaign_parser(sub, kw: dict) -> None:
    """``margins campaign``."""
    c = sub.add_parser("campaign", help="every flight in DIR, incrementally",
                       description="Process every flight_<NNN>.parquet of DIR whose results are out of date (its "
                                   "log, aircraft file, settings, segment overrides or the software changed; a "
                                   "'margins run' of a flight leaves the same stamp); a flight that fails is "
                                   "recorded and the others go on, and it is run again only when its inputs or the "
                                   "software change (or with --retry-failed). Ends with the campaign's verdict and "
                                   "the path of the overview (OUT/index.html).", **kw)
    _inputs(c)
    c.add_argument("--workers", type=int, default=None, metavar="N",
                   help="flights run in parallel, one BLAS thread each (default: the number of cores)")
    c.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local processes, or the same per-flight tasks on dask.distributed (default: local)")
    c.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="dask scheduler address, e.g. tcp://head:8786 (with --executor dask; default: a "
                        "LocalCluster of --workers processes); DIR and OUT must be on storage every worker reaches")
    c.add_argument("--force", action="store_true", help="recompute every flight, changed or not")
    c.add_argument("--retry-failed", action="store_true",
                   help="also run again the flights that failed (or had a failed segment) from unchanged inputs "
                        "(default: such a flight is run again only when its inputs or the software change)")


class _Format(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        msg = record.getMessage()
        return msg if record.levelno < logging.WARNING else f"{record.levelname.lower()}: {msg}"


def _logging(args) -> None:
    level = logging.ERROR if args.quiet else (logging.DEBUG if args.verbose else logging.INFO)
    log.handlers[:] = []
    h = logging.StreamHandler(sys.stderr)
    h.setFormatter(_Format())
    log.addHandler(h)
    log.setLevel(level)
    log.propagate = False


def _say(args, text: str) -> None:
    if not args.quiet:
        print(text, flush=True)


def _simulate(args) -> int:
    if args.format != "parquet" and (args.live or args.engine != "builtin"):
        raise UsageError("--format goes with the builtin engine's campaign files (not --live, not --engine jsbsim)")
    if args.engine == "jsbsim":
        from .jsbsim.cli import simulate_jsbsim

        return simulate_jsbsim(args, say=lambda t: _say(args, t))
    if args.jsbsim_model is not None or args.cg_shift_in is not None or args.jsbsim_root is not None:
        raise UsageError("--jsbsim-model, --cg-shift-in and --jsbsim-root go with --engine jsbsim")
    if args.live:
        from .live.cli import simulate_live

        return simulate_live(args, say=lambda t: _say(args, t))
    if args.flight is not None:
        raise UsageError("--flight, --speed and --stream go with --live")
    from .sim.cli import simulate_command

    return simulate_command(args, say=lambda t: _say(args, t))


def _settings(args):
    from .settings import load_settings, settings_source, with_overrides_dir

    src = settings_source(args.config)
    s = with_overrides_dir(load_settings(src), args.overrides_dir)
    od = s.run.overrides_dir
    log.info("settings: %s", src)
    log.info("aircraft: %s", args.aircraft_dir or "the packaged aircraft")
    log.info("segment overrides: %s", od if od is not None else "none (no --overrides-dir, no [run] overrides_dir)")
    return s, src


def _missing_log(args) -> UsageError:
    """``--flight N`` with no such log: the error lists the flights ``--data`` has."""
    from .batch.campaign import flights_in

    path = flight_log_path(args.data, args.flight)
    have = flights_in(args.data) if Path(args.data).is_dir() else []
    which = (f"the flights in {args.data} are {', '.join(map(str, have))}" if have else
             f"{args.data} has no flight log flight_<NNN>.parquet" if Path(args.data).is_dir() else
             f"{args.data} is not a directory")
    return UsageError(f"{path}: no such flight log ({which})", file=path)


def _run(args) -> int:
    from .run import run_command

    if not flight_log_path(args.data, args.flight).is_file():
        raise _missing_log(args)
    settings, src = _settings(args)
    return run_command(args, settings=settings, settings_file=src, say=lambda t: _say(args, t))


def _watch(args) -> int:
    from .live.cli import watch_command

    settings, src = _settings(argparse.Namespace(config=args.config, overrides_dir=None,
                                                 aircraft_dir=args.aircraft_dir))
    return watch_command(args, settings, src)


def _campaign(args) -> int:
    from .batch.campaign import run_campaign
    from .batch.executors import default_workers

    settings, src = _settings(args)  # a bad settings file is a usage error, before any flight runs
    if args.workers is None:
        args.workers = default_workers()
    if args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.scheduler and args.executor != "dask":
        raise UsageError("--scheduler needs --executor dask")
    if args.scheduler:
        log.info("executor: the Dask cluster at %s (its own workers)", args.scheduler)
    else:
        log.info("workers: %d (%s)", args.workers, "a Dask LocalCluster" if args.executor == "dask" else "local processes")
    return run_campaign(args.data, args.out, aircraft_dir=args.aircraft_dir, settings=settings, settings_file=src,
                        workers=args.workers, executor=args.executor, scheduler=args.scheduler,
                        report=not args.no_report, debug=args.debug, quiet=args.quiet, force=args.force,
                        retry_failed=args.retry_failed)


def _evidence(args) -> int:
    from .batch.campaign import flights_in
    from .evidence.pack import build_pack

    if not args.all and not flight_log_path(args.data, args.flight).is_file():
        raise _missing_log(args)
    _settings(args)  # a bad settings file or signing key is a usage error, before any flight runs
    if args.sign is not None:
        from .evidence.signing import load_private_key

        load_private_key(args.sign)
    flights = flights_in(args.data) if args.all else [args.flight]
    if args.all and not flights:
        raise UsageError(f"{args.data}: no flight logs flight_<NNN>.parquet", file=args.data)
    code = EXIT_OK
    for n in flights:
        try:
            pk = build_pack(n, data_dir=args.data, out_dir=args.out, aircraft_dir=args.aircraft_dir,
                            config=args.config, overrides_dir=args.overrides_dir, no_inputs=args.no_inputs,
                            sign_key=args.sign, debug=args.debug)
        except MarginsError as exc:
            if not args.all:
                raise
            print(f"margins evidence: flight {n}: {exc}", file=sys.stderr)
            code = EXIT_FAILED
            continue
        log.info("%s", pk.outcome.log_row().split(" -> ")[0] + f" -> {pk.path}"
                 + (f" (signed, key {pk.signed_by})" if pk.signed_by else ""))
        if pk.outcome.n_failed:
            log.error("flight %d: %d segment(s) failed (the pack records them)", n, pk.outcome.n_failed)
            code = EXIT_FAILED
        print(f"{pk.sha256}  {pk.path}", flush=True)
    return code


def _verify(args) -> int:
    from .evidence.verify import Limits, verify_pack

    if not (args.max_member_mib > 0 and args.max_total_mib > 0):
        raise UsageError("--max-member-mib and --max-total-mib must be positive")
    res = verify_pack(args.pack, pubkey=args.pubkey, data=args.data, rerun=not args.no_rerun,
                      limits=Limits(member_mib=args.max_member_mib, total_mib=args.max_total_mib))
    for line in res.lines():
        if not args.quiet or line.startswith("FAILED") or line.endswith("VERIFIED."):
            print(line, flush=True)
    return EXIT_OK if res.ok else EXIT_FAILED


def _keygen(args) -> int:
    from .evidence.signing import keygen

    key, pub, fp = keygen(args.out)
    _say(args, f"private key: {key} (mode 0600: keep it secret, never in a pack or a repository)")
    _say(args, f"public key:  {pub} (give it to whoever verifies: margins verify PACK --pubkey {pub})")
    _say(args, f"fingerprint: {fp}")
    return EXIT_OK


def _plan(args) -> int:
    from .plan.cli import plan_command

    def render(out, plan):  # the cards are drawn on the report's floor (imported only to draw them)
        from .report.plan import write_plan_cards

        return write_plan_cards(out, plan)
    return plan_command(args, say=lambda t: _say(args, t), render=render)


def _import(args) -> int:
    from .convert.cli import import_command

    return import_command(args, say=lambda t: _say(args, t))


def _aircraft(args) -> int:
    from .jsbsim.cli import aircraft_command

    return aircraft_command(args, say=lambda t: _say(args, t))


def main(argv: list[str] | None = None) -> int:
    """Run the command line; the exit code."""
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:  # argparse: 0 for --help / --version, 2 for usage errors
        return int(exc.code or 0)
    args.debug = debug_enabled(args.debug)
    _logging(args)
    try:
        return {"simulate": _simulate, "run": _run, "campaign": _campaign, "evidence": _evidence, "verify": _verify,
                "keygen": _keygen, "watch": _watch, "aircraft": _aircraft, "plan": _plan,
                "import": _import}[args.command](args)
    except MarginsError as exc:
        print(f"margins {args.command}: {exc}", file=sys.stderr)
        return exit_code(exc)
    except KeyboardInterrupt:
        print(f"margins {args.command}: interrupted", file=sys.stderr)
        return EXIT_FAILED
    except Exception as exc:  # a bug: one line, or the traceback with --debug
        if args.debug:
            traceback.print_exc()
        else:
            print(f"margins {args.command}: internal error: {type(exc).__name__}: {exc} "
                  "(run with --debug for the traceback)", file=sys.stderr)
        return EXIT_FAILED


__all__ = ["main", "parser", "EXIT_OK", "EXIT_FAILED", "EXIT_USAGE"]


if __name__ == "__main__":
    sys.exit(main())

"""Command line: ``margins`` (also ``python -m pipeline``), DESIGN.md §5.

Exit codes: 0 success; 1 some flight or segment failed (the rest was still
produced); 2 usage or configuration error.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

EXIT_OK, EXIT_PARTIAL, EXIT_USAGE = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="margins", description="Stability margins from piloted 3-2-1-1 inputs "
                                "(Methods I-III of Patel, Deodhare & Chetty, AIAA 2002-5820).")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="write the default synthetic campaign (flight logs + truth sidecars)")
    s.add_argument("--out", type=Path, default=Path("data"), help="output directory (default: data/)")
    s.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    s.add_argument("--campaign", type=Path, default=Path("configs/campaign/default.toml"),
                   help="campaign definition (default: configs/campaign/default.toml)")
    s.add_argument("--aircraft-dir", type=Path, default=Path("configs/aircraft"))
    r = sub.add_parser("run", help="one flight: segments, quality, Methods I-III, margins, replay, report")
    r.add_argument("--flight", type=int, required=True, help="flight number N (reads flight_<NNN>.parquet)")
    r.add_argument("--data", type=Path, default=Path("data"), help="directory of flight logs (default: data/)")
    r.add_argument("--out", type=Path, default=Path("reports"), help="output directory (default: reports/)")
    r.add_argument("--aircraft-dir", type=Path, default=Path("configs/aircraft"),
                   help="aircraft definitions (default: configs/aircraft/)")
    r.add_argument("--no-report", action="store_true", help="write margins.csv and results.json only")
    r.add_argument("--config", type=Path, default=None,
                   help="run settings TOML (default: configs/methods.toml if present, else the paper's)")
    c = sub.add_parser("campaign", help="every flight in DIR, incrementally")
    c.add_argument("--data", type=Path, default=Path("data"))
    c.add_argument("--out", type=Path, default=Path("reports"))
    c.add_argument("--aircraft-dir", type=Path, default=Path("configs/aircraft"))
    c.add_argument("--workers", type=int, default=1, help="parallel flights (local executor)")
    c.add_argument("--executor", choices=("local", "dask"), default="local")
    c.add_argument("--scheduler", default=None, help="dask scheduler address (with --executor dask)")
    c.add_argument("--no-report", action="store_true")
    c.add_argument("--config", type=Path, default=None, help="run settings TOML (as for run)")
    return p


def _run_one(flight: int, data: Path, out: Path, aircraft_dir: Path, report: bool,
             config_path: Path | None = None) -> tuple[int, str, int]:
    from .model.aircraft import AircraftConfigError
    from .settings import load_run_config
    from .io.flightlog import FlightLogError
    from .report.pdf import ReportError
    from .run import run_flight
    from .estimate.segments import SegmentOverrideError

    try:
        o = run_flight(flight, data_dir=data, out_dir=out, aircraft_dir=aircraft_dir, report=report,
                       config=load_run_config(config_path))
    except (FlightLogError, AircraftConfigError, SegmentOverrideError, ReportError) as exc:
        return flight, f"flight {flight:3d}: FAILED: {exc}", EXIT_PARTIAL
    except Exception as exc:  # noqa: BLE001 - one flight's bug must not stop a nightly campaign
        if os.environ.get("MARGINS_DEBUG"):
            raise
        return flight, f"flight {flight:3d}: FAILED: internal error {type(exc).__name__}: {exc}", EXIT_PARTIAL
    return flight, o.log_row(), EXIT_PARTIAL if o.n_failed else EXIT_OK


def main(argv: list[str] | None = None) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # argparse: 0 for --help, 2 for usage errors
        return int(exc.code or 0)
    if args.command == "simulate":
        from .model.aircraft import AircraftConfigError
        from .sim import write_campaign

        try:
            paths = write_campaign(args.out, seed=args.seed, campaign_path=args.campaign,
                                   aircraft_dir=args.aircraft_dir)
        except (AircraftConfigError, FileNotFoundError, ValueError) as exc:
            print(f"margins simulate: {exc}", file=sys.stderr)
            return EXIT_USAGE
        for p in paths:
            print(p)
        return EXIT_OK
    if args.command == "run":
        path = args.data / f"flight_{args.flight:03d}.parquet"
        if not path.is_file():
            print(f"margins run: {path}: no such flight log", file=sys.stderr)
            return EXIT_USAGE
        from .model.aircraft import AircraftConfigError
        from .settings import RunConfigError, load_run_config
        from .io.flightlog import FlightLogError
        from .report.pdf import ReportError
        from .run import run_flight
        from .estimate.segments import SegmentOverrideError

        try:
            config = load_run_config(args.config)
            o = run_flight(args.flight, data_dir=args.data, out_dir=args.out, aircraft_dir=args.aircraft_dir,
                           report=not args.no_report, config=config)
        except (AircraftConfigError, SegmentOverrideError, RunConfigError) as exc:
            print(f"margins run: {exc}", file=sys.stderr)
            return EXIT_USAGE
        except (FlightLogError, ReportError) as exc:
            print(f"margins run: {exc}", file=sys.stderr)
            return EXIT_PARTIAL
        except Exception as exc:  # noqa: BLE001 - a message, not a traceback (MARGINS_DEBUG=1 for one)
            if os.environ.get("MARGINS_DEBUG"):
                raise
            print(f"margins run: flight {args.flight}: internal error {type(exc).__name__}: {exc}", file=sys.stderr)
            return EXIT_PARTIAL
        print(o.log_row())
        for w in o.warnings:
            print(f"  warning: {w}", file=sys.stderr)
        for s in o.segments:
            if s.failed:
                print(f"  {s.segment.name}: {s.failed}", file=sys.stderr)
        return EXIT_PARTIAL if o.n_failed else EXIT_OK
    if args.command == "campaign":
        from .batch.campaign import run_campaign

        from .settings import RunConfigError, load_run_config

        try:
            load_run_config(args.config)  # a bad settings file is a usage error, before any flight runs
        except RunConfigError as exc:
            print(f"margins campaign: {exc}", file=sys.stderr)
            return EXIT_USAGE
        return run_campaign(args.data, args.out, aircraft_dir=args.aircraft_dir, workers=args.workers,
                            executor=args.executor, scheduler=args.scheduler, report=not args.no_report,
                            config_path=args.config)
    return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())

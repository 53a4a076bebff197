"""``margins plan``: a test card per test point, printed, and ``OUT/plan.csv`` (and the HTML and PDF cards).

The command reads the settings, the aircraft file, the points file and, with ``--noise-from``, the noise an
earlier campaign measured; every fault of these is a :class:`~pipeline.errors.UsageError` or a configuration
error (exit 2) before anything is written.  The cards are rendered by the caller's ``render`` (the report's
floor, :mod:`pipeline.report.plan`): this package computes, it draws nothing.  Building the parser imports no
numerics (``margins --help`` stays light: ``tests/test_imports.py``); the command imports them when it runs.
"""
from __future__ import annotations

from pathlib import Path

def add_plan_parser(sub, kw: dict) -> None:
    """``margins plan`` on the command line's sub-parsers (``kw``: the common options, as every command's)."""
    p = sub.add_parser("plan", help="test cards: the 3-2-1-1 to fly per test point and how precisely it will "
                                    "measure the margins",
                       description="For each test point of FILE (columns mach, alt_ft, gear_down; optional "
                                   "pulse_width_s, amplitude), predict the design table's margins, recommend the "
                                   "3-2-1-1's pulse width and stick amplitude (capped by a load-factor increment) "
                                   "and predict the 95 %% half-width of each margin after 1, 2 and 3 manoeuvres "
                                   "fused (the Cramér-Rao bound of Method IV with its prior, docs/plan.md). Prints "
                                   "one card per point and writes OUT/plan.csv, OUT/plan.html and OUT/plan.pdf.",
                       **kw)
    p.add_argument("--aircraft-dir", type=Path, default=None, metavar="DIR",
                   help="aircraft definitions <name>.toml (default: the packaged aircraft)")
    p.add_argument("--aircraft", required=True, metavar="NAME", help="the aircraft: DIR/NAME.toml")
    p.add_argument("--points", type=Path, required=True, metavar="FILE",
                   help="CSV of test points: mach, alt_ft, gear_down[, pulse_width_s, amplitude]")
    p.add_argument("--noise-from", type=Path, default=None, metavar="RESULTS_DIR",
                   help="earlier 'margins run'/'campaign' output whose Method IV residual spectra give the noise "
                        "model (RESULTS_DIR/noise.json, else flight_*/results.json; default: the documented "
                        "default noise)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="where plan.csv and the cards go")
    p.add_argument("--config", type=Path, default=None, metavar="FILE",
                   help="run settings TOML (default: the packaged settings): Method IV's, [requirement], [plan]")
    p.add_argument("--no-report", action="store_true", help="write plan.csv only (no HTML or PDF cards)")


def _noise(args, aircraft, settings, pt, measured):
    from .noise import default_noise, noise_from_results

    if measured is None:
        return default_noise(aircraft, mach=pt.mach, alt_ft=pt.alt_ft, gear_down=pt.gear_down)
    return noise_from_results(args.noise_from, aircraft=aircraft, mach=pt.mach, alt_ft=pt.alt_ft,
                              gear_down=pt.gear_down, mach_tol=settings.plan.noise_mach_tol,
                              alt_tol_ft=settings.plan.noise_alt_tol_ft, measured=measured)


def _aircraft(args):
    from ..errors import UsageError
    from ..io.aircraft_file import aircraft_path, load_aircraft

    try:
        aircraft_path(args.aircraft, args.aircraft_dir, name_only=True)
    except ValueError as exc:
        raise UsageError(f"--aircraft {args.aircraft!r}: {exc}") from None
    return load_aircraft(args.aircraft, args.aircraft_dir)


def plan_command(args, *, say, render=None) -> int:
    """``margins plan``: every card printed, ``OUT/plan.csv`` written, then ``render(out, plan)`` (the HTML and PDF
    cards; the paths it wrote) unless ``--no-report``; the exit code."""
    from ..errors import EXIT_OK
    from ..io.atomic import atomic_write
    from ..io.outdir import check_output_dir
    from ..settings import load_settings, settings_source
    from .card import Plan, plan_card
    from .noise import read_measured_noise
    from .points import read_points
    from .table import card_lines, plan_csv

    src = settings_source(args.config)
    settings = load_settings(src)
    aircraft = _aircraft(args)
    points = read_points(args.points)
    measured = read_measured_noise(args.noise_from) if args.noise_from is not None else None
    check_output_dir(args.out)
    if aircraft.dnz_max_g is not None:
        dnz, dsrc = aircraft.dnz_max_g, f"the aircraft file's [limits] dnz_max_g ({aircraft.path.name})"
    else:
        dnz, dsrc = settings.plan.dnz_max_g, "the settings' [plan] dnz_max_g"
    cards = []
    for i, pt in enumerate(points, 1):
        card = plan_card(aircraft, pt, _noise(args, aircraft, settings, pt, measured), settings, dnz_max_g=dnz,
                         dnz_source=dsrc)
        for line in card_lines(card, i):
            say(line)
        cards.append(card)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    written = [atomic_write(out / "plan.csv", plan_csv(cards))]
    plan = Plan(tuple(cards), aircraft.path.name, Path(args.points).name,
                src.name if args.config is not None else "the packaged settings",
                str(args.noise_from) if args.noise_from is not None else None, settings)
    if render is not None and not args.no_report:
        written += render(out, plan)
    say(f"plan: {len(cards)} test point{'s' if len(cards) != 1 else ''} -> " + ", ".join(map(str, written)))
    return EXIT_OK


__all__ = ["add_plan_parser", "plan_command"]

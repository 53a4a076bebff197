"""The command line of the JSBSim world: ``margins aircraft from-jsbsim``."""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

log = logging.getLogger("pipeline.cli")


def add_aircraft_parser(sub, kw: dict) -> None:
    """``margins aircraft from-jsbsim MODEL --aircraft-dir DIR --name NAME [--grid ...] [--cg-shift-in X]``."""
    from .grid import GRID

    a = sub.add_parser("aircraft", help="make aircraft definitions (from-jsbsim: from a JSBSim model)",
                       description="Make aircraft definitions.", **kw)
    asub = a.add_subparsers(dest="aircraft_command", required=True, metavar="SUBCOMMAND")
    j = asub.add_parser("from-jsbsim", help="trim and linearise a JSBSim model over a grid into an aircraft file",
                        description="Trim and linearise the JSBSim model MODEL (a model of the jsbsim package, e.g. "
                                    "f16, or a model directory) over a Mach x altitude grid per configuration, fit "
                                    "the paper's seven short-period parameters at each point (the fit residual and "
                                    "whether the model's Nz zeros are complex printed and kept in the file's [jsbsim] "
                                    "table), and write DIR/NAME.toml with this tool's default digital pitch law "
                                    "(docs/aircraft.md).", **kw)
    j.add_argument("model", metavar="MODEL", help="JSBSim model name (in --jsbsim-root or the jsbsim package) or "
                                                  "model directory")
    j.add_argument("--aircraft-dir", type=Path, required=True, metavar="DIR", help="where to write NAME.toml")
    j.add_argument("--name", required=True, metavar="NAME", help="the aircraft's name (the file DIR/NAME.toml)")
    j.add_argument("--cg-shift-in", type=float, default=0.0, metavar="X",
                   help="move the empty-weight CG X inches aft before trimming (relaxed stability; default 0)")
    j.add_argument("--jsbsim-root", type=Path, default=None, metavar="DIR",
                   help="JSBSim root directory (aircraft/, engine/, systems/; default: the jsbsim package's data)")
    default = "; ".join(f"{c}:{','.join(f'{m:g}' for m in g[0])}:{','.join(f'{h:g}' for h in g[1])}"
                        for c, g in GRID.items())
    j.add_argument("--grid", action="append", default=None, metavar="CONFIG:MACHS:ALTS",
                   help="a configuration's grid, e.g. gear_up:0.4,0.5,0.6:5000,10000,15000 (repeat for gear_down, else its default; "
                        f"default: {default})")


def add_engine_options(s: argparse.ArgumentParser) -> None:
    """``margins simulate --engine jsbsim [--jsbsim-model M] [--cg-shift-in X] [--jsbsim-root DIR]``."""
    g = s.add_argument_group("the flight dynamics (--engine jsbsim: JSBSim's nonlinear model)")
    g.add_argument("--engine", choices=("builtin", "jsbsim"), default="builtin",
                   help="builtin: this tool's short-period simulator (default); jsbsim: a JSBSim model flies the "
                        "campaign with the aircraft file's pitch law (default campaign: the packaged "
                        "jsbsim-f16.toml)")
    g.add_argument("--jsbsim-model", default=None, metavar="MODEL",
                   help="with --engine jsbsim: the JSBSim model flown (a model of the jsbsim package or a model "
                        "directory; default f16)")
    g.add_argument("--cg-shift-in", type=float, default=None, metavar="X",
                   help="with --engine jsbsim: the CG of the model flown, inches aft of its own (default 9: "
                        "relaxed stability)")
    g.add_argument("--jsbsim-root", type=Path, default=None, metavar="DIR",
                   help="with --engine jsbsim: a JSBSim root directory (default: the jsbsim package's data)")


def simulate_jsbsim(args, say) -> int:
    """``margins simulate --engine jsbsim``: the campaign flown by JSBSim; the exit code."""
    from ..errors import EXIT_OK, UsageError
    from ..resources import configs_dir, default_aircraft_dir
    from ..threads import single_blas_thread
    from .fly import write_jsbsim_campaign

    if args.n_flights is not None or args.live:
        raise UsageError("--engine jsbsim flies a campaign file: --n-flights and --live go with the builtin engine")
    camp = args.campaign or configs_dir() / "campaign" / "jsbsim-f16.toml"
    model = args.jsbsim_model or "f16"
    cg = 9.0 if args.cg_shift_in is None else args.cg_shift_in
    adir = args.aircraft_dir or default_aircraft_dir()
    log.info("campaign: %s; aircraft: %s; JSBSim model %s, CG %+g in", camp, adir, model, cg)
    with single_blas_thread():
        paths = write_jsbsim_campaign(args.out, seed=args.seed, campaign_path=camp, aircraft_dir=adir,
                                      model=model, cg_shift_in=cg,
                                      jsbsim_root=args.jsbsim_root)
    for p in paths:
        say(str(p))
    return EXIT_OK


def parse_grid(items: list[str] | None) -> dict | None:
    """``--grid`` values as ``{config: (machs, alts)}`` (None: the default grid)."""
    from ..errors import UsageError

    if not items:
        return None
    out = {}
    for item in items:
        parts = item.split(":")
        if len(parts) != 3 or parts[0] not in ("gear_up", "gear_down"):
            raise UsageError(f"--grid {item!r}: expected gear_up|gear_down:MACH,...:ALT_FT,...")
        try:
            machs = tuple(float(v) for v in parts[1].split(","))
            alts = tuple(float(v) for v in parts[2].split(","))
        except ValueError:
            raise UsageError(f"--grid {item!r}: Mach and altitude values must be numbers") from None
        if len(machs) < 2 or len(alts) < 2 or list(machs) != sorted(set(machs)) or list(alts) != sorted(set(alts)):
            raise UsageError(f"--grid {item!r}: at least two increasing Mach and two increasing altitude values")
        out[parts[0]] = (machs, alts)
    if "gear_up" not in out:
        raise UsageError("--grid: a gear_up grid is needed (gear_down: the default grid when not given)")
    from .grid import GRID

    out.setdefault("gear_down", GRID["gear_down"])
    return out


def aircraft_command(args, say=print) -> int:
    """Run ``margins aircraft from-jsbsim``; the exit code."""
    from ..errors import EXIT_OK
    from .aircraft_toml import from_jsbsim

    grid = parse_grid(args.grid)
    path = from_jsbsim(args.model, aircraft_dir=args.aircraft_dir, name=args.name, cg_shift_in=args.cg_shift_in,
                       root=args.jsbsim_root, grid=grid, say=say if not args.quiet else (lambda s: None))
    say(str(path))
    return EXIT_OK


__all__ = ["add_aircraft_parser", "aircraft_command", "parse_grid", "add_engine_options", "simulate_jsbsim"]

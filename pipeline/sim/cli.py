"""``margins simulate``: the command line's side of the simulator (docs/cli.md)."""
from __future__ import annotations

import logging
from pathlib import Path

from ..errors import EXIT_OK, UsageError

log = logging.getLogger("pipeline.cli")


def simulate_command(args, *, say) -> int:
    """``margins simulate`` with the built-in engine, not live: the campaign's logs and truth sidecars (or, with
    ``--write-campaign``, the generated plan), each path said by ``say`` (which prints unless --quiet)."""
    from ..resources import default_aircraft_dir, default_campaign_path
    from . import load_campaign, write_campaign
    from ..threads import single_blas_thread

    camp = args.campaign or default_campaign_path()
    adir = args.aircraft_dir or default_aircraft_dir()
    log.info("campaign: %s; aircraft: %s", camp, adir)
    plan = None
    if args.n_flights is None:
        if args.segments_per_flight is not None or args.write_campaign is not None:
            raise UsageError("--segments-per-flight and --write-campaign need --n-flights")
    else:
        from .plan import (SEGMENTS_PER_FLIGHT, envelope_regions, parse_count_range, plan_campaign, plan_header,
                           write_campaign_file)
        try:
            spf = parse_count_range(args.segments_per_flight) if args.segments_per_flight else SEGMENTS_PER_FLIGHT
        except ValueError as exc:
            raise UsageError(f"--segments-per-flight: {exc}") from None
        if not 1 <= args.n_flights <= 999:
            raise UsageError(f"--n-flights must be 1..999 (flight_<NNN>), got {args.n_flights}")
        plan = plan_campaign(args.n_flights, seed=args.seed, segments_per_flight=spf, base=camp)
        log.info("generated: %d flights, %d test points", args.n_flights, len(plan["segment"]))
        if args.write_campaign is not None:
            head = plan_header(args.n_flights, seed=args.seed, segments_per_flight=spf, base_name=Path(camp).name,
                               regions=envelope_regions(load_campaign(camp)["segment"]))
            say(str(write_campaign_file(args.write_campaign, plan, header=head)))
            return EXIT_OK
    from ..convert.cli import export_style

    style = export_style(args)
    with single_blas_thread():  # tiny matrices: one BLAS thread (pipeline.threads)
        paths = write_campaign(args.out, seed=args.seed, campaign_path=camp, aircraft_dir=adir, campaign=plan,
                               fmt=args.format, style=style)
    for p in paths:
        say(str(p))
    return EXIT_OK


__all__ = ["simulate_command"]

"""``make bench``: accuracy (Monte Carlo against the simulator's truth), speed, and the campaign.

Usage: ``python -m benchmarks [accuracy|estimators|speed|live|campaign|jsbsim|design|plan|advice] [--seeds N] [--workers N]
[--flights N] [--long-segments N] [--trials N] [--cache DIR] [--config FILE]``; without a name (or ``--only NAME``) every benchmark runs.
Prints the tables and writes them to ``benchmarks/results/``.  The campaign
benchmark's flight count may also be set with ``BENCH_CAMPAIGN_FLIGHTS``.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .accuracy import run_accuracy
from .advice import run_advice
from .campaign import run_campaign_bench
from .design import run_design
from .estimators import run_estimators
from .jsbsim import run_jsbsim
from .live import run_live
from .plan import run_plan
from .speed import run_speed

RESULTS = Path(__file__).resolve().parent / "results"
BENCHMARKS = ("accuracy", "estimators", "speed", "live", "campaign", "jsbsim", "design", "plan", "advice")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks")
    p.add_argument("name", nargs="?", choices=BENCHMARKS, default=None, help="run this benchmark only")
    p.add_argument("--seeds", type=int, default=20, help="Monte Carlo noise seeds (default 20)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--only", choices=BENCHMARKS, default=None, help="the same as the positional name")
    p.add_argument("--flights", type=int, default=int(os.environ.get("BENCH_CAMPAIGN_FLIGHTS", "40")),
                   help="campaign: generated flights (default 40, or $BENCH_CAMPAIGN_FLIGHTS)")
    p.add_argument("--long-segments", type=int, default=79,
                   help="campaign: test points of the long flight whose memory is measured (default 79: ~2 h)")
    p.add_argument("--trials", type=int, default=20,
                   help="estimators: fusion trials (one airframe, eight 3-2-1-1s each; default 20)")
    p.add_argument("--cache", default=None,
                   help="estimators, plan: keep the simulated segments in DIR and reuse them on the next run")
    p.add_argument("--config", default=None,
                   help="estimators: a settings file to run the estimators with (a candidate); default: the defaults")
    a = p.parse_args(argv)
    only = a.name or a.only
    RESULTS.mkdir(parents=True, exist_ok=True)
    if only in (None, "speed"):
        print(run_speed(RESULTS))
    if only in (None, "accuracy"):
        print(run_accuracy(RESULTS, seeds=a.seeds, workers=a.workers))
    if only in (None, "estimators"):
        print(run_estimators(RESULTS, seeds=a.seeds, workers=a.workers, trials=a.trials, cache=a.cache,
                             config=a.config))
    if only in (None, "live"):
        print(run_live(RESULTS))
    if only in (None, "jsbsim"):
        print(run_jsbsim(RESULTS, seeds=a.seeds, workers=a.workers))
    if only in (None, "design"):
        print(run_design(RESULTS))
    if only in (None, "plan"):
        print(run_plan(RESULTS, seeds=a.seeds, workers=a.workers, cache=a.cache, sweep_seeds=a.seeds))
    if only in (None, "advice"):
        print(run_advice(RESULTS, seeds=a.seeds, workers=a.workers))
    if only in (None, "campaign"):
        print(run_campaign_bench(RESULTS, flights=a.flights, long_segments=a.long_segments))
    return 0


if __name__ == "__main__":
    sys.exit(main())

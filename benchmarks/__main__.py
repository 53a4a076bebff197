"""``make bench``: accuracy (Monte Carlo against the simulator's truth) and speed.

Usage: ``python -m benchmarks [--seeds N] [--workers N] [--only accuracy|speed]``.
Prints the tables and writes them to ``benchmarks/results/``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .accuracy import run_accuracy
from .speed import run_speed

RESULTS = Path(__file__).resolve().parent / "results"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks")
    p.add_argument("--seeds", type=int, default=20, help="Monte Carlo noise seeds (default 20)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--only", choices=("accuracy", "speed"), default=None)
    a = p.parse_args(argv)
    RESULTS.mkdir(parents=True, exist_ok=True)
    if a.only in (None, "speed"):
        print(run_speed(RESULTS))
    if a.only in (None, "accuracy"):
        print(run_accuracy(RESULTS, seeds=a.seeds, workers=a.workers))
    return 0


if __name__ == "__main__":
    sys.exit(main())

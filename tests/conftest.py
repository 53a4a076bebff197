"""Shared fixtures: the default synthetic campaign and its flights run without their reports, each made once
per test run for all the xdist workers (``run_once.once``); the hypothesis profile (reproducible: derandomized,
no example database, bounded examples, no deadline)."""
import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings
from threadpoolctl import threadpool_limits

from pipeline.batch.executors import BLAS_ENV

from run_once import once

# One BLAS thread in the tests and the processes they start, as `margins run` and the campaign's workers pin it
# (pipeline/threads.py): the numerical work is on tiny matrices, where OpenBLAS's pool only spins; on this
# 2-core machine with both pytest-xdist workers busy it cost up to 1.7x the CPU time of one thread.
# The variables reach the libraries not yet loaded and the child processes; threadpoolctl the ones loaded.
for _k in BLAS_ENV:
    os.environ[_k] = "1"
import scipy.linalg  # noqa: E402,F401 - numpy's and scipy's OpenBLAS loaded, so that both are limited
threadpool_limits(limits=1)

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))  # the benchmarks package, beside tests/: the browser, the design check

settings.register_profile("repro", derandomize=True, database=None, max_examples=25, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.load_profile("repro")


@pytest.fixture(scope="session")
def campaign_dir(tmp_path_factory) -> Path:
    """The default campaign (seed 0) in a temporary directory shared by the workers: read it, never write
    into it (copy a log elsewhere to change it)."""
    from pipeline.sim import write_campaign

    def build(out: Path) -> Path:
        write_campaign(out, seed=0, campaign_path=ROOT / "configs" / "campaign" / "default.toml",
                       aircraft_dir=ROOT / "configs" / "aircraft")
        return out

    return once(tmp_path_factory, "campaign-seed0", build)


@pytest.fixture(scope="session")
def campaign_runs(campaign_dir, tmp_path_factory):
    """``(out, {flight: FlightOutcome})``: every flight of the campaign (6, 7, 8, 10) run into ``out`` without its
    report, as ``margins run --no-report`` would (read the files, never write there)."""
    from pipeline.run import run_flight

    def build(out: Path):
        return out, {n: run_flight(n, data_dir=campaign_dir, out_dir=out, aircraft_dir=ROOT / "configs" / "aircraft",
                                   report=False) for n in (6, 7, 8, 10)}

    return once(tmp_path_factory, "campaign-runs", build)


@pytest.fixture(scope="session")
def run8(campaign_runs):
    """Flight 8 (five segments) of ``campaign_runs``: its :class:`pipeline.run.FlightOutcome`, the files in
    ``run8.out_dir``."""
    return campaign_runs[1][8]


@pytest.fixture(scope="session")
def browser():
    """Headless Chromium driven over WebDriver (benchmarks/browser.py).  Skipped where Debian's chromium
    and chromium-driver are not installed, except in CI (``CI`` set), where .ci/run installs them and a
    missing browser is a failure."""
    import os

    from benchmarks.browser import Browser, missing

    why = missing()
    if why:
        if os.environ.get("CI"):
            pytest.fail(f"no browser in CI: {why}")
        pytest.skip(why)
    with Browser() as b:
        yield b

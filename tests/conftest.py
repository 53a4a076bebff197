"""Shared fixtures: the default synthetic campaign, simulated once per test session; the hypothesis
profile (reproducible: derandomized, no example database, bounded examples, no deadline)."""
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

ROOT = Path(__file__).resolve().parents[1]

settings.register_profile("repro", derandomize=True, database=None, max_examples=25, deadline=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.load_profile("repro")


@pytest.fixture(scope="session")
def campaign_dir(tmp_path_factory) -> Path:
    """The default campaign (seed 0) in a temporary directory."""
    from pipeline.sim import write_campaign

    out = tmp_path_factory.mktemp("campaign")
    write_campaign(out, seed=0, campaign_path=ROOT / "configs" / "campaign" / "default.toml",
                   aircraft_dir=ROOT / "configs" / "aircraft")
    return out


@pytest.fixture(scope="session")
def browser():
    """Headless Chromium driven over WebDriver (benchmarks/browser.py).  Skipped where Debian's chromium
    and chromium-driver are not installed, except in CI (``CI`` set), where .ci/run installs them and a
    missing browser is a failure."""
    import os
    import sys

    sys.path.insert(0, str(ROOT))  # the benchmarks package, beside tests/
    from benchmarks.browser import Browser, missing

    why = missing()
    if why:
        if os.environ.get("CI"):
            pytest.fail(f"no browser in CI: {why}")
        pytest.skip(why)
    with Browser() as b:
        yield b

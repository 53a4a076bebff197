"""Shared fixtures: the default synthetic campaign, simulated once per test session."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def campaign_dir(tmp_path_factory) -> Path:
    """The default campaign (seed 0) in a temporary directory."""
    from pipeline.sim import write_campaign

    out = tmp_path_factory.mktemp("campaign")
    write_campaign(out, seed=0, campaign_path=ROOT / "configs" / "campaign" / "default.toml",
                   aircraft_dir=ROOT / "configs" / "aircraft")
    return out

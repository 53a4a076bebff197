"""The simulator's settings (pipeline/sim/config.py) from the campaign file's [simulator] table."""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from pipeline.errors import CampaignConfigError
from pipeline.sim import SimConfig, sim_config_from


def test_simulator_table_of_the_campaign_file():
    assert sim_config_from({}) == SimConfig()
    c = sim_config_from({"q_noise_dps": 0.2, "substeps": 4})
    assert c.q_noise_dps == 0.2 and c.substeps == 4
    with pytest.raises(CampaignConfigError, match="q_noise"):
        sim_config_from({"q_noise": 0.2}, where="camp.toml")
    # the committed campaign states the defaults explicitly
    camp = tomllib.loads((Path(__file__).resolve().parents[2] / "configs/campaign/default.toml").read_text())
    assert sim_config_from(camp["simulator"]) == SimConfig()

"""Hand-flown pilot inputs (pipeline/sim/pilot.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.sim import SimConfig, pilot_3211


def test_pilot_3211_shape():
    cfg = SimConfig(pilot_timing_error_frac=0.0, pilot_amplitude_error_frac=0.0, stick_rate_per_s=1e6)
    fs = 80.0
    man = pilot_3211(np.random.default_rng(0), fs=fs, pulse_s=1.0, amplitude=1.0, config=cfg, lead_s=1.0,
                     tail_s=1.0)
    t = np.arange(len(man.stick)) / fs
    ideal = np.select([t < 1, t < 4, t < 6, t < 7, t < 8], [0, 1, -1, 1, -1], 0.0)
    core = np.abs(((t - 1.0) % 1.0) - 0.5) < 0.45  # away from the switches
    np.testing.assert_allclose(man.stick[core], ideal[core], atol=1e-9)
    assert man.start_s == pytest.approx(1.0, abs=1e-5) and man.end_s == pytest.approx(8.0, abs=1e-5)
    # with errors and a finite rate: ramps, and the stick returns to zero at end_s
    cfg = SimConfig()
    man = pilot_3211(np.random.default_rng(1), fs=fs, pulse_s=1.0, amplitude=1.0, config=cfg, tail_s=1.0)
    d = np.abs(np.diff(man.stick)) * fs
    assert d.max() <= cfg.stick_rate_per_s * 1.0001
    assert 6.0 < man.end_s - man.start_s < 8.5
    assert np.all(man.stick[t_idx(man.end_s, fs) + 1:] == 0.0)


def t_idx(t, fs):
    return int(math.ceil(t * fs))

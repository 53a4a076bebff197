"""The "flight" airframe (pipeline/sim/airframe.py): the design table off by a few percent."""
from __future__ import annotations

import numpy as np

from pipeline.sim import flight_aircraft, physical_derivatives, short_period_from_derivatives


def _sp(ac, seg):
    return ac.model_at(seg["mach"], seg["alt_ft"], seg["gear_down"])


def test_flight_aircraft(ac, points):
    design = _sp(ac, points["F8_seg4"])
    same = flight_aircraft(design, np.random.default_rng(0), 0.0)
    np.testing.assert_allclose(same.as_vector(), design.as_vector(), rtol=1e-9, atol=1e-12)
    d = physical_derivatives(design)
    back = short_period_from_derivatives(d, design.K_nz)
    np.testing.assert_allclose(back.as_vector(), design.as_vector(), rtol=1e-4)
    rel = []
    for i in range(20):
        sp = flight_aircraft(design, np.random.default_rng(i), 3.0)
        assert sp.b < 0
        rel.append(np.abs(sp.as_vector() / design.as_vector() - 1))
    rel = np.array(rel)
    assert 0.003 < np.median(rel) < 0.15

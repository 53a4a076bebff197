"""Signal helpers of the detection: runs of a mask, gap filling, smoothing, level crossings."""
import numpy as np
import pytest

from pipeline.model.sigproc import crossing, edge_back, edge_fwd, fill, mask_runs, movavg


def test_mask_runs_inclusive():
    m = np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], dtype=bool)
    assert mask_runs(m) == [(0, 1), (4, 4), (6, 8)]
    assert mask_runs(np.zeros(5, dtype=bool)) == []
    assert mask_runs(np.ones(3, dtype=bool)) == [(0, 2)]
    assert all(isinstance(i, int) for r in mask_runs(m) for i in r)


def test_fill_and_movavg():
    np.testing.assert_array_equal(fill(np.array([np.nan, 1.0, np.nan, 3.0, np.nan])), [1.0, 1.0, 2.0, 3.0, 3.0])
    np.testing.assert_array_equal(fill(np.full(3, np.nan)), [0.0, 0.0, 0.0])
    v = np.array([0.0, 0.0, 3.0, 0.0, 0.0])
    np.testing.assert_allclose(movavg(v, 3), [0.0, 1.0, 1.0, 1.0, 0.0])
    assert movavg(v, 1) is v


def test_crossings_interpolated():
    t = np.arange(6) * 0.1
    x = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0])
    assert crossing(t, x, 0, 5, 0.5, rising=True) == pytest.approx(0.15)
    assert crossing(t, x, 2, 5, 0.5, rising=False) == pytest.approx(0.35)
    assert crossing(t, x, 0, 1, 0.5, rising=True) == 0.0  # none: t[i0]
    assert edge_back(t, x, 3, 1, 0.5, 0) == pytest.approx(0.15)
    assert edge_fwd(t, x, 3, 1, 0.5, 5) == pytest.approx(0.35)

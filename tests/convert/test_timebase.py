"""The time base: jitter absorbed, a gap kept as a NaN run (a short hole bridged), a faster channel anti-aliased
before it is resampled, a slower one interpolated, a flag held, and a time base that is not strictly increasing
refused naming the time."""
import numpy as np
import pytest

from pipeline.convert.timebase import Grid, check_time, make_grid, own_frame, place
from pipeline.errors import FlightLogError

FS = 80.0
N = 1600  # 20 s
GRID = Grid(origin_s=100.0, fs=FS, n=N)
TG = np.arange(N) / FS


def _place(t, x, **kw):
    return place(t, x, GRID, jitter=kw.pop("jitter", 0.25), gap=kw.pop("gap", 2.0), where="f.csv: 'x'", **kw)


def test_jitter_within_the_tolerance_is_absorbed():
    rng = np.random.default_rng(1)
    x = np.sin(2 * np.pi * 1.3 * TG)
    t = 100.0 + TG + rng.uniform(-0.2, 0.2, N) / FS
    p = _place(t, x)
    assert p.method == "on grid" and p.rate_hz == FS and 0.15 < p.jitter_frames <= 0.2
    assert np.array_equal(p.values, x)  # each sample on its frame, as recorded
    with pytest.raises(FlightLogError) as e:  # beyond it: an irregular time base, the stamp's time named
        _place(t, x, jitter=0.1)
    assert "f.csv: 'x': irregular time base: the stamp at t=" in str(e.value) and "jitter = 0.1" in str(e.value)


def test_a_gap_is_kept_as_a_nan_run_and_a_short_hole_bridged():
    x = np.cos(2 * np.pi * 0.5 * TG)
    keep = np.ones(N, dtype=bool)
    keep[400:480] = False  # 1 s missing: a gap
    keep[1000] = False  # one sample missing: bridged
    p = _place(100.0 + TG[keep], x[keep])
    assert np.isnan(p.values[400:480]).all() and np.isfinite(np.delete(p.values, range(400, 480))).all()
    assert p.gaps == [(pytest.approx(399 / FS), pytest.approx(480 / FS))] and p.bridged == 1
    assert p.values[1000] == pytest.approx(x[1000], abs=2e-4)
    nan_x = x.copy()
    nan_x[700:800] = np.nan  # an empty run (no sample) is a hole as well
    assert np.isnan(_place(100.0 + TG, nan_x).values[700:800]).all()


def test_a_faster_channel_is_low_passed_before_it_is_resampled():
    """At 200 Hz: a 3 Hz tone comes through, a 60 Hz tone (above the log's 40 Hz Nyquist frequency, where it
    would alias to 20 Hz) does not."""
    n = int(20 * 200)
    t = np.arange(n) / 200.0
    x = np.sin(2 * np.pi * 3.0 * t) + np.sin(2 * np.pi * 60.0 * t)
    rng = np.random.default_rng(2)
    p = _place(100.0 + t + rng.uniform(-0.2, 0.2, n) / 200.0, x)  # jittered too
    assert p.method == "low-pass + cubic" and p.rate_hz == pytest.approx(200.0, rel=1e-4)
    y = p.values
    inner = slice(200, N - 200)  # the ends: the filter's reflection
    err = y[inner] - np.sin(2 * np.pi * 3.0 * TG[inner])
    assert np.max(np.abs(err)) < 2e-3
    spec = np.abs(np.fft.rfft(err * np.hanning(len(err)))) / (len(err) / 4)
    f = np.fft.rfftfreq(len(err), 1 / FS)
    assert spec[np.argmin(np.abs(f - 20.0))] < 1e-3  # the 60 Hz tone's alias: gone (80 dB stop band)
    plain = np.interp(TG, t, x)  # without the filter it would be there
    assert np.max(np.abs(plain - np.sin(2 * np.pi * 3.0 * TG))) > 0.5


def test_a_slower_channel_is_interpolated_and_a_flag_held():
    t = np.arange(0, 20.0, 0.1)  # 10 Hz
    p = _place(100.0 + t, np.sin(2 * np.pi * 0.2 * t))
    assert p.method == "cubic" and p.rate_hz == pytest.approx(10.0)
    ok = np.isfinite(p.values)
    assert np.max(np.abs(p.values[ok] - np.sin(2 * np.pi * 0.2 * TG[ok]))) < 1e-4
    assert ok.sum() >= N - 8  # nothing beyond its last sample (19.9 s) but the jitter's reach
    g = _place(100.0 + t, (t >= 5.03).astype(float), flag=True)
    assert g.method == "hold" and set(np.unique(g.values[np.isfinite(g.values)])) == {0.0, 1.0}
    assert g.values[int(5.05 * FS)] == 0.0 and g.values[int(5.11 * FS)] == 1.0  # the last sample held


def test_a_time_base_not_strictly_increasing_is_refused_naming_the_time():
    t = np.arange(10) * 0.0125
    t[6] = t[4]
    with pytest.raises(FlightLogError) as e:
        check_time(t, "f.mat: time base 'ft.t'")
    assert "f.mat: time base 'ft.t': time goes backwards at t=0.0625 s" in str(e.value) and e.value.t0_s == 0.0625
    t[6] = t[5]
    with pytest.raises(FlightLogError, match="time repeats at t=0.0625 s"):
        check_time(t, "f.mat: time base 'ft.t'")
    t[6] = np.nan
    with pytest.raises(FlightLogError, match="non-finite time stamp"):
        check_time(t, "x")


def test_the_grid_is_on_the_frame_of_the_first_channel_at_the_logs_rate():
    base = 50.003 + np.arange(800) / FS
    g = make_grid(base, [np.arange(0, 10, 0.1), base], FS, 0.25)
    assert g.origin_s == pytest.approx(50.003) and g.n == 800
    k, a, b, j = own_frame(50.0 + np.array([0, 1, 2, 5, 6]) * 0.005, 0.25, "x")  # a hole of two frames
    assert list(k) == [0, 1, 2, 5, 6] and b == pytest.approx(0.005) and j < 1e-9

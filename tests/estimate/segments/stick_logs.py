"""Synthetic whole-flight logs for the segment tests: hand-flown pulse trains on a noisy stick.

Imported by ``test_detect.py`` and ``test_segments.py`` (a helper module, not a test file).
"""
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.signal import lfilter

from pipeline.io.flightlog import read_flight, write_flight

ROOT = Path(__file__).resolve().parents[3]
ADIR = ROOT / "configs" / "aircraft"
FS = 80.0


# --------------------------------------------------------------------------- synthetic logs


def pulses(t0, levels, durations, rate=6.0):
    """Breakpoints of a hand-flown pulse train from trim: ``levels[i]`` for ``durations[i]``.

    Each level change is a ramp at ``rate`` (stick units/s) starting at the nominal switch
    time.  Returns (breakpoint times, values, true start, true end).
    """
    bt, bv = [], []
    prev, t = 0.0, t0
    for lv, d in zip(list(levels) + [0.0], list(durations) + [0.0]):
        r = max(abs(lv - prev) / rate, 1e-3)
        bt += [t, t + r]
        bv += [prev, lv]
        prev = lv
        t += d
    return bt, bv, t0, bt[-1]


def p3211(t0, T, A=1.0, sign=1, timing=(1, 1, 1, 1), amps=(1, 1, 1, 1), rate=6.0):
    lv = [sign * A * a * s for a, s in zip(amps, (1, -1, 1, -1))]
    du = [m * T * e for m, e in zip((3, 2, 1, 1), timing)]
    return pulses(t0, lv, du, rate)


class Log:
    """Build a whole-flight-like log: stick events, then P1 through the stick filter."""

    def __init__(self, duration_s=200.0, seed=0, noise=0.003):
        self.rng = np.random.default_rng(seed)
        self.t = np.arange(int(duration_s * FS)) / FS
        self.stick = noise * self.rng.standard_normal(len(self.t))
        self.truth = []
        self.gear = np.zeros(len(self.t), dtype=bool)

    def add(self, bp, truth=True):
        bt, bv, a, b = bp
        self.stick += np.interp(self.t, bt, bv, left=0.0, right=0.0)
        if truth:
            self.truth.append((a, b))
        return self

    def corrections(self, t0, t1, rms=0.08, bw_hz=0.4):
        m = (self.t >= t0) & (self.t < t1)
        n = int(m.sum())
        a = np.exp(-2 * np.pi * bw_hz / FS)
        y = lfilter([1 - a], [1, -a], lfilter([1 - a], [1, -a], self.rng.standard_normal(n + 400)))[400:]
        y = y / y.std() * rms * np.hanning(n)
        self.stick[m] += y
        return self

    def df(self):
        n = len(self.t)
        p1 = lfilter([1.6 * (1 / FS) / 0.1], [1, -(1 - (1 / FS) / 0.1)], self.stick)
        return pd.DataFrame({
            "time_s": self.t, "stick_pitch": self.stick, "p1_deg": p1,
            "p2_deg": 0.3 * p1 + 0.01 * self.rng.standard_normal(n),
            "q_dps": 2.0 * p1 + 0.08 * self.rng.standard_normal(n),
            "nz_g": 1.0 + 0.1 * p1 + 0.01 * self.rng.standard_normal(n),
            "mach": 0.5 + 0.001 * self.rng.standard_normal(n),
            "alt_ft": 10000.0 + 5 * self.rng.standard_normal(n),
            "gear_down": self.gear,
        })

    def write(self, tmp_path, flight=5, df=None):
        p = write_flight(self.df() if df is None else df, Path(tmp_path) / f"flight_{flight:03d}.parquet",
                         flight=flight, aircraft="lca-like", sample_rate_hz=FS)
        return read_flight(p, aircraft_dir=ADIR)


def check(segs, truth, tol=0.1):
    assert len(segs) == len(truth), [(s.name, s.start_s, s.end_s) for s in segs]
    for s, (a, b) in zip(segs, truth):
        assert abs(s.start_s - a) <= tol and abs(s.end_s - b) <= tol, (s.name, s.start_s, a, s.end_s, b)

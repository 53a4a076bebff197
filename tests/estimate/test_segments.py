"""Segment labelling: piloted 3-2-1-1s found, other stick activity rejected, overrides applied."""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.signal import lfilter

from pipeline.io.flightlog import read_flight, write_flight
from pipeline.estimate.segments import SegmentConfig, SegmentOverrideError, find_segments

ROOT = Path(__file__).resolve().parents[2]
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


# --------------------------------------------------------------------------- detection


def test_3211s_found_despite_pilot_errors(tmp_path):
    log = (Log(240.0)
           .add(p3211(20.0, 1.0))
           .add(p3211(60.0, 0.8, A=0.7, sign=-1, timing=(1.2, 0.8, 1.25, 0.8), amps=(1.0, 1.3, 0.8, 1.2), rate=3.0))
           .add(p3211(110.0, 1.5, A=1.2, timing=(0.8, 1.2, 0.8, 1.2), amps=(1.2, 0.8, 1.1, 0.9)))
           .add(p3211(170.0, 0.55, A=0.9, timing=(1.1, 0.9, 1.2, 1.0), rate=10.0)))
    f = log.write(tmp_path)
    segs = find_segments(f, overrides_dir=None)
    check(segs, log.truth)
    assert [s.name for s in segs] == ["F5_seg1", "F5_seg2", "F5_seg3", "F5_seg4"]
    assert [s.sign for s in segs] == [1, -1, 1, 1]
    assert [round(s.pulse_s, 1) for s in segs] == [1.0, 0.8, 1.5, 0.6]
    s = segs[0]
    assert s.origin == "detected" and s.problem is None and s.flags == ()
    assert s.win_start_s == pytest.approx(s.start_s - 3.0) and s.win_end_s == pytest.approx(s.end_s + 9.0)
    assert s.mach == pytest.approx(0.5, abs=1e-3) and s.alt_ft == pytest.approx(1e4, abs=5) and not s.gear_down
    assert s.amplitude == pytest.approx(1.0, rel=0.05) and len(s.pulses) == 4


def test_other_activity_rejected(tmp_path):
    log = (Log(260.0, seed=3)
           .add(pulses(10.0, [0.8, -0.8], [1.0, 1.0]), truth=False)  # doublet
           .add(pulses(20.0, [-0.6], [1.2]), truth=False)  # single pulse
           .add(pulses(30.0, [1, -1, 1, -1], [1.0, 1.0, 1.0, 1.0]), truth=False)  # two doublets: 1-1-1-1
           .add(pulses(45.0, [1, -1, 1], [3.0, 2.0, 1.0]), truth=False)  # 3-2-1 only
           .add(pulses(60.0, [1, -1, 1, -1], [1.0, 1.0, 2.0, 3.0]), truth=False)  # 1-1-2-3: reversed
           .add(pulses(75.0, [1, 1.0, 1, -1], [3.0, 2.0, 1.0, 1.0]), truth=False)  # not alternating
           .add(p3211(100.0, 1.0))
           .add(p3211(125.0, 1.0, sign=-1))
           .corrections(150.0, 240.0, rms=0.1))
    log.stick += 0.25  # the stick trims off centre
    f = log.write(tmp_path)
    segs = find_segments(f, overrides_dir=None)
    check(segs, log.truth)


def test_pulse_unit_range(tmp_path):
    log = (Log(120.0, seed=1)
           .add(pulses(10.0, [1, -1, 1, -1], [0.6, 0.4, 0.2, 0.2], rate=20.0), truth=False)  # T = 0.2 s
           .add(pulses(30.0, [1, -1, 1, -1], [12.0, 8.0, 4.0, 4.0]), truth=False)  # T = 4 s
           .add(p3211(80.0, 1.2)))
    segs = find_segments(log.write(tmp_path), overrides_dir=None)
    check(segs, log.truth)


def test_window_truncated_by_neighbouring_activity(tmp_path):
    log = (Log(100.0, seed=2).add(p3211(20.0, 1.0))
           .add(pulses(16.0, [0.6, -0.6], [0.7, 0.7]), truth=False)  # doublet back at trim at 17.5 s
           .add(pulses(33.0, [0.5], [1.0]), truth=False))  # a pulse 5.8 s after the end
    (s,) = find_segments(log.write(tmp_path), overrides_dir=None)
    check([s], log.truth)
    assert 17.3 <= s.win_start_s <= 17.5
    assert 32.95 <= s.win_end_s <= 33.05
    assert any("start truncated" in x for x in s.flags) and any("end truncated" in x for x in s.flags)


def test_window_stays_in_log(tmp_path):
    log = Log(15.0).add(p3211(1.0, 1.0))
    (s,) = find_segments(log.write(tmp_path), overrides_dir=None)
    assert s.win_start_s == 0.0 and s.win_end_s == pytest.approx(15.0 - 1 / FS)


def test_bad_span_fails_that_segment_only(tmp_path):
    log = Log(120.0).add(p3211(20.0, 1.0)).add(p3211(70.0, 1.0))
    df = log.df()
    df.loc[(df.time_s > 75) & (df.time_s < 75.5), "q_dps"] = np.nan
    df.loc[(df.time_s > 110) & (df.time_s < 111), "nz_g"] = np.nan  # outside any window
    f = log.write(tmp_path, df=df)
    assert len(f.warnings) == 2
    s1, s2 = find_segments(f, overrides_dir=None)
    assert s1.ok and s1.problem is None
    assert not s2.ok and "q_dps" in s2.problem and "NaN" in s2.problem
    check([s1, s2], log.truth)


def test_gear_change_in_window_flagged(tmp_path):
    log = Log(60.0).add(p3211(20.0, 1.0))
    log.gear[log.t > 30.0] = True
    (s,) = find_segments(log.write(tmp_path), overrides_dir=None)
    assert any("gear changes" in x for x in s.flags) and s.gear_down is False


def test_p1_cross_check(tmp_path):
    log = Log(60.0).add(p3211(20.0, 1.0))
    df = log.df()
    df["p1_deg"] = 0.01 * np.random.default_rng(0).standard_normal(len(df))  # P1 dead
    (s,) = find_segments(log.write(tmp_path, df=df), overrides_dir=None)
    assert "P1 does not follow the stick" in s.problem


# --------------------------------------------------------------------------- overrides


@pytest.fixture()
def three(tmp_path):
    log = (Log(200.0).add(p3211(20.0, 1.0)).add(p3211(70.0, 1.0)).add(p3211(130.0, 1.0))
           .add(pulses(175.0, [1, -1, 1, -1], [1.0, 2.0, 1.0, 1.0]), truth=False))  # 1-2-1-1: not detected
    return log.write(tmp_path, flight=8), tmp_path / "segments"


def overrides(d: Path, text: str, flight=8):
    d.mkdir(exist_ok=True)
    (d / f"flight_{flight:03d}.toml").write_text(text)


def test_no_override_file(three):
    f, d = three
    assert [s.name for s in find_segments(f, overrides_dir=d)] == ["F8_seg1", "F8_seg2", "F8_seg3"]


def test_override_drop_retime_add(three):
    f, d = three
    overrides(d, """
[[drop]]
name = "F8_seg1"
reason = "pilot asked for a repeat"

[[retime]]
name = "F8_seg3"
start_s = 129.5
end_s = 137.5
win_end_s = 150.0

[[add]]
start_s = 175.0
end_s = 180.2
win_start_s = 172.0
""")
    segs = find_segments(f, overrides_dir=d)
    assert [s.name for s in segs] == ["F8_seg1", "F8_seg2", "F8_seg3"]  # renumbered after overrides
    a, b, c = segs
    assert a.detected_name == "F8_seg2" and a.origin == "detected" and a.start_s == pytest.approx(70.0, abs=0.1)
    assert b.detected_name == "F8_seg3" and b.origin == "override"
    assert (b.start_s, b.end_s, b.win_end_s) == (129.5, 137.5, 150.0)
    assert b.win_start_s == pytest.approx(126.5)
    assert c.origin == "override" and c.detected_name is None
    assert (c.start_s, c.end_s, c.win_start_s) == (175.0, 180.2, 172.0)
    assert c.win_end_s == pytest.approx(189.2) and c.pulse_s == pytest.approx(5.2 / 7)
    assert c.amplitude == pytest.approx(1.0, abs=0.05) and c.sign == 1
    assert any("added by" in x for x in c.flags)


def test_override_add_replaces_overlapping_detection(three):
    f, d = three
    overrides(d, "[[add]]\nstart_s = 69.9\nend_s = 77.2\n")
    segs = find_segments(f, overrides_dir=d)
    assert len(segs) == 3 and segs[1].origin == "override" and segs[1].start_s == 69.9
    assert any("replaces detected F8_seg2" in x for x in segs[1].flags)


@pytest.mark.parametrize("text,match", [
    ("[[drop]]\nnmae = 'F8_seg1'\n", r"flight_008\.toml.*'drop\[0\]'.*nmae"),
    ("[[drop]]\nname = 'F8_seg9'\n", r"flight_008\.toml.*'drop\[0\]\.name' = 'F8_seg9'"),
    ("[[retime]]\nname = 'F8_seg1'\nstart_s = 20.0\n", r"flight_008\.toml: missing key 'retime\[0\]\.end_s'"),
    ("[[add]]\nstart_s = 30.0\nend_s = 'late'\n", r"flight_008\.toml: 'add\[0\]\.end_s' must be a finite number"),
    ("[[add]]\nstart_s = 30.0\nend_s = 29.0\n", r"flight_008\.toml: 'add\[0\]'.*end_s"),
    ("[[add]]\nstart_s = 30.0\nend_s = 37.0\nwin_start_s = 31.0\n", r"'add\[0\]\.win_start_s'"),
    ("[[add]]\nstart_s = 300.0\nend_s = 307.0\n", r"'add\[0\]'.*outside the log"),
    ("[[ad]]\nstart_s = 30.0\n", r"flight_008\.toml: unknown key\(s\) ad"),
    ("flight = 7\n", r"flight_008\.toml: 'flight' = 7"),
    ("[[drop]\n", r"flight_008\.toml: not valid TOML"),
])
def test_invalid_override_named(three, text, match):
    f, d = three
    overrides(d, text)
    with pytest.raises(SegmentOverrideError, match=match):
        find_segments(f, overrides_dir=d)


def test_config_is_frozen_and_used(three):
    f, _ = three
    with pytest.raises(Exception):
        SegmentConfig().pre_s = 1.0
    segs = find_segments(f, config=SegmentConfig(pre_s=1.0, post_s=4.0), overrides_dir=None)
    assert segs[0].win_start_s == pytest.approx(segs[0].start_s - 1.0)
    assert segs[0].win_end_s == pytest.approx(segs[0].end_s + 4.0)


# --------------------------------------------------------------------------- the default campaign


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory):
    data = ROOT / "data"
    if sorted(data.glob("flight_*.parquet")) and sorted(data.glob("flight_*.truth.json")):
        return data
    try:
        from pipeline.sim import write_campaign
    except ImportError:
        pytest.skip("no data/ and no pipeline.simulate.write_campaign")
    out = tmp_path_factory.mktemp("campaign")
    write_campaign(out, campaign_path=ROOT / "configs/campaign/default.toml", aircraft_dir=ADIR)
    return out


def test_default_campaign_all_segments(campaign_dir):
    found = total = 0
    for p in sorted(campaign_dir.glob("flight_*.parquet")):
        truth = json.loads(p.with_name(p.name.replace(".parquet", ".truth.json")).read_text())["segments"]
        f = read_flight(p, aircraft_dir=ADIR)
        segs = find_segments(f, overrides_dir=None)
        assert [s.name for s in segs] == [t["name"] for t in truth], p
        for s, t in zip(segs, truth):
            assert abs(s.start_s - t["start_s"]) <= 0.2 and abs(s.end_s - t["end_s"]) <= 0.2, (s, t)
            assert s.gear_down == t["gear_down"] and s.problem is None
            assert s.mach == pytest.approx(t["mach"], abs=0.01)
            found += 1
        total += len(truth)
    assert found == total == 12

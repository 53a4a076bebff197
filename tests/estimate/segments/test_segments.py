"""Segment labelling: windows, flight conditions, P1 cross-check, overrides applied."""
import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.analyse import Timer, analyse_segment
from pipeline.io.flightlog import read_flight, write_flight
from pipeline.estimate.segments.label import SegmentConfig, SegmentOverrideError, find_segments
from pipeline.settings import Settings
from stick_logs import ADIR, FS, ROOT, Log, check, p3211, pulses


# --------------------------------------------------------------------------- windows, conditions, P1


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


def test_window_cut_by_the_ends_of_the_log_is_said(tmp_path):
    """Issue 24: a log that ends 1 s after the input cuts the window short of post_s: the segment says so in
    ``cut`` (its estimates will carry ``window cut``); a window cut by neighbouring activity is not a cut."""
    log = Log(29.0).add(p3211(20.0, 1.0))  # the input ends at about 27.2 s, the log at 29 s
    (s,) = find_segments(log.write(tmp_path), overrides_dir=None)
    assert s.cut is not None and s.cut.startswith("the log ends 1.") and "post_s = 9.00 s" in s.cut, s.cut
    log = Log(100.0, seed=2).add(p3211(20.0, 1.0)).add(pulses(33.0, [0.5], [1.0]), truth=False)
    (s,) = find_segments(log.write(tmp_path), overrides_dir=None)
    assert s.cut is None and any("end truncated" in x for x in s.flags)


def test_a_gap_inside_the_input_keeps_the_segment_which_fails_with_its_gap(tmp_path):
    """Issue 24: 3 s of samples missing inside the 3-2-1-1 used to make it vanish (a gap warning, exit 0).  It
    is still found, and fails naming the gap; a gap in quiet flight adds no segment."""
    log = Log(120.0).add(p3211(20.0, 1.0))
    df = log.df()
    f = log.write(tmp_path, df=df[(df.time_s < 22.5) | (df.time_s > 25.5)].reset_index(drop=True))
    (s,) = find_segments(f, overrides_dir=None)
    assert not s.ok and "gap of 3.0" in s.problem and 19.0 < s.start_s < 21.0, s
    assert any("interrupted by a time gap" in x for x in s.flags)
    f = log.write(tmp_path, df=df[(df.time_s < 80.0) | (df.time_s > 83.0)].reset_index(drop=True))
    (s,) = find_segments(f, overrides_dir=None)
    assert s.ok and not any("interrupted" in x for x in s.flags)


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


# the file format itself (keys, types, TOML) is checked in tests/io/test_overrides.py; here: what
# needs the detection (names, the log's span) and that the flight number reaches the reader
@pytest.mark.parametrize("text,match", [
    ("[[drop]]\nname = 'F8_seg9'\n", r"flight_008\.toml.*'drop\[0\]\.name' = 'F8_seg9'"),
    ("[[add]]\nstart_s = 300.0\nend_s = 307.0\n", r"'add\[0\]'.*outside the log"),
    ("flight = 7\n", r"flight_008\.toml: 'flight' = 7"),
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


# --------------------------------------------------------------------------- a gap inside a segment


def _without(df, t0, length):
    """``df`` without its samples in ``(t0, t0 + length)``: a time gap."""
    return df[~((df.time_s > t0) & (df.time_s < t0 + length))].reset_index(drop=True)


@pytest.mark.parametrize("offset,length", [(1.5, 0.3), (6.0, 0.6)])  # in the "3"; across the last "1"s' switch
def test_gap_inside_a_3211_still_labelled_and_fails_it(campaign_dir, tmp_path, offset, length):
    """The detection bridges the gap (on the nominal grid), so the 3-2-1-1 is still found, and the
    gap's bad span fails it by name.  (Before, the second case found no 3-2-1-1 at all.)"""
    truth = json.loads((campaign_dir / "flight_010.truth.json").read_text())["segments"][0]
    df = read_flight(campaign_dir / "flight_010.parquet", aircraft_dir=ADIR).data
    d = _without(df, truth["start_s"] + offset, length)
    p = write_flight(d, tmp_path / "flight_010.parquet", flight=10, aircraft="lca-like", sample_rate_hz=FS)
    f = read_flight(p, aircraft_dir=ADIR)
    (a, b, ch, why), = f.bad_spans
    assert ch == "time_s" and why.startswith(f"gap of {b - a:.3f} s")
    (s,) = find_segments(f, overrides_dir=None)
    assert abs(s.start_s - truth["start_s"]) <= 0.2 and abs(s.end_s - truth["end_s"]) <= 0.2
    o = analyse_segment(f, f.aircraft_def, s, settings=Settings(), timer=Timer())
    assert {e.status for e in o.result.estimates} == {f"bad data: channel 'time_s': {why} from t={a:.3f} s "
                                                     f"to t={b:.3f} s"}
    assert o.failed and all(e.margins.pm_deg is None for e in o.result.estimates)


def test_gap_leaves_the_other_segments_as_they_were(campaign_dir, tmp_path):
    src = campaign_dir / "flight_008.parquet"
    f0 = read_flight(src, aircraft_dir=ADIR)
    before = find_segments(f0, overrides_dir=None)
    d = _without(f0.data, before[2].start_s + 2.0, 0.5)
    f = read_flight(write_flight(d, tmp_path / "flight_008.parquet", flight=8, aircraft="lca-like",
                                 sample_rate_hz=FS), aircraft_dir=ADIR)
    after = find_segments(f, overrides_dir=None)
    assert [s.name for s in after] == [s.name for s in before]
    for k, (s0, s1) in enumerate(zip(before, after)):
        if k == 2:
            assert "gap of 0.5" in s1.problem and abs(s1.start_s - s0.start_s) < 0.05
        else:
            assert s1 == s0  # same times, windows, conditions, flags: nothing changed

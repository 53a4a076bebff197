"""3-2-1-1 detection from the stick: piloted 3-2-1-1s found, other stick activity rejected."""
import numpy as np
import pytest

from pipeline.estimate.segments.detect import PATTERN, Candidate, detect_3211
from pipeline.estimate.segments.label import SegmentConfig, find_segments
from stick_logs import Log, check, p3211, pulses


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


def test_detect_3211_candidates_and_activity(tmp_path):
    log = (Log(100.0, seed=4)
           .add(pulses(10.0, [0.8, -0.8], [1.0, 1.0]), truth=False)  # doublet: activity, not a candidate
           .add(p3211(40.0, 1.0, sign=-1)))
    det = detect_3211(log.write(tmp_path), SegmentConfig())
    (c,) = det.candidates
    assert isinstance(c, Candidate)
    (a, b), = log.truth
    assert abs(c.start - a) <= 0.1 and abs(c.end - b) <= 0.1
    assert c.sign == -1 and c.T == pytest.approx(1.0, abs=0.05) and c.amp == pytest.approx(1.0, rel=0.05)
    assert len(c.pulses) == len(PATTERN) == 4
    assert all(p1 - p0 == pytest.approx(r * c.T, rel=0.2) for (p0, p1), r in zip(c.pulses, PATTERN))
    assert c.residual <= SegmentConfig().max_residual
    assert len(det.activity) == 1 and 9.8 <= det.activity[0][0] < det.activity[0][1] <= 12.3
    assert det.t.shape == det.x.shape and det.threshold > 0


def test_detection_bridges_a_gap_on_the_nominal_grid(tmp_path):
    log = Log(60.0, seed=5).add(p3211(20.0, 1.0))
    df = log.df()
    df = df[~((df.time_s > 25.0) & (df.time_s < 25.5))].reset_index(drop=True)  # 0.5 s lost in the "2"
    det = detect_3211(log.write(tmp_path, df=df), SegmentConfig())
    assert len(det.t) == len(log.t) and np.allclose(det.t, log.t)  # the 39 missing samples inserted
    (c,) = det.candidates
    (a, b), = log.truth
    assert abs(c.start - a) <= 0.1 and abs(c.end - b) <= 0.1
    # without a gap the detection sees the log's own samples
    assert np.array_equal(detect_3211(log.write(tmp_path), SegmentConfig()).t, log.t)


def test_corrupted_stick_values_do_not_hide_the_3211s(tmp_path):
    log = Log(80.0, seed=6).add(p3211(20.0, 1.0)).add(p3211(50.0, 1.0))
    df = log.df()
    df.loc[(df.time_s >= 40.0) & (df.time_s < 40.2), "stick_pitch"] = 1e180  # a corrupted block between them
    f = log.write(tmp_path, df=df)
    assert [ch for _, _, ch, _ in f.bad_spans] == ["stick_pitch"]
    segs = find_segments(f, overrides_dir=None)
    check(segs, log.truth)
    assert [s.problem is None for s in segs] == [True, True]  # the block is outside both windows


def test_a_small_copy_of_the_shape_is_corrections_not_a_test_input(tmp_path):
    """A 3-2-1-1 at 0.1 of the flight's real ones (the pilot's corrections drew one in a simulated flight):
    activity, not a segment; at half the size (a nonlinearity check flown in the same flight) a segment;
    with min_amp_frac = 0 every size is a segment."""
    log = (Log(200.0, seed=5)
           .add(p3211(20.0, 0.7, A=0.1), truth=False)
           .add(p3211(60.0, 1.0))
           .add(p3211(110.0, 1.0, A=0.5)))
    f = log.write(tmp_path)
    segs = find_segments(f, overrides_dir=None)
    check(segs, log.truth)
    assert [s.name for s in segs] == ["F5_seg1", "F5_seg2"]
    det = detect_3211(f, SegmentConfig())
    assert any(a <= 20.5 and b >= 24.0 for a, b in det.activity)  # kept as neighbouring activity
    assert len(find_segments(f, config=SegmentConfig(min_amp_frac=0.0), overrides_dir=None)) == 3

"""Plausibility of the flight data: values beyond physical limits are bad spans of the log; a frozen
sensor, q in rad/s and an Nz trim far from 1 g are found in a segment's window.  Each names the
file, the channel and the time range, and fails only the segments it touches."""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.analyse import Timer, analyse_segment, window
from pipeline.estimate.segments.label import find_segments
from pipeline.io.flightlog import read_flight, write_flight
from pipeline.io.plausibility import PlausibilityConfig, check_window, limit_spans
from pipeline.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
FS = 80.0
CFG = PlausibilityConfig()


# --------------------------------------------------------------------------- the settings table


def test_config_defaults_documented_and_checked():
    c = PlausibilityConfig()
    assert (c.p1_max_deg, c.p2_max_deg, c.q_max_dps, c.nz_max_g) == (60.0, 60.0, 300.0, 15.0)
    assert (c.mach_min, c.mach_max, c.alt_min_ft, c.alt_max_ft) == (0.0, 3.0, -2000.0, 80000.0)
    assert all(f.description for f in PlausibilityConfig.model_fields.values())  # a docstring under each field
    with pytest.raises(ValueError, match="mach_min"):
        PlausibilityConfig(mach_min=3.0, mach_max=1.0)
    with pytest.raises(ValueError):
        PlausibilityConfig(q_max_dps="300")  # strict, as every settings table
    with pytest.raises(ValueError):
        PlausibilityConfig(nz_trim_max=2.0)  # unknown key
    assert "stick_pitch" not in PlausibilityConfig(stick_max=None).limits()


# --------------------------------------------------------------------------- values beyond the limits


def _df(n=1600, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    stick = 0.01 * rng.standard_normal(n)
    return pd.DataFrame({"time_s": t, "stick_pitch": stick, "p1_deg": 1.6 * stick,
                         "p2_deg": 0.2 * rng.standard_normal(n), "q_dps": 0.1 * rng.standard_normal(n),
                         "nz_g": 1.0 + 0.01 * rng.standard_normal(n), "mach": np.full(n, 0.5),
                         "alt_ft": np.full(n, 10000.0), "gear_down": np.zeros(n, dtype=bool)})


def test_limit_spans_name_channel_count_and_worst_value():
    df = _df()
    df.loc[800:811, "p2_deg"] = 1.2e182  # 12 samples, t = 10.000 .. 10.1375
    df.loc[400:404, "mach"] = -0.5
    df.loc[[100, 140, 400], "q_dps"] = [400.0, -350.0, 1e3]  # 0.5 s apart: one span; 3.25 s later: another
    spans = limit_spans(df, df["time_s"].to_numpy(), CFG)
    assert (10.0, 10.1375, "p2_deg", "12 samples beyond ±60 deg (up to 1.2e+182)") in spans
    assert (5.0, 5.05, "mach", "5 samples outside [0, 3] (from -0.5 to -0.5)") in spans
    q = [s for s in spans if s[2] == "q_dps"]
    assert q == [(1.25, 1.75, "q_dps", "2 samples beyond ±300 deg/s (up to 400)"),
                 (5.0, 5.0, "q_dps", "1 sample beyond ±300 deg/s (up to 1e+03)")]
    assert limit_spans(_df(), df["time_s"].to_numpy(), CFG) == []


def test_read_flight_records_limits_like_nan_runs(tmp_path):
    df = _df()
    df.loc[800:815, "q_dps"] = 1e180  # a 0.2 s spike
    df.loc[1000:1010, "alt_ft"] = 1e5
    p = write_flight(df, tmp_path / "flight_008.parquet", flight=8, aircraft="lca-like", sample_rate_hz=FS)
    f = read_flight(p, aircraft_dir=ADIR)
    assert [(a, b, ch) for a, b, ch, _ in f.bad_spans] == [(10.0, 10.1875, "q_dps"), (12.5, 12.625, "alt_ft")]
    assert f"{p}: channel 'q_dps': 16 samples beyond ±300 deg/s (up to 1e+180) from t=10.000 s to t=10.188 s" \
        in f.warnings
    assert "outside [-2000, 80000] ft" in f.warnings[1]
    assert f.span_is_clean(11.0, 12.0) is None and "q_dps" in f.span_is_clean(9.0, 10.05)
    assert f.data["q_dps"].iloc[805] == 1e180  # kept as recorded
    # the thresholds are the caller's
    g = read_flight(p, aircraft_dir=ADIR, plausibility=PlausibilityConfig(alt_max_ft=2e5, q_max_dps=1e200))
    assert g.bad_spans == []


# --------------------------------------------------------------------------- window checks, synthetic


def _window(n=1200, seed=1):
    """A 15 s window at 80 Hz: a stick pulse train from 3 s to 8 s, P1, P2, q and Nz responding."""
    rng = np.random.default_rng(seed)
    t = 40.0 + np.arange(n) / FS
    tl = t - 40.0
    stick = np.where((tl > 3) & (tl < 6), 1.0, 0.0) - np.where((tl >= 6) & (tl < 8), 1.0, 0.0)
    stick = stick + 0.003 * rng.standard_normal(n)
    p1 = 1.6 * stick
    p2 = 0.8 * p1 + 0.05 * rng.standard_normal(n)
    q = 5.0 * p2 + 0.1 * rng.standard_normal(n)
    nz = 1.0 + 0.3 * p2 + 0.01 * rng.standard_normal(n)
    return dict(t=t, p1=p1, p2=p2, q=q, nz=nz, stick=stick)


def cw(w, path="data/flight_008.parquet", q_model_ratio=5.0, **cfg):
    """The window checks; the "design model" of the synthetic window is its own law, q = 5 P2 (its signs
    are checked on the campaign's logs, against the aircraft file's model: test_window_checks_on_a_campaign_log)."""
    from pipeline.estimate.clearance.qualifiers import ModelResponse

    model = None if q_model_ratio is None else ModelResponse(q_model_ratio, 1.0, 1.0, 1.0)
    return check_window(**w, config=PlausibilityConfig(**cfg), path=path, model=model)


def test_clean_window_is_fine():
    assert cw(_window()) == []


@pytest.mark.parametrize("key,channel", [("q", "q_dps"), ("nz", "nz_g"), ("p2", "p2_deg"), ("p1", "p1_deg")])
def test_frozen_sensor_while_the_stick_moves(key, channel):
    w = _window()
    w[key] = w[key].copy()
    w[key][200:380] = w[key][200]  # 2.25 s held from t=42.5 s, into the input (from t=43 s)
    (why,) = cw(w)
    assert why.startswith(f"data/flight_008.parquet: channel '{channel}': frozen at ")
    t = w["t"]
    assert f"for 2.237 s (180 samples) from t=42.500 s to t={t[379]:.3f} s, during the pilot's input " \
           f"(t={t[241]:.3f} s to t={t[639]:.3f} s)" in why


def test_frozen_on_a_stick_plateau():
    w = _window()
    w["stick"] = np.round(w["stick"])  # a stick reading held on its plateaus (a quantised stick)
    for k in ("q", "p1"):
        w[k] = w[k].copy()
        w[k][300:400] = w[k][300]  # 1.25 s held on the stick's +1 plateau
    reasons = cw(w)  # the aircraft still responds; P1 is off trim, where no deadband holds it
    assert len(reasons) == 2 and "channel 'q_dps': frozen" in reasons[1] and "channel 'p1_deg': frozen" in reasons[0]


@pytest.mark.parametrize("dtype", ["float32", "float16"])
def test_a_reduced_precision_log_is_not_frozen_but_a_stale_word_in_it_is(dtype, campaign_dir, tmp_path):
    """Issue 24: a log stored as float32 or float16 (converted to float64 with a warning) used to fail every
    segment "p1_deg frozen", because a slowly settling P1 repeats exactly once its change per sample is below
    one quantum.  The check allows for the stored resolution: the default campaign's flight 8 passes; a
    q data word held 0.5 s inside the input is still caught."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = pq.read_table(campaign_dir / "flight_008.parquet")
    cols = [pa.array(t[n].to_numpy().astype(dtype)) if n in ("p1_deg", "p2_deg", "q_dps", "nz_g") else t[n]
            for n in t.column_names]
    small = tmp_path / "small"
    small.mkdir()
    pq.write_table(pa.Table.from_arrays(cols, names=t.column_names).replace_schema_metadata(t.schema.metadata),
                   small / "flight_008.parquet")
    fl = read_flight(small / "flight_008.parquet", aircraft_dir=ADIR)
    assert fl.stored_dtypes["q_dps"] == dtype and any(f"stored as {dtype}" in w for w in fl.warnings)
    segs = find_segments(fl, config=Settings().segments, overrides_dir=None)
    for seg in segs:
        o = analyse_segment(fl, fl.aircraft_def, seg, settings=Settings(), timer=Timer())
        assert o.failed is None or "frozen" not in o.failed, o.failed
    seg = segs[0]
    w = window(fl, seg)
    i = int(np.searchsorted(w["time_s"], seg.start_s + 1.0))
    q = w["q"].copy()
    q[i:i + 40] = q[i]  # a stale word: 0.5 s held while the aircraft moves
    why = check_window(t=w["time_s"], p1=w["p1"], p2=w["p2"], q=q, nz=w["nz"], stick=w["stick"], config=CFG,
                       path=None, dtypes=fl.stored_dtypes)
    assert len(why) == 1 and "channel 'q_dps': frozen" in why[0], why


def test_constant_channel_at_trim_or_too_short_is_not_frozen():
    w = _window()
    w["p1"] = w["p1"].copy()
    w["p1"][:200] = 0.0  # 2.5 s of P1 exactly 0 at trim (a stick deadband): before the input
    w["q"] = w["q"].copy()
    w["q"][240:256] = w["q"][240]  # 0.2 s held from the stick's step: shorter than frozen_min_s
    assert cw(w) == []
    assert len(cw(w, frozen_min_s=0.15)) == 1


def test_p1_held_by_a_deadband_between_two_pulses_is_not_frozen():
    w = _window()
    pause = slice(480, 520)  # 0.5 s back at trim between the two pulses (t = 46 .. 46.5 s)
    w["stick"] = w["stick"].copy()
    w["stick"][pause] = 0.003 * np.random.default_rng(2).standard_normal(40)
    w["p1"] = w["p1"].copy()
    w["p1"][pause] = 0.0  # the deadband
    assert cw(w) == []
    w["q"] = w["q"].copy()
    w["q"][pause] = w["q"][480]  # but the aircraft does not stop responding
    (why,) = cw(w)
    assert "channel 'q_dps': frozen" in why


def test_q_in_rad_per_s():
    w = _window()
    w["q"] = np.deg2rad(w["q"])
    (why,) = cw(w)
    assert why.startswith("data/flight_008.parquet: channel 'q_dps': rms ")
    assert f"from t=40.000 s to t={w['t'][-1]:.3f} s" in why and "rad/s instead of deg/s" in why


def test_the_pitch_rate_floor_is_the_aircrafts_own():
    """An airframe of small pitch-rate gain (q = 0.15 P2, (deg/s)/deg; an absolute floor of 1 refused such flights)
    passes when its own model says so, and its q in rad/s is still refused, named against the model."""
    w = _window()
    w["q"] = 0.15 * w["p2"] + 0.002 * np.random.default_rng(3).standard_normal(w["p2"].size)
    assert cw(w, q_model_ratio=0.15) == []
    assert cw(w, q_model_ratio=0.15 / 4.0) == []  # the table 4x off the airframe: still no refusal
    w["q"] = np.deg2rad(w["q"])
    (why,) = cw(w, q_model_ratio=0.15)
    assert "below 0.03 (0.2 of the design model's 0.15 (deg/s)/deg for this P2)" in why and "rad/s" in why
    # the absolute floor still applies where a user sets one; without a model, it is the only one
    assert cw(_window(), q_model_ratio=None, q_p2_min_ratio=10.0) != []
    assert cw(_window(), q_model_ratio=None) == []


def test_frozen_q_said_once():
    w = _window()
    w["q"] = np.full_like(w["q"], 0.3)
    reasons = cw(w)
    assert len(reasons) == 1 and "frozen" in reasons[0]


@pytest.mark.parametrize("nz", [lambda v: v - 1.0, lambda v: v * 9.80665])  # no trim; m/s²
def test_nz_trim_far_from_one_g(nz):
    w = _window()
    w["nz"] = nz(w["nz"])
    (why,) = cw(w, path=None)  # no file: the reason starts with the channel
    assert why.startswith(f"channel 'nz_g': mean {np.mean(w['nz']):.3g} g from t=40.000 s to t={w['t'][-1]:.3f} s")
    assert "outside [0.5, 1.5] g" in why


# --------------------------------------------------------------------------- the default campaign


def _flight(p: Path):
    f = read_flight(p, aircraft_dir=ADIR)
    return f, find_segments(f, overrides_dir=None)


def _check(f, seg):
    """The window checks as the run makes them: the pitch-rate floor and the signs from the aircraft file's model."""
    from pipeline.estimate.clearance.qualifiers import model_response
    from pipeline.model.loop import broken_loop

    from pipeline.io.aircraft_file import load_aircraft

    w = window(f, seg)
    ac = load_aircraft(f.aircraft, ADIR)
    loop = broken_loop(ac, ac.model_at(seg.mach, seg.alt_ft, seg.gear_down), seg.gear_down, mach=seg.mach,
                       alt_ft=seg.alt_ft)
    return check_window(t=w["time_s"], p1=w["p1"], p2=w["p2"], q=w["q"], nz=w["nz"], stick=w["stick"],
                        config=CFG, path=f.path,
                        model=model_response(w, loop, ac.stick_filter, dt=1.0 / ac.sample_rate_hz))


def test_default_campaign_no_false_alarm(campaign_dir):
    n = 0
    for p in sorted(campaign_dir.glob("flight_*.parquet")):
        f, segs = _flight(p)
        assert f.bad_spans == [] and f.warnings == [], p
        for s in segs:
            assert s.problem is None and _check(f, s) == [], s.name
            n += 1
    assert n == 12


@pytest.fixture(scope="module")
def flight8(campaign_dir):
    """Flight 8 (five segments) as a DataFrame, its truth, and a writer of modified copies."""
    src = campaign_dir / "flight_008.parquet"
    df = read_flight(src, aircraft_dir=ADIR).data
    truth = json.loads((campaign_dir / "flight_008.truth.json").read_text())["segments"]

    def write(d, tmp_path):
        return _flight(write_flight(d, tmp_path / "flight_008.parquet", flight=8, aircraft="lca-like",
                                    sample_rate_hz=FS))
    return df, truth, write


def _in(df, t0, t1):
    return (df["time_s"] >= t0) & (df["time_s"] < t1)


@pytest.mark.parametrize("channel,value,words", [
    ("q_dps", 1e180, "17 samples beyond ±300 deg/s (up to 1e+180)"),  # a 0.2 s spike
    ("p2_deg", 1.2e182, "17 samples beyond ±60 deg (up to 1.2e+182)"),
    ("nz_g", -40.0, "17 samples beyond ±15 g (up to -40)"),
    ("alt_ft", 1e6, "17 samples outside [-2000, 80000] ft"),
])
def test_values_beyond_limits_fail_their_segment_only(flight8, tmp_path, channel, value, words):
    df, truth, write = flight8
    t0 = truth[2]["start_s"] + 2.0  # inside the third 3-2-1-1
    d = df.copy()
    d.loc[_in(d, t0, t0 + 0.2 + 1e-6), channel] = value
    f, segs = write(d, tmp_path)
    assert [s.name for s in segs] == [t["name"] for t in truth]
    (a, b, ch, why), = f.bad_spans
    assert ch == channel and words in why and a == pytest.approx(t0, abs=0.02)
    assert any(f"channel '{channel}': {why} from t=" in w for w in f.warnings)
    assert [s.problem is None for s in segs] == [True, True, False, True, True]
    o = analyse_segment(f, f.aircraft_def, segs[2], settings=Settings(), timer=Timer())
    assert {e.status for e in o.result.estimates} == {f"bad data: channel '{channel}': {why} from t={a:.3f} s "
                                                     f"to t={b:.3f} s"}
    assert all(e.margins.gm_db is None for e in o.result.estimates)
    assert segs[2].mach == pytest.approx(truth[2]["mach"], abs=0.01)  # the conditions leave bad samples out


def _freeze(d, channel, t0, t1):
    v = d[channel].to_numpy().copy()
    i = np.flatnonzero(_in(d, t0, t1).to_numpy())
    v[i] = v[i[0]]
    d[channel] = v


@pytest.mark.parametrize("change,words", [
    (lambda d, t0: _freeze(d, "q_dps", t0, t0 + 2.0), "channel 'q_dps': frozen at"),
    (lambda d, t0: _freeze(d, "q_dps", t0 - 1.0, t0), "channel 'q_dps': frozen at"),  # on the stick's plateau
    (lambda d, t0: _freeze(d, "nz_g", t0, t0 + 2.0), "channel 'nz_g': frozen at"),
    (lambda d, t0: _freeze(d, "p2_deg", t0, t0 + 2.0), "channel 'p2_deg': frozen at"),
    (lambda d, t0: _freeze(d, "p1_deg", t0, t0 + 2.0), "channel 'p1_deg': frozen at"),
    (lambda d, t0: d.__setitem__("q_dps", np.deg2rad(d["q_dps"])), "rad/s instead of deg/s"),
    (lambda d, t0: d.__setitem__("nz_g", d["nz_g"] - 1.0), "channel 'nz_g': mean"),
    # a channel logged with its sign reversed (a rate gyro mounted backwards used to clear a test point)
    (lambda d, t0: d.__setitem__("q_dps", -d["q_dps"]), "channel 'q_dps': from t="),
    (lambda d, t0: d.__setitem__("nz_g", 2.0 - d["nz_g"]), "channel 'nz_g': from t="),
    (lambda d, t0: d.__setitem__("p1_deg", -d["p1_deg"]), "channel 'p1_deg': from t="),
])
def test_window_checks_on_a_campaign_log(flight8, tmp_path, change, words):
    df, truth, write = flight8
    d = df.copy()
    change(d, truth[1]["start_s"] + 2.0)  # 2 s across the end of the "3" of the second 3-2-1-1 (units: everywhere)
    f, segs = write(d, tmp_path)
    assert [s.name for s in segs] == [t["name"] for t in truth]
    reasons = [_check(f, s) for s in segs]
    local = "frozen" in words
    assert [bool(r) for r in reasons] == ([False, True, False, False, False] if local else [True] * 5)
    for r, s in zip(reasons, segs):
        if r:
            assert r[0].startswith(f"{f.path}: ") and words in r[0], r
            assert f" s to t=" in r[0] and s.win_start_s - 0.02 <= float(r[0].split("from t=")[1].split(" s")[0])

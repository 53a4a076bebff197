"""Property tests (hypothesis, the reproducible profile of conftest.py): a corrupted log never raises
an unhandled exception and never yields a usable margin for a segment whose data was destroyed; the
margins of random stable and unstable loops flip closed-loop stability when applied."""
import csv
import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.errors import MarginsError
from pipeline.io.flightlog import write_flight
from pipeline.run import run_flight

ROOT = Path(__file__).resolve().parents[1]
ADIR = ROOT / "configs" / "aircraft"
CHANNELS = ("p1_deg", "p2_deg", "q_dps", "nz_g", "stick_pitch")


@pytest.fixture(scope="module")
def flight10(campaign_dir):
    t = pq.read_table(campaign_dir / "flight_010.parquet")
    truth = json.loads((campaign_dir / "flight_010.truth.json").read_text())["segments"][0]
    return t.to_pandas(), truth


corruptions = st.sampled_from(["nan", "inf", "huge", "frozen", "drop"])


@settings(max_examples=20)
@given(kind=corruptions, channel=st.sampled_from(CHANNELS), start=st.floats(0.05, 0.85),
       length=st.floats(0.05, 0.6))
def test_a_destroyed_segment_never_gives_a_usable_margin(flight10, tmp_path_factory, kind, channel, start, length):
    df, truth = flight10
    df = df.copy()
    a = truth["start_s"] + start * (truth["end_s"] - truth["start_s"])  # inside the 3-2-1-1
    span = (df.time_s >= a) & (df.time_s <= a + length * (truth["end_s"] - truth["start_s"]))
    if kind == "nan":
        df.loc[span, channel] = np.nan
    elif kind == "inf":
        df.loc[span, channel] = np.inf
    elif kind == "huge":
        df.loc[span, channel] = 1e180
    elif kind == "frozen":
        df.loc[span, channel] = float(df.loc[span, channel].iloc[0])
    else:
        df = df.loc[~span].reset_index(drop=True)
    d = tmp_path_factory.mktemp("corrupt")
    write_flight(df, d / "flight_010.parquet", flight=10, aircraft="lca-like", sample_rate_hz=80.0)
    try:
        run_flight(10, data_dir=d, out_dir=d / "out", aircraft_dir=ADIR, report=False)
    except MarginsError:
        return  # refused as a whole, with a message: fine
    rows = list(csv.DictReader(open(d / "out" / "flight_010" / "margins.csv")))
    hit = [r for r in rows if float(r["start_s"]) <= a <= float(r["end_s"]) + 0.5]
    for r in hit:
        # a non-finite, absurd or missing span destroys the segment; a frozen channel destroys the
        # methods that read it (Method I: P1, P2; Methods II and III: P2, q, Nz)
        used = {"I": {"p1_deg", "p2_deg"}}.get(r["method"], {"p2_deg", "q_dps", "nz_g"})
        if kind != "frozen" or channel in used:
            assert not r["status"].startswith(("ok", "on bound", "extrapolated")), (kind, channel, r["status"])


def _cl_stable(loop, k) -> bool:
    import control as ct

    return bool(np.all(np.real(ct.poles(ct.feedback(k * loop, 1))) < 0))


@settings(max_examples=40)
@given(k=st.floats(0.2, 60.0), p1=st.one_of(st.floats(-2.0, -0.05), st.floats(0.05, 3.0)),  # not at the origin
       p2=st.floats(0.3, 8.0), p3=st.floats(0.3, 8.0), z=st.floats(0.2, 5.0))
def test_margins_of_random_loops_flip_closed_loop_stability_when_applied(k, p1, p2, p3, z):
    """Raising (lowering) the gain of a stable closed loop by just more than gm_db (gm_lower_db) makes it
    unstable, by just less keeps it stable: the margins are the distances to the stability boundary."""
    import control as ct

    from pipeline import stability_margins

    loop = ct.tf([k, k * z], np.polymul(np.polymul([1.0, p1], [1.0, p2]), [1.0, p3]))
    m = stability_margins(loop)
    assert m.closed_loop_stable == _cl_stable(loop, 1.0)
    if not m.closed_loop_stable:
        assert "closed loop unstable" in m.status
        return
    eps = 0.02  # dB
    if np.isfinite(m.gm_db):
        assert m.gm_db > 0
        assert _cl_stable(loop, 10 ** ((m.gm_db - eps) / 20)) and not _cl_stable(loop, 10 ** ((m.gm_db + eps) / 20))
    if np.isfinite(m.gm_lower_db):
        assert m.gm_lower_db < 0
        assert _cl_stable(loop, 10 ** ((m.gm_lower_db + eps) / 20))
        assert not _cl_stable(loop, 10 ** ((m.gm_lower_db - eps) / 20))


# --------------------------------------------------------------------------- sign reversals and NaN settings (issue 24)

@pytest.mark.slow  # a flight run per example
@settings(max_examples=6)
@given(channel=st.sampled_from(("q_dps", "nz_g", "p1_deg")), gain=st.floats(0.5, 2.0))
def test_a_channel_logged_with_its_sign_reversed_never_clears(flight10, tmp_path_factory, channel, gain):
    """A rate gyro mounted backwards (q), an accelerometer upside down (Nz), P1 with the wrong sign: whatever the
    scale, the test point is never cleared (a reversed q used to clear flight 10)."""
    df, truth = flight10
    df = df.copy()
    trim = float(df[channel].median()) if channel == "nz_g" else 0.0  # Nz reversed about its 1 g trim
    df[channel] = trim - gain * (df[channel] - trim)
    d = tmp_path_factory.mktemp("reversed")
    write_flight(df, d / "flight_010.parquet", flight=10, aircraft="lca-like", sample_rate_hz=80.0)
    try:
        run_flight(10, data_dir=d, out_dir=d / "out", aircraft_dir=ADIR, report=False)
    except MarginsError:
        return
    rows = list(csv.DictReader(open(d / "out" / "flight_010" / "margins.csv")))
    head = [r for r in rows if (r["source"], r["method"]) == ("flight", "IV")]
    assert head and all(r["verdict"] != "cleared" for r in head), [(r["status"], r["verdict"]) for r in head]


NUMERIC_SETTINGS = [("requirement", "gm_db_min"), ("requirement", "gm_lower_db_max"), ("requirement", "pm_deg_min"),
                    ("data", "q_max_dps"), ("data", "frozen_min_s"), ("data", "q_model_min_frac"),
                    ("data", "sign_min_corr"), ("methods.iv", "prior_scatter"), ("methods.iv", "bound_factor"),
                    ("methods.iv", "prior_alpha"), ("methods", "q_cutoff_db"), ("segments", "pre_s"),
                    ("segments", "post_s"), ("quality", "f_gc_hz")]


@settings(max_examples=25)
@given(where=st.sampled_from(NUMERIC_SETTINGS), value=st.sampled_from(["nan", "inf", "-inf", "+nan"]))
def test_a_non_finite_setting_is_refused_at_load(tmp_path_factory, where, value):
    """Every number of the settings is finite: a NaN or infinite value is refused when the file loads, the file
    and key named (a NaN requirement used to clear every test point)."""
    from pipeline.errors import SettingsError
    from pipeline.settings import load_settings

    table, key = where
    p = tmp_path_factory.mktemp("nan") / "settings.toml"
    p.write_text(f"[{table}]\n{key} = {value}\n", encoding="utf-8")
    with pytest.raises(SettingsError) as exc:
        load_settings(p)
    assert str(p) in str(exc.value) and key in str(exc.value)


def test_the_verdict_refuses_a_non_finite_requirement():
    from pipeline.estimate.clearance.verdict import RequirementConfig, verdict

    r = RequirementConfig.model_construct(gm_db_min=float("nan"), gm_lower_db_max=-6.0, pm_deg_min=45.0)
    with pytest.raises(ValueError, match="gm_db_min is not a finite number"):
        verdict(usable=True, status="ok", gm_db=10.0, gm_lower_db=-9.0, pm_deg=60.0, zone_passed=True, requirement=r)

"""The campaign overview's numbers (pipeline.results.overview): the campaign verdict in words, what is new,
one row per test point with the headline method's flight-data verdict, links into the flight reports,
the failures in words."""
import csv
import math

import pytest

from pipeline.results.overview import (FlightState, build_overview as _build, dynamic_pressure_kpa,
                                     normalised_margin, RowMargins, report_link, segment_anchor)
from pipeline.estimate.clearance.verdict import HEADLINE_METHOD, RequirementConfig
from campaign_cases import store_verdict
from pipeline.results.table import CSV_COLUMNS

REQ = RequirementConfig()
WHY_OK = ("upper gain margin 10.00 dB ≥ 6.00 dB, lower gain margin -8.00 dB ≤ -6.00 dB, phase margin 60.00° ≥ 45.00°, "
          "outside the exclusion zone")
WHY_LOW = "lower gain margin -3.90 dB, the requirement is ≤ -6.00 dB"


def _row(flight, segment, source, method, *, gm="10.00", gml="-8.00", pm="60.00", verdict="cleared", why=WHY_OK,
         mach="0.546", alt="12000", gear="false", status="ok"):
    r = dict.fromkeys(CSV_COLUMNS, "")
    r.update(flight=str(flight), segment=segment, start_s="57.344", end_s="64.479", mach=mach, alt_ft=alt,
             gear_down=gear, source=source, method=method, gm_db=gm, gm_lower_db=gml, pm_deg=pm,
             linear_gm_db="9.93", linear_pm_deg="64.61", linear_gm_lower_db="-9.54", status=status,
             verdict=verdict, verdict_reason=why)
    return r


def _segment(flight, segment, *, mach="0.546", alt="12000", gear="false", **flight_head):
    """The eight rows of a segment; the flight-data Method III and IV rows take ``flight_head``; I, II are noisy."""
    cond = dict(mach=mach, alt=alt, gear=gear)
    out = []
    for source in ("flight", "replay"):
        for method in ("I", "II", "III", "IV"):
            if source == "flight" and method in ("III", "IV"):
                out.append(_row(flight, segment, source, method, **cond, **flight_head))
            elif method in ("III", "IV"):  # the replay is cleared, whatever the flight data say
                out.append(_row(flight, segment, source, method, gm="9.88", gml="-9.52", pm="64.99", **cond))
            else:
                out.append(_row(flight, segment, source, method, gm="2.71", gml="-2.05", pm="15.30",
                                verdict="not cleared", why="no usable margin: noisy", status="noisy", **cond))
    return out


def _write(out, rows):
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "campaign.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=["flight"] + CSV_COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def build_overview(out, states, **kw):
    store_verdict(out, states)
    return _build(out, states, **kw)


def _state(n, change="added", status="ok", *, stage=None, kind=None, message=None, report=True):
    return FlightState(n, f"flight_{n:03d}.parquet", change, status, stage, kind,
                       message or f"flight {n:3d}: 2 segments, 12 margin rows, 0 failed, 7.0 s",
                       f"flight_{n:03d}/report.html" if report else None)


@pytest.fixture
def campaign(tmp_path):
    """Flights 6 (two test points, the second not cleared), 7 (one, cleared, up to date), 11 (failed)."""
    rows = (_segment(6, "F6_seg1") + _segment(6, "F6_seg2", gm="15.95", gml="-3.90", pm="66.27",
                                               verdict="not cleared", why=WHY_LOW, alt="27000", mach="0.521")
            + _segment(7, "F7_seg1", gear="true", alt="4000", mach="0.447"))
    _write(tmp_path, rows)
    states = [_state(6, "changed"), _state(7, "unchanged"),
              _state(11, "added", "failed", stage="read", kind="flight log", report=False,
                     message="flight  11: FAILED at read: flight_011.parquet: no column 'q' (pitch rate)")]
    return tmp_path, states


def test_verdict_words_new_and_failed(campaign):
    out, states = campaign
    o = build_overview(out, states, requirement=REQ)
    assert o.verdict == "NOT CLEARED"
    assert o.headline == "NOT CLEARED: 1 flight failed (its test points unknown); 1 of 3 test points not cleared"
    assert o.counts == {"cleared": 2, "not cleared": 1}
    assert (o.new.added, o.new.changed, o.new.unchanged, o.new.failed, o.new.run) == ([11], [6], [7], [11], [6, 11])
    assert [(f.state.flight, f.n_points, f.n_cleared) for f in o.flights] == [(6, 2, 1), (7, 1, 1), (11, 0, 0)]
    # each flight's verdict as campaign.json stores it (the failed one has none: "failed")
    assert [f.verdict for f in o.flights] == ["not cleared", "cleared", "failed"]


def test_a_failed_flight_in_the_failures_with_its_reason(campaign):
    out, states = campaign
    (f,) = build_overview(out, states, requirement=REQ).failures
    assert (f.flight, f.log, f.stage, f.kind, f.report) == (11, "flight_011.parquet", "read", "flight log", None)
    assert f.reason == "flight_011.parquet: no column 'q' (pitch rate)"  # without the log row's prefix


def test_one_row_per_test_point_with_the_headline_verdict_and_link(campaign):
    out, states = campaign
    o = build_overview(out, states, requirement=REQ)
    assert [(p.flight, p.segment) for p in o.points] == [(6, "F6_seg1"), (6, "F6_seg2"), (7, "F7_seg1")]
    p = o.points[1]
    assert (p.mach, p.alt_ft, p.gear_down) == (0.521, 27000.0, False)
    assert p.flight_head == RowMargins(15.95, -3.90, 66.27, "ok")
    assert (p.replay_head.gm_db, p.replay_head.gm_lower_db, p.replay_head.pm_deg) == (9.88, -9.52, 64.99)
    assert (p.linear.gm_db, p.linear.gm_lower_db, p.linear.pm_deg) == (9.93, -9.54, 64.61)
    # the flight-data headline (Method IV) verdict decides, though the replay's is "cleared"
    assert (p.verdict, p.verdict_reason) == ("not cleared", WHY_LOW)
    assert p.link == "flight_006/report.html#seg-F6_seg2"
    assert o.points[2].gear_down is True and o.points[2].link == "flight_007/report.html#seg-F7_seg1"
    assert [(q.segment, q.verdict_reason) for q in o.not_cleared] == [("F6_seg2", WHY_LOW)]
    assert p.normalised == pytest.approx(3.90 / 6.0)
    assert p.q_kpa == pytest.approx(dynamic_pressure_kpa(0.521, 27000.0))


def test_all_cleared(tmp_path):
    _write(tmp_path, _segment(6, "F6_seg1") + _segment(6, "F6_seg2") + _segment(8, "F8_seg1"))
    o = build_overview(tmp_path, [_state(6), _state(8, "forced")], requirement=REQ)
    assert (o.verdict, o.headline) == ("CLEARED", "CLEARED: all 3 test points of 2 flights cleared")
    assert o.failures == [] and o.not_cleared == [] and o.new.forced == [8]


def test_no_flight_head_row_no_report_and_a_failed_flights_old_rows(tmp_path):
    rows = [r for r in _segment(6, "F6_seg1") if not (r["source"] == "flight" and r["method"] == HEADLINE_METHOD)]
    _write(tmp_path, rows + _segment(9, "F9_seg1"))
    states = [_state(6, report=False), _state(9, "changed", "failed", stage="report", kind="report error",
                                              report=False, message="flight   9: FAILED at report: no Pango")]
    o = build_overview(tmp_path, states, requirement=REQ)
    p6, p9 = o.points
    assert p6.flight_head is None and p6.link is None and p6.normalised is None
    assert (p6.verdict, p6.verdict_reason) == ("not cleared", f"no Method {HEADLINE_METHOD} estimate on flight data")
    assert p9.flight_failed and not p6.flight_failed
    # the failed flight's old rows are shown, but its test points are not counted: they are unknown
    assert o.headline == "NOT CLEARED: 1 flight failed (its test points unknown); 1 of 1 test point not cleared"
    assert o.failures[0].reason == "no Pango"


def test_link_without_a_state_only_to_an_existing_report(tmp_path):
    _write(tmp_path, _segment(6, "F6_seg1") + _segment(7, "F7 seg/1"))
    (tmp_path / "flight_007").mkdir()
    (tmp_path / "flight_007" / "report.html").write_text("<html></html>")
    p6, p7 = build_overview(tmp_path, [], requirement=REQ).points
    assert p6.link is None
    assert p7.link == "flight_007/report.html#seg-F7%20seg%2F1"  # the segment name quoted


def test_no_campaign_table(tmp_path):
    o = build_overview(tmp_path, [_state(6, "unchanged")], requirement=REQ)
    assert o.points == [] and o.headline == "NOT CLEARED: no test point in 1 flight"


def test_dynamic_pressure_and_normalised_margin():
    # sea level, ISA: rho 1.225 kg/m^3, a 340.29 m/s
    assert dynamic_pressure_kpa(1.0, 0.0) == pytest.approx(0.5 * 1.225 * 340.294 ** 2 / 1000, rel=1e-4)
    assert dynamic_pressure_kpa(None, 0.0) is None
    assert normalised_margin(RowMargins(12.0, -9.0, 90.0), REQ) == pytest.approx(1.5)
    assert normalised_margin(RowMargins(12.0, None, 40.0), REQ) == pytest.approx(40 / 45)
    assert normalised_margin(RowMargins(None, None, None), REQ) is None
    assert not math.isnan(normalised_margin(RowMargins(3.0, -12.0, 50.0), REQ))


def test_anchor():
    assert segment_anchor("F8_seg1") == "seg-F8_seg1"
    assert report_link("flight_008/report.html", "F8_seg1") == "flight_008/report.html#seg-F8_seg1"


def _margins_csv(out, flight, rows):
    d = out / f"flight_{flight:03d}"
    d.mkdir(parents=True, exist_ok=True)
    with open(d / "margins.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS, lineterminator="\n", extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def test_fused_rows_in_campaign_csv_parquet_and_overview(tmp_path):
    """Two flights at one condition: one IV-fused row, its interval narrower than either member's."""
    import pandas as pd

    from pipeline.estimate.config import FusionConfig
    from pipeline.batch.records import write_campaign_table

    for n, seg, gm, pm in ((6, "F6_seg1", "10.00", "60.00"), (8, "F8_seg1", "10.40", "61.00")):
        rows = _segment(n, seg, gm=gm, pm=pm)
        for r in rows:
            r.update(ci_level="0.95", gm_db_lo=f"{float(r['gm_db']) - 0.98:.2f}", gm_db_hi=f"{float(r['gm_db']) + 0.98:.2f}",
                     pm_deg_lo=f"{float(r['pm_deg']) - 1.96:.2f}", pm_deg_hi=f"{float(r['pm_deg']) + 1.96:.2f}")
        _margins_csv(tmp_path, n, rows)
    write_campaign_table(tmp_path, [6, 8], fusion=FusionConfig(), requirement=RequirementConfig())
    table = list(csv.DictReader(open(tmp_path / "campaign.csv", encoding="utf-8")))
    fused = [r for r in table if r["method"] == "IV-fused"]
    assert len(table) == 2 * 8 + 1 and len(fused) == 1
    f = fused[0]
    assert (f["flight"], f["segment"], f["source"]) == ("6+8", "F6_seg1+F8_seg1", "flight")
    assert float(f["gm_db"]) == pytest.approx(10.20, abs=0.006)
    # sigma 0.5 dB each: the fused sigma is 0.5/sqrt(2) (the members agree within it, no widening)
    assert float(f["gm_db_hi"]) - float(f["gm_db_lo"]) == pytest.approx(2 * 1.96 * 0.5 / math.sqrt(2), abs=0.02)
    assert f["verdict"] == "cleared" and f["verdict_reason"].startswith("upper gain margin 10.20 dB ≥ 6.00 dB")
    pq = pd.read_parquet(tmp_path / "campaign.parquet")
    assert len(pq) == len(table) and pq["flight"].isna().sum() == 1 and pq["gm_db"].dtype == float
    o = build_overview(tmp_path, [_state(6), _state(8)], requirement=RequirementConfig())
    assert len(o.points) == 2 and [r["segment"] for r in o.fused] == ["F6_seg1+F8_seg1"]
    from pipeline.report.overview import render_overview

    html = render_overview(o, figs={})
    assert "Fused estimates" in html and "F6_seg1 + F8_seg1" in html and "IV-fused" in html


def test_the_identified_models_of_the_flights_reach_the_overview(tmp_path):
    """The overview reads each flight's identified model from its results.json (issue 23) into its test points
    and draws them; a missing or unreadable file leaves the points without one."""
    import json

    from pipeline.results.overview import identified_models
    from pipeline.report.fig_campaign import fig_identified_vs_condition

    d = tmp_path / "flight_008"
    d.mkdir()
    fit = {"identified": [{"name": "K_q", "ratio": 1.4, "ratio_lo": 1.3, "ratio_hi": 1.5, "table_sd": 0.5,
                           "table": 2.5}], "conflict": {"released": ["K_q"]}}
    seg = {"segment": {"name": "F8_seg1"}, "estimates": [
        {"source": "replay", "method": "IV", "fit": {"identified": [{"name": "K_q", "ratio": 1.0}]}},
        {"source": "flight", "method": "IV", "fit": fit}]}
    (d / "results.json").write_text(json.dumps({"segments": [seg]}))
    got = identified_models(tmp_path, 8)
    assert got == {"F8_seg1": ({"K_q": (1.4, 1.3, 1.5, pytest.approx(0.2))}, True)}
    assert identified_models(tmp_path, 9) == {}
    (d / "results.json").write_text("{not json")
    assert identified_models(tmp_path, 8) == {}
    fig = fig_identified_vs_condition([])
    assert len(fig.axes) == 6

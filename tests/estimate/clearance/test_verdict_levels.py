"""One rule at every level, from one table of cases (issue 26): estimate -> test point -> fused point -> flight ->
campaign, and what the report and the console show is the stored verdict, never one of their own.

:data:`CASES` is the table: one estimate's margins, interval, zone and qualifiers, with the verdict expected of
it as a test point's headline estimate and as a fused point (no zone checked there).  Every level above is
built from these cases and checked against what a flight-test engineer expects of it, written out here
independently of :func:`pipeline.estimate.clearance.verdict.level_verdict`.
"""
import itertools

import pytest

from pipeline.estimate.status import Issue, Status
from pipeline.estimate.clearance.verdict import (FAILED, HEADLINE_METHOD, RequirementConfig, campaign_verdict, flight_verdict,
                                       fused_verdict, point_verdict, verdict)

REQ = RequirementConfig()  # gm_db >= 6 dB, gm_lower_db <= -6 dB, pm_deg >= 45 deg
IV = {"gm_db": (8.0, 10.0), "gm_lower_db": (-10.0, -8.0), "pm_deg": (55.0, 65.0), "level": 0.95}

#: name: (margins and what else the estimate says, expected as a test point, expected as a fused point)
CASES = {
    "clean": (dict(), "cleared", "cleared"),
    "low pm": (dict(pm_deg=40.0, interval={**IV, "pm_deg": (38.0, 42.0)}), "not cleared", "not cleared"),
    "low gm": (dict(gm_db=5.0, interval={**IV, "gm_db": (4.0, 5.5)}), "not cleared", "not cleared"),
    "lower gm": (dict(gm_lower_db=-3.4, interval={**IV, "gm_lower_db": (-4.0, -3.0)}), "not cleared", "not cleared"),
    "pm straddles": (dict(pm_deg=46.0, interval={**IV, "pm_deg": (43.0, 49.0)}), "inconclusive", "inconclusive"),
    "on bound": (dict(issues=[Issue(Status.ON_BOUND, "K_q")]), "inconclusive", "inconclusive"),
    "off table": (dict(issues=[Issue(Status.OFF_TABLE, "K_q 1.4x")]), "inconclusive", "inconclusive"),
    "extrapolated": (dict(issues=[Issue(Status.EXTRAPOLATED, "wpc 0.05 Hz")]), "cleared", "cleared"),
    "in the zone": (dict(zone_passed=False, zone_metric=0.8), "not cleared", "cleared"),
    "unusable": (dict(usable=False, status="noisy: 9 gain crossings"), "not cleared", None),
}


def _estimate(case, *, zone=True):
    kw, *_ = CASES[case]
    d = dict(usable=True, status="ok", gm_db=9.0, gm_lower_db=-9.0, pm_deg=60.0, interval=IV, zone_passed=True,
             requirement=REQ)
    d.update(kw)
    if not zone:
        return fused_verdict(**{k: v for k, v in d.items() if k not in ("usable", "zone_passed", "zone_metric")})
    return verdict(**d)


def _point(case):
    """A test point whose headline estimate is ``case``, its Method III estimate the opposite verdict and the
    replay cleared: only the headline on flight data counts."""
    head = _estimate(case)
    other = ("not cleared", "x") if head[0] == "cleared" else ("cleared", "y")
    return point_verdict([("replay", HEADLINE_METHOD, "cleared", "r"), ("flight", "III", *other),
                          ("flight", HEADLINE_METHOD, *head)])


def _expect(words):
    """What a flight (or a campaign) is, from its members' verdicts, as the engineer reads it: nothing known to
    be cleared (no member, one not cleared, one failed) is not cleared; every one cleared is cleared."""
    words = list(words)
    if not words or "not cleared" in words or FAILED in words:
        return "not cleared"
    return "cleared" if set(words) == {"cleared"} else "inconclusive"


@pytest.mark.parametrize("case", CASES)
def test_the_estimate_the_test_point_and_the_fused_point(case):
    _, as_point, as_fused = CASES[case]
    assert _estimate(case)[0] == as_point
    assert _point(case)[0] == as_point
    if as_fused is not None:
        v, why = _estimate(case, zone=False)
        assert v == as_fused
        assert v != "cleared" or "the exclusion zone not checked here" in why  # never claimed for a fused point
    assert point_verdict([("flight", "III", "cleared", "ok")]) == (
        "not cleared", f"no Method {HEADLINE_METHOD} estimate on flight data")


#: flights made of the cases: every pair of cases, and each case alone, and a flight without a test point
FLIGHTS = [()] + [(c,) for c in CASES] + list(itertools.combinations(CASES, 2))


@pytest.mark.parametrize("cases", FLIGHTS, ids=lambda c: "+".join(c) or "empty")
def test_the_flight(cases):
    points = [(f"F1_seg{i + 1}", _point(c)[0]) for i, c in enumerate(cases)]
    a = flight_verdict(points)
    assert a.verdict == _expect(CASES[c][1] for c in cases)
    assert a.members == dict(points) and sum(a.counts.values()) == len(cases)
    assert a.headline.startswith(a.verdict.upper() + ": ")
    bad = [n for n, v in points if v != "cleared"]
    assert all(n in a.reason for n in bad)  # every test point not cleared is named


@pytest.mark.parametrize("n_flights", [1, 3])
def test_the_campaign_over_the_flights(n_flights):
    """Campaigns of ``n_flights`` flights drawn from :data:`FLIGHTS`, and each with a failed flight beside."""
    flights = [flight_verdict((f"F{k}_seg{i}", _point(c)[0]) for i, c in enumerate(cs)) for k, cs in enumerate(FLIGHTS)]
    for chosen in itertools.islice(itertools.combinations(range(len(flights)), n_flights), 0, None, 7):
        got = campaign_verdict({k: flights[k] for k in chosen})
        assert got.verdict == _expect(flights[k].verdict for k in chosen)
        assert got.members == {str(k): flights[k].verdict for k in chosen}
        assert got.counts == {w: sum(flights[k].counts.get(w, 0) for k in chosen)
                              for w in {w for k in chosen for w in flights[k].counts}}
        failed = campaign_verdict({**{k: flights[k] for k in chosen}, 999: None})
        assert failed.verdict == "not cleared" and failed.members["999"] == FAILED
        assert "1 flight failed" in failed.reason
    assert campaign_verdict({}).verdict == "not cleared"


@pytest.mark.parametrize("flights, expected", [
    ({1: ["cleared"]}, "CLEARED: the test point of 1 flight cleared"),
    ({1: ["cleared"] * 20, 2: ["cleared"] * 18, 3: None, 4: None, 5: []},
     "NOT CLEARED: 2 flights failed (their test points unknown); flight 5 has no test point"),
    ({1: ["cleared"] * 38, 2: None, 3: None},
     "NOT CLEARED: 2 flights failed (their test points unknown); all 38 test points of the other flights cleared"),
    ({1: ["cleared"] * 37 + ["not cleared"] * 3}, "NOT CLEARED: 3 of 40 test points not cleared"),
    ({1: ["cleared"] * 10, 2: ["inconclusive"] * 2}, "INCONCLUSIVE: 2 of 12 test points inconclusive"),
    ({1: ["cleared"] * 9 + ["not cleared"], 2: ["inconclusive"] * 2, 3: None},
     "NOT CLEARED: 1 flight failed (its test points unknown); 1 of 12 test points not cleared; "
     "2 of 12 test points inconclusive"),
    ({1: [], 2: []}, "NOT CLEARED: no test point in 2 flights"),
])
def test_the_campaign_in_words(flights, expected):
    agg = {n: None if v is None else flight_verdict((f"s{i}", w) for i, w in enumerate(v)) for n, v in flights.items()}
    assert campaign_verdict(agg).headline == expected


def test_the_report_and_the_console_render_the_stored_verdict(run8):
    """Page 1 and the console's last line say ``results.verdict``: a stored verdict changed shows changed (a
    renderer deciding its own would not follow)."""
    from pipeline.console import flight_verdict_lines
    from pipeline.report.front import verdict_summary
    from pipeline.results.build import flight_verdict_of

    results = run8.results
    assert results.verdict == flight_verdict_of(results.segments)  # what was stored is the rule's
    edited = results.model_copy(update={"verdict": results.verdict.model_copy(
        update={"verdict": "inconclusive", "reason": "stored words"})})
    assert verdict_summary(edited)["headline"] == "INCONCLUSIVE: stored words"
    assert flight_verdict_lines(edited, where="x")[-1].startswith(f"flight {results.flight}: INCONCLUSIVE: ")

"""Fusion (pipeline.fusion.fuse): manoeuvres at the same condition give one estimate with its interval;
the interval covers the truth at its level and shrinks like 1/sqrt(n); disagreement widens it, in words."""
import csv
import io
import math
import random

import pytest

from pipeline.fusion.table import fused_rows
from pipeline.fusion.fuse import (FUSED_COLUMNS, ManoeuvreEstimate, estimates_from_rows, fuse, group,
                                   inverse_variance, usable_status, z_of)
from pipeline.estimate.config import FusionConfig
from pipeline.results.table import CSV_COLUMNS

CI = ["gm_db_lo", "gm_db_hi", "gm_lower_db_lo", "gm_lower_db_hi", "pm_deg_lo", "pm_deg_hi", "ci_level"]
Z95 = z_of(0.95)
CFG = FusionConfig()


def _est(flight, seg, *, mach=0.5, alt=10000.0, gear=False, gm=10.0, gm_s=1.0, gml=None, gml_s=1.0, pm=None,
         pm_s=5.0, level=0.95, usable=True, qualifiers=()):
    """An estimate whose intervals are symmetric, of standard deviation ``*_s`` (None: no interval)."""
    def ci(x, s):
        return (None, None) if x is None or s is None else (x - Z95 * s, x + Z95 * s)

    (a, b), (c, d), (e, f) = ci(gm, gm_s), ci(gml, gml_s), ci(pm, pm_s)
    return ManoeuvreEstimate(flight, f"F{flight}_seg{seg}", mach, alt, gear, usable, gm, a, b, gml, c, d, pm, e, f,
                             level, tuple(qualifiers))


def test_config_defaults_and_strictness():
    assert (CFG.enabled, CFG.method, CFG.source, CFG.mach_tol, CFG.alt_tol_ft, CFG.min_manoeuvres) == (
        True, "IV", "flight", 0.02, 1000.0, 2)
    with pytest.raises(ValueError):
        FusionConfig(source="sim")
    with pytest.raises(ValueError):
        FusionConfig(mach_tol=-0.1)


def test_two_equal_sigmas_fuse_to_the_mean_with_sigma_over_sqrt2():  # (a)
    (p,) = fuse([_est(6, 1, gm=10.0, gm_s=1.0), _est(8, 3, gm=11.0, gm_s=1.0, mach=0.51)], config=CFG)
    assert p.gm_db == pytest.approx(10.5)
    assert (p.gm_db_hi - p.gm_db_lo) / (2 * Z95) == pytest.approx(1 / math.sqrt(2))
    assert (p.segments, p.flights, p.n) == (("F6_seg1", "F8_seg3"), (6, 8), 2)
    assert (p.level, p.note, p.status, p.method, p.source) == (0.95, "", "ok", "IV", "flight")
    assert (p.mach, p.alt_ft) == (pytest.approx(0.505), 10000.0)
    assert p.gm_lower_db is None and p.pm_deg is None  # missing in every member: nothing, silently
    mean, sigma, birge = inverse_variance([1.0, 3.0], [1.0, 2.0])  # weights 1 and 1/4
    assert (mean, sigma, birge) == (pytest.approx(1.4), pytest.approx(math.sqrt(0.8)), pytest.approx(math.sqrt(0.8)))


def test_grouping_respects_the_tolerances_and_the_gear():  # (b)
    es = [_est(6, 1, mach=0.500), _est(6, 2, mach=0.520), _est(7, 1, mach=0.530, alt=10500.0),  # 0.53 > 0.50 + 0.02
          _est(7, 2, mach=0.505, alt=11000.0), _est(7, 3, mach=0.515, alt=11001.0),  # +1000 ft in, +1001 ft out
          _est(8, 1, mach=0.500, gear=True)]  # the gear differs
    names = [tuple(e.segment for e in g) for g in group(es, config=CFG)]
    assert names == [("F6_seg1", "F7_seg2", "F6_seg2"), ("F7_seg3", "F7_seg1"), ("F8_seg1",)]
    assert [tuple(e.segment for e in g) for g in group(reversed(es), config=CFG)] == names  # order-free
    pts = fuse(es, config=CFG)
    assert [p.segments for p in pts] == [("F6_seg1", "F6_seg2", "F7_seg2"), ("F7_seg1", "F7_seg3")]  # n >= 2
    narrow = FusionConfig(mach_tol=0.0, alt_tol_ft=0.0)
    assert [len(g) for g in group(es, config=narrow)] == [1, 1, 1, 1, 1, 1]
    assert fuse(es, config=FusionConfig(enabled=False)) == []
    unusable = [_est(6, 1), _est(6, 2, usable=False)]
    assert fuse(unusable, config=CFG) == []  # the unusable one is not a member


def test_monte_carlo_coverage_and_rms_fall_like_one_over_sqrt_n():  # (c)
    # The Birge widening makes the interval conservative: for consistent members its coverage is about
    # 0.962 for n = 2 ... 8 (0.95 for n = 1), so with 2000 repetitions it lies within 0.93-0.97 for most
    # seeds (seeds 0-11 all pass; 20240611 gives 0.9705 at n = 4).  The interval without the widening
    # (sigma / sqrt(n)) covers 0.95.
    rng, truth, sigma, reps = random.Random(0), 8.0, 1.5, 2000
    cfg = FusionConfig(min_manoeuvres=1)
    for n in (1, 2, 4, 8):
        covered, nominal, sq = 0, 0, 0.0
        for _ in range(reps):
            es = [_est(6, i + 1, gm=rng.gauss(truth, sigma), gm_s=sigma) for i in range(n)]
            (p,) = fuse(es, config=cfg)
            covered += p.gm_db_lo <= truth <= p.gm_db_hi
            nominal += abs(p.gm_db - truth) <= Z95 * sigma / math.sqrt(n)
            sq += (p.gm_db - truth) ** 2
        assert 0.93 <= covered / reps <= 0.97, (n, covered / reps)
        assert 0.93 <= nominal / reps <= 0.97 and nominal <= covered, (n, nominal / reps)
        assert math.sqrt(sq / reps) == pytest.approx(sigma / math.sqrt(n), rel=0.10), n


def test_inconsistent_members_widen_the_interval_and_say_so():  # (d)
    (p,) = fuse([_est(6, 1, gm=10.0, pm=50.0), _est(6, 2, gm=14.0, pm=51.0)], config=CFG)
    birge = abs(14.0 - 10.0) / math.sqrt(2)  # chi2 = 2 * 2^2 / 1 on one degree of freedom
    assert (p.gm_db_hi - p.gm_db_lo) / (2 * Z95) == pytest.approx(birge / math.sqrt(2))
    assert "gm_db: the manoeuvres disagree more than their intervals allow: interval widened by ×2.83" in p.note
    assert "pm_deg" not in p.note  # consistent: not widened
    assert (p.pm_deg_hi - p.pm_deg_lo) / (2 * Z95) == pytest.approx(5.0 / math.sqrt(2))


def test_missing_intervals_and_margins():  # (e)
    es = [_est(6, 1, gm=10.0, gml=-8.0, pm=60.0), _est(6, 2, gm=10.4, gm_s=None, gml=None, pm=61.0),
          _est(6, 3, gm=10.2, gml=-8.4, pm=62.0, pm_s=None, qualifiers=("on bound",))]
    (p,) = fuse(es, config=CFG)
    assert p.gm_db == pytest.approx(10.1)  # the member without an interval is skipped
    assert p.gm_lower_db == pytest.approx(-8.2)
    assert p.pm_deg == pytest.approx(60.5)
    assert "gm_db: fused from 2 of 3 manoeuvres (1 without an interval, skipped)" in p.note
    assert "gm_lower_db: fused from 2 of 3 manoeuvres (1 without the margin)" in p.note
    assert p.status == "on bound: F6_seg3"
    (q,) = fuse([_est(6, 1, gm_s=None), _est(6, 2, gm_s=None)], config=CFG)
    assert q.gm_db is None and q.gm_db_lo is None and q.level == 0.95
    assert q.note == "gm_db: not fused, no manoeuvre gives an interval"


def _row(flight, seg, *, method="IV", source="flight", status="ok", gm="10.00", lo="8.04", hi="11.96", level="0.95"):
    r = dict.fromkeys(["flight"] + CSV_COLUMNS + CI, "")
    r.update(flight=str(flight), segment=f"F{flight}_seg{seg}", mach="0.546", alt_ft="12000", gear_down="false",
             source=source, method=method, gm_db=gm, gm_lower_db="NaN", pm_deg="NaN", status=status, gm_db_lo=lo,
             gm_db_hi=hi, ci_level=level)
    return r


def test_rows_in_and_out():  # (f) and the reading of campaign.csv rows
    assert usable_status("ok") and usable_status("on bound: z_h2; extrapolated: gm_db at 3.010 Hz outside 0.1–2.5 Hz")
    assert not usable_status("noisy: 15 gain and 29 phase crossings; on bound: K_nz")
    assert not usable_status("") and not usable_status("okay")
    rows = [_row(6, 1, status="extrapolated: gm_db at 3.010 Hz outside 0.10–2.55 Hz"),
            _row(8, 3, gm="12.00", lo="10.04", hi="13.96"), _row(8, 4, status="noisy: 9 gain crossings"),
            _row(8, 3, method="III"), _row(8, 3, source="replay"), {**_row(9, 1), "mach": "NaN"}]
    es = estimates_from_rows(rows, config=CFG)
    assert [(e.segment, e.usable, e.qualifiers) for e in es] == [
        ("F6_seg1", True, ("extrapolated",)), ("F8_seg3", True, ()), ("F8_seg4", False, ())]
    assert es[0].gm_lower_db is None and es[0].gm_db_lo == 8.04 and es[0].level == 0.95
    assert len(estimates_from_rows(rows, config=CFG, usable=lambda s: True)) == 3
    (r,) = fused_rows(fuse(es, config=CFG))
    assert set(r) <= set(["flight"] + CSV_COLUMNS + CI) and list(r) == FUSED_COLUMNS
    assert (r["flight"], r["segment"], r["source"], r["method"]) == ("6+8", "F6_seg1+F8_seg3", "flight", "IV-fused")
    assert (r["gm_db"], r["gm_db_lo"], r["gm_db_hi"], r["gm_lower_db"]) == ("11.00", "9.04", "12.96", "NaN")
    assert (r["mach"], r["alt_ft"], r["gear_down"], r["status"]) == ("0.546", "12000", "false", "extrapolated: F6_seg1")
    assert "interval widened by ×1.41" in r["verdict_reason"] and r["verdict"] == "" and r["start_s"] == ""
    buf = io.StringIO()
    csv.DictWriter(buf, fieldnames=FUSED_COLUMNS, lineterminator="\n").writerows([r])
    assert next(csv.DictReader(io.StringIO(buf.getvalue()), fieldnames=FUSED_COLUMNS)) == r


def test_the_design_tables_prior_is_counted_once():  # (g)
    # n posteriors, each the same prior N(m0, s0) times its own likelihood N(x_i, v): the fused estimate
    # must be the posterior of all the likelihoods with the prior once, not n times
    m0, s0, v = 40.0, 4.0, 1.0
    xs = [43.0, 44.0, 42.5, 43.5]
    post_var = 1.0 / (1.0 / v + 1.0 / s0 ** 2)
    posts = [post_var * (x / v + m0 / s0 ** 2) for x in xs]
    mean, sd, _ = inverse_variance(posts, [math.sqrt(post_var)] * len(xs), [(m0, s0)] * len(xs))
    exact_var = 1.0 / (len(xs) / v + 1.0 / s0 ** 2)
    assert mean == pytest.approx(exact_var * (sum(xs) / v + m0 / s0 ** 2), rel=1e-12)
    assert sd == pytest.approx(math.sqrt(exact_var), rel=1e-12)  # the members agree: no Birge widening
    naive, _, _ = inverse_variance(posts, [math.sqrt(post_var)] * len(xs))
    assert abs(naive - m0) < abs(mean - m0)  # counted n times, the table pulls harder
    # one member is its own posterior, prior or not (even one whose sd reads wider than the prior's)
    assert inverse_variance(posts[:1], [math.sqrt(post_var)], [(m0, s0)])[:2] == pytest.approx(
        (posts[0], math.sqrt(post_var)))
    assert inverse_variance([41.0], [1.1 * s0], [(m0, s0)])[:2] == pytest.approx((41.0, 1.1 * s0))
    # through the rows: the prior columns are read and used; a member without them falls back to the plain mean
    rows = []
    for i, p in enumerate(posts):
        r = dict.fromkeys(CSV_COLUMNS, "")
        r.update(flight=str(6 + i), segment=f"F{6 + i}_seg1", source="flight", method="IV", mach="0.5",
                 alt_ft="10000", gear_down="false", status="ok", pm_deg=str(p), ci_level="0.95",
                 pm_deg_lo=str(p - Z95 * math.sqrt(post_var)), pm_deg_hi=str(p + Z95 * math.sqrt(post_var)),
                 linear_pm_deg=str(m0), pm_deg_prior_sd=str(s0))
        rows.append(r)
    (pt,) = fuse(estimates_from_rows(rows, config=CFG), config=CFG)
    assert pt.pm_deg == pytest.approx(mean, rel=1e-9)
    rows[0]["pm_deg_prior_sd"] = "NaN"
    (pt,) = fuse(estimates_from_rows(rows, config=CFG), config=CFG)
    assert pt.pm_deg == pytest.approx(naive, rel=1e-9)

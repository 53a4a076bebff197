"""Verdicts against the requirement: cleared only with usable margins meeting every limit, outside the zone,
and no qualifier that bars a clearance (on bound, unmodelled, structure)."""
import csv
from pathlib import Path

import pytest

from pipeline.estimate.status import Issue, Status
from pipeline.estimate.clearance.verdict import HEADLINE_METHOD, RequirementConfig, verdict

ROOT = Path(__file__).resolve().parents[3]
REQ = RequirementConfig()


def _v(**kw):
    d = dict(usable=True, status="ok", gm_db=9.0, gm_lower_db=-9.0, pm_deg=60.0, zone_passed=True, requirement=REQ)
    d.update(kw)
    return verdict(**d)


def test_each_requirement_in_words():
    assert _v()[0] == "cleared"
    assert _v(gm_lower_db=-3.4) == ("not cleared", "lower gain margin -3.40 dB, the requirement is ≤ -6.00 dB")
    assert _v(gm_db=5.9) == ("not cleared", "upper gain margin 5.90 dB, the requirement is ≥ 6.00 dB")
    assert _v(pm_deg=44.0) == ("not cleared", "phase margin 44.00°, the requirement is ≥ 45.00°")
    assert _v(zone_passed=False, zone_metric=0.8, zone_f_hz=0.066)[1] == (
        "the Nichols curve enters the exclusion zone (closest approach 0.800 < 1, at 0.066 Hz), "
        "the requirement is that it stays outside")
    assert _v(gm_lower_db=None)[0] == "cleared"  # a loop without a lower gain margin has nothing to limit
    assert _v(gm_db=None)[1] == "no upper gain margin (no phase crossover), the requirement is ≥ 6.00 dB"
    assert _v(gm_db=5.0, pm_deg=40.0)[1] == ("upper gain margin 5.00 dB, the requirement is ≥ 6.00 dB; "
                                            "phase margin 40.00°, the requirement is ≥ 45.00°")
    assert _v()[1] == ("upper gain margin 9.00 dB ≥ 6.00 dB, lower gain margin -9.00 dB ≤ -6.00 dB, "
                       "phase margin 60.00° ≥ 45.00°, outside the exclusion zone")
    assert _v(usable=False, status="noisy: 9 gain and 23 phase crossings") == (
        "not cleared", "no usable margin: noisy: 9 gain and 23 phase crossings")
    strict = RequirementConfig(gm_db_min=10.0)
    assert verdict(usable=True, status="ok", gm_db=9.0, gm_lower_db=-9.0, pm_deg=60.0, zone_passed=True,
                   requirement=strict)[0] == "not cleared"


def test_the_test_point_verdict_is_the_headline_method_on_flight_data(run8):
    o = run8
    rows = list(csv.DictReader(open(o.out_dir / "margins.csv")))
    for s in o.results.segments:
        head = s.estimate("flight", HEADLINE_METHOD)
        assert (s.verdict, s.verdict_reason) == (head.verdict, head.verdict_reason)
    # the gain-scheduled design clears F8_seg2, where the fixed law's lower GM was about -3 dB
    r = next(r for r in rows if (r["segment"], r["source"], r["method"]) == ("F8_seg2", "flight", "III"))
    assert r["verdict"] == "cleared" and float(r["gm_lower_db"]) <= -6.0
    assert all(r["verdict"] == "not cleared" and r["verdict_reason"].startswith("no usable margin: noisy")
               for r in rows if r["method"] in ("I", "II"))
    assert sum(s.verdict == "cleared" for s in o.results.segments) == 5


def test_an_interval_straddling_a_requirement_is_inconclusive():
    ci = {"level": 0.95, "gm_db": (8.0, 10.0), "gm_lower_db": (-10.0, -8.0), "pm_deg": (43.0, 47.0)}
    assert _v(pm_deg=46.1, interval=ci) == (
        "inconclusive", "phase margin 46.10° (95 % interval 43.00 to 47.00°) straddles the requirement ≥ 45.00°")
    # the estimate itself below the limit, its interval straddling: inconclusive too (which side is unknown)
    assert _v(pm_deg=44.5, interval=ci)[0] == "inconclusive"
    # an interval wholly clear of every limit: cleared, as without an interval
    clear = {"level": 0.95, "gm_db": (8.5, 9.5), "gm_lower_db": (-9.5, -8.5), "pm_deg": (58.0, 62.0)}
    assert _v(interval=clear)[0] == "cleared"
    # an outright miss of another margin wins over an inconclusive one
    both = dict(ci, gm_lower_db=(-4.0, -3.0))
    assert _v(pm_deg=46.1, gm_lower_db=-3.4, interval=both) == (
        "not cleared", "lower gain margin -3.40 dB, the requirement is ≤ -6.00 dB")
    # an unusable estimate is not cleared, whatever its interval
    assert _v(usable=False, status="noisy", interval=ci)[0] == "not cleared"
    # the lower gain margin: a maximum (≤ -6 dB); its interval straddling -6 dB
    assert _v(gm_lower_db=-6.5, interval=dict(clear, gm_lower_db=(-7.5, -5.5)))[1].startswith(
        "lower gain margin -6.50 dB (95 % interval -7.50 to -5.50 dB) straddles the requirement ≤ -6.00 dB")


ON_BOUND = Issue(Status.ON_BOUND, "K_q")
UNMODELLED = Issue(Status.UNMODELLED, "residual not white (Ljung-Box p = 0.001)")
STRUCTURE = Issue(Status.STRUCTURE, "the general Nz form fits better")
EXTRAPOLATED = Issue(Status.EXTRAPOLATED, "gm_lower_db at 0.079 Hz outside 0.10–3.80 Hz")
OFF_TABLE = Issue(Status.OFF_TABLE, "K_q +41 % (2.0 σ of the table's scatter, conflict z = 3.0): the data conflict")
WINDOW_CUT = Issue(Status.WINDOW_CUT, "the log ends 1.00 s after the input (the window needs [segments] post_s = 9.00 s)")
IV = {"gm_db": (8.5, 9.5), "gm_lower_db": (-9.5, -8.5), "pm_deg": (58.0, 62.0), "level": 0.95}


@pytest.mark.parametrize("issues, margins, expect, words", [
    # (status entries, changed margins, verdict, words its reason must hold)
    ((), {}, "cleared", ["phase margin 60.00° ≥ 45.00°"]),
    ((ON_BOUND,), {}, "inconclusive", ["on bound: K_q: a fit pinned on a bound is never a clearance"]),
    ((UNMODELLED,), {}, "inconclusive", ["unmodelled: residual not white", "the interval does not hold"]),
    ((STRUCTURE,), {}, "inconclusive", ["structure: the general Nz form fits better"]),
    ((ON_BOUND, UNMODELLED), {}, "inconclusive", ["on bound: K_q", "unmodelled: residual"]),
    ((EXTRAPOLATED,), {}, "cleared", ["read with: extrapolated: gm_lower_db at 0.079 Hz"]),
    ((OFF_TABLE,), {}, "inconclusive", ["off table: K_q +41 %", "a reviewer's reading of the identified model"]),
    ((WINDOW_CUT,), {}, "inconclusive", ["window cut: the log ends 1.00 s after the input", "never a clearance"]),
    ((EXTRAPOLATED, ON_BOUND), {}, "inconclusive", ["on bound: K_q"]),
    # a requirement missed outright is not cleared whatever else is said
    ((ON_BOUND,), {"pm_deg": 40.0, "interval": None}, "not cleared", ["phase margin 40.00°, the requirement"]),
    # an interval across the requirement and a pinned parameter: both said
    ((ON_BOUND,), {"pm_deg": 46.0, "interval": {**IV, "pm_deg": (44.0, 48.0)}}, "inconclusive",
     ["straddles the requirement ≥ 45.00°", "on bound: K_q"]),
])
def test_a_qualifier_never_hides_inside_cleared(issues, margins, expect, words):
    kw = {"interval": IV, **margins}
    v, why = _v(issues=issues, **kw)
    assert v == expect, why
    for w in words:
        assert w in why, (w, why)
    # the same entries as a fused point carries them, (Status, details) pairs
    assert _v(issues=[(i.code, i.detail) for i in issues], **kw) == (v, why)


def test_a_pinned_fit_of_flight_data_makes_the_test_point_inconclusive(run8):
    """The test point's verdict follows its headline estimate, a barring qualifier included."""
    from pipeline.results.build import with_verdicts

    seg = run8.results.segments[0]
    pinned = [e.model_copy(update={"issues": [*e.issues, ON_BOUND], "status": e.status + "; on bound: K_q"})
              if (e.source, e.method) == ("flight", HEADLINE_METHOD) else e for e in seg.estimates]
    s = with_verdicts(seg.model_copy(update={"estimates": pinned}), REQ)
    assert seg.verdict == "cleared" and s.verdict == "inconclusive" and "on bound: K_q" in s.verdict_reason


def test_no_lower_gain_margin_on_an_airframe_whose_model_has_one_is_not_cleared():
    """A pitch-rate gyro mounted backwards gave GM 12.80 dB, no GM-, PM 69.6°: cleared, on an airframe the table
    says is unstable.  Where the design model has a lower gain margin, an estimate without one is not cleared."""
    v, why = _v(gm_lower_db=None, model_gm_lower_db=-9.26)
    assert v == "not cleared" and why == ("no lower gain margin, though the design model has one (-9.26 dB): the "
                                          "estimate does not hold the airframe's instability")
    assert _v(gm_lower_db=None, model_gm_lower_db=None)[0] == "cleared"  # a stable airframe has none to lose
    assert _v(gm_lower_db=-9.0, model_gm_lower_db=-9.26)[0] == "cleared"

"""What to fly next at an inconclusive test point (pipeline/plan/advice.py): only such a point is advised; the
expected intervals start at the interval Method IV gave and narrow with every manoeuvre fused; the manoeuvres
advised are the fewest that decide the straddling margin; a qualifier is said; a flown repeat of the advised
3-2-1-1 gives an interval of the size expected (the Monte Carlo over seeds: ``benchmarks/advice.py``)."""
from pathlib import Path

import numpy as np
import pytest

from pipeline.io.aircraft_file import load_aircraft
from pipeline.plan.advice import MAX_MORE, next_manoeuvre
from pipeline.results import build
from pipeline.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
MARGINS = ("gm_db", "gm_lower_db", "pm_deg")


@pytest.fixture(scope="module")
def aircraft():
    return load_aircraft("lca-like", ROOT / "configs" / "aircraft")


def _with_pm_requirement(seg, pm_deg_min: float):
    s = Settings()
    s = s.model_copy(update={"requirement": s.requirement.model_copy(update={"pm_deg_min": pm_deg_min})})
    return build.with_verdicts(seg, s.requirement), s


def _half(e, k: str) -> float:
    i = e.margins.interval
    return 0.5 * (getattr(i, f"{k}_hi") - getattr(i, f"{k}_lo"))


def test_only_an_inconclusive_point_is_advised_and_its_qualifier_said(campaign_runs):
    """Flight 8's points are cleared: no advice.  F10_seg1 is inconclusive for its fit's note ``unmodelled``, not
    its intervals: the advice says a clearance needs fits free of it, and never claims the repeat decides."""
    _, outcomes = campaign_runs
    r8, r10 = outcomes[8].results, outcomes[10].results
    assert all(s.verdict == "cleared" and s.next is None for s in r8.segments)
    seg = r10.segments[0]
    assert seg.verdict == "inconclusive" and seg.next is not None
    n = seg.next
    assert n.barred_by == "unmodelled" and not n.decided
    assert "a clearance needs fits free of it" in n.advice and "'unmodelled'" in n.advice
    assert n.peak_dnz_g <= n.dnz_max_g * (1 + 1e-9)


def test_the_expected_intervals_start_at_method_ivs_and_narrow(run8, aircraft):
    seg0 = run8.results.segments[0]
    seg, s = _with_pm_requirement(seg0, seg0.estimate("flight", "IV").margins.pm_deg - 0.3)
    assert seg.verdict == "inconclusive"
    n = next_manoeuvre(aircraft, seg, s)
    e = seg.estimate("flight", "IV")
    for k in MARGINS:
        h = getattr(n, f"{k}_half")
        assert len(h) == MAX_MORE + 1
        assert h[0] == pytest.approx(_half(e, k), rel=1e-9)  # now: the interval Method IV gave
        assert all(b < a for a, b in zip(h, h[1:]))  # every manoeuvre fused narrows it
    assert n.margin == "pm_deg" and 0.5 <= n.pulse_width_s <= 2.0 and n.amplitude > 0
    assert n.model.startswith("Method IV's identified model")
    assert next_manoeuvre(aircraft, seg, s) == n  # deterministic


@pytest.mark.parametrize("below", [0.05, 0.3, 0.7, 1.2])
def test_the_advised_number_of_manoeuvres_is_the_fewest_that_decide(run8, aircraft, below):
    """The phase margin's requirement ``below`` degrees under its estimate (inside its interval): ``more`` is the
    fewest j with the expected half-width after j more below the distance to the requirement, or 3 and not
    decided when none is."""
    seg0 = run8.results.segments[0]
    pm = seg0.estimate("flight", "IV").margins.pm_deg
    seg, s = _with_pm_requirement(seg0, pm - below)
    assert seg.verdict == "inconclusive"
    n = next_manoeuvre(aircraft, seg, s)
    h = n.pm_deg_half
    need = next((j for j in range(1, MAX_MORE + 1) if h[j] < below - 1e-9), None)
    assert n.margin == "pm_deg"
    assert (n.more, n.decided) == ((need, True) if need is not None else (MAX_MORE, False))
    assert ("too close to its requirement" in n.advice) == (need is None)
    word = "repeat the 3-2-1-1" if n.more == 1 else f"fly {n.more} more 3-2-1-1s"
    assert n.advice.startswith(word) and f"±{h[n.more]:.2f}°" in n.advice


@pytest.mark.slow
def test_a_flown_repeat_gives_an_interval_of_the_size_expected():
    """One seed of benchmarks/advice.py at F8_seg1's condition: the advised 3-2-1-1 flown as a second flight and
    fused with the first gives a phase-margin and gain-margin interval within a factor 1.5 of the expected one
    (over 20 seeds the median ratio is 0.96-1.05: benchmarks/results/advice.md)."""
    from benchmarks.advice import CONDITIONS, one

    row = one(CONDITIONS[0], 0)
    assert row["advice"] is not None
    for k in ("gm_db", "pm_deg"):
        assert 1 / 1.5 < row[f"{k}_pred"] / row[f"{k}_real"] < 1.5, (k, row)

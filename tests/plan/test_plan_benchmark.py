"""The planner's benchmark (benchmarks/plan.py, benchmarks/plan_sweep.py) on a tiny input: one simulated case, one
swept manoeuvre, and its statistics on rows whose answers are known."""
import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks.plan import TARGET, case_row, criteria, point_stats, predict, world_ratios
from benchmarks.plan_sweep import POINTS, estimate_row, fly, fused, realised_score
from pipeline.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


def _synthetic(world, seg, seed, *, pred, half, err, true=60.0):
    r = {"world": world, "segment": seg, "seed": seed, "usable": True, "off_table": False, "unmodelled": False}
    for k in ("gm_db", "gm_lower_db", "pm_deg"):
        r.update({f"true_{k}": true, f"IV_{k}": true + err, f"IV_{k}_half": half})
        for name in ("default", "measured", "oracle"):
            r[f"pred_{name}_{k}"] = pred
    return r


def test_the_statistics_of_known_rows():
    """Per test point: the medians of the predictions and of the reported half-widths, 1.96 sd of the error; per
    world the median of the points' ratios; the criteria PASS inside the target, FAIL outside."""
    rows = []
    for seed, e in enumerate((-1.0, 0.0, 1.0)):  # sd 1: scatter 1.96
        rows.append(_synthetic("w", "A", seed, pred=1.0, half=1.0 + 0.1 * seed, err=e))
        rows.append(_synthetic("w", "B", seed, pred=0.5, half=2.0, err=2 * e))
    rows.append(dict(_synthetic("w", "B", 9, pred=9.0, half=9.0, err=9.0), usable=False))  # not counted
    st = {s["segment"]: s for s in point_stats(rows)}
    assert st["A"]["n"] == 3 and st["B"]["n"] == 3
    assert st["A"]["reported_pm_deg"] == pytest.approx(1.1) and st["A"]["scatter_pm_deg"] == pytest.approx(1.96)
    assert st["B"]["ratio_default_reported_gm_db"] == pytest.approx(0.25)
    assert st["B"]["ratio_default_scatter_gm_db"] == pytest.approx(0.5 / 3.92)
    r = world_ratios(list(st.values()))
    assert r["w", "default", "reported", "pm_deg"] == pytest.approx(np.median([1.0 / 1.1, 0.25]))
    lines = criteria(r)
    assert len(lines) == 6 and all(x.startswith("- FAIL") for x in lines)
    ok = world_ratios(point_stats([_synthetic("w", "A", s, pred=1.96, half=1.96, err=e) for s, e in enumerate((-1, 0, 1))]))
    assert all(x.startswith("- PASS") for x in criteria(ok)) and TARGET == (0.8, 1.25)


def test_fused_counts_the_prior_once():
    """One member fused is that member; two equal ones with a flat prior: sigma / sqrt(2)."""
    rows = [{"seed": s, "usable": True, "IV_pm_deg": 60.0 + d, "IV_pm_deg_lo": 59.0 + d, "IV_pm_deg_hi": 61.0 + d,
             "true_pm_deg": 60.0, "prior_sd_pm_deg": 1e9, **{f"{p}gm_db{q}": math.nan for p, q in
                                                             (("IV_", ""), ("IV_", "_lo"), ("IV_", "_hi"),
                                                              ("true_", ""), ("prior_sd_", ""))},
             **{f"{p}gm_lower_db{q}": math.nan for p, q in (("IV_", ""), ("IV_", "_lo"), ("IV_", "_hi"), ("true_", ""),
                                                            ("prior_sd_", ""))}}
            for s in range(3) for d in (0.0, 0.0)]
    one, two = fused(rows, (math.nan, math.nan, 60.0), 1), fused(rows, (math.nan, math.nan, 60.0), 2)
    assert one["pm_deg"][0] == pytest.approx(1.0, rel=1e-6)
    assert two["pm_deg"][0] == pytest.approx(1.0 / math.sqrt(2), rel=1e-6)
    assert math.isnan(one["gm_db"][0])


@pytest.fixture(scope="module")
def one_case():
    from benchmarks.cases import collect

    return next(c for c in collect("default", 0) if c.name == "F8_seg3")


def test_one_flown_case_against_the_planner(one_case):
    """A case's row: Method IV usable with finite half-widths; the default-noise prediction is margins plan's for the
    manoeuvre flown (its nominal width and amplitude); the measured noise gives another, of the same size."""
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.plan.noise import default_noise

    s, c = Settings(), one_case
    r = case_row(c, s)
    assert r["usable"] and not r["off_table"] and r["pulse_s"] == c.truth["pulse_s"]
    ac = load_aircraft(c.aircraft_name, c.aircraft_dir)
    want = predict(ac, c.mach, c.alt_ft, c.gear_down, c.truth["pulse_s"], c.truth["amplitude"],
                   default_noise(ac, mach=c.mach, alt_ft=c.alt_ft, gear_down=c.gear_down), s)[0]
    assert r["pred_default_pm_deg"] == want.pm_deg_half and r["pred_default_gm_db"] == want.gm_db_half
    for k in ("gm_db", "gm_lower_db", "pm_deg"):
        assert r[f"IV_{k}_half"] > 0 and 0.3 < r[f"pred_measured_{k}"] / r[f"pred_default_{k}"] < 3.0
        assert 0.5 < r[f"pred_oracle_{k}"] / r[f"pred_default_{k}"] < 2.0


def test_one_swept_manoeuvre():
    """A hand-flown 3-2-1-1 of the sweep: Method IV usable on its window, near the flown airframe's margins, the
    realised score finite."""
    from pipeline.estimate.margins.classical import loop_margins
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.model.loop import broken_loop

    s = Settings()
    ac = load_aircraft("lca-like", ROOT / "configs" / "aircraft")
    point = POINTS[2]
    _, mach, alt, gear = point
    sp = ac.model_at(mach, alt, gear)
    r = fly(ac, sp, point, 1.0, 1.0, np.random.default_rng(3), s)
    assert r.usable and r.interval is not None
    truth = loop_margins(broken_loop(ac, sp, gear, mach=mach, alt_ft=alt))
    row = estimate_row(r, truth, point="F8_seg1", seed=0, pulse_s=1.0, amplitude=1.0, kind="sweep", repeat=0)
    assert abs(row["IV_pm_deg"] - row["true_pm_deg"]) < 5 * row["IV_pm_deg_half"]
    assert 0 < realised_score([row], (truth.gm_db, truth.gm_lower_db, truth.pm_deg), s) < 1

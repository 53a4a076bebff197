"""Estimators: Method III against Method IV, their 95 % intervals, and fused estimates.

Monte Carlo over noise seeds x four worlds (:mod:`benchmarks.cases`): the
default campaign, the same test points flown by far-from-table airframes
(every short-period parameter 10-15 % off its table value), a second
aircraft configuration (60 Hz, another delay and controller) the estimators
were not tuned on, and very-far airframes (gains and zeros 30-50 % off,
beyond the paper's box).  Each labelled segment is estimated from the flight data
(scored against the flown airframe's exact sampled-data margins) and from the
replay (scored against the design model's, which the replay flies).  Only the
pipeline's own inputs reach the estimators; the truth scores them.

Statistics per world x source x method, over the segments where both III and
IV give a usable margin (a paired comparison): bias, rms and max of the error,
the empirical coverage of the 95 % intervals, their median half-width; the
linear model's (design table's) error against the same truth beside them.

The fusion experiment flies one airframe per trial (far from its table, at the
F6_seg1 condition) through 8 independent piloted 3-2-1-1s, estimates each with
Method IV and fuses n = 1, 2, 4, 8 of them by inverse variance
(:func:`pipeline.fusion.fuse.inverse_variance`, each member's sigma from its
interval ends as :mod:`pipeline.fusion.fuse` reads them from ``campaign.csv``):
the fused error and the reported sigma must fall as n grows (about as 1/sqrt(n)
while the noise dominates; each member's prior pull towards the table is common
to all and does not average out).

Each estimate's verdict is compared with the truth's (wrong clearances,
inconclusive counts).  The Done-when criteria of issue 23 are checked at the end (PASS /
FAIL per criterion); the tables go to ``benchmarks/results/estimators.md``.
"""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .bound import bound_table
from .cases import WORLDS, cached_cases, case_spectra, reference, truth_passes

MARGINS = (("gm_db", "dB"), ("gm_lower_db", "dB"), ("pm_deg", "deg"))
SOURCES = ("flight", "replay")


def _estimate(case, source: str, settings) -> dict:
    """Methods III and IV on one case's ``source``: margins, intervals, usability, linear-model margins."""
    from pipeline.estimate.methods.method_iv import method_iv
    from pipeline.estimate.methods.paper import method_iii
    from pipeline.estimate.clearance.qualifiers import extrapolation, identified_band
    from pipeline.estimate.status import Status
    from pipeline.io.aircraft_file import load_aircraft

    s = settings
    ac = load_aircraft(case.aircraft_name, case.aircraft_dir)
    x0 = ac.model_at(case.mach, case.alt_ft, case.gear_down)
    sp = case_spectra(case, source, s.methods)
    cond = dict(x0=x0, gear_down=case.gear_down, mach=case.mach, alt_ft=case.alt_ft, config=s.methods)
    ref = reference(case, source)
    row = {"world": case.world, "seed": case.seed, "segment": case.name, "source": source}
    for k, _ in MARGINS:
        row[f"true_{k}"] = _num(ref.get(k))
        row[f"linear_{k}"] = _num(case.truth["linear_margins"].get(k))
    iii = method_iii(sp, ac, **cond)
    # which margins a fit extrapolates (crossover outside the bins Method III used), for the record
    flags, _ = extrapolation(iii.margins, identified_band(sp))
    row["III_extrapolated"] = " ".join(n for n, _ in MARGINS if {"gm_db": "gm_flag", "gm_lower_db": "gm_lower_flag",
                                                                "pm_deg": "pm_flag"}[n] in flags)
    req = s.requirement
    t = {k: row[f"true_{k}"] for k, _ in MARGINS}
    row["true_passes"] = truth_passes(t["gm_db"], t["gm_lower_db"], t["pm_deg"], req)
    for r in (iii, method_iv(sp, ac, **cond)):
        row[f"{r.method}_usable"] = r.usable
        row[f"{r.method}_unmodelled"] = any(i.code is Status.UNMODELLED for i in r.issues)
        row[f"{r.method}_off_table"] = any(i.code is Status.OFF_TABLE for i in r.issues)
        row[f"{r.method}_verdict"] = _verdict(r, case.truth["linear_margins"].get("gm_lower_db"), req)
        for k, _ in MARGINS:
            row[f"{r.method}_{k}"] = _num(getattr(r.margins, k))
            lo, hi = getattr(r.interval, k) if r.interval is not None else (math.nan, math.nan)
            row[f"{r.method}_{k}_lo"], row[f"{r.method}_{k}_hi"] = _num(lo), _num(hi)
    return row


def _verdict(r, model_gm_lower_db, requirement) -> str:
    """The product's verdict of one estimate (:func:`pipeline.estimate.clearance.verdict.verdict`, as margins.csv has it)."""
    from pipeline.estimate.clearance.verdict import verdict

    m = r.margins

    def opt(v):
        return None if v is None or not math.isfinite(v) else float(v)
    ends = None
    if r.interval is not None:
        ends = {k: tuple(opt(x) for x in getattr(r.interval, k)) for k, _ in MARGINS}
        ends["level"] = r.interval.level
    z = m.zone
    v, _ = verdict(usable=r.usable, status=r.status, gm_db=opt(m.gm_db), gm_lower_db=opt(m.gm_lower_db),
                   pm_deg=opt(m.pm_deg), interval=ends, zone_passed=None if z is None else z.passed,
                   zone_metric=None if z is None else z.min_metric, zone_f_hz=None if z is None else z.f_hz,
                   issues=r.issues, model_gm_lower_db=opt(model_gm_lower_db), requirement=requirement)
    return v


def _num(v) -> float:
    return math.nan if v is None else float(v)


def _world_seed(args) -> list[dict]:
    world, seed, cache, config = args
    from pipeline.settings import load_settings
    from pipeline.threads import single_blas_thread

    settings = load_settings(config)  # the packaged defaults without --config
    cases = cached_cases(world, seed, cache)
    with single_blas_thread():
        return [_estimate(c, src, settings) for c in cases for src in SOURCES]


def _stats(rows: list[dict], method: str, k: str) -> dict:
    """Paired statistics of ``method``'s margin ``k`` over rows where III and IV are both usable with a truth."""
    use = [r for r in rows if r["III_usable"] and r["IV_usable"] and all(
        math.isfinite(r[f"{m}_{k}"]) for m in ("III", "IV")) and math.isfinite(r[f"true_{k}"])]
    if not use:
        return {"n": 0}
    e = np.array([r[f"{method}_{k}"] - r[f"true_{k}"] for r in use])
    lo = np.array([r[f"{method}_{k}_lo"] for r in use])
    hi = np.array([r[f"{method}_{k}_hi"] for r in use])
    t = np.array([r[f"true_{k}"] for r in use])
    have = np.isfinite(lo) & np.isfinite(hi)
    lin = np.array([r[f"linear_{k}"] - r[f"true_{k}"] for r in use])
    return {"n": len(use), "bias": float(e.mean()), "rms": float(np.sqrt(np.mean(e ** 2))),
            "max": float(np.max(np.abs(e))),
            "coverage": float(np.mean((lo[have] <= t[have]) & (t[have] <= hi[have]))) if have.any() else math.nan,
            "with_ci": float(have.mean()), "hw": float(np.median(0.5 * (hi[have] - lo[have]))) if have.any() else math.nan,
            "linear_rms": float(np.sqrt(np.nanmean(lin ** 2)))}


def _fusion_trial(args) -> list[dict]:
    """One airframe, eight 3-2-1-1s, Method IV on each: (n, fused error, fused sd) for n = 1, 2, 4, 8."""
    trial, cache = args
    from pipeline.fusion.fuse import inverse_variance, sigma_of
    from pipeline.estimate.margins.classical import loop_margins
    from pipeline.estimate.methods.method_iv import method_iv
    from pipeline.estimate.methods.paper import SegmentSignals, segment_spectra
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.model.loop import broken_loop
    from pipeline.settings import Settings
    from pipeline.sim import SimConfig
    from pipeline.sim.airframe import offset_aircraft
    from pipeline.sim.closed_loop import simulate_chunk
    from pipeline.sim.pilot import pilot_3211, quiet_trim
    from pipeline.threads import single_blas_thread

    from .cases import AIRCRAFT_DIRS

    s, cfg = Settings(), SimConfig()
    ac = load_aircraft("lca-like", AIRCRAFT_DIRS["default"])
    mach, alt, gd = 0.546, 12000.0, False
    fs = ac.sample_rate_hz
    rng = np.random.default_rng(1000 + trial)
    design = ac.model_at(mach, alt, gd)
    sp = offset_aircraft(design, rng, min_pct=10.0, max_pct=15.0, bounds=ac.bounds.around(design),
                         accept=lambda x: broken_loop(ac, x, gd, mach=mach, alt_ft=alt).spectral_radius() < 1.0)
    truth = loop_margins(broken_loop(ac, sp, gd, mach=mach, alt_ft=alt), zone=s.methods.zone)
    table = loop_margins(broken_loop(ac, design, gd, mach=mach, alt_ft=alt), zone=s.methods.zone)
    est = []
    with single_blas_thread():
        for _ in range(8):
            man = pilot_3211(rng, fs=fs, pulse_s=float(rng.uniform(0.9, 1.1)), amplitude=1.0, config=cfg,
                             lead_s=3.0, tail_s=14.0)
            stick = np.concatenate([quiet_trim(rng, fs=fs, duration_s=10.0, rms=cfg.quiet_stick_rms), man.stick])
            out, _ = simulate_chunk(ac, sp, gear_down=gd, stick=stick, mach=mach, alt_ft=alt, config=cfg, rng=rng,
                                    loop_gain=None, turbulence=True, noise=True, state=None)
            k = int(round(10.0 * fs))  # the analysis window: from 3 s before the input to the end
            sig = SegmentSignals.from_window(fs=fs, p1=out["p1_deg"][k:], p2=out["p2_deg"][k:], q=out["q_dps"][k:],
                                             nz=out["nz_g"][k:], input_start_s=man.start_s,
                                             config=s.methods.spectrum)
            r = method_iv(segment_spectra(sig, s.methods), ac, x0=design, gear_down=gd, mach=mach, alt_ft=alt,
                          config=s.methods)
            if r.usable:
                est.append(r)
    rows = []
    for n in (1, 2, 4, 8):
        if len(est) < n:
            continue
        for k, _ in MARGINS[::2]:  # upper gain margin and phase margin
            vals = [getattr(r.margins, k) for r in est[:n]]
            # each member's sigma from its interval ends, as the campaign's fusion reads them from campaign.csv
            sds = [sigma_of(*getattr(r.interval, k), r.interval.level) for r in est[:n]]
            t = getattr(truth, k)
            if None in sds or not all(map(math.isfinite, vals + sds + [t])):
                continue
            i = [m for m, _ in MARGINS].index(k)
            priors = [(getattr(table, k), r.interval.prior_sd[i]) for r in est[:n]]  # the table's prior, once
            m, sd, _ = inverse_variance(vals, sds, priors)
            m_n, sd_n, _ = inverse_variance(vals, sds)  # the prior counted once per manoeuvre (before 2026-12-22)
            rows.append({"trial": trial, "n": n, "margin": k, "err": m - t, "sd": sd, "err_n": m_n - t, "sd_n": sd_n})
    return rows


def _fmt(v: float, d: int = 2) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.{d}f}"


def _table(rows: list[dict]) -> tuple[list[str], dict]:
    lines = ["| world | source | margin | n | III bias | III rms | III max | IV bias | IV rms | IV max | IV/III rms "
             "| III cover | IV cover | III hw | IV hw | table rms |",
             "|" + "---|" * 16]
    stats = {}
    for world in WORLDS:
        for src in SOURCES:
            sub = [r for r in rows if r["world"] == world and r["source"] == src]
            for k, unit in MARGINS:
                a, b = _stats(sub, "III", k), _stats(sub, "IV", k)
                stats[world, src, k] = (a, b)
                if not a["n"]:
                    continue
                ratio = b["rms"] / a["rms"] if a["rms"] > 0 else math.nan
                lines.append(f"| {world} | {src} | {k} ({unit}) | {a['n']} | {_fmt(a['bias'])} | {_fmt(a['rms'])} | "
                             f"{_fmt(a['max'])} | {_fmt(b['bias'])} | {_fmt(b['rms'])} | {_fmt(b['max'])} | "
                             f"{_fmt(ratio)} | {_fmt(a['coverage'])} | {_fmt(b['coverage'])} | {_fmt(a['hw'])} | "
                             f"{_fmt(b['hw'])} | {_fmt(a['linear_rms'])} |")
    return lines, stats


#: Method IV's rms and median interval half-width before issue 23 (commit 32d1d9a, 20 seeds, paired rows),
#: the reference of "no worse than today": (world, source, margin) -> (rms, half-width)
BEFORE_23 = {("default", "flight", "gm_db"): (0.12, 0.24), ("default", "flight", "gm_lower_db"): (0.21, 0.33),
             ("default", "flight", "pm_deg"): (0.51, 0.93), ("default", "replay", "gm_db"): (0.03, 0.05),
             ("default", "replay", "gm_lower_db"): (0.02, 0.05), ("default", "replay", "pm_deg"): (0.09, 0.17),
             ("far", "flight", "gm_db"): (0.13, 0.22), ("far", "flight", "gm_lower_db"): (0.27, 0.34),
             ("far", "flight", "pm_deg"): (0.52, 0.85), ("far", "replay", "gm_db"): (0.02, 0.05),
             ("far", "replay", "gm_lower_db"): (0.02, 0.05), ("far", "replay", "pm_deg"): (0.08, 0.17),
             ("alt", "flight", "gm_db"): (0.11, 0.29), ("alt", "flight", "gm_lower_db"): (0.20, 0.35),
             ("alt", "flight", "pm_deg"): (0.62, 0.97), ("alt", "replay", "gm_db"): (0.04, 0.06),
             ("alt", "replay", "gm_lower_db"): (0.03, 0.04), ("alt", "replay", "pm_deg"): (0.13, 0.16)}


def _verdicts(rows: list[dict]) -> tuple[list[str], dict]:
    """Per world x source x method: the verdicts against the truth's (wrong clearances: cleared, the truth fails)."""
    lines = ["| world | source | method | estimates | truth fails | cleared | wrong clearances | inconclusive "
             "| not cleared | off table |", "|" + "---|" * 10]
    counts = {}
    for world in WORLDS:
        for src in SOURCES:
            sub = [r for r in rows if r["world"] == world and r["source"] == src]
            for m in ("III", "IV"):
                v = [r[f"{m}_verdict"] for r in sub]
                wrong = sum(1 for r in sub if r[f"{m}_verdict"] == "cleared" and not r["true_passes"])
                n_inc = v.count("inconclusive")
                counts[world, src, m] = (len(sub), wrong, n_inc)
                lines.append(f"| {world} | {src} | {m} | {len(sub)} | {sum(not r['true_passes'] for r in sub)} | "
                             f"{v.count('cleared')} | {wrong} | {n_inc} ({n_inc / max(len(sub), 1):.0%}) | "
                             f"{v.count('not cleared')} | {sum(r[f'{m}_off_table'] for r in sub)} |")
    return lines, counts


def _criteria(stats: dict, counts: dict) -> list[str]:
    """The Done-when criteria of the off-the-table issue (23), one PASS/FAIL line each.

    They replace issue 11's "max error ≤ 2.0°" (the information bound below shows that the largest error
    is a property of the data): no wrong clearance, intervals that cover, IV's rms off the table close to
    its rms on it, and no loss against the estimator before the issue."""
    out = []

    def check(ok: bool, what: str) -> None:
        out.append(f"- {'PASS' if ok else 'FAIL'}: {what}")

    for world in WORLDS:
        for src in SOURCES:
            n, wrong, n_inc = counts.get((world, src, "IV"), (0, 0, 0))
            check(wrong == 0, f"{world} {src}: IV wrong clearances {wrong} of {n} = 0 "
                              f"(inconclusive {n_inc}, {n_inc / max(n, 1):.0%})")
            for k, unit in MARGINS:
                a, b = stats.get((world, src, k), ({"n": 0}, {"n": 0}))
                if not b["n"]:
                    check(False, f"{world} {src} {k}: no paired estimates")
                    continue
                check(0.90 <= b["coverage"] <= 0.99, f"{world} {src} {k}: IV 95 % coverage {b['coverage']:.3f} "
                                                     "in 0.90–0.99")
                if (world, src, k) in BEFORE_23:
                    rms0, hw0 = BEFORE_23[world, src, k]
                    check(b["rms"] <= 1.1 * rms0 + 0.005, f"{world} {src} {k}: IV rms {b['rms']:.3f} ≤ 1.1 × "
                                                          f"{rms0:.2f} {unit} (before issue 23)")
                    check(b["hw"] <= 1.25 * hw0 + 0.005, f"{world} {src} {k}: IV median half-width {b['hw']:.2f} ≤ "
                                                         f"1.25 × {hw0:.2f} {unit} (before issue 23)")
    for src in SOURCES:
        for k, unit in MARGINS:
            d, v = stats.get(("default", src, k), ({"n": 0}, {"n": 0}))[1], stats.get(("very_far", src, k),
                                                                                     ({"n": 0}, {"n": 0}))[1]
            if d["n"] and v["n"]:
                check(v["rms"] <= 1.3 * d["rms"], f"very_far {src} {k}: IV rms {v['rms']:.3f} ≤ 1.3 × default "
                                                  f"{d['rms']:.3f} {unit}")
    return out


def _extrapolated_table(rows: list[dict]) -> list[str]:
    """Coverage of the 95 % intervals split by whether Method III's fit extrapolates the margin."""
    lines = ["| world | source | margin | method | coverage, crossover inside III's bins (n) | "
             "coverage, extrapolated (n) |", "|---|---|---|---|---|---|"]
    for world in WORLDS:
        for src in SOURCES:
            for k, _ in MARGINS:
                use = [r for r in rows if r["world"] == world and r["source"] == src and r["III_usable"]
                       and r["IV_usable"] and math.isfinite(r[f"true_{k}"])]
                for m in ("III", "IV"):
                    cells = []
                    for ext in (False, True):
                        sub = [r for r in use if (k in r["III_extrapolated"].split()) == ext
                               and math.isfinite(r[f"{m}_{k}_lo"])]
                        cov = np.mean([r[f"{m}_{k}_lo"] <= r[f"true_{k}"] <= r[f"{m}_{k}_hi"] for r in sub]) if sub else math.nan
                        cells.append(f"{_fmt(cov)} ({len(sub)})")
                    lines.append(f"| {world} | {src} | {k} | {m} | {cells[0]} | {cells[1]} |")
    return lines


def _fusion_table(rows: list[dict]) -> list[str]:
    lines = ["| margin | manoeuvres fused | trials | rms error | rms error × √n | median reported sd | "
             "coverage (±1.96 sd) | the prior counted n times: rms error / coverage |",
             "|---|---|---|---|---|---|---|---|"]
    for k, _ in MARGINS[::2]:
        for n in (1, 2, 4, 8):
            sub = [r for r in rows if r["margin"] == k and r["n"] == n]
            if not sub:
                continue
            e, sd = np.array([r["err"] for r in sub]), np.array([r["sd"] for r in sub])
            e_n, sd_n = np.array([r["err_n"] for r in sub]), np.array([r["sd_n"] for r in sub])
            rms, rms_n = float(np.sqrt(np.mean(e ** 2))), float(np.sqrt(np.mean(e_n ** 2)))
            lines.append(f"| {k} | {n} | {len(sub)} | {rms:.3f} | {rms * math.sqrt(n):.3f} | {np.median(sd):.3f} | "
                         f"{np.mean(np.abs(e) <= 1.96 * sd):.2f} | {rms_n:.3f} / {np.mean(np.abs(e_n) <= 1.96 * sd_n):.2f} |")
    return lines


def _note_table(rows: list[dict]) -> list[str]:
    """Per world x source: how often IV's estimate carries the note, and IV's errors with and without it."""
    L = ["| world | source | IV estimates | with the note | PM rms / max without (deg) | PM rms / max with (deg) "
         "| GM rms / max without (dB) | GM rms / max with (dB) |", "|---|---|---|---|---|---|---|---|"]

    def err(sel, k):
        e = np.array([r[f"IV_{k}"] - r[f"true_{k}"] for r in sel
                      if math.isfinite(r[f"IV_{k}"]) and math.isfinite(r[f"true_{k}"])])
        return f"{np.sqrt(np.mean(e ** 2)):.2f} / {np.max(np.abs(e)):.2f}" if e.size else "—"
    for w in WORLDS:
        for src in SOURCES:
            sel = [r for r in rows if r["world"] == w and r["source"] == src and r["III_usable"] and r["IV_usable"]]
            noted = [r for r in sel if r.get("IV_unmodelled")]
            clean = [r for r in sel if not r.get("IV_unmodelled")]
            L.append(f"| {w} | {src} | {len(sel)} | {len(noted)} ({len(noted) / max(len(sel), 1):.1%}) "
                     f"| {err(clean, 'pm_deg')} | {err(noted, 'pm_deg')} | {err(clean, 'gm_db')} | {err(noted, 'gm_db')} |")
    return L


def run_estimators(results: Path, *, seeds: int = 20, workers: int = 2, trials: int = 20,
                   cache: str | None = None, config: str | None = None) -> str:
    """Run the Monte Carlo, write ``estimators.md`` and ``estimators.csv`` under ``results``; return the text.

    ``config``: a settings file (e.g. a candidate's ``[methods.iv]``); None: the packaged defaults.
    The fusion experiment always uses the defaults."""
    import csv
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        cache = cache or tmp  # the information bound reads the same simulated segments again
        jobs = [(w, s, cache, config) for w in WORLDS for s in range(seeds)]
        with ProcessPoolExecutor(max_workers=workers) as ex:
            rows = [r for part in ex.map(_world_seed, jobs) for r in part]
            fusion = [r for part in ex.map(_fusion_trial, [(t, cache) for t in range(trials)]) for r in part]
        # the bound needs one airframe per test point over the seeds: not the very-far world (one per seed)
        bound = bound_table([r for r in rows if r["world"] != "very_far"], seeds=seeds, cache=cache)
    lines, stats = _table(rows)
    vlines, counts = _verdicts(rows)
    text = "\n".join([
        f"# Estimators: Method III vs Method IV ({seeds} seeds x {len(WORLDS)} worlds, flight and replay)", "",
        "Errors against the exact sampled-data margins of the flown airframe (flight) or of the design model "
        "(replay), over segments where both methods are usable. cover: fraction of true margins inside the 95 % "
        "interval; hw: median half-width; table rms: the design table's own error.", "",
        *lines, "", "## Interval coverage where Method III's fit extrapolates", "",
        "A margin is extrapolated when its crossover lies outside the bins Method III's fit used (typically the "
        "lower gain margin near 0.08 Hz, below the 0.1 Hz band).", "",
        *_extrapolated_table(rows), "", "## The whiteness test of Method IV's residuals (the `unmodelled` note)", "",
        "On this simulator the model structure holds and the airframe is linear: the note's rate is its false-alarm "
        "rate here (`[methods.iv] whiteness_alpha` on white residuals; gust bursts are not white). Errors of IV split "
        "by the note, over the segments of the table above.", "",
        *_note_table(rows), "", "## Fusion (Method IV, one far-from-table airframe per trial, F6_seg1 condition)", "",
        *_fusion_table(fusion), "", "## The information bound at the test points where IV scatters most", "",
        "Flight data, each world's two test points with the largest scatter of IV's phase margin over the seeds, "
        "against the oracle Cramér–Rao bound with IV's prior (`benchmarks/bound.py`: the true parameters and the "
        "noise's true spectrum, which no estimator has). IV sd / bound near 1: IV is efficient there. The last "
        "column but one: the probability that an efficient estimator's errors over these seeds all stay within "
        "the issue's limit on the largest error.", "",
        *bound, "", "## Verdicts against the truth", "",
        "Each estimate's verdict by the product's rule (default `[requirement]`), against the truth's on the margins "
        "(the exclusion zone is not in the truth sidecar). A wrong clearance is the worst defect: `cleared` where "
        "the flown airframe fails a requirement. `off table`: Method IV's prior-data conflict released the table's "
        "prior.", "", *vlines, "", "## Done-when criteria (issue 23)", "", *_criteria(stats, counts), ""])
    results.mkdir(parents=True, exist_ok=True)
    (results / "estimators.md").write_text(text)
    with open(results / "estimators.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    return text


__all__ = ["run_estimators"]

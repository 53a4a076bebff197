"""The test planner's predictions checked (issue 27, item 3): predicted against realised interval half-widths.

**Predicted against realised** (every world of :mod:`benchmarks.cases`, every test point of its campaign): for
each flown 3-2-1-1 the planner predicts the 95 % half-width of the upper gain margin, the lower gain margin
(where the loop has one) and the phase margin as ``margins plan`` would (:func:`pipeline.plan.card.plan_card`):
from the design table, the default noise model (:func:`pipeline.plan.noise.default_noise`) and the manoeuvre
flown (its nominal pulse width and stick amplitude, the truth sidecar's ``pulse_s`` and ``amplitude``, given as
a points file's ``pulse_width_s`` and ``amplitude``).  A second prediction replaces the default noise by the
flown manoeuvre's own measured noise (Method IV's ``fit.noise``, as ``--noise-from`` reads it from
``results.json``: what the in-flight advice uses).  The realised half-widths, per test point over the seeds:
Method IV's own reported ones (the median of ``(hi - lo) / 2``) and its scatter (1.96 times the standard
deviation of its error against the flown airframe's exact margins).  Per world, the median over the test points
of the ratio predicted / realised; the issue's target: within 0.8-1.25.

**The recommended pulse width against a sweep** and **n manoeuvres fused**: :mod:`benchmarks.plan_sweep`.

Only the benchmark reads the truth (to score); the planner sees the design table, the manoeuvre and the noise,
Method IV what the pipeline sees.
"""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .cases import WORLDS, cached_cases, case_spectra

#: the margins predicted, their units
MARGINS = (("gm_db", "dB"), ("gm_lower_db", "dB"), ("pm_deg", "deg"))
#: the predictions: the planner's with the documented default noise and with the flown manoeuvre's measured noise,
#: and (a diagnosis, which no planner has) the bound at the flown airframe's parameters with the default noise
NOISES = ("default", "measured", "oracle")
#: the issue's target on the median ratio predicted / realised
TARGET = (0.8, 1.25)


def measured_model(noise, label: str):
    """The planner's noise model of one Method IV estimate's ``fit.noise``, as ``--noise-from`` reads it: the cross
    density shrunk to :data:`pipeline.plan.noise.MAX_COHERENCE` where the smoothed estimate overshoots."""
    from pipeline.plan.noise import MAX_COHERENCE, NoiseModel

    c = np.asarray(noise.s_qn, complex)
    cap = MAX_COHERENCE * np.sqrt(noise.s_qq * noise.s_nn)
    c = np.where(np.abs(c) > cap, c * cap / np.maximum(np.abs(c), 1e-300), c)
    return NoiseModel(np.asarray(noise.f_hz, float), np.asarray(noise.s_qq, float), np.asarray(noise.s_nn, float),
                      c, f"measured: {label}", (label,))


def limit_of(aircraft, settings) -> float:
    """The load-factor increment limit the planner uses: the aircraft file's, else the settings'."""
    return aircraft.dnz_max_g if aircraft.dnz_max_g is not None else settings.plan.dnz_max_g


def predict(aircraft, mach: float, alt_ft: float, gear_down: bool, pulse_s: float, amplitude: float, noise,
            settings):
    """The planner's predicted half-widths (1, 2, 3 manoeuvres fused) of a given manoeuvre at a condition."""
    from pipeline.plan.card import plan_card
    from pipeline.plan.points import TestPoint

    pt = TestPoint(2, mach, alt_ft, gear_down, float(pulse_s), float(amplitude))
    return plan_card(aircraft, pt, noise, settings, dnz_max_g=limit_of(aircraft, settings), dnz_source="bench").half


def oracle(aircraft, case, noise, settings):
    """The bound (1 manoeuvre) the planner would give if its table held the flown airframe's parameters: the truth's
    Jacobian and margin gradients, the default noise, Method IV's prior (its width as the table's).  A diagnosis of
    what the design table's error does to the prediction; None where Method IV fits another form than the paper's."""
    import dataclasses

    from pipeline.model.aircraft import PARAM_NAMES
    from pipeline.estimate.methods.method_iv import interval_dof
    from pipeline.plan.bound import data_information, half_widths, loop_gradients, point_model
    from pipeline.estimate.methods.prior import physical_bounds, prior_form

    pm = point_model(aircraft, mach=case.mach, alt_ft=case.alt_ft, gear_down=case.gear_down, methods=settings.methods)
    if pm.form != "zeros":
        return None
    xt = np.array([case.truth["true_params"][k] for k in PARAM_NAMES])
    box = aircraft.bounds.around(aircraft.model_at(case.mach, case.alt_ft, case.gear_down))
    pf = prior_form(pm.x0, box, physical_bounds(pm.x0, settings.methods.iv.bound_factor), settings.methods.iv)
    m, g = loop_gradients(aircraft, xt, pf.scale, gear_down=case.gear_down, mach=case.mach, alt_ft=case.alt_ft,
                          zone=settings.methods.zone)
    pt = dataclasses.replace(pm, x0=xt, margins=m, grads=g)
    F = data_information(pt, noise, case.truth["pulse_s"], case.truth["amplitude"], methods=settings.methods,
                         segments=settings.segments)
    return half_widths(pt, F, level=settings.methods.confidence, dof=interval_dof(settings.methods))[0]


def _iv(case, aircraft, settings):
    from pipeline.estimate.methods.method_iv import method_iv

    sp = case_spectra(case, "flight", settings.methods)
    return method_iv(sp, aircraft, x0=aircraft.model_at(case.mach, case.alt_ft, case.gear_down),
                     gear_down=case.gear_down, mach=case.mach, alt_ft=case.alt_ft, config=settings.methods)


def case_row(case, settings) -> dict:
    """One flown 3-2-1-1: Method IV's estimate and reported half-widths, the truth, and the planner's predictions
    with the default and with the manoeuvre's measured noise."""
    from pipeline.estimate.status import Status
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.plan.noise import default_noise

    ac = load_aircraft(case.aircraft_name, case.aircraft_dir)
    r = _iv(case, ac, settings)
    T, A = case.truth["pulse_s"], case.truth["amplitude"]
    row = {"world": case.world, "seed": case.seed, "segment": case.name, "pulse_s": T, "amplitude": A,
           "usable": bool(r.usable and r.interval is not None),
           "off_table": any(i.code is Status.OFF_TABLE for i in r.issues),
           "unmodelled": any(i.code is Status.UNMODELLED for i in r.issues)}
    noises = {"default": default_noise(ac, mach=case.mach, alt_ft=case.alt_ft, gear_down=case.gear_down)}
    if r.fit is not None and r.fit.noise is not None:
        noises["measured"] = measured_model(r.fit.noise, case.name)
    for k, _ in MARGINS:
        t = case.truth["true_margins"].get(k)
        row[f"true_{k}"] = math.nan if t is None else float(t)
        row[f"IV_{k}"] = float(getattr(r.margins, k))
        lo, hi = getattr(r.interval, k) if r.interval is not None else (math.nan, math.nan)
        row[f"IV_{k}_half"] = 0.5 * (hi - lo) if lo is not None and hi is not None else math.nan
    for name in NOISES:
        if name == "oracle":
            h = oracle(ac, case, noises["default"], settings)
        else:
            h = predict(ac, case.mach, case.alt_ft, case.gear_down, T, A, noises[name], settings)[0] \
                if name in noises else None
        for k, _ in MARGINS:
            row[f"pred_{name}_{k}"] = getattr(h, f"{k}_half") if h is not None else math.nan
    return row


def _world_seed(args) -> list[dict]:
    world, seed, cache = args
    from pipeline.settings import Settings
    from pipeline.threads import single_blas_thread

    settings = Settings()
    with single_blas_thread():
        return [case_row(c, settings) for c in cached_cases(world, seed, cache)]


def point_stats(rows: list[dict], *, clean: bool = False) -> list[dict]:
    """Per world x test point: the medians of the predicted and reported half-widths, IV's scatter, the ratios
    (``clean``: over Method IV's estimates without an ``off table`` or ``unmodelled`` note only)."""
    out = []
    if clean:
        rows = [r for r in rows if not (r["off_table"] or r["unmodelled"])]
    for world in dict.fromkeys(r["world"] for r in rows):
        for seg in dict.fromkeys(r["segment"] for r in rows if r["world"] == world):
            sel = [r for r in rows if r["world"] == world and r["segment"] == seg and r["usable"]]
            s = {"world": world, "segment": seg, "n": len(sel), "off_table": sum(r["off_table"] for r in sel),
                 "unmodelled": sum(r["unmodelled"] for r in sel)}
            for k, _ in MARGINS:
                use = [r for r in sel if all(math.isfinite(r[c]) for c in
                                             (f"true_{k}", f"IV_{k}", f"IV_{k}_half", f"pred_default_{k}"))]
                e = np.array([r[f"IV_{k}"] - r[f"true_{k}"] for r in use])
                s[f"reported_{k}"] = float(np.median([r[f"IV_{k}_half"] for r in use])) if use else math.nan
                s[f"scatter_{k}"] = 1.96 * float(np.std(e, ddof=1)) if len(use) > 2 else math.nan
                for name in NOISES:
                    p = [r[f"pred_{name}_{k}"] for r in use if math.isfinite(r[f"pred_{name}_{k}"])]
                    s[f"pred_{name}_{k}"] = float(np.median(p)) if p else math.nan
                    for kind in ("reported", "scatter"):
                        s[f"ratio_{name}_{kind}_{k}"] = s[f"pred_{name}_{k}"] / s[f"{kind}_{k}"]
            out.append(s)
    return out


def _median(xs) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return float(np.median(xs)) if xs else math.nan


def world_ratios(stats: list[dict]) -> dict:
    """(world, noise, kind, margin) -> the median over the world's test points of predicted / realised."""
    return {(w, name, kind, k): _median(s[f"ratio_{name}_{kind}_{k}"] for s in stats if s["world"] == w)
            for w in dict.fromkeys(s["world"] for s in stats) for name in NOISES
            for kind in ("reported", "scatter") for k, _ in MARGINS}


def _f(v: float, d: int = 2) -> str:
    return "—" if not math.isfinite(v) else f"{v:.{d}f}"


#: the rows of the ratio table: (label, which prediction, over the clean estimates only)
RATIO_ROWS = (("planner, default noise", "default", False), ("planner, the manoeuvre's measured noise", "measured", False),
              ("diagnosis: the bound at the flown airframe, default noise", "oracle", False),
              ("planner, default noise; estimates without a note", "default", True))


def ratio_table(ratios: dict, clean: dict) -> list[str]:
    """Markdown: per world and prediction, the median ratios predicted / realised (both realised kinds)."""
    head = " | ".join(f"{k} / {kind}" for k, _ in MARGINS for kind in ("reported", "scatter"))
    out = [f"| world | prediction | {head} |", "|---|---|" + "---|" * 6]
    for w in dict.fromkeys(k[0] for k in ratios):
        for label, name, only_clean in RATIO_ROWS:
            r = clean if only_clean else ratios
            cells = " | ".join(_f(r.get((w, name, kind, k), math.nan)) for k, _ in MARGINS
                               for kind in ("reported", "scatter"))
            out.append(f"| {w} | {label} | {cells} |")
    return out


def notes_table(rows: list[dict]) -> list[str]:
    """Markdown: per world, Method IV's estimates and how many carry the notes the bound does not hold."""
    out = ["| world | usable estimates | off table (prior released) | unmodelled (misfit: intervals widened) |",
           "|---|---|---|---|"]
    for w in dict.fromkeys(r["world"] for r in rows):
        sel = [r for r in rows if r["world"] == w and r["usable"]]
        n = max(len(sel), 1)
        off, unm = sum(r["off_table"] for r in sel), sum(r["unmodelled"] for r in sel)
        out.append(f"| {w} | {len(sel)} | {off} ({off / n:.0%}) | {unm} ({unm / n:.0%}) |")
    return out


def point_table(stats: list[dict]) -> list[str]:
    """Markdown: per test point, the predicted (default noise) and realised half-widths of each margin."""
    out = ["| world | test point | seeds | " + " | ".join(
        f"{k} pred / reported / scatter ({u})" for k, u in MARGINS) + " |", "|---|---|---|---|---|---|"]
    for s in stats:
        cells = " | ".join(f"{_f(s[f'pred_default_{k}'])} / {_f(s[f'reported_{k}'])} / {_f(s[f'scatter_{k}'])}"
                           for k, _ in MARGINS)
        out.append(f"| {s['world']} | {s['segment']} | {s['n']} | {cells} |")
    return out


def criteria(ratios: dict) -> list[str]:
    """The issue's target, PASS/FAIL per world x margin x realised kind (the default noise model, the plan's)."""
    lo, hi = TARGET
    out = []
    for (w, name, kind, k), v in ratios.items():
        if name != "default":
            continue
        ok = lo <= v <= hi
        extra = " (informational: the issue's target names GM and PM)" if k == "gm_lower_db" else ""
        out.append(f"- {'PASS' if ok else 'FAIL'}: {w} {k}: median predicted / {kind} {_f(v)} in {lo:g}–{hi:g}{extra}")
    return out


def run_plan(results: Path, *, seeds: int = 20, workers: int = 2, cache: str | None = None,
             sweep_seeds: int = 12, worlds=WORLDS) -> str:
    """Run both parts, write ``plan.md`` and ``plan.csv`` under ``results``; return the text."""
    import csv
    import tempfile

    from .plan_sweep import run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        jobs = [(w, s, cache or tmp) for w in worlds for s in range(seeds)]
        with ProcessPoolExecutor(max_workers=workers) as ex:
            rows = [r for part in ex.map(_world_seed, jobs) for r in part]
    stats = point_stats(rows)
    ratios = world_ratios(stats)
    clean = world_ratios(point_stats(rows, clean=True))
    sweep_lines, sweep_criteria = run_sweep(seeds=sweep_seeds, workers=workers)
    text = "\n".join([
        f"# The test planner's predictions ({seeds} seeds x {len(worlds)} worlds; sweep {sweep_seeds} seeds)", "",
        "Predicted: `margins plan`'s 95 % half-width for the manoeuvre flown (its nominal pulse width and "
        "amplitude), from the design table and the default noise model, or the flown manoeuvre's measured noise "
        "(Method IV's `fit.noise`, as `--noise-from` reads it). Realised, per test point over the seeds: Method "
        "IV's reported half-width (median) and its scatter (1.96 sd of its error against the flown airframe's "
        "exact margins). Median over each world's test points of predicted / realised:", "",
        *ratio_table(ratios, clean), "", "Method IV's notes (the bound assumes the table's prior holds and the model "
        "fits):", "", *notes_table(rows), "", "## Per test point (default noise)", "",
        "Predicted (median over the seeds' manoeuvres) / IV's reported half-width (median) / IV's scatter "
        "(1.96 sd).", "", *point_table(stats), "", *sweep_lines, "", "## Criteria (issue 27, item 3)", "",
        *criteria(ratios), *sweep_criteria, ""])
    results.mkdir(parents=True, exist_ok=True)
    (results / "plan.md").write_text(text)
    with open(results / "plan.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    return text


__all__ = ["run_plan", "case_row", "point_stats", "world_ratios", "measured_model", "predict", "limit_of"]

"""The recommended pulse width against a sweep of widths flown in simulation, and n manoeuvres fused.

At a few test points of the default world (:data:`POINTS`: two gear up, one gear down), ``margins plan``'s card
is made with the default noise model: the recommended width and, for every width of its grid, the amplitude the
load-factor limit allows.  Each seed draws one airframe as the default world does (the design table's physical
derivatives off by ``SimConfig.mismatch_pct`` rms) and flies it through hand-flown 3-2-1-1s
(:func:`pipeline.sim.pilot.pilot_3211`: the pilot's timing and amplitude errors, the stick's finite rate) of each
width of :data:`WIDTHS` and of the recommended one, each at the planner's amplitude for its width, in the
simulator's default sensor noise and turbulence, after 10 s of quiet trim (the loop's noise stationary).  Each
manoeuvre's analysis window is the pipeline's (``[segments] pre_s`` before the input, ``post_s`` after); Method IV
estimates it from what the pipeline sees.

The realised interval of a width is scored the way the planner scores a prediction
(:func:`pipeline.plan.card.score`: the worst margin's half-width over its room to the requirement), with Method
IV's median reported half-width over the seeds (and, noisier, with its scatter: 1.96 sd of its error against
the flown airframe's exact margins).  The issue's target: the score at the recommended width within 15 % of the
sweep's best (``realised(recommended) <= 1.15 x min``).

At the recommended width :data:`FUSED` manoeuvres are flown per airframe and fused as ``margins campaign`` fuses
repeated ones (:func:`pipeline.fusion.fuse.inverse_variance`, each member's sigma from its interval ends, the
table's prior counted once): the fused half-width for n = 1, 2, 3 against the planner's prediction for n.
"""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .plan import MARGINS, limit_of

#: the sweep's test points: (name, Mach, altitude ft, gear down), conditions of the default campaign
POINTS = (("F6_seg1", 0.546, 12000.0, False), ("F7_seg1", 0.564, 31000.0, False), ("F8_seg1", 0.373, 6000.0, True))
#: the widths flown, s (the recommended one is flown too)
WIDTHS = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
#: manoeuvres flown at the recommended width per airframe, fused 1 .. FUSED
FUSED = 3
#: the target: the recommended width's realised score within this factor of the sweep's best
WITHIN = 1.15
#: quiet trim flown before each manoeuvre's window, s
LEAD_S = 10.0


def _context(point):
    """``(aircraft, settings, the card with the default noise, the point model)`` at a sweep point."""
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.plan.bound import point_model
    from pipeline.plan.card import plan_card
    from pipeline.plan.noise import default_noise
    from pipeline.plan.points import TestPoint
    from pipeline.settings import Settings

    from .cases import AIRCRAFT_DIRS

    _, mach, alt, gear = point
    s = Settings()
    ac = load_aircraft("lca-like", AIRCRAFT_DIRS["default"])
    card = plan_card(ac, TestPoint(2, mach, alt, gear), default_noise(ac, mach=mach, alt_ft=alt, gear_down=gear), s,
                     dnz_max_g=limit_of(ac, s), dnz_source="bench")
    return ac, s, card, point_model(ac, mach=mach, alt_ft=alt, gear_down=gear, methods=s.methods)


def fly(ac, sp, point, T: float, A: float, rng, settings):
    """One hand-flown 3-2-1-1 of width ``T`` and amplitude ``A`` by the airframe ``sp``: Method IV's estimate of
    its analysis window."""
    from pipeline.estimate.methods.method_iv import method_iv
    from pipeline.estimate.methods.paper import SegmentSignals, segment_spectra
    from pipeline.sim import SimConfig
    from pipeline.sim.closed_loop import simulate_chunk
    from pipeline.sim.pilot import pilot_3211, quiet_trim

    _, mach, alt, gear = point
    cfg, seg, fs = SimConfig(), settings.segments, ac.sample_rate_hz
    man = pilot_3211(rng, fs=fs, pulse_s=T, amplitude=A, config=cfg, lead_s=seg.pre_s, tail_s=seg.post_s + 1.0)
    k0 = int(round(LEAD_S * fs))
    stick = np.concatenate([quiet_trim(rng, fs=fs, duration_s=k0 / fs, rms=cfg.quiet_stick_rms)[:k0], man.stick])
    out, _ = simulate_chunk(ac, sp, gear_down=gear, stick=stick, mach=mach, alt_ft=alt, config=cfg, rng=rng,
                            loop_gain=None, turbulence=True, noise=True, state=None)
    k1 = k0 + int(round((man.end_s + seg.post_s) * fs))
    w = {k: out[c][k0:k1] for k, c in (("p1", "p1_deg"), ("p2", "p2_deg"), ("q", "q_dps"), ("nz", "nz_g"))}
    sig = SegmentSignals.from_window(fs=fs, **w, input_start_s=man.start_s,
                                     config=settings.methods.spectrum)
    return method_iv(segment_spectra(sig, settings.methods), ac, x0=ac.model_at(mach, alt, gear), gear_down=gear,
                     mach=mach, alt_ft=alt, config=settings.methods)


def estimate_row(r, truth, **kw) -> dict:
    row = dict(kw, usable=bool(r.usable and r.interval is not None))
    for i, (k, _) in enumerate(MARGINS):
        lo, hi = getattr(r.interval, k) if r.interval is not None else (math.nan, math.nan)
        row[f"IV_{k}"], row[f"true_{k}"] = float(getattr(r.margins, k)), float(getattr(truth, k))
        row[f"IV_{k}_half"] = 0.5 * (hi - lo) if lo is not None and hi is not None else math.nan
        row[f"IV_{k}_lo"], row[f"IV_{k}_hi"] = lo, hi
        row[f"prior_sd_{k}"] = r.interval.prior_sd[i] if r.interval is not None else math.nan
    return row


def _airframe(args) -> list[dict]:
    """One seed at one sweep point: one airframe, every width once, the recommended width :data:`FUSED` times."""
    pi, seed, amps, rec = args
    from pipeline.estimate.margins.classical import loop_margins
    from pipeline.model.loop import broken_loop
    from pipeline.sim import SimConfig
    from pipeline.sim.airframe import flight_aircraft
    from pipeline.threads import single_blas_thread

    point = POINTS[pi]
    _, mach, alt, gear = point
    ac, s, _, _ = _context(point)
    rng = np.random.default_rng(7000 + 100 * pi + seed)
    sp = flight_aircraft(ac.model_at(mach, alt, gear), rng, SimConfig().mismatch_pct)
    truth = loop_margins(broken_loop(ac, sp, gear, mach=mach, alt_ft=alt), zone=s.methods.zone)
    flights = [(T, amps[T], "sweep", 0) for T in WIDTHS] + [(rec[0], rec[1], "recommended", i) for i in range(FUSED)]
    with single_blas_thread():
        return [estimate_row(fly(ac, sp, point, T, A, rng, s), truth, point=point[0], seed=seed, pulse_s=T, amplitude=A,
                     kind=kind, repeat=i) for T, A, kind, i in flights]


def realised_score(rows: list[dict], margins, settings, kind: str = "reported") -> float:
    """The planner's score of the realised half-widths of one width's rows: Method IV's median reported ones, or
    its scatter (1.96 sd of the error)."""
    from pipeline.plan.bound import HalfWidths
    from pipeline.plan.card import score

    h = []
    for k, _ in MARGINS:
        use = [r for r in rows if r["usable"] and math.isfinite(r[f"IV_{k}_half"]) and math.isfinite(r[f"true_{k}"])]
        if kind == "reported":
            h.append(float(np.median([r[f"IV_{k}_half"] for r in use])) if use else math.nan)
        else:
            e = [r[f"IV_{k}"] - r[f"true_{k}"] for r in use]
            h.append(1.96 * float(np.std(e, ddof=1)) if len(e) > 2 else math.nan)
    return score(HalfWidths(1, *h), margins, settings)


def fused(rows: list[dict], margins, n: int) -> dict:
    """Per margin: ``(median fused reported half-width, 1.96 sd of the fused error)`` over the airframes, the first
    ``n`` manoeuvres at the recommended width of each fused with the table's prior counted once."""
    from pipeline.estimate.margins.intervals import z_of
    from pipeline.fusion.fuse import inverse_variance, sigma_of

    out, z = {}, z_of(0.95)
    for i, (k, _) in enumerate(MARGINS):
        halves, errs = [], []
        for seed in sorted({r["seed"] for r in rows}):
            mem = [r for r in rows if r["seed"] == seed and r["usable"]][:n]
            sds = [sigma_of(r[f"IV_{k}_lo"], r[f"IV_{k}_hi"], 0.95) for r in mem]
            if len(mem) < n or None in sds or not all(math.isfinite(r[f"IV_{k}"]) for r in mem) \
                    or not math.isfinite(margins[i]):
                continue
            m, sd, _ = inverse_variance([r[f"IV_{k}"] for r in mem], sds,
                                        [(margins[i], r[f"prior_sd_{k}"]) for r in mem])
            halves.append(z * sd)  # the fused interval's half-width
            errs.append(m - mem[0][f"true_{k}"])
        out[k] = (float(np.median(halves)) if halves else math.nan,
                  1.96 * float(np.std(errs, ddof=1)) if len(errs) > 2 else math.nan)
    return out


def _f(v: float, d: int = 2) -> str:
    return "—" if not math.isfinite(v) else f"{v:.{d}f}"


def _point_lines(pi: int, rows: list[dict]) -> tuple[list[str], list[str], list[str]]:
    """The sweep's and the fusion's table rows of one point, and its criteria."""
    name = POINTS[pi][0]
    ac, s, card, pm = _context(POINTS[pi])
    own = (pm.margins.gm_db, pm.margins.gm_lower_db, pm.margins.pm_deg)
    trial = {t.pulse_s: t for t in card.trials}
    sel = [r for r in rows if r["point"] == name]
    widths = sorted(set(WIDTHS) | {card.pulse_width_s})
    got = {}
    sweep = []
    for T in widths:
        rs = [r for r in sel if abs(r["pulse_s"] - T) < 1e-9 and (r["kind"] == "sweep" or r["repeat"] == 0)]
        rs = [r for r in rs if r["kind"] == "sweep"] or rs  # a recommended width on the grid: its sweep flights
        got[T] = (realised_score(rs, own, s), realised_score(rs, own, s, "scatter"))
        mark = " (recommended)" if abs(T - card.pulse_width_s) < 1e-9 else ""
        t = trial[round(T, 6)]
        sweep.append(f"| {name} | {T:.2f}{mark} | {t.amplitude:.2f} | {len(rs)} | {_f(t.score, 3)} | {_f(got[T][0], 3)} | "
                     f"{_f(got[T][1], 3)} |")
    crit = []
    for j, kind in enumerate(("reported half-width", "scatter (informational)")):
        best = min((v[j] for v in got.values() if math.isfinite(v[j])), default=math.nan)
        at = got[card.pulse_width_s][j]
        crit.append(f"- {'PASS' if at <= WITHIN * best else 'FAIL'}: {name} recommended T = {card.pulse_width_s:.2f} s: "
                    f"realised score ({kind}) {_f(at, 3)} ≤ {WITHIN:g} × the sweep's best {_f(best, 3)}")
    rec = [r for r in sel if r["kind"] == "recommended"]
    fus = []
    for n in range(1, FUSED + 1):
        f = fused(rec, own, n)
        h = card.half[n - 1]
        cells = " | ".join(f"{_f(getattr(h, f'{k}_half'))} / {_f(f[k][0])} / {_f(f[k][1])}" for k, _ in MARGINS)
        fus.append(f"| {name} | {card.pulse_width_s:.2f} | {n} | {cells} |")
    return sweep + [""], fus, crit


def run_sweep(*, seeds: int = 12, workers: int = 2) -> tuple[list[str], list[str]]:
    """Fly the sweep; return its markdown section and its criteria lines."""
    cards = [_context(p)[2] for p in POINTS]
    jobs = [(pi, seed, {t.pulse_s: t.amplitude for t in c.trials}, (c.pulse_width_s, c.amplitude))
            for pi, c in enumerate(cards) for seed in range(seeds)]
    with ProcessPoolExecutor(max_workers=workers) as ex:
        rows = [r for part in ex.map(_airframe, jobs) for r in part]
    sweep = ["| test point | pulse width T (s) | amplitude (planner's) | estimates | predicted score | "
             "realised score (reported) | realised score (scatter) |", "|---|---|---|---|---|---|---|"]
    fus = ["| test point | T (s) | n fused | " + " | ".join(f"{k} pred / reported / scatter ({u})" for k, u in MARGINS)
           + " |", "|---|---|---|---|---|---|"]
    crit = []
    for pi in range(len(POINTS)):
        a, b, c = _point_lines(pi, rows)
        sweep += a[:-1]
        fus += b
        crit += c
    text = ["## The recommended pulse width against a sweep (default world)", "",
            f"{seeds} airframes per test point (the default world's mismatch), each flying every width once at the "
            "planner's amplitude for it (hand-flown 3-2-1-1s, default noise and turbulence). Score: the planner's "
            "(the worst margin's 95 % half-width over its room to the requirement), of the predicted half-widths "
            "and of the realised ones (Method IV's median reported half-width; its scatter, 1.96 sd of the error).",
            "", *sweep, "", "## Manoeuvres fused at the recommended width", "",
            f"Per airframe {FUSED} manoeuvres at the recommended width, the first n fused by inverse variance with "
            "the table's prior counted once (as `margins campaign` fuses them): the planner's predicted half-width "
            "/ the fused reported one (median) / the fused estimate's scatter (1.96 sd).", "", *fus]
    return text, crit


__all__ = ["run_sweep", "fly", "estimate_row", "realised_score", "fused", "POINTS", "WIDTHS"]

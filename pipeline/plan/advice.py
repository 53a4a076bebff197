"""During the flight: what to fly next at a test point whose verdict is ``inconclusive``.

The same computation as a test card (:mod:`pipeline.plan.card`), with what the manoeuvre just flown measured:

1. **the noise** is Method IV's own noise spectrum of this manoeuvre (``fit.noise``: its final fit's residuals)
   for the manoeuvre flown; for the advised one, the default model's shape at that measured level, q and Nz each
   (:func:`pipeline.plan.noise.level_matched`).  One window's spectrum is a noisy estimate bin by bin (a few
   degrees of freedom each, a gust burst): planned from it bin by bin, the advice chose the width where this
   window happened to be quiet, and predicted fused intervals 13-18 % narrower than flown repeats then gave
   (median over 8 seeds at F8_seg1's condition); at the measured level with the model's shape, the median ratio
   predicted / realised is 0.96-1.05 for every margin at two conditions, 20 seeds each (``benchmarks/advice.py``);
2. **the model** is Method IV's identified model of this manoeuvre (its parameters ``fit.x``, the table's prior
   kept), where it is in the table's form; else the design table;
3. **the advised manoeuvre** is the planner's recommendation there (:func:`pipeline.plan.card.recommend`: the
   pulse width whose worst margin is measured best relative to its room to the requirement, the largest
   amplitude within the load-factor limit);
4. **after fusion**: the information of the flown manoeuvre (its own P1 spectrum, not an ideal input's) plus
   ``k`` advised ones plus the prior once, as the fusion counts it (:mod:`pipeline.fusion.fuse`).  The expected
   half-width of each margin is the interval Method IV gave now, scaled by the bound's ratio
   ``sqrt(g' (F_flown + k F_next + P)^-1 g / g' (F_flown + P)^-1 g)``: the bound says how much the information
   grows, the interval actually measured says where it starts (its Student-t ends and all).

The **deciding margin** is the one whose interval straddles its requirement and needs the most manoeuvres to
stop straddling (its expected half-width below its distance from the requirement, if the estimate holds);
without a straddling one (a qualifier of the fit bars the clearance), the one least precisely known for its
room.  Such a qualifier (``on bound``, ``unmodelled``, ``off table``, …) is said after the advice: a clearance
needs fits free of it, whatever the intervals.
"""
from __future__ import annotations

import logging
import math

import numpy as np

from ..errors import MarginsError
from ..estimate.clearance.verdict import BARRING, HEADLINE_METHOD
from ..fusion.fuse import sigma_of, z_of
from ..model.aircraft import Aircraft
from ..results.advice import NextManoeuvre
from ..results.schema import SegmentResult
from ..settings import Settings
from .bound import MARGINS, data_information, point_model, prior_precision, window_information
from .card import recommend
from .noise import NoiseModel, default_noise, level_matched, spectrum_noise

log = logging.getLogger(__name__)

#: further manoeuvres considered (the plan's 1, 2, 3)
MAX_MORE = 3
#: each margin's words on the console and in the report: (name, unit)
WORDS = {"gm_db": ("GM", " dB"), "gm_lower_db": ("GM−", " dB"), "pm_deg": ("PM", "°")}
#: the noise models' words: the flown manoeuvre's, and the advised one's
NOISE = "measured: this manoeuvre's Method IV residual spectra"
NOISE_AHEAD = ("the default model's shape at the level this manoeuvre's Method IV residual spectra measured "
               "(q and Nz each)")


def _requirements(settings: Settings) -> dict[str, float]:
    r = settings.requirement
    return {"gm_db": r.gm_db_min, "gm_lower_db": r.gm_lower_db_max, "pm_deg": r.pm_deg_min}


def _model(aircraft: Aircraft, res: SegmentResult, fit, settings: Settings):
    """The point model at Method IV's identified parameters (table's prior kept), else at the table; its words."""
    g = res.segment
    table = point_model(aircraft, mach=g.mach, alt_ft=g.alt_ft, gear_down=g.gear_down, methods=settings.methods)
    x = list(fit.x.values())
    form = "coefficients" if "nz_sum" in fit.x else "zeros"
    if form != table.form or len(x) != len(table.x0) or any(v is None or not math.isfinite(v) for v in x):
        return table, "the design table (Method IV's identified model is in another form)"
    pm = point_model(aircraft, mach=g.mach, alt_ft=g.alt_ft, gear_down=g.gear_down, methods=settings.methods,
                     x=np.asarray(x, dtype=float))
    return pm, "Method IV's identified model of this manoeuvre (the design table's prior kept)"


def _ahead(aircraft: Aircraft, res: SegmentResult, noise: NoiseModel) -> NoiseModel:
    """The noise the advised manoeuvre will be flown in: the default model's shape at this manoeuvre's measured
    level (:func:`pipeline.plan.noise.level_matched`; module docstring, step 1)."""
    g = res.segment
    shape = default_noise(aircraft, mach=g.mach, alt_ft=g.alt_ft, gear_down=g.gear_down)
    n = len(res.source_data("flight").window.p1)
    return level_matched(shape, noise, n=n, fs=aircraft.sample_rate_hz, source=NOISE_AHEAD)


def _flown_information(pm, noise, res: SegmentResult, settings: Settings) -> np.ndarray:
    """The information of the manoeuvre just flown: its own P1 window, this noise."""
    g = res.segment
    return window_information(pm, noise, res.source_data("flight").window.p1, input_start_s=g.start_s - g.win_start_s,
                              methods=settings.methods)


def _variance(g: np.ndarray, info: np.ndarray) -> float:
    return float(g @ np.linalg.solve(info, g))


def _halves(pm, interval, F: dict[str, np.ndarray]) -> dict[str, list[float]]:
    """Each margin's expected half-width after 0 .. MAX_MORE more manoeuvres, by the fusion's own rule (NaN: no
    such margin or interval; module docstring, step 4).

    ``F``: the information of the manoeuvre flown (``flown``), of an ideal 3-2-1-1 of its width and amplitude
    (``ideal``) and of the advised one (``next``)."""
    P = prior_precision(pm.prior_sd, len(pm.x0))
    z = z_of(interval.level)
    out = {}
    for k in MARGINS:
        g = pm.grads[k]
        sd = sigma_of(getattr(interval, f"{k}_lo"), getattr(interval, f"{k}_hi"), interval.level)
        s_p = getattr(interval, f"{k}_prior_sd")
        if g is None or sd is None or not s_p:
            out[k] = [math.nan] * (MAX_MORE + 1)
            continue
        v_p = _variance(g, P) if pm.prior_sd is not None else math.inf
        like = {n: 1.0 / _variance(g, F[n] + P) - 1.0 / v_p for n in F}  # the data's precision along g
        excess = sd ** 2 * (like["flown"] + 1.0 / v_p)  # the estimator's variance over the bound's, this manoeuvre
        pilot = like["flown"] / like["ideal"] if like["ideal"] > 0 else 1.0  # the piloted input's share of an ideal's
        sd_next2 = excess / (pilot * like["next"] + 1.0 / v_p)  # the advised manoeuvre's interval, as IV gives it
        gain = max(0.0, 1.0 / sd_next2 - 1.0 / s_p ** 2)  # its likelihood: the prior counted once (fusion)
        out[k] = [z / math.sqrt(1.0 / sd ** 2 + j * gain) for j in range(MAX_MORE + 1)]
    return out


def _deciding(margins, interval, halves: dict, req: dict) -> tuple[str, int, bool]:
    """``(margin, more, decided)``: the deciding margin (module docstring), the manoeuvres it needs, whether they do."""
    rows = []
    for k in MARGINS:
        m, lo, hi, h = getattr(margins, k), getattr(interval, f"{k}_lo"), getattr(interval, f"{k}_hi"), halves[k]
        if m is None or lo is None or hi is None or math.isnan(h[1]):
            continue
        room = abs(m - req[k])
        need = next((j for j in range(1, MAX_MORE + 1) if h[j] < room), None)
        straddles = lo < req[k] < hi
        rows.append((straddles, MAX_MORE + 1 if need is None else need, h[1] / max(room, 1e-9), k))
    if not rows:
        return "", MAX_MORE, False
    straddles, need, _, k = max(rows)
    return k, min(need, MAX_MORE), need <= MAX_MORE and straddles


def _text(k: str, more: int, decided: bool, barred: list[str], trial, ratio: float, halves: dict, room: float) -> str:
    name, unit = WORDS[k]
    fly = "repeat the 3-2-1-1" if more == 1 else f"fly {more} more 3-2-1-1s"
    amp = "the same amplitude" if abs(ratio - 1.0) < 0.05 else f"{ratio:.1f}× the amplitude"
    h = halves[k]
    s = (f"{fly} at T = {trial.pulse_s:.2f} s, {amp} ({trial.amplitude:.2f} stick units): expected {name} interval "
         f"±{h[more]:.2f}{unit} after fusion (now ±{h[0]:.2f}{unit}; the estimate is {room:.2f}{unit} from the "
         "requirement)")
    if barred:  # the intervals are not what keeps this point from clearing
        q = ", ".join(barred)
        return s + f"; this manoeuvre's fit is '{q}': a clearance needs fits free of it"
    if not decided:
        s += "; still wider than that: the margin is too close to its requirement for 3-2-1-1s to decide it here"
    return s


def next_manoeuvre(aircraft: Aircraft, res: SegmentResult, settings: Settings) -> NextManoeuvre | None:
    """What to fly next at the test point ``res`` (with its verdict) when it is ``inconclusive`` (module
    docstring); None for another verdict, or without Method IV's flight-data fit, interval or noise spectrum."""
    e = res.estimate("flight", HEADLINE_METHOD)
    if res.verdict != "inconclusive" or e is None or e.fit is None or e.fit.noise is None:
        return None
    interval = e.margins.interval
    noise = spectrum_noise(e.fit.noise, label=res.segment.name, source=NOISE)
    if interval is None or noise is None or res.source_data("flight") is None:
        return None
    try:
        pm, model = _model(aircraft, res, e.fit, settings)
        dnz = aircraft.dnz_max_g if aircraft.dnz_max_g is not None else settings.plan.dnz_max_g
        ahead = _ahead(aircraft, res, noise)
        best, _ = recommend(pm, ahead, settings, dnz_max_g=dnz)
        kw = dict(methods=settings.methods, segments=settings.segments)
        F = {"flown": _flown_information(pm, noise, res, settings),
             "ideal": data_information(pm, noise, res.segment.pulse_s, abs(res.segment.amplitude), **kw),
             "next": best.amplitude ** 2 * data_information(pm, ahead, best.pulse_s, 1.0, **kw)}
        halves = _halves(pm, interval, F)
    except (MarginsError, np.linalg.LinAlgError, ValueError) as exc:  # a loop the bound cannot be taken at
        log.info("%s: no advice on what to fly next: %s", res.segment.name, exc)
        return None
    req = _requirements(settings)
    k, more, decided = _deciding(e.margins, interval, halves, req)
    if not k:
        return None
    barred = [i.code.value for i in e.issues if i.code in BARRING]
    flown = res.segment.amplitude
    ratio = best.amplitude / abs(flown) if flown else math.nan
    room = abs(getattr(e.margins, k) - req[k])
    return NextManoeuvre(advice=_text(k, more, decided and not barred, barred, best, ratio, halves, room),
                         pulse_width_s=best.pulse_s, amplitude=best.amplitude, amplitude_ratio=ratio,
                         peak_dnz_g=best.peak_dnz_g, dnz_max_g=dnz, more=more, decided=decided and not barred,
                         margin=k, barred_by=", ".join(barred), gm_db_half=np.asarray(halves["gm_db"]),
                         gm_lower_db_half=np.asarray(halves["gm_lower_db"]), pm_deg_half=np.asarray(halves["pm_deg"]), model=model,
                         noise=f"{NOISE} for the manoeuvre flown; for the advised one, {NOISE_AHEAD}")


__all__ = ["MAX_MORE", "WORDS", "next_manoeuvre"]

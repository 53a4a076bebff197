"""What to fly next (``SegmentResult.next``, :mod:`pipeline.plan.advice`): is the expected interval after fusion
the one a flown repeat gives?

Per condition and seed: a flight with one test point at the condition (the simulator's default pilot, noise,
turbulence and 3 % airframe mismatch) is run by ``margins run``; its phase-margin requirement is then set 0.3°
below its Method IV estimate, so that the point is ``inconclusive`` with its phase margin straddling (the advice
exists for every seed, whatever the estimate), and the advice is taken.  The advised 3-2-1-1 (its pulse width
exactly, its amplitude as the simulator's pilot flies a commanded one, ±10 %) is flown as a second flight with
another seed, run, and the two Method IV estimates are fused by the fusion's own rule
(:func:`pipeline.fusion.fuse.inverse_variance`, the prior counted once; the Birge widening left out: it is the
scatter of the two estimates, not their information).  The realised fused 95 % half-width of each margin is
compared with the advice's expected one after one more manoeuvre: the table gives the median ratio
predicted / realised over the seeds, and the target is 0.8-1.25.  Only the pipeline's inputs reach the advice.
"""
from __future__ import annotations

import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .cases import ROOT

MARGINS = ("gm_db", "gm_lower_db", "pm_deg")
#: (name, mach, alt_ft, gear_down): F8_seg1 (gear down) and F6_seg1 (gear up) of the default campaign
CONDITIONS = (("F8_seg1", 0.373, 6000.0, True), ("F6_seg1", 0.546, 12000.0, False))
TARGET = (0.8, 1.25)
#: the phase-margin requirement below the estimate that makes each point straddle, deg
STRADDLE_DEG = 0.3


def _fly(d: Path, flight: int, seed: int, cond: tuple, *, pulse_s: float | None = None,
         amplitude: float | None = None):
    """One flight of one test point at ``cond``, run without its report; its SegmentResult."""
    from pipeline.results.io import read_results
    from pipeline.run import run_flight
    from pipeline.sim import SimConfig, write_campaign

    _, mach, alt, gear = cond
    cfg, dur = SimConfig(), 21.0
    if pulse_s is not None:
        cfg = SimConfig(pulse_mean_s=pulse_s, pulse_spread_s=0.0, stick_amplitude=amplitude)
        dur = 3.0 + 7.4 * pulse_s + 10.0
    camp = {"aircraft": "lca-like", "segment": [dict(name=f"F{flight}_seg1", flight=flight, duration_s=dur,
                                                     mach=mach, alt_ft=alt, gear_down=gear)]}
    adir = ROOT / "configs" / "aircraft"
    write_campaign(d / "data", seed=seed, campaign=camp, aircraft_dir=adir, config=cfg)
    run_flight(flight, data_dir=d / "data", out_dir=d / "out", aircraft_dir=adir, report=False)
    return read_results(d / "out" / f"flight_{flight:03d}" / "results.json").segments[0]


def _fused_half(a, b, k: str) -> float:
    """The fused 95 % half-width of margin ``k`` of two segments' Method IV estimates (the prior once, no Birge)."""
    from pipeline.fusion.fuse import inverse_variance, sigma_of, z_of

    ea, eb = a.estimate("flight", "IV"), b.estimate("flight", "IV")
    sig, pri = [], []
    for s, e in ((a, ea), (b, eb)):
        i = e.margins.interval
        sd = sigma_of(getattr(i, f"{k}_lo"), getattr(i, f"{k}_hi"), i.level)
        if sd is None or not getattr(i, f"{k}_prior_sd"):
            return float("nan")
        sig.append(sd)
        pri.append((getattr(s.linear.margins, k), getattr(i, f"{k}_prior_sd")))
    _, sd, birge = inverse_variance([getattr(ea.margins, k), getattr(eb.margins, k)], sig, pri)
    return z_of(0.95) * sd / max(1.0, birge)


def one(cond: tuple, seed: int) -> dict:
    """One seed at one condition: the advice's expected half-widths after one more and the realised ones."""
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.plan.advice import next_manoeuvre
    from pipeline.results import build
    from pipeline.settings import Settings

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        first = _fly(d, 1, seed, cond)
        s = Settings()
        pm = first.estimate("flight", "IV").margins.pm_deg
        s = s.model_copy(update={"requirement": s.requirement.model_copy(update={"pm_deg_min": pm - STRADDLE_DEG})})
        first = build.with_verdicts(first, s.requirement)
        adv = next_manoeuvre(load_aircraft("lca-like", ROOT / "configs" / "aircraft"), first, s)
        if adv is None:
            return {"cond": cond[0], "seed": seed, "advice": None}
        second = _fly(d, 2, seed + 1000, cond, pulse_s=adv.pulse_width_s, amplitude=adv.amplitude)
        row = {"cond": cond[0], "seed": seed, "advice": adv.advice, "pulse_s": adv.pulse_width_s,
               "status": second.estimate("flight", "IV").status}
        for k in MARGINS:
            row[f"{k}_pred"] = getattr(adv, f"{k}_half")[1]
            row[f"{k}_real"] = _fused_half(first, second, k)
        return row


def _median_ratio(rows: list[dict], k: str) -> float:
    r = [x[f"{k}_pred"] / x[f"{k}_real"] for x in rows
         if x.get(f"{k}_pred") is not None and x[f"{k}_real"] == x[f"{k}_real"] and x[f"{k}_real"] > 0]
    return float(np.median(r)) if r else float("nan")


def run_advice(results: Path, *, seeds: int = 8, workers: int = 2) -> str:
    """The table (module docstring), printed and written to ``results/advice.md``."""
    jobs = [(c, s) for c in CONDITIONS for s in range(seeds)]
    with ProcessPoolExecutor(max_workers=workers) as ex:
        rows = list(ex.map(one, *zip(*jobs)))
    lines = ["# What to fly next: the advice's expected interval after fusion against a flown repeat", "",
             f"{seeds} seeds per condition; median of predicted / realised fused 95 % half-width after one more "
             f"manoeuvre (target {TARGET[0]}-{TARGET[1]}).", "",
             "| condition | advised | widths advised (s) | GM | GM− | PM | within target |", "|---|---|---|---|---|---|---|"]
    ok_all = True
    for c in CONDITIONS:
        sub = [r for r in rows if r["cond"] == c[0] and r["advice"] is not None]
        med = {k: _median_ratio(sub, k) for k in MARGINS}
        ok = all(TARGET[0] <= v <= TARGET[1] for v in med.values() if v == v)
        ok_all &= ok
        w = [r["pulse_s"] for r in sub]
        widths = f"{min(w):.2f}-{max(w):.2f} (median {np.median(w):.2f})" if w else "-"
        lines.append(f"| {c[0]} (Mach {c[1]}, {c[2]:.0f} ft, gear {'down' if c[3] else 'up'}) | {len(sub)}/{seeds} | "
                     f"{widths} | {med['gm_db']:.2f} | {med['gm_lower_db']:.2f} | {med['pm_deg']:.2f} | "
                     f"{'PASS' if ok else 'FAIL'} |")
    lines += ["", f"Criterion (median ratio within {TARGET[0]}-{TARGET[1]} at every condition): "
                  f"{'PASS' if ok_all else 'FAIL'}", ""]
    text = "\n".join(lines)
    (results / "advice.md").write_text(text)
    return text


__all__ = ["CONDITIONS", "TARGET", "one", "run_advice"]

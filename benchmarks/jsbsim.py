"""JSBSim: Methods III and IV against the truth of a world this project's model did not make.

Each case is one test point flown by a JSBSim airframe (:data:`AIRFRAMES`): the F-16 (its CG 9 in aft:
statically unstable) with the pitch law of ``configs/aircraft/f16.toml``, and the F-15 (its CG 42 in
aft: an unstable root of +0.4 to +0.6 1/s) with a law designed for it (:data:`F15_LAW`, in
``benchmarks/aircraft/f15.toml``, written by :func:`write_f15_aircraft`) (:mod:`pipeline.jsbsim.fly`), the built-in
pilot's test block and its piloted 3-2-1-1, one seed each; ``margins run`` (the pipeline as a
user runs it, with the packaged settings) estimates the margins from the log, using the aircraft
file built by ``margins aircraft from-jsbsim`` at the **stock** CG: its design tables are not the
airframe flown, so an estimator that leans on them cannot pass.  The truth is the exact
sampled-data loop of JSBSim's linearisation at the CG flown and at the mean condition of the segment's
analysis window (the condition the pipeline reports it at; a table beside gives IV's errors against the
linearisation at the test point's trim).

Per condition x turbulence (on: the simulator's light Dryden turbulence; off: still air, sensor
noise only): bias, rms and max of the flight-data error of III, IV and the linear model (the
design table), and the empirical coverage of III's and IV's 95 % intervals.  The nonlinearity
check flies the same seeds at half and at double the stick amplitude (still air) and reports how
far IV's margins move.  The issue's criteria (IV's bias within 0.3 dB and 1.0 deg, its rms within
0.5 dB and 1.5 deg at every condition) get PASS / FAIL.  The same seeds are flown again at
``SMALL`` (0.3) of the stick amplitude, inside the airframe's linear range, with the same criteria
for the record: what is left there is the model structure and the noise, not the nonlinear
response.  IV's errors are split by its ``unmodelled`` note (the whiteness test of its residuals).
"""
from __future__ import annotations

import dataclasses
import math
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .cases import truth_passes

ROOT = Path(__file__).resolve().parents[1]
ADIR = ROOT / "configs" / "aircraft"
BENCH_ADIR = ROOT / "benchmarks" / "aircraft"
#: the JSBSim airframes flown: name -> (JSBSim model, CG shift flown (in aft), the estimator's aircraft file,
#: whose tables were built at the stock CG: not the airframe flown)
AIRFRAMES = {"f16": ("f16", 9.0, ADIR / "f16.toml"), "f15": ("f15", 42.0, BENCH_ADIR / "f15.toml")}
#: what a reader of an airframe's numbers must know (benchmarks/ESTIMATORS.md, "Off the design table")
CAVEATS = {"f15": "CAVEAT: this airframe's truth (JSBSim's FGLinearization) is rejected by its own flight data (the "
                  "whitened cost of the data at the truth loop is about 3x that at IV's fit, against 1.05x on the "
                  "F-16; the F-15 model has alpha-rate coefficients), and the loop flown, measured noise-free at "
                  "Mach 0.45, 6000 ft, has PM 51.6 deg where this truth says 43.75 (IV: 51.8): its errors and wrong "
                  "clearances below are measured against a truth that is not the airframe flown."}
CONDITIONS = ((0.45, 6000.0), (0.55, 10000.0), (0.6, 15000.0))
MARGINS = (("gm_db", "dB"), ("pm_deg", "deg"), ("gm_lower_db", "dB"))
METHODS = ("III", "IV")
#: the stick amplitude factor of the linear-range flights
SMALL = 0.3


#: the F-15's pitch law (issue 23), designed on JSBSim's linearisation at CG +42 in over the benchmark's conditions
#: by a grid over (kq, knz, ki) for the largest smallest normalised margin with a phase margin near 45-50°:
#: upper gain margin 9.9-12.1 dB, lower -8.7 to -9.1 dB, phase margin 44.4-51.3° (Mach 0.45, 6000 ft: 0.6°
#: short of the 45° requirement, a truth that fails where the stock-CG table clears)
F15_LAW = {"kq": 0.8, "knz": 3.0, "ki": 1.5}


def write_f15_aircraft(path: Path = AIRFRAMES["f15"][2]) -> Path:
    """Write the benchmark's F-15 aircraft file: ``margins aircraft from-jsbsim f15`` at the stock CG with
    :data:`F15_LAW`."""
    from pipeline.jsbsim.aircraft_toml import LAW, from_jsbsim

    law = dataclasses.replace(LAW, **F15_LAW)
    return from_jsbsim("f15", aircraft_dir=Path(path).parent, name=Path(path).stem, law=law, say=lambda s: None)


def _case(args) -> list[dict]:
    """Fly one test point and estimate it; one row per amplitude factor flown."""
    airframe, mach, alt, seed, turbulence, amplitudes = args
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.jsbsim.fly import fly_flight
    from pipeline.jsbsim.model import JSBSimAirframe, working_copy
    from pipeline.run import run_flight
    from pipeline.sim.campaign import write_flight_files
    from pipeline.sim.config import SimConfig
    from pipeline.threads import single_blas_thread

    model, cg_shift, afile = AIRFRAMES[airframe]
    ac = load_aircraft(afile)
    seg = {"name": "F1_seg1", "flight": 1, "duration_s": 20.0, "gear_down": False, "mach": mach, "alt_ft": alt}
    rows = []
    with tempfile.TemporaryDirectory() as d, single_blas_thread():
        d = Path(d)
        root, name, slope = working_copy(model, d / "jsb", cg_shift_in=cg_shift)
        af = JSBSimAirframe(root, name, slope)
        for amp in amplitudes:
            base = SimConfig()
            cfg = dataclasses.replace(base, stick_amplitude=base.stick_amplitude * amp,
                                      turbulence_sigma_mps=base.turbulence_sigma_mps if turbulence else 0.0)
            df, truth = fly_flight(ac, 1, [seg], airframe=af, config=cfg, seed=seed)
            data = d / f"data{amp}"
            write_flight_files(data, df, truth)
            o = run_flight(1, data_dir=data, out_dir=d / f"out{amp}", aircraft_dir=afile.parent, report=False)
            t = truth["segments"][0]
            # the segment the pipeline labelled at the flown 3-2-1-1 (matched by start time)
            segs = [s for s in o.results.segments if abs(s.segment.start_s - t["start_s"]) < 1.0]
            row = {"airframe": airframe, "mach": mach, "alt_ft": alt, "seed": seed, "turbulence": turbulence,
                   "amplitude": amp, "found": bool(segs),
                   "refused": "; ".join(e.status for s in o.results.segments for e in s.estimates
                                        if e.source == "flight" and e.method == "IV" and not e.usable)}
            for k, _ in MARGINS:
                row[f"true_{k}"] = _num(t["true_margins"].get(k))
                row[f"trim_{k}"] = _num(t["true_margins_trim"].get(k))
                row[f"linear_{k}"] = _num(t["linear_margins"].get(k))
            row["window_mach"] = t["window_mach"]
            if segs:
                for e in segs[0].estimates:
                    if e.source == "flight" and e.method in METHODS:
                        row[f"{e.method}_usable"] = e.usable
                        row[f"{e.method}_status"] = e.status
                        row[f"{e.method}_unmodelled"] = any(i.code.value == "unmodelled" for i in e.issues)
                        row[f"{e.method}_verdict"] = e.verdict
                        for k, _ in MARGINS:
                            row[f"{e.method}_{k}"] = _num(getattr(e.margins, k))
                            iv = e.margins.interval
                            lo, hi = (getattr(iv, f"{k}_lo"), getattr(iv, f"{k}_hi")) if iv is not None else (None, None)
                            row[f"{e.method}_{k}_lo"], row[f"{e.method}_{k}_hi"] = _num(lo), _num(hi)
            rows.append(row)
    return rows


def _num(v) -> float:
    return math.nan if v is None else float(v)


def _stats(rows, who: str, k: str, truth: str = "true") -> dict:
    """Error statistics of ``who``'s margin ``k`` against ``truth`` ("true": at the window's mean condition,
    "trim": at the test point's trim)."""
    use = [r for r in rows if r["found"] and math.isfinite(r.get(f"{who}_{k}", math.nan))
           and math.isfinite(r[f"{truth}_{k}"])]
    if not use:
        return {"n": 0}
    e = np.array([r[f"{who}_{k}"] - r[f"{truth}_{k}"] for r in use])
    out = {"n": len(use), "bias": float(e.mean()), "rms": float(np.sqrt(np.mean(e ** 2))), "max": float(np.abs(e).max())}
    if who in METHODS:
        lo = np.array([r.get(f"{who}_{k}_lo", math.nan) for r in use])
        hi = np.array([r.get(f"{who}_{k}_hi", math.nan) for r in use])
        t = np.array([r[f"{truth}_{k}"] for r in use])
        have = np.isfinite(lo) & np.isfinite(hi)
        out["cov"] = float(np.mean((lo[have] <= t[have]) & (t[have] <= hi[have]))) if have.any() else math.nan
    return out


def _fmt(v, d=2) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{d}f}"


def _note_split(nominal: list[dict]) -> list[str]:
    """IV's errors on the estimates with and without the ``unmodelled`` note (all conditions)."""
    L = ["IV's errors split by the `unmodelled` note (its residual is not white: the model does not hold all of the "
         "data), all conditions and both turbulence settings:", "",
         "| note | n | GM rms / max | PM rms / max | GM- rms / max | 95 % coverage GM / PM / GM- |", "|---|---|---|---|---|---|"]
    for flag in (False, True):
        sel = [r for r in nominal if r["found"] and bool(r.get("IV_unmodelled")) is flag]
        st = {k: _stats(sel, "IV", k) for k, _ in MARGINS}
        L.append(f"| {'unmodelled' if flag else 'white'} | {len(sel)} | "
                 + " | ".join(f"{_fmt(st[k].get('rms'))} / {_fmt(st[k].get('max'))}" for k, _ in MARGINS)
                 + " | " + " / ".join(_fmt(st[k].get("cov")) for k, _ in MARGINS) + " |")
    return L


def _trim_table(nominal: list[dict]) -> list[str]:
    """IV's errors against the truth at the trim point instead of the window's mean condition."""
    L = ["The truth above is the airframe at the mean Mach and altitude of the analysis window (the condition the "
         "pipeline reports the segment at); the 3-2-1-1 slows the airframe. IV's errors against the truth at the "
         "test point's trim instead (the same flights):", "",
         "| condition | turbulence | mean window Mach | GM bias / rms (trim) | PM bias / rms (trim) | "
         "GM bias / rms (window) | PM bias / rms (window) |", "|---|---|---|---|---|---|---|"]
    for m, h in CONDITIONS:
        for turb in (True, False):
            sel = [r for r in nominal if (r["mach"], r["alt_ft"], r["turbulence"]) == (m, h, turb)]
            st = {(k, t): _stats(sel, "IV", k, t) for k in ("gm_db", "pm_deg") for t in ("trim", "true")}
            wm = np.mean([r["window_mach"] for r in sel]) if sel else math.nan
            L.append(f"| M {m:g}, {h:g} ft | {'on' if turb else 'off'} | {_fmt(float(wm), 3)} | " + " | ".join(
                f"{_fmt(st[k, t].get('bias'))} / {_fmt(st[k, t].get('rms'))}"
                for t in ("trim", "true") for k in ("gm_db", "pm_deg")) + " |")
    return L


def _condition_table(sel_rows: list[dict]) -> tuple[list[str], list[tuple[str, bool]]]:
    """Per condition x turbulence, the linear model's, III's and IV's error statistics; IV's criteria."""
    L = ["| condition | turbulence | who | n | GM bias | GM rms | GM max | PM bias | PM rms | PM max | "
         "GM- bias | GM- rms | 95 % coverage GM / PM / GM- | unmodelled |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    checks = []
    for m, h in CONDITIONS:
        for turb in (True, False):
            sel = [r for r in sel_rows if (r["mach"], r["alt_ft"], r["turbulence"]) == (m, h, turb)]
            found = sum(r["found"] for r in sel)
            for who in ("linear", "III", "IV"):
                st = {k: _stats(sel, who, k) for k, _ in MARGINS}
                cov = " / ".join(_fmt(st[k].get("cov")) for k, _ in MARGINS) if who != "linear" else "-"
                noted = f"{sum(bool(r.get(f'{who}_unmodelled')) for r in sel if r['found'])}/{found}" \
                    if who == "IV" else "-"
                L.append(f"| M {m:g}, {h:g} ft | {'on' if turb else 'off'} | {who} | {st['pm_deg'].get('n', 0)}/{found} "
                         f"| {_fmt(st['gm_db'].get('bias'))} | {_fmt(st['gm_db'].get('rms'))} | {_fmt(st['gm_db'].get('max'))} "
                         f"| {_fmt(st['pm_deg'].get('bias'))} | {_fmt(st['pm_deg'].get('rms'))} | {_fmt(st['pm_deg'].get('max'))} "
                         f"| {_fmt(st['gm_lower_db'].get('bias'))} | {_fmt(st['gm_lower_db'].get('rms'))} | {cov} "
                         f"| {noted} |")
                if who == "IV":
                    g, p = st["gm_db"], st["pm_deg"]
                    ok = g.get("n", 0) > 0 and abs(g["bias"]) <= 0.3 and abs(p["bias"]) <= 1.0 and \
                        g["rms"] <= 0.5 and p["rms"] <= 1.5
                    checks.append((f"IV at Mach {m:g}, {h:g} ft, turbulence {'on' if turb else 'off'}: |bias| <= 0.3 dB "
                                   f"/ 1.0 deg, rms <= 0.5 dB / 1.5 deg", ok))
    return L, checks


def _verdict_table(rows: list[dict], requirement) -> list[str]:
    """Per airframe x amplitude x turbulence: IV's verdicts against the truth's (issue 23's wrong clearances)."""
    L = ["| airframe | amplitude | turbulence | flights | segment found, with a truth | IV usable | truth fails | "
         "cleared | wrong clearances | inconclusive | not cleared |", "|" + "---|" * 11]
    for af in AIRFRAMES:
        for amp in sorted({r["amplitude"] for r in rows}):
            for turb in (True, False):
                sel = [r for r in rows if (r["airframe"], r["amplitude"], r["turbulence"]) == (af, amp, turb)]
                if not sel:
                    continue
                found = [r for r in sel if r["found"] and math.isfinite(r["true_pm_deg"])]  # a truth to judge by
                fails = [not truth_passes(r["true_gm_db"], r["true_gm_lower_db"], r["true_pm_deg"], requirement)
                         for r in found]  # the truth at the window's mean condition
                v = [r.get("IV_verdict", "not cleared") for r in found]
                wrong = sum(1 for r, f in zip(found, fails) if f and r.get("IV_verdict") == "cleared")
                L.append(f"| {af} | x{amp:g} | {'on' if turb else 'off'} | {len(sel)} | {len(found)} | "
                         f"{sum(bool(r.get('IV_usable')) for r in found)} | {sum(fails)} | {v.count('cleared')} | "
                         f"{wrong} | {v.count('inconclusive')} | {v.count('not cleared')} |")
    return L


def _airframe_section(af: str, rows: list[dict], seeds: int, nl_seeds: int) -> tuple[list[str], list]:
    """The tables of one airframe; its criteria."""
    model, cg, afile = AIRFRAMES[af]
    nominal = [r for r in rows if r["amplitude"] == 1.0]
    L = [f"## {model.upper()}: CG {cg:g} in aft, flown with {afile.relative_to(ROOT)}'s law", "",
         f"The estimator's tables built at the stock CG. {len(CONDITIONS)} conditions x {seeds} seeds x turbulence "
         "on / off (one test point each); flight data; errors = estimate - truth (exact loop of JSBSim's "
         "linearisation at the mean condition of the analysis window).", ""]
    if af in CAVEATS:
        L += [f"**{CAVEATS[af]}**", ""]
    table, checks = _condition_table(nominal)
    L += table
    L += ["", *_trim_table(nominal)]
    small, small_checks = _condition_table([r for r in rows if r["amplitude"] == SMALL])
    L += ["", f"The same seeds flown at {SMALL:g} of the stick amplitude: inside the airframe's linear range, where "
          "the truth (a linearisation) is the airframe flown. The same criteria, for the record:", "", *small, "",
          *[f"- {'PASS' if ok else 'FAIL'} ({af}, x{SMALL:g}): {what}" for what, ok in small_checks]]
    L += ["", "Nonlinearity: IV's flight-data margins at half and double the stick amplitude minus at the nominal one "
          f"(still air, seeds 0-{nl_seeds - 1}; mean and max |change|):", "",
          "| condition | amplitude | GM change mean / max (dB) | PM change mean / max (deg) |", "|---|---|---|---|"]
    base = {(r["mach"], r["alt_ft"], r["seed"]): r for r in nominal if not r["turbulence"]}
    for m, h in CONDITIONS:
        for amp in (0.5, 2.0):
            d = {k: [] for k in ("gm_db", "pm_deg")}
            for r in rows:
                if r["amplitude"] == amp and (r["mach"], r["alt_ft"]) == (m, h):
                    b = base.get((m, h, r["seed"]))
                    for k in d:
                        if b and math.isfinite(r.get(f"IV_{k}", math.nan)) and math.isfinite(b.get(f"IV_{k}", math.nan)):
                            d[k].append(r[f"IV_{k}"] - b[f"IV_{k}"])
            L.append(f"| M {m:g}, {h:g} ft | x{amp:g} | " + " | ".join(
                f"{_fmt(float(np.mean(v)) if v else None)} / {_fmt(float(np.max(np.abs(v))) if v else None)}"
                for v in d.values()) + " |")
    # the note's details (its statistics) differ on every row: its word alone
    statuses = sorted({"; ".join(e.split(":")[0] + ": …" if e.startswith(("unmodelled", "off table")) else e
                                 for e in r.get("IV_status", "").split("; ")) for r in nominal if r["found"]})
    L += ["", "IV's statuses seen: " + "; ".join(f"`{s}`" for s in statuses), ""]
    refused = sorted({r["refused"] for r in rows if r["refused"]})
    L += ["Flights whose IV estimate was not usable (refused): " + (
        f"{sum(bool(r['refused']) for r in rows)} of {len(rows)}: " + "; ".join(f"`{x}`" for x in refused)
        if refused else f"none of {len(rows)}."), ""]
    L += _note_split(nominal)
    return L, [(f"{af}: {what}", ok) for what, ok in checks]


def run_jsbsim(results_dir: Path, *, seeds: int = 10, workers: int = 2) -> str:
    """Run the benchmark; the markdown, also written to ``results_dir/jsbsim.md``."""
    from pipeline.settings import Settings

    nl_seeds = min(seeds, 5)
    jobs = []
    for af in AIRFRAMES:
        jobs += [(af, m, h, s, turb, (1.0,)) for m, h in CONDITIONS for turb in (True, False) for s in range(seeds)]
        jobs += [(af, m, h, s, False, (0.5, 2.0)) for m, h in CONDITIONS for s in range(nl_seeds)]
        jobs += [(af, m, h, s, turb, (SMALL,)) for m, h in CONDITIONS for turb in (True, False) for s in range(seeds)]
    with ProcessPoolExecutor(max_workers=workers) as ex:
        rows = [r for rs in ex.map(_case, jobs) for r in rs]
    L = ["# JSBSim: Methods III and IV against JSBSim's truth", "",
         "Airframes of the jsbsim package flown with a digital pitch law of this project's, their CG moved aft "
         "(statically unstable); the estimator's aircraft files built at the stock CG (`margins aircraft "
         "from-jsbsim`): their design tables are not the airframes flown.", "",
         "## Verdicts against the truth (Method IV, default `[requirement]`)", "",
         *_verdict_table(rows, Settings().requirement), "", *[f"- {af}: {c}" for af, c in CAVEATS.items()], ""]
    checks = []
    for af in AIRFRAMES:
        sec, c = _airframe_section(af, [r for r in rows if r["airframe"] == af], seeds, nl_seeds)
        L += sec + [""]
        checks += c
    L += ["## Criteria", ""]
    L += [f"- {'PASS' if ok else 'FAIL'}: {what}" for what, ok in checks]
    text = "\n".join(L) + "\n"
    results_dir.mkdir(parents=True, exist_ok=True)
    (results_dir / "jsbsim.md").write_text(text)
    return text


__all__ = ["run_jsbsim", "write_f15_aircraft", "AIRFRAMES", "F15_LAW"]

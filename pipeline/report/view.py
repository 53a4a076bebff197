"""What the report's tables show, read from the typed results (no formatting, no templating).

Every function here takes the :class:`~pipeline.results.schema.FlightResults`
(or one of its records) and returns plain values for the templates: numbers
stay numbers (``None`` where missing), printed later by the template's ``num``
filter (:func:`pipeline.results.fmt.number`), so the HTML and the PDF show the
digits of ``margins.csv``.  The rows of the methods and summary tables are the
rows of ``margins.csv`` themselves (:func:`pipeline.results.table.row`).  The
only arithmetic is the estimate - linear differences of the margin tables and
the paper's sign convention (-gm_db).

Statuses are the estimates' status words; an ``ok`` gets its plain meaning, a
``noisy`` curve the warning that its margin is indicative only; both decided
from :attr:`Estimate.issues` (:class:`~pipeline.estimate.status.Status` codes),
never by parsing the words.
"""
from __future__ import annotations

from ..estimate.margins.classical import ExclusionZone
from ..estimate.status import Status
from ..results import fmt
from ..results.schema import Estimate, FileRef, FlightResults, MarginSet, Quality, SegmentResult
from ..results.table import row as csv_row
from ..settings import Settings
from ..estimate.clearance.verdict import HEADLINE_METHOD
from .front import HEADERS, title_block, verdict_rows, verdict_summary

#: the sources of a segment, in report order
SOURCES = ("flight", "replay")
#: rows of the margin tables (Tables 2-5): (label, MarginSet field, its flag field or None)
MARGIN_ROWS = [
    ("upper gain margin (dB)", "gm_db", "gm_flag"),
    ("  at the phase crossover (Hz)", "wpc_hz", None),
    ("lower gain margin (dB)", "gm_lower_db", "gm_lower_flag"),
    ("  at the lower phase crossover (Hz)", "wpc_lower_hz", None),
    ("phase margin (deg)", "pm_deg", "pm_flag"),
    ("  at the gain crossover (Hz)", "wgc_hz", None),
]
#: the per-margin qualification flags of a MarginSet: (field, the margin it qualifies)
FLAG_FIELDS = (("gm_flag", "gm_db"), ("gm_lower_flag", "gm_lower_db"), ("pm_flag", "pm_deg"))


# --------------------------------------------------------------------------- small helpers

def diff(a: float | None, b: float | None) -> float | None:
    """a - b, None when either is missing."""
    return None if a is None or b is None else a - b


def neg(a: float | None) -> float | None:
    return None if a is None else -a


def status_words(e: Estimate | None) -> str:
    """An estimate's status for the reader: its status words, with the meaning of ``ok`` and a
    warning on a noisy curve (from its issue codes)."""
    if e is None:
        return "not run"
    codes = {i.code for i in e.issues}
    if not codes:
        return ("ok: margins of the fitted short-period model" if e.method == "III"
                else "ok: one crossing of each kind")
    if Status.NOISY in codes:
        return f"{e.status} (the smallest margin is shown; indicative only)"
    return e.status


def margin_flags(m: MarginSet) -> list[str]:
    """The non-empty per-margin flags, e.g. ``gm_db: extrapolated: …``."""
    return [f"{name}: {getattr(m, f)}" for f, name in FLAG_FIELDS if getattr(m, f)]


def unsaid_flags(e: Estimate) -> list[str]:
    """:func:`margin_flags` of an estimate less those its status words already say (a qualifier is usually
    both a flag and an issue: printed once beside the status)."""
    return [f"{name}: {getattr(e.margins, f)}" for f, name in FLAG_FIELDS
            if getattr(e.margins, f) and getattr(e.margins, f) not in e.status]


def stability_words(stable: bool | None) -> str | None:
    """Nominal closed-loop stability in words (None: not determined)."""
    return None if stable is None else ("stable" if stable else "unstable")


# --------------------------------------------------------------------------- title block

def requirement(zone: ExclusionZone) -> str:
    return (f"{zone.shape} about (−180°, 0 dB): ±{fmt.number(zone.gain_db, 'gain_db')} dB, "
            f"±{fmt.number(zone.phase_deg, 'phase_deg')}°; β must stay outside")


def _bounds_row(aircraft) -> tuple[str, str]:
    b = getattr(aircraft, "bounds", None)
    if b is None:
        return "bounds rules (XLB … XUB)", "from the aircraft file (see the XLB / XUB rows per segment)"
    f = lambda x: fmt.number(x, "factor")  # noqa: E731
    return ("bounds rules (XLB … XUB)",
            f"{f(b.lower_factor)}·x0 … {f(b.upper_factor)}·x0 (sign-aware) for K_q z_θ2 a K_nz z_h2 z_h3; b: "
            f"{f(b.b_scale)}·b0 {f(b.b_lower_offset)} … {f(b.b_scale)}·b0 + {f(b.b_upper_offset)}")


def config_rows(settings: Settings, aircraft) -> list[tuple[str, str]]:
    """The configuration table: the settings used (and the aircraft's bound rules)."""
    m, sp, r = settings.methods, settings.methods.spectrum, settings.run
    lo, hi = sp.band_hz
    replay = "off"
    if r.replay:
        replay = (f"on; sensor noise {'on' if r.replay_noise else 'off'}, turbulence "
                  f"{'on' if r.replay_turbulence else 'off'}, seed {r.replay_seed}")
    return [
        ("band", f"{fmt.number(lo, 'band_hz')} – {fmt.number(hi, 'band_hz')} Hz"),
        ("transform", f"{sp.method}, {sp.n_freq} frequencies (zoom methods); "
                      f"trim = mean over {fmt.number(sp.trim_s, 'trim_s')} s before the input"),
        ("cut-offs (dB re peak of |P2|)", f"q: {fmt.number(m.q_cutoff_db, 'q_cutoff_db')} dB, "
                                          f"Nz: {fmt.number(m.nz_cutoff_db, 'nz_cutoff_db')} dB; "
                                          f"at least {m.min_bins} bins each"),
        ("Method III fit", f"{'weighted' if m.weighted else 'unweighted'} least squares, "
                           f"at most {m.max_nfev} evaluations"),
        _bounds_row(aircraft),
        ("exclusion zone", requirement(m.zone)),
        ("replay", replay),
    ]


def _file(role: str, ref: FileRef | None, absent: str) -> dict:
    return {"role": role, "path": ref.path if ref else absent, "sha256": ref.sha256 if ref else ""}


def meta(results: FlightResults, aircraft) -> dict:
    """The title block: flight, aircraft, software, and every input file with its SHA-256."""
    p = results.provenance
    return {
        "flight": results.flight, "aircraft": results.aircraft or getattr(aircraft, "name", ""),
        "date": "not recorded",  # the results model records no log date
        "software": p.software, "version": p.version, "commit": p.commit,
        "input_file": p.input.path, "sha256": p.input.sha256, "sample_rate_hz": results.sample_rate_hz,
        "files": [_file("flight log", p.input, ""), _file("aircraft", p.aircraft_file, ""),
                  _file("settings", p.settings_file, "built-in defaults"),
                  _file("segment overrides", p.overrides_file, "none")],
    }


# --------------------------------------------------------------------------- per segment

def method_rows(seg: SegmentResult) -> list[dict]:
    """The segment's rows of margins.csv (flight first, then replay), with status words and the flags
    that the status words do not already say (a qualifier is usually both: said once here)."""
    out = []
    for source in SOURCES:
        for e in seg.estimates:
            if e.source == source:
                out.append(csv_row(seg, e) | {"status_words": status_words(e), "flags": unsaid_flags(e)})
    return out


def margin_table(seg: SegmentResult, source: str) -> dict | None:
    """Tables 2 / 4: Method III vs the linear model, with the differences, flags, zone check, stability."""
    e = seg.estimate(source, "III")
    if e is None and not seg.failed:
        return None
    est = e.margins if e is not None else None
    lin = seg.linear.margins
    rows = []
    for label, key, flag in MARGIN_ROWS:
        v = getattr(est, key) if est is not None else None
        rows.append({"label": label, "name": key, "est": v, "lin": getattr(lin, key),
                     "diff": diff(v, getattr(lin, key)),
                     "flag": getattr(est, flag) if est is not None and flag else ""})
    stab = (stability_words(est.closed_loop_stable if est is not None else None),
            stability_words(lin.closed_loop_stable))
    fit = e.fit if e is not None else None
    return {"source": source, "rows": rows, "zone": est.zone if est is not None else None, "linear_zone": lin.zone,
            "status": e.status if e is not None else f"bad data: {seg.failed}",
            "ok": e is not None and not e.issues, "status_words": status_words(e) if e is not None
            else f"bad data: {seg.failed}", "fit": fit, "on_bound": list(fit.on_bound) if fit else [],
            "stability": stab if any(s is not None for s in stab) else None,
            "paper_gm": neg(est.gm_db if est is not None else None), "paper_gm_lin": neg(lin.gm_db)}


#: rows of the model-based margins table: (label, key, True when the key is in the margins' interval)
MODEL_ROWS = (("upper gain margin (dB)", "gm_db", True), ("lower gain margin (dB)", "gm_lower_db", True),
              ("phase margin (deg)", "pm_deg", True), ("disk gain margin (dB)", "disk_gm_db", False),
              ("disk phase margin (deg)", "disk_pm_deg", False), ("disk margin α", "disk_alpha", False),
              ("delay margin (ms)", "delay_margin_ms", False))


def model_table(seg: SegmentResult, source: str) -> dict | None:
    """Tables 2a / 4a: Methods IV and III beside the linear model on one source, the classical margins with their
    confidence intervals, the disk-based margins and the delay margin (:mod:`pipeline.estimate.margins.robust`), each
    method's status and how its intervals were computed."""
    ests = {m: seg.estimate(source, m) for m in ("III", "IV")}
    if all(e is None for e in ests.values()):
        return None

    def cell(ms, key, has_ci):
        if ms is None:
            return {"v": None, "lo": None, "hi": None}
        rob = ms.robust
        v = getattr(ms, key) if has_ci else (getattr(rob, key) if rob is not None else None)
        ci = ms.interval if has_ci else None
        return {"v": v, "lo": getattr(ci, key + "_lo") if ci else None, "hi": getattr(ci, key + "_hi") if ci else None}

    rows = []
    for label, key, has_ci in MODEL_ROWS:
        rows.append({"label": label, "name": key, "lin": cell(seg.linear.margins, key, has_ci)["v"],
                     **{m: cell(e.margins if e is not None else None, key, has_ci) for m, e in ests.items()}})
    lvl = next((e.margins.interval.level for e in ests.values() if e is not None and e.margins.interval), None)
    status = {m: (e.status if e is not None else "not run") for m, e in ests.items()}
    return {"rows": rows, "level": lvl, "status": status,
            "method": {m: e.margins.interval.method for m, e in ests.items() if e is not None and e.margins.interval}}


def param_table(seg: SegmentResult, source: str) -> list[dict]:
    """Method III's fitted X beside the table value x0 and the bounds XLB, XUB."""
    e = seg.estimate(source, "III")
    fit = e.fit if e is not None else None
    if fit is None:
        return []
    on = set(fit.on_bound)
    return [{"name": n, "x": x, "x0": fit.x0.get(n), "lo": fit.lower[i] if i < len(fit.lower) else None,
             "hi": fit.upper[i] if i < len(fit.upper) else None, "on_bound": n in on}
            for i, (n, x) in enumerate(fit.x.items())]


def identified_table(seg: SegmentResult, source: str = "flight") -> dict | None:
    """Method IV's identified model (flight data): each parameter against its table value, and the prior-data
    conflict test; None without a Method IV fit."""
    e = seg.estimate(source, "IV")
    fit = e.fit if e is not None else None
    if fit is None or not fit.identified:
        return None
    rows = [{"name": i.name, "table": i.table, "value": i.value, "ratio": i.ratio, "ratio_lo": i.ratio_lo,
             "ratio_hi": i.ratio_hi, "scatter_pct": (100.0 * i.table_sd / abs(i.table)
                                                     if i.table_sd is not None and i.table else None),
             "conflict_z": i.conflict_z, "released": i.released} for i in fit.identified]
    c = fit.conflict
    if c is None:
        test = "no prior (no conflict test)"
    elif c.released:
        test = (f"the data conflict with the design table (χ² {c.chi2:.1f} on {c.dof} dof, p = {c.p:.1g}): its "
                "prior released, the model follows the data alone")
    else:
        test = f"the data agree with the design table's scatter (χ² {c.chi2:.1f} on {c.dof} dof, p = {c.p:.2f})"
    return {"rows": rows, "test": test, "released": bool(c is not None and c.released),
            "level": e.margins.interval.level if e.margins.interval is not None else None}


def _largest(values) -> float | None:
    v = [abs(x) for x in values if x is not None]
    return max(v) if v else None


def quality_rows(q: Quality | None) -> list[dict]:
    """The input-quality table's signal rows (pilot stick, P1, ideal)."""
    if q is None:
        return []
    out = []
    for lab, f, bw, key in (("pilot stick", q.stick_fit, q.bandwidth_hz, "stick_db"),
                            ("P1", q.p1_fit, q.p1_bandwidth_hz, "p1_db")):
        out.append({"label": lab, "fit": f, "largest_switch_error_s": _largest(f.switch_error_s),
                    "bandwidth_hz": bw, "gc_db": getattr(q.excitation_gc, key),
                    "pc_db": getattr(q.excitation_pc, key)})
    return out


_RESPONSE_WORDS = {"G": "P1 → P2 (Method I)", "H_q": "P2 → q (Method II)", "H_nz": "P2 → Nz (Method II)"}


def _at(f_hz, values, f0) -> float | None:
    """``values`` at the bin nearest ``f0`` (None outside the band or without ``f0``)."""
    import numpy as np

    f = np.asarray(f_hz, dtype=float)
    if f0 is None or not f.size or not (f[0] <= f0 <= f[-1]):
        return None
    v = float(np.asarray(values, dtype=float)[int(np.argmin(np.abs(f - f0)))])
    return v if np.isfinite(v) else None


def coherence_rows(seg: SegmentResult) -> list[dict]:
    """Per source and measured response: median coherence over the band, and the coherence and
    Bendat–Piersol random errors at the linear model's gain and phase crossovers."""
    import numpy as np

    lm = seg.linear.margins
    out = []
    for sd in seg.sources:
        sp = sd.spectra
        for c in sp.coherence:
            g = np.asarray(c.coherence, dtype=float)
            row = {"source": sd.source, "response": _RESPONSE_WORDS.get(c.response, c.response), "n_avg": c.n_avg,
                   "median": float(np.nanmedian(g)) if np.isfinite(g).any() else None}
            for tag, f0 in (("wgc", lm.wgc_hz), ("wpc", lm.wpc_hz)):
                row[tag] = {"f_hz": f0, "coherence": _at(sp.f_hz, g, f0), "gain_db": _at(sp.f_hz, c.gain_error_db, f0),
                            "phase_deg": _at(sp.f_hz, c.phase_error_deg, f0)}
            out.append(row)
    return out


def segment_view(seg: SegmentResult, rank: dict, figs: dict[str, str]) -> dict:
    """Everything the report shows of one segment."""
    g = seg.segment
    name = g.name
    return {
        "name": name, "g": g, "failed": seg.failed, "quality": seg.quality, "quality_rows": quality_rows(seg.quality),
        "rank": rank.get(name), "flags": list(g.flags), "next": seg.next,
        "window_s": diff(g.win_end_s, g.win_start_s),
        "methods_rows": method_rows(seg), "coherence_rows": coherence_rows(seg),
        "tables": {s: margin_table(seg, s) for s in ("replay", "flight")},
        "models": {s: model_table(seg, s) for s in SOURCES},
        "params": {s: param_table(seg, s) for s in SOURCES},
        "identified": identified_table(seg),
        "fig": {k: figs.get(f"{name}_{k}") for k in ("input", "methods", "spectra", "freqresp",
                                                       "nichols_replay", "nichols_flight")},
    }


def summary(results: FlightResults, source: str) -> list[dict]:
    """Tables 3 / 5: per segment the headline Method IV (its margins.csv row) with Method III's margins beside
    it and the differences to the linear model (Method IV's, the verdict's; Method III's where IV did not run)."""
    out = []
    for seg in results.segments:
        iv, iii = seg.estimate(source, HEADLINE_METHOD), seg.estimate(source, "III")
        e = iv if iv is not None else iii
        if e is None:
            continue
        r = csv_row(seg, e)
        r3 = csv_row(seg, iii) if iii is not None else {}
        out.append(r | {"method": e.method, "iii": {k: r3.get(k) for k in ("gm_db", "gm_lower_db", "pm_deg")},
                        "d_gm": diff(r["gm_db"], r["linear_gm_db"]), "d_pm": diff(r["pm_deg"], r["linear_pm_deg"]),
                        "status_words": status_words(e), "flags": unsaid_flags(e),
                        "iii_status": status_words(iii) if iii is not None and iii is not e else None,
                        "iii_flags": unsaid_flags(iii) if iii is not None and iii is not e else []})
    return out


def context(results: FlightResults, aircraft, figs: dict[str, str]) -> dict:
    """The whole template context of the report (figures: name -> data URI)."""
    rank = {r.segment: r for r in results.ranking}
    return {
        "r": results, "meta": meta(results, aircraft), "config_rows": config_rows(results.settings, aircraft),
        "requirement": requirement(results.settings.methods.zone), "methods": results.settings.methods,
        "segments": [segment_view(s, rank, figs) for s in results.segments],
        "envelope": figs.get(f"F{results.flight}_envelope"),
        "summary": {s: summary(results, s) for s in ("replay", "flight")},
        "title": title_block(results), "verdict": verdict_summary(results), "verdict_rows": verdict_rows(results),
        "req": results.settings.requirement, "headers": HEADERS, "headline_method": HEADLINE_METHOD,
    }


__all__ = ["SOURCES", "MARGIN_ROWS", "diff", "neg", "status_words", "margin_flags", "unsaid_flags",
           "stability_words",
           "requirement", "config_rows", "meta", "method_rows", "margin_table", "param_table", "quality_rows",
           "segment_view", "coherence_rows", "identified_table", "model_table", "MODEL_ROWS", "summary", "context"]

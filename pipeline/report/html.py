"""Per-flight report: one self-contained HTML file and the same HTML as PDF.

Built from the Jinja2 templates in ``templates/`` (autoescape on); the PDF is
the HTML through WeasyPrint with the print stylesheet, so the two never
diverge.  The figures come from :mod:`pipeline.figures` (written beside the
report in ``figures/`` and embedded in the HTML as base64 PNG: the HTML has no
external reference).  This module computes nothing but the est - linear
differences of the margin tables; every number is printed through
:mod:`pipeline.fmt` (the Jinja filter ``num``), so the CSV, the HTML and the PDF
agree digit for digit.

Content, in the paper's order: title block (flight, aircraft, log date,
software version and commit, input SHA-256, configuration, requirement), the
flight's segments (Table 1) and envelope (Fig. 1), the input quality ranking,
then per segment: input spectral quality (Fig. A1), Methods I and II (Figs. 4,
5), the Fourier transforms (Figs. 6, 7), the q and Nz responses (Fig. 8), the
Nichols charts of replay and flight data (Figs. 9, 10) each beside its margin
table (Tables 2, 4); last, the flight summary (Tables 3, 5).
"""
from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

from jinja2 import Environment, FileSystemLoader, Undefined, select_autoescape

from .. import __version__

from ..results import fmt
from ..report.pdf import ReportError, weasyprint_available, write_pdf

TEMPLATES = Path(__file__).resolve().parents[2] / "templates"
REPO = Path(__file__).resolve().parents[2]

#: rows of the margin tables (Tables 2-5): (label, key in margins dict, fmt column name)
MARGIN_ROWS = [
    ("upper gain margin gm_db (dB)", "gm_db", "gm_db"),
    ("  at phase crossover wpc (Hz)", "wpc_hz", "wpc_hz"),
    ("lower gain margin gm_lower_db (dB)", "gm_lower_db", "gm_lower_db"),
    ("  at lower phase crossover (Hz)", "wpc_lower_hz", "wpc_lower_hz"),
    ("phase margin pm_deg (deg)", "pm_deg", "pm_deg"),
    ("  at gain crossover wgc (Hz)", "wgc_hz", "wgc_hz"),
]


def _env() -> Environment:
    env = Environment(loader=FileSystemLoader(str(TEMPLATES)), autoescape=select_autoescape(["html", "j2"]),
                      trim_blocks=True, lstrip_blocks=True)
    env.filters["num"] = _num
    env.filters["neg"] = _neg
    return env


def _num(x, name: str = "") -> str:
    """The ``num`` filter: :func:`pipeline.fmt.number`; a string (a CSV cell, already formatted) as is,
    a missing value (absent key) as NaN."""
    if isinstance(x, Undefined):
        x = None
    return x if isinstance(x, str) else fmt.number(x, name)


def _f(x) -> float:
    """A float from a number, None (JSON NaN) or numpy scalar."""
    if x is None or isinstance(x, str):
        return math.nan
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _neg(x):
    v = _f(x)
    return -v if math.isfinite(v) else math.nan


def _diff(a, b) -> float:
    a, b = _f(a), _f(b)
    return a - b if math.isfinite(a) and math.isfinite(b) else math.nan


def git_commit() -> str:
    """``git rev-parse --short HEAD`` of the checkout the code runs from; "unknown" on any failure."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=str(REPO), capture_output=True,
                             text=True, timeout=5, check=False)
        s = out.stdout.strip()
        return s if out.returncode == 0 and s else "unknown"
    except Exception:  # noqa: BLE001 - the report never fails on this
        return "unknown"


def _log_date(results: dict, flight) -> str:
    md = getattr(flight, "metadata", None) or {}
    for key in ("date", "Date", "flight_date"):
        if md.get(key):
            return str(md[key])
    if results.get("date"):
        return str(results["date"])
    return "not recorded"


def _config_rows(results: dict, aircraft) -> list[tuple[str, str]]:
    cfg = results.get("config") or {}
    m = cfg.get("methods") or {}
    sp = m.get("spectrum") or {}
    band = sp.get("band_hz") or [math.nan, math.nan]
    rows = [
        ("band", f"{fmt.number(_f(band[0]), 'band_hz')} – {fmt.number(_f(band[-1]), 'band_hz')} Hz"),
        ("transform", f"{sp.get('method', '?')}, {sp.get('n_freq', '?')} frequencies (zoom methods); "
                      f"trim = mean over {fmt.number(_f(sp.get('trim_s')), 'trim_s')} s before the input"),
        ("cut-offs (dB re peak of |P2|)", f"q: {fmt.number(_f(m.get('q_cutoff_db')), 'q_cutoff_db')} dB, "
                                          f"Nz: {fmt.number(_f(m.get('nz_cutoff_db')), 'nz_cutoff_db')} dB; "
                                          f"at least {m.get('min_bins', '?')} bins each"),
        ("Method III fit", f"{'weighted' if m.get('weighted') else 'unweighted'} least squares, "
                           f"at most {m.get('max_nfev', '?')} evaluations"),
    ]
    b = getattr(aircraft, "bounds", None)
    if b is not None:
        rows.append(("bounds rules (XLB … XUB)",
                     f"{fmt.number(b.lower_factor, 'factor')}·x0 … {fmt.number(b.upper_factor, 'factor')}·x0 "
                     f"(sign-aware) for K_q z_θ2 a K_nz z_h2 z_h3; b: "
                     f"{fmt.number(b.b_scale, 'factor')}·b0 {fmt.number(b.b_lower_offset, 'factor')} … "
                     f"{fmt.number(b.b_scale, 'factor')}·b0 + {fmt.number(b.b_upper_offset, 'factor')}"))
    else:
        rows.append(("bounds rules (XLB … XUB)", "from the aircraft file (see the XLB / XUB rows per segment)"))
    rows.append(("exclusion zone", _requirement(results)))
    rows.append(("replay", ("on" if cfg.get("replay", True) else "off")
                 + (f"; sensor noise {'on' if cfg.get('replay_noise') else 'off'}, turbulence "
                    f"{'on' if cfg.get('replay_turbulence') else 'off'}, seed {cfg.get('replay_seed', 0)}"
                    if cfg.get("replay", True) else "")))
    return rows


def _requirement(results: dict) -> str:
    z = ((results.get("config") or {}).get("methods") or {}).get("zone") or {}
    return (f"{z.get('shape', 'diamond')} about (−180°, 0 dB): ±{fmt.number(_f(z.get('gain_db', 6.0)), 'gain_db')} dB, "
            f"±{fmt.number(_f(z.get('phase_deg', 45.0)), 'phase_deg')}°; β must stay outside")


def status_words(status, method: str = "III") -> str:
    """A method's status as a sentence for the reader."""
    s = "" if status is None or (isinstance(status, float) and math.isnan(status)) else str(status)
    if s == "ok":
        return ("ok: margins of the fitted short-period model" if method == "III"
                else "ok: one crossing of each kind")
    if not s:
        return "not run"
    if s.startswith("noisy"):
        return f"{s} (the smallest margin is shown; indicative only)"
    return s


def _method(seg: dict, source: str, name: str) -> dict | None:
    for m in (seg.get(source) or {}).get("methods", []) or []:
        if m.get("method") == name:
            return m
    return None


def _margin_table(seg: dict, source: str) -> dict | None:
    """Tables 2 / 4: Method III vs the linear model, with the differences and the zone check."""
    lin = (seg.get("linear") or {}).get("margins") or {}
    m3 = _method(seg, source, "III")
    if m3 is None and not seg.get("failed"):
        return None
    est = (m3 or {}).get("margins") or {}
    rows = [{"label": lab, "name": name, "est": _f(est.get(k)), "lin": _f(lin.get(k)),
             "diff": _diff(est.get(k), lin.get(k))} for lab, k, name in MARGIN_ROWS]
    status = (m3 or {}).get("status") or (f"bad data: {seg['failed']}" if seg.get("failed") else "not run")
    fit = (m3 or {}).get("fit") or {}
    return {"source": source, "rows": rows, "zone": (m3 or {}).get("zone"),
            "linear_zone": (seg.get("linear") or {}).get("zone"), "status": status,
            "status_words": status_words(status, "III"), "fit": fit or None,
            "on_bound": list(fit.get("on_bound") or []), "paper_gm": _neg(est.get("gm_db")),
            "paper_gm_lin": _neg(lin.get("gm_db"))}


def _param_table(seg: dict, source: str) -> list[dict]:
    """Fitted X beside the table value x0 and the bounds XLB, XUB."""
    m3 = _method(seg, source, "III") or {}
    fit = m3.get("fit") or {}
    if not fit:
        return []
    names = list((fit.get("x") or {}).keys())
    lo, hi = list(fit.get("lower") or []), list(fit.get("upper") or [])
    on = set(fit.get("on_bound") or [])
    out = []
    for i, n in enumerate(names):
        out.append({"name": n, "x": _f(fit["x"].get(n)), "x0": _f((fit.get("x0") or {}).get(n)),
                    "lo": _f(lo[i]) if i < len(lo) else math.nan, "hi": _f(hi[i]) if i < len(hi) else math.nan,
                    "on_bound": n in on})
    return out


def _segment_view(seg: dict, rows_by: dict, ranking: dict, figs: dict) -> dict:
    g = seg.get("segment") or {}
    name = str(g.get("name", "?"))
    meth_rows = []
    for source in ("flight", "replay"):
        for meth in ("I", "II", "III"):
            w = rows_by.get((name, source, meth))
            if w is not None:
                meth_rows.append(w | {"status_words": status_words(w.get("status"), meth)})
    return {
        "name": name, "g": g, "failed": seg.get("failed"), "quality": seg.get("quality"),
        "rank": ranking.get(name), "flags": list(g.get("flags") or []),
        "methods_rows": meth_rows,
        "tables": {s: _margin_table(seg, s) for s in ("replay", "flight")},
        "params": {s: _param_table(seg, s) for s in ("flight", "replay")},
        "fig": {k: figs.get(f"{name}_{k}") for k in ("input", "methods", "spectra", "freqresp",
                                                       "nichols_replay", "nichols_flight")},
    }


def _summary(rows: list[dict], source: str) -> list[dict]:
    out = []
    for w in rows:
        if w.get("source") == source and w.get("method") == "III":
            out.append(w | {"d_gm": _diff(w.get("gm_db"), w.get("linear_gm_db")),
                            "d_pm": _diff(w.get("pm_deg"), w.get("linear_pm_deg")),
                            "status_words": status_words(w.get("status"), "III")})
    return out


def render_html(results: dict, rows: list[dict], *, aircraft, flight, figures: dict | None = None,
                commit: str | None = None) -> str:
    """The report's HTML (a string).

    ``figures`` maps figure names (:func:`pipeline.figures.render_all`) to data URIs or to
    ``(path, data_uri)``; figures missing from it are left out with a note.
    """
    css = (TEMPLATES / "report.css").read_text(encoding="utf-8")
    figs = {k: (v[1] if isinstance(v, tuple) else v) for k, v in (figures or {}).items()}
    rows_by = {(w.get("segment"), w.get("source"), w.get("method")): w for w in rows}
    ranking = {d.get("segment"): d for d in results.get("ranking") or []}
    aname = getattr(aircraft, "name", None) or results.get("aircraft") or str(aircraft)
    meta = {
        "flight": results.get("flight", getattr(flight, "flight", flight)), "aircraft": aname,
        "date": _log_date(results, flight), "version": __version__,
        "commit": commit if commit is not None else git_commit(),
        "sha256": results.get("input_sha256", "unknown"), "input_file": results.get("input_file", "unknown"),
        "sample_rate_hz": results.get("sample_rate_hz"),
    }
    segs = [_segment_view(s, rows_by, ranking, figs) for s in results.get("segments") or []]
    return _env().get_template("report.html.j2").render(
        r=results, rows=rows, meta=meta, css=css, config_rows=_config_rows(results, aircraft),
        requirement=_requirement(results), segments=segs, figs=figs,
        envelope=figs.get(f"F{results.get('flight', '')}_envelope"),
        summary={"replay": _summary(rows, "replay"), "flight": _summary(rows, "flight")},
        version=__version__)


def write_report(results: dict, rows: list[dict], out_dir: Path, *, aircraft, flight,
                 timings: dict | None = None) -> list[Path]:
    """Write ``report.html``, ``report.pdf`` and ``figures/*.png`` into ``out_dir``; the paths written.

    ``timings``, if given, receives the seconds spent in "figures", "html" and "pdf".
    """
    import time

    from ..report.figures import render_all

    timings = {} if timings is None else timings
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    figs = render_all(results, out_dir / "figures")
    t1 = time.perf_counter()
    html = render_html(results, rows, aircraft=aircraft, flight=flight, figures=figs)
    paths = []
    p = out_dir / "report.html"
    tmp = p.with_name(".report.html.tmp")
    tmp.write_text(html, encoding="utf-8")
    os.replace(tmp, p)
    paths.append(p)
    t2 = time.perf_counter()
    timings["figures"], timings["html"] = t1 - t0, t2 - t1
    ok, why = weasyprint_available()
    if not ok:
        raise ReportError(f"{p}: written, but no PDF: WeasyPrint cannot load ({why}); install Pango "
                          "(Debian: apt-get install libpango-1.0-0 libpangoft2-1.0-0) and run again")
    pdf = out_dir / "report.pdf"
    tmp = pdf.with_name(".report.pdf.tmp")
    write_pdf(html, tmp, base_url=str(out_dir))
    os.replace(tmp, pdf)
    timings["pdf"] = time.perf_counter() - t2
    paths.append(pdf)
    paths += [v[0] for v in figs.values()]
    return paths

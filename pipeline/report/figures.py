"""The report's figures (the paper's Figs. 1, 4-10 and A1), drawn from the results dicts.

Every function takes the in-memory results of :mod:`pipeline.run` (numpy
arrays) or the same structure read back from ``results.json`` (lists, ``None``
for NaN) and returns a :class:`matplotlib.figure.Figure`.  Nothing is computed
here beyond unit conversion (dB re a peak, phase wrapped into [-360, 0) deg,
the fitted ideal 3-2-1-1 evaluated from its fitted parameters).  A segment
without data for a figure (bad data, Method III not available) gets the figure
with the reason written on it, never an exception.

:func:`render_all` draws every figure of one flight, writes each as
``<out_dir>/<name>.png`` and returns ``{name: (path, data_uri)}`` for embedding.
"""
from __future__ import annotations

import base64
import io
import math
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..estimate.margins import ExclusionZone  # noqa: E402

DPI = 110
RC = {"font.size": 8, "axes.titlesize": 8.5, "axes.labelsize": 8, "legend.fontsize": 6.8,
      "xtick.labelsize": 7, "ytick.labelsize": 7, "axes.grid": True, "grid.alpha": 0.35,
      "grid.linewidth": 0.5, "lines.linewidth": 1.2, "axes.titleweight": "bold"}

C_FLIGHT, C_REPLAY, C_LIN, C_III, C_LB, C_UB, C_ZONE = ("#1f5fa8", "#d9730d", "#222222", "#c0392b",
                                                       "#2e8b57", "#8e44ad", "#f5b7b1")
NICHOLS_F_MAX_HZ = 12.0  #: model curves are drawn up to this frequency on the Nichols charts
GAIN_LIM_DB = (-30.0, 25.0)
PHASE_LIM_DEG = (-360.0, 0.0)


# --------------------------------------------------------------------------- helpers

def _a(x) -> np.ndarray:
    """Float array from an array or a JSON list (None -> NaN)."""
    if x is None:
        return np.array([], dtype=float)
    return np.asarray(x, dtype=float).ravel()


def _num(x) -> float:
    return math.nan if x is None else float(x)


def _fresp(d: dict | None, f_max: float | None = None):
    """(f, gain_db, phase_deg) of a {f_hz, gain_db, phase_deg} dict, optionally up to f_max."""
    if not d:
        e = np.array([], dtype=float)
        return e, e, e
    f, g, p = _a(d.get("f_hz")), _a(d.get("gain_db")), _a(d.get("phase_deg"))
    if f_max is not None and f.size:
        k = f <= f_max
        f, g, p = f[k], g[k], p[k]
    return f, g, p


def wrap_phase(ph) -> np.ndarray:
    """Phase in degrees wrapped into [-360, 0) (the Nichols chart's axis)."""
    ph = _a(ph)
    return np.mod(ph, 360.0) - 360.0


def _broken(x, y, jump: float = 180.0):
    """Insert NaN where ``x`` jumps by more than ``jump`` (phase wrap) so lines do not cross the chart."""
    x, y = _a(x), _a(y)
    if x.size < 2:
        return x, y
    cut = np.nonzero(np.abs(np.diff(x)) > jump)[0] + 1
    return np.insert(x, cut, np.nan), np.insert(y, cut, np.nan)


def _db(x, ref) -> np.ndarray:
    x = np.abs(_a(x))
    with np.errstate(divide="ignore", invalid="ignore"):
        return 20.0 * np.log10(x / ref)


def _fig(w: float, h: float, **adjust) -> Figure:
    """A bare Figure (pyplot is never used: nothing keeps it alive once dropped).

    Margins are set by hand (``subplots_adjust``): a constrained layout doubles the drawing time.
    """
    fig = Figure(figsize=(w, h), dpi=DPI)
    fig.subplots_adjust(**adjust)
    return fig


def _styled(fn):
    """Draw under the report's rc settings (fonts, grid) whatever the caller's rcParams."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(RC):
            return fn(*args, **kwargs)
    return wrapper


def _note(ax, text: str, *, loc="center", color="#a00") -> None:
    """A reason written on the axes (wrapped)."""
    import textwrap

    text = "\n".join(textwrap.wrap(text, 60))
    if loc == "center":
        ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color=color, fontsize=8,
                bbox=dict(boxstyle="round", fc="white", ec=color, alpha=0.9))
    else:
        ax.text(0.02, 0.02, text, transform=ax.transAxes, ha="left", va="bottom", color=color, fontsize=7,
                bbox=dict(boxstyle="round", fc="white", ec=color, alpha=0.9))


def _method(seg: dict, source: str, name: str) -> dict | None:
    for m in (seg.get(source) or {}).get("methods", []) or []:
        if m.get("method") == name:
            return m
    return None


def _zone(results_or_zone) -> ExclusionZone:
    z = results_or_zone or {}
    try:
        return ExclusionZone(**{k: z[k] for k in ("gain_db", "phase_deg", "shape") if k in z})
    except (TypeError, ValueError):
        return ExclusionZone()


def _zone_of(results: dict | None) -> ExclusionZone:
    cfg = (results or {}).get("config") or {}
    return _zone(((cfg.get("methods") or {}).get("zone")))


def _seg_name(seg: dict) -> str:
    return str((seg.get("segment") or {}).get("name", "segment"))


def _why_missing(seg: dict, source: str = "flight") -> str:
    if seg.get("failed"):
        return f"not available: {seg['failed']}"
    if source not in seg:
        return f"not available: no {source} analysis for this segment"
    return "not available"


def _nichols_axes(ax, zone: ExclusionZone, *, title: str) -> None:
    ph, g = zone.outline()
    ax.fill(ph, g, color=C_ZONE, alpha=0.55, zorder=0, lw=0.8, ec="#c0392b", label="exclusion zone")
    ax.plot([-180], [0], marker="+", color="#c0392b", ms=9, mew=1.5, zorder=5)
    ax.set_xlim(*PHASE_LIM_DEG)
    ax.set_ylim(*GAIN_LIM_DB)
    ax.set_xticks(np.arange(-360, 1, 45))
    ax.set_xlabel("phase of β (deg)")
    ax.set_ylabel("gain of β (dB)")
    ax.set_title(title)


def _nichols_line(ax, d: dict | None, *, f_max=NICHOLS_F_MAX_HZ, **kw) -> bool:
    f, g, p = _fresp(d, f_max)
    ok = np.isfinite(g) & np.isfinite(p)
    if not ok.any():
        return False
    x, y = _broken(wrap_phase(p[ok]), g[ok])
    ax.plot(x, y, **kw)
    return True


def _nichols_points(ax, d: dict | None, **kw) -> bool:
    f, g, p = _fresp(d)
    ok = np.isfinite(g) & np.isfinite(p)
    if not ok.any():
        return False
    ax.plot(wrap_phase(p[ok]), g[ok], ls="none", **kw)
    return True


# --------------------------------------------------------------------------- Fig. 1

@_styled
def fig_envelope(results: dict) -> Figure:
    """Fig. 1: the flight's test points in the envelope (Mach vs altitude), gear up / down marked."""
    fig = _fig(5.6, 3.3, left=0.1, right=0.97, bottom=0.13, top=0.92)
    ax = fig.add_subplot()
    segs = results.get("segments") or []
    plotted = {True: False, False: False}
    for seg in segs:
        g = seg.get("segment") or {}
        m, h = _num(g.get("mach")), _num(g.get("alt_ft"))
        if not (math.isfinite(m) and math.isfinite(h)):
            continue
        down = bool(g.get("gear_down"))
        lab = None if plotted[down] else ("undercarriage down (∇)" if down else "undercarriage up (*)")
        plotted[down] = True
        ax.plot(m, h / 1000.0, ls="none", marker="v" if down else "*", ms=9 if down else 11,
                mfc="none" if down else C_FLIGHT, mec=C_REPLAY if down else C_FLIGHT, mew=1.4, label=lab)
        ax.annotate(str(g.get("name", "")).split("_")[-1], (m, h / 1000.0), xytext=(5, 5),
                    textcoords="offset points", fontsize=7)
    ax.set_xlabel("Mach number")
    ax.set_ylabel("pressure altitude (kft)")
    ax.set_title(f"Flight {results.get('flight', '')}: 3-2-1-1 test points in the envelope")
    ax.set_xlim(0.2, 1.0)
    ax.set_ylim(0, 45)
    if any(plotted.values()):
        ax.legend(loc="upper left")
    else:
        _note(ax, "no segments labelled")
    return fig


# --------------------------------------------------------------------------- Fig. A1

@_styled
def fig_input_quality(seg: dict) -> Figure:
    """Fig. A1: pilot stick vs the fitted ideal 3-2-1-1 (time), and their normalised spectra."""
    fig = _fig(7.2, 2.7, left=0.085, right=0.985, bottom=0.15, top=0.9, wspace=0.5)
    ax_t, ax_f = fig.subplots(1, 2, width_ratios=[1.15, 1])
    name = _seg_name(seg)
    ax_t.set_title(f"Fig. A1  {name}: pitch stick vs ideal 3-2-1-1")
    ax_f.set_title("Fig. A1  normalised Fourier transforms")
    ax_t.set_xlabel("time from window start (s)")
    ax_t.set_ylabel("stick (log units)")
    ax_f.set_xlabel("frequency (Hz)")
    ax_f.set_ylabel("|X| / max|ideal| (dB)")
    q, w = seg.get("quality"), seg.get("window")
    if not q or not w:
        why = _why_missing(seg)
        _note(ax_t, why)
        _note(ax_f, why)
        return fig
    t = _a(w.get("time_s"))
    t0 = t[0] if t.size else 0.0
    ax_t.plot(t - t0, _a(w.get("stick")), color=C_FLIGHT, lw=1.0, label="pilot stick")
    sf = q.get("stick_fit") or {}
    if sf and all(sf.get(k) is not None for k in ("start_s", "pulse_s", "amplitude")):
        from ..estimate.quality import ideal_3211

        ideal = _num(sf.get("offset", 0.0) or 0.0) + ideal_3211(
            t, start_s=float(sf["start_s"]), pulse_s=float(sf["pulse_s"]), amplitude=float(sf["amplitude"]))
        ax_t.plot(t - t0, ideal, color=C_LIN, lw=1.0, ls="--",
                  label=f"ideal, T = {float(sf['pulse_s']):.2f} s")
    if w.get("p1") is not None:
        ax2 = ax_t.twinx()
        ax2.plot(t - t0, _a(w.get("p1")), color=C_REPLAY, lw=0.8, alpha=0.8, label="P1 (deg, right)")
        ax2.set_ylabel("P1 (deg)", color=C_REPLAY, fontsize=7)
        ax2.tick_params(axis="y", colors=C_REPLAY, labelsize=6.5)
        ax2.grid(False)
        h1, l1 = ax_t.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax_t.legend(h1 + h2, l1 + l2, loc="upper right", fontsize=6.3)
    else:
        ax_t.legend(loc="lower right")
    f = _a(q.get("f_hz"))
    for key, lab, col, ls in (("ideal_db", "ideal 3-2-1-1", C_LIN, "--"), ("stick_db", "pilot stick", C_FLIGHT, "-"),
                              ("p1_db", "P1 (after stick filter)", C_REPLAY, "-"),
                              ("p2_db", "P2", "#777777", ":")):
        y = _a(q.get(key))
        if y.size == f.size and f.size:
            ax_f.plot(f, y, color=col, ls=ls, lw=1.0, label=lab)
    for key, lab in (("excitation_gc", "ω_gc"), ("excitation_pc", "ω_pc")):
        e = q.get(key) or {}
        fx = _num(e.get("f_hz"))
        if math.isfinite(fx):
            ax_f.axvline(fx, color="#999", lw=0.8, ls="-.")
            ax_f.text(fx, 1.0, f" {lab}", transform=ax_f.get_xaxis_transform(), fontsize=6.5, va="top",
                      ha="left", color="#555")
    ax_f.set_ylim(-80, 5)
    ax_f.set_xlim(0, max(5.0, float(np.nanmax(f)) if f.size else 5.0))
    ax_f.legend(loc="lower left", fontsize=6.3, ncols=2)
    return fig


# --------------------------------------------------------------------------- Figs. 4, 5

@_styled
def fig_methods_nichols(seg: dict, results: dict | None = None) -> Figure:
    """Figs. 4 and 5: Method I (closed loop, P1/P2) and Method II (open loop, q and Nz) Nichols
    plots, flight data and replay, with the linear model for reference."""
    zone = _zone_of(results)
    fig = _fig(7.2, 3.2, left=0.075, right=0.985, bottom=0.13, top=0.92, wspace=0.06)
    axs = fig.subplots(1, 2, sharey=True)
    name = _seg_name(seg)
    for ax, meth, fno in zip(axs, ("I", "II"), ("Fig. 4", "Fig. 5")):
        kind = "closed loop, P1 and P2" if meth == "I" else "open loop, q and Nz"
        _nichols_axes(ax, zone, title=f"{fno}  Method {meth} ({kind}): {name}")
        _nichols_line(ax, (seg.get("linear") or {}).get("beta"), color=C_LIN, ls="--", lw=1.0,
                      label="linear model")
        any_pts = False
        for source, col, mk in (("flight", C_FLIGHT, "o"), ("replay", C_REPLAY, "s")):
            m = _method(seg, source, meth)
            if m is not None:
                any_pts |= _nichols_points(ax, m.get("beta"), marker=mk, ms=2.6, color=col, mfc="none",
                                           mew=0.7, label=f"Method {meth}, {source}")
        if not any_pts:
            _note(ax, _why_missing(seg))
        ax.legend(loc="upper left", fontsize=6.3)
    axs[1].set_ylabel("")
    return fig


# --------------------------------------------------------------------------- Figs. 6, 7

@_styled
def fig_spectra(seg: dict, source: str = "flight", results: dict | None = None) -> Figure:
    """Figs. 6 and 7: Fourier transforms of P2 and q (top) / Nz (bottom) in dB re P2's peak with the
    cut-off lines, the ratio |q/P2| (|Nz/P2|) and its phase."""
    cfg = ((results or {}).get("config") or {}).get("methods") or {}
    cut = {"q": _num(cfg.get("q_cutoff_db", -35.0)), "nz": _num(cfg.get("nz_cutoff_db", -20.0))}
    fig = _fig(7.2, 4.0, left=0.075, right=0.985, bottom=0.095, top=0.935, wspace=0.34, hspace=0.36)
    axs = fig.subplots(2, 3)
    sp = (seg.get(source) or {}).get("spectra")
    rows = (("q", "q", "H_q", "q_bins", "Fig. 6", "deg/s/deg"), ("nz", "Nz", "H_nz", "nz_bins", "Fig. 7", "g/deg"))
    for r, (key, lab, hk, bk, fno, unit) in enumerate(rows):
        a_sp, a_g, a_p = axs[r]
        a_sp.set_title(f"{fno}  P2 and {lab} spectra ({source})")
        a_g.set_title(f"|{lab}/P2|")
        a_p.set_title(f"phase of {lab}/P2")
        a_sp.set_ylabel("dB re peak of |P2|")
        a_g.set_ylabel(f"gain (dB, {unit})")
        a_p.set_ylabel("phase (deg)")
        for a in axs[r]:
            a.set_xlabel("frequency (Hz)" if r == 1 else "")
        if not sp:
            for a in axs[r]:
                _note(a, _why_missing(seg, source))
            continue
        f = _a(sp.get("f_hz"))
        p2 = np.abs(_a(sp.get("p2")))
        ref = np.nanmax(p2) if p2.size and np.isfinite(p2).any() and np.nanmax(p2) > 0 else 1.0
        used = _a(sp.get(bk)) > 0.5
        a_sp.plot(f, _db(p2, ref), color=C_FLIGHT, lw=1.0, label="P2")
        a_sp.plot(f, _db(sp.get(key), ref), color=C_REPLAY, lw=1.0, label=lab)
        a_sp.axhline(cut[key], color="k", ls=":", lw=1.0, label=f"cut-off {cut[key]:g} dB")
        a_sp.set_ylim(-80, 45)
        a_sp.legend(loc="upper right", fontsize=6)
        hf, hg, hp = _fresp(sp.get(hk))
        if hf.size:
            a_g.plot(hf[~used], hg[~used], ls="none", marker="o", ms=2.2, mfc="none", color="#999",
                     mew=0.6, label="below cut-off")
            a_g.plot(hf[used], hg[used], ls="none", marker="o", ms=2.4, color=C_FLIGHT, label="used in fit")
            a_p.plot(hf[~used], wrap_phase(hp[~used]), ls="none", marker="o", ms=2.2, mfc="none", color="#999",
                     mew=0.6)
            a_p.plot(hf[used], wrap_phase(hp[used]), ls="none", marker="o", ms=2.4, color=C_FLIGHT)
            a_g.legend(loc="lower left", fontsize=6)
        a_p.set_ylim(-360, 0)
        a_p.set_yticks(np.arange(-360, 1, 90))
        for a in axs[r]:
            a.set_xlim(0, max(5.0, float(np.nanmax(f)) if f.size else 5.0))
    return fig


# --------------------------------------------------------------------------- Fig. 8

@_styled
def fig_freq_response(seg: dict, source: str = "flight") -> Figure:
    """Fig. 8: q/P2 and Nz/P2 frequency responses: Method II (points), Method III and the linear
    model (lines)."""
    fig = _fig(7.2, 3.6, left=0.075, right=0.985, bottom=0.11, top=0.925, wspace=0.2, hspace=0.08)
    axs = fig.subplots(2, 2, sharex=True)
    name = _seg_name(seg)
    d = seg.get(source) or {}
    sp = d.get("spectra") or {}
    fitp = d.get("fit_plant") or {}
    lin = seg.get("linear") or {}
    m3 = _method(seg, source, "III")
    for c, (hk, lab) in enumerate((("H_q", "q/P2 (deg/s/deg)"), ("H_nz", "Nz/P2 (g/deg)"))):
        a_g, a_p = axs[0, c], axs[1, c]
        a_g.set_title(f"Fig. 8  {lab}: {name} ({source})")
        a_g.set_ylabel("gain (dB)")
        a_p.set_ylabel("phase (deg)")
        a_p.set_xlabel("frequency (Hz)")
        f, g, p = _fresp(lin.get(hk), 6.0)
        if f.size:
            a_g.plot(f, g, color=C_LIN, ls="--", lw=1.0, label="linear model")
            x, y = _broken(wrap_phase(p), f)
            a_p.plot(y, x, color=C_LIN, ls="--", lw=1.0)
        f, g, p = _fresp(fitp.get(hk), 6.0)
        if f.size:
            a_g.plot(f, g, color=C_III, lw=1.3, label="Method III")
            x, y = _broken(wrap_phase(p), f)
            a_p.plot(y, x, color=C_III, lw=1.3)
        f, g, p = _fresp(sp.get(hk))
        if f.size:
            a_g.plot(f, g, ls="none", marker="o", ms=2.4, mfc="none", mew=0.7, color=C_FLIGHT, label="Method II")
            a_p.plot(f, wrap_phase(p), ls="none", marker="o", ms=2.4, mfc="none", mew=0.7, color=C_FLIGHT)
        if not sp:
            _note(a_g, _why_missing(seg, source))
        elif not fitp and m3 is not None:
            _note(a_g, f"Method III: {m3.get('status', 'not available')}", loc="lower left")
        if a_g.get_legend_handles_labels()[0]:
            a_g.legend(loc="upper right", fontsize=6.3)
        a_p.set_ylim(-360, 0)
        a_p.set_yticks(np.arange(-360, 1, 90))
        a_p.set_xlim(0, 5.0)
    return fig


# --------------------------------------------------------------------------- Figs. 9, 10

@_styled
def fig_nichols(seg: dict, source: str = "flight", results: dict | None = None) -> Figure:
    """Figs. 9 (replay) and 10 (flight data): the broken loop from Method III, the linear model,
    the XLB / XUB bound models, the exclusion zone and the crossings."""
    zone = _zone_of(results)
    fig = _fig(4.6, 3.9, left=0.13, right=0.97, bottom=0.11, top=0.93)
    ax = fig.add_subplot()
    name = _seg_name(seg)
    fno = "Fig. 10" if source == "flight" else "Fig. 9"
    what = "flight data" if source == "flight" else "replay (ELS)"
    _nichols_axes(ax, zone, title=f"{fno}  Method III, {what}: {name}")
    lin = seg.get("linear") or {}
    _nichols_line(ax, lin.get("beta"), color=C_LIN, ls="--", lw=1.1, label="linear model")
    m3 = _method(seg, source, "III")
    fit = (m3 or {}).get("fit") or {}
    _nichols_line(ax, fit.get("beta_lower"), color=C_LB, ls="-.", lw=0.9, label="XLB (lower bounds)")
    _nichols_line(ax, fit.get("beta_upper"), color=C_UB, ls=":", lw=1.1, label="XUB (upper bounds)")
    ok = m3 is not None and _nichols_line(ax, m3.get("beta"), color=C_III, lw=1.5, label="Method III")
    for cr_list, col, lab in (((m3 or {}).get("crossings"), C_III, "Method III crossings"),
                              (lin.get("crossings"), C_LIN, "linear-model crossings")):
        first = True
        for cr in cr_list or []:
            g, p = _num(cr.get("gain_db")), _num(cr.get("phase_deg"))
            if not (math.isfinite(g) and math.isfinite(p)):
                continue
            mk = "o" if cr.get("kind") == "gain" else "D"
            ax.plot(wrap_phase([p])[0], g, ls="none", marker=mk, ms=5, mfc="none" if col == C_LIN else col,
                    mec=col, mew=1.0, zorder=6, label=lab if first else None)
            first = False
    z = (m3 or {}).get("zone") or {}
    if z and math.isfinite(_num(z.get("phase_deg"))) and math.isfinite(_num(z.get("gain_db"))):
        ax.plot(wrap_phase([_num(z["phase_deg"])])[0], _num(z["gain_db"]), ls="none", marker="x", ms=7,
                color="#000", mew=1.3, zorder=7, label="closest approach")
    if not ok:
        reason = (m3 or {}).get("status") if m3 else _why_missing(seg, source)
        _note(ax, f"Method III not available: {reason}" if m3 else reason, loc="lower left")
    ax.legend(loc="upper left", fontsize=6.0, ncols=2, framealpha=0.9)
    return fig


# --------------------------------------------------------------------------- all figures

FIGURES = ("input", "methods", "spectra", "freqresp", "nichols_replay", "nichols_flight")


def figure_names(results: dict) -> list[str]:
    """Names of the figures :func:`render_all` writes, in report order."""
    names = [f"F{results.get('flight', '')}_envelope"]
    for seg in results.get("segments") or []:
        n = _seg_name(seg)
        names += [f"{n}_{k}" for k in FIGURES]
    return names


def _draw(name_kind: str, seg: dict, results: dict) -> Figure:
    if name_kind == "input":
        return fig_input_quality(seg)
    if name_kind == "methods":
        return fig_methods_nichols(seg, results)
    if name_kind == "spectra":
        return fig_spectra(seg, "flight", results)
    if name_kind == "freqresp":
        return fig_freq_response(seg, "flight")
    if name_kind == "nichols_replay":
        return fig_nichols(seg, "replay", results)
    if name_kind == "nichols_flight":
        return fig_nichols(seg, "flight", results)
    raise ValueError(name_kind)


def save(fig: Figure, path: Path) -> str:
    """Write ``fig`` as PNG to ``path``; the data URI of the same bytes (for embedding)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    data = buf.getvalue()
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)
    fig.clf()
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _render_segment(args) -> dict[str, tuple[Path, str]]:
    seg, results, out_dir = args
    sn = _seg_name(seg)
    out = {}
    with matplotlib.rc_context(RC):  # savefig reads rcParams too
        for kind in FIGURES:
            name = f"{sn}_{kind}"
            p = Path(out_dir) / f"{name}.png"
            out[name] = (p, save(_draw(kind, seg, results), p))
    return out


def _workers(requested: int | None, n_jobs: int) -> int:
    import multiprocessing as mp
    import os

    if requested is None:
        env = os.environ.get("MARGINS_FIGURE_WORKERS", "")
        requested = int(env) if env.isdigit() else min(2, os.cpu_count() or 1)
    if (requested <= 1 or n_jobs <= 1 or mp.current_process().daemon or mp.parent_process() is not None
            or "fork" not in mp.get_all_start_methods()):
        return 1  # inside a worker (campaign pool, dask) the cores are already busy; no fork: stay serial
    return min(requested, n_jobs)


# A figure of a segment without data draws an empty legend box at most: not worth a warning
# on the engineer's terminal.
warnings.filterwarnings("ignore", message="No artists with labels found to put in legend")

def render_all(results: dict, out_dir, *, workers: int | None = None) -> dict[str, tuple[Path, str]]:
    """Draw and write every figure of one flight into ``out_dir``; ``{name: (path, data_uri)}``.

    The segments' figures are drawn in up to ``workers`` forked processes (default: 2, or
    ``$MARGINS_FIGURE_WORKERS``; serial inside a worker process (campaign) or where fork is
    missing, and serial again if the pool fails).  The result does not depend on the number of workers.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    flight = results.get("flight", "")
    out = {}
    name = f"F{flight}_envelope"
    p = out_dir / f"{name}.png"
    segs = list(results.get("segments") or [])
    jobs = [(seg, {"config": results.get("config"), "flight": flight}, out_dir) for seg in segs]
    n = _workers(workers, len(jobs))
    parts = None
    if n > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        try:
            with ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("fork")) as ex:
                futs = [ex.submit(_render_segment, j) for j in jobs]
                with matplotlib.rc_context(RC):
                    out[name] = (p, save(fig_envelope(results), p))
                parts = [f.result() for f in futs]
        except (OSError, RuntimeError, ImportError):  # BrokenProcessPool is a RuntimeError
            parts = None
    if parts is None:
        with matplotlib.rc_context(RC):
            out[name] = (p, save(fig_envelope(results), p))
        parts = [_render_segment(j) for j in jobs]
    for part in parts:
        out.update(part)
    return out


__all__ = ["fig_envelope", "fig_input_quality", "fig_methods_nichols", "fig_spectra", "fig_freq_response",
           "fig_nichols", "render_all", "figure_names", "wrap_phase", "save", "FIGURES", "DPI"]

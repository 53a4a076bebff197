"""The report's figures of signals and spectra: Figs. 1 (envelope), A1 (input quality), 6, 7
(Fourier transforms) and 8 (q and Nz responses).

Each function takes the typed results (:class:`~pipeline.results.schema.FlightResults`
or one :class:`~pipeline.results.schema.SegmentResult`) and returns a
:class:`~matplotlib.figure.Figure`.  Nothing is computed beyond unit conversion
(dB re a peak, phase wrapped into [-360, 0) deg, or continuous on one turn for
Fig. 8's lines, the measured points on their turn); the legends stand below the
axes, the text at 7 pt or more in the PDF; the fitted ideal 3-2-1-1 is
drawn from its fitted switching instants and levels.  A segment without data for
a figure gets the figure with the reason (from the model) written on it.

A segment figure is its fixed part, ``layout_*()`` (axes, labels, fixed limits),
and what a segment draws on it, ``fill_*(fig, seg, ...)``; ``fig_*`` is the two
on a new figure, and :func:`pipeline.report.render.render_all` reuses one layout
for all the segments of a flight (:class:`pipeline.report.style.Reusable`).
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..results.schema import FlightResults, IdealFitRecord, Quality, SegmentResult, Signals, SpectraRecord
from .style import (C_FLIGHT, C_III, C_LIN, C_REPLAY, C_UNUSED, PHASE_TICKS_DEG, PRINTED_AS, RESPONSE_F_MAX_HZ,
                    arr, db, follow, freq_axis_max, fresp, legend, method_unavailable, new_figure, note, num, peak,
                    phase_span, printed, styled, unavailable, wrap_phase)

#: levels of the ideal 3-2-1-1 between its switching instants, in units of its amplitude
_IDEAL_LEVELS = np.array([0.0, 1.0, -1.0, 1.0, -1.0, 0.0])


# --------------------------------------------------------------------------- Fig. 1

W_ENVELOPE, W_WIDE = 5.6, 7.2  #: figure widths (in): Fig. 1, and the figures across the page


def legend_below(ax, y: float, ncols: int, handles=None, labels=None, x: float | None = None,
                 side: str = "center") -> None:
    """A legend outside the axes, its top at ``y`` (figure fraction): centred under the axes (or at ``x``), or
    aligned with their ``side`` ("left", "right")."""
    box = ax.get_position()
    at = {"left": box.x0, "right": box.x1}.get(side, (box.x0 + box.x1) / 2 if x is None else x)
    legend(ax, handles, labels, loc=f"upper {side}", bbox_to_anchor=(at, y),
           bbox_transform=ax.figure.transFigure, ncols=ncols, frameon=False, borderaxespad=0.0, columnspacing=1.2)


@styled
@printed(PRINTED_AS["envelope"], W_ENVELOPE)
def fig_envelope(results: FlightResults) -> Figure:
    """Fig. 1: the flight's test points in the envelope (Mach vs altitude), gear up / down marked."""
    fig = new_figure(W_ENVELOPE, 3.6, left=0.12, right=0.97, bottom=0.25, top=0.91)
    ax = fig.add_subplot()
    labelled = set()
    for seg in results.segments:
        g = seg.segment
        if g.mach is None or g.alt_ft is None:
            continue
        down = g.gear_down
        lab = None if down in labelled else ("undercarriage down (∇)" if down else "undercarriage up (*)")
        labelled.add(down)
        h_kft = g.alt_ft / 1000.0
        ax.plot(g.mach, h_kft, ls="none", marker="v" if down else "*", ms=9 if down else 11,
                mfc="none" if down else C_FLIGHT, mec=C_REPLAY if down else C_FLIGHT, mew=1.4, label=lab)
        ax.annotate(g.name.split("_")[-1], (g.mach, h_kft), xytext=(5, 5), textcoords="offset points")
    ax.set_xlabel("Mach number")
    ax.set_ylabel("pressure altitude (kft)")
    ax.set_title(f"Flight {results.flight}: 3-2-1-1 test points in the envelope")
    ax.set_xlim(0.2, 1.0)
    ax.set_ylim(0, 45)
    if labelled:
        legend_below(ax, 0.075, 2)
    else:
        note(ax, "no segments labelled")
    return fig


# --------------------------------------------------------------------------- Fig. A1

def _ideal_steps(fit: IdealFitRecord, t: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The fitted ideal as a staircase (x, y) over the times ``t``; None when the fit has no switches."""
    s = arr(fit.ideal_switch_s)
    if s.size != 5 or not np.isfinite(s).all() or fit.amplitude is None or not t.size:
        return None
    x = np.concatenate([[min(t[0], s[0])], s, [max(t[-1], s[-1])]])
    y = num(fit.offset or 0.0) + fit.amplitude * _IDEAL_LEVELS
    return x, np.append(y, y[-1])


_A1_LEGEND_Y = 0.15  #: Fig. A1: the top of the legends (figure fraction), below the axes


def _stick_panel(ax, ax2, w: Signals, q: Quality) -> None:
    """Pilot stick and the fitted ideal (left axis), P1 (right axis)."""
    t = arr(w.time_s)
    t0 = t[0] if t.size else 0.0
    ax.plot(t - t0, arr(w.stick), color=C_FLIGHT, lw=1.0, label="pilot stick")
    steps = _ideal_steps(q.stick_fit, t)
    if steps is not None:
        ax.step(steps[0] - t0, steps[1], where="post", color=C_LIN, lw=1.0, ls="--",
                label=f"ideal, T = {num(q.stick_fit.pulse_s):.2f} s")
    ax2.plot(t - t0, arr(w.p1), color=C_REPLAY, lw=0.8, alpha=0.8, label="P1 (deg, right)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    legend_below(ax, _A1_LEGEND_Y, 2, h1 + h2, l1 + l2, side="left")


def _quality_spectra_panel(ax, q: Quality) -> None:
    """Normalised spectra of the ideal, the stick, P1 and P2, with the crossover frequencies."""
    f = arr(q.f_hz)
    for y, lab, col, ls in ((q.ideal_db, "ideal 3-2-1-1", C_LIN, "--"), (q.stick_db, "pilot stick", C_FLIGHT, "-"),
                            (q.p1_db, "P1 (stick filter)", C_REPLAY, "-"), (q.p2_db, "P2", "#777777", ":")):
        y = arr(y)
        if f.size and y.size == f.size:
            ax.plot(f, y, color=col, ls=ls, lw=1.0, label=lab)
    for e, lab in ((q.excitation_gc, "ω_gc"), (q.excitation_pc, "ω_pc")):
        if e.f_hz is not None:
            ax.axvline(e.f_hz, color="#999", lw=0.8, ls="-.")
            ax.text(e.f_hz, 1.0, f" {lab}", transform=ax.get_xaxis_transform(), va="top",
                    ha="left", color="#555")
    ax.set_xlim(0, freq_axis_max(f))
    legend_below(ax, _A1_LEGEND_Y, 2, side="right")


@printed(PRINTED_AS["input"], W_WIDE)
def layout_input_quality() -> Figure:
    """The fixed part of Fig. A1: stick and P1 against time (left), normalised spectra (right); legends below."""
    fig = new_figure(W_WIDE, 3.4, left=0.115, right=0.985, bottom=0.3, top=0.91, wspace=0.5)
    ax_t, ax_f = fig.subplots(1, 2, width_ratios=[1.15, 1])
    ax_f.set_title("Fig. A1  normalised spectra")
    ax_t.set_xlabel("time from window start (s)")
    ax_t.set_ylabel("stick (log units)")
    ax_f.set_xlabel("frequency (Hz)")
    ax_f.set_ylabel("|X| / max|ideal| (dB)")
    ax_f.set_ylim(-80, 5)
    ax2 = ax_t.twinx()
    ax2.set_ylabel("P1 (deg)", color=C_REPLAY)
    ax2.tick_params(axis="y", colors=C_REPLAY)
    ax2.grid(False)
    return fig


@printed(PRINTED_AS["input"], W_WIDE)
def fill_input_quality(fig: Figure, seg: SegmentResult) -> Figure:
    """Draw a segment's stick, fitted ideal, P1 and their spectra on :func:`layout_input_quality`."""
    ax_t, ax_f, ax2 = fig.axes
    ax_t.set_title(f"Fig. A1  {seg.segment.name}: pitch stick vs ideal 3-2-1-1")
    sd = seg.source_data("flight")
    if seg.quality is None or sd is None or sd.window.time_s is None:
        why = unavailable(seg) if seg.failed or sd is None else "not available: input quality not graded"
        note(ax_t, why)
        note(ax_f, why)
        ax2.set_visible(False)
        return fig
    _stick_panel(ax_t, ax2, sd.window, seg.quality)
    _quality_spectra_panel(ax_f, seg.quality)
    return fig


@styled
def fig_input_quality(seg: SegmentResult) -> Figure:
    """Fig. A1: pilot stick vs the fitted ideal 3-2-1-1 (time), and their normalised spectra."""
    return fill_input_quality(layout_input_quality(), seg)


# --------------------------------------------------------------------------- Figs. 6, 7

_SPECTRA_ROWS = (("q", "q", "Fig. 6", "deg/s/deg"), ("nz", "Nz", "Fig. 7", "g/deg"))


def _spectra_row(axs, sp: SpectraRecord, key: str, lab: str, cutoff_db: float, y: float) -> None:
    """One row of Figs. 6/7: P2 and q (Nz) in dB re |P2|'s peak, |q/P2| (|Nz/P2|) and its phase; the row's
    legend below it, its top at ``y`` (figure fraction)."""
    a_sp, a_g, a_p = axs
    f = arr(sp.f_hz)
    ref = peak(sp.p2)
    a_sp.plot(f, db(sp.p2, ref), color=C_FLIGHT, lw=1.0, label="P2")
    a_sp.plot(f, db(getattr(sp, key), ref), color=C_REPLAY, lw=1.0, label=lab)
    a_sp.axhline(cutoff_db, color="k", ls=":", lw=1.0, label=f"cut-off {cutoff_db:g} dB")
    hf, hg, hp = fresp(getattr(sp, f"H_{key}"))
    used = np.asarray(getattr(sp, f"{key}_bins"), dtype=bool)
    if hf.size and used.size == hf.size:
        hp = wrap_phase(hp)
        off = dict(ls="none", marker="o", ms=2.2, mfc="none", color=C_UNUSED, mew=0.6)
        on = dict(ls="none", marker="o", ms=2.4, color=C_FLIGHT)
        a_g.plot(hf[~used], hg[~used], label="below cut-off", **off)
        a_g.plot(hf[used], hg[used], label="used in fit", **on)
        a_p.plot(hf[~used], hp[~used], **off)
        a_p.plot(hf[used], hp[used], **on)
    h, lab = (sum(x, []) for x in zip(*(a.get_legend_handles_labels() for a in (a_sp, a_g))))
    legend_below(a_g, y, 5, h, lab)
    for a in axs:
        a.set_xlim(0, freq_axis_max(f))


#: Figs. 6, 7: the top of each row's legend (figure fraction), below the row
_SPECTRA_LEGEND_Y = (0.565, 0.085)


@printed(PRINTED_AS["spectra"], W_WIDE)
def layout_spectra() -> Figure:
    """The fixed part of Figs. 6, 7: spectra, gain and phase of q/P2 (top row) and Nz/P2 (bottom row); each
    row's legend below it."""
    fig = new_figure(W_WIDE, 5.0, left=0.11, right=0.985, bottom=0.19, top=0.94, wspace=0.42, hspace=0.62)
    axs = fig.subplots(2, 3)
    for r, (_, lab, _, unit) in enumerate(_SPECTRA_ROWS):
        a_sp, a_g, a_p = axs[r]
        a_g.set_title(f"|{lab}/P2|")
        a_p.set_title(f"phase of {lab}/P2")
        a_sp.set_ylabel("dB re peak of |P2|")
        a_g.set_ylabel(f"gain (dB, {unit})")
        a_p.set_ylabel("phase (deg)")
        a_sp.set_ylim(-80, 45)
        a_p.set_ylim(-360, 0)
        a_p.set_yticks(PHASE_TICKS_DEG)
        if r == 1:
            for a in axs[r]:
                a.set_xlabel("frequency (Hz)")
    return fig


@printed(PRINTED_AS["spectra"], W_WIDE)
def fill_spectra(fig: Figure, seg: SegmentResult, source: str = "flight", *, q_cutoff_db: float = -35.0,
                 nz_cutoff_db: float = -20.0) -> Figure:
    """Draw a segment's spectra and measured responses on :func:`layout_spectra`."""
    cut = {"q": q_cutoff_db, "nz": nz_cutoff_db}
    sd = seg.source_data(source)
    for r, (key, lab, fno, _) in enumerate(_SPECTRA_ROWS):
        row = fig.axes[3 * r:3 * r + 3]
        row[0].set_title(f"{fno}  P2 and {lab} spectra ({source})")
        if sd is None:
            for a in row:
                note(a, unavailable(seg, source))
            continue
        _spectra_row(row, sd.spectra, key, lab, cut[key], _SPECTRA_LEGEND_Y[r])
    return fig


@styled
def fig_spectra(seg: SegmentResult, source: str = "flight", *, q_cutoff_db: float = -35.0,
                nz_cutoff_db: float = -20.0) -> Figure:
    """Figs. 6 and 7: Fourier transforms of P2 and q (top) / Nz (bottom) in dB re P2's peak with the
    cut-off lines, the ratio |q/P2| (|Nz/P2|) and its phase."""
    return fill_spectra(layout_spectra(), seg, source, q_cutoff_db=q_cutoff_db, nz_cutoff_db=nz_cutoff_db)


# --------------------------------------------------------------------------- Fig. 8

def _model_lines(a_g, a_p, seg: SegmentResult, key: str, fit) -> tuple[np.ndarray, np.ndarray]:
    """The linear model and Method III as lines, each phase continuous (``np.unwrap``): the linear model's on
    the turn that puts its median in [-360, 0), Method III's on the turn nearest to it.  The reference
    phase curve (f, phase) the measured points follow: the linear model's, else Method III's."""
    ref = (np.array([]), np.array([]))
    for r, col, lw, lab, ls in ((getattr(seg.linear, key), C_LIN, 1.0, "linear model", "--"),
                                (getattr(fit, key) if fit is not None else None, C_III, 1.3, "Method III", "-")):
        f, g, p = fresp(r, RESPONSE_F_MAX_HZ)
        ok = np.isfinite(f) & np.isfinite(g) & np.isfinite(p)
        f, g, p = f[ok], g[ok], p[ok]
        if not f.size:
            continue
        p = np.unwrap(p, period=360.0)
        if ref[0].size:  # the turn nearest to the reference
            p = p + 360.0 * np.round((np.interp(f[0], *ref) - p[0]) / 360.0)
        else:
            p = p - 360.0 * (np.floor(np.median(p) / 360.0) + 1.0)
            ref = (f, p)
        a_g.plot(f, g, color=col, ls=ls, lw=lw, label=lab)
        a_p.plot(f, p, color=col, ls=ls, lw=lw)
    return ref


def _response_column(a_g, a_p, seg: SegmentResult, source: str, key: str) -> None:
    """One column of Fig. 8: the linear model and Method III (lines), Method II (points, on the lines' turn)."""
    sd, e = seg.source_data(source), seg.estimate(source, "III")
    fit = e.fit if e is not None else None
    ref = _model_lines(a_g, a_p, seg, key, fit)
    lim, ticks = phase_span([ln.get_ydata() for ln in a_p.lines], [np.zeros(len(ln.get_ydata())) for ln in a_p.lines],
                            (-360.0, 0.0), step=90.0)
    a_p.set_ylim(*lim)
    a_p.set_yticks(ticks)
    if sd is None:
        note(a_g, unavailable(seg, source))
        return
    f, g, p = fresp(getattr(sd.spectra, key))
    p = follow(f, p, *ref)
    pts = dict(ls="none", marker="o", ms=2.6, mfc="none", mew=0.7, color=C_FLIGHT)
    coh = next((c for c in sd.spectra.coherence if c.response == key), None)
    if coh is not None and len(coh.gain_error_db) == len(f):  # +-1 sigma random error (Bendat & Piersol)
        bar = dict(ls="none", ecolor=C_FLIGHT, elinewidth=0.5, alpha=0.45, capsize=0)
        a_g.errorbar(f, g, yerr=np.nan_to_num(np.asarray(coh.gain_error_db, dtype=float), nan=0.0), **bar)
        a_p.errorbar(f, p, yerr=np.nan_to_num(np.asarray(coh.phase_error_deg, dtype=float), nan=0.0), **bar)
        lab2 = f"Method II (±1σ random error, γ² over {coh.n_avg} bins)"
    else:
        lab2 = "Method II"
    a_g.plot(f, g, label=lab2, **pts)
    a_p.plot(f, p, **pts)
    if fit is None:
        note(a_g, f"Method III: {e.status}" if e is not None else method_unavailable(seg, source, "III"),
             loc="lower left")


_RESPONSES = (("H_q", "q/P2 (deg/s/deg)"), ("H_nz", "Nz/P2 (g/deg)"))


@printed(PRINTED_AS["freqresp"], W_WIDE)
def layout_freq_response() -> Figure:
    """The fixed part of Fig. 8: gain (top) and phase (bottom) of q/P2 (left) and Nz/P2 (right); the legend
    below."""
    fig = new_figure(W_WIDE, 4.4, left=0.11, right=0.985, bottom=0.22, top=0.93, wspace=0.22, hspace=0.08)
    axs = fig.subplots(2, 2, sharex=True)
    for c in range(2):
        a_g, a_p = axs[0, c], axs[1, c]
        a_g.set_ylabel("gain (dB)")
        a_p.set_ylabel("phase (deg)")
        a_p.set_xlabel("frequency (Hz)")
        a_p.set_ylim(-360, 0)
        a_p.set_yticks(PHASE_TICKS_DEG)
        a_p.set_xlim(0, 5.0)
    return fig


@printed(PRINTED_AS["freqresp"], W_WIDE)
def fill_freq_response(fig: Figure, seg: SegmentResult, source: str = "flight") -> Figure:
    """Draw a segment's q/P2 and Nz/P2 responses on :func:`layout_freq_response`."""
    (g_q, g_nz, p_q, p_nz) = fig.axes
    handles, labels = [], []
    for a_g, a_p, (key, lab) in ((g_q, p_q, _RESPONSES[0]), (g_nz, p_nz, _RESPONSES[1])):
        a_g.set_title(f"{lab}: {seg.segment.name} ({source})")  # the caption says "Fig. 8"
        _response_column(a_g, a_p, seg, source, key)
        for h, t in zip(*a_g.get_legend_handles_labels()):
            if t not in labels:
                handles.append(h)
                labels.append(t)
    legend_below(p_q, 0.075, 3, handles, labels, x=0.5)
    return fig


@styled
def fig_freq_response(seg: SegmentResult, source: str = "flight") -> Figure:
    """Fig. 8: q/P2 and Nz/P2 frequency responses: Method II (points), Method III and the linear
    model (lines)."""
    return fill_freq_response(layout_freq_response(), seg, source)


__all__ = ["fig_envelope", "layout_input_quality", "fill_input_quality", "fig_input_quality", "layout_spectra",
           "fill_spectra", "fig_spectra", "layout_freq_response", "fill_freq_response", "fig_freq_response"]

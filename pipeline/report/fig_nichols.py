"""The Nichols charts of the report: Figs. 4 and 5 (Methods I and II) and 9, 10 (Method III).

Each function takes a :class:`~pipeline.results.model.SegmentResult` and the
exclusion zone of the run (``results.settings.methods.zone``) and returns a
:class:`~matplotlib.figure.Figure`.  The curves are the model's loop responses
(phase wrapped into [-360, 0) deg); where a curve is missing the reason from
the model is written on the chart.

A segment figure is its fixed part, ``layout_*()`` (axes, labels, fixed limits),
and what a segment draws on it, ``fill_*(fig, seg, ...)``; ``fig_*`` is the two
on a new figure, and :func:`pipeline.report.render.render_all` reuses one layout
for all the segments of a flight (:class:`pipeline.report.style.Reusable`).
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..estimate.margins import ExclusionZone
from ..results.model import Crossing, FreqResponse, SegmentResult, ZoneCheck
from .style import (C_FLIGHT, C_III, C_LB, C_LIN, C_REPLAY, C_UB, C_ZONE, GAIN_LIM_DB, NICHOLS_F_MAX_HZ,
                    PHASE_LIM_DEG, broken, fresp, has_curve, legend, method_unavailable, new_figure, note, num,
                    styled, wrap_phase)

_PHASE_TICKS = np.arange(-360, 1, 45)
#: the frequencies marked (a dot and its value) along the Method III and linear-model curves of Figs. 9, 10, Hz
MARK_F_HZ = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0)
_SOURCES = (("flight", C_FLIGHT, "o"), ("replay", C_REPLAY, "s"))


# --------------------------------------------------------------------------- the chart and its curves

def nichols_axes(ax, zone: ExclusionZone, *, title: str = "") -> None:
    """Nichols axes: phase (deg) [-360, 0], gain (dB), the exclusion zone and the critical point."""
    ph, g = zone.outline()
    ax.fill(ph, g, color=C_ZONE, alpha=0.55, zorder=0, lw=0.8, ec=C_III, label="exclusion zone")
    ax.plot([-180], [0], marker="+", color=C_III, ms=9, mew=1.5, zorder=5)
    ax.set_xlim(*PHASE_LIM_DEG)
    ax.set_ylim(*GAIN_LIM_DB)
    ax.set_xticks(_PHASE_TICKS)
    ax.set_xlabel("phase of β (deg)")
    ax.set_ylabel("gain of β (dB)")
    ax.set_title(title)


def nichols_line(ax, r: FreqResponse | None, *, f_max: float = NICHOLS_F_MAX_HZ, **kw) -> bool:
    """A response as a line (broken at phase wraps); False when it has no finite point."""
    _, g, p = fresp(r, f_max)
    ok = np.isfinite(g) & np.isfinite(p)
    if not ok.any():
        return False
    x, y = broken(wrap_phase(p[ok]), g[ok])
    ax.plot(x, y, **kw)
    return True


def nichols_points(ax, r: FreqResponse | None, **kw) -> bool:
    """A measured response as points; False when it has no finite point."""
    _, g, p = fresp(r)
    ok = np.isfinite(g) & np.isfinite(p)
    if not ok.any():
        return False
    ax.plot(wrap_phase(p[ok]), g[ok], ls="none", **kw)
    return True


def frequency_points(r: FreqResponse | None, marks=MARK_F_HZ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f, phase wrapped, gain) of the response ``r`` at the ``marks`` within its frequency range.

    Read off the curve as given (linear in log frequency between its two neighbouring points; the phase is
    the model's, unwrapped, so it is interpolated before it is wrapped): the chart's marks, nothing else.
    """
    f, g, p = fresp(r)
    ok = np.isfinite(f) & np.isfinite(g) & np.isfinite(p) & (f > 0)
    f, g, p = f[ok], g[ok], p[ok]
    e = np.array([], dtype=float)
    if f.size < 2:
        return e, e, e
    k = np.argsort(f, kind="stable")
    f, g, p = f[k], g[k], p[k]
    m = np.array([x for x in marks if f[0] <= x <= f[-1]], dtype=float)
    if not m.size:
        return e, e, e
    lf, lm = np.log10(f), np.log10(m)
    return m, wrap_phase(np.interp(lm, lf, p)), np.interp(lm, lf, g)


def frequency_marks(ax, r: FreqResponse | None, *, color: str, filled: bool, label: str | None = None,
                    offset: tuple[float, float] = (4, 3), ha: str = "left") -> None:
    """Dots at :data:`MARK_F_HZ` along a curve, each with its frequency (Hz) written beside it."""
    m, x, y = frequency_points(r)
    if not m.size:
        return
    ax.plot(x, y, ls="none", marker="o", ms=3.0, mfc=color if filled else "white", mec=color, mew=0.8, zorder=8,
            label=label)
    for f, xi, yi in zip(m, x, y):
        ax.annotate(f"{f:g}", (xi, yi), xytext=offset, textcoords="offset points", fontsize=5.5, color=color,
                    ha=ha, zorder=8)


def crossing_marks(ax, crossings: list[Crossing], *, color: str, label: str, filled: bool) -> None:
    """The crossings of a loop: ○ gain, ◆ phase (one legend entry)."""
    first = True
    for c in crossings:
        g, p = num(c.gain_db), num(c.phase_deg)
        if not (np.isfinite(g) and np.isfinite(p)):
            continue
        ax.plot(wrap_phase([p])[0], g, ls="none", marker="o" if c.kind == "gain" else "D", ms=5,
                mfc=color if filled else "none", mec=color, mew=1.0, zorder=6, label=label if first else None)
        first = False


def closest_approach(ax, z: ZoneCheck | None) -> None:
    """× at the loop's closest approach to the exclusion zone."""
    if z is None or z.phase_deg is None or z.gain_db is None:
        return
    ax.plot(wrap_phase([z.phase_deg])[0], z.gain_db, ls="none", marker="x", ms=7, color="#000", mew=1.3,
            zorder=7, label="closest approach")


# --------------------------------------------------------------------------- Figs. 4, 5

def layout_methods(zone: ExclusionZone | None = None) -> Figure:
    """The fixed part of Figs. 4, 5: two Nichols charts side by side."""
    fig = new_figure(7.2, 3.2, left=0.075, right=0.985, bottom=0.13, top=0.92, wspace=0.06)
    axs = fig.subplots(1, 2, sharey=True)
    for ax in axs:
        nichols_axes(ax, zone or ExclusionZone())
    axs[1].set_ylabel("")
    return fig


def fill_methods(fig: Figure, seg: SegmentResult) -> Figure:
    """Draw a segment's Methods I and II (flight and replay) and the linear model on :func:`layout_methods`."""
    for ax, meth, fno in zip(fig.axes, ("I", "II"), ("Fig. 4", "Fig. 5")):
        kind = "closed loop, P1 and P2" if meth == "I" else "open loop, q and Nz"
        ax.set_title(f"{fno}  Method {meth} ({kind}): {seg.segment.name}")
        nichols_line(ax, seg.linear.beta, color=C_LIN, ls="--", lw=1.0, label="linear model")
        drawn = False
        for source, col, mk in _SOURCES:
            e = seg.estimate(source, meth)
            if e is not None:
                drawn |= nichols_points(ax, e.beta, marker=mk, ms=2.6, color=col, mfc="none", mew=0.7,
                                        label=f"Method {meth}, {source}")
        if not drawn:
            note(ax, method_unavailable(seg, "flight", meth))
        legend(ax, loc="upper left", fontsize=6.3)
    return fig


@styled
def fig_methods_nichols(seg: SegmentResult, *, zone: ExclusionZone | None = None) -> Figure:
    """Figs. 4 and 5: Method I (closed loop, P1/P2) and Method II (open loop, q and Nz) Nichols
    plots, flight data and replay, with the linear model for reference."""
    return fill_methods(layout_methods(zone), seg)


# --------------------------------------------------------------------------- Figs. 9, 10

C_IV = "#1b7f6b"  #: Method IV's colour


def interval_bars(ax, margins, *, color: str, label: str | None, dx: float = 0.0) -> bool:
    """A model's margin intervals on the chart: the gain margins as vertical bars on the -180° line
    (from -gm_hi to -gm_lo dB), the phase margin as a horizontal bar on the 0 dB line (from -180 + pm_lo to
    -180 + pm_hi deg), each through its estimate.  ``dx`` shifts the vertical bars (deg) so that two
    methods' bars stand side by side.  False when there is no interval to draw."""
    ci = margins.interval if margins is not None else None
    if ci is None:
        return False
    drawn = False
    kw = dict(color=color, lw=2.2, alpha=0.8, solid_capstyle="butt", zorder=6)
    for v, lo, hi in ((margins.gm_db, ci.gm_db_lo, ci.gm_db_hi), (margins.gm_lower_db, ci.gm_lower_db_lo,
                                                                   ci.gm_lower_db_hi)):
        if None not in (v, lo, hi):
            ax.plot([-180 + dx] * 2, [-hi, -lo], label=None if drawn else label, **kw)
            ax.plot([-180 + dx] * 2, [-hi, -lo], ls="none", marker="_", ms=6, mew=1.2, color=color, zorder=6)
            drawn = True
    if None not in (margins.pm_deg, ci.pm_deg_lo, ci.pm_deg_hi):
        ax.plot([-180 + ci.pm_deg_lo, -180 + ci.pm_deg_hi], [0, 0], label=None if drawn else label, **kw)
        ax.plot([-180 + ci.pm_deg_lo, -180 + ci.pm_deg_hi], [0, 0], ls="none", marker="|", ms=6, mew=1.2,
                color=color, zorder=6)
        drawn = True
    return drawn

def layout_nichols(zone: ExclusionZone | None = None) -> Figure:
    """The fixed part of Figs. 9, 10: one Nichols chart."""
    fig = new_figure(4.6, 3.9, left=0.13, right=0.97, bottom=0.11, top=0.93)
    nichols_axes(fig.add_subplot(), zone or ExclusionZone())
    return fig


def fill_nichols(fig: Figure, seg: SegmentResult, source: str = "flight") -> Figure:
    """Draw a segment's Method III loop, the linear and bound models and the crossings on :func:`layout_nichols`."""
    ax = fig.axes[0]
    fno, what = ("Fig. 10", "flight data") if source == "flight" else ("Fig. 9", "replay (ELS)")
    ax.set_title(f"{fno}  Methods III and IV, {what}: {seg.segment.name}")
    lin = seg.linear
    nichols_line(ax, lin.beta, color=C_LIN, ls="--", lw=1.1, label="linear model")
    e = seg.estimate(source, "III")
    if e is not None and e.fit is not None:
        nichols_line(ax, e.fit.beta_lower, color=C_LB, ls="-.", lw=0.9, label="XLB (lower bounds)")
        nichols_line(ax, e.fit.beta_upper, color=C_UB, ls=":", lw=1.1, label="XUB (upper bounds)")
    curve = has_curve(e)
    if curve:
        nichols_line(ax, e.beta, color=C_III, lw=1.5, label="Method III")
        crossing_marks(ax, e.margins.crossings, color=C_III, label="Method III crossings", filled=True)
    crossing_marks(ax, lin.margins.crossings, color=C_LIN, label="linear-model crossings", filled=False)
    frequency_marks(ax, lin.beta, color=C_LIN, filled=False, offset=(-4, -7), ha="right",
                    label=None if curve else "frequency marks (Hz)")
    e4 = seg.estimate(source, "IV")
    if has_curve(e4):
        nichols_line(ax, e4.beta, color=C_IV, lw=1.2, label="Method IV")
        lvl = e4.margins.interval.level if e4.margins.interval is not None else None
        interval_bars(ax, e4.margins, color=C_IV, dx=4.0,
                      label=f"Method IV {100 * lvl:g} % intervals" if lvl else None)
    if curve:
        lvl = e.margins.interval.level if e.margins.interval is not None else None
        interval_bars(ax, e.margins, color=C_III, dx=-4.0,
                      label=f"Method III {100 * lvl:g} % intervals" if lvl else None)
        frequency_marks(ax, e.beta, color=C_III, filled=True, label="frequency marks (Hz)")
        closest_approach(ax, e.margins.zone)
        if not e.usable:  # drawn, but not a margin to rely on: say why
            note(ax, f"Method III: {e.status}", loc="lower left")
    else:
        note(ax, method_unavailable(seg, source, "III"), loc="lower left")
    legend(ax, loc="upper left", fontsize=6.0, ncols=2, framealpha=0.9)
    return fig


@styled
def fig_nichols(seg: SegmentResult, source: str = "flight", *, zone: ExclusionZone | None = None) -> Figure:
    """Figs. 9 (replay) and 10 (flight data): the broken loop from Methods III and IV with their margins'
    confidence intervals (:func:`interval_bars`), the linear model,
    the XLB / XUB bound models, the exclusion zone, the crossings, and dots at 0.1, 0.2, 0.5, 1, 2 and 5 Hz
    along the Method III and linear-model curves (:data:`MARK_F_HZ`)."""
    return fill_nichols(layout_nichols(zone), seg, source)


__all__ = ["MARK_F_HZ", "nichols_axes", "nichols_line", "nichols_points", "frequency_points", "frequency_marks",
           "crossing_marks", "closest_approach", "interval_bars", "C_IV",
           "layout_methods", "fill_methods", "fig_methods_nichols", "layout_nichols", "fill_nichols", "fig_nichols"]

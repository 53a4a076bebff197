"""The Nichols charts of the report: Figs. 4 and 5 (Methods I and II) and 9, 10 (Method III).

Each function takes a :class:`~pipeline.results.schema.SegmentResult` and the
exclusion zone of the run (``results.settings.methods.zone``) and returns a
:class:`~matplotlib.figure.Figure`.  The curves are the model's loop responses,
each drawn in one piece: its phase continuous and on the turn that puts it around
-180 deg near the critical point (:func:`~pipeline.report.style.branch`; the
chart widens beyond [-360, 0] deg where a curve goes further); the crossings,
frequency marks and closest approach sit on their curve's turn.  Where a curve is
missing the reason from the model is written on the chart.

Readable at print size: the legend below the chart, text at 7 pt or more in the
PDF (:func:`~pipeline.report.style.printed`), Methods III and IV in their own
colour, line style and marker (:data:`STYLE`), the intervals above every marker.

A segment figure is its fixed part, ``layout_*()`` (axes, labels, fixed limits),
and what a segment draws on it, ``fill_*(fig, seg, ...)``; ``fig_*`` is the two
on a new figure, and :func:`pipeline.report.render.render_all` reuses one layout
for all the segments of a flight (:class:`pipeline.report.style.Reusable`).
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..estimate.margins.classical import ExclusionZone
from ..results.schema import CrossingRecord, FreqResponse, SegmentResult, ZoneCheckRecord
from .style import (C_FLIGHT, C_III, C_LB, C_LIN, C_REPLAY, C_UB, C_ZONE, GAIN_LIM_DB, NICHOLS_F_MAX_HZ,
                    PHASE_LIM_DEG, PRINTED_AS, branch, fresp, has_curve, legend, method_unavailable, new_figure,
                    note, num, on_branch, phase_span, printed, styled)

_PHASE_TICKS = np.arange(-360, 1, 45)
#: the frequencies marked (a dot and its value) along the Method III and linear-model curves of Figs. 9, 10, Hz
MARK_F_HZ = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0)
_SOURCES = (("flight", C_FLIGHT, "o"), ("replay", C_REPLAY, "s"))
C_IV = "#1f5fa8"  #: Method IV's colour (blue, beside Method III's red)
#: each method's loop as a line: colour, line style and marker differ.  The two loops are often close: Method
#: IV (the headline) is a broad solid line with squares, Method III a narrow dashed line with triangles above it,
#: so that both show where they coincide; markers every ~8 % of the axes' diagonal
STYLE = {"IV": dict(color=C_IV, ls="-", lw=2.6, marker="s", ms=4.2, mfc="white", mew=1.0, markevery=(0.04, 0.08),
                    zorder=3),
         "III": dict(color=C_III, ls=(0, (4.0, 2.0)), lw=1.3, marker="^", ms=4.4, mfc="white", mew=1.0,
                     markevery=0.08, zorder=4),
         "linear": dict(color=C_LIN, ls=(0, (2.5, 1.5)), lw=1.0)}
Z_CURVE, Z_MARK, Z_INTERVAL = 2, 6, 9  #: the intervals are drawn above every marker
#: the widths of the Nichols figures (in): Figs. 4, 5 and Figs. 9, 10
W_METHODS, W_NICHOLS = 7.2, 4.6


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


def nichols_curve(r: FreqResponse | None, f_max: float = NICHOLS_F_MAX_HZ) -> tuple[np.ndarray, ...]:
    """(f, phase, gain) of a response's finite points up to ``f_max``, the phase continuous on the branch
    of :func:`~pipeline.report.style.branch` (one piece around -180 deg)."""
    f, g, p = fresp(r, f_max)
    ok = np.isfinite(g) & np.isfinite(p)
    f, g, p = f[ok], g[ok], p[ok]
    return f, branch(p, g), g


def nichols_line(ax, r: FreqResponse | None, *, f_max: float = NICHOLS_F_MAX_HZ, **kw) -> bool:
    """A response as one continuous line (:func:`nichols_curve`); False when it has no finite point."""
    _, x, y = nichols_curve(r, f_max)
    if not x.size:
        return False
    ax.plot(x, y, zorder=kw.pop("zorder", Z_CURVE), **kw)
    return True


def nichols_points(ax, r: FreqResponse | None, lo: float = PHASE_LIM_DEG[0], **kw) -> bool:
    """A measured response as points (phase wrapped into [lo, lo + 360)); False when it has no finite point."""
    _, g, p = fresp(r)
    ok = np.isfinite(g) & np.isfinite(p)
    if not ok.any():
        return False
    ax.plot(np.mod(p[ok] - lo, 360.0) + lo, g[ok], ls="none", **kw)
    return True


def set_phase_axis(ax, curves, step: float = 45.0) -> None:
    """The phase limits and ticks that show every drawn curve ((x, y) pairs) whole: [-360, 0] or wider."""
    lim, ticks = phase_span([c[0] for c in curves], [c[1] for c in curves], PHASE_LIM_DEG, GAIN_LIM_DB, step)
    ax.set_xlim(*lim)
    ax.set_xticks(ticks)


def frequency_points(r: FreqResponse | None, marks=MARK_F_HZ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f, phase, gain) of the response ``r`` at the ``marks`` within its frequency range, on its curve.

    Read off the curve as drawn (:func:`nichols_curve`, linear in log frequency between its two neighbouring
    points): the chart's marks, nothing else.
    """
    f, p, g = nichols_curve(r, None)
    ok = f > 0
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
    return m, np.interp(lm, lf, p), np.interp(lm, lf, g)


def frequency_marks(ax, r: FreqResponse | None, *, color: str, filled: bool, label: str | None = None,
                    offset: tuple[float, float] = (4, 3), ha: str = "left") -> None:
    """Dots at :data:`MARK_F_HZ` along a curve, each with its frequency (Hz) written beside it."""
    m, x, y = frequency_points(r)
    if not m.size:
        return
    ax.plot(x, y, ls="none", marker="o", ms=3.4, mfc=color if filled else "white", mec=color, mew=0.9,
            zorder=Z_MARK + 2, label=label)
    for f, xi, yi in zip(m, x, y):
        ax.annotate(f"{f:g}", (xi, yi), xytext=offset, textcoords="offset points", color=color, ha=ha,
                    zorder=Z_MARK + 2, annotation_clip=True)


def crossing_marks(ax, crossings: list[CrossingRecord], curve, *, color: str, label: str, filled: bool) -> None:
    """The crossings of a loop on its drawn ``curve`` (x, y): ● gain, ◆ phase (one legend entry)."""
    first = True
    for c in crossings:
        g, p = num(c.gain_db), num(c.phase_deg)
        if not (np.isfinite(g) and np.isfinite(p)):
            continue
        ax.plot(on_branch(p, g, *curve), g, ls="none", marker="o" if c.kind == "gain" else "D", ms=5.5,
                mfc=color if filled else "white", mec=color, mew=1.0, zorder=Z_MARK,
                label=label if first else None)
        first = False


def closest_approach(ax, z: ZoneCheckRecord | None, curve) -> None:
    """× at the loop's closest approach to the exclusion zone, on its drawn ``curve`` (x, y)."""
    if z is None or z.phase_deg is None or z.gain_db is None:
        return
    ax.plot(on_branch(z.phase_deg, z.gain_db, *curve), z.gain_db, ls="none", marker="x", ms=7, color="#000",
            mew=1.4, zorder=Z_MARK + 1, label="closest approach")


def legend_below(ax, *, ncols: int, y: float, handles=None, labels=None) -> None:
    """The legend outside the axes, below them: its top at ``y`` (figure fraction), centred on the figure."""
    legend(ax, handles, labels, loc="upper center", bbox_to_anchor=(0.5, y), bbox_transform=ax.figure.transFigure,
           ncols=ncols, frameon=False, borderaxespad=0.0, columnspacing=1.2, handlelength=2.6)


# --------------------------------------------------------------------------- Figs. 4, 5

@printed(PRINTED_AS["methods"], W_METHODS)
def layout_methods(zone: ExclusionZone | None = None) -> Figure:
    """The fixed part of Figs. 4, 5: two Nichols charts side by side (their legend below them)."""
    fig = new_figure(W_METHODS, 3.9, left=0.11, right=0.975, bottom=0.24, top=0.86, wspace=0.1)
    axs = fig.subplots(1, 2, sharey=True)
    for ax in axs:
        nichols_axes(ax, zone or ExclusionZone())
    axs[1].set_ylabel("")
    return fig


@printed(PRINTED_AS["methods"], W_METHODS)
def fill_methods(fig: Figure, seg: SegmentResult) -> Figure:
    """Draw a segment's Methods I and II (flight and replay) and the linear model on :func:`layout_methods`."""
    fig.suptitle(f"Figs. 4, 5  Methods I and II: {seg.segment.name}", y=0.99, va="top", fontweight="bold")
    handles, labels = [], []
    curves = [nichols_curve(seg.linear.beta)[1:]]
    lim, _ = phase_span([c[0] for c in curves], [c[1] for c in curves], PHASE_LIM_DEG, GAIN_LIM_DB)
    for ax, meth, fno in zip(fig.axes, ("I", "II"), ("Fig. 4", "Fig. 5")):
        kind = "closed loop, P1, P2" if meth == "I" else "open loop, q, Nz"
        ax.set_title(f"{fno}  Method {meth} ({kind})")
        nichols_line(ax, seg.linear.beta, label="linear model", **STYLE["linear"])
        drawn = False
        for source, col, mk in _SOURCES:
            e = seg.estimate(source, meth)
            if e is not None:
                drawn |= nichols_points(ax, e.beta, lim[0], marker=mk, ms=3.0, color=col, mfc="none", mew=0.8,
                                        label="flight data" if source == "flight" else source)
        if not drawn:
            note(ax, method_unavailable(seg, "flight", meth))
        set_phase_axis(ax, curves, 90.0)
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    legend_below(fig.axes[0], ncols=4, y=0.075, handles=handles, labels=labels)
    return fig


@styled
def fig_methods_nichols(seg: SegmentResult, *, zone: ExclusionZone | None = None) -> Figure:
    """Figs. 4 and 5: Method I (closed loop, P1/P2) and Method II (open loop, q and Nz) Nichols
    plots, flight data and replay, with the linear model for reference."""
    return fill_methods(layout_methods(zone), seg)


# --------------------------------------------------------------------------- Figs. 9, 10

def interval_bars(ax, margins, *, color: str, label: str | None, dx: float = 0.0) -> bool:
    """A model's margin intervals on the chart: the gain margins as vertical bars on the -180° line
    (from -gm_hi to -gm_lo dB), the phase margin as a horizontal bar on the 0 dB line (from -180 + pm_lo to
    -180 + pm_hi deg), each through its estimate, above every marker (:data:`Z_INTERVAL`).  ``dx`` shifts
    the vertical bars (deg) so that two methods' bars stand side by side.  False when there is no interval."""
    ci = margins.interval if margins is not None else None
    if ci is None:
        return False
    drawn = False
    kw = dict(color=color, lw=2.4, solid_capstyle="butt", zorder=Z_INTERVAL, gid="interval")
    caps = dict(ls="none", ms=7, mew=1.4, color=color, zorder=Z_INTERVAL, gid="interval")
    for v, lo, hi in ((margins.gm_db, ci.gm_db_lo, ci.gm_db_hi), (margins.gm_lower_db, ci.gm_lower_db_lo,
                                                                   ci.gm_lower_db_hi)):
        if None not in (v, lo, hi):
            ax.plot([-180 + dx] * 2, [-hi, -lo], label=None if drawn else label, **kw)
            ax.plot([-180 + dx] * 2, [-hi, -lo], marker="_", **caps)
            drawn = True
    if None not in (margins.pm_deg, ci.pm_deg_lo, ci.pm_deg_hi):
        ax.plot([-180 + ci.pm_deg_lo, -180 + ci.pm_deg_hi], [0, 0], label=None if drawn else label, **kw)
        ax.plot([-180 + ci.pm_deg_lo, -180 + ci.pm_deg_hi], [0, 0], marker="|", **caps)
        drawn = True
    return drawn


#: Figs. 9, 10: height (in) and where the axes end, the legend below them (figure fractions)
_H_NICHOLS, _AX_BOTTOM, _LEGEND_TOP = 5.5, 0.335, 0.225


@printed(PRINTED_AS["nichols_flight"], W_NICHOLS)
def layout_nichols(zone: ExclusionZone | None = None) -> Figure:
    """The fixed part of Figs. 9, 10: one Nichols chart, room for its legend below it."""
    fig = new_figure(W_NICHOLS, _H_NICHOLS, left=0.15, right=0.97, bottom=_AX_BOTTOM, top=0.945)
    nichols_axes(fig.add_subplot(), zone or ExclusionZone())
    return fig


def _models(ax, seg: SegmentResult, e) -> list:
    """The linear model and the XLB / XUB bound models; the curves drawn, (x, y) each."""
    curves = []
    for r, kw in ((seg.linear.beta, dict(label="linear model", **STYLE["linear"])),
                  (e.fit.beta_lower if e is not None and e.fit is not None else None,
                   dict(color=C_LB, ls="-.", lw=0.9, label="XLB (lower bounds)")),
                  (e.fit.beta_upper if e is not None and e.fit is not None else None,
                   dict(color=C_UB, ls=":", lw=1.2, label="XUB (upper bounds)"))):
        if nichols_line(ax, r, **kw):
            curves.append(nichols_curve(r)[1:])
    return curves


def _method(ax, e, name: str, dx: float) -> tuple | None:
    """A method's loop (its own style, :data:`STYLE`) and its intervals; its curve (x, y), None if none."""
    if not has_curve(e):
        return None
    nichols_line(ax, e.beta, label=f"Method {name}", gid=f"loop:{name}", **STYLE[name])
    lvl = e.margins.interval.level if e.margins.interval is not None else None
    interval_bars(ax, e.margins, color=STYLE[name]["color"], dx=dx,
                  label=f"Method {name} {100 * lvl:g} % intervals" if lvl else None)
    return nichols_curve(e.beta)[1:]


@printed(PRINTED_AS["nichols_flight"], W_NICHOLS)
def fill_nichols(fig: Figure, seg: SegmentResult, source: str = "flight") -> Figure:
    """Draw a segment's Methods III and IV loops, the linear and bound models and the crossings on
    :func:`layout_nichols`; the legend below the chart."""
    ax = fig.axes[0]
    fno, what = ("Fig. 10", "flight data") if source == "flight" else ("Fig. 9", "replay (ELS)")
    ax.set_title(f"{fno}  Methods III and IV, {what}: {seg.segment.name}")
    e = seg.estimate(source, "III")
    curves = _models(ax, seg, e)
    lin = nichols_curve(seg.linear.beta)[1:]
    c4 = _method(ax, seg.estimate(source, "IV"), "IV", 4.0)
    c3 = _method(ax, e, "III", -4.0)
    if c3 is not None:
        crossing_marks(ax, e.margins.crossings, c3, color=C_III, label="Method III crossings", filled=True)
    crossing_marks(ax, seg.linear.margins.crossings, lin, color=C_LIN, label="linear-model crossings",
                   filled=False)
    frequency_marks(ax, seg.linear.beta, color=C_LIN, filled=False, offset=(-4, -9), ha="right",
                    label=None if c3 is not None else "frequency marks (Hz)")
    if c3 is not None:
        frequency_marks(ax, e.beta, color=C_III, filled=True, label="frequency marks (Hz)")
        closest_approach(ax, e.margins.zone, c3)
        if not e.usable:  # drawn, but not a margin to rely on: say why
            note(ax, f"Method III: {e.status}", loc="lower left")
    else:
        note(ax, method_unavailable(seg, source, "III"), loc="lower left")
    set_phase_axis(ax, curves + [c for c in (c3, c4) if c is not None])
    legend_below(ax, ncols=2, y=_LEGEND_TOP)
    return fig


@styled
def fig_nichols(seg: SegmentResult, source: str = "flight", *, zone: ExclusionZone | None = None) -> Figure:
    """Figs. 9 (replay) and 10 (flight data): the broken loop from Methods III and IV with their margins'
    confidence intervals (:func:`interval_bars`), the linear model,
    the XLB / XUB bound models, the exclusion zone, the crossings, and dots at 0.1, 0.2, 0.5, 1, 2 and 5 Hz
    along the Method III and linear-model curves (:data:`MARK_F_HZ`)."""
    return fill_nichols(layout_nichols(zone), seg, source)


__all__ = ["MARK_F_HZ", "STYLE", "Z_CURVE", "Z_MARK", "Z_INTERVAL", "W_METHODS", "W_NICHOLS", "nichols_axes",
           "nichols_curve", "nichols_line", "nichols_points", "set_phase_axis", "frequency_points", "frequency_marks",
           "crossing_marks", "closest_approach", "legend_below", "interval_bars", "C_IV",
           "layout_methods", "fill_methods", "fig_methods_nichols", "layout_nichols", "fill_nichols", "fig_nichols"]

"""The campaign overview's figures: the test points in the envelope, the margins against the flight condition.

Each function takes the test points of a
:class:`~pipeline.results.overview.CampaignOverview` (and the requirement) and
only draws them: the numbers, verdicts and normalised margins come from
:mod:`pipeline.results.overview`.  The figures are bare Agg figures in the
report's style (:mod:`pipeline.report.style`); :func:`pipeline.report.render.png_bytes`
encodes them without metadata, so the same campaign gives the same PNG bytes.

* :func:`fig_campaign_envelope`: Mach × altitude, every test point coloured by
  its normalised margin (≥ 1 meets the requirement), ● cleared, ✖ not cleared, ■ inconclusive,
  ◆ any other verdict; grey where there is no margin.
* :func:`fig_margins_vs_condition`: gm_db, gm_lower_db and pm_deg (rows) against
  Mach, altitude and dynamic pressure (columns): the flight-data headline-method
  estimates as points with their intervals, one marker per flight, each coloured by
  that margin against its own requirement (:func:`~pipeline.estimate.clearance.verdict.margin_met`:
  met, missed, interval straddling it; grey without a value); the linear model at each
  test point as a bar (never a line: the test points are not a sequence); the
  requirement as a horizontal line.
* :func:`fig_identified_vs_condition`: Method IV's identified model on flight data, each
  parameter's ratio to its design-table value with its interval (rows: ``K_q``, ``z_th2``,
  ``K_nz``) against Mach and altitude (columns); the table (1) and its declared scatter (the band);
  ▲ where the prior-data conflict released the table's prior (``off table``).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..results.overview import PointRow
from ..estimate.clearance.verdict import HEADLINE_METHOD, RequirementConfig, margin_met
from .style import C_FLIGHT, C_III, C_LIN, C_UNUSED, PRINTED_AS, legend, new_figure, note, num, printed, styled

C_INCONCLUSIVE = "#c99700"  #: a test point whose interval straddles a requirement

#: marker, size, and label of each verdict word (others: ``_OTHER``)
_VERDICT_MARK = {"cleared": ("o", 7, "cleared"), "not cleared": ("X", 9, "not cleared"),
                 "inconclusive": ("s", 7, "inconclusive")}
_OTHER = ("D", 7, "other verdict")
#: the abscissae of the margins figure: (PointRow field, axis label, scale)
ABSCISSAE = (("mach", "Mach number", 1.0), ("alt_ft", "pressure altitude (kft)", 1e-3),
             ("q_kpa", "dyn. pressure q̄ (kPa, ISA)", 1.0))
#: the ordinates of the margins figure: (margin, axis label, the requirement's field)
ORDINATES = (("gm_db", "upper gain margin (dB)", "gm_db_min"), ("gm_lower_db", "lower gain margin (dB)",
                                                                 "gm_lower_db_max"),
             ("pm_deg", "phase margin (deg)", "pm_deg_min"))
_CMAP = "RdYlGn"
W_ENVELOPE, W_CAMPAIGN = 6.4, 7.6  #: figure widths (in): the envelope, the margins and identified-model figures


def _mark(verdict: str) -> tuple[str, int, str]:
    return _VERDICT_MARK.get(verdict, _OTHER)


def _norm(points: Sequence[PointRow]) -> TwoSlopeNorm:
    """Colour scale of the normalised margin: centred on 1 (the requirement), at least 0.5 … 1.5."""
    v = [p.normalised for p in points if p.normalised is not None]
    lo, hi = (min(v), max(v)) if v else (0.5, 1.5)
    return TwoSlopeNorm(vcenter=1.0, vmin=min(0.5, lo - 1e-6), vmax=max(1.5, hi + 1e-6))


def _limits(ax, x: np.ndarray, y: np.ndarray, xlim: tuple[float, float], ylim: tuple[float, float]) -> None:
    """The envelope's usual limits, widened to show every point."""
    def pad(a, lo, hi, m):
        return (min(lo, np.nanmin(a) - m), max(hi, np.nanmax(a) + m)) if a.size else (lo, hi)
    ax.set_xlim(*pad(x, *xlim, 0.02))
    ax.set_ylim(*pad(y, *ylim, 1.0))


@styled
@printed(PRINTED_AS["campaign_envelope"], W_ENVELOPE)
def fig_campaign_envelope(points: Sequence[PointRow], *, headline_method: str = HEADLINE_METHOD) -> Figure:
    """The campaign's test points in the envelope, coloured by their normalised margin, marked pass / fail."""
    fig = new_figure(W_ENVELOPE, 3.9, left=0.1, right=0.855, bottom=0.12, top=0.92)
    ax = fig.add_subplot()
    cax = fig.add_axes((0.87, 0.12, 0.02, 0.8))
    norm, cmap = _norm(points), colormaps[_CMAP]
    placed = [p for p in points if p.mach is not None and p.alt_ft is not None]
    seen = set()
    for p in placed:
        mk, ms, lab = _mark(p.verdict)
        colour = C_UNUSED if p.normalised is None else cmap(norm(p.normalised))
        ax.plot(p.mach, p.alt_ft / 1000.0, ls="none", marker=mk, ms=ms, mfc=colour, mec="#222", mew=0.7,
                label=None if lab in seen else lab, zorder=3)
        seen.add(lab)
        if len(placed) <= 40:
            ax.annotate(p.segment, (p.mach, p.alt_ft / 1000.0), xytext=(4, 4), textcoords="offset points",
                        color="#333")
    if any(p.normalised is None for p in placed):
        ax.plot([], [], ls="none", marker="s", ms=6, mfc=C_UNUSED, mec="#222", label="no margin")
    x = np.array([p.mach for p in placed], dtype=float)
    y = np.array([p.alt_ft / 1000.0 for p in placed], dtype=float)
    _limits(ax, x, y, (0.2, 1.0), (0.0, 45.0))
    ax.set_xlabel("Mach number")
    ax.set_ylabel("pressure altitude (kft)")
    ax.set_title(f"Test points of the campaign: Method {headline_method}, flight data")
    cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax)
    cb.set_label("normalised margin (≥ 1 meets the requirement)")
    if placed:
        legend(ax, loc="upper left", framealpha=0.9)
    else:
        note(ax, "no test point with a flight condition")
    return fig


def _column(points: Sequence[PointRow], field: str, scale: float) -> np.ndarray:
    return np.array([num(getattr(p, field)) * scale for p in points], dtype=float)


def _margin(points: Sequence[PointRow], margin: str, *, linear: bool) -> np.ndarray:
    """A margin of every point (NaN where missing): its flight-data headline estimate or its linear model."""
    return np.array([num(getattr(p.linear if linear else p.flight_head, margin) if (linear or p.flight_head)
                         else None) for p in points], dtype=float)


#: a margin against its own requirement (:func:`~pipeline.estimate.clearance.verdict.margin_met`): colour, legend words
MET = {"met": ("#2e7d32", "the margin meets its requirement"), "missed": (C_III, "the margin misses it"),
       "straddles": (C_INCONCLUSIVE, "its interval straddles it")}
#: one marker per flight (in the order of the flights; repeated beyond eight flights)
FLIGHT_MARKS = ("o", "s", "^", "v", "P", "X", "*", "h")
_MS = {"*": 8.0, "P": 6.5, "X": 6.5, "h": 6.0}
#: the linear model's value at a test point: a black bar across it
_LINEAR = dict(ls="none", marker="_", ms=10.0, mec=C_LIN, mew=1.4)


def flight_marks(points: Sequence[PointRow]) -> dict[int, str]:
    """The marker of each flight of ``points`` (ascending flight numbers)."""
    return {f: FLIGHT_MARKS[i % len(FLIGHT_MARKS)] for i, f in enumerate(sorted({p.flight for p in points}))}


def _interval(p: PointRow, margin: str) -> tuple[float | None, float | None]:
    """The flight-data estimate's interval of ``margin`` (None, None without one)."""
    ci = (p.flight_head.ci or {}) if p.flight_head is not None else {}
    return ci.get(margin, (None, None))


def _margin_panel(ax, points: Sequence[PointRow], x: np.ndarray, margin: str, r: RequirementConfig,
                  marks: dict[int, str]) -> None:
    """One panel: each estimate with its interval (marker: its flight; colour: this margin against its own
    requirement), the linear model at each test point (a bar, not joined), the requirement line."""
    lin = _margin(points, margin, linear=True)
    k = np.isfinite(x) & np.isfinite(lin)
    ax.plot(x[k], lin[k], zorder=2, gid="linear", **_LINEAR)
    est = _margin(points, margin, linear=False)
    for i, p in enumerate(points):
        if not (np.isfinite(x[i]) and np.isfinite(est[i])):
            continue
        lo, hi = _interval(p, margin)
        met = margin_met(margin, est[i], (lo, hi), requirement=r)
        colour = MET[met][0] if met in MET else C_UNUSED
        err = None if lo is None or hi is None else np.abs([[est[i] - lo], [hi - est[i]]])
        mk = marks[p.flight]
        ax.errorbar([x[i]], [est[i]], yerr=err, ls="none", marker=mk, ms=_MS.get(mk, 5.0), mfc=colour, mec="#222",
                    mew=0.5, ecolor=colour, elinewidth=1.1, capsize=2.0, zorder=3,
                    gid=f"estimate:F{p.flight}:{p.segment}:{met}")
    ax.axhline(float(getattr(r, next(q for m, _, q in ORDINATES if m == margin))), color=C_III, ls=":", lw=1.1,
               zorder=1, gid="requirement")


def _margins_legend(fig: Figure, marks: dict[int, str], headline_method: str) -> None:
    """The legend above the panels: the colours (each margin against its own requirement), the flights'
    markers, the linear model and the requirement (proxy artists: nothing drawn joins test points)."""
    h = [Line2D([], [], ls="none", marker="o", ms=5.5, mfc=c, mec="#222", mew=0.5, label=w) for c, w in MET.values()]
    h.append(Line2D([], [], ls="none", marker="o", ms=5.5, mfc=C_UNUSED, mec="#222", mew=0.5, label="no margin"))
    h += [Line2D([], [], ls="none", marker=mk, ms=_MS.get(mk, 5.5), mfc="white", mec="#222", mew=0.8,
                 label=f"F{f}: Method {headline_method}, flight data") for f, mk in marks.items()]
    h.append(Line2D([], [], label="linear model", **_LINEAR))
    h.append(Line2D([], [], color=C_III, ls=":", lw=1.1, label="requirement"))
    fig.legend(handles=h, loc="upper center", ncols=3, bbox_to_anchor=(0.5, 0.965), frameon=False,
               columnspacing=1.2, handletextpad=0.4)


@styled
@printed(PRINTED_AS["campaign_margins"], W_CAMPAIGN)
def fig_margins_vs_condition(points: Sequence[PointRow], requirement: RequirementConfig, *,
                             headline_method: str = HEADLINE_METHOD) -> Figure:
    """gm_db, gm_lower_db and pm_deg against Mach, altitude and dynamic pressure: each estimate with its 95 %
    interval, its flight's marker and the colour of that margin against its requirement; the linear model at
    each test point; the requirement."""
    marks = flight_marks(points)
    n_rows = 2 + -(-len(marks) // 3)  # the legend's rows: the colours, the flights, the lines
    fig = new_figure(W_CAMPAIGN, 7.4, left=0.095, right=0.985, bottom=0.075, top=0.95 - 0.03 * n_rows,
                     wspace=0.08, hspace=0.3)
    axs = fig.subplots(len(ORDINATES), len(ABSCISSAE), sharex="col", sharey="row")
    for j, (field, xlabel, scale) in enumerate(ABSCISSAE):
        x = _column(points, field, scale)
        for i, (margin, ylabel, _) in enumerate(ORDINATES):
            ax = axs[i, j]
            _margin_panel(ax, points, x, margin, requirement, marks)
            if i == len(ORDINATES) - 1:
                ax.set_xlabel(xlabel)
            if j == 0:
                ax.set_ylabel(ylabel)
    if not points:
        note(axs[1, 1], "no test point")
    _margins_legend(fig, marks, headline_method)
    fig.suptitle("Margins against the flight condition", y=0.995, va="top", fontweight="bold")
    return fig


def _figure_legend(fig: Figure, axs) -> None:
    """One legend above the panels: every label of every panel once, in the order first drawn."""
    handles, labels = [], []
    for ax in axs.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="upper center", ncols=min(2, len(handles)), bbox_to_anchor=(0.5, 0.955),
                   frameon=False)


#: the identified parameters drawn (:func:`fig_identified_vs_condition`): (name, axis label)
IDENTIFIED = (("K_q", "K_q / table"), ("z_th2", "z_th2 / table"), ("K_nz", "K_nz / table"))


@styled
@printed(PRINTED_AS["campaign_identified"], W_CAMPAIGN)
def fig_identified_vs_condition(points: Sequence[PointRow], *, headline_method: str = HEADLINE_METHOD) -> Figure:
    """The identified model's ratios to the design table against Mach and altitude (issue 23).

    The band about 1 is the table's declared relative scatter (the prior's 1-sigma over the table value, the
    median over the points).  Points off the table (``PointRow.off_table``) are triangles."""
    fig = new_figure(W_CAMPAIGN, 5.8, left=0.095, right=0.985, bottom=0.085, top=0.82, wspace=0.08, hspace=0.3)
    axs = fig.subplots(len(IDENTIFIED), 2, sharex="col", sharey="row")
    for j, (field, xlabel, xscale) in enumerate(ABSCISSAE[:2]):
        x = _column(points, field, xscale)
        for i, (name, ylabel) in enumerate(IDENTIFIED):
            ax = axs[i, j]
            sc = [p.identified[name][3] for p in points if name in p.identified and p.identified[name][3] is not None]
            if sc:
                scatter = float(np.median(sc))
                ax.axhspan(1.0 - scatter, 1.0 + scatter, color=C_LIN, alpha=0.12, lw=0,
                           label=f"the table's declared scatter (±{100 * scatter:.0f} %)")
            ax.axhline(1.0, color=C_LIN, ls="--", lw=0.9, label="design table")
            got = [p.identified.get(name, (None,) * 4) for p in points]
            r, lo, hi = (np.array([num(g[k]) for g in got], dtype=float) for k in range(3))
            for off, mk, colour, lab in ((False, "o", C_FLIGHT, "on the table"),
                                         (True, "^", C_III, "off table (prior released)")):
                sel = np.isfinite(x) & np.isfinite(r) & np.array([p.off_table == off for p in points], dtype=bool)
                if sel.any():
                    err = np.vstack([r[sel] - lo[sel], hi[sel] - r[sel]])
                    ax.errorbar(x[sel], r[sel], yerr=np.where(np.isfinite(err), np.abs(err), 0.0), ls="none",
                                marker=mk, ms=4.5, mfc=colour, mec="#222", mew=0.5, ecolor=colour, elinewidth=0.9,
                                capsize=2, label=f"Method {headline_method}, flight: {lab}", zorder=3)
            if i == len(IDENTIFIED) - 1:
                ax.set_xlabel(xlabel)
            if j == 0:
                ax.set_ylabel(ylabel)
    if not any(p.identified for p in points):
        note(axs[1, 1], "no identified model")
    _figure_legend(fig, axs)
    fig.suptitle("The identified model against the design table", y=0.995, va="top", fontweight="bold")
    return fig


__all__ = ["fig_campaign_envelope", "fig_margins_vs_condition", "fig_identified_vs_condition", "ABSCISSAE",
           "ORDINATES", "IDENTIFIED"]

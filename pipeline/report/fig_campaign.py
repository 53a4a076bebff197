"""The campaign overview's figures: the test points in the envelope, the margins against the flight condition.

Each function takes the test points of a
:class:`~pipeline.batch.overview.CampaignOverview` (and the requirement) and
only draws them: the numbers, verdicts and normalised margins come from
:mod:`pipeline.batch.overview`.  The figures are bare Agg figures in the
report's style (:mod:`pipeline.report.style`); :func:`pipeline.report.render.png_bytes`
encodes them without metadata, so the same campaign gives the same PNG bytes.

* :func:`fig_campaign_envelope`: Mach × altitude, every test point coloured by
  its normalised margin (≥ 1 meets the requirement), ● cleared, ✖ not cleared, ■ inconclusive,
  ◆ any other verdict; grey where there is no margin.
* :func:`fig_margins_vs_condition`: gm_db, gm_lower_db and pm_deg (rows) against
  Mach, altitude and dynamic pressure (columns): the flight-data headline-method
  estimates as points, the linear model as a line through its values sorted by
  the abscissa, the requirement as a horizontal line.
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

from ..batch.overview import PointRow
from ..estimate.verdict import HEADLINE_METHOD, RequirementConfig
from .style import C_FLIGHT, C_III, C_LIN, C_UNUSED, legend, new_figure, note, num, styled

C_INCONCLUSIVE = "#c99700"  #: a test point whose interval straddles a requirement

#: marker, size, and label of each verdict word (others: ``_OTHER``)
_VERDICT_MARK = {"cleared": ("o", 7, "cleared"), "not cleared": ("X", 9, "not cleared"),
                 "inconclusive": ("s", 7, "inconclusive")}
_OTHER = ("D", 7, "other verdict")
#: the abscissae of the margins figure: (PointRow field, axis label, scale)
ABSCISSAE = (("mach", "Mach number", 1.0), ("alt_ft", "pressure altitude (kft)", 1e-3),
             ("q_kpa", "dynamic pressure q (kPa, ISA)", 1.0))
#: the ordinates of the margins figure: (margin, axis label, the requirement's field)
ORDINATES = (("gm_db", "upper gain margin (dB)", "gm_db_min"), ("gm_lower_db", "lower gain margin (dB)",
                                                                 "gm_lower_db_max"),
             ("pm_deg", "phase margin (deg)", "pm_deg_min"))
_CMAP = "RdYlGn"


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
def fig_campaign_envelope(points: Sequence[PointRow], *, headline_method: str = HEADLINE_METHOD) -> Figure:
    """The campaign's test points in the envelope, coloured by their normalised margin, marked pass / fail."""
    fig = new_figure(6.4, 3.9, left=0.09, right=0.9, bottom=0.12, top=0.92)
    ax = fig.add_subplot()
    cax = fig.add_axes((0.915, 0.12, 0.02, 0.8))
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
                        fontsize=5.5, color="#333")
    if any(p.normalised is None for p in placed):
        ax.plot([], [], ls="none", marker="s", ms=6, mfc=C_UNUSED, mec="#222", label="no margin")
    x = np.array([p.mach for p in placed], dtype=float)
    y = np.array([p.alt_ft / 1000.0 for p in placed], dtype=float)
    _limits(ax, x, y, (0.2, 1.0), (0.0, 45.0))
    ax.set_xlabel("Mach number")
    ax.set_ylabel("pressure altitude (kft)")
    ax.set_title(f"Test points of the campaign: Method {headline_method}, flight data")
    cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax)
    cb.set_label("normalised margin (≥ 1 meets the requirement)", fontsize=7)
    if placed:
        legend(ax, loc="upper left", fontsize=6.5, framealpha=0.9)
    else:
        note(ax, "no test point with a flight condition")
    return fig


def _column(points: Sequence[PointRow], field: str, scale: float) -> np.ndarray:
    return np.array([num(getattr(p, field)) * scale for p in points], dtype=float)


def _margin(points: Sequence[PointRow], margin: str, *, linear: bool) -> np.ndarray:
    """A margin of every point (NaN where missing): its flight-data headline estimate or its linear model."""
    return np.array([num(getattr(p.linear if linear else p.flight_head, margin) if (linear or p.flight_head)
                         else None) for p in points], dtype=float)


def _margin_panel(ax, points: Sequence[PointRow], x: np.ndarray, margin: str, level: float,
                  headline_method: str) -> None:
    """One panel: the estimates (by verdict), the linear model sorted by x, the requirement line."""
    lin = _margin(points, margin, linear=True)
    k = np.isfinite(x) & np.isfinite(lin)
    order = np.argsort(x[k], kind="stable")
    ax.plot(x[k][order], lin[k][order], color=C_LIN, ls="--", lw=0.9, marker=".", ms=3, label="linear model")
    est = _margin(points, margin, linear=False)
    for word, colour in (("cleared", C_FLIGHT), ("not cleared", C_III), ("inconclusive", C_INCONCLUSIVE),
                         (None, C_UNUSED)):
        sel = np.array([(p.verdict == word) if word else p.verdict not in _VERDICT_MARK for p in points], dtype=bool)
        sel &= np.isfinite(x) & np.isfinite(est)
        if sel.any():
            mk, ms, lab = _mark(word or "")
            ax.plot(x[sel], est[sel], ls="none", marker=mk, ms=ms - 2, mfc=colour, mec="#222", mew=0.5,
                    label=f"Method {headline_method}, flight: {lab}", zorder=3)
    ax.axhline(level, color=C_III, ls=":", lw=1.1, label="requirement")


def _figure_legend(fig: Figure, axs) -> None:
    """One legend above the panels: every label of every panel once, in the order first drawn."""
    handles, labels = [], []
    for ax in axs.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="upper center", ncols=min(4, len(handles)), fontsize=6.8,
                   bbox_to_anchor=(0.5, 0.995), frameon=False)


@styled
def fig_margins_vs_condition(points: Sequence[PointRow], requirement: RequirementConfig, *,
                             headline_method: str = HEADLINE_METHOD) -> Figure:
    """gm_db, gm_lower_db and pm_deg against Mach, altitude and dynamic pressure; estimates, linear model,
    requirement."""
    fig = new_figure(7.6, 6.6, left=0.085, right=0.985, bottom=0.075, top=0.9, wspace=0.08, hspace=0.32)
    axs = fig.subplots(len(ORDINATES), len(ABSCISSAE), sharex="col", sharey="row")
    for j, (field, xlabel, scale) in enumerate(ABSCISSAE):
        x = _column(points, field, scale)
        for i, (margin, ylabel, req) in enumerate(ORDINATES):
            ax = axs[i, j]
            _margin_panel(ax, points, x, margin, float(getattr(requirement, req)), headline_method)
            if i == len(ORDINATES) - 1:
                ax.set_xlabel(xlabel)
            if j == 0:
                ax.set_ylabel(ylabel)
    if not points:
        note(axs[1, 1], "no test point")
    _figure_legend(fig, axs)
    fig.suptitle("Margins against the flight condition", y=0.945, fontsize=8.5, fontweight="bold")
    return fig


#: the identified parameters drawn (:func:`fig_identified_vs_condition`): (name, axis label)
IDENTIFIED = (("K_q", "K_q / table"), ("z_th2", "z_th2 / table"), ("K_nz", "K_nz / table"))


@styled
def fig_identified_vs_condition(points: Sequence[PointRow], *, headline_method: str = HEADLINE_METHOD) -> Figure:
    """The identified model's ratios to the design table against Mach and altitude (issue 23).

    The band about 1 is the table's declared relative scatter (the prior's 1-sigma over the table value, the
    median over the points).  Points off the table (``PointRow.off_table``) are triangles."""
    fig = new_figure(7.6, 5.6, left=0.085, right=0.985, bottom=0.085, top=0.88, wspace=0.08, hspace=0.3)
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
    fig.suptitle("The identified model against the design table", y=0.93, fontsize=8.5, fontweight="bold")
    return fig


__all__ = ["fig_campaign_envelope", "fig_margins_vs_condition", "fig_identified_vs_condition", "ABSCISSAE",
           "ORDINATES", "IDENTIFIED"]

"""The look of the report's figures and the small helpers every figure uses.

Nothing here has an import-time effect on matplotlib: no backend is selected
(each figure is a bare :class:`~matplotlib.figure.Figure` with its own Agg
canvas, which needs none), no global rcParams are changed (the report's rc
settings apply only inside :func:`styled` / :func:`report_style`) and no
warnings filter is installed (:func:`legend` draws a legend only when there is
something to put in it, so matplotlib has nothing to warn about).

The helpers convert units only: model arrays (``None`` for a missing value) to
float arrays (NaN), phases wrapped into the Nichols chart's [-360, 0) deg or made
continuous on one display branch (:func:`branch`), magnitudes to dB re a reference.

Text sizes are those of print: each figure is scaled to its width in the PDF
(:data:`PRINT_MM`, the widths ``templates/report.css`` gives each kind of
figure), so its text is set at :func:`min_pt` or larger, the size that prints at
:data:`MIN_PRINT_PT` (7 pt) once scaled; :func:`printed` applies it while a figure
is laid out and drawn.  The reasons written on a figure that cannot
be drawn come from the results model (:attr:`SegmentResult.failed`, the
estimate's status words), never from parsing them.
"""
from __future__ import annotations

import functools
import textwrap
from collections.abc import Callable

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..results.schema import Estimate, FreqResponse, SegmentResult

#: default resolution, dots per inch (the run uses ``settings.report.figure_dpi``)
DPI = 110
#: the report's rc settings (applied only while a figure is drawn and saved)
RC = {"font.size": 8, "axes.titlesize": 8.5, "axes.labelsize": 8, "legend.fontsize": 6.8,
      "xtick.labelsize": 7, "ytick.labelsize": 7, "axes.grid": True, "grid.alpha": 0.35,
      "grid.linewidth": 0.5, "lines.linewidth": 1.2, "axes.titleweight": "bold",
      # titles at a fixed height (no top tick labels to avoid): placing them automatically measures
      # every tick label of the axes at each draw, a sixth of the drawing time
      "axes.titley": 1.0}

#: the smallest size of text in the PDF, pt (after the figure is scaled to its printed width)
MIN_PRINT_PT = 7.0
#: the printed width (mm) of each class of ``<figure>`` in the PDF, as ``templates/report.css`` sets it:
#: A4 (210 x 297 mm) less the @page margins (12 mm left and right): 186 mm across a portrait page, 273 mm
#: across the overview's landscape pages; ``figure.wide`` is 80 % of it, ``figure.wide.short`` 74 %
PRINT_MM = {"wide": 0.74 * 186.0, "wide short": 0.64 * 186.0, "nichols": 92.0, "envelope": 105.0,
            "campaign-envelope": 150.0, "campaign-margins": 160.0}
#: the class each figure is printed with (flight report: ``render.FIGURES`` and the envelope; overview: the rest)
PRINTED_AS = {"input": "wide short", "methods": "wide short", "spectra": "wide short", "freqresp": "wide short",
              "nichols_replay": "nichols", "nichols_flight": "nichols", "envelope": "envelope",
              "campaign_envelope": "campaign-envelope", "campaign_margins": "campaign-margins",
              "campaign_identified": "campaign-margins"}

C_FLIGHT, C_REPLAY, C_LIN, C_III, C_LB, C_UB, C_ZONE = ("#1f5fa8", "#d9730d", "#222222", "#c0392b",
                                                       "#2e8b57", "#8e44ad", "#f5b7b1")
C_UNUSED = "#999999"  #: bins below a cut-off
C_NOTE = "#aa0000"  #: reasons written on a figure
NICHOLS_F_MAX_HZ = 12.0  #: model curves are drawn up to this frequency on the Nichols charts
RESPONSE_F_MAX_HZ = 6.0  #: model curves are drawn up to this frequency on Fig. 8
GAIN_LIM_DB = (-30.0, 25.0)
PHASE_LIM_DEG = (-360.0, 0.0)
PHASE_TICKS_DEG = np.arange(-360, 1, 90)


# --------------------------------------------------------------------------- figures and style

def new_figure(w: float, h: float, *, dpi: int = DPI, **adjust) -> Figure:
    """A bare Figure with its own Agg canvas (pyplot is never used: nothing keeps it alive once dropped).

    Margins are set by hand (``subplots_adjust``): a constrained layout doubles the drawing time.
    """
    fig = Figure(figsize=(w, h), dpi=dpi)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(**adjust)
    return fig


def _drawn(ax) -> list:
    return [*ax.lines, *ax.texts, *ax.patches, *ax.collections, *ax.images]


class Reusable:
    """A figure's fixed part (axes, labels, fixed limits and ticks) built once by ``layout()``, then
    drawn on again for each segment.

    :meth:`clear` removes what the previous segment drew (lines, texts, patches, legends) and gives
    autoscaled axes back their state after ``layout``, so that drawing a segment on the cleared
    figure gives the same picture as drawing it on a new one; the axes, their ticks and the
    canvas's text caches are kept (they are most of the cost of a new figure).
    """

    def __init__(self, layout: Callable[[], Figure]):
        self.fig = layout()
        self._keep = {a for ax in self.fig.axes for a in _drawn(ax)}
        self._state = [(ax, ax.get_visible(), ax.get_autoscalex_on() and ax.get_xlim(),
                        ax.get_autoscaley_on() and ax.get_ylim()) for ax in self.fig.axes]

    def clear(self) -> Figure:
        """The figure with only its fixed part."""
        for ax, visible, xlim, ylim in self._state:
            if ax.get_legend() is not None:
                ax.get_legend().remove()
            for a in _drawn(ax):
                if a not in self._keep:
                    a.remove()
            ax.relim()
            ax.set_visible(visible)
            if xlim:
                ax.set_xlim(xlim, auto=True)
            if ylim:
                ax.set_ylim(ylim, auto=True)
        return self.fig


def min_pt(cls: str, width_in: float) -> float:
    """The smallest font size (pt, in the figure) that prints at :data:`MIN_PRINT_PT` or more when a figure
    ``width_in`` inches wide is scaled to the width of its ``<figure>`` class in the PDF (:data:`PRINT_MM`)."""
    return float(np.ceil(10.0 * MIN_PRINT_PT * width_in * 25.4 / PRINT_MM[cls])) / 10.0


def print_rc(cls: str, width_in: float) -> dict:
    """rc font sizes for a figure ``width_in`` wide printed as ``cls``: every text at :func:`min_pt` or larger."""
    m = min_pt(cls, width_in)
    return {"font.size": m, "axes.labelsize": m, "legend.fontsize": m, "xtick.labelsize": m, "ytick.labelsize": m,
            "axes.titlesize": m + 0.5, "figure.titlesize": m + 1.0, "legend.title_fontsize": m}


def printed(cls: str, width_in: float):
    """Decorator: lay out or draw a figure under :func:`print_rc` (on top of the report's rc settings).

    Both the ``layout_*`` and the ``fill_*`` function of a figure carry it: tick labels take their size
    when the axes are made, titles, legends and annotations when they are drawn."""
    rc = print_rc(cls, width_in)

    def deco(fn):
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            with matplotlib.rc_context(rc):
                return fn(*args, **kwargs)
        return wrapper
    return deco


def report_style():
    """A context in which matplotlib uses the report's rc settings (restored on exit)."""
    return matplotlib.rc_context(RC)


def styled(fn):
    """Draw under the report's rc settings (fonts, grid) whatever the caller's rcParams."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with report_style():
            return fn(*args, **kwargs)
    return wrapper


def note(ax, text: str, *, loc: str = "center") -> None:
    """Write ``text`` (a reason, wrapped) on the axes: centred, or in the lower-left corner."""
    text = "\n".join(textwrap.wrap(text, 60))
    box = dict(boxstyle="round", fc="white", ec=C_NOTE, alpha=0.9)
    if loc == "center":
        ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color=C_NOTE, bbox=box,
                zorder=20)
    else:
        ax.text(0.02, 0.02, text, transform=ax.transAxes, ha="left", va="bottom", color=C_NOTE, bbox=box,
                zorder=20)


def legend(ax, handles=None, labels=None, **kw) -> None:
    """A legend of the labelled artists of ``ax`` (or of ``handles``/``labels``); none when there are none."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, **kw)


def freq_axis_max(f) -> float:
    """Upper frequency limit of a spectrum plot: the band's top, at least 5 Hz."""
    f = arr(f)
    return max(5.0, float(np.nanmax(f))) if np.isfinite(f).any() else 5.0


# --------------------------------------------------------------------------- unit conversions

def arr(x) -> np.ndarray:
    """Float array from a model array (``None`` -> NaN); empty for ``None``."""
    if x is None:
        return np.array([], dtype=float)
    return np.asarray(x, dtype=float).ravel()


def num(x) -> float:
    """A model number as a float (``None`` -> NaN)."""
    return np.nan if x is None else float(x)


def fresp(r: FreqResponse | None, f_max: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f, gain_db, phase_deg) of a response, optionally up to ``f_max``; empty arrays for ``None``."""
    if r is None:
        e = np.array([], dtype=float)
        return e, e, e
    f, g, p = arr(r.f_hz), arr(r.gain_db), arr(r.phase_deg)
    if f_max is not None and f.size:
        k = f <= f_max
        f, g, p = f[k], g[k], p[k]
    return f, g, p


def wrap_phase(ph) -> np.ndarray:
    """Phase in degrees wrapped into [-360, 0) (the Nichols chart's axis)."""
    return np.mod(arr(ph), 360.0) - 360.0


def branch(ph, gain_db) -> np.ndarray:
    """A curve's phase (deg) made continuous (``np.unwrap``, period 360) and moved by whole turns so that
    its point nearest the critical point (-180 deg, 0 dB; phase in units of 45 deg, gain of 6 dB) lies in
    [-360, 0): the curve is drawn in one piece, around -180 deg where it matters, even where it leaves
    [-360, 0) elsewhere (the chart then widens, :func:`phase_span`).  ``ph`` and ``gain_db`` finite."""
    p, g = arr(ph), arr(gain_db)
    if not p.size:
        return p
    p = np.unwrap(p, period=360.0)
    i = int(np.argmin(np.hypot((np.mod(p, 360.0) - 180.0) / 45.0, g / 6.0)))
    return p - 360.0 * (np.floor(p[i] / 360.0) + 1.0)


def on_branch(ph: float, gain_db: float, x: np.ndarray, y: np.ndarray) -> float:
    """A point's phase ``ph`` (deg) moved by whole turns onto the drawn curve (x, y) where it passes nearest
    (so that a crossing or a frequency mark sits on its curve); wrapped into [-360, 0) without a curve."""
    x, y = arr(x), arr(y)
    if not x.size:
        return float(wrap_phase([ph])[0])
    d = np.hypot((np.mod(x - ph + 180.0, 360.0) - 180.0) / 45.0, (y - gain_db) / 6.0)
    i = int(np.argmin(d))
    return float(ph + 360.0 * np.round((x[i] - ph) / 360.0))


def follow(f, ph, f_ref, ph_ref) -> np.ndarray:
    """Measured phases ``ph`` (deg) at ``f`` moved by whole turns to within 180 deg of a drawn reference curve
    (``ph_ref`` at ``f_ref``, read at the same frequency): scattered points sit on the branch of the line they
    scatter about.  Wrapped into [-360, 0) where there is no reference."""
    f, ph, f_ref, ph_ref = arr(f), arr(ph), arr(f_ref), arr(ph_ref)
    if f_ref.size < 2:
        return wrap_phase(ph)
    k = np.argsort(f_ref, kind="stable")
    ref = np.interp(f, f_ref[k], ph_ref[k])
    return ref + np.mod(ph - ref + 180.0, 360.0) - 180.0


def phase_span(xs, ys, lim=(-360.0, 0.0), gain_lim=(-np.inf, np.inf), step: float = 45.0) \
        -> tuple[tuple[float, float], np.ndarray]:
    """The phase axis (limits, ticks) that shows the curves (x, y) inside ``gain_lim`` whole: ``lim``, widened
    to whole multiples of ``step`` deg where a curve leaves it; ticks every ``step`` deg (twice that beyond 1.5
    turns)."""
    lo, hi = lim
    for x, y in zip(xs, ys):
        x, y = arr(x), arr(y)
        k = np.isfinite(x) & (y >= gain_lim[0]) & (y <= gain_lim[1])
        if k.any():
            lo, hi = min(lo, step * np.floor(x[k].min() / step)), max(hi, step * np.ceil(x[k].max() / step))
    step = step if hi - lo <= 540.0 else 2.0 * step
    return (lo, hi), np.arange(lo, hi + 1.0, step)


def broken(x, y, jump: float = 180.0) -> tuple[np.ndarray, np.ndarray]:
    """Insert NaN where ``x`` jumps by more than ``jump`` (a phase wrap) so lines do not cross the chart."""
    x, y = arr(x), arr(y)
    if x.size < 2:
        return x, y
    cut = np.nonzero(np.abs(np.diff(x)) > jump)[0] + 1
    return np.insert(x, cut, np.nan), np.insert(y, cut, np.nan)


def db(x, ref: float) -> np.ndarray:
    """20 log10(|x| / ref), NaN where undefined."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return 20.0 * np.log10(np.abs(arr(x)) / ref)


def peak(x) -> float:
    """Largest finite |x| (1 when there is none), the reference of a dB-re-peak plot."""
    a = np.abs(arr(x))
    m = float(np.nanmax(a)) if np.isfinite(a).any() else 0.0
    return m if m > 0 else 1.0


# --------------------------------------------------------------------------- reasons from the model

def unavailable(seg: SegmentResult, source: str = "flight") -> str:
    """Why a segment has no data of ``source`` for a figure (from the model)."""
    if seg.failed:
        return f"not available: {seg.failed}"
    if seg.source_data(source) is None:
        return f"not available: no {source} analysis for this segment"
    return "not available"


def method_unavailable(seg: SegmentResult, source: str, method: str) -> str:
    """Why ``method`` on ``source`` gives no curve: the segment's failure, or the estimate's status."""
    if seg.failed or seg.source_data(source) is None:
        return unavailable(seg, source)
    e = seg.estimate(source, method)
    return f"Method {method} not run ({source})" if e is None else f"Method {method} not available: {e.status}"


def has_curve(e: Estimate | None) -> bool:
    """Whether an estimate carries a loop response with at least one finite point."""
    if e is None or e.beta is None:
        return False
    _, g, p = fresp(e.beta)
    return bool((np.isfinite(g) & np.isfinite(p)).any())


__all__ = ["DPI", "RC", "MIN_PRINT_PT", "PRINT_MM", "PRINTED_AS", "min_pt", "print_rc", "printed", "branch",
           "on_branch", "follow", "phase_span", "C_FLIGHT", "C_REPLAY", "C_LIN", "C_III", "C_LB", "C_UB", "C_ZONE", "C_UNUSED",
           "NICHOLS_F_MAX_HZ", "RESPONSE_F_MAX_HZ", "GAIN_LIM_DB", "PHASE_LIM_DEG", "PHASE_TICKS_DEG",
           "new_figure", "Reusable", "report_style", "styled", "note", "legend", "freq_axis_max", "arr", "num", "fresp",
           "wrap_phase", "broken", "db", "peak", "unavailable", "method_unavailable", "has_curve"]

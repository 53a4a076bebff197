"""The look of the report's figures and the small helpers every figure uses.

Nothing here has an import-time effect on matplotlib: no backend is selected
(each figure is a bare :class:`~matplotlib.figure.Figure` with its own Agg
canvas, which needs none), no global rcParams are changed (the report's rc
settings apply only inside :func:`styled` / :func:`report_style`) and no
warnings filter is installed (:func:`legend` draws a legend only when there is
something to put in it, so matplotlib has nothing to warn about).

The helpers convert units only: model arrays (``None`` for a missing value) to
float arrays (NaN), phases wrapped into the Nichols chart's [-360, 0) deg,
magnitudes to dB re a reference.  The reasons written on a figure that cannot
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

from ..results.model import Estimate, FreqResponse, SegmentResult

#: default resolution, dots per inch (the run uses ``settings.report.figure_dpi``)
DPI = 110
#: the report's rc settings (applied only while a figure is drawn and saved)
RC = {"font.size": 8, "axes.titlesize": 8.5, "axes.labelsize": 8, "legend.fontsize": 6.8,
      "xtick.labelsize": 7, "ytick.labelsize": 7, "axes.grid": True, "grid.alpha": 0.35,
      "grid.linewidth": 0.5, "lines.linewidth": 1.2, "axes.titleweight": "bold",
      # titles at a fixed height (no top tick labels to avoid): placing them automatically measures
      # every tick label of the axes at each draw, a sixth of the drawing time
      "axes.titley": 1.0}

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
        ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color=C_NOTE, fontsize=8,
                bbox=box)
    else:
        ax.text(0.02, 0.02, text, transform=ax.transAxes, ha="left", va="bottom", color=C_NOTE, fontsize=7,
                bbox=box)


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


__all__ = ["DPI", "RC", "C_FLIGHT", "C_REPLAY", "C_LIN", "C_III", "C_LB", "C_UB", "C_ZONE", "C_UNUSED",
           "NICHOLS_F_MAX_HZ", "RESPONSE_F_MAX_HZ", "GAIN_LIM_DB", "PHASE_LIM_DEG", "PHASE_TICKS_DEG",
           "new_figure", "Reusable", "report_style", "styled", "note", "legend", "freq_axis_max", "arr", "num", "fresp",
           "wrap_phase", "broken", "db", "peak", "unavailable", "method_unavailable", "has_curve"]

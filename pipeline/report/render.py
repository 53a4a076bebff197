"""Draw every figure of a flight and write it as PNG: :func:`render_all`.

The figures are drawn one after the other in this process (no process pool: a
campaign already runs flights in parallel, and a fork from a library is a
surprise to its caller); drawing is kept fast instead: bare figures with margins
set by hand (no constrained layout), each kind of figure laid out once per
flight and drawn on again for each segment (its axes, ticks and text caches
kept), the report's rc settings entered once, and each PNG encoded once (fast
compression) for both the file and the data URI.  The
resolution is ``results.settings.report.figure_dpi``.
"""
from __future__ import annotations

import base64
import io
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from PIL import Image

from ..io.atomic import atomic_write
from ..results.schema import FlightResults, SegmentResult
from ..settings import Settings
from . import fig_nichols as fn
from . import fig_signals as fs
from .style import DPI, Reusable, report_style

#: the figures of a segment, in report order (file ``<segment>_<kind>.png``)
FIGURES = ("input", "methods", "spectra", "freqresp", "nichols_replay", "nichols_flight")


def envelope_name(results: FlightResults) -> str:
    """Name of the flight's Fig. 1."""
    return f"F{results.flight}_envelope"


def figure_names(results: FlightResults) -> list[str]:
    """Names of the figures :func:`render_all` writes, in report order."""
    return [envelope_name(results)] + [f"{s.segment.name}_{k}" for s in results.segments for k in FIGURES]


def _kinds(settings: Settings) -> dict[str, tuple[Callable[[], Figure], Callable[[Figure, SegmentResult], Figure]]]:
    """Each kind of segment figure: its fixed part and how a segment is drawn on it."""
    m = settings.methods
    return {
        "input": (fs.layout_input_quality, fs.fill_input_quality),
        "methods": (lambda: fn.layout_methods(m.zone), fn.fill_methods),
        "spectra": (fs.layout_spectra, lambda fig, seg: fs.fill_spectra(fig, seg, "flight", q_cutoff_db=m.q_cutoff_db,
                                                                        nz_cutoff_db=m.nz_cutoff_db)),
        "freqresp": (fs.layout_freq_response, lambda fig, seg: fs.fill_freq_response(fig, seg, "flight")),
        "nichols_replay": (lambda: fn.layout_nichols(m.zone), lambda fig, seg: fn.fill_nichols(fig, seg, "replay")),
        "nichols_flight": (lambda: fn.layout_nichols(m.zone), lambda fig, seg: fn.fill_nichols(fig, seg, "flight")),
    }


def draw(kind: str, seg: SegmentResult, settings: Settings | None = None) -> Figure:
    """One figure of a segment (``kind`` one of :data:`FIGURES`) under the run's ``settings``, on a new Figure."""
    kinds = _kinds(settings or Settings())
    if kind not in kinds:
        raise ValueError(f"unknown figure {kind!r} (one of {', '.join(FIGURES)})")
    layout, fill = kinds[kind]
    with report_style():
        return fill(layout(), seg)


def png_bytes(fig: Figure, dpi: int = DPI) -> bytes:
    """``fig`` (its dpi set to ``dpi``) as PNG bytes: RGB (the figures are opaque), fast compression,
    no metadata (the same figure gives the same bytes)."""
    if fig.get_dpi() != dpi:
        fig.set_dpi(dpi)
    with report_style():
        fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    buf = io.BytesIO()
    Image.fromarray(rgb).save(buf, format="png", compress_level=1)
    return buf.getvalue()


def data_uri(png: bytes) -> str:
    """A PNG as a ``data:`` URI (for embedding in the HTML)."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def save(fig: Figure, path: Path, dpi: int = DPI) -> str:
    """Write ``fig`` as PNG to ``path`` (atomically); the data URI of the same bytes."""
    png = png_bytes(fig, dpi)
    atomic_write(path, png)
    return data_uri(png)


def render_all(results: FlightResults, out_dir, *, dpi: int | None = None) -> dict[str, tuple[Path, str]]:
    """Draw and write every figure of one flight into ``out_dir``; ``{name: (path, data_uri)}``.

    ``dpi`` defaults to ``results.settings.report.figure_dpi``.  Each kind of figure is laid out
    once and drawn on again for every segment (:class:`~pipeline.report.style.Reusable`).  A
    segment without data for a figure gets the figure with the reason written on it; nothing
    here raises for the data.
    """
    out_dir = Path(out_dir)
    dpi = dpi or results.settings.report.figure_dpi
    out: dict[str, tuple[Path, str]] = {}
    with report_style():
        name = envelope_name(results)
        p = out_dir / f"{name}.png"
        out[name] = (p, save(fs.fig_envelope(results), p, dpi))
        kinds = _kinds(results.settings)
        reusable = {k: Reusable(layout) for k, (layout, _) in kinds.items()} if results.segments else {}
        for seg in results.segments:
            for kind in FIGURES:
                name = f"{seg.segment.name}_{kind}"
                p = out_dir / f"{name}.png"
                out[name] = (p, save(kinds[kind][1](reusable[kind].clear(), seg), p, dpi))
    return out


__all__ = ["FIGURES", "figure_names", "envelope_name", "draw", "png_bytes", "data_uri", "save", "render_all"]

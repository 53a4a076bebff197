"""The report's figures (the paper's Figs. 1, 4-10 and A1), drawn from the typed results.

The public names in one place; the work is done in

* :mod:`pipeline.report.style`: rc settings, colours, bare Agg figures, notes, unit conversions;
* :mod:`pipeline.report.fig_signals`: Figs. 1 (envelope), A1 (input quality), 6, 7 (spectra), 8 (responses);
* :mod:`pipeline.report.fig_nichols`: the Nichols charts, Figs. 4, 5 (Methods I, II) and 9, 10 (Method III);
* :mod:`pipeline.report.render`: :func:`render_all`, every figure of a flight written as PNG.

Every figure function takes a :class:`~pipeline.results.schema.SegmentResult` (Fig. 1 the
:class:`~pipeline.results.schema.FlightResults`) and returns a :class:`matplotlib.figure.Figure`;
importing any of these modules changes nothing in matplotlib (backend, rcParams) or in the
warnings filters.
"""
from __future__ import annotations

from .fig_nichols import fig_methods_nichols, fig_nichols
from .fig_signals import fig_envelope, fig_freq_response, fig_input_quality, fig_spectra
from .render import FIGURES, data_uri, draw, figure_names, png_bytes, render_all, save
from .style import DPI, RC, wrap_phase

__all__ = ["fig_envelope", "fig_input_quality", "fig_methods_nichols", "fig_spectra", "fig_freq_response",
           "fig_nichols", "render_all", "figure_names", "draw", "wrap_phase", "save", "png_bytes", "data_uri",
           "FIGURES", "DPI", "RC"]

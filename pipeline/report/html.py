"""Per-flight report: one self-contained HTML file and the same HTML as PDF.

Built from the packaged Jinja2 templates (:func:`pipeline.resources.templates_dir`,
so it works from an installed wheel in any directory; autoescape on, undefined
names are errors); the PDF is the HTML through WeasyPrint with the print
stylesheet (:mod:`pipeline.report.pdf`), so the two never diverge.  The figures
(:func:`pipeline.report.render.render_all`) are written beside the report in
``figures/`` and embedded in the HTML as base64 PNG: the HTML has no external
reference.  What the tables show comes from :mod:`pipeline.report.view`; every
number is printed through the ``num`` filter (:func:`pipeline.results.fmt.number`),
so margins.csv, the HTML and the PDF agree digit for digit.

Content, in the paper's order: title block (flight, aircraft, software version
and commit, the input files with their SHA-256, configuration, requirement), the
flight's segments (Table 1) and envelope (Fig. 1), the input quality ranking,
then per segment: input spectral quality (Fig. A1), Methods I and II (Figs. 4,
5), the Fourier transforms (Figs. 6, 7), the q and Nz responses (Fig. 8), the
Nichols charts of replay and flight data (Figs. 9, 10) each beside its margin
table (Tables 2, 4); last, the flight summary (Tables 3, 5).
"""
from __future__ import annotations

import functools
import time
from pathlib import Path

from jinja2 import Environment, FileSystemLoader, StrictUndefined, select_autoescape

from ..io.atomic import atomic_write
from ..resources import templates_dir
from ..results import fmt
from ..results.model import FlightResults
from . import pdf
from .render import render_all
from .view import context


@functools.lru_cache(maxsize=1)
def _env() -> Environment:
    env = Environment(loader=FileSystemLoader(str(templates_dir())), autoescape=select_autoescape(["html", "j2"]),
                      undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    env.filters["num"] = fmt.number
    return env


def _css() -> str:
    return (templates_dir() / "report.css").read_text(encoding="utf-8")


def render_html(results: FlightResults, *, aircraft=None, figures: dict | None = None) -> str:
    """The report's HTML (a string).

    ``aircraft`` (a :class:`pipeline.model.aircraft.Aircraft`) gives the Method III bound rules;
    ``figures`` maps figure names (:func:`pipeline.report.render.figure_names`) to data URIs or to
    ``(path, data_uri)``; figures missing from it are left out with a note.
    """
    figs = {k: (v[1] if isinstance(v, tuple) else v) for k, v in (figures or {}).items()}
    return _env().get_template("report.html.j2").render(css=_css(), **context(results, aircraft, figs))


def write_report(results: FlightResults, out_dir: Path, *, aircraft=None, timings: dict | None = None) -> list[Path]:
    """Write ``report.html``, ``report.pdf`` (unless ``settings.report.pdf`` is false) and
    ``figures/*.png`` into ``out_dir``; the paths written.

    ``timings``, if given, receives the seconds spent in "figures", "html" and "pdf" (0 when no PDF).

    Raises
    ------
    ReportError
        When WeasyPrint cannot load (no Pango): report.html and the figures are written, the
        message says what to install.
    """
    timings = {} if timings is None else timings
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    figs = render_all(results, out_dir / "figures")
    t1 = time.perf_counter()
    page = atomic_write(out_dir / "report.html", render_html(results, aircraft=aircraft, figures=figs).encode("utf-8"))
    files = {k: str(p.relative_to(out_dir)) for k, (p, _) in figs.items()}
    del figs  # the data URIs: as large as the figures, not needed any more
    t2 = time.perf_counter()
    timings.update(figures=t1 - t0, html=t2 - t1, pdf=0.0)
    paths = [page]
    if results.settings.report.pdf:
        # The same template and context; the images are read from the figure files just written rather
        # than decoded again from base64 (WeasyPrint would otherwise hold the whole base64 page too:
        # about 100 MB on a 2-hour flight).  Same PNG bytes, same PDF.
        html = render_html(results, aircraft=aircraft, figures=files)
        paths.append(pdf.write_report_pdf(html, out_dir / "report.pdf", html_path=page))
        timings["pdf"] = time.perf_counter() - t2
    return paths + [out_dir / f for f in files.values()]


__all__ = ["render_html", "write_report"]

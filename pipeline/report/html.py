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

Content: first the document's page 1, the verdict first: the title block (document
identifier ``SM-F<NNN>-<input hash[:12]>``, revision ``<version>+<commit>``, the input
hash, the software version and commit, the evidence pack's name; :func:`pipeline.report.view.title_block`),
the flight's verdict with every test point cleared / not cleared against the requirement
and, for each one not cleared, why in words (:func:`pipeline.report.view.verdict_reasons`),
the approval block (prepared / checked / approved, blank to sign) and the contents (a link
to every segment's section ``#seg-<name>``).  Then: flight, aircraft, the input files with
their SHA-256, configuration and requirement; the flight's segments (Table 1) and envelope
(Fig. 1), the input quality ranking, then per segment the headline first: the Nichols chart
of flight data (Fig. 10) beside Table 4a (Method IV, the verdict's, Method III beside it,
the linear model) and Table 4, the same for the replay (Fig. 9, Tables 2a, 2), Method IV's
identified model (Table 4b), then the diagnostics: input spectral quality (Fig. A1),
Methods I and II (Figs. 4, 5), the Fourier transforms (Figs. 6, 7), the coherence, the q
and Nz responses (Fig. 8); last, the flight summary (Tables 5, 3: Methods IV and III beside
the linear model; landscape pages in the PDF).  Column headers are words with units (the
margins.csv name in the header's ``title``); every table fits its page (docs/report.md).

Reproducible: the same results give the same HTML, figures and PDF bytes
(:mod:`pipeline.report.pdf` for the PDF's dates and variant; the PNGs carry no
metadata); with ``SOURCE_DATE_EPOCH`` set, the HTML and PDF carry that date as the
document's, and nothing else of the clock.
"""
from __future__ import annotations

import time
from pathlib import Path


from ..io.atomic import atomic_write
from ..results.schema import FlightResults
from .env import stylesheet, template_env
from . import pdf
from .render import render_all
from .view import context


def render_html(results: FlightResults, *, aircraft=None, figures: dict | None = None) -> str:
    """The report's HTML (a string).

    ``aircraft`` (a :class:`pipeline.model.aircraft.Aircraft`) gives the Method III bound rules;
    ``figures`` maps figure names (:func:`pipeline.report.render.figure_names`) to data URIs or to
    ``(path, data_uri)``; figures missing from it are left out with a note.
    """
    figs = {k: (v[1] if isinstance(v, tuple) else v) for k, v in (figures or {}).items()}
    return template_env().get_template("report.html.j2").render(css=stylesheet(), screen_css=stylesheet("screen.css"),
                                                        pdf_date=pdf.w3c_date(), **context(results, aircraft, figs))


def attached_files(results: FlightResults) -> dict[str, bytes]:
    """The files attached to the report's PDF: ``results.json`` and ``margins.csv``, the very bytes the run
    writes beside it (:func:`pipeline.results.io.results_json`, :func:`pipeline.results.table.csv_bytes`)."""
    from ..results.io import results_json
    from ..results.table import csv_bytes

    return {"results.json": results_json(results), "margins.csv": csv_bytes(results)}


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
        paths.append(pdf.write_report_pdf(html, out_dir / "report.pdf", html_path=page,
                                          files=attached_files(results)))
        timings["pdf"] = time.perf_counter() - t2
    return paths + [out_dir / f for f in files.values()]


__all__ = ["render_html", "write_report", "attached_files"]

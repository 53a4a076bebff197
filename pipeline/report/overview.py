"""The campaign overview page: ``OUT/index.html`` and the same HTML as ``OUT/index.pdf``.

Built like the flight report (:mod:`pipeline.report.html`): the packaged Jinja2
templates (``templates/overview.html.j2``, autoescape on, undefined names are
errors), the flight report's stylesheet ``report.css`` inline, the figures
(:mod:`pipeline.report.fig_campaign`) embedded as base64 PNG, every margin
printed through the ``num`` filter (:func:`pipeline.results.fmt.number`) so the
page shows the digits of margins.csv / campaign.csv.  The dynamic pressure (not a
margins.csv column) is printed with two decimals (the ``fixed`` filter).

The page links only to the flights' reports, relatively (``flight_008/report.html#seg-F8_seg1``):
moved with ``OUT``, the links still work.  For the same reason the PDF is made
without a base URL, so that WeasyPrint keeps those links relative instead of
turning them into ``file://`` addresses of this machine.

Content, in order: the campaign verdict; the contents (links to each section);
what is new in this run (and every flight of it); the failures in words; the table
of every test point; the envelope figure; the margins against the flight condition.
Column headers are words with units (:data:`pipeline.report.front.HEADERS`); tables
scroll sideways on a narrow screen.  The PDF is the flight report's kind
(:mod:`pipeline.report.pdf`: PDF/A-3b, tagged, reproducible; nothing attached).
"""
from __future__ import annotations

from pathlib import Path


from ..version import __version__, git_commit
from ..results.overview import CampaignOverview
from ..io.atomic import atomic_write
from .env import stylesheet, template_env
from . import pdf as _pdf
from .fig_campaign import fig_campaign_envelope, fig_identified_vs_condition, fig_margins_vs_condition
from .front import HEADERS
from .render import data_uri, png_bytes
from .style import DPI

#: the files :func:`write_overview` writes in ``OUT``
HTML_NAME, PDF_NAME = "index.html", "index.pdf"


def figures(overview: CampaignOverview, *, dpi: int = DPI) -> dict[str, str]:
    """The overview's figures as data URIs: ``envelope``, ``margins`` and ``identified``."""
    env = fig_campaign_envelope(overview.points, headline_method=overview.headline_method)
    mar = fig_margins_vs_condition(overview.points, overview.requirement, headline_method=overview.headline_method)
    ide = fig_identified_vs_condition(overview.points, headline_method=overview.headline_method)
    return {"envelope": data_uri(png_bytes(env, dpi)), "margins": data_uri(png_bytes(mar, dpi)),
            "identified": data_uri(png_bytes(ide, dpi))}


def render_overview(overview: CampaignOverview, *, figs: dict[str, str] | None = None) -> str:
    """The overview's HTML (a string); ``figs`` as :func:`figures` gives them (missing ones are left out
    with a note)."""
    figs = figs or {}
    return template_env().get_template("overview.html.j2").render(
        css=stylesheet(), screen_css=stylesheet("screen.css"), o=overview, r=overview.requirement,
        fig={k: figs.get(k) for k in ("envelope", "margins", "identified")},
        software="stability-margins", version=__version__, commit=git_commit(), pdf_date=_pdf.w3c_date(),
        headers=HEADERS, fusion=overview.fusion)


def write_overview_pdf(html: str, path: Path, *, html_path: Path) -> Path:
    """``html`` as PDF at ``path``, atomically, links kept relative; the flight report's ReportError without
    WeasyPrint."""
    ok, _ = _pdf.weasyprint_available()
    if not ok:  # the very error (and message) of the flight report
        return _pdf.write_report_pdf(html, path, html_path=html_path)
    return atomic_write(path, lambda tmp: _pdf.write_pdf(html, tmp, base_url=None))


def write_overview(out: Path, overview: CampaignOverview, *, pdf: bool = True, dpi: int = DPI) -> list[Path]:
    """Write ``OUT/index.html`` and (unless ``pdf`` is false) ``OUT/index.pdf``; the paths written.

    Raises
    ------
    ReportError
        When WeasyPrint cannot load (no Pango): index.html is written, the message says what to install.
    """
    out = Path(out)
    html = render_overview(overview, figs=figures(overview, dpi=dpi))
    page = atomic_write(out / HTML_NAME, html.encode("utf-8"))
    paths = [page]
    if pdf:
        paths.append(write_overview_pdf(html, out / PDF_NAME, html_path=page))
    return paths


__all__ = ["write_overview", "render_overview", "write_overview_pdf", "figures", "HTML_NAME", "PDF_NAME"]

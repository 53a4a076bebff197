"""Per-flight report: one self-contained HTML file and the same HTML as PDF.

Built from the Jinja2 templates in ``templates/`` (autoescape on); the PDF is
the HTML through WeasyPrint with the print stylesheet, so the two never
diverge.  This module draws nothing itself and computes nothing: it formats
the results of :mod:`pipeline.run` (numbers through :mod:`pipeline.fmt`).
"""
from __future__ import annotations

import os
from pathlib import Path

from jinja2 import Environment, FileSystemLoader, select_autoescape

from . import __version__, fmt
from .pdf import weasyprint_available, write_pdf

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


def _env() -> Environment:
    env = Environment(loader=FileSystemLoader(str(TEMPLATES)), autoescape=select_autoescape(["html", "j2"]))
    env.filters["num"] = lambda x, name="": fmt.number(x, name)
    return env


def render_html(results: dict, rows: list[dict], *, aircraft, flight) -> str:
    """The report's HTML (a string)."""
    css = (TEMPLATES / "report.css").read_text(encoding="utf-8")
    return _env().get_template("report.html.j2").render(
        r=results, rows=rows, aircraft=aircraft, version=__version__, css=css)


def write_report(results: dict, rows: list[dict], out_dir: Path, *, aircraft, flight) -> list[Path]:
    """Write ``report.html`` and ``report.pdf`` into ``out_dir``; the paths written."""
    html = render_html(results, rows, aircraft=aircraft, flight=flight)
    out_dir = Path(out_dir)
    paths = []
    p = out_dir / "report.html"
    tmp = p.with_name(".report.html.tmp")
    tmp.write_text(html, encoding="utf-8")
    os.replace(tmp, p)
    paths.append(p)
    ok, why = weasyprint_available()
    if not ok:
        raise RuntimeError(f"PDF not written: WeasyPrint cannot load ({why}); install Pango "
                           "(Debian: apt-get install libpango-1.0-0 libpangoft2-1.0-0)")
    pdf = out_dir / "report.pdf"
    tmp = pdf.with_name(".report.pdf.tmp")
    write_pdf(html, tmp, base_url=str(out_dir))
    os.replace(tmp, pdf)
    paths.append(pdf)
    return paths

"""``margins plan``'s test cards as HTML and PDF: ``OUT/plan.html`` and ``OUT/plan.pdf``, in the report's style.

Built like the campaign overview (:mod:`pipeline.report.overview`): the packaged Jinja2 template
``templates/plan.html.j2`` (autoescape on, undefined names are errors), the report's print stylesheet
``report.css`` inline, every margin through the ``num`` filter (:func:`pipeline.results.fmt.number`) and the
half-widths and the manoeuvre with the decimals of ``plan.csv``, so the cards show the CSV's digits.  The PDF is
the report's kind (:mod:`pipeline.report.pdf`: PDF/A-3b, tagged, reproducible), with ``plan.csv`` attached.
The cards are computed by :mod:`pipeline.plan`; nothing is computed here.
"""
from __future__ import annotations

from pathlib import Path


from ..io.atomic import atomic_write
from ..plan.card import Plan
from ..plan.table import plan_csv
from ..results import fmt
from ..version import __version__, git_commit
from .env import stylesheet, template_env
from . import pdf as _pdf

#: the files :func:`write_plan_cards` writes in ``OUT``
HTML_NAME, PDF_NAME = "plan.html", "plan.pdf"


def _rows(plan: Plan) -> list[tuple[str, str, str, str]]:
    r = plan.settings.requirement
    return [("gm_db", "upper gain margin", "dB", f"≥ {fmt.number(r.gm_db_min, 'gm_db')}"),
            ("gm_lower_db", "lower gain margin", "dB", f"≤ {fmt.number(r.gm_lower_db_max, 'gm_db')}"),
            ("pm_deg", "phase margin", "deg", f"≥ {fmt.number(r.pm_deg_min, 'pm_deg')}")]


def render_plan(plan: Plan) -> str:
    """The test cards' HTML (a string)."""
    return template_env().get_template("plan.html.j2").render(
        css=stylesheet(), screen_css=stylesheet("screen.css"), plan=plan, req=plan.settings.requirement, rows=_rows(plan),
        level_pct=f"{100 * plan.settings.methods.confidence:g}", software="stability-margins", version=__version__,
        commit=git_commit(), pdf_date=_pdf.w3c_date())


def write_plan_cards(out: Path, plan: Plan) -> list[Path]:
    """Write ``OUT/plan.html`` and, unless the settings say ``[report] pdf = false``, ``OUT/plan.pdf``; the paths.

    Raises
    ------
    ReportError
        When WeasyPrint cannot load (no Pango): plan.html is written, the message says what to install.
    """
    out = Path(out)
    html = render_plan(plan)
    page = atomic_write(out / HTML_NAME, html.encode("utf-8"))
    if not plan.settings.report.pdf:
        return [page]
    pdf = _pdf.write_report_pdf(html, out / PDF_NAME, html_path=page, files={"plan.csv": plan_csv(plan.cards)})
    return [page, pdf]


__all__ = ["render_plan", "write_plan_cards", "HTML_NAME", "PDF_NAME"]

"""A long report's PDF is laid out in parts (bounded memory) and joined: the same pages, numbers and titles."""
import re

import pytest

from pipeline.report import pdf
from pipeline.report.html import render_html
from pipeline.report.render import render_all


@pytest.fixture(scope="module")
def report8(results8, aircraft8, tmp_path_factory):
    """Flight 8's report HTML for the PDF, its figures as files (as write_report gives it to WeasyPrint)."""
    out = tmp_path_factory.mktemp("parts8")
    figs = render_all(results8, out / "figures")
    files = {k: str(p.relative_to(out)) for k, (p, _) in figs.items()}
    return out, render_html(results8, aircraft=aircraft8, figures=files)


def test_parts_cut_before_segment_sections_and_keep_the_head(results8, aircraft8):
    html = render_html(results8, aircraft=aircraft8, figures={})  # the figures do not matter here
    docs = pdf.parts(html, 2)
    n = len(results8.segments)
    assert len(docs) == -(-n // 2) and pdf.parts(html, n) == [html]
    head = html[:html.index("<body>")]
    assert all(d.startswith(head) and d.rstrip().endswith("</html>") for d in docs)
    assert sum(d.count('<section class="segment"') for d in docs) == n
    assert "<h1" in docs[0] and all("<h1" not in d for d in docs[1:])
    assert '<section class="summary"' in docs[-1]


@pytest.mark.slow
def test_joined_parts_have_the_pages_numbers_and_title_of_the_whole(report8, tmp_path):
    from pypdf import PdfReader

    out, html = report8
    whole, joined = tmp_path / "whole.pdf", tmp_path / "joined.pdf"
    pdf.write_pdf(html, whole, base_url=str(out))
    pdf.write_pdf(html, joined, base_url=str(out), per_part=2)
    a = [re.sub(r"\s+", " ", p.extract_text() or "") for p in PdfReader(str(whole)).pages]
    b = [re.sub(r"\s+", " ", p.extract_text() or "") for p in PdfReader(str(joined)).pages]
    assert len(a) == len(b) > 5
    for i, page in enumerate(b, 1):
        assert f"page {i} of {len(b)}" in page and "Flight 8" in page
    assert a == b  # the same text on every page
    assert len({img.name for p in PdfReader(str(joined)).pages for img in p.images}) >= 31 - 1


@pytest.mark.slow
def test_a_report_written_into_a_relative_directory_has_every_figure(results8, aircraft8, tmp_path, monkeypatch):
    from pypdf import PdfReader

    from pipeline.report.html import write_report

    monkeypatch.chdir(tmp_path)
    write_report(results8, __import__("pathlib").Path("out"), aircraft=aircraft8)  # as an evidence pack runs it
    reader = PdfReader(str(tmp_path / "out" / "report.pdf"))
    assert len({img.name for p in reader.pages for img in p.images}) == 1 + 6 * len(results8.segments)


def test_a_figure_missing_from_the_pdf_is_an_error_naming_it(tmp_path):
    from pipeline.errors import ReportError

    html = '<html><head></head><body><p>x</p><img src="figures/gone.png"></body></html>'
    with pytest.raises(ReportError, match="gone.png"):
        pdf.write_pdf(html, tmp_path / "x.pdf", base_url=str(tmp_path))

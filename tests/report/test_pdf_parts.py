"""A long report's PDF is laid out in parts (bounded memory) and joined: the same pages, numbers and titles."""
import re

import pytest

from pipeline.report import pdf
from pipeline.report.html import render_html
from pipeline.report.render import figure_names
from pdf_pages import image_ids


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
def test_joined_parts_have_the_pages_numbers_and_title_of_the_whole(pdf2):
    from pypdf import PdfReader

    whole, joined = pdf2["dir"] / "whole.pdf", pdf2["dir"] / "joined_a.pdf"  # one document; parts of one segment
    a = [re.sub(r"\s+", " ", p.extract_text() or "") for p in PdfReader(str(whole)).pages]
    b = [re.sub(r"\s+", " ", p.extract_text() or "") for p in PdfReader(str(joined)).pages]
    assert len(a) == len(b) > 5
    for i, page in enumerate(b, 1):
        assert f"page {i} of {len(b)}" in page and "Flight 8" in page
    assert a == b  # the same text on every page
    assert len(image_ids(PdfReader(str(joined)))) == len(figure_names(pdf2["res"]))  # every figure, once


@pytest.mark.slow
def test_a_report_written_into_a_relative_directory_has_every_figure(pdf8):
    from pypdf import PdfReader

    reader = PdfReader(str(pdf8["dir"] / "report.pdf"))  # written into "report", relative, as an evidence pack does
    assert len(image_ids(reader)) == 1 + 6 * len(pdf8["res"].segments)


def test_a_figure_missing_from_the_pdf_is_an_error_naming_it(tmp_path):
    from pipeline.errors import ReportError

    html = '<html><head></head><body><p>x</p><img src="figures/gone.png"></body></html>'
    with pytest.raises(ReportError, match="gone.png"):
        pdf.write_pdf(html, tmp_path / "x.pdf", base_url=str(tmp_path))

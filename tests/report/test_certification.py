"""The report as a certification document (issue 10, items 4-6): the verdict first on page 1, a
segment not cleared named with its reason in words; the title block (document identifier, revision,
input hash, software) and the approval block; headers in words with units; a table of contents
linking every segment; a viewport for phones; an archival, tagged PDF with the results attached;
byte-identical figures, HTML and PDF from two renders of the same results, with and without
SOURCE_DATE_EPOCH, on the single-document and the joined-parts paths alike."""
import io
import re

import numpy as np
import pytest

from pipeline.results.overview import build_overview
from campaign_cases import store_verdict
from pipeline.estimate.clearance.verdict import HEADLINE_METHOD, RequirementConfig
from pipeline.report import figures
from pipeline.report import pdf as report_pdf
from pipeline.report.fig_nichols import MARK_F_HZ, frequency_points
from pipeline.report.front import HEADERS, document_id, verdict_reasons
from pipeline.report.html import attached_files, render_html, write_report
from pipeline.report.overview import render_overview
from pipeline.results import fmt
from pipeline.results.build import with_flight_verdict, with_verdicts
from pipeline.results.schema import FreqResponse
from pipeline.trace import input_hash
from report_cases import small, tightened, with_segments
from page_text import visible_parts


def _norm(s: str) -> str:
    return re.sub(r"\s+", " ", s.replace("\u2212", "-").replace("\u00a0", " ").replace("\u00ad", ""))


def _text(h: str) -> str:
    return _norm(" ".join(visible_parts(h)))


def test_a_requirement_inside_the_interval_is_inconclusive_in_words(results8, aircraft8):
    seg = results8.segments[0]
    m = seg.estimate("flight", HEADLINE_METHOD).margins
    req = results8.settings.requirement.model_copy(update={"pm_deg_min": round(m.pm_deg - 0.01, 2)})
    s = with_verdicts(seg, req)
    assert s.verdict == "inconclusive"
    assert s.verdict_reason == (f"phase margin {fmt.number(m.pm_deg, 'pm_deg')}° (95 % interval "
                                f"{fmt.number(m.interval.pm_deg_lo, 'pm_deg')} to "
                                f"{fmt.number(m.interval.pm_deg_hi, 'pm_deg')}°) straddles the requirement ≥ "
                                f"{fmt.number(req.pm_deg_min, 'pm_deg')}°")
    res = with_flight_verdict(results8.model_copy(update={
        "settings": results8.settings.model_copy(update={"requirement": req}),
        "segments": [with_verdicts(x, req) for x in results8.segments]}))
    text = _text(render_html(res, aircraft=aircraft8, figures={}))
    page1 = text[:text.index("Contents")]
    assert "INCONCLUSIVE" in page1 or "NOT CLEARED" in page1
    assert s.verdict_reason in page1


def _need_weasyprint():
    ok, why = report_pdf.weasyprint_available()
    if not ok:
        pytest.skip(f"WeasyPrint cannot load: {why}")


# --------------------------------------------------------------------------- page 1, in the HTML (fast)

def test_page1_html_names_the_segment_not_cleared_and_why(results8, aircraft8):
    res, worst, why = tightened(results8)
    seg = next(s for s in res.segments if s.segment.name == worst)
    assert seg.verdict == "not cleared" and why in verdict_reasons(seg, res.settings.requirement)
    text = _text(render_html(res, aircraft=aircraft8, figures={}))
    page1 = text[:text.index("Contents")]
    assert "NOT CLEARED" in page1 and worst in page1
    assert f"{worst} (Mach" in page1 and why in page1
    # the verdict before any other content: the title block, then the verdict, then the rest
    assert text.index("Verdict") < text.index("Flight and software") < text.index("Table 1.")


def test_reasons_in_words_for_each_requirement(results8):
    seg = results8.segments[0]
    e = seg.estimate("flight", HEADLINE_METHOD)
    m, ci = e.margins, e.margins.interval
    # each requirement missed beyond the end of its interval: a miss, not an inconclusive
    req = RequirementConfig(gm_db_min=ci.gm_db_hi + 1, gm_lower_db_max=ci.gm_lower_db_lo - 1, pm_deg_min=ci.pm_deg_hi + 1)
    why = verdict_reasons(with_verdicts(seg, req), req)
    assert why == [f"upper gain margin {fmt.number(m.gm_db, 'gm_db')} dB, the requirement is ≥ "
                   f"{fmt.number(req.gm_db_min, 'gm_db')} dB",
                   f"lower gain margin {fmt.number(m.gm_lower_db, 'gm_lower_db')} dB, the requirement is ≤ "
                   f"{fmt.number(req.gm_lower_db_max, 'gm_lower_db')} dB",
                   f"phase margin {fmt.number(m.pm_deg, 'pm_deg')}°, the requirement is ≥ "
                   f"{fmt.number(req.pm_deg_min, 'pm_deg')}°"]
    lax = RequirementConfig(gm_db_min=0.0, gm_lower_db_max=0.0, pm_deg_min=0.0)  # the widest the settings allow
    cleared = with_verdicts(seg, lax)
    assert m.zone.passed and cleared.verdict == "cleared" and verdict_reasons(cleared, lax) == []
    # page 1 says it in the very words of margins.csv's verdict_reason
    assert "; ".join(why) == with_verdicts(seg, req).estimate("flight", HEADLINE_METHOD).verdict_reason


def test_title_block_and_approval_block(results8, aircraft8):
    h = render_html(results8, aircraft=aircraft8, figures={})
    text = _text(h)
    ih = input_hash(results8)
    p = results8.provenance
    doc = f"SM-F008-{ih[:12]}"
    assert document_id(results8, ih) == doc
    assert f"document {doc} revision {p.version}+{p.commit}" in text
    assert f"input hash (SHA-256) {ih}" in text
    assert f"software {p.software} {p.version}, commit {p.commit}" in text
    assert f"evidence pack flight_008_{ih[:12]}.zip" in text
    approval = text[text.index(f"Approval of {doc}"):text.index("Contents")]
    assert "prepared" in approval and "checked" in approval and "approved" in approval
    assert "signature" in approval and "date" in approval
    assert re.search(r'<td class="sign"></td>', h)  # blank lines to sign
    assert text.index(doc) < text.index("Verdict")


def test_toc_links_every_segment_and_the_viewport(results8, aircraft8):
    h = render_html(results8, aircraft=aircraft8, figures={})
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in h
    nav = h[h.index('<nav class="toc"'):h.index("</nav>")]
    for s in results8.segments:
        name = s.segment.name
        assert f'<a href="#seg-{name}">' in nav, name
        assert h.count(f'id="seg-{name}"') == 1, name
    for target in re.findall(r'href="#([^"]+)"', h):
        assert f'id="{target}"' in h, target  # every internal link has its anchor
    # every table can scroll sideways on a narrow screen
    assert h.count("<table") == len(re.findall(r'<div class="scroll[^"]*"><table', h))
    assert ".scroll { overflow-x: auto;" in h and "<style media=\"screen\">" in h


def test_overview_viewport_toc_and_headers_in_words(tmp_path):
    store_verdict(tmp_path, [])
    o = build_overview(tmp_path, [], requirement=RequirementConfig())
    h = render_overview(o, figs={})
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in h
    assert '<nav class="toc"' in h and 'href="#points"' in h
    for c in ("gm_db", "gm_lower_db", "pm_deg"):
        assert f"<th>{c}</th>" not in h and HEADERS[c] in h


def test_column_headers_are_words_with_units(results8, aircraft8):
    h = render_html(results8, aircraft=aircraft8, figures={})
    heads = [_norm(re.sub(r"<[^>]+>", "", x)).strip() for x in re.findall(r"<th[^>]*>(.*?)</th>", h, flags=re.S)]
    names = re.compile(r"\b(gm_db|gm_lower_db|pm_deg|wpc_hz|wgc_hz|wpc|wgc|est|diff|linear_\w+)\b")
    assert not [x for x in heads if names.search(x)], "a header is a CSV column name"
    for c in ("gm_db", "wpc_hz", "gm_lower_db", "pm_deg", "wgc_hz"):
        assert HEADERS[c] in heads
    assert "upper gain margin (dB)" in _text(h) and "gm_db (dB)" not in _text(h)


# --------------------------------------------------------------------------- figures

def test_frequency_marks_along_the_nichols_curves(results8):
    seg = results8.segments[0]
    fig = figures.draw("nichols_flight", seg, results8.settings)
    ax = fig.axes[0]
    marks = [t.get_text() for t in ax.texts]
    for f in MARK_F_HZ:
        assert marks.count(f"{f:g}") == 2, f  # on Method III and on the linear model
    assert "frequency marks (Hz)" in [t.get_text() for t in ax.get_legend().get_texts()]
    # the marks are read off the curve as given
    r = FreqResponse(f_hz=[0.1, 1.0, 10.0], gain_db=[10.0, 0.0, -10.0], phase_deg=[-100.0, -200.0, -380.0])
    f, ph, g = frequency_points(r)
    np.testing.assert_allclose(f, MARK_F_HZ)
    np.testing.assert_allclose(g[[0, 3]], [10.0, 0.0])
    np.testing.assert_allclose(ph[[0, 3]], [-100.0, -200.0])
    assert frequency_points(None)[0].size == 0


def test_figures_identical_on_two_renders(results8, tmp_path):
    res = small(results8, figure_dpi=50)
    a, b = figures.render_all(res, tmp_path / "a"), figures.render_all(res, tmp_path / "b")
    for name in a:
        assert a[name][0].read_bytes() == b[name][0].read_bytes(), name
        assert b"tIME" not in a[name][0].read_bytes() and b"tEXt" not in a[name][0].read_bytes()


# --------------------------------------------------------------------------- the PDF (slow)

@pytest.fixture(scope="module")
def tightened_pdf(request):
    """The report of flight 8 under the tightened requirement, written with its PDF (``pdf8``)."""
    _need_weasyprint()
    from pypdf import PdfReader

    pdf8 = request.getfixturevalue("pdf8")
    reader = PdfReader(str(pdf8["dir"] / "report.pdf"))
    return {"res": pdf8["res"], "worst": pdf8["worst"], "why": pdf8["why"], "reader": reader, "out": pdf8["dir"],
            "pages": [_norm(p.extract_text() or "") for p in reader.pages]}


@pytest.mark.slow
def test_pdf_page1_states_which_segment_is_not_cleared_and_why(tightened_pdf):
    p1 = tightened_pdf["pages"][0]
    assert "NOT CLEARED" in p1
    assert tightened_pdf["worst"] in p1
    assert tightened_pdf["why"] in p1, p1
    ih = input_hash(tightened_pdf["res"])
    assert f"SM-F008-{ih[:12]}" in p1 and ih in p1
    assert "prepared" in p1 and "checked" in p1 and "approved" in p1


@pytest.mark.slow
def test_pdf_is_pdf_a3b_tagged_with_the_results_attached(tightened_pdf):
    reader, res = tightened_pdf["reader"], tightened_pdf["res"]
    xmp = reader.xmp_metadata
    assert xmp is not None
    raw = reader.trailer["/Root"]["/Metadata"].get_object().get_data()
    assert b'pdfaid:part="3"' in raw and b'pdfaid:conformance="B"' in raw
    root = reader.trailer["/Root"]
    assert "/StructTreeRoot" in root and root["/MarkInfo"]["/Marked"]  # tagged
    assert "/OutputIntents" in root
    assert reader.metadata.title.startswith("Flight 8 stability margins")
    files = {name: data[0] for name, data in reader.attachments.items()}
    assert sorted(files) == ["margins.csv", "results.json"]
    assert files == attached_files(res)  # the very bytes the run writes beside the report


def page_fill(page) -> float:
    """How far down its content area a laid-out WeasyPrint page is filled (0: empty, 1: full): the bottom
    of the lowest text or image, the running header and footer aside."""
    from weasyprint.formatting_structure import boxes

    pb = page._page_box
    top, height, bottom = pb.content_box_y(), pb.height, pb.content_box_y()
    for child in pb.children:
        if isinstance(child, boxes.MarginBox):
            continue
        for b in child.descendants():
            if isinstance(b, (boxes.TextBox, boxes.ReplacedBox)):
                bottom = max(bottom, b.position_y + b.margin_height())
    return (bottom - top) / height


@pytest.mark.slow
def test_pdf_has_no_mostly_blank_page(tightened_pdf):
    """Every page is filled at least half-way down, but the first (the verdict and approval page, at least a
    third), the last (whatever is left) and the last page of a section whose successor must start a page of
    its own (every segment does, and the landscape summary): a section ends where its content ends; what this
    catches is space left by a block pushed to the next page inside a section."""
    from weasyprint import HTML

    pages = HTML(filename=str(tightened_pdf["out"] / "report.html")).render().pages
    fill = [page_fill(p) for p in pages]
    assert len(pages) == len(tightened_pdf["pages"])
    assert fill[0] >= 0.33, fill
    ends = {i for i in range(1, len(pages)) if any(a.startswith(("seg-", "summary")) for a in pages[i].anchors)}
    assert len(ends) >= 2  # the segments' anchors are found (else every page would be exempt by mistake)
    assert not [(i, round(f, 2)) for i, f in enumerate(fill[1:-1], 2) if f < 0.5 and i not in ends], \
        [round(f, 2) for f in fill]


def _render(res, aircraft, tmp_path, tag, names=("a", "b")):
    """``write_report`` of ``res`` once per name: ``[{relative path: bytes}, …]``."""
    out = []
    for k in names:
        d = tmp_path / f"{tag}_{k}"
        write_report(res, d, aircraft=aircraft)
        out.append({p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()})
    return out


@pytest.mark.slow
def test_two_renders_give_identical_bytes(results8, aircraft8, tmp_path, monkeypatch):
    _need_weasyprint()
    from pypdf import PdfReader

    res = small(results8, 1, figure_dpi=50)  # one document (the joined parts: the next test)
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    a, b = _render(res, aircraft8, tmp_path, "plain")
    assert sorted(a) == sorted(b) and "report.pdf" in a and "report.html" in a
    assert [k for k in a if a[k] != b[k]] == []
    meta = PdfReader(io.BytesIO(a["report.pdf"])).metadata
    assert "/CreationDate" not in meta  # no clock without SOURCE_DATE_EPOCH
    # with the caller's SOURCE_DATE_EPOCH: the same renders but for the document's dates (fixed_clock sets the
    # variable itself above, so the fonts are alike both ways; the dates come from the variable, not the clock)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    (c,) = _render(res, aircraft8, tmp_path, "sde", ("c",))
    assert PdfReader(io.BytesIO(c["report.pdf"])).metadata["/CreationDate"] == "D:20231114221320Z"
    assert c["report.pdf"] != a["report.pdf"] and sorted(c) == sorted(a)
    assert all(c[k] == a[k] for k in c if k.endswith(".png"))  # the figures hold no date at all


@pytest.mark.slow
def test_joined_parts_identical_on_two_renders(request):
    _need_weasyprint()
    from pypdf import PdfReader

    two = request.getfixturevalue("pdf2")
    res, a, b = two["res"], two["dir"] / "joined_a.pdf", two["dir"] / "joined_b.pdf"
    assert a.read_bytes() == b.read_bytes()
    pages = [_norm(p.extract_text() or "") for p in PdfReader(str(a)).pages]
    # the contents on page 1 give the page of every segment, though it lies in another part
    toc = pages[0][pages[0].index("Contents"):]
    for s in res.segments:
        n = next(i for i, p in enumerate(pages, 1) if f"Segment {s.segment.name} — Mach" in p
                 and re.search(rf"Segment {s.segment.name} — Mach [\d.]+, \d+ ft, gear", p))
        assert re.search(rf"Segment {s.segment.name} — Mach [\d.]+, \d+ ft[. ]*{n}\b", toc), (s.segment.name, n, toc)


def test_bad_source_date_epoch_is_refused(monkeypatch):
    from pipeline.errors import ReportError

    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    with pytest.raises(ReportError, match="SOURCE_DATE_EPOCH"):
        report_pdf.source_date()
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "0")
    assert report_pdf.w3c_date() == "1970-01-01T00:00:00Z"
    monkeypatch.delenv("SOURCE_DATE_EPOCH")
    assert report_pdf.w3c_date() is None and report_pdf.document_date() == report_pdf.FIXED_DATE


def test_fixed_clock_restores_the_environment(monkeypatch):
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    import os

    with report_pdf.fixed_clock():
        assert os.environ["SOURCE_DATE_EPOCH"] == str(int(report_pdf.FIXED_DATE.timestamp()))
        assert report_pdf.source_date() is None  # the module's own setting is no date of the caller's
        with report_pdf.fixed_clock():
            pass
        assert "SOURCE_DATE_EPOCH" in os.environ
    assert "SOURCE_DATE_EPOCH" not in os.environ
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    with report_pdf.fixed_clock():
        assert os.environ["SOURCE_DATE_EPOCH"] == "1700000000" and report_pdf.source_date() is not None
    assert os.environ["SOURCE_DATE_EPOCH"] == "1700000000"

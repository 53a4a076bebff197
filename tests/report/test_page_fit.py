"""Every table and figure fits its page (issue 25): in the PDF at A4 no ink in the right margin and every table's
text on the page of its caption; in a browser at a phone's 390 px no page wider than the screen, a table wider
than its box scrolling in it with its verdict and why first.  On flight 8 as reported (``pdf8``), on flight 8 with
long statuses under a requirement nothing meets (``fit8``) and on a 12-segment flight reported the same way
(``fit12``): the cases that cut tables off before (page 1's why column, Tables 2a/4a's status row, the summary)."""
import pytest

from page_fit import assert_fits, caption_page, missing_cells, page_texts, right_margin_ink, tables_of, tools_missing
from pipeline.live.page import write_live_page
from pipeline.results import fmt

REPORTS = ("pdf8", "fit8", "fit12")
#: tables allowed to go on over the next pages (their rows do not break; the header repeats): page 1's verdicts,
#: the summary tables
SPILL = ("verdicts", "summary")


def _pdf_and_html(request, name: str):
    got = request.getfixturevalue(name)
    if name == "pdf8":
        return got["dir"] / "report.pdf", (got["dir"] / "report.html").read_text(encoding="utf-8")
    return got["pdf"], got["html"]


@pytest.fixture(scope="module")
def poppler():
    why = tools_missing()
    if why:
        pytest.skip(why)


@pytest.mark.slow  # reads the PDFs of pdf8, fit8, fit12 (fit12: a 12-segment flight simulated and reported)
@pytest.mark.parametrize("name", REPORTS)
def test_no_ink_in_the_right_margin(request, poppler, name):
    pdf, _ = _pdf_and_html(request, name)
    assert right_margin_ink(pdf) == {}, f"{name}: pages with ink in their right 10 mm ({{page: dark pixels}})"


@pytest.mark.slow
@pytest.mark.parametrize("name", REPORTS)
def test_every_table_on_the_page_of_its_caption(request, poppler, name):
    """Each cell's text is on the page that holds its table's caption (for page 1's verdicts and the summary, or
    the pages after it up to the next table's caption), within the page less its right margin; the title block
    (no caption) by its first cells."""
    pdf, html = _pdf_and_html(request, name)
    texts = page_texts(pdf)
    tables = [t if t["caption"] else {**t, "caption": " ".join(t["cells"][:2])}  # the title block: by its cells
              for t in tables_of(html)]
    assert len(tables) > 20 and sum("verdicts" in t["class"] for t in tables) == 1
    pages = [caption_page(texts, t["caption"]) for t in tables]
    lost = {}
    for k, t in enumerate(tables):
        spill = 0
        if any(c in t["class"] for c in SPILL) and pages[k] is not None:  # up to the page of the next caption
            spill = next((p for p in pages[k + 1:] if p is not None), len(texts) - 1) - pages[k]
        if miss := missing_cells(texts, t, spill=spill):
            lost[t["caption"][:70]] = miss[:5]
    assert lost == {}, lost


@pytest.mark.slow
def test_the_twelve_segment_flight_reports_every_segment(fit12, poppler):
    res = fit12["res"]
    assert len(res.segments) == 12 and all(s.verdict == "not cleared" for s in res.segments)
    text = "".join(page_texts(fit12["pdf"]))
    for s in res.segments:
        assert f"Segment {s.segment.name} —" in text


# --------------------------------------------------------------------------- a phone's width, in a browser

def _live_rows(res) -> list[dict]:
    """The live page's rows of ``res`` (the watcher's dict per test point, pipeline.live.watch)."""
    rows = []
    for s in res.segments:
        e = s.estimate("flight", "IV")
        rows.append({"segment": s.segment.name, "mach": fmt.number(s.segment.mach, "mach"),
                     "alt_ft": fmt.number(s.segment.alt_ft, "alt_ft"), "gear": "down" if s.segment.gear_down else "up",
                     **{k: fmt.number(getattr(e.margins, k), k) for k in ("gm_db", "gm_lower_db", "pm_deg")},
                     "status": e.status, "verdict": s.verdict, "reason": s.verdict_reason,
                     "next": s.next.advice if s.next is not None else ""})
    return rows


@pytest.mark.slow  # a real browser (headless Chromium over WebDriver) and the reports of pdf8 and fit12
def test_reports_and_live_page_fit_a_phone(pdf8, fit12, browser, tmp_path):
    for page in (pdf8["dir"] / "report.html", fit12["dir"] / "report.html"):
        assert_fits(browser, page)
    live = write_live_page(tmp_path, flight=12, aircraft="lca-like", rows=_live_rows(fit12["res"]), latest=None,
                           ended=True)
    assert_fits(browser, live)
    assert_fits(browser, live, 1366)

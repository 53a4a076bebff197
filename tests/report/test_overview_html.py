"""The campaign overview page (pipeline.report.overview): one self-contained index.html (the verdict
first, what is new, the failures, every test point with the numbers of campaign.csv, the figures
embedded) and the same HTML as index.pdf, its links to the flight reports relative."""
import csv
import re
import zlib

import pytest
from page_text import visible_parts

from pipeline.results.overview import FlightState, build_overview
from campaign_cases import store_verdict
from pipeline.errors import ReportError
from pipeline.estimate.clearance.verdict import HEADLINE_METHOD
from pipeline.report import overview as report_overview
from pipeline.report import pdf as report_pdf
from pipeline.report.fig_campaign import fig_campaign_envelope, fig_identified_vs_condition, fig_margins_vs_condition
from pipeline.report.overview import figures, render_overview, write_overview
from pipeline.report.render import png_bytes
from pipeline.results.table import CSV_COLUMNS
from pipeline.settings import Settings

REQ = Settings().requirement
#: a relative link to a flight's report (the only kind of link the page may have, besides its own anchors)
REPORT_LINK = re.compile(r"^flight_\d{3}/report\.html(#seg-[\w\-.~%]+)?$")


def _text(h: str) -> str:
    return re.sub(r"\s+", " ", " ".join(visible_parts(h)))


#: flight-data / replay Method III and linear margins of the hand-made test points (as margins.csv prints them)
WHY_NOT = ("lower gain margin -3.90 dB, the requirement is ≤ -6.00 dB; "
           "the Nichols curve enters the exclusion zone (closest approach 0.652 < 1)")
POINTS = {  # (flight, segment): (mach, alt_ft, gear_down, flight III, replay III, linear, verdict, reason)
    (6, "F6_seg1"): ("0.546", "12000", "false", ("10.06", "-8.79", "64.40"), ("9.88", "-9.52", "64.99"),
                     ("9.93", "-9.54", "64.61"), "cleared", "upper gain margin 10.06 dB ≥ 6.00 dB, "
                                                           "lower gain margin -8.79 dB ≤ -6.00 dB, "
                                                           "phase margin 64.40° ≥ 45.00°, outside the exclusion zone"),
    (6, "F6_seg2"): ("0.521", "27000", "false", ("15.95", "-3.90", "66.27"), ("16.06", "-3.15", "62.95"),
                     ("16.17", "-3.06", "62.63"), "not cleared", WHY_NOT),
    (8, "F8_seg1"): ("0.373", "6000", "true", ("13.44", "-7.23", "55.76"), ("12.29", "-7.97", "57.10"),
                     ("12.23", "-7.88", "56.71"), "cleared", "upper gain margin 13.44 dB ≥ 6.00 dB, "
                                                           "lower gain margin -7.23 dB ≤ -6.00 dB, "
                                                           "phase margin 55.76° ≥ 45.00°, outside the exclusion zone"),
}


def _rows():
    """campaign.csv rows of :data:`POINTS`: per segment flight and replay, Methods I, II (noisy) and III."""
    out = []
    for (n, seg), (mach, alt, gear, fl, rp, lin, verdict, why) in POINTS.items():
        for source, (gm, gml, pm) in (("flight", fl), ("replay", rp)):
            for method in ("I", "II", "III", "IV"):
                r = dict.fromkeys(["flight"] + CSV_COLUMNS, "")
                r.update(flight=str(n), segment=seg, mach=mach, alt_ft=alt, gear_down=gear, source=source,
                         method=method, linear_gm_db=lin[0], linear_gm_lower_db=lin[1], linear_pm_deg=lin[2])
                if method in ("III", "IV"):
                    r.update(disk_gm_db="7.51", disk_pm_deg="40.12", delay_margin_ms="95.3",
                             linear_delay_margin_ms="97.0")
                    r.update(gm_db=gm, gm_lower_db=gml, pm_deg=pm, status="ok",
                             verdict=verdict if source == "flight" else "cleared", verdict_reason=why)
                else:
                    r.update(gm_db="2.71", gm_lower_db="-2.05", pm_deg="15.30", status="noisy: 9 gain crossings",
                             verdict="not cleared", verdict_reason="no usable margin: noisy: 9 gain crossings")
                out.append(r)
    return out


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """OUT with campaign.csv of :data:`POINTS`; flight 12 failed (with a message to escape)."""
    out = tmp_path_factory.mktemp("overview")
    rows = _rows()
    with open(out / "campaign.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=["flight"] + CSV_COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    states = [FlightState(6, "flight_006.parquet", "changed", "ok", None, None,
                          "flight   6: 2 segments, 12 margin rows, 0 failed, 7.0 s", "flight_006/report.html"),
              FlightState(8, "flight_008.parquet", "unchanged", "ok", None, None,
                          "flight   8: 1 segments, 6 margin rows, 0 failed, 3.0 s", "flight_008/report.html"),
              FlightState(12, "flight_012.parquet", "added", "failed", "read", "flight log",
                          "flight  12: FAILED at read: flight_012.parquet: channel <script>q</script> missing", None)]
    store_verdict(out, states)
    return {"out": out, "overview": build_overview(out, states, requirement=REQ), "rows": rows}


@pytest.fixture(scope="module")
def page(campaign):
    """index.html of the campaign (no PDF)."""
    paths = write_overview(campaign["out"], campaign["overview"], pdf=False, dpi=60)
    assert paths == [campaign["out"] / "index.html"]
    return paths[0].read_text(encoding="utf-8")


def test_self_contained_only_relative_links_to_flight_reports(page):
    assert "http:" not in page and "https:" not in page and "file:" not in page
    links = re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", page, flags=re.I)
    assert links
    for attr in links:
        assert attr.startswith("data:image/png;base64,") or attr.startswith("#") or REPORT_LINK.match(attr), attr
    assert "<link" not in page and "@import" not in page and "@font-face" not in page
    assert re.findall(r"url\(", page) == []
    assert page.count('src="data:image/png;base64,') == 3 and "figure not drawn" not in page


def test_verdict_first_then_new_failures_table_figures(page, campaign):
    o = campaign["overview"]
    text = _text(page)
    assert o.headline == "NOT CLEARED: 1 flight failed (its test points unknown); 1 of 3 test points not cleared"
    order = [text.index(s) for s in (o.headline, "What is new in this run", "Failures", "Every test point",
                                     "Test points in the flight envelope", "Margins against the flight condition")]
    assert order == sorted(order)
    assert text.index(o.headline) < text.index("F6_seg1")  # nothing of the test points before the verdict
    assert "added (no previous outputs): flight 12" in text
    assert "recomputed (an input or the software changed): flight 6" in text
    assert "up to date, not run: flight 8" in text


def test_failed_flight_in_words_escaped(page):
    text = _text(page)
    assert ("Flight 12 (flight_012.parquet) failed at stage read (flight log): flight_012.parquet: channel "
            "<script>q</script> missing") in text
    assert "<script>" not in page and "&lt;script&gt;q&lt;/script&gt;" in page


def test_every_test_point_with_the_numbers_of_campaign_csv(page, campaign):
    text = _text(page)
    head = [r for r in campaign["rows"] if r["source"] == "flight" and r["method"] == HEADLINE_METHOD]
    replay = {r["segment"]: r for r in campaign["rows"] if r["source"] == "replay" and r["method"] == HEADLINE_METHOD}
    assert len(head) == len(campaign["overview"].points) == 3
    for r in head:
        rp = replay[r["segment"]]
        # the verdict and why first (on a phone the table scrolls in its box: they stay in view), then the numbers
        seq = " ".join([r["flight"], r["segment"], r["verdict"], r["verdict_reason"], r["mach"], r["alt_ft"]])
        assert seq in text, seq
        nums = " ".join([r["gm_db"], r["gm_lower_db"], r["pm_deg"], rp["gm_db"], rp["gm_lower_db"], rp["pm_deg"],
                         r["linear_gm_db"], r["linear_gm_lower_db"], r["linear_pm_deg"], r["disk_gm_db"],
                         r["disk_pm_deg"], r["delay_margin_ms"], r["linear_delay_margin_ms"]])
        assert nums in text, (r["segment"], nums)
        link = f'flight_{int(r["flight"]):03d}/report.html#seg-{r["segment"]}'
        assert f'<a href="{link}">{r["segment"]}</a>' in page
    (p,) = campaign["overview"].not_cleared
    assert f"F6_seg2 (flight 6, Mach 0.521, 27000 ft): not cleared — {WHY_NOT}" in text


def test_figures_reproducible_and_drawn_without_points():
    from pipeline.results.overview import RowMargins, PointRow

    pts = [PointRow(flight=1, segment=f"F1_seg{i}", mach=0.3 + 0.1 * i, alt_ft=5000.0 * i, q_kpa=5.0 + i,
                    gear_down=i == 0, flight_head=RowMargins(8.0 + i, -7.0 - i, 50.0 + i) if i != 2 else None,
                    replay_head=None, linear=RowMargins(8.5 + i, -7.5, 52.0), verdict="cleared" if i % 2 else
                    "not cleared", verdict_reason="", normalised=None if i == 2 else 1.0 + 0.1 * i, link=None)
           for i in range(4)]
    a = png_bytes(fig_campaign_envelope(pts), 50)
    assert a == png_bytes(fig_campaign_envelope(pts), 50) and a[:8] == b"\x89PNG\r\n\x1a\n"
    m = png_bytes(fig_margins_vs_condition(pts, REQ), 50)
    assert m == png_bytes(fig_margins_vs_condition(pts, REQ), 50)
    for fig in (fig_campaign_envelope([]), fig_margins_vs_condition([], REQ), fig_identified_vs_condition([])):
        assert png_bytes(fig, 40)[:4] == b"\x89PNG"
    # the identified model's figure (issue 23): same bytes twice, one triangle series where a point is off table
    from dataclasses import replace
    ident = [replace(p, identified={"K_q": (1.0 + 0.1 * i, 0.95 + 0.1 * i, 1.05 + 0.1 * i, 0.2)}, off_table=i == 3)
             for i, p in enumerate(pts)]
    i1 = png_bytes(fig_identified_vs_condition(ident), 50)
    assert i1 == png_bytes(fig_identified_vs_condition(ident), 50)
    labels = fig_identified_vs_condition(ident).legends[0].get_texts()
    assert any("off table" in t.get_text() for t in labels) and any("scatter (±20 %)" in t.get_text() for t in labels)


def test_figures_missing_are_noted(campaign):
    h = render_overview(campaign["overview"], figs={})
    assert h.count("figure not drawn") == 3


def test_every_file_through_the_atomic_writer(campaign, tmp_path, monkeypatch):
    written = []
    real = report_overview.atomic_write
    monkeypatch.setattr(report_overview, "atomic_write", lambda p, d: written.append(p) or real(p, d))
    monkeypatch.setattr(report_overview, "figures", lambda o, dpi: {})
    monkeypatch.setattr(report_pdf, "weasyprint_available", lambda: (True, ""))
    monkeypatch.setattr(report_pdf, "write_pdf", lambda html, path, base_url=None: open(path, "wb").write(b"%PDF-"))
    paths = write_overview(tmp_path, campaign["overview"])
    assert paths == written == [tmp_path / "index.html", tmp_path / "index.pdf"]
    assert sorted(p for p in tmp_path.iterdir()) == sorted(paths)


def test_missing_pango_is_the_flight_reports_error_after_the_html(campaign, tmp_path, monkeypatch):
    monkeypatch.setattr(report_pdf, "weasyprint_available", lambda: (False, "cannot load library 'libpango-1.0-0'"))
    monkeypatch.setattr(report_overview, "figures", lambda o, dpi: {})
    with pytest.raises(ReportError) as exc:
        write_overview(tmp_path, campaign["overview"])
    msg = str(exc.value)
    assert msg.startswith(f"{tmp_path / 'index.html'}: written, but no PDF: WeasyPrint cannot load")
    assert "install Pango (Debian: apt-get install libpango-1.0-0 libpangoft2-1.0-0) and run again" in msg
    assert (tmp_path / "index.html").is_file() and not (tmp_path / "index.pdf").exists()


def _pdf_uris(data: bytes) -> list[bytes]:
    uris = re.findall(rb"/URI \(([^)]*)\)", data)
    for m in re.finditer(rb"stream\r?\n(.*?)endstream", data, re.S):
        try:
            uris += re.findall(rb"/URI \(([^)]*)\)", zlib.decompress(m.group(1)))
        except zlib.error:
            continue
    return uris


@pytest.mark.slow
def test_pdf_written_with_relative_links(campaign, tmp_path):
    ok, why = report_pdf.weasyprint_available()
    if not ok:
        pytest.skip(f"WeasyPrint cannot load: {why}")
    o = campaign["overview"]
    paths = write_overview(tmp_path, o, dpi=60)
    assert paths == [tmp_path / "index.html", tmp_path / "index.pdf"]
    data = paths[1].read_bytes()
    assert data[:5] == b"%PDF-"
    uris = _pdf_uris(data)
    assert b"flight_006/report.html#seg-F6_seg2" in uris  # relative: they work when OUT is moved
    assert not any(u.startswith(b"file:") for u in uris)


def test_figures_are_data_uris(campaign):
    figs = figures(campaign["overview"], dpi=40)
    assert set(figs) == {"envelope", "margins", "identified"}
    assert all(v.startswith("data:image/png;base64,") for v in figs.values())


@pytest.mark.slow  # a real browser (headless Chromium over WebDriver)
def test_in_a_browser_offline_without_console_errors(page, campaign, browser):
    """The page as a person opens it: loaded from disk with the network off, the verdict first, every
    test point's row, its three figures decoded, the contents' links inside the page, no console error."""
    o = campaign["overview"]
    browser.open(campaign["out"] / "index.html", offline=True)
    assert browser.text("#verdict h2") == [o.headline]
    rows = browser.driver.execute_script(
        "return Array.from(document.querySelectorAll('table.points tr.point')).map("
        "r => [r.cells[1].textContent.trim(), r.cells[2].textContent.trim()]);")  # the verdict beside the segment
    assert rows == [[p.segment, p.verdict] for p in o.points] and len(rows) == 3
    assert browser.images_loaded() == [True, True, True]
    toc = browser.driver.execute_script(
        "return Array.from(document.querySelectorAll('#contents a')).map(a => a.getAttribute('href'));")
    assert toc and all(h.startswith("#") and browser.driver.execute_script(
        "return document.getElementById(arguments[0]) !== null;", h[1:]) for h in toc)
    assert browser.console_errors() == []


@pytest.mark.slow  # a real browser (headless Chromium over WebDriver)
def test_fits_a_phone_and_a_laptop(page, campaign, browser):
    """At 390 px nothing is wider than the screen: the test-point tables scroll in their box, the verdict and why
    first (issue 25: the table was 1142 px in a 377 px box, the verdict its last column)."""
    from page_fit import assert_fits

    for width in (390, 1366):
        assert_fits(browser, campaign["out"] / "index.html", width)

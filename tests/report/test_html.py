"""The flight report (pipeline.report.html): one self-contained HTML file and the same HTML as PDF,
read from the typed results; every number of margins.csv verbatim in both, autoescaped, figures
beside it, the input files with their hashes, statuses from the issue codes."""
import csv
import re

import pytest

from pipeline.errors import ReportError
from pipeline.estimate.status import Issue, Status
from pipeline.report import html as report_html
from pipeline.report import pdf as report_pdf
from pipeline.report import render
from pipeline.report.html import render_html, write_report
from pipeline.report.view import status_words
from pipeline.results import fmt
from pipeline.results.build import failed_estimate, flight_verdict_of
from pipeline.results.schema import (FileRef, FlightResults, LinearModel, MarginSet, Provenance, SegmentInfo,
                                    SegmentResult)
from pipeline.results.table import CSV_COLUMNS, rows
from pipeline.settings import Settings
from report_cases import REASON, with_segments, without_method_iii
from page_text import visible_parts
from pdf_pages import image_ids

NUMBER_COLUMNS = ("gm_db", "pm_deg", "linear_gm_db", "linear_pm_deg")
METHOD_COLUMNS = ("gm_db", "wpc_hz", "gm_lower_db", "pm_deg", "wgc_hz")


def _norm(s: str) -> str:
    return re.sub(r"\s+", " ", s.replace("\u2212", "-").replace("\u00a0", " "))


def _html_text(h: str) -> str:
    return _norm(" ".join(visible_parts(h)))


def _has_number(text: str, s: str) -> bool:
    return re.search(r"(?<![\d.])" + re.escape(s) + r"(?![\d])", text) is not None


def _with_settings(results, **report):
    s = results.settings
    return results.model_copy(update={"settings": s.model_copy(update={"report": s.report.model_copy(update=report)})})


def _csv_rows(run8) -> list[dict]:
    with open(run8.out_dir / "margins.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def html_run(results8, aircraft8, run8, tmp_path_factory):
    """The report of flight 8 written without its PDF (``[report] pdf = false``)."""
    out = tmp_path_factory.mktemp("report8")
    timings = {}
    paths = write_report(_with_settings(results8, pdf=False), out, aircraft=aircraft8, timings=timings)
    return {"dir": out, "paths": paths, "timings": timings, "rows": _csv_rows(run8),
            "html": (out / "report.html").read_text(encoding="utf-8")}


@pytest.fixture(scope="module")
def pdf_run(pdf8):
    """The report of flight 8 with its PDF (``pdf8``), and the PDF's text page by page."""
    from pypdf import PdfReader

    reader = PdfReader(str(pdf8["dir"] / "report.pdf"))
    pages = [_norm(p.extract_text() or "") for p in reader.pages]
    return {**pdf8, "pages": pages, "n_images": len(image_ids(reader))}


def test_files_written_without_pdf(html_run, results8):
    d, paths = html_run["dir"], html_run["paths"]
    assert paths[0] == d / "report.html" and d / "report.pdf" not in paths and not (d / "report.pdf").exists()
    figs = sorted((d / "figures").glob("*.png"))
    assert len(figs) == 1 + 6 * 5  # envelope + six per segment
    assert sorted(paths[1:]) == figs
    assert [p.stem for p in paths[1:]] == render.figure_names(results8)
    for p in figs:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(html_run["timings"]) == {"figures", "html", "pdf"} and html_run["timings"]["pdf"] == 0.0
    assert html_run["timings"]["figures"] > 0 and html_run["timings"]["html"] > 0
    assert not list(d.rglob(".*")), "temporary files left"


@pytest.mark.slow
def test_files_written_with_pdf(pdf_run):
    d, paths = pdf_run["dir"], pdf_run["paths"]
    assert paths[:2] == [d / "report.html", d / "report.pdf"]
    assert (d / "report.pdf").read_bytes()[:5] == b"%PDF-"
    assert len(paths) == 2 + 31 and all(p.exists() for p in paths)
    assert pdf_run["timings"]["pdf"] > 0
    assert pdf_run["pages"] and len(pdf_run["pages"]) > 5
    assert pdf_run["n_images"] == 31  # every figure, read from its file
    assert not list(d.rglob(".*")), "temporary files left"


def test_method_iii_numbers_verbatim_in_html(html_run):
    text = _html_text(html_run["html"])
    rows_iii = [r for r in html_run["rows"] if r["method"] == "III"]
    assert {r["source"] for r in rows_iii} == {"flight", "replay"} and len(rows_iii) == 10
    missing = []
    for r in rows_iii:
        for c in NUMBER_COLUMNS:
            s = r[c]
            assert s and s != "NaN", (r["segment"], r["source"], c)
            if not _has_number(text, s):
                missing.append((r["segment"], r["source"], c, s))
    assert not missing


@pytest.mark.slow
def test_method_iii_numbers_verbatim_in_pdf(html_run, pdf_run):
    pdf = " ".join(pdf_run["pages"])
    missing = [(r["segment"], r["source"], c, r[c]) for r in html_run["rows"] if r["method"] == "III"
               for c in NUMBER_COLUMNS if not _has_number(pdf, r[c])]
    assert not missing


def test_every_margins_csv_row_in_the_methods_tables(html_run, results8):
    """Each row of margins.csv is a row of its segment's methods table, numbers in CSV order."""
    text = _html_text(html_run["html"])
    assert [r for r in html_run["rows"]] and list(html_run["rows"][0]) == CSV_COLUMNS
    assert len(html_run["rows"]) == len(rows(results8)) == 5 * 2 * 4
    for r in html_run["rows"]:
        seq = f"{r['source']} {r['method']} " + " ".join(r[c] for c in METHOD_COLUMNS)
        assert seq in text, (r["segment"], r["source"], r["method"])


def test_summary_rows_as_in_csv(html_run):
    """Each segment is one row of Table 3 / 5: its condition, then the upper gain margin of Method IV (the verdict's),
    of Method III beside it and of the linear model, numbers as margins.csv prints them; its status first."""
    text = _html_text(html_run["html"])
    summary = text[text.index("Table 5."):]
    by = {(r["segment"], r["source"], r["method"]): r for r in html_run["rows"]}
    for (seg, source, method), r in by.items():
        if method == "IV":
            iii = by[(seg, source, "III")]
            seq = " ".join([r["mach"], r["alt_ft"], "down" if r["gear_down"] == "true" else "up",
                            r["gm_db"], iii["gm_db"], r["linear_gm_db"]])
            assert seq in summary, (seg, source)
            assert summary.index(seg) < summary.index(seq)


def test_html_self_contained(html_run):
    h = html_run["html"]
    assert "http:" not in h and "https:" not in h and "file:" not in h
    for attr in re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", h, flags=re.I):
        assert attr.startswith("data:") or attr.startswith("#"), attr
    assert "<link" not in h and "@import" not in h and "@font-face" not in h
    assert re.findall(r"url\(", h) == []
    assert h.count('src="data:image/png;base64,') == 31
    assert "figure not drawn" not in h


def test_every_segment_has_an_anchor_for_the_campaign_overview(html_run, results8):
    h = html_run["html"]
    for s in results8.segments:
        assert h.count(f'id="seg-{s.segment.name}"') == 1


def test_title_block_and_content(html_run, results8):
    text = _html_text(html_run["html"])
    prov = results8.provenance
    assert f"input SHA-256 {prov.input.sha256}" in text
    assert prov.aircraft_file.sha256 in text and prov.aircraft_file.path in text
    assert "settings built-in defaults" in text and "segment overrides none" in text
    assert "date of the log not recorded" in text
    assert f"{prov.software} {prov.version}, commit {prov.commit}" in text
    for want in ("Table 1", "Fig. 1", "Fig. A1", "Figs. 4, 5", "Figs. 6, 7", "Fig. 8", "Fig. 9", "Fig. 10",
                 "Table 2", "Table 3", "Table 4", "Table 5", "exclusion zone", "-gm_db", "PASS"):
        assert want in text, want
    # the headline first: in each segment Method IV's table and Nichols chart on flight data (Fig. 10, Table 4a),
    # Method III's beside them, the replay, then the diagnostics (quality, Methods I/II, spectra, responses); last,
    # the summary
    order = [text.index(w) for w in ("Table 1.", "Fig. 10.", "Table 4a.", "Table 4.", "Fig. 9.", "Table 2a.",
                                     "Diagnostics", "Fig. A1.", "Figs. 4, 5.", "Figs. 6, 7.", "Fig. 8.", "Table 5.",
                                     "Table 3.")]
    assert order == sorted(order)
    for seg in results8.segments:
        assert seg.segment.name in text
    assert "-35.00 / -20.00 dB cut-off lines" in text  # the cut-offs used, from the settings


def test_files_used_from_the_provenance(results8, aircraft8):
    prov = results8.provenance.model_copy(update={
        "settings_file": FileRef(path="/cfg/methods<x>.toml", sha256="a" * 64),
        "overrides_file": FileRef(path="/cfg/flight_008.toml", sha256="b" * 64)})
    text = _html_text(render_html(results8.model_copy(update={"provenance": prov}), aircraft=aircraft8))
    assert f"settings /cfg/methods<x>.toml {'a' * 64}" in text
    assert f"segment overrides /cfg/flight_008.toml {'b' * 64}" in text


@pytest.mark.slow
def test_pdf_header_and_page_numbers(pdf_run):
    pages = pdf_run["pages"]
    n = len(pages)
    for i, p in enumerate(pages, 1):
        assert f"page {i} of {n}" in p
        assert "Flight 8" in p and "lca-like" in p


def _small_results(flag: str) -> FlightResults:
    seg = SegmentInfo(name="S<1>", start_s=10.0, end_s=17.0, win_start_s=7.0, win_end_s=26.0, pulse_s=1.0,
                      amplitude=0.5, mach=0.5, alt_ft=10000.0, gear_down=False, origin="detected", sign=1, pulses=[],
                      stick_trim=0.0, flags=[flag])
    none = dict(wpc_hz=None, gm_lower_db=None, wpc_lower_hz=None, wgc_hz=None)
    lin = LinearModel(params={}, margins=MarginSet(gm_db=9.35, pm_deg=64.89, **none))
    issue = Issue(Status.BAD_DATA, "<i>x</i>")
    ests = [failed_estimate(s, m, issue) for s in ("flight", "replay") for m in ("I", "II", "III")]
    prov = Provenance(version="0.1.0", commit="abc1234", input=FileRef(path="f<1>.parquet", sha256="abc"),
                      aircraft_file=FileRef(path="a.toml", sha256="def"))
    return FlightResults(flight=99, aircraft="test<craft>", sample_rate_hz=80.0, provenance=prov, settings=Settings(),
                         warnings=["<b>warn</b>"],
                         segments=(segs := [SegmentResult(segment=seg, failed="bad data: <img src=x onerror=alert(1)>",
                                                          linear=lin, estimates=ests)]),
                         verdict=flight_verdict_of(segs))


def test_autoescape():
    h = render_html(_small_results("<script>alert('x')</script>"), aircraft=None, figures={})
    assert "<script>" not in h and "&lt;script&gt;" in h
    assert "<img src=x" not in h and "<i>x</i>" not in h and "<b>warn</b>" not in h
    assert "test&lt;craft&gt;" in h and "S&lt;1&gt;" in h and "f&lt;1&gt;.parquet" in h
    assert "figure not drawn" in h  # figures missing: said, not crashed
    text = _html_text(h)
    assert "9.35" in text and "64.89" in text and "NaN" in text
    assert "bad data: <i>x</i>" in text


def test_method_iii_missing_reason_in_report(results8, aircraft8):
    res = with_segments(results8, [without_method_iii(results8.segments[0])] + list(results8.segments[1:]))
    text = _html_text(render_html(res, aircraft=aircraft8, figures={}))
    assert text.count(REASON) >= 5  # both margin tables, both summary tables, the methods table
    assert "not checked" in text


def test_margin_flags_and_closed_loop_stability(results8, aircraft8):
    seg = results8.segments[0]
    e = seg.estimate("flight", "III")
    flag = "extrapolated: gm_db at 5.210 Hz outside 0.100-5.000 Hz"
    e2 = e.model_copy(update={"margins": e.margins.model_copy(update={"gm_flag": flag, "pm_flag": "",
                                                                       "closed_loop_stable": False})})
    lin = seg.linear.model_copy(update={"margins": seg.linear.margins.model_copy(update={"closed_loop_stable": True})})
    seg2 = seg.model_copy(update={"estimates": [e2 if x is e else x for x in seg.estimates], "linear": lin})
    text = _html_text(render_html(with_segments(results8, [seg2]), aircraft=aircraft8))
    assert text.count(f"gm_db: {flag}") >= 3  # Table 4, the methods table, Table 5
    assert "pm_deg: " not in text
    table4 = text[text.index("Table 4. Gain"):]
    assert table4.index("nominal closed loop unstable stable") < table4.index("requirement:")
    # stability not determined anywhere: no such row
    none = [x.model_copy(update={"margins": x.margins.model_copy(update={"closed_loop_stable": None})})
            for x in seg.estimates]
    lin0 = seg.linear.model_copy(update={"margins": seg.linear.margins.model_copy(update={"closed_loop_stable": None})})
    text = _html_text(render_html(with_segments(results8, [seg.model_copy(update={"estimates": none,
                                                                                    "linear": lin0})]),
                                  aircraft=aircraft8))
    assert "nominal closed loop" not in text


def test_status_words_from_the_issue_codes(results8):
    e = results8.segments[0].estimate("flight", "III")
    ok = e.model_copy(update={"status": "ok", "issues": []})
    assert status_words(ok) == "ok: margins of the fitted short-period model"
    assert status_words(ok.model_copy(update={"method": "I"})) == "ok: one crossing of each kind"
    # the codes decide, not the words (which are only ever shown)
    noisy = e.model_copy(update={"status": "no phase crossover: x; noisy: 3 gain and 5 phase crossings",
                                 "issues": [Issue(Status.NO_PHASE_CROSSOVER, "x"), Issue(Status.NOISY, "y")]})
    assert status_words(noisy).startswith(noisy.status) and "indicative only" in status_words(noisy)
    words_only = e.model_copy(update={"status": "noisy: looks noisy", "issues": [Issue(Status.BAD_DATA, "z")]})
    assert status_words(words_only) == "noisy: looks noisy"
    on_bound = e.model_copy(update={"status": "on bound: z_h2", "issues": [Issue(Status.ON_BOUND, "z_h2")]})
    assert status_words(on_bound) == "on bound: z_h2"
    assert status_words(None) == "not run"
    assert fmt.number(None, "gm_db") == "NaN"


def test_missing_pango_is_a_report_error_after_the_html(results8, aircraft8, tmp_path, monkeypatch):
    monkeypatch.setattr(report_pdf, "weasyprint_available", lambda: (False, "cannot load library 'libpango-1.0-0'"))
    monkeypatch.setattr(report_html, "render_all", lambda results, out_dir: {})
    with pytest.raises(ReportError) as exc:
        write_report(results8, tmp_path, aircraft=aircraft8)
    msg = str(exc.value)
    assert msg.startswith(f"{tmp_path / 'report.html'}: written, but no PDF: WeasyPrint cannot load")
    assert "install Pango (Debian: apt-get install libpango-1.0-0 libpangoft2-1.0-0) and run again" in msg
    assert (tmp_path / "report.html").is_file() and not (tmp_path / "report.pdf").exists()


def test_every_file_through_the_atomic_writer(results8, aircraft8, tmp_path, monkeypatch):
    written = []

    def spy(real):
        def write(path, data):
            written.append(path)
            return real(path, data)
        return write

    monkeypatch.setattr(report_html, "atomic_write", spy(report_html.atomic_write))
    monkeypatch.setattr(render, "atomic_write", spy(render.atomic_write))
    res = _with_settings(with_segments(results8, results8.segments[:1]), pdf=False, figure_dpi=50)
    paths = write_report(res, tmp_path, aircraft=aircraft8)
    assert sorted(written) == sorted(paths) and len(paths) == 1 + 1 + 6
    assert sorted(p for p in tmp_path.rglob("*") if p.is_file()) == sorted(paths)


def test_templates_are_package_data(results8, tmp_path, monkeypatch):
    """The templates and the stylesheet come from the package (importlib.resources), not the
    current directory: the report renders from anywhere."""
    from pipeline.resources import templates_dir

    monkeypatch.chdir(tmp_path)
    h = render_html(with_segments(results8, results8.segments[:1]), aircraft=None)
    from pipeline.report.env import template_env

    assert template_env().loader.searchpath == [str(templates_dir())]
    css = (templates_dir() / "report.css").read_text(encoding="utf-8")
    assert css.strip() in h and "Table 5." in h


def test_coherence_and_random_errors_of_the_measured_responses(html_run, results8, results8_json):
    """Each source of each segment: the coherence of G, H_q and H_nz in [0, 1] with Bendat-Piersol errors
    (larger where the coherence is lower), kept in results.json and tabled in the report."""
    import numpy as np

    for seg, seg_json in zip(results8.segments, results8_json.segments):
        for sd, sdj in zip(seg.sources, seg_json.sources):
            assert [c.response for c in sd.spectra.coherence] == ["G", "H_q", "H_nz"]
            for c, cj in zip(sd.spectra.coherence, sdj.spectra.coherence):
                g = np.asarray(c.coherence, dtype=float)
                assert len(g) == len(sd.spectra.f_hz) and np.all((g[np.isfinite(g)] >= 0) & (g[np.isfinite(g)] <= 1))
                e = np.asarray(c.phase_error_deg, dtype=float)
                ok = np.isfinite(g) & np.isfinite(e) & (g > 0.05) & (g < 0.999)
                # Bendat & Piersol: the error falls as the coherence rises
                assert np.corrcoef(g[ok], e[ok])[0, 1] < -0.5
                np.testing.assert_allclose(cj.coherence, c.coherence, rtol=1e-9, equal_nan=True)
    text = _html_text(html_run["html"])
    assert text.count("Coherence and random error of the measured responses") == len(results8.segments)
    assert "P2 → Nz (Method II)" in text


def test_the_identified_model_in_results_json_and_the_report(html_run, results8, results8_json):
    """Issue 23: per test point, Method IV's identified model (each parameter, its interval, its ratio to the
    table) and the prior-data conflict test, kept in results.json and tabled in the report (Table 4b)."""
    n = 0
    for seg, seg_json in zip(results8.segments, results8_json.segments):
        e = seg.estimate("flight", "IV")
        if e is None or e.fit is None:
            continue
        n += 1
        ident = e.fit.identified
        assert [i.name for i in ident] == list(e.fit.x)  # the fit's own parameters, in its order
        for i in ident:
            assert i.value == pytest.approx(e.fit.x[i.name]) and i.table == pytest.approx(e.fit.x0[i.name])
            assert i.ratio == pytest.approx(i.value / i.table, rel=1e-6)
            assert i.ratio_lo <= i.ratio <= i.ratio_hi
            assert i.table_sd > 0 and not i.released
        c = e.fit.conflict
        assert c is not None and 0.0 <= c.p <= 1.0 and c.dof >= 1 and c.released == []
        assert seg_json.estimate("flight", "IV").fit.identified == ident  # written and read back
    assert n == len(results8.segments)
    text = _html_text(html_run["html"])
    assert text.count("Table 4b. Identified model, Method IV, flight data") == n
    assert "Prior–data conflict test: the data agree with the design table's scatter" in text


def test_an_inconclusive_point_shows_what_to_fly_next(results8, aircraft8):
    """The advice stored in results.json (SegmentResult.next) on page 1 under the point, and at the top of its
    section with the expected half-widths now and after 1, 2, 3 more, as stored (the report computes nothing)."""
    from pipeline.plan.advice import next_manoeuvre
    from pipeline.results.build import with_verdicts

    seg = results8.segments[0]
    pm = seg.estimate("flight", "IV").margins.pm_deg
    s = Settings()
    s = s.model_copy(update={"requirement": s.requirement.model_copy(update={"pm_deg_min": pm - 0.3})})
    seg = with_verdicts(seg, s.requirement)
    seg = seg.model_copy(update={"next": next_manoeuvre(aircraft8, seg, s)})
    html = render_html(with_segments(results8, [seg] + list(results8.segments[1:])), aircraft=aircraft8, figures={})
    text = _html_text(html)
    advice = seg.next.advice
    assert text.count(advice) == 2 and "Next: " + advice in text
    assert f'id="next-{seg.segment.name}"' in html and "what to fly next:" in text
    for h in seg.next.pm_deg_half:
        assert fmt.number(h, "pm_deg") in text
    assert text.count("what to fly next:") == 1  # only the inconclusive point

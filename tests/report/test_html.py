"""The flight report (pipeline.report): one self-contained HTML file and the same HTML as PDF,
every Method III number of margins.csv verbatim in both, autoescaped, figures beside it."""
import copy
import csv
import html.parser
import json
import math
import re
from pathlib import Path

import pytest

from pipeline.results import fmt
from pipeline.report.html import render_html, status_words
from pipeline.run import RunConfig, run_flight

ROOT = Path(__file__).resolve().parents[2]
NUMBER_COLUMNS = ("gm_db", "pm_deg", "linear_gm_db", "linear_pm_deg")


class _Text(html.parser.HTMLParser):
    """The visible text of an HTML page (no tags, no <style>)."""

    def __init__(self):
        super().__init__()
        self.parts, self._skip = [], 0

    def handle_starttag(self, tag, attrs):
        self._skip += tag in ("style", "script")

    def handle_endtag(self, tag):
        self._skip -= tag in ("style", "script")

    def handle_data(self, data):
        if not self._skip:
            self.parts.append(data)


def _norm(s: str) -> str:
    return re.sub(r"\s+", " ", s.replace("\u2212", "-").replace("\u00a0", " "))


def _html_text(h: str) -> str:
    p = _Text()
    p.feed(h)
    return _norm(" ".join(p.parts))


def _has_number(text: str, s: str) -> bool:
    return re.search(r"(?<![\d.])" + re.escape(s) + r"(?![\d])", text) is not None


@pytest.fixture(scope="module")
def run8(tmp_path_factory):
    data = ROOT / "data"
    if not (data / "flight_008.parquet").exists():
        from pipeline.sim import write_campaign

        data = tmp_path_factory.mktemp("data8")
        write_campaign(data, seed=0, campaign_path=ROOT / "configs" / "campaign" / "default.toml",
                       aircraft_dir=ROOT / "configs" / "aircraft", flights=[8])
    out = tmp_path_factory.mktemp("reports")
    o = run_flight(8, data_dir=data, out_dir=out, aircraft_dir=ROOT / "configs" / "aircraft",
                   config=RunConfig(overrides_dir=ROOT / "configs" / "segments"), report=True)
    d = out / "flight_008"
    with open(d / "margins.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    from pypdf import PdfReader

    reader = PdfReader(str(d / "report.pdf"))
    pages = [_norm(p.extract_text() or "") for p in reader.pages]
    return {"outcome": o, "dir": d, "rows": rows, "html": (d / "report.html").read_text(encoding="utf-8"),
            "pages": pages, "results": json.loads((d / "results.json").read_text())}


def test_files_written(run8):
    d, files = run8["dir"], run8["outcome"].files
    for name in ("report.html", "report.pdf", "margins.csv", "results.json"):
        assert d / name in files and (d / name).stat().st_size > 0
    figs = sorted((d / "figures").glob("*.png"))
    assert len(figs) == 1 + 6 * 5  # envelope + six per segment
    assert set(figs) <= set(files)
    for p in figs:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (d / "figures" / "F8_seg4_nichols_flight.png").exists()
    assert run8["pages"] and len(run8["pages"]) > 5


def test_method_iii_numbers_verbatim_in_html_and_pdf(run8):
    text = _html_text(run8["html"])
    pdf = " ".join(run8["pages"])
    rows = [r for r in run8["rows"] if r["method"] == "III"]
    assert {r["source"] for r in rows} == {"flight", "replay"} and len(rows) == 10
    missing_html, missing_pdf = [], []
    for r in rows:
        for c in NUMBER_COLUMNS:
            s = r[c]
            assert s and s != "NaN", (r["segment"], r["source"], c)
            if not _has_number(text, s):
                missing_html.append((r["segment"], r["source"], c, s))
            if not _has_number(pdf, s):
                missing_pdf.append((r["segment"], r["source"], c, s))
    assert not missing_html
    assert not missing_pdf


def test_summary_rows_as_in_csv(run8):
    """Each Method III row of margins.csv is one row of Table 3 / 5, numbers in CSV order."""
    text = _html_text(run8["html"])
    for r in run8["rows"]:
        if r["method"] == "III":
            seq = " ".join([r["gm_db"], r["linear_gm_db"]])
            assert seq in text, (r["segment"], r["source"])


def test_html_self_contained(run8):
    h = run8["html"]
    assert "http:" not in h and "https:" not in h and "file:" not in h
    for attr in re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", h, flags=re.I):
        assert attr.startswith("data:") or attr.startswith("#"), attr
    assert "<link" not in h and "@import" not in h and "@font-face" not in h
    assert re.findall(r"url\(", h) == []
    assert h.count('src="data:image/png;base64,') == 31


def test_title_block_and_content(run8):
    text = _html_text(run8["html"])
    res = run8["results"]
    assert res["input_sha256"] in text
    assert "date of the log not recorded" in text
    import pipeline

    assert pipeline.__version__ in text and "commit" in text
    for want in ("Table 1", "Fig. 1", "Fig. A1", "Figs. 4, 5", "Figs. 6, 7", "Fig. 8", "Fig. 9", "Fig. 10",
                 "Table 2", "Table 3", "Table 4", "Table 5", "exclusion zone", "-gm_db", "PASS"):
        assert want in text, want
    # paper order: segments, quality, Methods I/II, spectra, responses, Nichols, summary
    order = [text.index(w) for w in ("Table 1.", "Fig. A1.", "Figs. 4, 5.", "Figs. 6, 7.", "Fig. 8.", "Fig. 9.",
                                     "Fig. 10.", "Table 3.")]
    assert order == sorted(order)
    for seg in res["segments"]:
        assert seg["segment"]["name"] in text


def test_pdf_header_and_page_numbers(run8):
    pages = run8["pages"]
    n = len(pages)
    for i, p in enumerate(pages, 1):
        assert f"page {i} of {n}" in p
        assert "Flight 8" in p and "lca-like" in p


def _small_results(flag: str) -> dict:
    nan = math.nan
    m = {"gm_db": nan, "wpc_hz": nan, "gm_lower_db": nan, "wpc_lower_hz": nan, "pm_deg": nan, "wgc_hz": nan}
    seg = {"name": "S<1>", "start_s": 10.0, "end_s": 17.0, "win_start_s": 7.0, "win_end_s": 26.0, "mach": 0.5,
           "alt_ft": 10000.0, "gear_down": False, "pulse_s": 1.0, "flags": [flag], "origin": "detected"}
    lin = dict(m, gm_db=9.35, pm_deg=64.89)
    return {"flight": 99, "aircraft": "test<craft>", "input_file": "f.parquet", "input_sha256": "abc",
            "sample_rate_hz": 80.0, "warnings": ["<b>warn</b>"],
            "config": {"methods": {"zone": {"gain_db": 6.0, "phase_deg": 45.0, "shape": "diamond"}}},
            "segments": [{"segment": seg, "linear": {"margins": lin, "crossings": [], "zone": None},
                          "failed": "bad data: <img src=x onerror=alert(1)>"}],
            "ranking": []}


def test_autoescape():
    res = _small_results("<script>alert('x')</script>")
    rows = [{"segment": "S<1>", "source": "flight", "method": "III", "gm_db": math.nan, "pm_deg": math.nan,
             "linear_gm_db": 9.35, "linear_pm_deg": 64.89, "status": "bad data: <i>x</i>", "gear_down": False,
             "mach": 0.5, "alt_ft": 10000.0, "zone_pass": "", "n_gain_crossings": 0, "n_phase_crossings": 0}]
    h = render_html(res, rows, aircraft="test<craft>", flight=99, figures={}, commit="abc1234")
    assert "<script>" not in h and "&lt;script&gt;" in h
    assert "<img src=x" not in h and "<i>x</i>" not in h and "<b>warn</b>" not in h
    assert "test&lt;craft&gt;" in h and "S&lt;1&gt;" in h
    assert "figure not drawn" in h  # figures missing: said, not crashed
    text = _html_text(h)
    assert "9.35" in text and "64.89" in text and "NaN" in text


def test_method_iii_nan_reason_in_report(run8):
    res = copy.deepcopy(run8["results"])
    why = "too few excited bins (q: 2, Nz: 1; need 4) above the -35/-20 dB cut-offs"
    for src in ("flight", "replay"):
        m3 = res["segments"][0][src]["methods"][2]
        m3["margins"] = {k: None for k in m3["margins"]}
        m3["status"], m3["fit"], m3["zone"], m3["crossings"] = why, None, None, []
    rows = copy.deepcopy(run8["rows"])
    for r in rows:
        if r["segment"] == res["segments"][0]["segment"]["name"] and r["method"] == "III":
            r.update(gm_db="NaN", pm_deg="NaN", status=why)
    h = render_html(res, rows, aircraft="lca-like", flight=8, figures={}, commit="x")
    text = _html_text(h)
    assert text.count(why) >= 4  # both margin tables and both summary tables
    assert "not checked" in text


def test_status_words():
    assert status_words("ok", "III").startswith("ok")
    assert status_words("noisy: 3 gain and 5 phase crossings", "I").startswith("noisy: 3 gain")
    assert status_words(None) == "not run"
    assert fmt.number(float("nan"), "gm_db") == "NaN"

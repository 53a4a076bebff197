"""The pages as a reader sees them: PNGs of a flight report's PDF pages and of the HTML pages at a laptop's and a
phone's width, kept in ``benchmarks/screenshots/`` (issue 25: every table and figure fits its page).

``python -m benchmarks.page_shots --report reports/flight_008 [--overview reports/index.html] [--live live.html]
[--out benchmarks/screenshots]`` writes

* ``report-page1.png``: page 1 of ``report.pdf`` (title block, verdict, approval, contents), poppler's
  ``pdftoppm`` at 80 dpi;
* ``report-segment.png``: the first page of the second segment's section (the headline Method IV table and
  Nichols chart first);
* ``report-summary.png``: the first page of the flight summary (landscape);
* ``overview-1366.png``, ``overview-390.png`` (and ``report-390.png``, ``live-390.png`` when given): the HTML in
  headless Chromium (:mod:`benchmarks.browser`, the network off) at 1366 px and at a phone's 390 px, the top
  ``max_height`` pixels of the page.

Each line printed says what was kept, or why not (no browser, no poppler).
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent / "screenshots"


def pdf_page_png(pdf: Path, page: int, png: Path, *, dpi: int = 80) -> str:
    """Page ``page`` (1-based) of ``pdf`` as ``png``; a line saying so (or why not)."""
    if shutil.which("pdftoppm") is None:
        return f"no {png.name}: pdftoppm not found (apt-get install poppler-utils)"
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(["pdftoppm", "-r", str(dpi), "-png", "-f", str(page), "-l", str(page), "-singlefile", str(pdf),
                        f"{d}/p"], check=True)
        shutil.copyfile(f"{d}/p.png", png)
    return f"{png.name}: page {page} of {pdf.name} at {dpi} dpi"


def heading_page(pdf: Path, pattern: str) -> int | None:
    """The first page of ``pdf`` on which a line matches ``pattern`` (a regular expression), None if none does."""
    text = subprocess.run(["pdftotext", "-layout", str(pdf), "-"], check=True, capture_output=True, text=True).stdout
    for i, page in enumerate(text.split("\f"), 1):
        if re.search(pattern, page, flags=re.M):
            return i
    return None


def html_png(page: Path, png: Path, *, width: int, max_height: int = 2400) -> str:
    """``page`` in headless Chromium at ``width`` px (a phone's metrics below 600 px), its top ``max_height`` px."""
    from .browser import Browser, missing

    why = missing()
    if why:
        return f"no {png.name}: {why}"
    with Browser() as b:
        metrics = {"width": width, "height": 900, "deviceScaleFactor": 1, "mobile": width < 600}
        b.driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", metrics)
        b.open(page)
        h = int(b.driver.execute_script("return document.documentElement.scrollHeight;"))
        sw = int(b.driver.execute_script("return document.documentElement.scrollWidth;"))
        b.driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {**metrics, "height": min(h, max_height)})
        png.write_bytes(b.driver.get_screenshot_as_png())
        errors = b.console_errors()
    return (f"{png.name}: {page.name} at {width} px (document {sw} px wide, {h} px tall; top {min(h, max_height)} px)"
            + (f"; console errors: {errors}" if errors else ""))


def keep_all(report: Path, out: Path = HERE, *, overview: Path | None = None, live: Path | None = None) -> list[str]:
    """Every screenshot of the module docstring into ``out``; the lines saying what was kept."""
    out.mkdir(parents=True, exist_ok=True)
    pdf = report / "report.pdf"
    notes = [pdf_page_png(pdf, 1, out / "report-page1.png")]
    for name, pattern in (("report-segment.png", r"^\s*Segment F\d+_seg2 — .*gear (up|down)\s*$"),
                          ("report-summary.png", r"^\s*Flight summary \(Tables 3, 5\)\s*$")):
        n = heading_page(pdf, pattern)
        notes.append(pdf_page_png(pdf, n, out / name) if n else f"no {name}: no page matches {pattern!r}")
    notes.append(html_png(report / "report.html", out / "report-390.png", width=390))
    for page, stem in ((overview, "overview"), (live, "live")):
        if page is not None:
            widths = (1366, 390) if stem == "overview" else (390,)
            notes += [html_png(page, out / f"{stem}-{w}.png", width=w) for w in widths]
    return notes


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.page_shots", description=__doc__.split("\n\n")[0])
    p.add_argument("--report", type=Path, required=True, help="a flight's report directory (report.pdf, report.html)")
    p.add_argument("--overview", type=Path, default=None, help="the campaign overview, index.html")
    p.add_argument("--live", type=Path, default=None, help="a live page, live.html")
    p.add_argument("--out", type=Path, default=HERE, help=f"where the PNGs go (default {HERE})")
    a = p.parse_args(argv)
    for line in keep_all(a.report, a.out, overview=a.overview, live=a.live):
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

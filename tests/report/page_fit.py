"""Does every table and figure fit its page?  The page-fit checks of the report tests, on a PDF as a reader sees it.

* :func:`right_margin_ink`: each page rasterised (poppler's ``pdftoppm -r 50 -gray``), the pages whose rightmost
  ``margin_mm`` hold ink: a table or figure wider than the page's frame reaches there (the page's own margin is
  12 mm; nothing of the report is drawn in its outer 10 mm).
* :func:`tables_of`: every ``<table>`` of the HTML the PDF is made of, its caption and the text of its cells.
* :func:`assert_fits`: an HTML page in a browser (``benchmarks.browser.Browser``) at a phone's width: no element
  wider than the screen outside a box that scrolls sideways, and in such a box the verdict and why columns in view.
* :func:`missing_cells`: the cells of a table whose text is not on the page that holds its caption (its text
  cropped to the page less its right margin, ``pdftotext -raw``): a cell cut off at the page edge is drawn
  outside that box.  Comparison without white space, soft hyphens and minus signs, so a cell wrapped over
  lines or a hash broken anywhere still matches.

Text found somewhere in the PDF is not enough: a table clipped at the right edge still has all its text in the
file (the check before issue 25 passed on pages that cut off half a table).
"""
from __future__ import annotations

import html.parser
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

#: points per mm
PT_MM = 72 / 25.4
#: characters left out of every comparison: white space, soft hyphens, hyphens and minus signs (a line may break
#: after a hyphen; the PDF's text may carry U+2212 where the HTML has "-")
_DROP = re.compile(r"[\s\u00ad\u2010\u2011\u2212\-]+")


def tools_missing() -> str | None:
    """Why the page checks cannot run here (None when poppler's pdftoppm and pdftotext are installed)."""
    for exe in ("pdftoppm", "pdftotext"):
        if shutil.which(exe) is None:
            return f"{exe} not found (apt-get install poppler-utils)"
    return None


def squash(s: str) -> str:
    return _DROP.sub("", s)


def right_margin_ink(pdf: Path, *, margin_mm: float = 10.0, dpi: int = 50, white: int = 200) -> dict[int, int]:
    """``{page number: dark pixels}`` of the pages with ink in their rightmost ``margin_mm`` (empty: none)."""
    import numpy as np
    from PIL import Image

    out = {}
    with tempfile.TemporaryDirectory() as d:
        subprocess.run(["pdftoppm", "-r", str(dpi), "-gray", str(pdf), f"{d}/p"], check=True)
        for f in sorted(Path(d).glob("p-*.pgm"), key=lambda p: int(p.stem.split("-")[-1])):
            a = np.asarray(Image.open(f))
            px = int(round(margin_mm / 25.4 * dpi))
            n = int((a[:, a.shape[1] - px:] < white).sum())
            if n:
                out[int(f.stem.split("-")[-1])] = n
    return out


def page_sizes(pdf: Path) -> list[tuple[float, float]]:
    """Each page's (width, height) in points."""
    from pypdf import PdfReader

    return [(float(p.mediabox.width), float(p.mediabox.height)) for p in PdfReader(str(pdf)).pages]


def page_texts(pdf: Path, *, margin_mm: float = 10.0) -> list[str]:
    """Each page's text in content-stream order, cropped to the page less its rightmost ``margin_mm``."""
    out = []
    for i, (w, h) in enumerate(page_sizes(pdf), 1):
        crop = int(w - margin_mm * PT_MM)
        r = subprocess.run(["pdftotext", "-raw", "-f", str(i), "-l", str(i), "-r", "72", "-x", "0", "-y", "0",
                            "-W", str(crop), "-H", str(int(h) + 1), str(pdf), "-"],
                           check=True, capture_output=True, text=True)
        out.append(r.stdout)
    return out


class _Tables(html.parser.HTMLParser):
    """Every table's caption and cell texts (nested markup flattened; <style> and <script> skipped)."""

    def __init__(self):
        super().__init__()
        self.tables: list[dict] = []
        self._open: list[dict] = []
        self._cell: list[str] | None = None
        self._cap: list[str] | None = None
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        if tag in ("style", "script"):
            self._skip += 1
        elif tag == "table":
            self._open.append({"caption": "", "cells": [], "class": dict(attrs).get("class", "")})
        elif tag == "caption":
            self._cap = []
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "br" and self._cell is not None:
            self._cell.append(" ")

    def handle_endtag(self, tag):
        if tag in ("style", "script"):
            self._skip -= 1
        elif tag == "table" and self._open:
            self.tables.append(self._open.pop())
        elif tag == "caption" and self._cap is not None and self._open:
            self._open[-1]["caption"] = " ".join("".join(self._cap).split())
            self._cap = None
        elif tag in ("td", "th") and self._cell is not None and self._open:
            text = " ".join("".join(self._cell).split())
            if text:
                self._open[-1]["cells"].append(text)
            self._cell = None

    def handle_data(self, data):
        if self._skip:
            return
        if self._cap is not None:
            self._cap.append(data)
        if self._cell is not None:
            self._cell.append(data)


def tables_of(page_html: str) -> list[dict]:
    """The tables of ``page_html``: dicts of ``caption`` (its text, "" without one), ``cells``, ``class``."""
    p = _Tables()
    p.feed(page_html)
    return p.tables


def caption_page(texts: list[str], caption: str) -> int | None:
    """The index of the first page whose text holds ``caption`` (its first 60 characters), None if none does."""
    want = squash(caption)[:60]
    return next((i for i, t in enumerate(texts) if want in squash(t)), None)


def missing_cells(texts: list[str], table: dict, *, spill: int = 0) -> list[str]:
    """The cells of ``table`` not found on the page of its caption (or on the ``spill`` pages after it, for a table
    allowed to continue on the next page); every cell when the caption itself is on no page."""
    i = caption_page(texts, table["caption"])
    if i is None:
        return list(table["cells"])
    where = squash("".join(texts[i:i + 1 + spill]))
    return [c for c in table["cells"] if squash(c) not in where]


# --------------------------------------------------------------------------- a page in a browser

#: the document's scroll width, and every element reaching past the viewport that is not inside a box that
#: scrolls sideways; per such box wider than itself, where its "verdict" and "why" headers are
_WIDTH_JS = """
const vw = document.documentElement.clientWidth;
const scrolls = e => { for (let p = e.parentElement; p; p = p.parentElement) {
  const s = getComputedStyle(p).overflowX; if (s === 'auto' || s === 'scroll') return p; } return null; };
const out = [], boxes = [];
for (const e of document.querySelectorAll('body *')) {
  const r = e.getBoundingClientRect();
  if (r.width && r.right > vw + 1 && !scrolls(e)) out.push(e.tagName + '.' + e.className + ' ' + Math.round(r.right));
}
for (const b of document.querySelectorAll('div')) {
  if (b.scrollWidth <= b.clientWidth + 1) continue;
  const st = getComputedStyle(b).overflowX; if (st !== 'auto' && st !== 'scroll') continue;
  const ths = Array.from(b.querySelectorAll('th')).filter(h => ['verdict', 'why'].includes(h.textContent.trim()));
  boxes.push(ths.map(h => [h.textContent.trim(), Math.round(h.getBoundingClientRect().left),
                          Math.round(h.getBoundingClientRect().right)]));
}
return {vw: vw, scroll: document.documentElement.scrollWidth, outside: out.slice(0, 10), boxes: boxes};
"""


def _at_width(browser, page, width: int) -> dict:
    browser.driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                                   {"width": width, "height": 844, "deviceScaleFactor": 1, "mobile": width < 600})
    try:
        browser.open(page, offline=True)
        return browser.driver.execute_script(_WIDTH_JS)
    finally:
        browser.driver.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})


def assert_fits(browser, page, width: int = 390) -> None:
    """``page`` at ``width`` px: nothing wider than the screen outside a sideways-scrolling box; in such a box,
    the verdict column in view and the why column starting in view."""
    got = _at_width(browser, page, width)
    assert got["scroll"] <= got["vw"] <= width and got["outside"] == [], got  # vw: less a scroll bar
    for heads in got["boxes"]:
        for name, left, right in heads:
            assert (right if name == "verdict" else left) <= width, (page, name, left, right)


__all__ = ["assert_fits", "tools_missing", "squash", "right_margin_ink", "page_sizes", "page_texts", "tables_of", "caption_page",
           "missing_cells"]

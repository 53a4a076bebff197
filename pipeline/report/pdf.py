"""HTML -> PDF through WeasyPrint (the same HTML, its print stylesheet).

WeasyPrint needs the Pango system libraries; without them the report's PDF is a
:class:`~pipeline.errors.ReportError` saying what to install (the HTML is
written before).  ``python -m pipeline.report.pdf --check`` says whether it loads.

The PDF is an archival, tagged document and reproducible byte for byte:

* **Variant.** A report laid out as one document (up to :data:`SECTIONS_PER_PART`
  segments) is PDF/A-3b (:data:`PDF_VARIANT`: fonts embedded, sRGB output intent, XMP
  metadata, a file identifier) with the structure tags of PDF/UA (headings, tables,
  figures with their alternative text, the reading order), and the files it was made from
  attached (``results.json`` and ``margins.csv``, relationship ``Data``), so the PDF alone
  carries every number it prints.  A longer report is laid out in parts and joined with
  pypdf (:func:`write_pdf`); the join keeps the pages, their text, the tags of no part and
  the attachments of none: it is a plain PDF 1.7 (not PDF/A), the results files stand beside
  it (and in the evidence pack).
* **Reproducible.** WeasyPrint writes no date unless the HTML names one, and a file
  identifier that is a hash of the content; the attachments' dates are set here
  (:func:`document_date`): ``SOURCE_DATE_EPOCH`` when it is set (then also the document's
  creation and modification dates, through the ``dcterms`` meta tags of the HTML), else
  the fixed :data:`FIXED_DATE`.  fontTools, which subsets the embedded fonts, stamps each
  subset with the current time unless ``SOURCE_DATE_EPOCH`` is set, so the variable is set
  to :data:`FIXED_DATE` while a PDF is written when the caller has not set it
  (:func:`fixed_clock`).  WeasyPrint names each image after its URL: the figures are read
  through a fixed base URL (:data:`PDF_BASE`), so the PDF does not depend on the directory
  it is written in.  pypdf's join writes no random identifier.  The same HTML and
  attachments therefore give the same bytes on every render.
"""
from __future__ import annotations

import contextlib
import html as _html
import logging
import io
import os
import re
import sys
import threading
from datetime import datetime, timezone
from pathlib import Path

from ..errors import ReportError
from ..io.atomic import atomic_write


def weasyprint_available() -> tuple[bool, str]:
    """Whether WeasyPrint and its system libraries (Pango) load; and why not."""
    try:
        import weasyprint  # noqa: F401
    except (ImportError, OSError) as exc:  # OSError: libpango missing
        return False, str(exc).splitlines()[0]
    return True, ""


#: The PDF variant of a report laid out as one document (tagged: :data:`PDF_OPTIONS`).
PDF_VARIANT = "pdf/a-3b"
#: WeasyPrint's options of that document: the variant and the structure tags (PDF/A-3b alone is untagged)
PDF_OPTIONS = {"pdf_variant": PDF_VARIANT, "pdf_tags": True}
#: The date of the attachments when ``SOURCE_DATE_EPOCH`` is not set (the zip format's epoch).
FIXED_DATE = datetime(1980, 1, 1, tzinfo=timezone.utc)


def source_date() -> datetime | None:
    """``SOURCE_DATE_EPOCH`` (seconds since 1970, UTC) as a datetime; None when it is not set.

    Raises
    ------
    ReportError
        When it is set but not a whole number of seconds (the reproducible-builds rule: refuse, do not guess).
    """
    v = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if not v or _clock_is_ours():  # not the caller's: set by fixed_clock while another thread writes a PDF
        return None
    try:
        return datetime.fromtimestamp(int(v), tz=timezone.utc)
    except (ValueError, OverflowError, OSError):
        raise ReportError(f"SOURCE_DATE_EPOCH={v!r}: not a whole number of seconds since 1970-01-01") from None


def document_date() -> datetime:
    """The date written in the PDF: ``SOURCE_DATE_EPOCH``, else :data:`FIXED_DATE`."""
    return source_date() or FIXED_DATE


_clock = threading.Lock()
_clock_users: list[bool] = []  # one entry per PDF being written; True where this module set the variable


def _clock_is_ours() -> bool:
    with _clock:
        return bool(_clock_users) and _clock_users[0]


@contextlib.contextmanager
def fixed_clock():
    """``SOURCE_DATE_EPOCH`` set (to :data:`FIXED_DATE`, unless it is set already) while a PDF is written.

    WeasyPrint subsets the embedded fonts with fontTools, which stamps each subset's ``head.modified``
    with the current time unless ``SOURCE_DATE_EPOCH`` is set: without this, two renders a second apart
    differ in their font streams.  The variable is restored when the last PDF being written in the
    process is done (the threads of one process share it).
    """
    with _clock:
        if not _clock_users:
            mine = not os.environ.get("SOURCE_DATE_EPOCH", "").strip()
            if mine:
                os.environ["SOURCE_DATE_EPOCH"] = str(int(FIXED_DATE.timestamp()))
        else:
            mine = _clock_users[0]
        _clock_users.append(mine)
    try:
        yield
    finally:
        with _clock:
            _clock_users.pop()
            if not _clock_users and mine:
                os.environ.pop("SOURCE_DATE_EPOCH", None)


#: The base URL the PDF is laid out against, whatever directory the report's files are in: WeasyPrint names
#: each image after its URL, so the real directory would make the PDF's bytes depend on where it is written.
PDF_BASE = "file:///report/"


def _fetcher(root: str):
    """A WeasyPrint URL fetcher reading :data:`PDF_BASE` ``…`` from the directory ``root``."""
    from urllib.parse import unquote

    def real(url: str) -> str:
        return Path(root, unquote(url[len(PDF_BASE):])).absolute().as_uri() if url.startswith(PDF_BASE) else url

    try:
        from weasyprint.urls import URLFetcher
    except ImportError:  # WeasyPrint < 66: fetchers are functions
        from weasyprint import default_url_fetcher

        return lambda url: default_url_fetcher(real(url))

    class Rebased(URLFetcher):
        def fetch(self, url, headers=None):
            return super().fetch(real(url), headers)

    return Rebased()


def _doc(html: str, base_url: str | None):
    """WeasyPrint's HTML of ``html``, its relative references read from the directory ``base_url``."""
    from weasyprint import HTML

    if base_url is None:
        return HTML(string=html)
    return HTML(string=html, base_url=PDF_BASE, url_fetcher=_fetcher(base_url))


def w3c_date() -> str | None:
    """``SOURCE_DATE_EPOCH`` as a W3C date for the HTML's ``dcterms.created`` meta tag; None when it is not set
    (then the PDF has no document date at all)."""
    d = source_date()
    return None if d is None else d.strftime("%Y-%m-%dT%H:%M:%SZ")


def attachments(files: dict[str, bytes] | None) -> list:
    """WeasyPrint attachments of ``{name: bytes}`` (in name order), dated :func:`document_date`."""
    from weasyprint import Attachment

    when = document_date().replace(tzinfo=None)  # WeasyPrint prints it as UTC ("Z")
    return [Attachment(file_obj=io.BytesIO(data), name=name, description=_DESCRIPTIONS.get(name, name),
                       created=when, modified=when, relationship="Data")
            for name, data in sorted((files or {}).items())]


_DESCRIPTIONS = {"results.json": "the typed results of the flight (every number of the report)",
                 "margins.csv": "the margins table: one row per segment, source and method"}


#: Segment sections per WeasyPrint document: a longer report is rendered in parts (see :func:`write_pdf`).
SECTIONS_PER_PART = 12
_SECTION = '<section class="segment"'


def parts(html: str, per_part: int = SECTIONS_PER_PART) -> list[str]:
    """``html`` cut before every ``per_part``-th segment section, each part a whole document.

    Every part has the whole ``<head>`` (the same stylesheet); the first holds the front
    matter, the last the summary.  Segment sections start on a new page in print, so the
    pages of the parts are the pages of the whole.
    """
    m = re.search(r"<body[^>]*>", html)
    if m is None or "</body>" not in html:
        return [html]
    i, j = m.end(), html.rindex("</body>")
    head, body, tail = html[:i], html[i:j], html[j:]
    starts = [m.start() for m in re.finditer(re.escape(_SECTION), body)]
    if len(starts) <= per_part:
        return [html]
    cuts = [0] + starts[per_part::per_part] + [len(body)]
    return [head + body[a:b] + tail for a, b in zip(cuts, cuts[1:])]


def _css_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'


def _toc_pages(anchors: dict[str, int]) -> str:
    """CSS giving each link of the contents the page of its anchor over the whole document (a part alone
    knows the pages of its own anchors only)."""
    return " ".join(f'nav.toc a[href={_css_string("#" + name)}]::after {{ content: leader(". ") "{page}" }}'
                    for name, page in sorted(anchors.items()))


def _numbered(part: str, *, first_page: int, total: int, title: str | None, toc: str = "") -> str:
    """A part with its pages numbered from ``first_page`` of ``total``, and the running title set."""
    css = f"@page:first {{ counter-reset: page {first_page} }} {toc}"
    if title is not None:  # the h1 that sets the running title is in the first part only
        css += f" @page {{ @top-left {{ content: {_css_string(title)} }} }}"
    part = part.replace("counter(pages)", f'"{total}"')
    k = part.index("</head>")
    return part[:k] + f"<style>{css}</style>" + part[k:]


def write_pdf(html: str, path, *, base_url: str | None = None, per_part: int = SECTIONS_PER_PART,
              files: dict[str, bytes] | None = None) -> None:
    """Render ``html`` to the PDF file ``path``.

    A report of at most ``per_part`` segments is one WeasyPrint document: PDF/A-3b, tagged, with
    ``files`` (``{name: bytes}``, e.g. results.json and margins.csv) attached (:data:`PDF_OPTIONS`).

    WeasyPrint keeps the layout of every page until the document is written, about
    1.5 MB per page of this report: a 2-hour flight (79 segments, ~350 pages) would
    need ~500 MB for it.  A report of more than ``per_part`` segments is therefore laid
    out in parts of ``per_part`` segments, one at a time: a first pass counts each
    part's pages, the second writes each part with its page numbers (``page N of M``
    over the whole) and the running title, and the parts are joined into one PDF
    (pypdf); the contents on page 1 get the page of every section from the first pass.
    That PDF is a plain, untagged PDF without attachments: a join of PDF/A documents is
    no PDF/A document, and the structure trees and attachments of the parts are not
    merged.  Its links within a part work; those from page 1 to segments of later parts
    do not (their page numbers are printed; the HTML's links all work).  Deterministic
    like the other: no date unless ``SOURCE_DATE_EPOCH``, no random identifier.
    """
    files = attachments(files)  # dated before the clock is fixed: SOURCE_DATE_EPOCH as the caller set it
    with fixed_clock(), _no_missing_images(path):
        _write_pdf(html, path, base_url=base_url, per_part=per_part, files=files)


class _Missing(logging.Handler):
    """Collects WeasyPrint's "Failed to load image" errors (it logs them and leaves the image out)."""

    def __init__(self):
        super().__init__(logging.ERROR)
        self.failed: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        if "image" in record.getMessage().lower():
            self.failed.append(record.getMessage())


@contextlib.contextmanager
def _no_missing_images(path):
    """A PDF without one of its figures is an error naming it, not a quietly incomplete report."""
    h, wlog = _Missing(), logging.getLogger("weasyprint")
    wlog.addHandler(h)
    try:
        yield
    finally:
        wlog.removeHandler(h)
    if h.failed:
        raise ReportError(f"{path}: {len(h.failed)} figure(s) could not be put in the PDF: {h.failed[0]}", file=path)


def _write_pdf(html: str, path, *, base_url: str | None, per_part: int, files: list) -> None:
    docs = parts(html, per_part)
    if len(docs) == 1:
        _doc(html, base_url).write_pdf(str(path), attachments=files, **PDF_OPTIONS)
        return
    counts, anchors = [], {}
    for d in docs:  # one layout at a time: its pages counted, the page of each anchor noted
        pages = _doc(d, base_url).render().pages
        for i, page in enumerate(pages):
            for name in page.anchors:
                anchors.setdefault(name, sum(counts) + 1 + i)
        counts.append(len(pages))
        del pages
    m = re.search(r"<h1[^>]*>(.*?)</h1>", docs[0], flags=re.S)
    title = _html.unescape(re.sub(r"<[^>]+>", "", m.group(1))).strip() if m else None
    from pypdf import PdfReader, PdfWriter

    writer, first = PdfWriter(), 1
    for k, (d, n) in enumerate(zip(docs, counts)):
        pdf = _doc(_numbered(d, first_page=first, total=sum(counts), title=None if k == 0 else title,
                             toc=_toc_pages(anchors) if k == 0 else ""), base_url).write_pdf()
        writer.append(io.BytesIO(pdf))
        if k == 0:
            writer.add_metadata(dict(PdfReader(io.BytesIO(pdf)).metadata or {}))
        first += n
    with open(path, "wb") as fh:
        writer.write(fh)


def write_report_pdf(html: str, path: Path, *, html_path: Path, files: dict[str, bytes] | None = None) -> Path:
    """Write the report's PDF atomically, ``files`` attached (:func:`write_pdf`); ``path``.

    Raises
    ------
    ReportError
        When WeasyPrint cannot load; the message names ``html_path`` (already written) and
        what to install.
    """
    ok, why = weasyprint_available()
    if not ok:
        raise ReportError(f"{html_path}: written, but no PDF: WeasyPrint cannot load ({why}); install Pango "
                          "(Debian: apt-get install libpango-1.0-0 libpangoft2-1.0-0) and run again",
                          file=html_path)
    path = Path(path)
    return atomic_write(path, lambda tmp: write_pdf(html, tmp, base_url=str(path.parent), files=files))


__all__ = ["ReportError", "weasyprint_available", "write_pdf", "write_report_pdf", "PDF_VARIANT", "PDF_OPTIONS",
           "FIXED_DATE", "source_date", "document_date", "w3c_date", "attachments", "fixed_clock"]


if __name__ == "__main__":
    if "--check" in sys.argv:
        ok, why = weasyprint_available()
        if not ok:
            print(f"WeasyPrint cannot load: {why}", file=sys.stderr)
        sys.exit(0 if ok else 1)

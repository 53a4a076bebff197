"""HTML -> PDF through WeasyPrint (the same HTML, its print stylesheet).

WeasyPrint needs the Pango system libraries; without them the report's PDF is a
:class:`~pipeline.errors.ReportError` saying what to install (the HTML is
written before).  ``python -m pipeline.report.pdf --check`` says whether it loads.
"""
from __future__ import annotations

import html as _html
import io
import re
import sys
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


def _numbered(part: str, *, first_page: int, total: int, title: str | None) -> str:
    """A part with its pages numbered from ``first_page`` of ``total``, and the running title set."""
    css = f"@page:first {{ counter-reset: page {first_page} }}"
    if title is not None:  # the h1 that sets the running title is in the first part only
        css += f" @page {{ @top-left {{ content: {_css_string(title)} }} }}"
    part = part.replace("counter(pages)", f'"{total}"')
    k = part.index("</head>")
    return part[:k] + f"<style>{css}</style>" + part[k:]


def write_pdf(html: str, path, *, base_url: str | None = None, per_part: int = SECTIONS_PER_PART) -> None:
    """Render ``html`` to the PDF file ``path``.

    WeasyPrint keeps the layout of every page until the document is written, about
    1.5 MB per page of this report: a 2-hour flight (79 segments, ~350 pages) would
    need ~500 MB for it.  A report of more than ``per_part`` segments is therefore laid
    out in parts of ``per_part`` segments, one at a time: a first pass counts each
    part's pages, the second writes each part with its page numbers (``page N of M``
    over the whole) and the running title, and the parts are joined into one PDF
    (pypdf).  A shorter report is one document, as before.
    """
    from weasyprint import HTML

    docs = parts(html, per_part)
    if len(docs) == 1:
        HTML(string=html, base_url=base_url).write_pdf(str(path))
        return
    counts = [len(HTML(string=d, base_url=base_url).render().pages) for d in docs]
    m = re.search(r"<h1[^>]*>(.*?)</h1>", docs[0], flags=re.S)
    title = _html.unescape(re.sub(r"<[^>]+>", "", m.group(1))).strip() if m else None
    from pypdf import PdfReader, PdfWriter

    writer, first = PdfWriter(), 1
    for k, (d, n) in enumerate(zip(docs, counts)):
        pdf = HTML(string=_numbered(d, first_page=first, total=sum(counts), title=None if k == 0 else title),
                   base_url=base_url).write_pdf()
        writer.append(io.BytesIO(pdf))
        if k == 0:
            writer.add_metadata(dict(PdfReader(io.BytesIO(pdf)).metadata or {}))
        first += n
    with open(path, "wb") as fh:
        writer.write(fh)


def write_report_pdf(html: str, path: Path, *, html_path: Path) -> Path:
    """Write the report's PDF atomically; ``path``.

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
    return atomic_write(path, lambda tmp: write_pdf(html, tmp, base_url=str(path.parent)))


__all__ = ["ReportError", "weasyprint_available", "write_pdf", "write_report_pdf"]


if __name__ == "__main__":
    if "--check" in sys.argv:
        ok, why = weasyprint_available()
        if not ok:
            print(f"WeasyPrint cannot load: {why}", file=sys.stderr)
        sys.exit(0 if ok else 1)

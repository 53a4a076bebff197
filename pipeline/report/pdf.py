"""HTML -> PDF through WeasyPrint (the same HTML, its print stylesheet).

WeasyPrint needs the Pango system libraries; without them the report's PDF is a
:class:`~pipeline.errors.ReportError` saying what to install (the HTML is
written before).  ``python -m pipeline.report.pdf --check`` says whether it loads.
"""
from __future__ import annotations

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


def write_pdf(html: str, path, *, base_url: str | None = None) -> None:
    """Render ``html`` to the PDF file ``path``."""
    from weasyprint import HTML

    HTML(string=html, base_url=base_url).write_pdf(str(path))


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

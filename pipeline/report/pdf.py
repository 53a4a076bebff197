"""HTML -> PDF through WeasyPrint (the same HTML, a print stylesheet)."""
from __future__ import annotations

import sys
from ..errors import ReportError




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


if __name__ == "__main__":
    if "--check" in sys.argv:
        ok, why = weasyprint_available()
        if not ok:
            print(f"WeasyPrint cannot load: {why}", file=sys.stderr)
        sys.exit(0 if ok else 1)

"""The live page of ``margins watch``: ``OUT/live.html``, rewritten after each test point.

One self-contained HTML file (the CSS and the latest Nichols chart embedded, no script, nothing
fetched: it works offline) that reloads itself every ``refresh_s`` seconds: the flight, the test
points so far with their margins, verdicts and reasons (the console's words), and the flight-data
Nichols chart of the latest one (Methods III and IV with their intervals, as in the report).
Written atomically, so a browser never loads half a page.
"""
from __future__ import annotations

from pathlib import Path

from ..io.atomic import atomic_write


def nichols_uri(result, zone) -> str | None:
    """The flight-data Nichols chart of one test point as a data URI (None when it cannot be drawn)."""
    from ..report.fig_nichols import fig_nichols
    from ..report.render import data_uri, png_bytes

    try:
        return data_uri(png_bytes(fig_nichols(result, "flight", zone=zone), 80))
    except Exception:  # a page without its chart beats a watch that stops; the console line stands
        return None


def write_live_page(out: Path, *, flight: int, aircraft: str, rows: list[dict], latest: dict | None,
                    ended: bool = False, refresh_s: int = 2) -> Path:
    """Write ``OUT/live.html``: ``rows`` (one dict per test point: segment, mach, alt_ft, gear, margins,
    status, verdict, reason), ``latest`` (segment and its chart's data URI)."""
    from ..report.env import template_env  # the flight report's: packaged templates, autoescape, strict

    html = template_env().get_template("live.html.j2").render(flight=flight, aircraft=aircraft, rows=rows, latest=latest,
                                                   ended=ended, refresh_s=refresh_s)
    return atomic_write(Path(out) / "live.html", html.encode("utf-8"))


__all__ = ["write_live_page", "nichols_uri"]

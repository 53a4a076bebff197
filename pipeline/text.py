"""Words shared by the verdict's sentences, the console and the log row: :func:`plural`, :func:`names`.

At the bottom floor (imports nothing of the package), so that the verdict
(:mod:`pipeline.estimate.clearance.verdict`), the console (:mod:`pipeline.console`) and the
per-flight log row (:mod:`pipeline.run`) say a count the same way.
"""
from __future__ import annotations

from collections.abc import Sequence

#: at most this many names are listed in a sentence; the rest are counted
MAX_NAMES = 6


def plural(n: int, word: str) -> str:
    """``1 test point``, ``2 test points``."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def names(items: Sequence[str], *, most: int = MAX_NAMES) -> str:
    """``F8_seg1, F8_seg3 and 2 more``: at most ``most`` names, the rest counted."""
    return ", ".join(items[:most]) + (f" and {len(items) - most} more" if len(items) > most else "")


__all__ = ["plural", "names", "MAX_NAMES"]

"""The software's identity: its version and the commit it was built from.

The lowest floor: this module imports nothing of the package, so that every module (the run, the
batch, the reports, the evidence packs, the command line) takes the version from here, never from
the top package (``pipeline`` re-exports both names).
"""
from __future__ import annotations

import functools
import subprocess
from pathlib import Path

__version__ = "0.1.0"


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The commit this software was built from: recorded at build time in ``pipeline/_commit.txt``,
    else ``git rev-parse`` of the checkout it runs from, else ``unknown``."""
    here = Path(__file__).resolve().parent
    rec = here / "_commit.txt"
    if rec.is_file():
        s = rec.read_text(encoding="utf-8").strip()
        if s:
            return s
    try:
        out = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=str(here.parent), capture_output=True,
                             text=True, timeout=5, check=False)
        s = out.stdout.strip()
        # only a checkout that holds this very package counts (not a repository the package is installed into)
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=str(here.parent), capture_output=True,
                             text=True, timeout=5, check=False).stdout.strip()
        if out.returncode == 0 and s and top and Path(top).resolve() == here.parent:
            return s
    except (OSError, subprocess.SubprocessError):
        pass
    return "unknown"


__all__ = ["__version__", "git_commit"]

"""Stability margins of fly-by-wire aircraft from piloted 3-2-1-1 inputs.

The stages are sub-packages, each importing only those below it:
``model`` (aircraft definition, exact sampled-data loop) → ``io`` (flight log,
TOML, overrides, atomic files) → ``estimate`` (spectra, segments, quality,
methods, margins) → ``results`` (the typed results model) and ``sim`` (the
simulator) → ``report`` (figures, HTML, PDF) → ``run`` (one flight, the stages
in order) → ``cli`` and ``batch`` (campaigns).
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


def __getattr__(name: str):
    # pipeline.stability_margins: imported on first use (python-control costs ~1 s to import)
    if name == "stability_margins":
        from .estimate.lti import stability_margins

        return stability_margins
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")


__all__ = ["__version__", "git_commit", "stability_margins"]

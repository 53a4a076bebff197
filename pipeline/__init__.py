"""Stability margins of fly-by-wire aircraft from piloted 3-2-1-1 inputs.

The stages are sub-packages, each importing only those below it:
``model`` (aircraft definition, exact sampled-data loop) → ``io`` (flight log,
TOML, overrides, atomic files) → ``estimate`` (spectra, segments, quality,
methods, margins) → ``results`` (the typed results model) and ``sim`` (the
simulator) → ``report`` (figures, HTML, PDF) → ``run`` (one flight, the stages
in order) → ``cli`` and ``batch`` (campaigns).  The version and the commit are
:mod:`pipeline.version`'s (re-exported here), the bottom floor every module takes them from.
"""
from __future__ import annotations

from .version import __version__, git_commit


def __getattr__(name: str):
    # pipeline.stability_margins: imported on first use (python-control costs ~1 s to import)
    if name == "stability_margins":
        from .estimate.lti import stability_margins

        return stability_margins
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")


__all__ = ["__version__", "git_commit", "stability_margins"]

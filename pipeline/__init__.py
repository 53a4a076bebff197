"""Stability margins of fly-by-wire aircraft from piloted 3-2-1-1 inputs.

The house has floors, bottom first; a module imports only from its own floor and those below it (every
import counted, deferred and type-only ones too; ``tests/test_layout.py`` holds the same list):

1. the foundation: ``version`` (version, commit), ``errors`` (the error kinds and exit codes),
   ``resources`` (package data), ``threads``, ``text`` (shared words), ``trace`` (settings and input
   hashes), ``record`` (what a flight's run returns), ``console`` (the console's words);
2. ``model``: the aircraft definition and the exact sampled-data loop;
3. ``io``: the flight log, the aircraft file, TOML, overrides, atomic files, the data checks;
4. ``convert``: foreign flight logs (CSV, MATLAB, HDF5, MDF) into the contract (``margins import``), and out;
5. ``estimate``: segments, spectra, input quality, margins, methods, clearance (the verdict's rule);
6. ``sim``: the simulator (pilot, closed loop, campaign writer) that plays the aircraft;
7. ``settings``: every run setting, one typed table each;
8. ``results``: the typed, versioned results (``results.json``, ``margins.csv``, ``campaign.json``, ``noise.json``, the overview's model);
9. ``fusion``: manoeuvres at one flight condition fused, over results;
10. ``plan``: test planning, the manoeuvre to fly and the expected precision of its margins (``margins plan``);
11. ``analyse``: one segment, the stages in order (the unit of a flight's run, a campaign and a watch);
12. ``report``: figures, HTML and PDF, the campaign overview page, the test cards;
13. ``stamp``: what a flight's outputs were made from, ``runs.jsonl``;
14. ``run``: one flight (``margins run``);
15. ``batch``: a campaign of flights, locally or on Dask (``margins campaign``);
16. ``evidence``: certification evidence packs (``margins evidence``, ``margins verify``);
17. ``live``: telemetry streams and ``margins watch``;
18. ``jsbsim``: flights and aircraft files from JSBSim models;
19. ``cli`` (and ``__main__``): the command line.

Here, re-exported: ``__version__`` and ``git_commit`` (:mod:`pipeline.version`) and ``stability_margins``
(any python-control system's margins in this project's conventions).
"""
from __future__ import annotations

from .version import __version__, git_commit


def __getattr__(name: str):
    # pipeline.stability_margins: imported on first use (python-control costs ~1 s to import)
    if name == "stability_margins":
        from .estimate.margins.lti import stability_margins

        return stability_margins
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")


__all__ = ["__version__", "git_commit", "stability_margins"]

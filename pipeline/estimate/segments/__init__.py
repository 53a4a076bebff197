"""Segments: the piloted 3-2-1-1s of a flight, found and labelled (DESIGN.md §1, §4).

* :mod:`.detect` -- the 3-2-1-1s detected in the pitch stick of a whole-flight log;
* :mod:`.label` -- the labelled segments (``F<flight>_seg<n>``), overrides applied.
"""

"""Estimation: from a flight's log to each segment's margins and verdict, by stage.

Bottom first; a sub-package imports only those above it in this list (the three shared modules first):

* :mod:`.config` -- the settings tables of the estimation stage, in one light module.
* :mod:`.status` -- the fixed status vocabulary of a margin estimate.
* :mod:`.timing` -- where a segment's estimation time goes: exclusive wall time per part.
* :mod:`.segments` -- the piloted 3-2-1-1s of a flight, detected and labelled.
* :mod:`.spectra` -- the frequency responses of one analysis window, their coherence and random errors.
* :mod:`.quality` -- each 3-2-1-1 graded against the ideal one (the paper's Appendix A).
* :mod:`.margins` -- classical, disk and delay margins, their intervals, any python-control system's.
* :mod:`.methods` -- the estimators: Methods I-III of the paper and Method IV, the product's.
* :mod:`.clearance` -- what the data could support (qualifiers) and the verdict's one rule.

The margins sit below the methods, which compute each method's margins with them.
"""

"""Input quality: each piloted 3-2-1-1 graded against the ideal one (the paper's Appendix A).

* :mod:`.ideal` -- the ideal 3-2-1-1 and its least-squares fit to a piloted input;
* :mod:`.grade` -- the spectral grading and the ranking of a flight's segments.
"""

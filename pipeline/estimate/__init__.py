"""Estimation: from a flight's log to each segment's margins and verdict, in stage order.

* :mod:`.config` -- the settings tables of the estimation stage, in one light module.
* :mod:`.status` -- the fixed status vocabulary of a margin estimate.
* :mod:`.timing` -- where a segment's estimation time goes: exclusive wall time per part (Methods I-IV, intervals, disk/delay).
* :mod:`.detect` -- find the piloted 3-2-1-1s in the pitch stick of a whole-flight log (DESIGN.md §1, §4).
* :mod:`.segments` -- label the piloted 3-2-1-1 segments of a flight (DESIGN.md §1, §4).
* :mod:`.spectra` -- segment spectra (DESIGN.md §3): de-biasing, FFT or chirp-z over a band, dB levels.
* :mod:`.coherence` -- coherence and random errors of the frequency responses of one analysis window.
* :mod:`.ideal` -- The ideal 3-2-1-1 and its least-squares fit to a piloted input (DESIGN.md §4, the paper's Appendix A).
* :mod:`.quality` -- input spectral quality of piloted 3-2-1-1 segments (DESIGN.md §4, the paper's Appendix A).
* :mod:`.margins` -- gain and phase margins of the broken loop beta (DESIGN.md §2).
* :mod:`.robust` -- modern margins beside the classical ones: the symmetric disk margin and the delay margin.
* :mod:`.intervals` -- confidence intervals of model-based margins: parameter covariance through the exact margins.
* :mod:`.lti` -- margins of any python-control system, in this project's terms (:class:`~.margins.Margins`).
* :mod:`.method_results` -- what an estimation method returns for one segment: plain data, no numerics.
* :mod:`.fitting` -- the fits' residuals and their finite-difference Jacobian, evaluated for many parameter vectors at once.
* :mod:`.methods` -- Methods I, II and III of the paper (DESIGN.md §3).
* :mod:`.prior` -- Method IV's prior and bounds: the design table as a prior, never a box (issue 23).
* :mod:`.weights` -- Method IV's noise weights: each bin's 2x2 noise covariance of (q, Nz), measured from a fit's residuals.
* :mod:`.structure` -- does the fitted model hold the data?  A whiteness test of a fit's residuals across frequency.
* :mod:`.method_iv` -- Method IV, the product's estimator: the closed-loop responses from P1, weighted by the noise in each bin.
* :mod:`.all_methods` -- all four estimation methods on one segment: :data:`METHODS` and :func:`run_methods`.
* :mod:`.qualify` -- qualifying an estimate by what the data could support (beyond the method's own status).
* :mod:`.verdict` -- verdicts: is a test point cleared against the requirement?.
"""

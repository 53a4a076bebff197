"""Methods: the estimators of a segment's loop from its spectra.

* :mod:`.results` -- what a method returns (its margins, fit, identified model);
* :mod:`.fitting` -- the fits' residuals and Jacobians for many parameter vectors;
* :mod:`.paper` -- Methods I, II and III of the paper (DESIGN.md §3);
* :mod:`.prior` -- Method IV's prior and bounds (the design table as a prior);
* :mod:`.closed_loop` -- Method IV's model: the closed-loop Q and NZ predicted from P1;
* :mod:`.weights` -- Method IV's noise weights, from a fit's residuals;
* :mod:`.structure` -- the whiteness test of a fit's residuals (does the model hold?);
* :mod:`.method_iv` -- Method IV, the product's estimator;
* :mod:`.run_all` -- Methods I-IV on one segment, in order.
"""

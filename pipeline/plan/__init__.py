"""Test planning (``margins plan``): which 3-2-1-1 to fly at a test point, and how precisely it will measure
the margins, before the flight (docs/plan.md).

* :mod:`.points` -- the test points to plan: the points file (CSV) and its checks;
* :mod:`.noise` -- the noise model: a 2x2 (q, Nz) density per frequency, the default or the campaign's own;
* :mod:`.bound` -- the Cramér–Rao bound of Method IV's margins for a planned manoeuvre, n manoeuvres fused;
* :mod:`.card` -- a test point's card: the recommended pulse width and amplitude, the expected half-widths;
* :mod:`.table` -- the cards' words: ``plan.csv`` and the console;
* :mod:`.cli` -- ``margins plan``: the cards printed and ``plan.csv`` (the HTML and PDF cards: :mod:`pipeline.report.plan`).

Numerical only: nothing here plots or renders (the report's floor draws the cards).
"""

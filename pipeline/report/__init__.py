"""The flight report and the campaign overview page: figures, HTML, PDF (they only draw what results hold).

* :mod:`.style` -- the figures' look and the small helpers every figure uses.
* :mod:`.fig_signals` -- figures of signals and spectra (Figs. 1, A1, 6, 7, 8).
* :mod:`.fig_nichols` -- the Nichols charts (Figs. 4, 5, 9, 10).
* :mod:`.fig_campaign` -- the overview's figures: the envelope, the margins against the flight condition.
* :mod:`.figures` -- the report's figures, drawn from the typed results.
* :mod:`.render` -- draw every figure of a flight and write it as PNG.
* :mod:`.front` -- page 1: the title block and the stored verdict.
* :mod:`.view` -- what the report's tables show, read from the results.
* :mod:`.env` -- the pages' Jinja2 environment (templates, autoescape, number filters) and stylesheets.
* :mod:`.pdf` -- HTML to PDF through WeasyPrint (the same HTML, its print stylesheet).
* :mod:`.html` -- the per-flight report: one self-contained HTML file and the same as PDF.
* :mod:`.overview` -- the campaign overview page, ``OUT/index.html`` and ``OUT/index.pdf``.
* :mod:`.plan` -- ``margins plan``'s test cards, ``OUT/plan.html`` and ``OUT/plan.pdf``.
"""

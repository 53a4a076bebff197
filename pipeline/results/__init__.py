"""The typed, versioned results, and the files made from them (no computing, no formatting for pages).

* :mod:`.types` -- building blocks: numbers, arrays, responses, margins, status entries.
* :mod:`.quality` -- records of a segment's labelling and input quality.
* :mod:`.schema` -- the typed results of one flight: what ``results.json`` holds (``FlightResults``).
* :mod:`.fmt` -- number formatting in one place: margins.csv, results.json and the report agree.
* :mod:`.build` -- results records from the estimation's objects (the one place that converts them).
* :mod:`.table` -- ``margins.csv``, derived from the results.
* :mod:`.io` -- ``results.json``: write, read back (refusing other schema versions), its JSON Schema.
* :mod:`.doc` -- ``docs/results.md`` generated from the schema itself.
* :mod:`.campaign` -- the campaign's stored verdict, ``campaign.json``, from the flights' stored verdicts.
* :mod:`.noise` -- the campaign's noise model, ``noise.json``: Method IV's measured noise of every test point.
* :mod:`.overview` -- the campaign overview's model, read from ``campaign.csv`` and ``campaign.json``.
"""

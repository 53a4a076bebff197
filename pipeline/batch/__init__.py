"""A campaign: every flight of a directory, incrementally, locally or on Dask (``margins campaign``).

* :mod:`.executors` -- where the flights run: this process, a local process pool, or a Dask cluster.
* :mod:`.progress` -- the campaign's progress: a tqdm bar on a terminal, one plain line per flight otherwise.
* :mod:`.records` -- what a campaign keeps beside the flights: the lock, ``campaign.csv`` / ``.parquet`` / ``.json``.
* :mod:`.campaign` -- the campaign itself: plan (what changed), run, publish the table and the overview.
"""

"""Fusion: one estimate with its interval from several manoeuvres flown at one flight condition.

Estimation over results (the rows of ``margins.csv`` / ``campaign.csv`` and the typed results), not campaign
execution; its settings table, ``[fusion]``, is :class:`pipeline.estimate.config.FusionConfig`.

* :mod:`.rows` -- the manoeuvres' estimates read from ``campaign.csv``-style rows.
* :mod:`.fuse` -- same-condition grouping and inverse-variance fusion (widened by the Birge ratio).
* :mod:`.table` -- fused points as ``campaign.csv`` rows, with their verdicts.
* :mod:`.flight` -- one flight's fused estimates (``results.json``'s ``fused``).
"""

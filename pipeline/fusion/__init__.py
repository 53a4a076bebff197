"""Fusion: one estimate with its interval from several manoeuvres flown at one flight condition.

Estimation over results (the rows of ``margins.csv`` / ``campaign.csv`` and the typed results), not campaign
execution; in stage order:

* :mod:`~pipeline.fusion.rows`: the manoeuvres' estimates read from ``campaign.csv``-style rows;
* :mod:`~pipeline.fusion.fuse`: same-condition grouping and inverse-variance fusion (widened by the Birge ratio);
* :mod:`~pipeline.fusion.table`: fused points as ``campaign.csv`` rows, with their verdicts;
* :mod:`~pipeline.fusion.flight`: one flight's fused estimates (``results.json``'s ``fused``).

Its settings table, ``[fusion]``, is :class:`pipeline.estimate.config.FusionConfig`.
"""

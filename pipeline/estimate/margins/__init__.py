"""Margins: of a loop, a frequency response or any python-control system, with their intervals.

* :mod:`.classical` -- gain and phase margins, every crossing, the exclusion zone;
* :mod:`.robust` -- the disk margin and the delay margin;
* :mod:`.intervals` -- confidence intervals of model-based margins (delta method);
* :mod:`.lti` -- :func:`stability_margins` of any python-control system.

Below :mod:`pipeline.estimate.methods`, which computes each method's margins with them.
"""

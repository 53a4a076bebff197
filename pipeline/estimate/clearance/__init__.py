"""Clearance: what the data could support, and the verdict against the requirement.

* :mod:`.qualifiers` -- the qualifiers of an estimate (extrapolated, table edge, ...);
* :mod:`.verdict` -- the one rule of the verdict at every level (estimate, test
  point, fused point, flight, campaign).
"""

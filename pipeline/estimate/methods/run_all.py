"""All four estimation methods on one segment: :data:`METHODS` and :func:`run_methods`.

Methods I-III, the paper's, are :mod:`pipeline.estimate.methods.paper`; Method IV, the product's, is
:mod:`pipeline.estimate.methods.method_iv`.  This module, above both, runs them in order on a segment's spectra
(:func:`pipeline.estimate.methods.paper.segment_spectra`), each part timed (:mod:`pipeline.estimate.timing`).
"""
from __future__ import annotations

from ...model.aircraft import Aircraft, ShortPeriod
from ..config import MethodConfig
from .method_iv import method_iv
from .results import MethodResult
from .paper import Spectra, method_i, method_ii, method_iii
from ..timing import timed

#: The paper's methods and the product's own (Method IV, :mod:`pipeline.estimate.methods.method_iv`), in
#: order: the rows of margins.csv per source.
METHODS: tuple[str, ...] = ("I", "II", "III", "IV")


def run_methods(sp: Spectra, aircraft: Aircraft, *, x0: ShortPeriod, gear_down: bool, mach: float, alt_ft: float,
                config: MethodConfig = MethodConfig(), general_table: bool = True) -> list[MethodResult]:
    """Methods I-IV (:data:`METHODS`) on one segment's spectra (:func:`~pipeline.estimate.methods.paper.segment_spectra`)
    at the segment's condition.

    ``general_table``: Method IV may fit about the aircraft file's general Nz table (False for data flown by the
    paper's table itself, as the replay is: its structure is the paper's)."""
    cond = dict(x0=x0, gear_down=gear_down, mach=mach, alt_ft=alt_ft, config=config)
    with timed("I"):
        out = [method_i(sp, config)]
    with timed("II"):
        out.append(method_ii(sp, aircraft, gear_down, config, mach=mach, alt_ft=alt_ft))
    with timed("III"):
        out.append(method_iii(sp, aircraft, **cond))
    with timed("IV"):
        out.append(method_iv(sp, aircraft, **cond, general_table=general_table))
    return out


__all__ = ["METHODS", "run_methods"]

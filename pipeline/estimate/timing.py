"""Where a segment's estimation time goes: exclusive wall time per part (Methods I-IV, intervals, disk/delay).

``with collect() as t:`` gathers, into the dict ``t``, the seconds spent in each ``with timed(name):``
block run meanwhile (in this thread), each part's own time only: a part nested in another (the
intervals inside Method III) is not counted in its parent.  Outside ``collect`` the blocks cost
two clock reads.  ``benchmarks/speed.py`` reports the per-segment medians
(:attr:`pipeline.analyse.SegmentOutcome.timings_s`).
"""
from __future__ import annotations

import contextlib
import threading
import time

_state = threading.local()


@contextlib.contextmanager
def collect():
    """Collect the parts' exclusive times into a new dict (yielded)."""
    prev = getattr(_state, "sink", None), getattr(_state, "stack", None)
    _state.sink, _state.stack = {}, []
    try:
        yield _state.sink
    finally:
        _state.sink, _state.stack = prev


@contextlib.contextmanager
def timed(name: str):
    """Count the block's wall time, less that of the parts nested in it, under ``name``."""
    sink = getattr(_state, "sink", None)
    if sink is None:
        yield
        return
    stack = _state.stack
    stack.append(0.0)  # time taken by the nested parts
    t0 = time.perf_counter()
    try:
        yield
    finally:
        dt = time.perf_counter() - t0
        nested = stack.pop()
        sink[name] = sink.get(name, 0.0) + dt - nested
        if stack:
            stack[-1] += dt


__all__ = ["collect", "timed"]

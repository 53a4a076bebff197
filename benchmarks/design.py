"""Design: the packaged aircraft (``configs/aircraft/lca-like.toml``) against its requirement over its whole
declared envelope, on a fine Mach x altitude grid.

A property of the shipped aircraft file rather than of the code, and ~3800 linear-model margin evaluations
(~25 s), so it lives here; ``tests/model/test_schedule.py`` runs the same check on coarser grids.  Each grid
point's broken loop (the gain-scheduled law on the table's airframe) must be closed-loop stable with
GM >= 6 dB, GM- <= -6 dB and PM >= 45 deg.
"""
from __future__ import annotations

import time
from pathlib import Path

from .campaign import _load, _row  # the benchmarks' one table-row and load-average format

ROOT = Path(__file__).resolve().parents[1]
ADIR = ROOT / "configs" / "aircraft"
#: the requirement the packaged design was made to (the settings' default [requirement])
REQ = dict(gm_db=6.0, gm_lower_db=-6.0, pm_deg=45.0)


def envelope_check(aircraft, n_mach: int, n_alt: int, req: dict = REQ) -> tuple[int, list[tuple]]:
    """``(points checked, points that miss)`` of ``aircraft``'s linear-model margins over an ``n_mach`` x ``n_alt``
    grid of each undercarriage configuration's declared envelope; a miss is ``(gear_down, mach, alt_ft, gm_db,
    gm_lower_db, pm_deg, closed_loop_stable)``."""
    from pipeline.estimate.margins.classical import loop_margins
    from pipeline.model.loop import broken_loop

    bad, n = [], 0
    for gd in (False, True):
        for m, h in aircraft.envelope(gd).grid(n_mach, n_alt):
            lm = loop_margins(broken_loop(aircraft, aircraft.model_at(m, h, gd), gd, mach=m, alt_ft=h), zone=None,
                              n_grid=800)
            n += 1
            if not (lm.closed_loop_stable is True and lm.gm_db >= req["gm_db"]
                    and lm.gm_lower_db <= req["gm_lower_db"] and lm.pm_deg >= req["pm_deg"]):
                bad.append((gd, m, h, lm.gm_db, lm.gm_lower_db, lm.pm_deg, lm.closed_loop_stable))
    return n, bad


def run_design(results: Path, *, n_mach: int = 46, n_alt: int = 41) -> str:
    """The table (also written to ``results/design.md``)."""
    from pipeline.io.aircraft_file import load_aircraft

    t0 = time.perf_counter()
    n, bad = envelope_check(load_aircraft("lca-like", ADIR), n_mach, n_alt)
    lines = [f"Design: lca-like over its declared envelope, {n_mach} x {n_alt} grid per undercarriage "
             f"configuration (load {_load()}, {time.perf_counter() - t0:.1f} s).", "",
             "| check | value | target | result |", "|---|---|---|---|",
             _row("grid points meeting GM >= 6 dB, GM- <= -6 dB, PM >= 45 deg, stable", f"{n - len(bad)} of {n}",
                  "all", not bad)]
    lines += [f"- misses: gear {'down' if b[0] else 'up'}, Mach {b[1]:.3f}, {b[2]:.0f} ft: GM {b[3]:.2f} dB, "
              f"GM- {b[4]:.2f} dB, PM {b[5]:.1f} deg, stable {b[6]}" for b in bad[:20]]
    text = "\n".join(lines) + "\n"
    (results / "design.md").write_text(text)
    return text

"""``margins plan``'s words: ``plan.csv`` (its rows and bytes) and a card on the console.

``plan.csv`` has one row per test point x manoeuvres fused (1, 2, 3), the columns :data:`PLAN_COLUMNS`, the
margins with the decimals of ``margins.csv`` (:mod:`pipeline.results.fmt`), the manoeuvre with 3 and the
half-widths with 2; the same cards give the same bytes.
"""
from __future__ import annotations

import csv
import io
import math

from ..results import fmt
from .card import TestCard

#: plan.csv's columns, in order: one row per test point x manoeuvres fused (1, 2, 3)
PLAN_COLUMNS = ("mach", "alt_ft", "gear_down", "pulse_width_s", "amplitude", "n", "gm_db", "gm_lower_db", "pm_deg",
                "gm_db_half", "gm_lower_db_half", "pm_deg_half", "noise_source")
#: decimals of the columns fmt does not know: the manoeuvre and the half-widths
_DECIMALS = {"pulse_width_s": 3, "amplitude": 3, "gm_db_half": 2, "gm_lower_db_half": 2, "pm_deg_half": 2}


def _d(x: float, name: str) -> str:
    return fmt.number(x, name) if name not in _DECIMALS else ("NaN" if math.isnan(x) else f"{x:.{_DECIMALS[name]}f}")


def plan_rows(cards) -> list[dict[str, str]]:
    """plan.csv's rows (text, :data:`PLAN_COLUMNS`): per card, one row per number of manoeuvres fused."""
    rows = []
    for c in cards:
        p = c.point
        for h in c.half:
            v = {"mach": p.mach, "alt_ft": p.alt_ft, "gear_down": p.gear_down, "pulse_width_s": c.pulse_width_s,
                 "amplitude": c.amplitude, "n": h.n, "gm_db": c.gm_db, "gm_lower_db": c.gm_lower_db,
                 "pm_deg": c.pm_deg, "gm_db_half": h.gm_db_half, "gm_lower_db_half": h.gm_lower_db_half,
                 "pm_deg_half": h.pm_deg_half}
            rows.append({k: _d(x, k) if not isinstance(x, (bool, int)) else fmt.number(x) for k, x in v.items()}
                        | {"noise_source": c.noise_label})
    return rows


def plan_csv(cards) -> bytes:
    """plan.csv's bytes: the same cards give the same bytes (fixed decimals, ``\\n`` line ends)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=PLAN_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(plan_rows(cards))
    return buf.getvalue().encode("utf-8")


def _pm(x: float, name: str, unit: str) -> str:
    """``±0.20 dB``; ``none`` where the loop has no such margin."""
    return "none" if math.isnan(x) else f"±{_d(x, name)}{unit}"


def _margin(x: float) -> str:
    """A lower gain margin on the console: ``-12.10 dB``, or ``none`` where the loop has none."""
    return "none" if math.isnan(x) else f"{fmt.number(x, 'gm_db')} dB"


def card_lines(card: TestCard, index: int) -> list[str]:
    """The card on the console: a few lines in the report's words."""
    p, h = card.point, card.half
    gear = "gear down" if p.gear_down else "gear up"
    fused = "; ".join(f"{x.n}: GM {_pm(x.gm_db_half, 'gm_db', ' dB')}, GM− {_pm(x.gm_lower_db_half, 'gm_db', ' dB')}, "
                      f"PM {_pm(x.pm_deg_half, 'pm_deg', '°')}" for x in h)
    out = [f"test point {index} (row {p.row}): Mach {fmt.number(p.mach, 'mach')}, {fmt.number(p.alt_ft, 'alt_ft')} ft, "
           f"{gear}",
           f"  design table: GM {fmt.number(card.gm_db, 'gm_db')} dB, GM− {_margin(card.gm_lower_db)}, "
           f"PM {fmt.number(card.pm_deg, 'pm_deg')}°",
           f"  fly: 3-2-1-1 with T = {_d(card.pulse_width_s, 'pulse_width_s')} s ({card.pulse_rule.split(':')[0]}), "
           f"amplitude {_d(card.amplitude, 'amplitude')} stick units ({card.amplitude_rule})",
           f"  expected 95 % half-widths, manoeuvres fused {fused}",
           f"  noise: {_noise_words(card)}"]
    return out + [f"  note: {n}" for n in card.notes]


def _noise_words(card: TestCard) -> str:
    """The noise model in a few words: the measured points, the default (and whether without turbulence), or why
    the default (no near point)."""
    if card.noise_label.startswith("measured"):
        return card.noise_label.replace("measured: ", "measured at ")
    if card.noise_source.startswith("default"):
        return card.noise_label + (" (the simulator's sensor noise and light turbulence, docs/plan.md)"
                                   if card.noise_label == "default" else ": " + card.noise_source.split("without turbulence: ")[-1])
    return "default: " + card.noise_source.split(";")[0]


__all__ = ["PLAN_COLUMNS", "plan_rows", "plan_csv", "card_lines"]

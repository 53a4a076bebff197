"""Generate ``benchmarks/aircraft/alt-60hz.toml`` and ``benchmarks/aircraft/alt-campaign.toml``.

A second, synthetic aircraft configuration for the benchmarks, one the estimators were
not tuned on.  It keeps the airframe of ``configs/aircraft/lca-like.toml`` (the
``[model.*]`` short-period tables, ``[bounds]``, ``[stick_filter]``, ``[sensor]``,
``[envelope.*]`` and ``[schedule.*]`` tables, copied verbatim) and changes the
flight-control system around it:

* FCS at 60 Hz instead of 80 Hz;
* computation delay 0.021 s (1.26 frames: a fractional delay) instead of 0.008 s;
* elevon actuator 2nd order 12 Hz, zeta 0.6 (lca-like: 10 Hz, zeta 0.7);
* other controllers, written as continuous (``domain = "s"``) paths that the pipeline
  maps to z with Tustin at the FCS rate (``TransferFunction.discrete``):

  - gear up:   C_q  = kq  w3^2 / (s^2 + 2 z3 w3 s + w3^2)                  (3 Hz, zeta 0.6 filter)
               C_nz = knz (s + ki) / s * w3^2 / (s^2 + 2 z3 w3 s + w3^2)
  - gear down: C_q  = kq  (T1 s + 1) / (T2 s + 1) * w5 / (s + w5)          (lead-lag, 5 Hz 1st-order lag)
               C_nz = knz (s + ki) / s * w5^2 / (s^2 + 2 z5 w5 s + w5^2)   (5 Hz, zeta 0.7 accelerometer filter)

  with the gains of ``GAINS`` (lca-like: kq 0.20 / 0.24, knz 0.5 / 1.3, ki 0.5 / 1.2 and a
  4 Hz, zeta 0.5 second-order filter on every path).

Both configurations have controllers with the same number of states (2 on q, 3 on Nz), as the
simulator requires: it carries the controller state over from block to block, across gear changes
(``pipeline/sim/closed_loop.py``, ``LoopState.xc``), and fails with a matmul shape error otherwise.
The script checks this.

The campaign is ``configs/campaign/default.toml`` (the same twelve test points) with
``aircraft = "alt-60hz"``.

Check: at every test point of the campaign the exact sampled-data margins of the nominal
design model (``broken_loop`` + ``loop_margins``, the scheduled law at the point) must give a
stable closed loop, gm >= 6.5 dB, gm_lower <= -6.5 dB and pm >= 40 deg.  The script prints the
table and exits non-zero (writing nothing, unless ``--force``) if any point misses.

Usage (from the repository root): ``.venv/bin/python benchmarks/aircraft/make_alt.py [--force]``
"""
from __future__ import annotations

import math
import re
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from pipeline.estimate.margins.classical import loop_margins  # noqa: E402
from pipeline.io.aircraft_file import load_aircraft  # noqa: E402
from pipeline.model.loop import broken_loop  # noqa: E402

SRC_AIRCRAFT = ROOT / "configs" / "aircraft" / "lca-like.toml"
SRC_CAMPAIGN = ROOT / "configs" / "campaign" / "default.toml"
OUT_DIR = Path(__file__).resolve().parent
NAME = "alt-60hz"
OUT_AIRCRAFT = OUT_DIR / f"{NAME}.toml"
OUT_CAMPAIGN = OUT_DIR / "alt-campaign.toml"

FS = 60.0  # FCS rate, Hz
DELAY = 0.021  # computation delay, s (1.26 frames at 60 Hz)
ACT_HZ, ACT_ZETA = 12.0, 0.6  # elevon actuator, 2nd order
FILT_UP_HZ, FILT_UP_ZETA = 3.0, 0.6  # gear up: 2nd-order filter on both paths
LAG_DOWN_HZ = 5.0  # gear down: 1st-order lag on the q path
NZF_DOWN_HZ, NZF_DOWN_ZETA = 5.0, 0.7  # gear down: 2nd-order filter on the Nz path
GAINS = {
    # kq deg/(deg/s), knz deg/g, ki 1/s (Nz integral: knz (s + ki)/s)
    "gear_up": dict(kq=0.18, knz=0.45, ki=0.7),
    # T1, T2 s: the q-path lead-lag (T1 s + 1)/(T2 s + 1)
    "gear_down": dict(kq=0.22, T1=0.15, T2=0.06, knz=1.5, ki=1.0),
}
REQUIREMENT = dict(gm_db=6.5, gm_lower_db=-6.5, pm_deg=40.0)

# tables of lca-like.toml replaced here; every other table is copied verbatim
REPLACED = re.compile(r"^(aircraft|fcs|actuator|controller(\..*)?)$")


def _f(v) -> str:
    return repr(float(v))


def _arr(a) -> str:
    return "[" + ", ".join(_f(x) for x in a) + "]"


def actuator() -> tuple[list[float], list[float]]:
    wa = 2 * math.pi * ACT_HZ
    return [wa * wa], [1.0, 2 * ACT_ZETA * wa, wa * wa]


def controllers() -> dict[str, dict[str, tuple[list[float], list[float], str]]]:
    """``{config: {"q": (num, den, comment), "nz": (...)}}``, s-domain coefficients (descending powers)."""
    out = {}
    g = GAINS["gear_up"]
    w = 2 * math.pi * FILT_UP_HZ
    F = [1.0, 2 * FILT_UP_ZETA * w, w * w]
    out["gear_up"] = {
        "q": ([g["kq"] * w * w], F,
              f"kq={g['kq']} deg/(deg/s) through a {FILT_UP_HZ} Hz, zeta {FILT_UP_ZETA} filter"),
        "nz": (list(np.polymul([g["knz"], g["knz"] * g["ki"]], [w * w])), list(np.polymul(F, [1.0, 0.0])),
               f"knz={g['knz']} deg/g, integral {g['ki']}/s, {FILT_UP_HZ} Hz zeta {FILT_UP_ZETA} filter"),
    }
    g = GAINS["gear_down"]
    w = 2 * math.pi * LAG_DOWN_HZ
    wn = 2 * math.pi * NZF_DOWN_HZ
    Fn = [1.0, 2 * NZF_DOWN_ZETA * wn, wn * wn]
    out["gear_down"] = {
        "q": ([g["kq"] * g["T1"] * w, g["kq"] * w], list(np.polymul([g["T2"], 1.0], [1.0, w])),
              f"kq={g['kq']} deg/(deg/s), lead-lag ({g['T1']} s + 1)/({g['T2']} s + 1), {LAG_DOWN_HZ} Hz 1st-order lag"),
        "nz": (list(np.polymul([g["knz"], g["knz"] * g["ki"]], [wn * wn])), list(np.polymul(Fn, [1.0, 0.0])),
               f"knz={g['knz']} deg/g, integral {g['ki']}/s, {NZF_DOWN_HZ} Hz zeta {NZF_DOWN_ZETA} filter"),
    }
    return out


def sections(text: str) -> tuple[list[str], list[tuple[str, list[str]]]]:
    """The preamble lines and ``[(table name, lines)]`` of a TOML text (a table's lines start at its header)."""
    pre, out = [], []
    for line in text.splitlines():
        m = re.match(r"^\[\[?([A-Za-z0-9_.\-]+)\]\]?\s*$", line)
        if m:
            out.append((m.group(1), [line]))
        elif out:
            out[-1][1].append(line)
        else:
            pre.append(line)
    return pre, out


def aircraft_text() -> str:
    src = SRC_AIRCRAFT.read_text(encoding="utf-8")
    _, secs = sections(src)
    ctl = controllers()
    an, ad = actuator()
    L = [f"# {NAME}: a SYNTHETIC benchmark configuration, not a real aircraft.",
         "# Generated by benchmarks/aircraft/make_alt.py from configs/aircraft/lca-like.toml; do not edit by hand.",
         "# Same airframe as lca-like ([model.*] tables, [bounds], [stick_filter], [sensor], [envelope.*] and",
         "# [schedule.*] copied verbatim); what differs is the flight-control system, which the estimators were not",
         f"# tuned on: FCS {FS:g} Hz (lca-like 80 Hz), delay {DELAY} s = {DELAY * FS:.2f} frames (lca-like 0.008 s),",
         f"# actuator {ACT_HZ:g} Hz zeta {ACT_ZETA} (lca-like 10 Hz zeta 0.7), and other controllers given in s (Tustin at",
         "# the FCS rate by the pipeline): gear up a 3 Hz 2nd-order filter on both paths, gear down a q-path lead-lag",
         "# with a 5 Hz 1st-order lag and a 5 Hz 2nd-order Nz filter; other q and Nz gains and Nz integral gains",
         "# (see each path's comment).",
         "# Units: q deg/s, Nz g, elevon and P1/P2 deg, time s, frequencies rad/s in the s-domain coefficients.",
         "",
         "[aircraft]",
         'title = "alt-60hz: synthetic benchmark configuration (lca-like airframe, 60 Hz FCS, other control law)"',
         'notes = "Generated by benchmarks/aircraft/make_alt.py. Not tuned against by the estimators."',
         "",
         "[fcs]",
         f"sample_rate_hz = {_f(FS)}",
         f"delay_s = {_f(DELAY)}",
         ""]
    kept = [(n, lines) for n, lines in secs if not REPLACED.match(n)]
    # sensor first, as in the source, then the new actuator and controllers, then the rest
    for n, lines in kept:
        if n == "sensor":
            L += lines
    L += ["[actuator]",
          f"# elevon actuator: 2nd order, {ACT_HZ} Hz, zeta {ACT_ZETA}; deg/deg",
          'domain = "s"', f"num = {_arr(an)}", f"den = {_arr(ad)}", ""]
    for cfg in ("gear_up", "gear_down"):
        for path in ("q", "nz"):
            num, den, comment = ctl[cfg][path]
            L += [f"[controller.{cfg}.{path}]",
                  f"# {comment}; continuous, Tustin at {FS:g} Hz by the pipeline; negative feedback (DESIGN.md 2)",
                  'domain = "s"', f"num = {_arr(num)}", f"den = {_arr(den)}", ""]
    for n, lines in kept:
        if n != "sensor":
            L += lines
    return "\n".join(L).rstrip("\n") + "\n"


def campaign_text() -> str:
    src = SRC_CAMPAIGN.read_text(encoding="utf-8")
    pre, _ = sections(src)
    body = src.splitlines()[len(pre):]
    L = ["# Benchmark campaign for the synthetic alt-60hz aircraft (benchmarks/aircraft/alt-60hz.toml).",
         "# Generated by benchmarks/aircraft/make_alt.py: a copy of configs/campaign/default.toml (the same twelve",
         "# test points of the paper's Table 1 and the same [simulator] settings) with aircraft = \"alt-60hz\".",
         f'aircraft = "{NAME}"', ""]
    n = 0
    for line in pre:
        if re.match(r"^\s*aircraft\s*=", line):
            n += 1
    if n != 1:
        raise SystemExit(f"{SRC_CAMPAIGN}: expected one top-level 'aircraft =' line, found {n}")
    return "\n".join(L + body).rstrip("\n") + "\n"


def check_copy(text: str) -> None:
    """The copied tables must be identical to the source's (as parsed)."""
    new, old = tomllib.loads(text), tomllib.loads(SRC_AIRCRAFT.read_text(encoding="utf-8"))
    for key in ("sensor", "stick_filter", "model", "bounds", "schedule", "envelope", "channels"):
        if new.get(key) != old.get(key):
            raise SystemExit(f"internal error: table [{key}] differs from {SRC_AIRCRAFT}")


def same_controller_order(ac) -> bool:
    """The simulator carries the controller state across gear changes: both configurations need equal orders."""
    order = {c: tuple(len(getattr(ctl, p).discrete(ac.dt).den) - 1 for p in ("q", "nz"))
             for c, ctl in ac.controllers.items()}
    ok = order["gear_up"] == order["gear_down"]
    print(f"controller orders (q, nz): gear_up {order['gear_up']}, gear_down {order['gear_down']}"
          f"{'' if ok else ' -> MISMATCH (the simulator needs equal orders)'}")
    return ok


def margin_table(aircraft_path: Path, campaign: dict) -> bool:
    ac = load_aircraft(aircraft_path)
    ok_all = same_controller_order(ac)
    print(f"{'segment':9s} {'gear':4s} {'mach':>6s} {'alt_ft':>7s} {'f_q':>5s} {'f_nz':>5s} {'gm_dB':>6s} "
          f"{'wpc_Hz':>6s} {'gml_dB':>7s} {'wpcl_Hz':>7s} {'pm_deg':>6s} {'wgc_Hz':>6s} stable  ok")
    for s in campaign["segment"]:
        gd, M, h = bool(s["gear_down"]), float(s["mach"]), float(s["alt_ft"])
        sp = ac.model_at(M, h, gd)
        m = loop_margins(broken_loop(ac, sp, gd, mach=M, alt_ft=h), zone=None)
        sched = ac.schedules.get(ac.config(gd))
        fq, fn = sched.at(M, h) if sched is not None else (1.0, 1.0)
        ok = (m.closed_loop_stable is True and math.isfinite(m.gm_db) and m.gm_db >= REQUIREMENT["gm_db"]
              and math.isfinite(m.gm_lower_db) and m.gm_lower_db <= REQUIREMENT["gm_lower_db"]
              and math.isfinite(m.pm_deg) and m.pm_deg >= REQUIREMENT["pm_deg"])
        ok_all &= ok
        print(f"{s['name']:9s} {'down' if gd else 'up':4s} {M:6.3f} {h:7.0f} {fq:5.2f} {fn:5.2f} {m.gm_db:6.2f} "
              f"{m.wpc_hz:6.2f} {m.gm_lower_db:7.2f} {m.wpc_lower_hz:7.3f} {m.pm_deg:6.2f} {m.wgc_hz:6.2f} "
              f"{m.closed_loop_stable!s:7s} {'yes' if ok else 'NO'}")
    print(f"requirement: stable, gm >= {REQUIREMENT['gm_db']} dB, gm_lower <= {REQUIREMENT['gm_lower_db']} dB, "
          f"pm >= {REQUIREMENT['pm_deg']} deg -> {'met at every point' if ok_all else 'MISSED'}")
    return ok_all


def main() -> int:
    load_aircraft(SRC_AIRCRAFT)  # the source must itself be valid
    text, ctext = aircraft_text(), campaign_text()
    check_copy(text)
    campaign = tomllib.loads(ctext)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d) / OUT_AIRCRAFT.name
        tmp.write_text(text, encoding="utf-8")
        ok = margin_table(tmp, campaign)  # the check runs on the file exactly as it will be written
    if not ok and "--force" not in sys.argv:
        print("the design misses the requirement: nothing written (--force writes)", file=sys.stderr)
        return 1
    OUT_AIRCRAFT.write_text(text, encoding="utf-8")
    OUT_CAMPAIGN.write_text(ctext, encoding="utf-8")
    print(f"wrote {OUT_AIRCRAFT.relative_to(ROOT)} and {OUT_CAMPAIGN.relative_to(ROOT)}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

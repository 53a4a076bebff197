"""Generate ``configs/aircraft/lca-like.toml`` and ``configs/campaign/default.toml``.

How the synthetic design data were made (run once; the outputs are committed):

1. A physical short-period model of an unstable tailless delta (mass 8500 kg,
   wing 38.4 m^2, MAC 5 m, Iyy 50 000 kg m^2, ISA atmosphere) gives the
   dimensional derivatives Z_a, Z_d, M_a, M_q, M_d at each Mach and altitude, and
   from them the paper's parameters X = [K_q, z_th2, a, b, K_nz, z_h2, z_h3].
   The static instability Cm_a falls with Mach, as the aerodynamic centre of a
   delta moves aft, so the time to double stays within 0.3-0.8 s.
2. The controller (q and Nz paths, a 4 Hz structural/noise filter, Nz integral)
   is fixed per undercarriage state; the FCS runs at 80 Hz with an 8 ms delay.
3. The twelve test points of the paper's Table 1 are placed in the envelope
   (altitudes chosen as in its Fig. 1; Mach solved so that the physical model's
   gain margin is near the paper's Table 3 "Linear" value); then at each point
   two scale factors on (M_d, Z_d) and on M_q are solved so that the exact
   sampled-data linear-model margins equal Table 3's "Linear" GM and PM.
4. The grid tables are the physical model everywhere, corrected by the
   minimum-norm node change that makes bilinear interpolation reproduce the
   tuned parameters exactly at the twelve test points.

Usage: ``python scripts/design_aircraft.py`` (from the repository root).
"""
from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, fsolve

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeline.model.aircraft import (PARAM_NAMES, Aircraft, Bounds, Controller, ModelTable,  # noqa: E402
                               ShortPeriod, TransferFunction)
from pipeline.model.loop import broken_loop  # noqa: E402
from pipeline.estimate.margins import loop_margins  # noqa: E402
from pipeline.sim import isa as atmosphere  # noqa: E402

G = 9.80665
FS = 80.0
DELAY = 0.008
XS = 3.485
ACT_HZ, ACT_ZETA = 10.0, 0.7
FILT_HZ, FILT_ZETA = 4.0, 0.5
GAINS = {"gear_up": dict(kq=0.20, knz=0.50, ki=0.50), "gear_down": dict(kq=0.24, knz=1.3, ki=1.2)}
STICK = dict(gain=1.6, tau=0.1)  # deg of P1 per stick unit, first-order lag (s)
MASS_KG, WING_M2, MAC_M, IYY_KGM2 = 8500.0, 38.4, 5.0, 50000.0  # mass, wing area, MAC, pitch inertia
CMA_SCALE = 1.0  # scale of the static instability Cm_alpha(Mach)

MACH_GRID = {"gear_up": [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
             "gear_down": [0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5]}
ALT_GRID = {"gear_up": [0.0, 5000.0, 10000.0, 15000.0, 20000.0, 25000.0, 30000.0, 35000.0, 40000.0],
            "gear_down": [0.0, 2500.0, 5000.0, 7500.0, 10000.0, 12500.0, 15000.0]}

# altitude of each test point (ft), in the spirit of the paper's Fig. 1
ALTS = {"F6_seg1": 12000, "F6_seg2": 27000, "F7_seg1": 31000, "F7_seg2": 17000,
        "F7_seg3": 8000, "F7_seg4": 4000, "F8_seg1": 6000, "F8_seg2": 37000,
        "F8_seg3": 14000, "F8_seg4": 9500, "F8_seg5": 11000, "F10_seg1": 2000}


def physical(mach: float, alt_ft: float, gear_down: bool, s_ctl: float = 1.0, s_mq: float = 1.0) -> ShortPeriod:
    rho, a_s = atmosphere(alt_ft)
    V = mach * a_s
    qb = 0.5 * rho * V * V
    m, S, c, Iyy = MASS_KG, WING_M2, MAC_M, IYY_KGM2
    CLa = 3.5 + 0.8 * mach
    Cma = CMA_SCALE * (0.18 - 0.15 * mach)  # unstable, less so as the aerodynamic centre moves aft
    Cmq = -1.2
    CLd, Cmd = -0.6, 0.50
    if gear_down:
        Cma, Cmq, CLa = Cma - 0.01, -1.35, CLa + 0.15  # gear and slats: less unstable, more damping
    Za = -qb * S * CLa / (m * V)
    Zd = -qb * S * CLd / (m * V) * s_ctl
    Ma = qb * S * c * Cma / Iyy
    Mq = qb * S * c * c * Cmq / (2 * V * Iyy) * s_mq
    Md = qb * S * c * Cmd / Iyy * s_ctl
    a = -(Za + Mq)
    b = Za * Mq - Ma
    Kq = Md
    zth2 = (Ma * Zd - Za * Md) / Md
    Knz = -(V / G) * (math.pi / 180.0) * Zd
    z = np.sort(-np.roots([1.0, a + Za, b + Za * (Md / Zd - Mq)]).real)
    return ShortPeriod(Kq, zth2, a, b, Knz, float(z[0]), float(z[1]))


def controller(cfg: str) -> Controller:
    g = GAINS[cfg]
    wf = 2 * math.pi * FILT_HZ
    F = [1.0, 2 * FILT_ZETA * wf, wf * wf]
    q = TransferFunction((g["kq"] * wf * wf,), tuple(F), "s").discrete(1 / FS)
    nz = TransferFunction(tuple(np.polymul([g["knz"], g["knz"] * g["ki"]], [wf * wf])),
                          tuple(np.polymul([1.0, 0.0], F)), "s").discrete(1 / FS)
    return Controller(q, nz)


def actuator() -> TransferFunction:
    wa = 2 * math.pi * ACT_HZ
    return TransferFunction((wa * wa,), (1.0, 2 * ACT_ZETA * wa, wa * wa), "s")


def stick_filter() -> TransferFunction:
    return TransferFunction((STICK["gain"],), (STICK["tau"], 1.0), "s")


def aircraft_stub() -> Aircraft:
    ctl = {c: controller(c) for c in ("gear_up", "gear_down")}
    return Aircraft("lca-like", Path("lca-like.toml"), FS, DELAY, XS, actuator(), ctl, stick_filter(), {}, Bounds())


def margins_of(ac: Aircraft, sp: ShortPeriod, gear_down: bool):
    return loop_margins(broken_loop(ac, sp, gear_down), zone=None, n_grid=1500)


def bilinear_weights(grid_m, grid_a, mach, alt):
    i = int(np.clip(np.searchsorted(grid_m, mach) - 1, 0, len(grid_m) - 2))
    j = int(np.clip(np.searchsorted(grid_a, alt) - 1, 0, len(grid_a) - 2))
    tm = (mach - grid_m[i]) / (grid_m[i + 1] - grid_m[i])
    ta = (alt - grid_a[j]) / (grid_a[j + 1] - grid_a[j])
    w = np.zeros((len(grid_m), len(grid_a)))
    w[i, j], w[i + 1, j], w[i, j + 1], w[i + 1, j + 1] = (1 - tm) * (1 - ta), tm * (1 - ta), (1 - tm) * ta, tm * ta
    return w.ravel()


def main() -> None:
    ac = aircraft_stub()
    rows = list(csv.DictReader(open(ROOT / "tests" / "data" / "paper_tables.csv")))
    points = []
    for r in rows:
        seg, gd = r["segment"], r["gear"] == "down"
        gm_t, pm_t = -float(r["t3_gm_linear_db"]), float(r["t3_pm_linear_deg"])
        alt = ALTS[seg]
        mgrid = MACH_GRID["gear_down" if gd else "gear_up"]
        def f(M, alt=alt, gd=gd, gm_t=gm_t):
            m = margins_of(ac, physical(M, alt, gd), gd)
            return m.gm_db - gm_t if m.pm_deg > 30 else math.nan

        lo, hi = mgrid[0] + 0.02, mgrid[-1] - 0.02
        Ms = np.linspace(lo, hi, 41)
        vals = [f(M) for M in Ms]
        idx = [k for k in range(len(Ms) - 1) if np.sign(vals[k]) * np.sign(vals[k + 1]) < 0]
        if idx:
            mach = round(brentq(f, Ms[idx[-1]], Ms[idx[-1] + 1], xtol=1e-4), 3)
        else:
            mach = round(float(Ms[int(np.argmin(np.abs(vals)))]), 3)

        def res(s, mach=mach, alt=alt, gd=gd, gm_t=gm_t, pm_t=pm_t):
            m = margins_of(ac, physical(mach, alt, gd, s[0], s[1]), gd)
            return [m.gm_db - gm_t, (m.pm_deg - pm_t) / 5.0]

        s = fsolve(res, [1.0, 1.0], xtol=1e-10)
        sp = physical(mach, alt, gd, *s)
        m = margins_of(ac, sp, gd)
        print(f"{seg:9s} gear_down={gd!s:5s} M={mach:.3f} h={alt:6.0f} s_ctl={s[0]:.3f} s_mq={s[1]:.3f} "
              f"gm={m.gm_db:6.2f} (t {gm_t:6.2f}) pm={m.pm_deg:6.2f} (t {pm_t:6.2f}) "
              f"t2={sp.time_to_double_s:.2f}s b={sp.b:.2f}")
        points.append(dict(seg=seg, flight=int(r["flight"]), duration=float(r["duration_s"]), gd=gd,
                           mach=mach, alt=alt, sp=sp))

    tables = {}
    for cfg in ("gear_up", "gear_down"):
        gm_, ga_ = np.array(MACH_GRID[cfg]), np.array(ALT_GRID[cfg])
        base = {n: np.array([[getattr(physical(M, h, cfg == "gear_down"), n) for h in ga_] for M in gm_])
                for n in PARAM_NAMES}
        pts = [p for p in points if p["gd"] == (cfg == "gear_down")]
        W = np.array([bilinear_weights(gm_, ga_, p["mach"], p["alt"]) for p in pts])
        vals = {}
        for n in PARAM_NAMES:
            target = np.array([getattr(p["sp"], n) for p in pts])
            v0 = base[n].ravel()
            dv = W.T @ np.linalg.lstsq(W @ W.T, target - W @ v0, rcond=None)[0]
            vals[n] = (v0 + dv).reshape(base[n].shape)
        tables[cfg] = ModelTable(gm_, ga_, vals)

    # check: linear-model margins from the tables themselves
    ac_full = Aircraft("lca-like", Path("x"), FS, DELAY, XS, actuator(), ac.controllers, stick_filter(), tables, Bounds())
    for p in points:
        sp = ac_full.model_at(p["mach"], p["alt"], p["gd"])
        m = margins_of(ac_full, sp, p["gd"])
        print(f"check {p['seg']:9s} gm={m.gm_db:6.3f} pm={m.pm_deg:6.3f}")
    write_toml(ac_full)
    write_campaign(points)


def _fmt(v) -> str:
    return repr(float(v))


def _arr(a) -> str:
    return "[" + ", ".join(_fmt(x) for x in a) + "]"


def write_toml(ac: Aircraft) -> None:
    L = []
    L += ["# LCA-like unstable tailless delta: the project's synthetic design aircraft.",
          "# Generated by scripts/design_aircraft.py (see its docstring for how); contract: DESIGN.md section 5.",
          "# Units: q deg/s, Nz g, elevon and P1/P2 deg, time s, frequencies rad/s in the s-domain coefficients.",
          "", "[aircraft]", 'title = "LCA-like tailless delta (synthetic)"', "",
          "[fcs]", f"sample_rate_hz = {FS}", f"delay_s = {DELAY}", "",
          "[sensor]", "# accelerometer ahead of the CG, m (x_s of eq. 4)", f"nz_offset_m = {XS}", "",
          "[actuator]", f"# elevon actuator from rig tests: 2nd order, {ACT_HZ} Hz, zeta {ACT_ZETA}; deg/deg",
          f"num = {_arr(ac.actuator.num)}", f"den = {_arr(ac.actuator.den)}", ""]
    for cfg in ("gear_up", "gear_down"):
        c = ac.controllers[cfg]
        g = GAINS[cfg]
        for path, tf, what in (("q", c.q, f"kq={g['kq']} deg/(deg/s) through a {FILT_HZ} Hz filter"),
                               ("nz", c.nz, f"knz={g['knz']} deg/g, integral {g['ki']}/s, {FILT_HZ} Hz filter")):
            L += [f"[controller.{cfg}.{path}]", f"# {what}; Tustin at {FS} Hz; negative feedback (DESIGN.md 2)",
                  'domain = "z"', f"num = {_arr(tf.num)}", f"den = {_arr(tf.den)}", ""]
    L += ["[stick_filter]", f"# stick (unit) -> P1 (deg): gain {STICK['gain']} deg, first-order lag {STICK['tau']} s",
          'domain = "s"', f"num = {_arr(ac.stick_filter.num)}", f"den = {_arr(ac.stick_filter.den)}", ""]
    for cfg in ("gear_up", "gear_down"):
        t = ac.models[cfg]
        L += [f"[model.{cfg}]", "# rows: mach, columns: alt_ft", f"mach = {_arr(t.mach)}", f"alt_ft = {_arr(t.alt_ft)}"]
        for n in PARAM_NAMES:
            L.append(f"{n} = [")
            for row in t.values[n]:
                L.append("  " + _arr(np.round(row, 6)) + ",")
            L.append("]")
        L.append("")
    L += ["[bounds]", "# the paper's rules: 0.8 x0 .. 1.2 x0, and b0/3 - 3 .. b0/3 + 17",
          "lower_factor = 0.8", "upper_factor = 1.2", "b_scale = 0.3333333333333333",
          "b_lower_offset = -3.0", "b_upper_offset = 17.0", ""]
    out = ROOT / "configs" / "aircraft" / "lca-like.toml"
    out.write_text("\n".join(L), encoding="utf-8")
    print("wrote", out)


def write_campaign(points) -> None:
    L = ["# The default synthetic campaign: the paper's Table 1 (flights 6, 7, 8, 10; twelve 3-2-1-1 segments).",
         "# Generated by scripts/design_aircraft.py.  duration_s is the analysis window of Table 1.",
         'aircraft = "lca-like"', ""]
    for p in points:
        L += ["[[segment]]", f'name = "{p["seg"]}"', f"flight = {p['flight']}", f"duration_s = {p['duration']}",
              f"gear_down = {'true' if p['gd'] else 'false'}", f"mach = {p['mach']}", f"alt_ft = {float(p['alt'])}", ""]
    out = ROOT / "configs" / "campaign" / "default.toml"
    out.parent.mkdir(parents=True, exist_ok=True)
    keep = ""
    if out.is_file():  # the hand-written [simulator] table is kept as it is
        old = out.read_text(encoding="utf-8")
        i = old.find("\n# Simulator settings")
        keep = old[i:] if i >= 0 else ""
    out.write_text("\n".join(L) + keep, encoding="utf-8")
    print("wrote", out)


if __name__ == "__main__":
    main()

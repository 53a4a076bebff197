"""Generate ``configs/aircraft/lca-like.toml`` and ``configs/campaign/default.toml``.

How the synthetic design data were made (run once; the outputs are committed):

1. A physical short-period model of an unstable tailless delta (mass 8500 kg,
   wing 38.4 m^2, MAC 5 m, Iyy 50 000 kg m^2, ISA atmosphere) gives the
   dimensional derivatives Z_a, Z_d, M_a, M_q, M_d at each Mach and altitude, and
   from them the paper's parameters X = [K_q, z_th2, a, b, K_nz, z_h2, z_h3].
   The static instability Cm_a falls with Mach, as the aerodynamic centre of a
   delta moves aft, so the time to double stays within 0.3-0.8 s.
2. The controller (q and Nz paths, a 4 Hz structural/noise filter, Nz integral)
   has one set of reference gains per undercarriage state (``GAINS``); the FCS runs
   at 80 Hz with an 8 ms delay.  The reference gains are **gain-scheduled** on
   dynamic pressure, as a fly-by-wire law is, and the schedule is tabulated over
   Mach x altitude (``[schedule.<config>]``: factors f_q, f_nz on the q and Nz
   paths).  The law (``SCHEDULE``, q-bar in kPa, ISA):

       f_q  = min(1, (q_b / q)^p_b) * max(1, (q_a / q)^p_a)      less q gain at high q-bar,
                                                                  more at low q-bar
       f_nz = f_q * max(1, (q_n / q)^p_n)                         more Nz / integral at low q-bar,
                                                                  where the lower gain margin is short

   clamped to ``FACTOR_LIMITS``; f_q = 1 over the q-bar band of the test points.
3. The twelve test points of the paper's Table 1 are placed in the envelope
   (altitudes chosen as in its Fig. 1; Mach solved so that the physical model's
   gain margin with the reference gains is near the paper's Table 3 "Linear" value,
   which keeps the points where they were before the schedule); then at each point
   two scale factors on (M_d, Z_d) and on M_q are solved so that the exact
   sampled-data linear-model margins with the *scheduled* law equal Table 3's
   "Linear" GM and PM.
4. The grid tables are the physical model everywhere, corrected by the
   minimum-norm node change that makes bilinear interpolation reproduce the
   tuned parameters exactly at the twelve test points.
5. Check: the exact margins of the tables with the scheduled law on a fine grid
   over each declared envelope (``ENVELOPES``, written as ``[envelope.<config>]``)
   must meet +-6 dB / 45 deg with a stable closed loop (``REQUIREMENT``); the
   script prints the worst margins and fails if they do not.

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

from pipeline.model.aircraft import (PARAM_NAMES, Aircraft, Bounds, Controller, Envelope,  # noqa: E402
                                     GainSchedule, ModelTable, ShortPeriod, TransferFunction,
                                     dynamic_pressure_kpa)
from pipeline.model.loop import broken_loop  # noqa: E402
from pipeline.estimate.margins.classical import loop_margins  # noqa: E402
from pipeline.model.atmosphere import isa as atmosphere  # noqa: E402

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

# the q-bar schedule of step 2 (kPa): q_a, p_a (low-q-bar q-path boost), q_b, p_b (high-q-bar
# reduction), q_n, p_n (low-q-bar Nz-path boost); q_n = 0: none
SCHEDULE = {"gear_up": dict(qa=6.0, pa=1.5, qb=15.0, pb=1.0, qn=16.0, pn=1.5),
            "gear_down": dict(qa=8.0, pa=1.2, qb=13.0, pb=1.0, qn=0.0, pn=1.0)}
FACTOR_LIMITS = dict(q=(0.3, 2.5), nz_over_q=(1.0, 4.0))
# the declared flight envelopes (Mach, altitude ft, q-bar kPa)
ENVELOPES = {"gear_up": Envelope((0.3, 0.75), (0.0, 40000.0), (4.0, 30.0)),
             "gear_down": Envelope((0.25, 0.5), (0.0, 15000.0), (3.5, 18.0))}
REQUIREMENT = dict(gm_db=6.0, gm_lower_db=-6.0, pm_deg=45.0)

MACH_GRID = {"gear_up": [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
             "gear_down": [0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5]}
ALT_GRID = {"gear_up": [0.0, 5000.0, 10000.0, 15000.0, 20000.0, 25000.0, 30000.0, 35000.0, 40000.0],
            "gear_down": [0.0, 2500.0, 5000.0, 7500.0, 10000.0, 12500.0, 15000.0]}

# the schedule's own grid (Mach rows x altitude columns): finer than the model's, q-bar is curved in (Mach, alt)
SCHED_MACH = {"gear_up": [round(0.2 + 0.05 * i, 2) for i in range(17)],
              "gear_down": [round(0.15 + 0.05 * i, 2) for i in range(8)]}
SCHED_ALT = {"gear_up": [2500.0 * i for i in range(17)], "gear_down": [2500.0 * i for i in range(7)]}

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


def gain_factors(cfg: str, mach: float, alt_ft: float) -> tuple[float, float]:
    """``(f_q, f_nz)`` of the q-bar law of step 2 at a flight condition."""
    p = SCHEDULE[cfg]
    q = dynamic_pressure_kpa(mach, alt_ft)
    fq = min(1.0, (p["qb"] / q) ** p["pb"]) * max(1.0, (p["qa"] / q) ** p["pa"])
    fq = float(np.clip(fq, *FACTOR_LIMITS["q"]))
    r = max(1.0, (p["qn"] / q) ** p["pn"]) if p["qn"] > 0 else 1.0
    return fq, fq * float(np.clip(r, *FACTOR_LIMITS["nz_over_q"]))


def schedules() -> dict[str, GainSchedule]:
    """The q-bar law tabulated at the nodes of the schedule grid (the model-table grid)."""
    out = {}
    for cfg in ("gear_up", "gear_down"):
        gm_, ga_ = np.array(SCHED_MACH[cfg]), np.array(SCHED_ALT[cfg])
        f = np.array([[gain_factors(cfg, M, h) for h in ga_] for M in gm_])
        out[cfg] = GainSchedule(gm_, ga_, {"q": np.round(f[..., 0], 4), "nz": np.round(f[..., 1], 4)})
    return out


def aircraft_stub(scheduled: bool = True, models=None) -> Aircraft:
    ctl = {c: controller(c) for c in ("gear_up", "gear_down")}
    return Aircraft("lca-like", Path("lca-like.toml"), FS, DELAY, XS, actuator(), ctl, stick_filter(), models or {},
                    Bounds(), schedules=schedules() if scheduled else {}, envelopes=dict(ENVELOPES))


def margins_of(ac: Aircraft, sp: ShortPeriod, gear_down: bool, mach: float, alt_ft: float, n_grid: int = 1500):
    return loop_margins(broken_loop(ac, sp, gear_down, mach=mach, alt_ft=alt_ft), zone=None, n_grid=n_grid)


def bilinear_weights(grid_m, grid_a, mach, alt):
    i = int(np.clip(np.searchsorted(grid_m, mach) - 1, 0, len(grid_m) - 2))
    j = int(np.clip(np.searchsorted(grid_a, alt) - 1, 0, len(grid_a) - 2))
    tm = (mach - grid_m[i]) / (grid_m[i + 1] - grid_m[i])
    ta = (alt - grid_a[j]) / (grid_a[j + 1] - grid_a[j])
    w = np.zeros((len(grid_m), len(grid_a)))
    w[i, j], w[i + 1, j], w[i, j + 1], w[i + 1, j + 1] = (1 - tm) * (1 - ta), tm * (1 - ta), (1 - tm) * ta, tm * ta
    return w.ravel()


def place_point(ac_ref: Aircraft, seg: str, gd: bool, gm_t: float) -> float:
    """Step 3: the Mach at the point's altitude where the physical model with the reference gains has GM ~ gm_t."""
    alt = ALTS[seg]
    mgrid = MACH_GRID["gear_down" if gd else "gear_up"]

    def f(M):
        m = margins_of(ac_ref, physical(M, alt, gd), gd, M, alt)
        return m.gm_db - gm_t if m.pm_deg > 30 else math.nan

    Ms = np.linspace(mgrid[0] + 0.02, mgrid[-1] - 0.02, 41)
    vals = [f(M) for M in Ms]
    idx = [k for k in range(len(Ms) - 1) if np.sign(vals[k]) * np.sign(vals[k + 1]) < 0]
    if idx:
        return round(brentq(f, Ms[idx[-1]], Ms[idx[-1] + 1], xtol=1e-4), 3)
    return round(float(Ms[int(np.argmin(np.abs(vals)))]), 3)


def tune_points(ac: Aircraft, ac_ref: Aircraft) -> list[dict]:
    """Steps 3: place the twelve points and solve the airframe scale factors with the scheduled law."""
    rows = list(csv.DictReader(open(ROOT / "tests" / "data" / "paper_tables.csv")))
    points = []
    for r in rows:
        seg, gd = r["segment"], r["gear"] == "down"
        gm_t, pm_t = -float(r["t3_gm_linear_db"]), float(r["t3_pm_linear_deg"])
        alt = ALTS[seg]
        mach = place_point(ac_ref, seg, gd, gm_t)

        def res(s, mach=mach, alt=alt, gd=gd, gm_t=gm_t, pm_t=pm_t):
            m = margins_of(ac, physical(mach, alt, gd, s[0], s[1]), gd, mach, alt)
            return [m.gm_db - gm_t, (m.pm_deg - pm_t) / 5.0]

        s = fsolve(res, [1.0, 1.0], xtol=1e-10)
        sp = physical(mach, alt, gd, *s)
        m = margins_of(ac, sp, gd, mach, alt)
        fq, fn = ac.schedules[ac.config(gd)].at(mach, alt)
        print(f"{seg:9s} gear_down={gd!s:5s} M={mach:.3f} h={alt:6.0f} f_q={fq:.3f} f_nz={fn:.3f} s_ctl={s[0]:.3f} "
              f"s_mq={s[1]:.3f} gm={m.gm_db:6.2f} (t {gm_t:6.2f}) gml={m.gm_lower_db:6.2f} pm={m.pm_deg:6.2f} "
              f"(t {pm_t:6.2f}) t2={sp.time_to_double_s:.2f}s b={sp.b:.2f}")
        points.append(dict(seg=seg, flight=int(r["flight"]), duration=float(r["duration_s"]), gd=gd,
                           mach=mach, alt=alt, sp=sp))
    return points


def design_tables(points) -> dict[str, ModelTable]:
    """Step 4: the physical model on the grid, with the minimum-norm correction through the tuned points."""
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
    return tables


def check_envelope(ac: Aircraft, d_mach: float = 0.01, d_alt: float = 500.0) -> bool:
    """Step 5: the worst exact margins over a fine grid of each declared envelope; True if all meet REQUIREMENT."""
    ok = True
    for cfg, env in ac.envelopes.items():
        gd = cfg == "gear_down"
        n_m = int(round((env.mach[1] - env.mach[0]) / d_mach)) + 1
        n_h = int(round((env.alt_ft[1] - env.alt_ft[0]) / d_alt)) + 1
        worst = {"gm_db": (math.inf, None), "gm_lower_db": (-math.inf, None), "pm_deg": (math.inf, None)}
        unstable = []
        for M, h in env.grid(n_m, n_h):
            m = margins_of(ac, ac.model_at(M, h, gd), gd, M, h, n_grid=1000)
            if not m.closed_loop_stable:
                unstable.append((M, h))
            for k, better in (("gm_db", min), ("gm_lower_db", max), ("pm_deg", min)):
                v = getattr(m, k)
                v = v if math.isfinite(v) else (0.0 if k == "gm_lower_db" else -math.inf)
                if better(v, worst[k][0]) == v:
                    worst[k] = (v, (round(M, 3), h))
        good = (not unstable and worst["gm_db"][0] >= REQUIREMENT["gm_db"]
                and worst["gm_lower_db"][0] <= REQUIREMENT["gm_lower_db"] and worst["pm_deg"][0] >= REQUIREMENT["pm_deg"])
        ok &= good
        print(f"envelope {cfg}: {len(env.grid(n_m, n_h))} points; worst gm {worst['gm_db'][0]:.2f} at "
              f"{worst['gm_db'][1]}, gml {worst['gm_lower_db'][0]:.2f} at {worst['gm_lower_db'][1]}, pm "
              f"{worst['pm_deg'][0]:.2f} at {worst['pm_deg'][1]}; unstable at {unstable[:5]} -> "
              f"{'meets' if good else 'FAILS'} the requirement")
    return ok


def main() -> None:
    ac, ac_ref = aircraft_stub(), aircraft_stub(scheduled=False)
    points = tune_points(ac, ac_ref)
    tables = design_tables(points)
    # check: linear-model margins from the tables themselves
    ac_full = aircraft_stub(models=tables)
    for p in points:
        sp = ac_full.model_at(p["mach"], p["alt"], p["gd"])
        m = margins_of(ac_full, sp, p["gd"], p["mach"], p["alt"])
        print(f"check {p['seg']:9s} gm={m.gm_db:6.3f} gml={m.gm_lower_db:6.3f} pm={m.pm_deg:6.3f}")
    if not check_envelope(ac_full) and "--force" not in sys.argv:
        sys.exit("the design misses the requirement in its declared envelope: nothing written (--force writes)")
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
    L += schedule_toml(ac) + envelope_toml(ac)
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


def schedule_toml(ac: Aircraft) -> list[str]:
    L = []
    for cfg in ("gear_up", "gear_down"):
        t, p = ac.schedules[cfg], SCHEDULE[cfg]
        law = (f"f_q = min(1, ({p['qb']:g}/q)^{p['pb']:g}) max(1, ({p['qa']:g}/q)^{p['pa']:g}), "
               + (f"f_nz = f_q max(1, ({p['qn']:g}/q)^{p['pn']:g})" if p["qn"] > 0 else "f_nz = f_q"))
        L += [f"[schedule.{cfg}]",
              "# gain schedule: factors on the q and Nz paths of [controller." + cfg + "], rows: mach, columns: alt_ft;",
              f"# q-bar law (q in kPa, ISA): {law}; f_q clamped to {list(FACTOR_LIMITS['q'])},",
              f"# f_nz / f_q to {list(FACTOR_LIMITS['nz_over_q'])}",
              f"mach = {_arr(t.mach)}", f"alt_ft = {_arr(t.alt_ft)}"]
        for n in ("q", "nz"):
            L.append(f"{n} = [")
            L += ["  " + _arr(row) + "," for row in t.values[n]]
            L.append("]")
        L.append("")
    return L


def envelope_toml(ac: Aircraft) -> list[str]:
    L = []
    for cfg in ("gear_up", "gear_down"):
        e = ac.envelopes[cfg]
        L += [f"[envelope.{cfg}]", "# declared flight envelope: Mach x altitude box cut by ISA dynamic-pressure limits",
              f"mach = {_arr(e.mach)}", f"alt_ft = {_arr(e.alt_ft)}", f"qbar_kpa = {_arr(e.qbar_kpa)}", ""]
    return L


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

"""Flights flown by JSBSim: ``margins simulate --engine jsbsim``.

The same test blocks as the built-in simulator (:mod:`pipeline.sim.flight`: transition
corrections, quiet trim, other pilot activity, the piloted 3-2-1-1, quiet settling; the same
random draws of the stick), flown by a JSBSim model (a working copy: :mod:`pipeline.jsbsim.model`,
its pitch law bypassed, its CG moved ``cg_shift_in`` aft) with the aircraft file's digital pitch
law run here, frame by frame at the FCS rate:

* at frame ``k`` the sensors are sampled (``q``, and Nz at the CG less its trim value, each with
  the simulator's white sensor noise), the law computes ``P2[k] = P1[k] - (C_q q + C_nz Nz)``
  (the file's controller at the test point, Tustin-mapped at the FCS rate: the very code the
  pipeline's exact loop models);
* ``P2`` leaves through a zero-order hold and waits the computation delay (resolved to the JSBSim
  step, :data:`~pipeline.jsbsim.model.SIM_RATE_HZ`); the file's actuator (exactly discretised at
  the JSBSim step) drives the elevator, which JSBSim holds over each of its steps;
* turbulence is JSBSim's own (``atmosphere/turb-type`` 3, the MIL-F-8785C Dryden model; the
  20 ft wind set so that its low-altitude sigma_w is ``SimConfig.turbulence_sigma_mps``, and above
  2000 ft the table's intensity at a probability of exceedance of 1e-3: sigma_w about 1-1.5 m/s at
  5-15 kft, the lightest of the table that does not vanish there), seeded from the flight's
  generator; none when ``turbulence_sigma_mps`` is 0.

Every test block starts from a trim at its test point (the built-in simulator flies a transition
instead: here the stick's transition corrections are flown at the point).  The truth of each
point is the exact sampled-data loop of JSBSim's linearisation (at the CG flown), with the
file's law, at the mean Mach and altitude of the log over the block's analysis window: the
condition the pipeline reports the segment at and evaluates the design table at.  A 3-2-1-1 of
-1 to +2.7 g slows the airframe (Mach 0.45 to about 0.438 on the mean), which alone moves the
gain margin by about +0.4 dB.  Its margins (``true_margins``) sit beside the margins of the file's
table there (``linear_margins``), both also at the trim point (``true_margins_trim``,
``linear_margins_trim``), and the paper's parameters fitted to the trim point's linearisation
(``true_params``).
"""
from __future__ import annotations

import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..estimate.margins.classical import loop_margins
from ..model.aircraft import Aircraft
from ..model.discrete import StateSpace, discretize_delayed, zoh_integrals
from ..model.loop import BrokenLoop, broken_loop, series, tf_lfilter, tf_ss
from ..sim.config import SimConfig
from ..sim.flight import LOG_COLUMNS, MARGIN_KEYS, block_stick, block_truth, flight_seed, margins_dict
from .fit import fit_short_period
from .model import SIM_RATE_HZ, JSBSimAirframe, JSBSimError, Longitudinal

FT_PER_M = 1.0 / 0.3048


def true_loop(aircraft: Aircraft, lon: Longitudinal) -> BrokenLoop:
    """The exact sampled-data broken loop of the linearised JSBSim airframe with the file's law."""
    af = StateSpace(lon.A, lon.B, lon.C, lon.D)
    plant = discretize_delayed(series(tf_ss(aircraft.actuator), af), aircraft.dt, aircraft.delay_s)
    ctl = aircraft.controller(lon.gear_down, lon.mach, lon.alt_ft)
    return BrokenLoop(plant, ctl.q.discrete(aircraft.dt), ctl.nz.discrete(aircraft.dt), aircraft.dt)


def _turbulence(af: JSBSimAirframe, config: SimConfig, rng: np.random.Generator) -> None:
    f = af.fdm
    f["atmosphere/randomseed"] = int(rng.integers(1, 2**31 - 1))
    if config.turbulence_sigma_mps > 0:
        f["atmosphere/turb-type"] = 3
        # MIL-F-8785C low altitude: sigma_w = 0.1 W20
        f["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = 10.0 * config.turbulence_sigma_mps * FT_PER_M
        # above 2000 ft the intensity is the table's at a probability of exceedance: index 3 (1e-3) is the
        # lightest that does not vanish at 10-20 kft (sigma_w about 1-1.5 m/s at 5-15 kft; 1e-2 is zero there)
        f["atmosphere/turbulence/milspec/severity"] = 3
    else:
        f["atmosphere/turb-type"] = 0


def fly_block(af: JSBSimAirframe, aircraft: Aircraft, seg: dict, stick: np.ndarray, *, config: SimConfig,
              rng: np.random.Generator, loop_gain: float = 1.0) -> tuple[dict, Longitudinal]:
    """Trim at the point, then fly ``stick`` (one value per FCS frame): the log columns and the linearisation.

    ``loop_gain`` scales the law's feedback (1: the law as designed); the stability tests raise it by a
    gain margin."""
    from ..sim.closed_loop import controller_ss, controller_step
    from scipy.signal import lfilter

    gd = bool(seg["gear_down"])
    mach, alt = float(seg["mach"]), float(seg["alt_ft"])
    lon = af.linearise(mach, alt, gd)  # trims there first
    f = af.fdm
    _turbulence(af, config, rng)
    nz_trim = float(f["accelerations/Nz"])
    fs, dt = aircraft.sample_rate_hz, aircraft.dt
    S = int(round(af.rate_hz / fs))
    if abs(S * fs - af.rate_hz) > 1e-6 * af.rate_hz:
        raise ValueError(f"the JSBSim rate {af.rate_hz:g} Hz is not a multiple of the FCS rate {fs:g} Hz")
    h = 1.0 / af.rate_hz
    lag = int(round(aircraft.delay_s / h))  # the computation delay in JSBSim steps
    act = tf_ss(aircraft.actuator)
    Pa, Ga = zoh_integrals(act.A, act.B, h)
    xa = np.zeros(act.A.shape[0])
    ctl = controller_ss(aircraft, gd, mach, alt)
    xc = np.zeros(ctl.A.shape[0])
    bs, as_ = tf_lfilter(aircraft.stick_filter.discrete(dt))
    p1 = lfilter(bs, as_, np.asarray(stick, dtype=float))
    K = len(stick)
    nq = config.q_noise_dps * rng.standard_normal(K)
    nn = config.nz_noise_g * rng.standard_normal(K)
    p2 = np.zeros(K)
    q_log, nz_log, m_log, h_log = (np.zeros(K) for _ in range(4))
    held = np.zeros(K * S + lag + 1)  # P2 as the actuator sees it, per JSBSim step (delayed)
    for k in range(K):
        q = math.degrees(f["velocities/q-rad_sec"]) + nq[k]
        nz = float(f["accelerations/Nz"])
        q_log[k], nz_log[k] = q, nz + nn[k]
        m_log[k], h_log[k] = f["velocities/mach"], f["position/h-sl-ft"]
        p2[k], xc = controller_step(ctl, xc, q, nz - nz_trim + nn[k], p1[k], loop_gain)  # the simulator's law step
        held[k * S + lag: (k + 1) * S + lag] = p2[k]
        for j in range(S):
            u = held[k * S + j]
            d = float(act.C[0] @ xa + act.D[0, 0] * u)
            xa = Pa @ xa + Ga[:, 0] * u
            f["fcs/elevator-cmd-norm"] = d / af.deg_per_norm
            f.run()
    cols = {"stick": np.asarray(stick, dtype=float), "p1_deg": p1, "p2_deg": p2, "q_dps": q_log, "nz_g": nz_log,
            "mach": m_log, "alt_ft": h_log, "gear": np.full(K, gd)}
    return cols, lon


def _window_condition(block: dict, fs: float, k0: int, truth: dict) -> tuple[float, float]:
    """Mean Mach and altitude of the block's log over the truth's analysis window (the condition the pipeline
    reports the segment at: docs/aircraft.md)."""
    t = (k0 + np.arange(len(block["mach"]))) / fs
    w = (t >= truth["window_start_s"]) & (t <= truth["window_end_s"])
    return float(np.mean(block["mach"][w])), float(np.mean(block["alt_ft"][w]))


def _linear_margins(aircraft: Aircraft, mach: float, alt_ft: float, gd: bool) -> dict:
    """The margins of the file's design table at a condition (the linear model's)."""
    design = aircraft.model_at(mach, alt_ft, gd)
    return margins_dict(loop_margins(broken_loop(aircraft, design, gd, mach=mach, alt_ft=alt_ft)))


def _truth_segment(aircraft: Aircraft, name: str, seg: dict, blk, lon: Longitudinal, af: JSBSimAirframe,
                   cols: dict, k0: int) -> dict:
    """The block's truth: the airframe linearised at the analysis window's mean condition (a large manoeuvre
    slows the airframe: the condition the estimate is reported at is not the trim point), and at the trim
    point ``lon`` (``*_trim``).  ``cols``: the block's log columns, from frame ``k0`` of the flight."""
    gd = bool(seg["gear_down"])
    mach, alt = float(seg["mach"]), float(seg["alt_ft"])
    base = block_truth(name, seg, blk)
    wm, wh = _window_condition(cols, aircraft.sample_rate_hz, k0, base)
    fit = fit_short_period(lon)
    try:
        true_m, note = margins_dict(loop_margins(true_loop(aircraft, af.linearise(wm, wh, gd)))), None
    except JSBSimError as exc:  # the manoeuvre slowed the airframe where it has no trim: no truth there
        true_m = {k: math.nan for k in MARGIN_KEYS}
        note = f"no truth at the window's mean condition: {exc}"
    return {
        **base, "true_params": fit.sp.as_dict(), "design_params": aircraft.model_at(wm, wh, gd).as_dict(),
        "window_mach": wm, "window_alt_ft": wh, "truth_note": note,
        "true_margins": true_m,
        "linear_margins": _linear_margins(aircraft, wm, wh, gd),
        "true_margins_trim": margins_dict(loop_margins(true_loop(aircraft, lon))),
        "linear_margins_trim": _linear_margins(aircraft, mach, alt, gd),
        "fit_residual": fit.residual, "complex_nz_zeros": fit.complex_nz_zeros,
        "trim_alpha_deg": lon.alpha_deg, "trim_elevon_deg": lon.elevon_deg,
    }


def fly_flight(aircraft: Aircraft, flight_no: int, segments: list[dict], *, airframe: JSBSimAirframe,
               config: SimConfig = SimConfig(), seed: int = 0, engine: dict | None = None):
    """One flight's log and truth (as :func:`pipeline.sim.flight.simulate_flight`), flown by ``airframe``."""
    import pandas as pd

    segs = [s for s in segments if int(s["flight"]) == int(flight_no)]
    if not segs:
        raise ValueError(f"no segments for flight {flight_no}")
    rng = flight_seed(seed, flight_no)
    fs = aircraft.sample_rate_hz
    cols: dict[str, list[np.ndarray]] = {key: [] for _, key in LOG_COLUMNS}
    k0, truth_segs = 0, []
    for i, s in enumerate(segs):
        blk = block_stick(rng, fs, float(s["duration_s"]), config, k0=k0, first=i == 0, last=i == len(segs) - 1)
        c, lon = fly_block(airframe, aircraft, s, blk.stick, config=config, rng=rng)
        for key, a in c.items():
            cols[key].append(a)
        truth_segs.append(_truth_segment(aircraft, f"F{int(flight_no)}_seg{i + 1}", s, blk, lon, airframe, c, k0))
        k0 += len(blk.stick)
    data = {"time_s": np.arange(k0, dtype=np.float64) / fs}
    for name, key in LOG_COLUMNS:
        data[name] = np.concatenate(cols[key])
    data["gear_down"] = data["gear_down"].astype(bool)
    truth = {"flight": int(flight_no), "aircraft": aircraft.name, "seed": int(seed), "sample_rate_hz": float(fs),
             "duration_s": k0 / fs, "sim_config": asdict(config), "engine": engine or {"name": "jsbsim"},
             "segments": truth_segs}
    return pd.DataFrame(data), truth


def write_jsbsim_campaign(out_dir: Path, *, seed: int = 0, campaign_path=None, aircraft_dir=None,
                          model: str | Path = "f16", cg_shift_in: float = 9.0, jsbsim_root: Path | None = None,
                          flights=None, rate_hz: float = SIM_RATE_HZ) -> list[Path]:
    """``margins simulate --engine jsbsim``: every flight of the campaign flown by JSBSim; the paths written."""
    import tempfile

    from ..io.aircraft_file import load_aircraft
    from ..sim.campaign import load_campaign, write_flight_files
    from ..sim.config import sim_config_from
    from .model import working_copy

    camp = load_campaign(campaign_path)
    config = sim_config_from(camp.get("simulator", {}), where=str(campaign_path))
    ac = load_aircraft(camp.get("aircraft", "lca-like"), aircraft_dir)
    order = []
    for s in camp["segment"]:
        if int(s["flight"]) not in order:
            order.append(int(s["flight"]))
    if flights is not None:
        order = [f for f in order if f in {int(x) for x in flights}]
    engine = {"name": "jsbsim", "model": str(model), "cg_shift_in": float(cg_shift_in), "rate_hz": float(rate_hz)}
    paths: list[Path] = []
    with tempfile.TemporaryDirectory(prefix="margins-jsbsim-") as work:
        root, name, slope = working_copy(model, Path(work), root=jsbsim_root, cg_shift_in=cg_shift_in)
        af = JSBSimAirframe(root, name, slope, rate_hz=rate_hz)
        for f in order:
            df, truth = fly_flight(ac, f, camp["segment"], airframe=af, config=config, seed=seed, engine=engine)
            paths.extend(write_flight_files(out_dir, df, truth))
    return paths


__all__ = ["fly_flight", "fly_block", "write_jsbsim_campaign", "true_loop"]

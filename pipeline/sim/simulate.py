"""The flight simulator: the project's stand-in for the paper's ELS and for the aircraft (DESIGN.md §6).

What is simulated
-----------------
* The sampled-data closed loop of DESIGN.md §2 at the FCS rate: sensors q and Nz
  sampled at ``t = kT`` (plus white sensor noise), the digital controller (the
  aircraft's ``controller(gear).q/.nz`` in its ``.discrete(dt)`` form), the
  stick-path filter (``stick_filter.discrete(dt)``), ``P2 = P1 - g (C_q q + C_nz Nz)``
  leaving through a zero-order hold, the computation delay ``tau`` (any value:
  ``tau = N T + t_f``, the actuator input switches at ``kT + t_f`` inside each frame),
  the continuous actuator and airframe.
* The continuous part (``series(tf_ss(actuator), airframe_ss(sp))``) is propagated
  exactly with matrix exponentials over sub-steps: each frame is cut at the
  uniform sub-step instants *and* at the delay instant, every piece gets its own
  ``zoh_integrals`` propagator, and the pieces are composed once into per-frame
  maps.  This is deliberately a different construction from
  :func:`pipeline.loop.discretize_delayed`, so that the simulator checks the loop.
* Vertical Dryden turbulence ``w_g`` (held per sub-step) entering as an angle of
  attack disturbance ``alpha_g = w_g / V`` through the airframe's gust column and
  its direct Nz term (see :func:`pipeline.loop.airframe_ss`).
* Optional actuator rate / position limits (then an approximate sub-step loop is
  used; the linear path is exact).
* A "flight" aircraft that differs from the design table by a few percent in its
  physical derivatives (:func:`flight_aircraft`).
* Hand-flown pilot inputs (3-2-1-1, doublets, pulses, corrections, quiet trim)
  and whole-flight logs with a truth sidecar (:func:`simulate_flight`,
  :func:`write_campaign`), Parquet per DESIGN.md §5.

All signals produced by :func:`simulate_closed_loop` are deviations from trim.
Nothing here plots.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.linalg import solve_discrete_lyapunov
from scipy.signal import cont2discrete, lfilter, tf2ss

from ..model.aircraft import Aircraft, ShortPeriod, TransferFunction, load_aircraft
from ..model.loop import airframe_ss, broken_loop, series, tf_ss, zoh_integrals
from ..estimate.margins import loop_margins

__all__ = [
    "SimConfig", "simulate_closed_loop", "flight_aircraft", "physical_derivatives",
    "short_period_from_derivatives", "isa", "true_airspeed_mps", "Manoeuvre", "pilot_3211",
    "pilot_doublet", "pilot_pulse", "pilot_corrections", "quiet_trim", "simulate_flight",
    "write_flight", "write_campaign", "load_campaign", "flight_seed", "CAMPAIGN_FLIGHTS",
]

#: deg per rad
R2D = 180.0 / math.pi

#: Flights of the default campaign (the paper's Table 1).
CAMPAIGN_FLIGHTS: tuple[int, ...] = (6, 7, 8, 10)


# --------------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings.  The defaults are a realistic light-turbulence test flight.

    Every field carries its unit in its name.
    """

    #: pitch-rate sensor noise, deg/s rms (white at the FCS rate)
    q_noise_dps: float = 0.08
    #: normal-acceleration sensor noise, g rms (white; Nz is relatively the noisier channel)
    nz_noise_g: float = 0.015
    #: vertical Dryden gust intensity, m/s rms (0.5 m/s: light turbulence)
    turbulence_sigma_mps: float = 0.5
    #: Dryden vertical scale length L_w, m (MIL-F-8785C, 1750 ft above 2000 ft)
    turbulence_length_m: float = 533.0
    #: 1-sigma error of each physical derivative of the "flight" aircraft vs the design table, %
    mismatch_pct: float = 3.0
    #: sub-steps per FCS frame for the continuous part and the gust hold
    substeps: int = 8
    #: pilot timing error, 1-sigma fraction of each pulse's nominal duration
    pilot_timing_error_frac: float = 0.06
    #: pilot amplitude error, 1-sigma fraction of the nominal amplitude, per pulse
    pilot_amplitude_error_frac: float = 0.10
    #: finite stick rate, stick units per second (0 -> A takes A / rate s)
    stick_rate_per_s: float = 8.0
    #: mean pulse unit T of the 3-2-1-1, s (drawn uniformly in mean +- pulse_spread_s)
    pulse_mean_s: float = 1.0
    #: half-width of the uniform spread of T about its mean, s
    pulse_spread_s: float = 0.1
    #: nominal 3-2-1-1 amplitude, stick units (the stick filter maps stick units to P1 deg)
    stick_amplitude: float = 1.0
    #: rms of the small stick corrections between manoeuvres, stick units
    correction_rms: float = 0.06
    #: bandwidth of the corrections (2nd-order low-pass corner), Hz
    correction_bandwidth_hz: float = 0.4
    #: rms of the tiny stick motion during "quiet" trim, stick units (0: exactly still)
    quiet_stick_rms: float = 0.004
    #: multiplies the whole feedback C_q q + C_nz Nz (1.0: the aircraft as designed)
    loop_gain: float = 1.0
    #: elevon rate limit, deg/s (None: no limit)
    actuator_rate_limit_dps: float | None = None
    #: elevon position limit, +- deg about trim (None: no limit)
    actuator_position_limit_deg: float | None = None
    #: Mach measurement noise in the log, rms
    mach_noise: float = 0.0004
    #: altitude measurement noise in the log, ft rms
    alt_noise_ft: float = 4.0


# --------------------------------------------------------------------------- atmosphere


def isa(alt_ft: float) -> tuple[float, float]:
    """ISA troposphere / lower stratosphere: (density kg/m^3, speed of sound m/s)."""
    h = float(alt_ft) * 0.3048
    if h <= 11000.0:
        T = 288.15 - 0.0065 * h
        rho = 1.225 * (T / 288.15) ** 4.2559
    else:
        T = 216.65
        rho = 0.36392 * math.exp(-(h - 11000.0) / 6341.6)
    return rho, math.sqrt(1.4 * 287.053 * T)


def true_airspeed_mps(mach: float, alt_ft: float) -> float:
    """True airspeed V (m/s) at (``mach``, ``alt_ft``) in the ISA."""
    return float(mach) * isa(alt_ft)[1]


# --------------------------------------------------------------------------- the "flight" aircraft


def physical_derivatives(sp: ShortPeriod) -> dict[str, float]:
    """The dimensional derivatives ``Z_a, Z_d, M_a, M_q, M_d`` realising ``sp``.

    The inverse of the relations in :func:`pipeline.loop.airframe_ss`:
    ``M_d = K_q``, ``M_q = -(z_h2 + z_h3)``, ``Z_a = -a - M_q``,
    ``M_a = Z_a M_q - b``, ``Z_d = (K_q z_th2 + Z_a M_d) / M_a``.
    """
    Md = sp.K_q
    Mq = -(sp.z_h2 + sp.z_h3)
    Za = -sp.a - Mq
    Ma = Za * Mq - sp.b
    Zd = (sp.K_q * sp.z_th2 + Za * Md) / Ma
    return {"Z_a": Za, "Z_d": Zd, "M_a": Ma, "M_q": Mq, "M_d": Md}


def short_period_from_derivatives(d: dict[str, float], K_nz: float) -> ShortPeriod:
    """Forward relations (scripts/design_aircraft.py ``physical()``) from derivatives.

    ``K_nz`` is passed in (it is ``-(V/g)(pi/180) Z_d``; the caller scales it).
    The Nz zeros are the roots of ``s^2 - M_q s + (Z_a M_d / Z_d - M_a)``.
    """
    Za, Zd, Ma, Mq, Md = d["Z_a"], d["Z_d"], d["M_a"], d["M_q"], d["M_d"]
    a = -(Za + Mq)
    b = Za * Mq - Ma
    z = np.sort(-np.roots([1.0, -Mq, Za * Md / Zd - Ma]).real)
    return ShortPeriod(Md, (Ma * Zd - Za * Md) / Md, a, b, K_nz, float(z[0]), float(z[1]))


def flight_aircraft(design_sp: ShortPeriod, rng: np.random.Generator, mismatch_pct: float) -> ShortPeriod:
    """The "flight" airframe: the design one with each physical derivative off by a few percent.

    The design parameters are realised as physical derivatives
    (:func:`physical_derivatives`), each derivative is multiplied by
    ``1 + N(0, mismatch_pct / 100)``, and the result is converted back to a
    consistent :class:`ShortPeriod` (``K_nz`` scales with ``Z_d`` since
    ``K_nz = -(V/g)(pi/180) Z_d`` at fixed V; the Nz zeros follow from the
    derivatives).  Whatever small inconsistency the design table itself has
    (rounding, interpolation) is carried over additively, so ``mismatch_pct = 0``
    returns the design airframe exactly.  The perturbation is redrawn (up to 100
    times) if it would make the airframe stable (``b >= 0``).
    """
    d0 = physical_derivatives(design_sp)
    sp0 = short_period_from_derivatives(d0, design_sp.K_nz)
    resid = design_sp.as_vector() - sp0.as_vector()  # table inconsistency, ~1e-6
    names = ("Z_a", "Z_d", "M_a", "M_q", "M_d")
    sig = float(mismatch_pct) / 100.0
    for _ in range(100):
        f = 1.0 + sig * rng.standard_normal(len(names))
        d = {n: d0[n] * fi for n, fi in zip(names, f)}
        sp = short_period_from_derivatives(d, design_sp.K_nz * d["Z_d"] / d0["Z_d"])
        out = ShortPeriod.from_vector(sp.as_vector() + resid)
        if out.b < 0 and all(math.isfinite(v) for v in out.as_vector()):
            return out
    return design_sp


# --------------------------------------------------------------------------- the closed loop


def _padded(tf: TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of a z-domain TF as lfilter coefficients (num left-padded to len(den))."""
    num = np.asarray(tf.num, dtype=float)
    den = np.asarray(tf.den, dtype=float)
    if len(num) < len(den):
        num = np.concatenate([np.zeros(len(den) - len(num)), num])
    return num, den


@dataclass(frozen=True)
class _FrameMaps:
    """Per-frame maps of the continuous part, composed from sub-interval propagators."""

    Phi: np.ndarray  #: x[k+1] = Phi x[k] + ...
    G_old: np.ndarray  #: input column of P2[k-N-1] (active on [kT, kT + t_f))
    G_new: np.ndarray  #: input column of P2[k-N] (active on [kT + t_f, (k+1)T))
    Mg: np.ndarray  #: (substeps, n): contribution of the gust held in each sub-step
    C: np.ndarray  #: (2, n) outputs [q, Nz]
    d_gust: np.ndarray  #: (2,) direct output term of alpha_g (held value at t = kT)
    N: int  #: whole frames of delay
    frac_s: float  #: fractional delay t_f, s
    pieces: tuple  #: ((length_s, uses_old_input, gust_substep), ...) in time order


def _pieces(dt: float, frac_s: float, substeps: int) -> list[tuple[float, float, bool, int]]:
    """The frame cut at the sub-step instants and at the delay instant: (t0, t1, old, j)."""
    h = dt / substeps
    cuts = sorted(set([j * h for j in range(substeps + 1)] + ([frac_s] if 0.0 < frac_s < dt else [])))
    out = []
    for t0, t1 in zip(cuts[:-1], cuts[1:]):
        if t1 - t0 <= 1e-15 * dt:
            continue
        j = min(int(math.floor((t0 + 1e-12 * dt) / h)), substeps - 1)
        out.append((t0, t1, t0 < frac_s - 1e-15 * dt, j))
    return out


def _frame_maps(aircraft: Aircraft, sp: ShortPeriod, substeps: int) -> _FrameMaps:
    dt = aircraft.dt
    N = int(math.floor(aircraft.delay_s / dt + 1e-12))
    tf_ = aircraft.delay_s - N * dt
    if tf_ < 1e-12 * dt:
        tf_ = 0.0
    af, gust_col = airframe_ss(sp, aircraft.nz_offset_m)
    act = tf_ss(aircraft.actuator)
    plant = series(act, af)
    n = plant.A.shape[0]
    na = act.A.shape[0]
    bg = np.zeros(n)
    bg[na:] = gust_col
    Bext = np.column_stack([plant.B[:, 0], bg])
    pcs = _pieces(dt, tf_, substeps)
    Phi = np.eye(n)
    G_old = np.zeros(n)
    G_new = np.zeros(n)
    Mg = np.zeros((substeps, n))
    cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    for t0, t1, old, j in pcs:
        L = round(t1 - t0, 15)
        if L not in cache:
            cache[L] = zoh_integrals(plant.A, Bext, t1 - t0)
        E, G = cache[L]
        # advance everything accumulated so far through this piece, then add its own inputs
        Phi = E @ Phi
        G_old = E @ G_old
        G_new = E @ G_new
        Mg = Mg @ E.T
        if old:
            G_old = G_old + G[:, 0]
        else:
            G_new = G_new + G[:, 0]
        Mg[j] += G[:, 1]
    # direct gust effect on the outputs: the airframe's alpha column of C (q has none)
    d_gust = af.C[:, 0].copy()
    if np.any(plant.D != 0):
        raise ValueError("the actuator must be strictly proper (no direct P2 -> airframe path)")
    return _FrameMaps(Phi, G_old, G_new, Mg, plant.C.copy(), d_gust, N, tf_,
                      tuple((t1 - t0, old, j) for t0, t1, old, j in pcs))


def _dryden_gust(rng: np.random.Generator, n: int, h: float, V: float, sigma: float, L: float,
                 state: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Vertical Dryden gust w_g (m/s) on a grid of step ``h``, held per step.

    Shaping filter ``H(s) = (1 + sqrt(3) tau s) / (1 + tau s)^2``, ``tau = L / V``
    (MIL-F-8785C form), discretised with the hold and driven by unit white noise
    per step, then scaled so that the stationary rms is exactly ``sigma`` (the
    stationary variance of the discrete filter from a Lyapunov equation).  The
    filter state (lfilter's ``zi``) is returned so that a following chunk goes on
    seamlessly; without one, a warm-up of 15 tau makes the start stationary.
    """
    from scipy.signal import ss2tf

    tau = L / V
    A, B, C, D = tf2ss([math.sqrt(3.0) * tau, 1.0], [tau * tau, 2 * tau, 1.0])
    Ad, Bd, Cd, _, _ = cont2discrete((A, B, C, D), h, method="zoh")
    P = solve_discrete_lyapunov(Ad, Bd @ Bd.T)
    k = sigma / math.sqrt(float((Cd @ P @ Cd.T)[0, 0]))
    b, a = ss2tf(Ad, Bd, Cd, np.zeros((1, 1)))
    b = b[0]
    if state is None:
        m = int(15 * tau / h) + 10
        _, state = lfilter(b, a, rng.standard_normal(m), zi=np.zeros(len(a) - 1))
    w, zf = lfilter(b, a, rng.standard_normal(n), zi=np.asarray(state, dtype=float))
    return k * w, zf


def _controller_ss(aircraft: Aircraft, gear_down: bool):
    """One state-space for the two feedback paths: input [q, Nz], output C_q q + C_nz Nz."""
    ctl = aircraft.controller(gear_down)
    cq, cn = tf_ss(ctl.q.discrete(aircraft.dt)), tf_ss(ctl.nz.discrete(aircraft.dt))
    nq, nn = cq.A.shape[0], cn.A.shape[0]
    A = np.zeros((nq + nn, nq + nn))
    A[:nq, :nq], A[nq:, nq:] = cq.A, cn.A
    B = np.zeros((nq + nn, 2))
    B[:nq, 0], B[nq:, 1] = cq.B[:, 0], cn.B[:, 0]
    C = np.concatenate([cq.C[0], cn.C[0]])
    D = np.array([cq.D[0, 0], cn.D[0, 0]])
    return A, B, C, D


@dataclass
class _LoopState:
    """Everything that carries over between consecutive simulation chunks."""

    x: np.ndarray  #: continuous actuator + airframe state
    xc: np.ndarray  #: controller state
    xs: np.ndarray  #: stick-filter state (lfilter zi)
    u_hist: np.ndarray  #: P2 of the last N+1 frames, oldest first
    xg: np.ndarray | None  #: gust-filter state
    act: np.ndarray  #: limited path only: [limited elevon deg] (empty until used)


def _simulate(aircraft: Aircraft, sp: ShortPeriod, *, gear_down: bool, stick: np.ndarray, mach: float,
              alt_ft: float, config: SimConfig, rng: np.random.Generator, loop_gain: float | None,
              turbulence: bool, noise: bool, state: _LoopState | None):
    stick = np.asarray(stick, dtype=float)
    K = len(stick)
    dt = aircraft.dt
    S = int(config.substeps)
    if S < 1:
        raise ValueError("substeps must be >= 1")
    g = config.loop_gain if loop_gain is None else float(loop_gain)
    fm = _frame_maps(aircraft, sp, S)
    n = fm.Phi.shape[0]
    Ac, Bc, Cc, Dc = _controller_ss(aircraft, gear_down)
    L = fm.N + 1
    if state is None:
        sf = _padded(aircraft.stick_filter.discrete(dt))
        state = _LoopState(np.zeros(n), np.zeros(Ac.shape[0]), np.zeros(len(sf[1]) - 1), np.zeros(L),
                           None, np.zeros(0))
    # stick filter (open loop: P1 does not depend on the loop)
    bs, as_ = _padded(aircraft.stick_filter.discrete(dt))
    p1, zs = lfilter(bs, as_, stick, zi=state.xs)
    # turbulence on the sub-step grid, alpha_g in deg
    V = true_airspeed_mps(mach, alt_ft)
    if turbulence and config.turbulence_sigma_mps > 0 and K > 0:
        wg, xg = _dryden_gust(rng, K * S, dt / S, V, config.turbulence_sigma_mps, config.turbulence_length_m,
                              state.xg)
    else:
        wg, xg = np.zeros(K * S), state.xg
    ag = (wg / V * R2D).reshape(K, S) if K else np.zeros((0, S))
    W = ag @ fm.Mg  # (K, n): gust contribution over each frame
    yg = np.outer(ag[:, 0], fm.d_gust) if K else np.zeros((0, 2))  # direct term at t = kT
    if noise:
        nq = config.q_noise_dps * rng.standard_normal(K)
        nn = config.nz_noise_g * rng.standard_normal(K)
    else:
        nq = np.zeros(K)
        nn = np.zeros(K)
    limited = config.actuator_rate_limit_dps is not None or config.actuator_position_limit_deg is not None
    q_true = np.empty(K)
    nz_true = np.empty(K)
    p2 = np.empty(K)
    x = state.x.copy()
    xc = state.xc.copy()
    # u_hist[-1] is P2[k-1]; the delay line holds P2[k-L] ... P2[k-1]
    hist = np.concatenate([state.u_hist, np.zeros(K)])
    off = L  # hist[off + k] = P2[k]
    Cq_row, Cn_row = fm.C[0], fm.C[1]
    if not limited:
        Phi, Go, Gn = fm.Phi, fm.G_old, fm.G_new
        N = fm.N
        for k in range(K):
            yq = Cq_row @ x + yg[k, 0]
            yn = Cn_row @ x + yg[k, 1]
            mq = yq + nq[k]
            mn = yn + nn[k]
            fb = Cc @ xc + Dc[0] * mq + Dc[1] * mn
            xc = Ac @ xc + Bc[:, 0] * mq + Bc[:, 1] * mn
            u = p1[k] - g * fb
            hist[off + k] = u
            q_true[k], nz_true[k], p2[k] = yq, yn, u
            x = Phi @ x + Go * hist[off + k - N - 1] + Gn * hist[off + k - N] + W[k]
        act_state = state.act
    else:
        x, act_state = _run_limited(aircraft, sp, fm, config, x, state, p1, ag, yg, nq, nn, hist, off, g,
                                    Ac, Bc, Cc, Dc, xc, q_true, nz_true, p2)
        xc = act_state[1]
        act_state = act_state[0]
    new_state = _LoopState(x, xc, zs, hist[K: K + L].copy(), xg, act_state)
    out = {
        "stick": stick.copy(),
        "p1_deg": np.asarray(p1, dtype=float),
        "p2_deg": p2,
        "q_dps": q_true + nq,
        "nz_g": nz_true + nn,
        "q_true_dps": q_true,
        "nz_true_g": nz_true,
        "wg_mps": wg.reshape(K, S)[:, 0].copy() if K else np.zeros(0),
    }
    return out, new_state


def _run_limited(aircraft, sp, fm, config, x, state, p1, ag, yg, nq, nn, hist, off, g, Ac, Bc, Cc, Dc, xc,
                 q_true, nz_true, p2):
    """Sub-step loop with actuator rate/position limits on the elevon (approximate, first order).

    The actuator's linear output is limited; the limited elevon, averaged over each
    piece, drives the airframe through its own exact piece propagators.
    """
    act = tf_ss(aircraft.actuator)
    af, gust_col = airframe_ss(sp, aircraft.nz_offset_m)
    na = act.A.shape[0]
    rate = math.inf if config.actuator_rate_limit_dps is None else float(config.actuator_rate_limit_dps)
    pos = math.inf if config.actuator_position_limit_deg is None else float(config.actuator_position_limit_deg)
    props = []
    for Lp, old, j in fm.pieces:
        Ea, Ga = zoh_integrals(act.A, act.B, Lp)
        Ef, Gf = zoh_integrals(af.A, np.column_stack([af.B[:, 0], gust_col]), Lp)
        props.append((Lp, old, j, Ea, Ga[:, 0], Ef, Gf[:, 0], Gf[:, 1]))
    xa, xf = x[:na].copy(), x[na:].copy()
    delta = float(act.C[0] @ xa) if len(state.act) == 0 else float(state.act[0])
    N = fm.N
    for k in range(len(p1)):
        yq = float(af.C[0] @ xf) + yg[k, 0]
        yn = float(af.C[1] @ xf) + float(af.D[1, 0]) * delta + yg[k, 1]
        mq, mn = yq + nq[k], yn + nn[k]
        fb = Cc @ xc + Dc[0] * mq + Dc[1] * mn
        xc = Ac @ xc + Bc[:, 0] * mq + Bc[:, 1] * mn
        u = p1[k] - g * fb
        hist[off + k] = u
        q_true[k], nz_true[k], p2[k] = yq, yn, u
        for Lp, old, j, Ea, Ga, Ef, Gf, Gg in props:
            uin = hist[off + k - N - 1] if old else hist[off + k - N]
            xa = Ea @ xa + Ga * uin
            target = float(act.C[0] @ xa)
            new = delta + min(max(target - delta, -rate * Lp), rate * Lp)
            new = min(max(new, -pos), pos)
            xf = Ef @ xf + Gf * (0.5 * (delta + new)) + Gg * ag[k, j]
            delta = new
    # the limited elevon is carried over to the next chunk with the states
    return np.concatenate([xa, xf]), (np.array([delta]), xc)


def simulate_closed_loop(aircraft: Aircraft, sp: ShortPeriod, *, gear_down: bool, stick, mach: float,
                         alt_ft: float, config: SimConfig = SimConfig(), rng: np.random.Generator | None = None,
                         loop_gain: float | None = None, turbulence: bool = True,
                         noise: bool = True) -> dict[str, np.ndarray]:
    """Closed-loop simulation at the FCS rate for a stick sequence read at the frames.

    Parameters
    ----------
    aircraft
        The aircraft (controller, actuator, delay, stick filter, sensor position).
    sp
        The airframe actually flown (e.g. :func:`flight_aircraft` of the design table).
    gear_down
        Selects the controller.
    stick
        Stick samples, ``stick[k]`` read by the computer at ``t = kT``.
    mach, alt_ft
        Flight condition (true airspeed for the gust, ISA).
    config
        :class:`SimConfig` (noise, turbulence, sub-steps, limits, default loop gain).
    rng
        Random generator for turbulence and sensor noise (needed if either is on).
    loop_gain
        Multiplies the whole feedback; ``None`` takes ``config.loop_gain``.
    turbulence, noise
        Switch the Dryden gust and the sensor noise on / off.

    Returns
    -------
    dict of arrays, each ``len(stick)``, deviations from trim:
    ``stick``, ``p1_deg``, ``p2_deg``, ``q_dps`` and ``nz_g`` (measured: with sensor
    noise), plus ``q_true_dps``, ``nz_true_g`` (noise-free) and ``wg_mps`` (gust at
    ``t = kT``).
    """
    if rng is None:
        if (turbulence and config.turbulence_sigma_mps > 0) or noise:
            raise ValueError("an rng is needed when turbulence or noise is on")
        rng = np.random.default_rng(0)
    out, _ = _simulate(aircraft, sp, gear_down=gear_down, stick=stick, mach=mach, alt_ft=alt_ft, config=config,
                       rng=rng, loop_gain=loop_gain, turbulence=turbulence, noise=noise, state=None)
    return out


# --------------------------------------------------------------------------- pilot inputs


class Manoeuvre(NamedTuple):
    """A hand-flown input: stick samples from t = 0 and its true start / end (s)."""

    stick: np.ndarray  #: stick samples at ``k / fs``
    start_s: float  #: instant the stick leaves trim
    end_s: float  #: instant the last pulse has returned to zero
    pulse_s: float  #: nominal pulse unit T, s
    amplitude: float  #: nominal amplitude A, stick units


def _pulse_train(rng, *, fs: float, pulse_s: float, amplitude: float, config: SimConfig, signs, multiples,
                 lead_s: float, tail_s: float) -> Manoeuvre:
    """Piecewise-linear stick through hand-flown pulses: level ``sign_i A_i`` for ``m_i T_i``.

    Each pulse's duration and amplitude carry an independent pilot error; every
    level change is a ramp at the finite stick rate, centred on the nominal switch.
    """
    rate = float(config.stick_rate_per_s)
    levels = [s * amplitude * max(0.3, 1.0 + config.pilot_amplitude_error_frac * rng.standard_normal())
              for s in signs] + [0.0]
    durs = [m * pulse_s * max(0.5, 1.0 + config.pilot_timing_error_frac * rng.standard_normal())
            for m in multiples]
    prev = 0.0
    edges = []
    t = 0.0
    for i, lv in enumerate(levels):
        r = abs(lv - prev) / rate if rate > 0 else 0.0
        edges.append((t, r, prev, lv))
        prev = lv
        if i < len(durs):
            t += durs[i]
    # shift so that the first ramp starts at lead_s
    shift = lead_s + 0.5 * edges[0][1]
    bt, bv = [0.0], [0.0]
    for te, r, a, b in edges:
        t0, t1 = te + shift - 0.5 * r, te + shift + 0.5 * r
        bt += [t0, t1]
        bv += [a, b]
    start_s, end_s = bt[1], bt[-1]
    total = end_s + tail_s
    n = int(math.floor(total * fs)) + 1
    tk = np.arange(n) / fs
    stick = np.interp(tk, np.array(bt), np.array(bv))
    return Manoeuvre(stick, float(start_s), float(end_s), float(pulse_s), float(amplitude))


def pilot_3211(rng: np.random.Generator, *, fs: float, pulse_s: float, amplitude: float,
               config: SimConfig = SimConfig(), lead_s: float = 0.0, tail_s: float = 0.0) -> Manoeuvre:
    """A hand-flown 3-2-1-1: +A for 3T, -A for 2T, +A for T, -A for T (DESIGN.md §4).

    Per-pulse timing (``config.pilot_timing_error_frac``) and amplitude
    (``config.pilot_amplitude_error_frac``) errors, finite stick rate ramps.
    The returned samples start at t = 0 with ``lead_s`` of trim before the
    input and ``tail_s`` after it; ``start_s`` / ``end_s`` are the true instants
    the stick leaves trim and is back at zero.
    """
    return _pulse_train(rng, fs=fs, pulse_s=pulse_s, amplitude=amplitude, config=config,
                        signs=(1, -1, 1, -1), multiples=(3, 2, 1, 1), lead_s=lead_s, tail_s=tail_s)


def pilot_doublet(rng: np.random.Generator, *, fs: float, pulse_s: float, amplitude: float,
                  config: SimConfig = SimConfig(), lead_s: float = 0.0, tail_s: float = 0.0,
                  sign: int = 1) -> Manoeuvre:
    """A hand-flown doublet: +A for T, -A for T (``sign=-1``: the mirror image)."""
    return _pulse_train(rng, fs=fs, pulse_s=pulse_s, amplitude=amplitude, config=config,
                        signs=(sign, -sign), multiples=(1, 1), lead_s=lead_s, tail_s=tail_s)


def pilot_pulse(rng: np.random.Generator, *, fs: float, pulse_s: float, amplitude: float,
                config: SimConfig = SimConfig(), lead_s: float = 0.0, tail_s: float = 0.0,
                sign: int = 1) -> Manoeuvre:
    """A single hand-flown pulse of ``sign A`` for T."""
    return _pulse_train(rng, fs=fs, pulse_s=pulse_s, amplitude=amplitude, config=config,
                        signs=(sign,), multiples=(1,), lead_s=lead_s, tail_s=tail_s)


def pilot_corrections(rng: np.random.Generator, *, fs: float, duration_s: float, rms: float,
                      bandwidth_hz: float = 0.4) -> np.ndarray:
    """Small random stick corrections: low-pass (2nd-order, ``bandwidth_hz``) noise of ``rms``.

    Tapered to zero at both ends (raised-cosine, 1 s or a quarter of the length)
    so that it joins trim smoothly.
    """
    n = int(round(duration_s * fs))
    if n <= 0 or rms <= 0:
        return np.zeros(max(n, 0))
    wc = 2 * math.pi * bandwidth_hz
    A, B, C, D = tf2ss([wc * wc], [1.0, 1.4142135623730951 * wc, wc * wc])
    Ad, Bd, Cd, _, _ = cont2discrete((A, B, C, D), 1.0 / fs, method="zoh")
    from scipy.signal import ss2tf
    b, a = ss2tf(Ad, Bd, Cd, np.zeros((1, 1)))
    m = n + int(5 * fs / bandwidth_hz)  # warm-up so that the filter is stationary
    y = lfilter(b[0], a, rng.standard_normal(m))[-n:]
    y = y - y.mean()
    s = y.std()
    y = y * (rms / s) if s > 0 else y
    nt = max(1, min(int(fs), n // 4))
    w = np.ones(n)
    ramp = 0.5 * (1 - np.cos(np.pi * np.arange(nt) / nt))
    w[:nt] = ramp
    w[n - nt:] = ramp[::-1]
    return y * w


def quiet_trim(rng: np.random.Generator, *, fs: float, duration_s: float, rms: float = 0.0) -> np.ndarray:
    """Quiet trim: the stick at rest, with at most a tiny motion of ``rms`` (very slow)."""
    n = int(round(duration_s * fs))
    if rms <= 0 or n <= 0:
        return np.zeros(max(n, 0))
    return pilot_corrections(rng, fs=fs, duration_s=duration_s, rms=rms, bandwidth_hz=0.15)


# --------------------------------------------------------------------------- whole flights


def load_campaign(campaign_path: str | Path = Path("configs/campaign/default.toml")) -> dict:
    """Read a campaign TOML (``aircraft`` and a ``[[segment]]`` list)."""
    p = Path(campaign_path)
    raw = tomllib.loads(p.read_text(encoding="utf-8"))
    if "segment" not in raw:
        raise ValueError(f"{p}: no [[segment]] entries")
    return raw


def sim_config_from(table: dict, *, where: str = "campaign") -> SimConfig:
    """A :class:`SimConfig` from a ``[simulator]`` TOML table; unknown keys are named."""
    from dataclasses import fields

    known = {f.name: f for f in fields(SimConfig)}
    bad = sorted(set(table) - set(known))
    if bad:
        raise ValueError(f"{where}: unknown key(s) in [simulator]: {', '.join(bad)} "
                         f"(known: {', '.join(sorted(known))})")
    out = {}
    for k, v in table.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{where}: [simulator].{k} must be a number, got {v!r}")
        out[k] = int(v) if k == "substeps" else float(v)
    return SimConfig(**out)


def flight_seed(seed: int, flight_no: int) -> np.random.Generator:
    """The flight's random generator, derived deterministically from (seed, flight)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(flight_no)]))


def _margins_dict(m) -> dict[str, float]:
    return {k: float(getattr(m, k)) for k in ("gm_db", "wpc_hz", "gm_lower_db", "pm_deg", "wgc_hz")}


def _smoothstep(n: int) -> np.ndarray:
    if n <= 1:
        return np.ones(max(n, 0))
    t = np.arange(n) / (n - 1)
    return 0.5 - 0.5 * np.cos(np.pi * t)


def simulate_flight(aircraft: Aircraft, flight_no: int, segments: list[dict], *,
                    config: SimConfig = SimConfig(), seed: int = 0):
    """A whole-flight log: one test block per segment of ``flight_no``, in campaign order.

    Each block: a transition (Mach / altitude ramp from the previous point, stick
    corrections; gear already in the block's state), >= 6 s of quiet trim, other
    activity (a doublet and/or corrections, sometimes a single pulse), >= 8 s of
    quiet, the 3-2-1-1 (T in ``pulse_mean_s +- pulse_spread_s``), then >= 12 s of quiet
    settling (and at least to the end of the Table-1 window).  The loop flies the
    "flight" airframe (:func:`flight_aircraft` of the design table at the point);
    the loop state carries over from block to block.  During a transition the
    airframe, gear and controller are already those of the next block.

    Returns
    -------
    (DataFrame, truth)
        Columns per DESIGN.md §5 (``nz_g`` total, 1 g + increment).  ``truth`` is
        JSON-serialisable: ``flight``, ``aircraft``, ``seed``, ``sample_rate_hz``,
        ``duration_s``, ``sim_config`` and ``segments``, one dict per test point with
        ``name`` (``F<flight>_seg<n>``), ``start_s`` / ``end_s`` (the 3-2-1-1 itself),
        ``window_start_s`` / ``window_end_s`` (the Table-1 window: ``pre =
        min(3, 0.35 (duration_s - input length))`` before the input, the rest after),
        ``duration_s``, ``mach``, ``alt_ft``, ``gear_down``, ``pulse_s``, ``amplitude``,
        ``true_params`` (flight airframe), ``design_params`` (table), ``true_margins``
        and ``linear_margins`` (``gm_db wpc_hz gm_lower_db pm_deg wgc_hz``) and
        ``other_inputs`` (``kind`` doublet | pulse | corrections, ``start_s``, ``end_s``).
    """
    import pandas as pd

    segs = [s for s in segments if int(s["flight"]) == int(flight_no)]
    if not segs:
        raise ValueError(f"no segments for flight {flight_no}")
    rng = flight_seed(seed, flight_no)
    fs = aircraft.sample_rate_hz
    state = None
    cols: dict[str, list[np.ndarray]] = {k: [] for k in
                                         ("stick", "p1_deg", "p2_deg", "q_dps", "nz_g", "mach", "alt_ft", "gear")}
    k0 = 0  # frames written so far
    prev_cond = (float(segs[0]["mach"]) - 0.04, float(segs[0]["alt_ft"]) - 1500.0)
    truth_segs = []
    for i, s in enumerate(segs):
        name = f"F{int(flight_no)}_seg{i + 1}"
        gd = bool(s["gear_down"])
        mach, alt = float(s["mach"]), float(s["alt_ft"])
        dur = float(s["duration_s"])
        design = aircraft.model_at(mach, alt, gd)
        sp = flight_aircraft(design, rng, config.mismatch_pct)
        parts: list[np.ndarray] = []
        others = []
        n_cur = 0

        def add(a, kind=None, start=None, end=None):
            nonlocal n_cur
            if kind is not None:
                others.append({"kind": kind, "start_s": (k0 + n_cur) / fs + start, "end_s": (k0 + n_cur) / fs + end})
            parts.append(np.asarray(a, dtype=float))
            n_cur += len(a)

        # transition (from take-off for the first block)
        t_tr = float(rng.uniform(25.0, 40.0) if i == 0 else rng.uniform(35.0, 60.0))
        n_tr = int(round(t_tr * fs))
        tr = pilot_corrections(rng, fs=fs, duration_s=t_tr, rms=config.correction_rms * 1.5,
                               bandwidth_hz=config.correction_bandwidth_hz)
        add(tr, "corrections", 0.0, t_tr)
        # quiet trim >= 6 s
        add(quiet_trim(rng, fs=fs, duration_s=float(rng.uniform(6.5, 10.0)), rms=config.quiet_stick_rms))
        # other activity
        choice = int(rng.integers(0, 3))
        if choice in (0, 2):
            dbl = pilot_doublet(rng, fs=fs, pulse_s=float(rng.uniform(0.6, 1.3)),
                                amplitude=config.stick_amplitude * float(rng.uniform(0.4, 0.8)), config=config,
                                lead_s=0.5, tail_s=float(rng.uniform(3.0, 5.0)), sign=int(rng.choice([-1, 1])))
            add(dbl.stick, "doublet", dbl.start_s, dbl.end_s)
        if choice in (1, 2):
            tc = float(rng.uniform(5.0, 10.0))
            add(pilot_corrections(rng, fs=fs, duration_s=tc, rms=config.correction_rms,
                                  bandwidth_hz=config.correction_bandwidth_hz), "corrections", 0.0, tc)
        if choice == 1 and rng.random() < 0.5:
            pl = pilot_pulse(rng, fs=fs, pulse_s=float(rng.uniform(0.5, 1.5)),
                             amplitude=config.stick_amplitude * float(rng.uniform(0.3, 0.6)), config=config,
                             lead_s=0.5, tail_s=2.0, sign=int(rng.choice([-1, 1])))
            add(pl.stick, "pulse", pl.start_s, pl.end_s)
        # quiet >= 8 s before the 3-2-1-1
        add(quiet_trim(rng, fs=fs, duration_s=float(rng.uniform(8.5, 11.0)), rms=config.quiet_stick_rms))
        # the 3-2-1-1, short enough for the Table-1 window
        T_max = (dur - 1.0) / 7.4
        for _ in range(50):
            T = float(rng.uniform(config.pulse_mean_s - config.pulse_spread_s,
                                  config.pulse_mean_s + config.pulse_spread_s))
            T = min(T, T_max)
            A = config.stick_amplitude * float(rng.uniform(0.9, 1.1))
            man = pilot_3211(rng, fs=fs, pulse_s=T, amplitude=A, config=config)
            if man.end_s - man.start_s <= dur - 0.8:
                break
        L_in = man.end_s - man.start_s
        pre = min(3.0, 0.35 * (dur - L_in))
        rest = dur - L_in - pre
        t_in0 = (k0 + n_cur) / fs
        start_s, end_s = t_in0 + man.start_s, t_in0 + man.end_s
        add(man.stick)
        # quiet settling >= 12 s and past the end of the window
        t_settle = max(12.0, rest + 2.0) + float(rng.uniform(0.5, 4.0))
        n_set = int(round(t_settle * fs)) - 1  # man.stick already holds one sample past end
        add(quiet_trim(rng, fs=fs, duration_s=n_set / fs, rms=config.quiet_stick_rms))
        if i == len(segs) - 1:  # return to base: a last stretch of corrections
            t_end = float(rng.uniform(15.0, 25.0))
            add(pilot_corrections(rng, fs=fs, duration_s=t_end, rms=config.correction_rms * 1.5,
                                  bandwidth_hz=config.correction_bandwidth_hz), "corrections", 0.0, t_end)
        stick = np.concatenate(parts)
        res, state = _simulate(aircraft, sp, gear_down=gd, stick=stick, mach=mach, alt_ft=alt, config=config,
                               rng=rng, loop_gain=None, turbulence=True, noise=True, state=state)
        n = len(stick)
        # Mach / altitude: ramp over the transition, then constant (+ measurement noise)
        m_arr = np.full(n, mach)
        h_arr = np.full(n, alt)
        ramp = _smoothstep(n_tr)
        m_arr[:n_tr] = prev_cond[0] + (mach - prev_cond[0]) * ramp
        h_arr[:n_tr] = prev_cond[1] + (alt - prev_cond[1]) * ramp
        if i == len(segs) - 1:
            n_end = int(round(t_end * fs))
            ramp2 = _smoothstep(n_end)
            m_arr[n - n_end:] = mach - 0.03 * ramp2
            h_arr[n - n_end:] = alt - 1000.0 * ramp2
        m_arr = m_arr + config.mach_noise * rng.standard_normal(n)
        h_arr = h_arr + config.alt_noise_ft * rng.standard_normal(n)
        prev_cond = (mach, alt)
        for key in ("stick", "p1_deg", "p2_deg", "q_dps", "nz_g"):
            cols[key].append(res[key])
        cols["mach"].append(m_arr)
        cols["alt_ft"].append(h_arr)
        cols["gear"].append(np.full(n, gd))
        ml = _margins_dict(loop_margins(broken_loop(aircraft, design, gd)))
        mt = _margins_dict(loop_margins(broken_loop(aircraft, sp, gd)))
        truth_segs.append({
            "name": name, "start_s": start_s, "end_s": end_s,
            "window_start_s": start_s - pre, "window_end_s": start_s - pre + dur, "duration_s": dur,
            "mach": mach, "alt_ft": alt, "gear_down": gd, "pulse_s": man.pulse_s, "amplitude": man.amplitude,
            "true_params": sp.as_dict(), "design_params": design.as_dict(),
            "true_margins": mt, "linear_margins": ml, "other_inputs": others,
        })
        k0 += n
    K = k0
    df = pd.DataFrame({
        "time_s": np.arange(K, dtype=np.float64) / fs,
        "stick_pitch": np.concatenate(cols["stick"]),
        "p1_deg": np.concatenate(cols["p1_deg"]),
        "p2_deg": np.concatenate(cols["p2_deg"]),
        "q_dps": np.concatenate(cols["q_dps"]),
        "nz_g": 1.0 + np.concatenate(cols["nz_g"]),
        "mach": np.concatenate(cols["mach"]),
        "alt_ft": np.concatenate(cols["alt_ft"]),
        "gear_down": np.concatenate(cols["gear"]).astype(bool),
    })
    truth = {
        "flight": int(flight_no), "aircraft": aircraft.name, "seed": int(seed), "sample_rate_hz": float(fs),
        "duration_s": K / fs, "sim_config": asdict(config), "segments": truth_segs,
    }
    return df, truth


# --------------------------------------------------------------------------- files


def _clean(o):
    """JSON-ready copy: floats at a fixed 12 significant digits, non-finite -> None."""
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (int, np.integer)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        v = float(o)
        return float(f"{v:.12g}") if math.isfinite(v) else None
    return o


def _atomic_write(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; the logs are for everyone
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_flight(out_dir: str | Path, df, truth: dict) -> tuple[Path, Path]:
    """Write ``flight_<NNN>.parquet`` and ``flight_<NNN>.truth.json`` atomically in ``out_dir``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out_dir)
    f = int(truth["flight"])
    pq_path = out / f"flight_{f:03d}.parquet"
    js_path = out / f"flight_{f:03d}.truth.json"
    fields = [pa.field("time_s", pa.float64()), pa.field("stick_pitch", pa.float64()),
              pa.field("p1_deg", pa.float64()), pa.field("p2_deg", pa.float64()),
              pa.field("q_dps", pa.float64()), pa.field("nz_g", pa.float64()),
              pa.field("mach", pa.float64()), pa.field("alt_ft", pa.float64()),
              pa.field("gear_down", pa.bool_())]
    meta = {b"flight": str(f).encode("utf-8"), b"aircraft": str(truth["aircraft"]).encode("utf-8"),
            b"sample_rate_hz": repr(float(truth["sample_rate_hz"])).encode("utf-8")}
    schema = pa.schema(fields, metadata=meta)
    table = pa.Table.from_arrays([pa.array(df[fl.name].to_numpy(), type=fl.type) for fl in fields], schema=schema)
    _atomic_write(pq_path, lambda p: pq.write_table(table, p))
    text = json.dumps(_clean(truth), sort_keys=True, indent=1, allow_nan=False) + "\n"
    _atomic_write(js_path, lambda p: Path(p).write_text(text, encoding="utf-8"))
    return pq_path, js_path


def write_campaign(out_dir: str | Path, *, seed: int = 0,
                   campaign_path: str | Path = Path("configs/campaign/default.toml"),
                   aircraft_dir: str | Path = Path("configs/aircraft"),
                   config: SimConfig | None = None, flights=None) -> list[Path]:
    """Write the synthetic campaign: ``flight_<NNN>.parquet`` + ``.truth.json`` per flight.

    Deterministic: the same seed gives byte-identical files.  ``flights`` restricts
    the flights written (default: every flight of the campaign, in order).
    ``config`` defaults to :class:`SimConfig` updated by the campaign file's
    ``[simulator]`` table (noise, turbulence, mismatch, pilot: any SimConfig field).
    Returns the paths written (parquet, truth, parquet, truth, ...).
    """
    camp = load_campaign(campaign_path)
    if config is None:
        config = sim_config_from(camp.get("simulator", {}), where=str(campaign_path))
    ac = load_aircraft(camp.get("aircraft", "lca-like"), aircraft_dir)
    segs = camp["segment"]
    order = []
    for s in segs:
        if int(s["flight"]) not in order:
            order.append(int(s["flight"]))
    if flights is not None:
        order = [f for f in order if f in set(int(x) for x in flights)]
    paths: list[Path] = []
    for f in order:
        df, truth = simulate_flight(ac, f, segs, config=config, seed=seed)
        paths.extend(write_flight(out_dir, df, truth))
    return paths

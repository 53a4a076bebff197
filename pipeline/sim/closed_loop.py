"""The sampled-data closed loop at the FCS rate (DESIGN.md §2), integrated frame by frame.

Sensors q and Nz are sampled at ``t = kT`` (plus white sensor noise), the
digital controller (the aircraft's ``controller(gear, mach, alt_ft).q/.nz`` in its
``.discrete(dt)`` form) and the stick-path filter (``stick_filter.discrete(dt)``)
give ``P2 = P1 - g (C_q q + C_nz Nz)``, which leaves through a zero-order hold,
waits the computation delay ``tau = N T + t_f`` (the actuator input switches at
``kT + t_f`` inside each frame) and drives the continuous actuator and airframe,
propagated exactly by :mod:`pipeline.sim.frame_maps`.  Vertical Dryden
turbulence ``w_g`` (held per sub-step) enters as an angle-of-attack disturbance
``alpha_g = w_g / V`` through the airframe's gust column and its direct Nz term
(see :func:`pipeline.model.loop.airframe_ss`).  With actuator rate / position
limits an approximate sub-step loop is used instead; the linear path is exact.

All signals are deviations from trim.

Gain schedule: the control law of a chunk is the aircraft's schedule evaluated
once, at the chunk's nominal ``mach`` / ``alt_ft`` (the test point), not
continuously along the flight.  The simulator holds the airframe (the design
table at the point, perturbed) and the gust's airspeed at that same condition for
the whole chunk, transition included, so the law must be the one of that
condition too: the loop flown is then exactly the loop whose truth margins
(:func:`pipeline.model.loop.broken_loop` at the point) the truth sidecar records,
and a linear time-invariant loop is what Methods I-III assume over a segment.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.signal import lfilter

from ..model.aircraft import Aircraft, ShortPeriod
from ..model.atmosphere import dryden_gust, true_airspeed_mps
from ..model.loop import airframe_ss, tf_lfilter, tf_ss, zoh_integrals
from .config import SimConfig
from .frame_maps import FrameMaps, frame_maps

__all__ = ["LoopState", "ControllerSS", "controller_ss", "controller_step", "transfer_controller_state",
           "simulate_chunk", "simulate_closed_loop"]

#: deg per rad
R2D = 180.0 / math.pi


class ControllerSS(NamedTuple):
    """The digital law's two feedback paths as one discrete state-space: input [q, Nz], output
    C_q q + C_nz Nz (the q path's states first).  Made by :func:`controller_ss`, stepped by
    :func:`controller_step`; the JSBSim flights (:mod:`pipeline.jsbsim.fly`) fly the same law with them."""

    A: np.ndarray
    B: np.ndarray  #: (n, 2)
    C: np.ndarray  #: (n,)
    D: np.ndarray  #: (2,)
    nq: int  #: states of the q path (the first ``nq``); the Nz path's follow


def controller_ss(aircraft: Aircraft, gear_down: bool, mach: float, alt_ft: float) -> ControllerSS:
    """The aircraft's controller of ``gear_down`` at (``mach``, ``alt_ft``), discretised at its FCS rate,
    as one :class:`ControllerSS`."""
    ctl = aircraft.controller(gear_down, mach, alt_ft)
    cq, cn = tf_ss(ctl.q.discrete(aircraft.dt)), tf_ss(ctl.nz.discrete(aircraft.dt))
    nq, nn = cq.A.shape[0], cn.A.shape[0]
    A = np.zeros((nq + nn, nq + nn))
    A[:nq, :nq], A[nq:, nq:] = cq.A, cn.A
    B = np.zeros((nq + nn, 2))
    B[:nq, 0], B[nq:, 1] = cq.B[:, 0], cn.B[:, 0]
    C = np.concatenate([cq.C[0], cn.C[0]])
    D = np.array([cq.D[0, 0], cn.D[0, 0]])
    return ControllerSS(A, B, C, D, nq)


def transfer_controller_state(xc: np.ndarray, old: ControllerSS, new: ControllerSS) -> np.ndarray:
    """The controller state to go on with when the configuration (gear) changes from ``old`` to ``new``.

    Same state counts: ``xc`` as it is (the filters go on; a scheduled or reconfigured gain changes
    their output at once).  Different counts (a user's gear-down filter of another order): a
    bumpless transfer, path by path, the smallest new state whose output ``C_new x_new`` equals the
    old path's ``C_old x_old`` (its least-norm solution), so that the feedback does not jump.
    """
    if old.A.shape == new.A.shape and old.nq == new.nq:
        return xc
    out = np.zeros(new.A.shape[0])
    for so, sn in ((slice(0, old.nq), slice(0, new.nq)), (slice(old.nq, None), slice(new.nq, None))):
        c = new.C[sn]
        cc = float(c @ c)
        if cc > 0:
            out[sn] = c * (float(old.C[so] @ xc[so]) / cc)
    return out


@dataclass
class LoopState:
    """Everything that carries over between consecutive simulation chunks."""

    x: np.ndarray  #: continuous actuator + airframe state
    xc: np.ndarray  #: controller state
    xs: np.ndarray  #: stick-filter state (lfilter zi)
    u_hist: np.ndarray  #: P2 of the last N+1 frames, oldest first
    xg: np.ndarray | None  #: gust-filter state
    act: np.ndarray  #: limited path only: [limited elevon deg] (empty until used)
    ctl: ControllerSS | None = None  #: the controller ``xc`` belongs to (None: unknown, taken as the next one)


class _Exogenous(NamedTuple):
    """The inputs of one chunk that do not depend on the loop, per frame k."""

    p1: np.ndarray  #: (K,) stick-filter output P1, deg
    ag: np.ndarray  #: (K, substeps) gust angle of attack held in each sub-step, deg
    W: np.ndarray  #: (K, n) gust contribution to the continuous state over each frame
    yg: np.ndarray  #: (K, 2) direct gust term on [q, Nz] at t = kT
    nq: np.ndarray  #: (K,) q sensor noise, deg/s
    nn: np.ndarray  #: (K,) Nz sensor noise, g


def _gust(rng, fm: FrameMaps, config: SimConfig, *, K: int, S: int, dt: float, V: float, on: bool,
          xg: np.ndarray | None):
    """Turbulence on the sub-step grid: ``(w_g m/s, gust state, alpha_g deg (K, S), W, yg)``."""
    if on and config.turbulence_sigma_mps > 0 and K > 0:
        wg, xg = dryden_gust(rng, K * S, dt / S, V, config.turbulence_sigma_mps, config.turbulence_length_m, xg)
    else:
        wg = np.zeros(K * S)
    ag = (wg / V * R2D).reshape(K, S) if K else np.zeros((0, S))
    W = ag @ fm.Mg  # (K, n): gust contribution over each frame
    yg = np.outer(ag[:, 0], fm.d_gust) if K else np.zeros((0, 2))  # direct term at t = kT
    return wg, xg, ag, W, yg


def _sensor_noise(rng, config: SimConfig, K: int, on: bool) -> tuple[np.ndarray, np.ndarray]:
    """White q and Nz sensor noise at the frames (q drawn first), or zeros."""
    if on:
        nq = config.q_noise_dps * rng.standard_normal(K)
        nn = config.nz_noise_g * rng.standard_normal(K)
    else:
        nq = np.zeros(K)
        nn = np.zeros(K)
    return nq, nn


def controller_step(ctl: ControllerSS, xc: np.ndarray, mq, mn, p1k, g: float):
    """One frame of the law: from the measured q ``mq`` (deg/s) and Nz ``mn`` (g), the state ``xc`` and the
    stick path's ``p1k`` (deg), ``(P2 = p1k - g (C_q q + C_nz Nz), the next controller state)``; ``g``
    scales the feedback (the loop gain)."""
    fb = ctl.C @ xc + ctl.D[0] * mq + ctl.D[1] * mn
    xc = ctl.A @ xc + ctl.B[:, 0] * mq + ctl.B[:, 1] * mn
    return p1k - g * fb, xc


def _run_linear(fm: FrameMaps, ctl: ControllerSS, ex: _Exogenous, g: float, x: np.ndarray, xc: np.ndarray,
                hist: np.ndarray, off: int):
    """The exact linear path: ``(x, xc, q_true, nz_true, p2)``; ``hist[off + k]`` receives P2[k]."""
    K = len(ex.p1)
    q_true, nz_true, p2 = np.empty(K), np.empty(K), np.empty(K)
    Cq_row, Cn_row = fm.C[0], fm.C[1]
    Phi, Go, Gn = fm.Phi, fm.G_old, fm.G_new
    N = fm.N
    for k in range(K):
        yq = Cq_row @ x + ex.yg[k, 0]
        yn = Cn_row @ x + ex.yg[k, 1]
        mq = yq + ex.nq[k]
        mn = yn + ex.nn[k]
        u, xc = controller_step(ctl, xc, mq, mn, ex.p1[k], g)
        hist[off + k] = u
        q_true[k], nz_true[k], p2[k] = yq, yn, u
        x = Phi @ x + Go * hist[off + k - N - 1] + Gn * hist[off + k - N] + ex.W[k]
    return x, xc, q_true, nz_true, p2


def _limited_propagators(aircraft: Aircraft, sp: ShortPeriod, fm: FrameMaps):
    """Actuator and airframe apart, with each frame piece's own exact propagators."""
    act = tf_ss(aircraft.actuator)
    af, gust_col = airframe_ss(sp, aircraft.nz_offset_m)
    props = []
    for Lp, old, j in fm.pieces:
        Ea, Ga = zoh_integrals(act.A, act.B, Lp)
        Ef, Gf = zoh_integrals(af.A, np.column_stack([af.B[:, 0], gust_col]), Lp)
        props.append((Lp, old, j, Ea, Ga[:, 0], Ef, Gf[:, 0], Gf[:, 1]))
    return act, af, props


def _run_limited(aircraft: Aircraft, sp: ShortPeriod, fm: FrameMaps, config: SimConfig, ctl: ControllerSS,
                 ex: _Exogenous, g: float, x: np.ndarray, xc: np.ndarray, act0: np.ndarray, hist: np.ndarray,
                 off: int):
    """Sub-step loop with actuator rate/position limits on the elevon (approximate, first order).

    The actuator's linear output is limited; the limited elevon, averaged over each
    piece, drives the airframe through its own exact piece propagators.
    Returns ``(x, xc, [limited elevon], q_true, nz_true, p2)``.
    """
    act, af, props = _limited_propagators(aircraft, sp, fm)
    na = act.A.shape[0]
    rate = math.inf if config.actuator_rate_limit_dps is None else float(config.actuator_rate_limit_dps)
    pos = math.inf if config.actuator_position_limit_deg is None else float(config.actuator_position_limit_deg)
    K = len(ex.p1)
    q_true, nz_true, p2 = np.empty(K), np.empty(K), np.empty(K)
    xa, xf = x[:na].copy(), x[na:].copy()
    delta = float(act.C[0] @ xa) if len(act0) == 0 else float(act0[0])
    N = fm.N
    for k in range(K):
        yq = float(af.C[0] @ xf) + ex.yg[k, 0]
        yn = float(af.C[1] @ xf) + float(af.D[1, 0]) * delta + ex.yg[k, 1]
        mq, mn = yq + ex.nq[k], yn + ex.nn[k]
        u, xc = controller_step(ctl, xc, mq, mn, ex.p1[k], g)
        hist[off + k] = u
        q_true[k], nz_true[k], p2[k] = yq, yn, u
        for Lp, old, j, Ea, Ga, Ef, Gf, Gg in props:
            uin = hist[off + k - N - 1] if old else hist[off + k - N]
            xa = Ea @ xa + Ga * uin
            target = float(act.C[0] @ xa)
            new = delta + min(max(target - delta, -rate * Lp), rate * Lp)
            new = min(max(new, -pos), pos)
            xf = Ef @ xf + Gf * (0.5 * (delta + new)) + Gg * ex.ag[k, j]
            delta = new
    # the limited elevon is carried over to the next chunk with the states
    return np.concatenate([xa, xf]), xc, np.array([delta]), q_true, nz_true, p2


def _initial_state(fm: FrameMaps, ctl: ControllerSS, stick_den: np.ndarray) -> LoopState:
    """Trim: every state zero, no gust state yet, no limited elevon yet."""
    n = fm.Phi.shape[0]
    return LoopState(np.zeros(n), np.zeros(ctl.A.shape[0]), np.zeros(len(stick_den) - 1), np.zeros(fm.N + 1),
                     None, np.zeros(0))


def simulate_chunk(aircraft: Aircraft, sp: ShortPeriod, *, gear_down: bool, stick: np.ndarray, mach: float,
                   alt_ft: float, config: SimConfig, rng: np.random.Generator, loop_gain: float | None,
                   turbulence: bool, noise: bool, state: LoopState | None) -> tuple[dict, LoopState]:
    """One chunk of closed-loop flight, going on from ``state`` (``None``: from trim).

    Parameters as :func:`simulate_closed_loop`, plus ``state``.  Random draws:
    the gust (warm-up first, when there is no gust state yet), then the q and
    the Nz sensor noise.

    Returns
    -------
    out : dict of arrays
        As :func:`simulate_closed_loop`.
    state : LoopState
        The loop at the end of the chunk, for the next one.
    """
    stick = np.asarray(stick, dtype=float)
    K = len(stick)
    dt = aircraft.dt
    S = int(config.substeps)
    if S < 1:
        raise ValueError("substeps must be >= 1")
    g = config.loop_gain if loop_gain is None else float(loop_gain)
    fm = frame_maps(aircraft, sp, S)
    ctl = controller_ss(aircraft, gear_down, mach, alt_ft)
    # stick filter (open loop: P1 does not depend on the loop)
    bs, as_ = tf_lfilter(aircraft.stick_filter.discrete(dt))
    if state is None:
        state = _initial_state(fm, ctl, as_)
    xc0 = state.xc if state.ctl is None else transfer_controller_state(state.xc, state.ctl, ctl)
    p1, zs = lfilter(bs, as_, stick, zi=state.xs)
    # turbulence on the sub-step grid, alpha_g in deg
    V = true_airspeed_mps(mach, alt_ft)
    wg, xg, ag, W, yg = _gust(rng, fm, config, K=K, S=S, dt=dt, V=V, on=turbulence, xg=state.xg)
    ex = _Exogenous(p1, ag, W, yg, *_sensor_noise(rng, config, K, noise))
    L = fm.N + 1
    # u_hist[-1] is P2[k-1]; the delay line holds P2[k-L] ... P2[k-1]
    hist = np.concatenate([state.u_hist, np.zeros(K)])
    off = L  # hist[off + k] = P2[k]
    if config.actuator_rate_limit_dps is None and config.actuator_position_limit_deg is None:
        x, xc, q_true, nz_true, p2 = _run_linear(fm, ctl, ex, g, state.x.copy(), xc0.copy(), hist, off)
        act = state.act
    else:
        x, xc, act, q_true, nz_true, p2 = _run_limited(aircraft, sp, fm, config, ctl, ex, g, state.x.copy(),
                                                       xc0.copy(), state.act, hist, off)
    out = {
        "stick": stick.copy(),
        "p1_deg": np.asarray(p1, dtype=float),
        "p2_deg": p2,
        "q_dps": q_true + ex.nq,
        "nz_g": nz_true + ex.nn,
        "q_true_dps": q_true,
        "nz_true_g": nz_true,
        "wg_mps": wg.reshape(K, S)[:, 0].copy() if K else np.zeros(0),
    }
    return out, LoopState(x, xc, zs, hist[K: K + L].copy(), xg, act, ctl)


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
        Selects the controller (scheduled at ``mach``, ``alt_ft`` if the aircraft has a gain schedule).
    stick
        Stick samples, ``stick[k]`` read by the computer at ``t = kT``.
    mach, alt_ft
        Flight condition (true airspeed for the gust, ISA; the gain schedule's condition, held for the run).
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
    out, _ = simulate_chunk(aircraft, sp, gear_down=gear_down, stick=stick, mach=mach, alt_ft=alt_ft,
                            config=config, rng=rng, loop_gain=loop_gain, turbulence=turbulence, noise=noise,
                            state=None)
    return out

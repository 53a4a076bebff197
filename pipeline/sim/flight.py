"""A whole simulated test flight: test blocks of hand-flown inputs, one log and its truth.

Each test block (one per segment of the campaign) is a transition from the
previous point, quiet trim, other pilot activity, quiet, the 3-2-1-1 and quiet
settling; the loop (:func:`pipeline.sim.closed_loop.simulate_chunk`) flies the
"flight" airframe of the point and carries its state over from block to block.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..estimate.margins.classical import loop_margins
from ..model.aircraft import Aircraft, ShortPeriod
from ..model.loop import broken_loop
from .airframe import flight_aircraft, offset_aircraft
from .closed_loop import LoopState, simulate_chunk
from .config import SimConfig
from .pilot import Manoeuvre, pilot_3211, pilot_corrections, pilot_doublet, pilot_pulse, quiet_trim

__all__ = ["flight_seed", "simulate_flight", "block_stick", "block_truth", "margins_dict", "BlockStick", "LOG_COLUMNS",
           "MARGIN_KEYS"]

#: The log's channels as (DataFrame column, per-block record key), in contract order after time_s
#: (the built-in and the JSBSim flights, :mod:`pipeline.jsbsim.fly`, assemble their logs by it).
LOG_COLUMNS = (("stick_pitch", "stick"), ("p1_deg", "p1_deg"), ("p2_deg", "p2_deg"), ("q_dps", "q_dps"),
               ("nz_g", "nz_g"), ("mach", "mach"), ("alt_ft", "alt_ft"), ("gear_down", "gear"))


def flight_seed(seed: int, flight_no: int) -> np.random.Generator:
    """The flight's random generator, derived deterministically from (seed, flight)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(flight_no)]))


#: The margins a truth sidecar records (``true_margins``, ``linear_margins``), in order.
MARGIN_KEYS = ("gm_db", "wpc_hz", "gm_lower_db", "pm_deg", "wgc_hz")


def margins_dict(m) -> dict[str, float]:
    """The truth's margins (:data:`MARGIN_KEYS`) of a :class:`pipeline.estimate.margins.classical.Margins`, as plain floats."""
    return {k: float(getattr(m, k)) for k in MARGIN_KEYS}


def _smoothstep(n: int) -> np.ndarray:
    """A raised-cosine ramp from 0 to 1 over ``n`` samples."""
    if n <= 1:
        return np.ones(max(n, 0))
    t = np.arange(n) / (n - 1)
    return 0.5 - 0.5 * np.cos(np.pi * t)


@dataclass
class _Stick:
    """One test block's stick, assembled piece by piece, and the other inputs' log times."""

    fs: float  #: sample rate, Hz
    k0: int  #: frames of the flight before the block
    parts: list = field(default_factory=list)
    others: list = field(default_factory=list)  #: ``{"kind", "start_s", "end_s"}`` in log time
    n: int = 0  #: samples so far

    def now_s(self) -> float:
        """Log time of the next sample."""
        return (self.k0 + self.n) / self.fs

    def add(self, a, kind=None, start=None, end=None) -> None:
        """Append ``a``; with ``kind``, note it as another input from ``start`` to ``end`` s into ``a``."""
        if kind is not None:
            self.others.append({"kind": kind, "start_s": self.now_s() + start, "end_s": self.now_s() + end})
        self.parts.append(np.asarray(a, dtype=float))
        self.n += len(a)


@dataclass
class BlockStick:
    """What one test block's stick gives the rest of the flight (:func:`block_stick`)."""

    stick: np.ndarray
    others: list
    n_transition: int  #: samples of the transition ramp at the start
    return_s: float | None  #: length of the last block's return-to-base stretch, s
    manoeuvre: Manoeuvre  #: the 3-2-1-1
    start_s: float  #: log time the 3-2-1-1 starts
    end_s: float
    pre_s: float  #: Table-1 window before the input, s


def _other_activity(rng: np.random.Generator, st: _Stick, config: SimConfig) -> None:
    """A doublet and/or corrections, sometimes a single pulse."""
    fs = st.fs
    choice = int(rng.integers(0, 3))
    if choice in (0, 2):
        dbl = pilot_doublet(rng, fs=fs, pulse_s=float(rng.uniform(0.6, 1.3)),
                            amplitude=config.stick_amplitude * float(rng.uniform(0.4, 0.8)), config=config,
                            lead_s=0.5, tail_s=float(rng.uniform(3.0, 5.0)), sign=int(rng.choice([-1, 1])))
        st.add(dbl.stick, "doublet", dbl.start_s, dbl.end_s)
    if choice in (1, 2):
        tc = float(rng.uniform(5.0, 10.0))
        st.add(pilot_corrections(rng, fs=fs, duration_s=tc, rms=config.correction_rms,
                                 bandwidth_hz=config.correction_bandwidth_hz), "corrections", 0.0, tc)
    if choice == 1 and rng.random() < 0.5:
        pl = pilot_pulse(rng, fs=fs, pulse_s=float(rng.uniform(0.5, 1.5)),
                         amplitude=config.stick_amplitude * float(rng.uniform(0.3, 0.6)), config=config,
                         lead_s=0.5, tail_s=2.0, sign=int(rng.choice([-1, 1])))
        st.add(pl.stick, "pulse", pl.start_s, pl.end_s)


def _the_3211(rng: np.random.Generator, fs: float, dur: float, config: SimConfig) -> Manoeuvre:
    """The 3-2-1-1, short enough for the Table-1 window of ``dur`` s."""
    T_max = (dur - 1.0) / 7.4
    for _ in range(50):
        T = float(rng.uniform(config.pulse_mean_s - config.pulse_spread_s,
                              config.pulse_mean_s + config.pulse_spread_s))
        T = min(T, T_max)
        A = config.stick_amplitude * float(rng.uniform(0.9, 1.1))
        man = pilot_3211(rng, fs=fs, pulse_s=T, amplitude=A, config=config)
        if man.end_s - man.start_s <= dur - 0.8:
            break
    return man


def block_stick(rng: np.random.Generator, fs: float, dur: float, config: SimConfig, *, k0: int, first: bool,
                last: bool) -> BlockStick:
    """The stick of one test block whose Table-1 window is ``dur`` s, starting at frame ``k0``: a transition
    (from take-off when ``first``), quiet trim, other pilot activity, quiet, the 3-2-1-1, quiet settling, and
    when ``last`` the return to base, drawn from ``rng`` in that order."""
    st = _Stick(fs, k0)
    # transition (from take-off for the first block)
    t_tr = float(rng.uniform(25.0, 40.0) if first else rng.uniform(35.0, 60.0))
    n_tr = int(round(t_tr * fs))
    tr = pilot_corrections(rng, fs=fs, duration_s=t_tr, rms=config.correction_rms * 1.5,
                           bandwidth_hz=config.correction_bandwidth_hz)
    st.add(tr, "corrections", 0.0, t_tr)
    # quiet trim >= 6 s
    st.add(quiet_trim(rng, fs=fs, duration_s=float(rng.uniform(6.5, 10.0)), rms=config.quiet_stick_rms))
    _other_activity(rng, st, config)
    # quiet >= 8 s before the 3-2-1-1
    st.add(quiet_trim(rng, fs=fs, duration_s=float(rng.uniform(8.5, 11.0)), rms=config.quiet_stick_rms))
    man = _the_3211(rng, fs, dur, config)
    L_in = man.end_s - man.start_s
    pre = min(3.0, 0.35 * (dur - L_in))
    rest = dur - L_in - pre
    t_in0 = st.now_s()
    start_s, end_s = t_in0 + man.start_s, t_in0 + man.end_s
    st.add(man.stick)
    # quiet settling >= 12 s and past the end of the window
    t_settle = max(12.0, rest + 2.0) + float(rng.uniform(0.5, 4.0))
    n_set = int(round(t_settle * fs)) - 1  # man.stick already holds one sample past end
    st.add(quiet_trim(rng, fs=fs, duration_s=n_set / fs, rms=config.quiet_stick_rms))
    t_end = None
    if last:  # return to base: a last stretch of corrections
        t_end = float(rng.uniform(15.0, 25.0))
        st.add(pilot_corrections(rng, fs=fs, duration_s=t_end, rms=config.correction_rms * 1.5,
                                 bandwidth_hz=config.correction_bandwidth_hz), "corrections", 0.0, t_end)
    return BlockStick(np.concatenate(st.parts), st.others, n_tr, t_end, man, start_s, end_s, pre)


def _mach_alt(rng: np.random.Generator, blk: BlockStick, n: int, fs: float, mach: float, alt: float,
              prev_cond: tuple[float, float], config: SimConfig) -> tuple[np.ndarray, np.ndarray]:
    """Mach / altitude: ramp over the transition, then constant (+ measurement noise)."""
    m_arr = np.full(n, mach)
    h_arr = np.full(n, alt)
    n_tr = blk.n_transition
    ramp = _smoothstep(n_tr)
    m_arr[:n_tr] = prev_cond[0] + (mach - prev_cond[0]) * ramp
    h_arr[:n_tr] = prev_cond[1] + (alt - prev_cond[1]) * ramp
    if blk.return_s is not None:  # the last block: down and slower on the way back to base
        n_end = int(round(blk.return_s * fs))
        ramp2 = _smoothstep(n_end)
        m_arr[n - n_end:] = mach - 0.03 * ramp2
        h_arr[n - n_end:] = alt - 1000.0 * ramp2
    m_arr = m_arr + config.mach_noise * rng.standard_normal(n)
    h_arr = h_arr + config.alt_noise_ft * rng.standard_normal(n)
    return m_arr, h_arr


def _truth_segment(aircraft: Aircraft, name: str, seg: dict, blk: BlockStick, sp: ShortPeriod,
                   design: ShortPeriod) -> dict:
    """The truth of one test point (see :func:`simulate_flight`)."""
    gd = bool(seg["gear_down"])
    mach, alt = float(seg["mach"]), float(seg["alt_ft"])
    # the law flown at the point (scheduled at its nominal condition, as in the simulation)
    ml = margins_dict(loop_margins(broken_loop(aircraft, design, gd, mach=mach, alt_ft=alt)))
    mt = margins_dict(loop_margins(broken_loop(aircraft, sp, gd, mach=mach, alt_ft=alt)))
    return {**block_truth(name, seg, blk), "true_params": sp.as_dict(), "design_params": design.as_dict(),
            "true_margins": mt, "linear_margins": ml}


def block_truth(name: str, seg: dict, blk: BlockStick) -> dict:
    """The truth of a test block that does not depend on the airframe: its times, the Table-1 window, the
    condition, the 3-2-1-1 and the other inputs (shared with the JSBSim flights, :mod:`pipeline.jsbsim.fly`)."""
    dur = float(seg["duration_s"])
    start_s, pre, man = blk.start_s, blk.pre_s, blk.manoeuvre
    return {
        "name": name, "start_s": start_s, "end_s": blk.end_s,
        "window_start_s": start_s - pre, "window_end_s": start_s - pre + dur, "duration_s": dur,
        "mach": float(seg["mach"]), "alt_ft": float(seg["alt_ft"]), "gear_down": bool(seg["gear_down"]),
        "pulse_s": man.pulse_s, "amplitude": man.amplitude, "other_inputs": blk.others,
    }


def _fly_block(aircraft: Aircraft, seg: dict, *, rng: np.random.Generator, config: SimConfig, k0: int,
               first: bool, last: bool, prev_cond: tuple[float, float],
               state: LoopState | None) -> tuple[dict, BlockStick, ShortPeriod, ShortPeriod, LoopState]:
    """Fly one test block: ``(log columns, block, flight airframe, design airframe, loop state)``."""
    fs = aircraft.sample_rate_hz
    gd = bool(seg["gear_down"])
    mach, alt = float(seg["mach"]), float(seg["alt_ft"])
    design = aircraft.model_at(mach, alt, gd)
    if config.offset_max_pct > 0:
        def stable(x: ShortPeriod) -> bool:
            return broken_loop(aircraft, x, gd, mach=mach, alt_ft=alt).spectral_radius() < 1.0
        den = ((config.offset_denominator_min_pct, config.offset_denominator_max_pct)
               if config.offset_denominator_max_pct >= 0 else None)
        sp = offset_aircraft(design, rng, min_pct=config.offset_min_pct, max_pct=config.offset_max_pct,
                             bounds=aircraft.bounds.around(design) if config.offset_within_bounds else None,
                             accept=stable, denominator_pct=den)
    else:
        sp = flight_aircraft(design, rng, config.mismatch_pct)
    blk = block_stick(rng, fs, float(seg["duration_s"]), config, k0=k0, first=first, last=last)
    res, state = simulate_chunk(aircraft, sp, gear_down=gd, stick=blk.stick, mach=mach, alt_ft=alt,
                                config=config, rng=rng, loop_gain=None, turbulence=True, noise=True, state=state)
    n = len(blk.stick)
    m_arr, h_arr = _mach_alt(rng, blk, n, fs, mach, alt, prev_cond, config)
    cols = {key: res[key] for key in ("stick", "p1_deg", "p2_deg", "q_dps", "nz_g")}
    cols.update(mach=m_arr, alt_ft=h_arr, gear=np.full(n, gd))
    return cols, blk, sp, design, state


def _log_frame(cols: dict[str, list[np.ndarray]], K: int, fs: float):
    """The whole flight's log (DESIGN.md §5) from the blocks' columns."""
    import pandas as pd

    data = {"time_s": np.arange(K, dtype=np.float64) / fs}
    for name, key in LOG_COLUMNS:
        data[name] = np.concatenate(cols[key])
    data["nz_g"] = 1.0 + data["nz_g"]
    data["gear_down"] = data["gear_down"].astype(bool)
    return pd.DataFrame(data)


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
    segs = [s for s in segments if int(s["flight"]) == int(flight_no)]
    if not segs:
        raise ValueError(f"no segments for flight {flight_no}")
    rng = flight_seed(seed, flight_no)
    fs = aircraft.sample_rate_hz
    state = None
    cols: dict[str, list[np.ndarray]] = {key: [] for _, key in LOG_COLUMNS}
    k0 = 0  # frames written so far
    prev_cond = (float(segs[0]["mach"]) - 0.04, float(segs[0]["alt_ft"]) - 1500.0)
    truth_segs = []
    for i, s in enumerate(segs):
        blk_cols, blk, sp, design, state = _fly_block(aircraft, s, rng=rng, config=config, k0=k0, first=i == 0,
                                                      last=i == len(segs) - 1, prev_cond=prev_cond, state=state)
        prev_cond = (float(s["mach"]), float(s["alt_ft"]))
        for key, a in blk_cols.items():
            cols[key].append(a)
        truth_segs.append(_truth_segment(aircraft, f"F{int(flight_no)}_seg{i + 1}", s, blk, sp, design))
        k0 += len(blk.stick)
    truth = {
        "flight": int(flight_no), "aircraft": aircraft.name, "seed": int(seed), "sample_rate_hz": float(fs),
        "duration_s": k0 / fs, "sim_config": asdict(config), "segments": truth_segs,
    }
    return _log_frame(cols, k0, fs), truth

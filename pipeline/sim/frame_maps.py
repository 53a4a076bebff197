"""Exact per-frame propagators of the simulator's continuous part (actuator x airframe).

The continuous part (``series(tf_ss(actuator), airframe_ss(sp))``) is propagated
exactly with matrix exponentials over sub-steps: each frame is cut at the
uniform sub-step instants *and* at the delay instant, every piece gets its own
``zoh_integrals`` propagator, and the pieces are composed once into per-frame
maps.  This is deliberately a different construction from
:func:`pipeline.model.loop.discretize_delayed`, so that the simulator checks the loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.aircraft import Aircraft, ShortPeriod
from ..model.loop import airframe_ss, series, split_delay, tf_ss, zoh_integrals

__all__ = ["FrameMaps", "frame_pieces", "frame_maps"]


@dataclass(frozen=True)
class FrameMaps:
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


def frame_pieces(dt: float, frac_s: float, substeps: int) -> list[tuple[float, float, bool, int]]:
    """The frame cut at the sub-step instants and at the delay instant.

    Parameters
    ----------
    dt : float
        Frame time T, s.
    frac_s : float
        Fractional delay t_f, s (``0 <= t_f < T``).
    substeps : int
        Uniform sub-steps per frame.

    Returns
    -------
    list of (t0, t1, old, j)
        Each piece's start and end in the frame (s), whether the actuator input
        is still the previous P2 (``t < t_f``), and the sub-step it lies in.
    """
    h = dt / substeps
    cuts = sorted(set([j * h for j in range(substeps + 1)] + ([frac_s] if 0.0 < frac_s < dt else [])))
    out = []
    for t0, t1 in zip(cuts[:-1], cuts[1:]):
        if t1 - t0 <= 1e-15 * dt:
            continue
        j = min(int(math.floor((t0 + 1e-12 * dt) / h)), substeps - 1)
        out.append((t0, t1, t0 < frac_s - 1e-15 * dt, j))
    return out


def frame_maps(aircraft: Aircraft, sp: ShortPeriod, substeps: int) -> FrameMaps:
    """Compose the pieces' exact propagators into the maps of one whole frame.

    Parameters
    ----------
    aircraft : Aircraft
        Frame time, computation delay, actuator, Nz sensor position.
    sp : ShortPeriod
        The airframe flown.
    substeps : int
        Sub-steps per frame (the gust is held per sub-step).

    Returns
    -------
    FrameMaps

    Raises
    ------
    ValueError
        If the actuator has a direct feed-through (it must be strictly proper).
    """
    dt = aircraft.dt
    N, tf_ = split_delay(aircraft.delay_s, dt)
    af, gust_col = airframe_ss(sp, aircraft.nz_offset_m)
    act = tf_ss(aircraft.actuator)
    plant = series(act, af)
    n = plant.A.shape[0]
    na = act.A.shape[0]
    bg = np.zeros(n)
    bg[na:] = gust_col
    Bext = np.column_stack([plant.B[:, 0], bg])
    pcs = frame_pieces(dt, tf_, substeps)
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
    return FrameMaps(Phi, G_old, G_new, Mg, plant.C.copy(), d_gust, N, tf_,
                     tuple((t1 - t0, old, j) for t0, t1, old, j in pcs))

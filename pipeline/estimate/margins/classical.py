"""Gain and phase margins of the broken loop beta (DESIGN.md §2).

All crossings are found, none is assumed unique.  Entry points:

* :func:`model_margins` for a model (a callable beta(f)): a dense log grid,
  every bracketed crossing refined by Brent's method, plus exact real values
  at the ends (f = 0, Nyquist) where a phase crossover may sit exactly;
* :func:`loop_margins` for the exact sampled-data loop, with the stability of
  its nominal closed loop from the closed-loop poles;
* :func:`frd_margins` for a measured frequency response (Method I / II bins):
  crossings between adjacent bins by linear interpolation of gain (dB) and
  unwrapped phase, *counted and reported*: a noisy curve that crosses many
  times is flagged, not silently reduced to one number (python-control #61).

Any python-control system goes through :func:`pipeline.estimate.margins.lti.stability_margins`.

Conventions: critical point beta = -1.  Each phase crossover is classified by
its own gain: where |beta| < 1 it bounds the upper gain margin ``gm_db =
-20 log10 |beta| > 0`` (the smallest is reported), where |beta| > 1 the lower
one ``gm_lower_db < 0`` (the closest to 0 dB).  ``pm_deg = 180 + phase(beta)``
at a gain crossover, wrapped into (-180, 180]; the smallest in magnitude over
all gain crossovers is reported.  A margin of an unstable closed loop is no
margin (``closed loop unstable``).  python-control's ``stability_margins``
reports a single gain margin and does not tell the two sides of an unstable
airframe apart (#784), hence this module.

The ``[methods.zone]`` settings table, :class:`ExclusionZone`, is defined in :mod:`pipeline.estimate.config`
(importable without numpy or scipy, for :mod:`pipeline.settings`) and re-exported here.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import brentq

from ..config import ExclusionZone, wrap180
from ..status import Issue, Status, status_text


@dataclass(frozen=True)
class Crossing:
    """One crossing of the broken-loop response."""

    kind: str  #: "gain" (|beta| = 1) or "phase" (angle beta = -180 mod 360)
    f_hz: float  #: frequency, Hz
    gain_db: float  #: 20 log10 |beta|, dB
    phase_deg: float  #: unwrapped phase of beta, deg


@dataclass(frozen=True)
class ZoneCheck:
    """Result of the exclusion-zone test."""

    passed: bool  #: True when beta stays outside the zone over the checked band
    min_metric: float  #: closest normalised approach (< 1: inside the zone)
    f_hz: float  #: frequency of the closest approach, Hz
    gain_db: float  #: loop gain there, dB
    phase_deg: float  #: loop phase there (wrapped to (-360, 0]), deg


@dataclass(frozen=True)
class Margins:
    """Stability margins of beta (DESIGN.md §2).  NaN where a margin does not exist."""

    gm_db: float  #: upper gain margin, dB (how far the loop gain may rise)
    wpc_hz: float  #: phase crossover of gm_db, Hz
    gm_lower_db: float  #: lower gain margin, dB (negative: how far the gain may fall)
    wpc_lower_hz: float  #: phase crossover of gm_lower_db, Hz
    pm_deg: float  #: phase margin, deg (smallest over the gain crossovers)
    wgc_hz: float  #: gain crossover of pm_deg, Hz
    crossings: tuple[Crossing, ...] = field(default=())  #: every crossing found, in frequency order
    zone: ZoneCheck | None = None  #: exclusion-zone check
    issues: tuple[Issue, ...] = ()  #: what qualifies or prevents these margins (empty: ok)
    closed_loop_stable: bool | None = None  #: nominal closed loop stable (None: not determined)

    @property
    def status(self) -> str:
        """The status words (:func:`pipeline.estimate.status.status_text`)."""
        return status_text(self.issues)


#: Detail of ``no phase crossover``: the upper margin needs a crossover inside the unit circle.
NO_UPPER_CROSSOVER = "none with |beta| < 1"


def _pm_deg(c: Crossing) -> float:
    """Phase margin at one gain crossover: 180 + phase, wrapped into (-180, 180]."""
    return float(wrap180(180.0 + c.phase_deg))


def _classify(crossings: list[Crossing]) -> tuple[float, float, float, float, float, float, list[Issue]]:
    """``gm, wpc, gm_lower, wpc_lower, pm, wgc`` and the issues, from every crossing.

    A phase crossover is an upper or a lower one by its own gain: below 0 dB
    the loop gain may rise by ``-gain_db`` before beta reaches -1 there, above
    0 dB it may fall by as much.  Where it lies relative to a gain crossover
    does not matter (a loop may have no gain crossover at all).
    """
    gains = [c for c in crossings if c.kind == "gain"]
    phases = [c for c in crossings if c.kind == "phase"]
    issues = []
    if gains:
        # the smallest rotation, either way, that takes a gain crossover onto the critical point;
        # min() keeps the lowest frequency among equals
        c = min(gains, key=lambda c: abs(_pm_deg(c)))
        pm, wgc = _pm_deg(c), c.f_hz
    else:
        pm = wgc = math.nan
        issues.append(Issue(Status.NO_GAIN_CROSSOVER))
    # a crossover through -1 itself (0 dB) is both: no room either way
    up = [c for c in phases if c.gain_db <= 0.0]
    lo = [c for c in phases if c.gain_db >= 0.0]
    if up:
        c = max(up, key=lambda c: c.gain_db)  # the smallest gm_db = -gain_db
        gm, wpc = abs(c.gain_db), c.f_hz
    else:
        gm = wpc = math.nan
        issues.append(Issue(Status.NO_PHASE_CROSSOVER, NO_UPPER_CROSSOVER))
    if lo:
        c = min(lo, key=lambda c: c.gain_db)  # the closest to 0 dB
        gml, wpcl = -abs(c.gain_db), c.f_hz
    else:
        gml = wpcl = math.nan
    return gm, wpc, gml, wpcl, pm, wgc, issues


def with_closed_loop(m: Margins, stable: bool | None, detail: str = "") -> Margins:
    """``m`` with the nominal closed loop's stability recorded.

    A margin of an unstable closed loop is not a margin: its numbers are kept
    for diagnosis, but it gets ``closed loop unstable`` (with ``detail``) and
    fails the exclusion-zone check.
    """
    if stable is not None and not stable:
        zone = None if m.zone is None else dataclasses.replace(m.zone, passed=False)
        return dataclasses.replace(m, closed_loop_stable=False, zone=zone,
                                   issues=m.issues + (Issue(Status.CLOSED_LOOP_UNSTABLE, detail),))
    return dataclasses.replace(m, closed_loop_stable=stable)


def _zone_check(f, beta, zone: ExclusionZone | None) -> ZoneCheck | None:
    if zone is None:
        return None
    gdb = 20 * np.log10(np.abs(beta))
    ph = np.degrees(np.angle(beta))
    m = zone.metric(gdb, ph)
    i = int(np.argmin(m))
    return ZoneCheck(bool(m[i] >= 1.0), float(m[i]), float(f[i]), float(gdb[i]),
                     float(np.mod(ph[i], -360.0) if ph[i] != 0 else 0.0))


def _with_ends(f: np.ndarray, b: np.ndarray, ph: np.ndarray, ends) -> tuple[np.ndarray, ...]:
    """The grid extended by exact real values at its ends (f = 0, Nyquist) and where those are crossovers.

    An end value that is a pole (None), zero or not finite is left out: there
    beta is not a point of the Nichols plane and bounds no crossing.  The phase
    of a kept value (0 or 180 deg) is continued from its grid neighbour, so the
    unwrapped phase of the grid itself is untouched.
    """
    exact = np.zeros(len(f), dtype=bool)
    for fe, be in ends:
        if be is None or not np.isfinite(be) or be == 0.0:
            continue
        if f[0] <= fe <= f[-1]:
            raise ValueError(f"an exact end at {fe:g} Hz lies inside the grid {f[0]:g} ... {f[-1]:g} Hz")
        lowest = fe < f[0]
        p = math.pi if be < 0 else 0.0
        p += 2 * math.pi * round(((ph[0] if lowest else ph[-1]) - p) / (2 * math.pi))
        put = (lambda a, v: np.concatenate([[v], a])) if lowest else (lambda a, v: np.concatenate([a, [v]]))
        f, b, ph, exact = put(f, fe), put(b, complex(be)), put(ph, p), put(exact, bool(be < 0))
    return f, b, ph, exact


def _model_crossings(beta: Callable[[np.ndarray], np.ndarray], f: np.ndarray, b: np.ndarray,
                     ends: Sequence[tuple[float, float | None]] = ()) -> list[Crossing]:
    """Every gain and phase crossing of a model on the grid ``f`` (response ``b``), refined by Brent's method.

    ``ends``: exact real values of beta at frequencies beyond the grid (see
    :func:`model_margins`); a negative one is a phase crossover found exactly.
    """
    ph = np.unwrap(np.angle(b))
    # put the low-frequency phase in (-360, 0] so that PM = 180 + phase reads naturally
    ph = ph - 2 * np.pi * np.ceil(ph[0] / (2 * np.pi))
    f, b, ph, exact = _with_ends(f, b, ph, ends)
    crossings = [Crossing("phase", float(f[i]), 20 * math.log10(abs(b[i])),
                          -180.0 + 360.0 * round((ph[i] + math.pi) / (2 * math.pi)))
                 for i in np.nonzero(exact)[0]]

    def refine(g: Callable[[float], float], i: int) -> float:
        try:
            return brentq(g, f[i], f[i + 1], xtol=1e-12, rtol=1e-12)
        except ValueError:
            return 0.5 * (f[i] + f[i + 1])

    def at(fx: float) -> tuple[float, float]:
        bx = complex(beta(np.array([fx]))[0])
        # unwrapped phase continuous with the grid
        j = min(np.searchsorted(f, fx), len(f) - 1)
        p = np.angle(bx)
        p += 2 * np.pi * np.round((ph[j] - p) / (2 * np.pi))
        return 20 * math.log10(abs(bx)), math.degrees(p)

    lg = np.log(np.abs(b))
    for i in np.nonzero(np.sign(lg[:-1]) * np.sign(lg[1:]) < 0)[0]:
        fx = refine(lambda x: math.log(abs(complex(beta(np.array([x]))[0]))), i)
        crossings.append(Crossing("gain", fx, *at(fx)))
    # phase crossover: angle = -180 mod 360  <=>  (phase + 180) / 360 integer
    k = (ph + np.pi) / (2 * np.pi)
    # an exact end crossover is on the side of its neighbour: it bounds no second one
    for i in np.nonzero(exact)[0]:
        k[i] = k[1] if i == 0 else k[i - 1]
    for i in np.nonzero(np.floor(k[:-1]) != np.floor(k[1:]))[0]:
        target = np.pi * (2 * max(np.floor(k[i]), np.floor(k[i + 1])) - 1)

        def g(x, i=i, target=target):
            bx = complex(beta(np.array([x]))[0])
            p = np.angle(bx)
            p += 2 * np.pi * np.round((0.5 * (ph[i] + ph[i + 1]) - p) / (2 * np.pi))
            return p - target

        fx = refine(g, i)
        crossings.append(Crossing("phase", fx, *at(fx)))
    crossings.sort(key=lambda c: c.f_hz)
    return crossings


def model_margins(beta: Callable[[np.ndarray], np.ndarray], *, f_min_hz: float = 0.005,
                  f_max_hz: float, n_grid: int = 4000, zone: ExclusionZone | None = ExclusionZone(),
                  zone_band_hz: tuple[float, float] | None = None,
                  ends: Sequence[tuple[float, float | None]] = ()) -> Margins:
    """Margins of a model loop, every crossing refined to machine precision.

    Parameters
    ----------
    beta
        Callable returning the complex broken-loop response at an array of Hz.
    f_min_hz, f_max_hz
        Search range, Hz (``f_max_hz`` is normally just below Nyquist).
    n_grid
        Log-spaced grid points used to bracket the crossings.
    zone
        Exclusion zone to check (None: no check).
    zone_band_hz
        Band of the zone check (default: the whole search range).
    ends
        ``(f_hz, value)`` pairs just outside the range where beta is real: f = 0
        and, for a discrete loop, Nyquist.  A negative value is a phase
        crossover at that very frequency; the intervals to the grid are
        searched too.  ``None`` (a pole there) adds nothing.  The zone check
        keeps to the grid.

    Returns
    -------
    Margins
        With ``closed_loop_stable`` None: a response alone cannot tell
        (:func:`with_closed_loop`).
    """
    f = np.geomspace(f_min_hz, f_max_hz, n_grid)
    b = beta(f)
    crossings = _model_crossings(beta, f, b, ends)
    gm, wpc, gml, wpcl, pm, wgc, issues = _classify(crossings)
    if zone_band_hz is None:
        zf, zb = f, b
    else:
        sel = (f >= zone_band_hz[0]) & (f <= zone_band_hz[1])
        zf, zb = f[sel], b[sel]
    return Margins(gm, wpc, gml, wpcl, pm, wgc, tuple(crossings), _zone_check(zf, zb, zone), tuple(issues))


def _chatter(level: np.ndarray, idx: np.ndarray, tol: float) -> int:
    """Pairs of successive crossings (between bins ``idx``) whose curve stays within ``tol`` of the level."""
    return int(sum(np.max(level[a + 1:b + 1]) < tol for a, b in zip(idx[:-1], idx[1:])))


def frd_margins(f_hz, beta, *, zone: ExclusionZone | None = ExclusionZone(), max_crossings: int = 6,
                chatter_db: float = 1.0, chatter_deg: float = 5.0) -> Margins:
    """Margins of a measured frequency response (bins in increasing frequency).

    Crossings are located between adjacent bins by linear interpolation in
    (log f, dB, unwrapped phase).  The curve is too noisy to be trusted when it
    *chatters* (two successive crossings of a kind between which it never gets
    further than ``chatter_db`` from 0 dB, or ``chatter_deg`` from -180 deg: noise
    about the crossing level, not a feature of the loop), or when it has more
    than ``max_crossings`` crossings of a kind (no loop of this class has that
    many).  The margins are still computed but ``status`` says ``noisy`` with the
    counts, so that a noisy Method I / II estimate never passes silently as a
    clean one, while a clean curve with a few genuine crossings (a resonance
    crossing 0 dB four times) does.
    """
    f = np.asarray(f_hz, dtype=float)
    b = np.asarray(beta, dtype=complex)
    ok = np.isfinite(b) & (np.abs(b) > 0)
    f, b = f[ok], b[ok]
    if len(f) < 2:
        return Margins(*(math.nan,) * 6, (), None, (Issue(Status.TOO_SHORT, "no usable frequency bins"),))
    gdb = 20 * np.log10(np.abs(b))
    ph = np.degrees(np.unwrap(np.angle(b)))
    ph = ph - 360.0 * np.ceil(ph[0] / 360.0)
    lf = np.log(f)
    crossings: list[Crossing] = []
    for i in np.nonzero(np.sign(gdb[:-1]) * np.sign(gdb[1:]) < 0)[0]:
        t = gdb[i] / (gdb[i] - gdb[i + 1])
        crossings.append(Crossing("gain", float(np.exp(lf[i] + t * (lf[i + 1] - lf[i]))), 0.0,
                                  float(ph[i] + t * (ph[i + 1] - ph[i]))))
    k = (ph + 180.0) / 360.0
    for i in np.nonzero(np.floor(k[:-1]) != np.floor(k[1:]))[0]:
        target = 360.0 * max(np.floor(k[i]), np.floor(k[i + 1])) - 180.0
        t = (target - ph[i]) / (ph[i + 1] - ph[i])
        crossings.append(Crossing("phase", float(np.exp(lf[i] + t * (lf[i + 1] - lf[i]))),
                                  float(gdb[i] + t * (gdb[i + 1] - gdb[i])), float(target)))
    crossings.sort(key=lambda c: c.f_hz)
    gm, wpc, gml, wpcl, pm, wgc, issues = _classify(crossings)
    ng = sum(c.kind == "gain" for c in crossings)
    npc = sum(c.kind == "phase" for c in crossings)
    gi = np.nonzero(np.sign(gdb[:-1]) * np.sign(gdb[1:]) < 0)[0]
    pi = np.nonzero(np.floor(k[:-1]) != np.floor(k[1:]))[0]
    to_180 = np.abs(np.mod(ph, 360.0) - 180.0)  # distance to the nearest -180 deg (mod 360)
    chatter = _chatter(np.abs(gdb), gi, chatter_db) + _chatter(to_180, pi, chatter_deg)
    if ng > max_crossings or npc > max_crossings:
        issues.append(Issue(Status.NOISY, f"{ng} gain and {npc} phase crossings"))
    elif chatter:
        issues.append(Issue(Status.NOISY, f"{ng} gain and {npc} phase crossings, {chatter} pair(s) within "
                                          f"{chatter_db:g} dB / {chatter_deg:g} deg of the crossing level"))
    return Margins(gm, wpc, gml, wpcl, pm, wgc, tuple(crossings), _zone_check(f, b, zone), tuple(issues))


def loop_margins(loop, *, zone: ExclusionZone | None = ExclusionZone(), f_min_hz: float = 0.005,
                 n_grid: int = 2000, subject: str = "the") -> Margins:
    """Margins of a :class:`pipeline.model.loop.BrokenLoop` from f = 0 to Nyquist, and its closed-loop stability.

    The grid runs from ``f_min_hz`` to just below Nyquist; beta at f = 0 and at
    Nyquist (z = 1 and z = -1, where it is real) is computed exactly, so that a
    phase crossover at either end is found.  The nominal closed loop is stable
    when all its poles are inside the unit circle; ``subject`` names the loop in
    the detail of ``closed loop unstable`` ("<subject> closed loop has a pole at
    |z| = ...").
    """
    nyq = 0.5 / loop.dt
    ends = ((0.0, loop.real_response(1.0)), (nyq, loop.real_response(-1.0)))
    m = model_margins(loop.freqresp, f_min_hz=f_min_hz, f_max_hz=0.999 * nyq, n_grid=n_grid, zone=zone,
                      ends=ends)
    try:
        radius = loop.spectral_radius()
    except ValueError:  # no closed-loop matrix (an algebraic loop): stability not determined
        return m
    return with_closed_loop(m, bool(radius < 1.0), f"{subject} closed loop has a pole at |z| = {radius:.4f}")

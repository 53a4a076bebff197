"""Modern margins beside the classical ones: the symmetric disk margin and the delay margin.

Conventions as in :mod:`pipeline.estimate.margins.classical` (``docs/conventions.md``):
negative feedback, critical point beta = -1, a loop-gain factor ``F`` multiplies
beta (the closed loop is ``1 + F beta``).

**Disk margin** (Seiler, Packard & Gahinet, "An introduction to disk margins",
IEEE Control Systems 40(5), 2020), skew ``sigma = 0`` (the "balanced" disk).
The loop stays stable for every factor ``F`` in the disk

    D(alpha) = {(1 + delta alpha / 2) / (1 - delta alpha / 2) : |delta| <= 1}

for every ``alpha < alpha_max`` with

    alpha_max = 1 / || S - 1/2 ||_inf = 1 / max_f |(1 - beta) / (2 (1 + beta))|.

The disk meets the real axis at ``gamma_min = (2 - alpha)/(2 + alpha)`` and
``gamma_max = (2 + alpha)/(2 - alpha)``: a pure gain change anywhere in between is
tolerated (``gm_db = 20 log10 gamma_max``, ``gm_lower_db = -gm_db``: symmetric in
dB for sigma = 0), a pure phase change up to ``pm_deg = 2 atan(alpha / 2)``, and
any *simultaneous* gain and phase change inside the disk.  For ``alpha >= 2`` the
disk is a half-plane (alpha = 2) or the outside of a disk in the left half-plane:
every positive gain is tolerated (``gm_db = inf``, ``gm_lower_db = -inf``) and the
phase formula still holds (90 deg at alpha = 2, towards 180 deg beyond).  These
are exactly python-control's ``disk_margins(L, omega, skew=0)`` formulas, whose
``cos(DPM) = (1 + gamma_min gamma_max) / (gamma_min + gamma_max)`` is
``(4 - alpha^2) / (4 + alpha^2) = cos(2 atan(alpha / 2))``.  A disk margin is a
statement about perturbations of a *stable* nominal closed loop: of an unstable
one it is NaN with ``closed loop unstable``.  Disk margins are never optimistic
relative to the classical ones: ``gm_db <= classical gm_db``, ``gm_lower_db >=
classical gm_lower_db`` and ``pm_deg <= classical pm_deg``.

**Delay margin**: the smallest added loop delay ``tau`` that puts the closed
loop on the stability boundary.  A delay multiplies beta by ``exp(-j 2 pi f tau)``:
it keeps ``|beta|`` and only *lags* the phase, so beta can reach -1 only at a gain
crossover ``f_c``, after a lag of ``lag = (180 + phase) mod 360`` in [0, 360) deg:

    tau_c = lag_c / (360 f_c),        delay margin = min over all gain crossovers.

``lag`` is the phase margin where that is >= 0; at a crossover with a negative
(wrapped) phase margin the delay must turn beta nearly a full turn, ``360 + PM``:
such a crossover is not dropped.  PM = 0 gives 0 ms.  No gain crossover: no delay
destabilises (``inf``, with ``no gain crossover``).  An unstable nominal closed
loop: NaN with ``closed loop unstable``.

For the exact sampled-data loop (:mod:`pipeline.model.loop`) an added delay of the
actuator input, ``aircraft.delay_s + tau``, multiplies beta by ``exp(-j 2 pi f tau)``
*exactly* only when ``tau`` is a whole number of frames (it is ``z^-n``).  For a
fraction of a frame the hold's aliased images (``f + m / T``) are turned by
different angles, so the rule is exact to within the aliasing of the actuator and
airframe: for the ``lca-like`` aircraft at 80 Hz the delay margin agrees with the
closed-loop poles (``spectral_radius`` = 1) to about 2e-5 relative
(``tests/estimate/test_robust.py``).

No plotting here; results are frozen dataclasses.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Iterable, Sequence

import numpy as np
from scipy.optimize import minimize_scalar

from .classical import Crossing, Margins
from ..status import Issue, Status, status_text

if TYPE_CHECKING:  # pragma: no cover
    from ...model.loop import BrokenLoop

#: Local maxima of the grid refined by the bounded optimiser (the best few, not only the top one).
_N_REFINE = 3


@dataclass(frozen=True)
class DiskMargins:
    """Symmetric (sigma = 0) disk margin of beta.  NaN where not determined (see ``issues``)."""

    alpha: float  #: disk size alpha_max = 1 / ||S - 1/2||_inf (dimensionless)
    gm_db: float  #: disk-based upper gain margin, dB (>= 0; inf for alpha >= 2)
    gm_lower_db: float  #: disk-based lower gain margin, dB (= -gm_db; -inf for alpha >= 2)
    pm_deg: float  #: disk-based phase margin 2 atan(alpha / 2), deg
    f_hz: float  #: frequency of the worst case (the peak of |S - 1/2|), Hz
    issues: tuple[Issue, ...] = ()  #: why the margin is NaN (empty: ok)

    @property
    def status(self) -> str:
        """The status words (:func:`pipeline.estimate.status.status_text`)."""
        return status_text(self.issues)


@dataclass(frozen=True)
class DelayMargin:
    """Smallest added loop delay that puts the closed loop on the stability boundary."""

    dm_ms: float  #: delay margin, ms (inf: no gain crossover; NaN: unstable closed loop)
    f_hz: float  #: gain crossover at which beta reaches -1 with that delay, Hz
    lag_deg: float  #: phase lag the delay adds there, deg: the PM, or 360 + PM when PM < 0
    issues: tuple[Issue, ...] = ()  #: why the margin is inf or NaN (empty: ok)

    @property
    def status(self) -> str:
        """The status words (:func:`pipeline.estimate.status.status_text`)."""
        return status_text(self.issues)


@dataclass(frozen=True)
class RobustMargins:
    """The disk margin and the delay margin of one loop."""

    disk: DiskMargins  #: symmetric disk margin
    delay: DelayMargin  #: delay margin

    @property
    def issues(self) -> tuple[Issue, ...]:
        """The issues of both, each once."""
        return tuple(dict.fromkeys(self.disk.issues + self.delay.issues))

    @property
    def status(self) -> str:
        """The status words of both (:func:`pipeline.estimate.status.status_text`)."""
        return status_text(self.issues)


def disk_gain_phase(alpha: float) -> tuple[float, float, float]:
    """Disk-based gain and phase margins of a symmetric (sigma = 0) disk of size ``alpha``.

    Parameters
    ----------
    alpha : float
        Disk size (>= 0).

    Returns
    -------
    gm_db : float
        ``20 log10((2 + alpha) / (2 - alpha))``, dB; ``inf`` for ``alpha >= 2``.
    gm_lower_db : float
        ``-gm_db`` (the disk is symmetric in dB); ``-inf`` for ``alpha >= 2``.
    pm_deg : float
        ``2 atan(alpha / 2)``, deg (90 at alpha = 2, below 180 for any alpha).
    """
    if math.isnan(alpha):
        return math.nan, math.nan, math.nan
    pm = math.degrees(2.0 * math.atan(0.5 * alpha))
    if alpha >= 2.0:
        return math.inf, -math.inf, pm
    gm = 20.0 * math.log10((2.0 + alpha) / (2.0 - alpha))
    return gm, -gm, pm


def _balanced_sensitivity(b) -> np.ndarray:
    """``|S - 1/2| = |(1 - beta) / (2 (1 + beta))|``; inf where beta = -1."""
    b = np.asarray(b, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.abs((1.0 - b) / (2.0 * (1.0 + b)))
    return np.where(b == -1.0, np.inf, v)


def _end_value(value: complex | None) -> float:
    """``|S - 1/2|`` at an end where beta is ``value`` (None: a pole, where it tends to 1/2)."""
    if value is None or not np.isfinite(value):
        return 0.5
    return float(_balanced_sensitivity(np.array([value]))[0])


def _refine_peak(h: Callable[[float], float], f: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """The largest of ``h`` on the grid ``f`` (values ``v``), its best local maxima refined.

    Each of the ``_N_REFINE`` largest local maxima of the grid is refined by a
    bounded scalar search in log f between its two neighbours; the largest value
    found (refined or on the grid) and its frequency are returned.
    """
    vv = np.where(np.isnan(v), -np.inf, v)
    if not np.any(np.isfinite(vv)) and not np.any(vv == np.inf):
        return math.nan, math.nan
    pad = np.concatenate([[-np.inf], vv, [-np.inf]])
    peaks = np.nonzero((pad[1:-1] >= pad[:-2]) & (pad[1:-1] >= pad[2:]))[0]
    peaks = peaks[np.argsort(vv[peaks])[::-1][:_N_REFINE]]
    best_v, best_f = float(vv[peaks[0]]), float(f[peaks[0]])
    if best_v == np.inf:
        return best_v, best_f
    lf = np.log(f)
    for i in peaks:
        lo, hi = lf[max(i - 1, 0)], lf[min(i + 1, len(f) - 1)]
        if hi <= lo:
            continue
        r = minimize_scalar(lambda x: -h(math.exp(x)), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-10})
        if np.isfinite(r.fun) and -r.fun > best_v:
            best_v, best_f = float(-r.fun), float(math.exp(r.x))
    return best_v, best_f


def _unstable(detail: str) -> Issue:
    return Issue(Status.CLOSED_LOOP_UNSTABLE, detail)


def disk_margins(beta: Callable[[np.ndarray], np.ndarray], *, f_max_hz: float, f_min_hz: float = 1e-3,
                 n_grid: int = 2000, ends: Sequence[tuple[float, complex | None]] = (),
                 closed_loop_stable: bool | None = None, detail: str = "") -> DiskMargins:
    """Symmetric (sigma = 0) disk margin of a loop given by its frequency response.

    ``|S - 1/2|`` is sampled on a log grid, its largest local maxima refined by
    a bounded scalar search (:func:`scipy.optimize.minimize_scalar`), and the
    exact values at ``ends`` taken in.

    Parameters
    ----------
    beta : callable
        Complex broken-loop response at an array of frequencies, Hz.
    f_max_hz : float
        Upper end of the grid, Hz (just below Nyquist for a sampled-data loop).
    f_min_hz : float
        Lower end of the grid, Hz.
    n_grid : int
        Log-spaced grid points.
    ends : sequence of (f_hz, value)
        Exact values of beta beyond the grid: f = 0, Nyquist (a discrete loop)
        or ``math.inf`` (a continuous one).  ``None`` is a pole, where ``|S - 1/2|``
        tends to 1/2.
    closed_loop_stable : bool or None
        Stability of the nominal closed loop.  ``False``: the margin is NaN with
        ``closed loop unstable`` (``detail`` in words).  ``None``: not determined,
        computed as if stable.
    detail : str
        Detail of ``closed loop unstable``.

    Returns
    -------
    DiskMargins
    """
    if closed_loop_stable is False:
        return DiskMargins(*(math.nan,) * 5, (_unstable(detail),))
    f = np.geomspace(f_min_hz, f_max_hz, n_grid)

    def h(x: float) -> float:
        return float(_balanced_sensitivity(beta(np.array([x])))[0])

    peak, f_peak = _refine_peak(h, f, _balanced_sensitivity(beta(f)))
    for fe, be in ends:
        ve = _end_value(be)
        if not peak >= ve:  # also replaces a NaN peak
            peak, f_peak = ve, float(fe)
    alpha = math.nan if math.isnan(peak) else (math.inf if peak == 0.0 else 1.0 / peak)
    return DiskMargins(alpha, *disk_gain_phase(alpha), f_peak)


def delay_margin(crossings: Iterable[Crossing], *, closed_loop_stable: bool | None,
                 detail: str = "") -> DelayMargin:
    """Delay margin from the gain crossovers of a loop (:attr:`Margins.crossings`).

    Parameters
    ----------
    crossings : iterable of Crossing
        Every crossing of beta; those of kind ``"gain"`` are used, all of them.
    closed_loop_stable : bool or None
        Stability of the nominal closed loop.  ``False``: NaN with ``closed loop
        unstable`` (``detail`` in words).  ``None``: not determined, computed as if
        stable.
    detail : str
        Detail of ``closed loop unstable``.

    Returns
    -------
    DelayMargin
        ``min_c lag_c / (360 f_c)`` in ms with ``lag_c = (180 + phase_c) mod 360``;
        ``inf`` with ``no gain crossover`` when there is none.
    """
    if closed_loop_stable is False:
        return DelayMargin(math.nan, math.nan, math.nan, (_unstable(detail),))
    best = (math.inf, math.nan, math.nan)
    for c in crossings:
        if c.kind != "gain" or not c.f_hz > 0.0:
            continue
        lag = (180.0 + c.phase_deg) % 360.0
        if lag >= 360.0 - 1e-12:  # a phase margin of -0.0 (rounding): beta is at -1 already
            lag = 0.0
        tau_ms = 1e3 * lag / (360.0 * c.f_hz)
        if tau_ms < best[0]:
            best = (tau_ms, c.f_hz, lag)
    if math.isinf(best[0]):
        return DelayMargin(math.inf, math.nan, math.nan,
                           (Issue(Status.NO_GAIN_CROSSOVER, "no added delay destabilises"),))
    return DelayMargin(*best)


def _unstable_detail(margins: Margins) -> str:
    """The detail of the ``closed loop unstable`` issue of ``margins`` ("" when none)."""
    return next((i.detail for i in margins.issues if i.code is Status.CLOSED_LOOP_UNSTABLE), "")


def model_robust_margins(beta: Callable[[np.ndarray], np.ndarray], margins: Margins, *, f_max_hz: float,
                         f_min_hz: float = 1e-3, n_grid: int = 2000,
                         ends: Sequence[tuple[float, complex | None]] = ()) -> RobustMargins:
    """Disk and delay margins of a loop given by its response, beside its classical ``margins``.

    Parameters
    ----------
    beta : callable
        Complex broken-loop response at an array of frequencies, Hz.
    margins : Margins
        Its classical margins (:func:`~pipeline.estimate.margins.classical.model_margins`, with
        :func:`~pipeline.estimate.margins.classical.with_closed_loop`): their crossings give the
        delay margin, their ``closed_loop_stable`` decides whether either exists.
    f_max_hz, f_min_hz, n_grid, ends
        As in :func:`disk_margins`.

    Returns
    -------
    RobustMargins
    """
    stable, detail = margins.closed_loop_stable, _unstable_detail(margins)
    disk = disk_margins(beta, f_max_hz=f_max_hz, f_min_hz=f_min_hz, n_grid=n_grid, ends=ends,
                        closed_loop_stable=stable, detail=detail)
    return RobustMargins(disk, delay_margin(margins.crossings, closed_loop_stable=stable, detail=detail))


def robust_margins(loop: "BrokenLoop", margins: Margins, *, n_grid: int = 2000) -> RobustMargins:
    """Disk and delay margins of the exact sampled-data loop, beside its classical ``margins``.

    The disk margin is searched from 1e-3 Hz to 0.999 Nyquist, with the exact
    real values of beta at f = 0 and at Nyquist (z = +1, -1).

    Parameters
    ----------
    loop : BrokenLoop
        The loop (:func:`pipeline.model.loop.broken_loop`): the linear model or a fitted one.
    margins : Margins
        ``loop_margins(loop)``: crossings and nominal closed-loop stability.
    n_grid : int
        Log-spaced grid points of the disk-margin search.

    Returns
    -------
    RobustMargins
    """
    nyq = 0.5 / loop.dt
    ends = ((0.0, loop.real_response(1.0)), (nyq, loop.real_response(-1.0)))
    return model_robust_margins(loop.freqresp, margins, f_max_hz=0.999 * nyq, n_grid=n_grid, ends=ends)


__all__ = ["DiskMargins", "DelayMargin", "RobustMargins", "disk_gain_phase", "disk_margins", "delay_margin",
           "model_robust_margins", "robust_margins"]

"""Margins of any python-control system, in this project's terms (:class:`~.classical.Margins`).

:func:`stability_margins` takes a SISO ``TransferFunction`` or ``StateSpace``
(continuous or discrete; a pure delay as python-control carries one, e.g. a
Padé approximation) or a ``FrequencyResponseData`` and returns every crossing,
both gain margins, the phase margin, the nominal closed-loop stability and the
issues, by the rules of :mod:`pipeline.estimate.margins.classical`.

Where python-control's own ``stability_margins`` differs:

* it reports one gain margin, the phase crossover whose |log GM| is smallest;
  here an upper (``gm_db``, |beta| < 1 at the crossover) and a lower one
  (``gm_lower_db``, |beta| > 1) are kept apart.  Its ``gm`` is
  ``10**(gm_db/20)`` or ``10**(gm_lower_db/20)``, whichever is closer to 0 dB;
  its ``inf`` is NaN here, with ``no gain crossover`` / ``no phase crossover``;
* frequencies are in Hz (rad/s = 2 pi Hz); its per-crossing phase margin
  ``mod(angle, 360) - 180`` is the one here (wrapped into (-180, 180] rather
  than [-180, 180), which differs only for beta = +1);
* a discrete system's phase crossover at Nyquist (z = -1) is found (python-control
  stops short of it);
* the closed loop ``feedback(sys, 1)`` (negative feedback, the project's sign)
  is checked: a margin of an unstable closed loop gets ``closed loop unstable``.

The stability margin (distance of the Nyquist curve to -1) is not computed.
"""
from __future__ import annotations

import math

import control as ct
import numpy as np

from ...model.loop import real_polyval
from .classical import ExclusionZone, Margins, model_margins, with_closed_loop

#: Decades searched beyond the lowest and the highest pole or zero (none of a rational
#: function's crossings lies that far out unless it sits at f = 0 or at infinity).
_DECADES_BEYOND = 2
#: Grid points per decade, and the bounds of the grid size.
_PER_DECADE, _MIN_GRID, _MAX_GRID = 300, 2000, 30000


def _sample_time(sys) -> float | None:
    """None for a continuous system, else the sample time in s (python-control's ``True``: 1 s)."""
    if not ct.isdtime(sys, strict=True):
        return None
    return 1.0 if sys.dt is True else float(sys.dt)


def _siso_tf(sys) -> ct.TransferFunction:
    if not sys.issiso():
        raise ValueError("stability_margins needs a SISO system")
    return sys if isinstance(sys, ct.TransferFunction) else ct.tf(sys)


def _real_value(tf: ct.TransferFunction, x: float) -> float | None:
    """The transfer function at a real point (s = 0, z = +-1); None at a pole.

    A root common to numerator and denominator at ``x`` is cancelled first, so
    that ``s / (s (s + 1))`` is 1 at s = 0, not undetermined.
    """
    num = np.trim_zeros(np.asarray(tf.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(tf.den[0][0], dtype=float), "f")
    while len(num) > 1 and len(den) > 1 and real_polyval(num, x) == 0.0 and real_polyval(den, x) == 0.0:
        num, den = np.polydiv(num, [1.0, -x])[0], np.polydiv(den, [1.0, -x])[0]
    n, d = real_polyval(num, x), real_polyval(den, x)
    return None if d == 0.0 else n / d


def _features_rad_s(tf: ct.TransferFunction, dt: float | None) -> np.ndarray:
    """Frequencies of the poles and zeros (rad/s), integrators and pure delays left out."""
    r = np.concatenate([np.atleast_1d(tf.poles()), np.atleast_1d(tf.zeros())])
    if dt is not None:
        r = r[np.abs(r) > 0]
        r = np.log(r.astype(complex)) / dt  # the s-plane equivalent
    w = np.abs(r)
    return w[np.isfinite(w) & (w > 1e-9 * float(np.max(w, initial=0.0)))]


def _search_range(tf, dt, f_min_hz, f_max_hz) -> tuple[float, float, bool, bool]:
    """``(f_lo, f_hi, with_zero, with_nyquist)``: the grid, Hz, and which exact ends to add.

    By default the grid spans two decades beyond the poles and zeros (up to just
    below Nyquist for a discrete system) and both ends are checked exactly.
    """
    nyq = None if dt is None else 0.5 / dt
    w = _features_rad_s(tf, dt)
    if len(w):
        w_lo = 10.0 ** (math.floor(math.log10(w.min())) - _DECADES_BEYOND)
        w_hi = 10.0 ** (math.ceil(math.log10(w.max())) + _DECADES_BEYOND)
    else:  # a static gain: any band shows it
        w_lo, w_hi = 1e-2, 1e2
    with_zero = f_min_hz is None or f_min_hz == 0.0
    lo = w_lo / (2 * math.pi) if with_zero else float(f_min_hz)
    with_nyq = nyq is not None and (f_max_hz is None or f_max_hz >= nyq)
    if with_nyq:
        hi = nyq * (1.0 - 1e-4)  # the last sliver is bracketed against the exact Nyquist value
        if with_zero:  # at least three decades below Nyquist, whatever the poles
            lo = min(lo, 1e-3 * hi)
    else:
        hi = w_hi / (2 * math.pi) if f_max_hz is None else float(f_max_hz)
    if not 0.0 < lo < hi:
        raise ValueError(f"empty search range {lo:g} ... {hi:g} Hz")
    return lo, hi, with_zero, with_nyq


def _grid_size(lo: float, hi: float) -> int:
    return int(np.clip(_PER_DECADE * math.log10(hi / lo), _MIN_GRID, _MAX_GRID))


def _response(sys, dt: float | None):
    """beta(f_hz) of a TF or SS: at s = j 2 pi f, or z = exp(j 2 pi f dt)."""
    point = (lambda f: 2j * np.pi * f) if dt is None else (lambda f: np.exp(2j * np.pi * f * dt))
    if isinstance(sys, ct.TransferFunction):
        num, den = np.asarray(sys.num[0][0], float), np.asarray(sys.den[0][0], float)
        return lambda f: np.polyval(num, point(np.asarray(f, float))) / np.polyval(den, point(np.asarray(f, float)))
    return lambda f: np.atleast_1d(sys(point(np.asarray(f, float)), squeeze=True, warn_infinite=False))


def closed_loop(sys) -> tuple[bool, str]:
    """Stability of ``feedback(sys, 1)`` (negative feedback) from its poles, and the most unstable pole in words."""
    p = np.atleast_1d(ct.feedback(sys, 1).poles())
    if not len(p):
        return True, ""
    dt = _sample_time(sys)
    if dt is None:
        worst = p[np.argmax(p.real)]
        return bool(worst.real < 0), f"feedback(sys, 1) has a pole at s = {complex(worst):.4g}"
    worst = p[np.argmax(np.abs(p))]
    return bool(abs(worst) < 1), f"feedback(sys, 1) has a pole at |z| = {abs(worst):.4f}"


def _frd_margins(sys: ct.FrequencyResponseData, f_min_hz, f_max_hz, zone) -> Margins:
    """Margins of a frequency response, between python-control's own spline interpolants of it.

    ``FRD(sys, smooth=True)`` is what python-control evaluates between the
    points; the crossings are refined on it.  Only the points' range is known:
    no exact ends; the closed loop cannot be known (None).
    """
    if not sys.issiso():
        raise ValueError("stability_margins needs a SISO system")
    frd = ct.FrequencyResponseData(sys, smooth=True)
    f_pts = np.asarray(frd.omega, dtype=float) / (2 * np.pi)
    lo = f_pts[0] if f_min_hz is None else max(float(f_min_hz), f_pts[0])
    hi = f_pts[-1] if f_max_hz is None else min(float(f_max_hz), f_pts[-1])
    if not 0.0 < lo < hi:
        raise ValueError(f"empty search range {lo:g} ... {hi:g} Hz")

    def beta(f):
        return np.atleast_1d(frd(2j * np.pi * np.asarray(f, dtype=float), squeeze=True))

    n = max(_grid_size(lo, hi), 20 * len(f_pts))
    return model_margins(beta, f_min_hz=lo, f_max_hz=hi, n_grid=n, zone=zone)


def stability_margins(sys, *, f_min_hz: float | None = None, f_max_hz: float | None = None,
                      zone: ExclusionZone | None = None) -> Margins:
    """Every crossing, both gain margins, the phase margin and the closed-loop stability of a loop.

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        The broken loop beta (SISO), with the project's sign: the closed loop
        is ``feedback(sys, 1)``, critical point beta = -1.
    f_min_hz, f_max_hz : float, optional
        Search range, Hz.  By default two decades beyond the poles and zeros,
        f = 0 (and Nyquist, for a discrete system) included and computed
        exactly; an FRD's own range.
    zone : ExclusionZone, optional
        Exclusion zone to check over the search grid (None: no check).

    Returns
    -------
    Margins
        ``closed_loop_stable`` from the poles of ``feedback(sys, 1)``; None for an FRD.

    Raises
    ------
    TypeError
        If ``sys`` is not one of the above.
    ValueError
        If it is not SISO, or the search range is empty.
    """
    if isinstance(sys, ct.FrequencyResponseData):
        return _frd_margins(sys, f_min_hz, f_max_hz, zone)
    if not isinstance(sys, (ct.TransferFunction, ct.StateSpace)):
        raise TypeError(f"stability_margins takes a python-control TF, SS or FRD, not {type(sys).__name__}")
    tf = _siso_tf(sys)
    dt = _sample_time(sys)
    lo, hi, with_zero, with_nyq = _search_range(tf, dt, f_min_hz, f_max_hz)
    ends = []
    if with_zero:
        ends.append((0.0, _real_value(tf, 1.0 if dt is not None else 0.0)))
    if with_nyq:
        ends.append((0.5 / dt, _real_value(tf, -1.0)))
    m = model_margins(_response(sys, dt), f_min_hz=lo, f_max_hz=hi, n_grid=_grid_size(lo, hi), zone=zone,
                      ends=ends)
    return with_closed_loop(m, *closed_loop(sys))


__all__ = ["stability_margins", "closed_loop"]

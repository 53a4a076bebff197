"""The noise a planned manoeuvre will be measured in: a 2x2 (q, Nz) power spectral density per frequency.

Convention (that of ``benchmarks/bound.py`` and of Method IV's residual spectra): for a window of length T
and the finite Fourier transform ``X(f) = dt sum x[n] exp(-j 2 pi f n dt)`` of the segment spectra
(:mod:`pipeline.estimate.spectra.transform`), the density is ``S(f) = E[X X^H] / T``, so that a bin's
covariance is ``S(f) T``.  White noise of variance sigma^2 sampled at dt has ``S = sigma^2 dt``.  Units:
``s_qq`` (deg/s)^2/Hz, ``s_nn`` g^2/Hz, ``s_qn = E[Q conj(NZ)] / T`` (deg/s) g/Hz.

Two sources:

* :func:`default_noise`: derived from the simulator's default sensor noise and turbulence
  (:class:`pipeline.sim.config.SimConfig`), through the design model's closed loop at the condition
  (what Method IV's residuals hold when the model is right);
* :func:`noise_from_results`: the campaign's own, measured from Method IV's residual spectra of earlier
  flights at nearby conditions (``RESULTS_DIR/noise.json``, else each ``flight_*/results.json``).
"""
from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pydantic import ValidationError

from ..errors import ResultsFileError, UsageError
from ..model.aircraft import Aircraft
from ..model.loop import D2R, LoopFactory, airframe_ss, physical_derivatives
from ..model.atmosphere import true_airspeed_mps
from ..results.noise import NoisePoint, flight_noise_points, read_noise_json
from ..sim.config import SimConfig

#: the five arrays of a measured noise spectrum, as ``fit.noise`` and ``noise.json`` hold them
ARRAYS = ("f_hz", "s_qq", "s_nn", "s_qn_re", "s_qn_im")
#: largest |coherence| of q and Nz noise kept: a measured cross-spectrum is shrunk to it (a 2x2 density
#: must be positive definite; a smoothed estimate can overshoot)
MAX_COHERENCE = 0.99


@dataclass(frozen=True, eq=False)
class NoiseModel:
    """A 2x2 (q, Nz) noise power spectral density per frequency (module docstring: the convention).

    Two kinds: **measured** in windows like the planned one (Method IV's residual spectra), whose bins'
    covariance is the density times the window length; and **stationary** (``stationary``: the default model,
    the process's own density on a uniform grid from 0 to Nyquist), which a window of finite length sees
    through its rectangular window's Fejér kernel: the low-frequency turbulence leaks into the bins above it
    (:meth:`covariance`)."""

    f_hz: np.ndarray  #: frequency grid, Hz, increasing (stationary: uniform from 0 to half the sample rate)
    s_qq: np.ndarray  #: q noise density, (deg/s)^2/Hz, > 0
    s_nn: np.ndarray  #: Nz noise density, g^2/Hz, > 0
    s_qn: np.ndarray  #: cross density E[Q conj(NZ)] / T, complex, (deg/s)·g/Hz
    source: str  #: where it comes from, in words (printed on the test card)
    points: tuple[str, ...] = field(default=())  #: the test points it was measured at (empty: not measured)
    stationary: bool = False  #: the process's density (a window sees it through its kernel), not a window's
    short: str = ""  #: the source in a few words (empty: ``measured: <points>`` or ``default``)

    def at(self, f_hz) -> np.ndarray:
        """The density at ``f_hz``, ``(n_f, 2, 2)`` complex (linear interpolation, held at the grid's ends)."""
        f = np.asarray(f_hz, dtype=float)
        S = np.empty((len(f), 2, 2), complex)
        S[:, 0, 0] = np.interp(f, self.f_hz, self.s_qq)
        S[:, 1, 1] = np.interp(f, self.f_hz, self.s_nn)
        S[:, 0, 1] = np.interp(f, self.f_hz, self.s_qn.real) + 1j * np.interp(f, self.f_hz, self.s_qn.imag)
        S[:, 1, 0] = S[:, 0, 1].conj()
        return S

    @functools.cached_property
    def _autocovariance(self) -> np.ndarray:
        """``(3, M)``: r_qq, r_nn, r_qn at lags 0 … M-1 (negative lags wrap), samples at 2 f_max."""
        M, fs = 2 * (len(self.f_hz) - 1), 2.0 * self.f_hz[-1]
        return np.array([np.fft.irfft(np.asarray(x, complex), n=M) * fs for x in (self.s_qq, self.s_nn, self.s_qn)])

    def covariance(self, f_hz, n: int, fs: float) -> np.ndarray:
        """Each bin's noise covariance ``E[X X^H]`` ``(n_f, 2, 2)`` for a window of ``n`` samples at ``fs``.

        Measured: the density times the window length ``n / fs``.  Stationary: the window's expected
        periodogram, ``dt^2 sum_k (n - |k|) r(k) exp(-j 2 pi f k dt)`` over the lags ``|k| < n`` of the
        autocovariance ``r`` (the density's inverse transform): the density seen through the Fejér kernel.  It is
        evaluated by an FFT of ``2 n`` points, exact at the window's FFT bins (every second point), linearly
        interpolated between the points elsewhere (a chirp-z grid)."""
        f = np.asarray(f_hz, dtype=float)
        if not self.stationary:
            return self.at(f) * (n / fs)
        r, dt = self._autocovariance, 1.0 / fs
        if abs(2.0 * self.f_hz[-1] - fs) > 1e-9 * fs or n >= r.shape[1] // 2:
            raise ValueError(f"a stationary noise model of {2 * self.f_hz[-1]:g} Hz and {r.shape[1]} lags cannot give "
                             f"a window of {n} samples at {fs:g} Hz")
        k = np.arange(-(n - 1), n)
        c = np.zeros((3, 2 * n))
        c[:, k % (2 * n)] = dt * dt * (n - np.abs(k)) * r[:, k % r.shape[1]]
        E = np.fft.rfft(c, axis=1)  # at m fs / (2 n), m = 0 .. n
        grid = np.arange(n + 1) * fs / (2 * n)
        C = np.empty((len(f), 2, 2), complex)
        C[:, 0, 0] = np.interp(f, grid, E[0].real)
        C[:, 1, 1] = np.interp(f, grid, E[1].real)
        C[:, 0, 1] = np.interp(f, grid, E[2].real) + 1j * np.interp(f, grid, E[2].imag)
        C[:, 1, 0] = C[:, 0, 1].conj()
        return C

    @property
    def label(self) -> str:
        """The source in a few words (plan.csv's ``noise_source``): ``default`` or ``measured: F8_seg3, …``."""
        return self.short or ("measured: " + ", ".join(self.points) if self.points else "default")

    def scaled(self, k: float) -> "NoiseModel":
        """The same density times ``k`` (``k`` times the noise power)."""
        return NoiseModel(self.f_hz, k * self.s_qq, k * self.s_nn, k * self.s_qn, self.source, self.points,
                          self.stationary, self.short)


def _gust_psd(f_hz: np.ndarray, V: float, sim: SimConfig) -> np.ndarray:
    """Two-sided density of the vertical Dryden gust w_g, (m/s)^2/Hz: ``sigma^2 tau (1 + 3 (w tau)^2) /
    (1 + (w tau)^2)^2``, ``tau = L / V`` (its integral over all f is sigma^2: the simulator's scaling)."""
    tau = sim.turbulence_length_m / V
    x = (2.0 * math.pi * f_hz * tau) ** 2
    return sim.turbulence_sigma_mps ** 2 * tau * (1.0 + 3.0 * x) / (1.0 + x) ** 2


def _gust_response(aircraft: Aircraft, sp, f_hz: np.ndarray) -> np.ndarray:
    """``(2, n_f)``: (q deg/s, Nz g) per deg of gust angle of attack ``alpha_g``, continuous: the aerodynamics
    see ``alpha + alpha_g`` (:func:`pipeline.model.loop.airframe_ss`'s gust column and direct Nz term)."""
    af, col = airframe_ss(sp, aircraft.nz_offset_m)
    s = 2j * math.pi * np.asarray(f_hz, dtype=float)
    (a11, a12), (a21, a22) = af.A
    det = (s - a11) * (s - a22) - a12 * a21
    x = np.array([(s - a22) * col[0] + a12 * col[1], a21 * col[0] + (s - a11) * col[1]]) / det  # (sI - A)^-1 col
    return af.C @ x + af.C[:, [0]]


#: points of the default model's uniform grid from 0 to Nyquist (autocovariance lags: twice as many, 205 s at
#: 80 Hz, far beyond any window and the turbulence's correlation time)
GRID = 8193


def _open_loop_noise(aircraft: Aircraft, sp, f: np.ndarray, V: float, sim: SimConfig, gusts: bool) -> np.ndarray:
    """``(n_f, 2, 2)``: the density of ``d = G_g alpha_g + n`` at the outputs before the loop closes."""
    fs = aircraft.sample_rate_hz
    Sd = np.zeros((len(f), 2, 2), complex)
    if gusts:
        G = _gust_response(aircraft, sp, f)  # per deg of alpha_g
        s_alpha = _gust_psd(f, V, sim) * (1.0 / (V * D2R)) ** 2  # deg^2/Hz of alpha_g = w_g / V
        Sd += s_alpha[:, None, None] * np.einsum("if,jf->fij", G, G.conj())
    Sd[:, 0, 0] += sim.q_noise_dps ** 2 / fs
    Sd[:, 1, 1] += sim.nz_noise_g ** 2 / fs
    return Sd


def _closed(loop, f: np.ndarray, Sd: np.ndarray) -> np.ndarray:
    """``M S_d M^H``, ``M = I - H c' / (1 + beta)``: the output noise fed back through the law."""
    hq, hn = loop.plant_freqresp(f)
    cq, cn = loop.law_freqresp(f)
    den = 1.0 + cq * hq + cn * hn
    M = np.zeros((len(f), 2, 2), complex)
    M[:, 0, 0], M[:, 1, 1] = 1.0, 1.0
    M[:, 0, 0] -= hq * cq / den
    M[:, 0, 1] -= hq * cn / den
    M[:, 1, 0] -= hn * cq / den
    M[:, 1, 1] -= hn * cn / den
    return M @ Sd @ np.conj(np.transpose(M, (0, 2, 1)))


def default_noise(aircraft: Aircraft, *, mach: float, alt_ft: float, gear_down: bool,
                  sim: SimConfig = SimConfig()) -> NoiseModel:
    """The noise of the simulator's defaults in Method IV's residuals at a condition.

    The simulator (:mod:`pipeline.sim.closed_loop`) adds white sensor noise to q and Nz at the FCS rate
    (``q_noise_dps``, ``nz_noise_g``: density ``sigma^2 dt``) and flies in vertical Dryden turbulence
    (``turbulence_sigma_mps``, ``turbulence_length_m``: :func:`_gust_psd`) entering as an angle of attack
    ``w_g / V``.  At the outputs, before the loop closes, that is ``d = G_g alpha_g + n``; the feedback then
    feeds ``d`` back through the law, and the residual of the closed-loop fit from P1 is
    ``e = (I - H c' / (1 + beta)) d`` with ``H = (H_q, H_nz)`` the exact sampled-data plant and
    ``c = (C_q, C_nz)`` the law, so ``S_e = M S_d M^H``.  The design table's airframe at the condition is
    used (the simulator flies it a few percent off); the gust response is the continuous airframe's
    (aliasing is negligible below the band's 5 Hz at 80 Hz).  The gusts need the table's (alpha, q)
    realisation (:func:`pipeline.model.loop.physical_derivatives`): where it is not physical (``Z_alpha >= 0``:
    no lift from the angle of attack, as in a table fitted to a JSBSim model's elevon responses, whose Nz zeros
    are complex) they are left out, and ``source`` says so (the prediction is then optimistic).

    The model is the process's density (``stationary``) on :data:`GRID` frequencies from 0 to Nyquist: a
    planned window sees it through its kernel (:meth:`NoiseModel.covariance`).

    Parameters
    ----------
    aircraft
        The aircraft (design table, law, FCS rate, sensor offset).
    mach, alt_ft, gear_down
        The condition (true airspeed for the gust, the design airframe, the law).
    sim
        The simulator's settings whose noise and turbulence are taken (default: its defaults).
    """
    f = np.linspace(0.0, 0.5 * aircraft.sample_rate_hz, GRID)
    f[0] = 1e-9 * aircraft.sample_rate_hz  # the law's integrator has its pole at f = 0: the density there is its limit
    sp = aircraft.model_at(mach, alt_ft, gear_down)
    za = physical_derivatives(sp)["Z_a"]
    gusts = za < 0 and sim.turbulence_sigma_mps > 0
    Sd = _open_loop_noise(aircraft, sp, f, true_airspeed_mps(mach, alt_ft), sim, gusts)
    Se = _closed(LoopFactory(aircraft, gear_down, mach=mach, alt_ft=alt_ft)(sp), f, Sd)
    src = (f"default: the simulator's sensor noise (q {sim.q_noise_dps:g} deg/s, Nz {sim.nz_noise_g:g} g rms) and "
           f"light turbulence ({sim.turbulence_sigma_mps:g} m/s rms) through the design model's closed loop")
    short = "default"
    if not gusts and sim.turbulence_sigma_mps > 0:
        short = "default (no turbulence)"
        src = (f"default: the simulator's sensor noise (q {sim.q_noise_dps:g} deg/s, Nz {sim.nz_noise_g:g} g rms) "
               f"through the design model's closed loop, without turbulence: the design table has no physical "
               f"angle-of-attack realisation here (Z_alpha = {za:+.3g} 1/s), so the gusts' effect cannot be derived "
               f"from it (optimistic: plan with --noise-from measured noise)")
    f[0] = 0.0
    return NoiseModel(f, Se[:, 0, 0].real.copy(), Se[:, 1, 1].real.copy(), Se[:, 0, 1].copy(), src, (), True, short)


@dataclass(frozen=True, eq=False)
class MeasuredNoise:
    """One test point's measured noise density (Method IV's residual spectra of a flown manoeuvre)."""

    label: str  #: the test point, e.g. ``F8_seg3``
    mach: float  #: its mean Mach
    alt_ft: float  #: its mean pressure altitude, ft
    gear_down: bool  #: its configuration
    noise: NoiseModel  #: its density


def _arrays(obj, where: str, path: Path) -> NoiseModel:
    """A :class:`NoiseModel` of the five arrays of ``obj`` (:data:`ARRAYS`), checked; the cross density shrunk to
    :data:`MAX_COHERENCE` where a smoothed estimate overshoots."""
    def bad(why: str) -> UsageError:
        return UsageError(f"{path}: {where}: {why}", file=path, key=where)

    if not isinstance(obj, dict):
        raise bad("not an object of the arrays " + ", ".join(ARRAYS))
    missing = [k for k in ARRAYS if k not in obj]
    if missing:
        raise bad(f"missing {', '.join(missing)}")
    try:
        a = {k: np.asarray(obj[k], dtype=float) for k in ARRAYS}
    except (TypeError, ValueError):
        raise bad("the arrays must hold numbers only") from None
    n = len(a["f_hz"])
    if any(v.ndim != 1 or len(v) != n for v in a.values()) or n < 2:
        raise bad(f"{', '.join(ARRAYS)} must be lists of one length, at least 2")
    if not all(np.all(np.isfinite(v)) for v in a.values()):
        raise bad("a value is not finite")
    if np.any(np.diff(a["f_hz"]) <= 0):
        raise bad("f_hz must be strictly increasing")
    if np.any(a["s_qq"] <= 0) or np.any(a["s_nn"] <= 0):
        raise bad("s_qq and s_nn must be positive")
    c = a["s_qn_re"] + 1j * a["s_qn_im"]
    cap = MAX_COHERENCE * np.sqrt(a["s_qq"] * a["s_nn"])
    c = np.where(np.abs(c) > cap, c * cap / np.maximum(np.abs(c), 1e-300), c)
    return NoiseModel(a["f_hz"], a["s_qq"], a["s_nn"], c, "measured")


def _campaign_file(path: Path) -> list[MeasuredNoise]:
    """The campaign's ``noise.json``, read by its home (:func:`pipeline.results.noise.read_noise_json`)."""
    try:
        points = read_noise_json(path.parent)
    except ResultsFileError as exc:
        raise UsageError(str(exc), file=path) from None
    return [_point(p, f"[{i}]", path) for i, p in enumerate(points)]


def _point(p: NoisePoint, where: str, path: Path) -> MeasuredNoise:
    """A stored test point's noise, its spectrum checked (:func:`_arrays`)."""
    noise = _arrays(p.spectrum.model_dump(), where, path)
    return _measured(p.segment, p.mach, p.alt_ft, p.gear_down, noise, path, where)


def _measured(label, mach, alt_ft, gear_down, noise: NoiseModel, path: Path, where: str) -> MeasuredNoise:
    ok = (isinstance(gear_down, bool) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                              and math.isfinite(v) for v in (mach, alt_ft)))
    if not ok:
        raise UsageError(f"{path}: {where}: mach, alt_ft must be finite numbers and gear_down true or false", file=path)
    return MeasuredNoise(str(label), float(mach), float(alt_ft), gear_down, noise)


def _json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"{path}: cannot be read as JSON ({exc})", file=path) from None


def _flight_file(path: Path) -> list[MeasuredNoise]:
    """Method IV's flight-data noise spectra (``estimates[i].fit.noise``) of one ``results.json``, read by the
    format's home (:func:`pipeline.results.noise.flight_noise_points`); segments without it are skipped."""
    raw = _json(path)
    try:
        points = flight_noise_points(raw.get("flight", 0) if isinstance(raw, dict) else 0, raw)
    except (KeyError, TypeError, AttributeError, ValueError) as exc:  # pydantic's ValidationError is a ValueError
        raise UsageError(f"{path}: not a results file with Method IV noise spectra ({_first_error(exc)})",
                         file=path) from None
    return [_point(p, f"{p.segment}: fit.noise", path) for p in points]


def _first_error(exc: Exception) -> str:
    """A short reason: pydantic's first error with its location, else the exception's text."""
    if isinstance(exc, ValidationError):
        e = exc.errors()[0]
        return f"'{'.'.join(str(x) for x in e['loc'])}': {e['msg']}"
    return f"{type(exc).__name__}: {exc}"


def read_measured_noise(results_dir) -> tuple[list[MeasuredNoise], str]:
    """Every measured noise density of an earlier ``margins run``/``campaign`` output, and the file(s) read.

    ``RESULTS_DIR/noise.json`` when it exists (the campaign's), else each ``RESULTS_DIR/flight_*/results.json``.

    Raises
    ------
    UsageError
        When ``results_dir`` is not a directory, or a file is not JSON or holds a malformed spectrum (named).
    """
    d = Path(results_dir)
    if not d.is_dir():
        raise UsageError(f"{d}: --noise-from is not a directory of results", file=d)
    if (d / "noise.json").is_file():
        return _campaign_file(d / "noise.json"), str(d / "noise.json")
    files = sorted(d.glob("flight_*/results.json"))
    return [m for p in files for m in _flight_file(p)], f"{d}/flight_*/results.json ({len(files)} files)"


def select_noise(measured: list[MeasuredNoise], *, mach: float, alt_ft: float, gear_down: bool, mach_tol: float,
                 alt_tol_ft: float) -> NoiseModel | None:
    """The mean density of the measured test points near a condition; None when none is near.

    Near: the same configuration, ``|dMach| <= mach_tol`` and ``|dalt| <= alt_tol_ft``.  Every near point
    counts, on the grid of the nearest (distance ``hypot(dMach / mach_tol, dalt / alt_tol_ft)``, ties in the
    given order), each with the same weight; ``points`` lists them, nearest first."""
    def dist(m: MeasuredNoise) -> float:
        return math.hypot((m.mach - mach) / max(mach_tol, 1e-12), (m.alt_ft - alt_ft) / max(alt_tol_ft, 1e-12))

    near = [m for m in measured if m.gear_down == gear_down and abs(m.mach - mach) <= mach_tol
            and abs(m.alt_ft - alt_ft) <= alt_tol_ft]
    if not near:
        return None
    near.sort(key=dist)
    f = near[0].noise.f_hz
    S = np.mean([m.noise.at(f) for m in near], axis=0)
    where = ", ".join(f"{m.label} (Mach {m.mach:.3f}, {m.alt_ft:.0f} ft)" for m in near)
    return NoiseModel(f, S[:, 0, 0].real, S[:, 1, 1].real, S[:, 0, 1], where, tuple(m.label for m in near))


def noise_from_results(results_dir, *, aircraft: Aircraft, mach: float, alt_ft: float, gear_down: bool,
                       mach_tol: float = 0.05, alt_tol_ft: float = 5000.0,
                       measured: tuple[list[MeasuredNoise], str] | None = None) -> NoiseModel:
    """The campaign's own noise model at a condition: the measured density of the test points near it
    (:func:`select_noise`), else :func:`default_noise`, its ``source`` saying which.

    ``measured``: what :func:`read_measured_noise` read (to read a results directory once for many points)."""
    got, where = measured if measured is not None else read_measured_noise(results_dir)
    sel = select_noise(got, mach=mach, alt_ft=alt_ft, gear_down=gear_down, mach_tol=mach_tol, alt_tol_ft=alt_tol_ft)
    if sel is not None:
        src = (f"measured: Method IV's residual spectra of {len(sel.points)} test point(s) within Mach ±{mach_tol:g}, "
               f"±{alt_tol_ft:g} ft, same gear ({where}): " + sel.source)
        return NoiseModel(sel.f_hz, sel.s_qq, sel.s_nn, sel.s_qn, src, sel.points)
    d = default_noise(aircraft, mach=mach, alt_ft=alt_ft, gear_down=gear_down)
    why = (f"no measured test point within Mach ±{mach_tol:g}, ±{alt_tol_ft:g} ft with the same gear in {where}; "
           if got else f"no measured noise spectrum in {where}; ")
    return NoiseModel(d.f_hz, d.s_qq, d.s_nn, d.s_qn, why + d.source, (), True, d.short)


__all__ = ["ARRAYS", "MAX_COHERENCE", "NoiseModel", "MeasuredNoise", "default_noise", "read_measured_noise",
           "select_noise", "noise_from_results"]

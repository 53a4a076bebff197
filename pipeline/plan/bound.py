"""How precisely a planned 3-2-1-1 will measure a test point's margins: the Cramér–Rao bound of Method IV.

For a planned manoeuvre (an ideal 3-2-1-1 of pulse width T and stick amplitude A) at a test point:

1. **the input**: the ideal 3-2-1-1 (:func:`pipeline.estimate.quality.ideal.ideal_3211`, read by the flight
   computer at the frames) through the aircraft's stick filter gives P1 (:func:`planned_window`), in the
   analysis window the pipeline cuts (``[segments] pre_s`` of trim before, ``post_s`` of settling after);
2. **its spectra** on Method IV's bins and band (:func:`pipeline.estimate.spectra.transform.spectrum`,
   ``[methods.spectrum]``);
3. **the model**: the design table at the condition, in the form Method IV fits there (the paper's, or the
   aircraft file's general Nz table with ``nz_structure = "auto"``), predicting the closed-loop Q and NZ
   from P1 (:class:`~pipeline.estimate.methods.closed_loop.ClosedLoop`); its Jacobian ``J_f`` by central
   differences;
4. **the data's information** about the seven parameters: complex Gaussian bins of covariance
   ``C_f``: the measured noise density times the window length T, or the default model's density seen through
   the window (its expected periodogram, :meth:`pipeline.plan.noise.NoiseModel.covariance`),
   ``F = sum_f 2 Re(J_f^H (S_f T)^-1 J_f)`` (:func:`fisher_information`);
5. **n manoeuvres fused**: ``n F`` plus Method IV's prior precision once (``prior_scatter`` x half the
   table's ``[bounds]`` box: :func:`pipeline.estimate.methods.prior.prior_form`), as fusion counts the table
   once;
6. **each margin**: ``sd = sqrt(g' (n F + P)^-1 g)`` with ``g`` its total derivative through the exact loop
   margins (:func:`pipeline.estimate.margins.intervals.margin_gradients`), and the half-width of the interval
   Method IV will report, ``q sd``: its quantile ``q``, the Student-t one of ``level`` (``[methods]
   confidence``) on :func:`pipeline.estimate.methods.method_iv.interval_dof` degrees of freedom (``4
   smooth_bins`` = 16: 2.12 sd at 95 %), since Method IV estimates the noise it weights by from its residuals;
   ``z((1 + level) / 2)`` (1.96 sd) when it does not (:func:`half_widths`' ``dof``).

The sd is the bound of an efficient estimator that knew the noise spectrum.  ``benchmarks/bound.py`` computes
the oracle bound of flown seeds with the same functions; ``benchmarks/plan.py`` checks the half-widths against
Method IV's reported intervals and its scatter.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from scipy.signal import lfilter

from ..estimate.config import EstimatorConfig, ExclusionZone, MethodConfig, SegmentConfig
from ..estimate.margins.classical import Margins, loop_margins
from ..estimate.margins.intervals import margin_gradients, t_of, z_of
from ..estimate.methods.closed_loop import ClosedLoop
from ..estimate.methods.prior import physical_bounds, prior_form
from ..estimate.quality.ideal import ideal_3211
from ..estimate.spectra.transform import debias, spectrum
from ..model.aircraft import Aircraft
from ..model.loop import LoopFactory, tf_lfilter
from .noise import NoiseModel

#: the margins the bound is given for, in the order of plan.csv
MARGINS = ("gm_db", "gm_lower_db", "pm_deg")
#: relative step of the central differences of the model's Jacobian
JACOBIAN_STEP = 1e-6
#: step of the margins' gradients, in units of each parameter's box width (Method IV's intervals' and the benchmark's)
GRADIENT_STEP = 1e-5


def central_gradient(fun, x: np.ndarray, rel: float = JACOBIAN_STEP, *, stacked: bool = False) -> np.ndarray:
    """Central differences of an array function of the parameters (rows: parameters), step ``rel max(1, |x|)``.

    ``stacked``: ``fun`` takes a stack ``(2k, k)`` of parameter vectors at once (the ``k`` steps up, then down) and
    returns their values stacked along the first axis (one call instead of ``2k``)."""
    h = rel * np.maximum(1.0, np.abs(x))
    steps = np.diag(h)
    if stacked:
        r = np.asarray(fun(np.concatenate([x + steps, x - steps])))
        k = len(x)
        return (r[:k] - r[k:]) / (2 * h).reshape((k,) + (1,) * (r.ndim - 1))
    return np.array([(np.asarray(fun(x + hi)) - np.asarray(fun(x - hi))) / (2 * hi[i]) for i, hi in enumerate(steps)])


def fisher_information(J: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """``sum_f 2 Re(J_f^H C_f^-1 J_f)``: the information of complex Gaussian bins about the parameters.

    Parameters
    ----------
    J
        ``(k, 2, n_f)``: the derivative of the predicted (Q, NZ) spectra by each of ``k`` parameters.
    cov
        ``(n_f, 2, 2)``: each bin's noise covariance ``E[e e^H]`` (density times window length).
    """
    Cinv = np.linalg.inv(cov)
    return 2.0 * np.real(np.einsum("pif,fij,qjf->pq", J.conj(), Cinv, J))


def prior_precision(prior_sd: np.ndarray | None, k: int) -> np.ndarray:
    """Method IV's prior as an information matrix: ``diag(1 / prior_sd^2)`` (zeros without a prior)."""
    return np.zeros((k, k)) if prior_sd is None else np.diag(1.0 / np.asarray(prior_sd) ** 2)


def margin_sd(g: np.ndarray | None, info: np.ndarray) -> float:
    """``sqrt(g' info^-1 g)``: a margin's standard deviation; NaN without a gradient (no such margin), inf where
    the information is singular along ``g``."""
    if g is None:
        return math.nan
    try:
        v = float(g @ np.linalg.solve(info, g))
    except np.linalg.LinAlgError:
        return math.inf
    return math.sqrt(v) if v >= 0 and math.isfinite(v) else math.inf


@dataclass(frozen=True, eq=False)
class PointModel:
    """The design model at a test point as Method IV fits it there, with its margins and their gradients."""

    aircraft: Aircraft
    mach: float  #: Mach number
    alt_ft: float  #: pressure altitude, ft
    gear_down: bool  #: configuration
    form: str  #: "zeros" (the paper's Nz form) or "coefficients" (the file's general Nz table)
    x0: np.ndarray  #: the parameters linearised at, in that form (the table's, the prior's centre, unless given)
    prior_sd: np.ndarray | None  #: Method IV's prior 1-sigma per parameter (None: no prior)
    margins: Margins  #: the exact loop margins of ``x0`` (dB, deg, Hz)
    grads: dict  #: margin name -> its gradient by the parameters (None: the loop has no such margin)


def point_model(aircraft: Aircraft, *, mach: float, alt_ft: float, gear_down: bool,
                methods: MethodConfig = MethodConfig(), x: np.ndarray | None = None) -> PointModel:
    """The :class:`PointModel` at a condition: the table, its form and prior as Method IV's, the margins' gradients
    as its intervals take them (crossovers moving with the parameters).

    ``x``: the parameters to linearise at, in the table's form (e.g. Method IV's identified model after a
    manoeuvre); None: the table's.  The prior stays the table's."""
    c: EstimatorConfig = methods.iv
    sp = aircraft.model_at(mach, alt_ft, gear_down)
    g = aircraft.general_model_at(mach, alt_ft, gear_down) if c.nz_structure == "auto" else None
    if g is None:
        form, x0, box = "zeros", sp.as_vector(), aircraft.bounds.around(sp)
    else:
        form, x0, box = "coefficients", g.as_vector(), aircraft.bounds.around_general(g)
    pf = prior_form(x0, box, physical_bounds(x0, c.bound_factor), c)
    at = x0 if x is None else np.asarray(x, dtype=float)
    m, grads = loop_gradients(aircraft, at, pf.scale, gear_down=gear_down, mach=mach, alt_ft=alt_ft, form=form,
                              zone=methods.zone)
    return PointModel(aircraft, float(mach), float(alt_ft), bool(gear_down), form, at, pf.prior_sd, m, grads)


def loop_gradients(aircraft: Aircraft, x: np.ndarray, width: np.ndarray, *, gear_down: bool, mach: float,
                   alt_ft: float, form: str = "zeros", zone=ExclusionZone()) -> tuple[Margins, dict]:
    """The exact loop margins of the parameters ``x`` at a condition and their total derivatives by ``x`` (steps
    :data:`GRADIENT_STEP` x ``width``, each parameter's box width), as Method IV's intervals take them."""
    loops = LoopFactory(aircraft, gear_down, mach=mach, alt_ft=alt_ft, nz_form=form)
    m = loop_margins(loops(x), zone=zone)
    return m, margin_gradients(loops, x, m, step=GRADIENT_STEP * width, nyquist_hz=0.5 * aircraft.sample_rate_hz)


def planned_window(aircraft: Aircraft, pulse_s: float, amplitude: float,
                   segments: SegmentConfig = SegmentConfig()) -> tuple[np.ndarray, np.ndarray]:
    """``(stick, P1)`` of a planned ideal 3-2-1-1 in its analysis window, at the FCS rate.

    ``segments.pre_s`` of trim, the input (7 ``pulse_s``, starting at ``pre_s``), ``segments.post_s`` of
    settling; the stick (stick units) is read by the flight computer at the frames and P1 (deg) is the stick
    filter's output (:func:`pipeline.model.loop.tf_lfilter` of its discrete form, as the simulator computes it)."""
    fs = aircraft.sample_rate_hz
    n = int(round((segments.pre_s + 7.0 * pulse_s + segments.post_s) * fs))
    stick = ideal_3211(np.arange(n) / fs, start_s=segments.pre_s, pulse_s=pulse_s, amplitude=amplitude)
    b, a = _stick_filter(aircraft.stick_filter, aircraft.dt)
    return stick, lfilter(b, a, stick)


@functools.lru_cache(maxsize=16)
def _stick_filter(tf, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``lfilter``'s ``(b, a)`` of the stick filter at the FCS rate (its Tustin map made once per filter)."""
    return tf_lfilter(tf.discrete(dt))


def data_information(pm: PointModel, noise: NoiseModel, pulse_s: float, amplitude: float, *,
                     methods: MethodConfig = MethodConfig(), segments: SegmentConfig = SegmentConfig()) -> np.ndarray:
    """The information ``F`` (7 x 7) of one planned manoeuvre's spectra about the parameters (module docstring,
    steps 1-4), in the units of the parameters."""
    _, p1 = planned_window(pm.aircraft, pulse_s, amplitude, segments)
    return window_information(pm, noise, p1, input_start_s=segments.pre_s, methods=methods)


def window_information(pm: PointModel, noise: NoiseModel, p1: np.ndarray, *, input_start_s: float,
                       methods: MethodConfig = MethodConfig()) -> np.ndarray:
    """The information ``F`` (7 x 7) about the parameters of an analysis window whose P1 (deg, at the FCS rate) is
    ``p1``, the input starting ``input_start_s`` into it: a planned input's (:func:`data_information`) or a flown
    one's.  P1 is de-biased and transformed as the segment spectra are (module docstring, steps 2-4)."""
    ac = pm.aircraft
    fs = ac.sample_rate_hz
    p1 = debias(np.asarray(p1, dtype=float), fs=fs, trim_end_s=input_start_s, trim_s=methods.spectrum.trim_s)
    f, P1 = spectrum(p1, fs=fs, config=methods.spectrum)
    model = ClosedLoop(ac, SimpleNamespace(f_hz=f, P1=P1), pm.gear_down, pm.mach, pm.alt_ft, nz_form=pm.form)
    J = central_gradient(lambda X: np.stack(model(X), axis=-2), pm.x0, stacked=True)  # (7, 2, n_f)
    return fisher_information(J, noise.covariance(f, len(p1), fs))


@dataclass(frozen=True)
class HalfWidths:
    """The predicted interval half-widths of the margins after ``n`` manoeuvres fused (NaN: no such margin)."""

    n: int  #: manoeuvres fused (the data's information times n, the table's prior once)
    gm_db_half: float  #: upper gain margin, dB
    gm_lower_db_half: float  #: lower gain margin, dB
    pm_deg_half: float  #: phase margin, deg


def half_widths(pm: PointModel, F: np.ndarray, *, ns=(1, 2, 3), level: float = 0.95,
                dof: float | None = None) -> tuple[HalfWidths, ...]:
    """:class:`HalfWidths` for each ``n`` of ``ns``: ``q sqrt(g' (n F + P)^-1 g)``, ``q`` the two-sided quantile of
    ``level``: Student-t on ``dof`` degrees of freedom (Method IV's intervals':
    :func:`~pipeline.estimate.methods.method_iv.interval_dof`), normal (``z((1 + level) / 2)``) with ``dof`` None."""
    P = prior_precision(pm.prior_sd, len(pm.x0))
    z = z_of(level) if dof is None else t_of(level, dof)
    return tuple(HalfWidths(int(n), *(z * margin_sd(pm.grads[k], n * F + P) for k in MARGINS)) for n in ns)


__all__ = ["MARGINS", "JACOBIAN_STEP", "GRADIENT_STEP", "central_gradient", "fisher_information", "prior_precision",
           "margin_sd", "PointModel", "point_model", "loop_gradients", "planned_window", "data_information",
           "window_information", "HalfWidths", "half_widths"]

"""A test point's card: the manoeuvre to fly and how precisely it will measure the margins.

**The recommended pulse width.**  The 3-2-1-1 measures the margins well when its energy lies across the loop's
gain and phase crossovers.  Rather than a rule of thumb on the crossover frequencies, the planner tries every
width T of the grid ``[segments] min_pulse_s`` … ``max_pulse_s`` (the widths the detector finds) in steps of
``[plan] pulse_step_s``, each at the amplitude the load-factor limit allows for it, and recommends the one whose
worst margin is measured best relative to the room it has: it minimises

    score(T) = max over the margins k of  half_k(T) / max(|m_k - r_k|, 0.1 |r_k|, 0.1)

with ``half_k`` the predicted 95 % half-width of one manoeuvre (:mod:`pipeline.plan.bound`: Method IV's interval,
its Student-t quantile times the bound), ``m_k`` the design
table's margin and ``r_k`` its requirement (``[requirement]``); margins the loop does not have are left out.  A
score of 1 means the interval just reaches the requirement.  Ties go to the shorter width.

**The amplitude.**  The largest stick amplitude whose predicted peak Nz increment (the design model's linear
response at the sensor to the planned input in its analysis window, :class:`NzResponse`) stays within
``dnz_max_g``: the aircraft file's ``[limits] dnz_max_g``, else the settings' ``[plan] dnz_max_g``.

A width or an amplitude given in the points file is used as given (and said); the other is then chosen as
above, with it fixed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..estimate.margins.classical import loop_margins
from ..estimate.methods.closed_loop import ClosedLoop
from ..estimate.methods.method_iv import interval_dof
from ..model.loop import broken_loop
from ..results import fmt
from ..settings import Settings
from .bound import HalfWidths, PointModel, data_information, half_widths, planned_window, point_model
from .noise import NoiseModel
from .points import TestPoint

#: seconds of zeros after the window in the Nz response's transform (the closed loop settles well within)
PAD_S = 40.0


class NzResponse:
    """The design model's linear Nz response at the sensor (g) to a planned input, by the exact closed loop
    from P1 (:class:`~pipeline.estimate.methods.closed_loop.ClosedLoop`) on an FFT grid: the windows of up to
    ``n_max`` samples, zero-padded by :data:`PAD_S` (no wrap-around: the closed loop has settled)."""

    def __init__(self, pm: PointModel, n_max: int):
        fs = pm.aircraft.sample_rate_hz
        self.n = 1 << int(math.ceil(math.log2(n_max + PAD_S * fs)))
        f = np.fft.rfftfreq(self.n, 1.0 / fs)
        f[0] = 1e-9  # the law's integrator has its pole at f = 0: the response there is its limit, 0
        unit = SimpleNamespace(f_hz=f, P1=np.ones(len(f), complex))
        _, self.t_nz = ClosedLoop(pm.aircraft, unit, pm.gear_down, pm.mach, pm.alt_ft, nz_form=pm.form)(pm.x0)

    def __call__(self, p1: np.ndarray) -> np.ndarray:
        """Nz (g) at the samples of ``p1`` (deg)."""
        return np.fft.irfft(self.t_nz * np.fft.rfft(p1, self.n), self.n)[: len(p1)]


@dataclass(frozen=True)
class Trial:
    """One pulse width tried for the recommendation."""

    pulse_s: float  #: pulse unit T, s
    amplitude: float  #: stick amplitude, stick units
    peak_dnz_g: float  #: predicted peak |Nz increment| at the sensor, g
    score: float  #: the rule's score of one manoeuvre (module docstring; NaN: no margin to plan for)
    half: tuple[HalfWidths, ...]  #: the predicted half-widths for 1, 2, 3 manoeuvres fused


@dataclass(frozen=True)
class TestCard:
    """A test point's card (docs/plan.md)."""

    __test__ = False  # not a pytest test class

    point: TestPoint  #: the test point as the points file gives it
    aircraft: str  #: the aircraft's name
    gm_db: float  #: the design table's upper gain margin, dB (NaN: none)
    gm_lower_db: float  #: its lower gain margin, dB (NaN: none)
    pm_deg: float  #: its phase margin, deg (NaN: none)
    wgc_hz: float  #: its gain crossover, Hz
    wpc_hz: float  #: its phase crossover, Hz
    pulse_width_s: float  #: the 3-2-1-1's pulse unit T to fly, s
    amplitude: float  #: its stick amplitude, stick units
    pulse_rule: str  #: how the width was chosen, in words
    amplitude_rule: str  #: how the amplitude was chosen, in words
    peak_dnz_g: float  #: the planned input's predicted peak Nz increment, g
    dnz_max_g: float  #: the load-factor increment limit, g
    dnz_source: str  #: where the limit comes from, in words
    half: tuple[HalfWidths, ...]  #: the predicted 95 % half-widths for 1, 2, 3 manoeuvres fused
    noise_source: str  #: the noise model, in words
    noise_label: str  #: the noise model in a few words (``default`` or ``measured: <test points>``)
    notes: tuple[str, ...]  #: anything the card's reader must know (outside the table, over the limit, ...)
    trials: tuple[Trial, ...]  #: the widths tried (empty: the width was given)


def score(half: HalfWidths, margins: tuple[float, float, float], settings: Settings) -> float:
    """The recommendation's score of one manoeuvre's half-widths (module docstring); NaN without a margin."""
    r = settings.requirement
    out = []
    for h, m, req in zip((half.gm_db_half, half.gm_lower_db_half, half.pm_deg_half), margins,
                         (r.gm_db_min, r.gm_lower_db_max, r.pm_deg_min)):
        if math.isfinite(m) and not math.isnan(h):
            out.append(h / max(abs(m - req), 0.1 * abs(req), 0.1))
    return max(out) if out else math.nan


def _trial(pm: PointModel, noise: NoiseModel, nz: NzResponse, T: float, amplitude: float | None, dnz_max: float,
           margins: tuple, settings: Settings) -> Trial:
    """Width ``T`` at ``amplitude`` (None: the largest within ``dnz_max``): its peak Nz, half-widths and score."""
    _, p1 = planned_window(pm.aircraft, T, 1.0, settings.segments)
    peak1 = float(np.max(np.abs(nz(p1))))
    a = amplitude if amplitude is not None else dnz_max / peak1
    F = a * a * data_information(pm, noise, T, 1.0, methods=settings.methods, segments=settings.segments)
    h = half_widths(pm, F, ns=(1, 2, 3), level=settings.methods.confidence, dof=interval_dof(settings.methods))
    return Trial(float(T), float(a), float(a * peak1), score(h[0], margins, settings), h)


def pulse_grid(settings: Settings) -> np.ndarray:
    """The widths tried: ``[segments] min_pulse_s`` to ``max_pulse_s`` in steps of ``[plan] pulse_step_s``, s."""
    lo, hi, step = settings.segments.min_pulse_s, settings.segments.max_pulse_s, settings.plan.pulse_step_s
    return np.round(lo + step * np.arange(int(math.floor((hi - lo) / step + 1e-9)) + 1), 6)


def recommend(pm: PointModel, noise: NoiseModel, settings: Settings, *, dnz_max_g: float,
              amplitude: float | None = None, widths=None) -> tuple[Trial, list[Trial]]:
    """The recommended manoeuvre at ``pm`` with ``noise`` and every width tried (module docstring: the rules).

    ``widths``: the pulse widths to try, s (None: :func:`pulse_grid`); ``amplitude``: a given stick amplitude
    (None: at each width the largest within ``dnz_max_g``)."""
    widths = list(pulse_grid(settings)) if widths is None else list(widths)
    n_max = int(round((settings.segments.pre_s + 7 * max(widths) + settings.segments.post_s)
                      * pm.aircraft.sample_rate_hz))
    nz = NzResponse(pm, n_max)
    own = (pm.margins.gm_db, pm.margins.gm_lower_db, pm.margins.pm_deg)
    trials = [_trial(pm, noise, nz, T, amplitude, dnz_max_g, own, settings) for T in widths]
    return _best(trials), trials


def _best(trials: list[Trial]) -> Trial:
    ok = [t for t in trials if math.isfinite(t.score)]
    if not ok:  # nothing to plan for: the width nearest the middle of the grid
        mid = 0.5 * (trials[0].pulse_s + trials[-1].pulse_s)
        return min(trials, key=lambda t: abs(t.pulse_s - mid))
    return min(ok, key=lambda t: (t.score, t.pulse_s))


def _design_margins(pm: PointModel, settings: Settings):
    """The design table's margins (the paper's form, as margins.csv's ``linear_*``)."""
    if pm.form == "zeros":
        return pm.margins
    ac = pm.aircraft
    sp = ac.model_at(pm.mach, pm.alt_ft, pm.gear_down)
    return loop_margins(broken_loop(ac, sp, pm.gear_down, mach=pm.mach, alt_ft=pm.alt_ft), zone=settings.methods.zone)


def _notes(pm: PointModel, point: TestPoint, peak: float, dnz_max: float, settings: Settings, m) -> list[str]:
    ac, cfg = pm.aircraft, pm.aircraft.config(pm.gear_down)
    t, out = ac.models[cfg], []
    if not (t.mach[0] <= pm.mach <= t.mach[-1] and t.alt_ft[0] <= pm.alt_ft <= t.alt_ft[-1]):
        out.append(f"outside the design table ({cfg}: Mach {t.mach[0]:g}-{t.mach[-1]:g}, {t.alt_ft[0]:g}-"
                   f"{t.alt_ft[-1]:g} ft): its values are clamped at the edge")
    env = ac.envelope(pm.gear_down)
    if env is not None and not env.contains(pm.mach, pm.alt_ft):
        out.append("outside the declared flight envelope")
    s = settings.segments
    if point.pulse_width_s is not None and not s.min_pulse_s <= point.pulse_width_s <= s.max_pulse_s:
        out.append(f"the given pulse width is outside {s.min_pulse_s:g}-{s.max_pulse_s:g} s: the segment detector "
                   "would not find it (give the segment in an override file)")
    if peak > dnz_max * (1 + 1e-9):
        out.append(f"the given manoeuvre's predicted peak Nz increment {peak:.2f} g exceeds the limit {dnz_max:g} g")
    if not math.isfinite(m.gm_lower_db):
        out.append("the loop has no lower gain margin")
    if m.issues:
        out.append(f"the design table's margins: {m.status}")
    return out


def _rules(point: TestPoint, best: Trial, n_tried: int, dnz_max: float, dnz_source: str) -> tuple[str, str]:
    if point.pulse_width_s is not None:
        pr = "given in the points file"
    else:
        pr = (f"recommended: of {n_tried} widths tried, the one whose worst margin interval is the smallest part of "
              f"its room to the requirement (score {fmt.number(best.score, 'x_sd')})")
    ar = ("given in the points file" if point.amplitude is not None else
          f"the largest within the Nz limit ±{dnz_max:g} g of {dnz_source}: predicted peak {best.peak_dnz_g:.2f} g")
    return pr, ar


def plan_card(aircraft, point: TestPoint, noise: NoiseModel, settings: Settings, *, dnz_max_g: float,
              dnz_source: str) -> TestCard:
    """The :class:`TestCard` of one test point with the noise model ``noise`` (module docstring: the rules)."""
    pm = point_model(aircraft, mach=point.mach, alt_ft=point.alt_ft, gear_down=point.gear_down,
                     methods=settings.methods)
    widths = [point.pulse_width_s] if point.pulse_width_s is not None else None
    best, trials = recommend(pm, noise, settings, dnz_max_g=dnz_max_g, amplitude=point.amplitude, widths=widths)
    m = _design_margins(pm, settings)
    pr, ar = _rules(point, best, len(trials), dnz_max_g, dnz_source)
    notes = _notes(pm, point, best.peak_dnz_g, dnz_max_g, settings, m)
    return TestCard(point, aircraft.name, m.gm_db, m.gm_lower_db, m.pm_deg, m.wgc_hz, m.wpc_hz, best.pulse_s,
                    best.amplitude, pr, ar, best.peak_dnz_g, float(dnz_max_g), dnz_source, best.half, noise.source,
                    noise.label, tuple(notes), tuple(trials) if point.pulse_width_s is None else ())


@dataclass(frozen=True)
class Plan:
    """The cards of a points file and what they were made from (the inputs the HTML and PDF cards name)."""

    cards: tuple[TestCard, ...]  #: one per test point, in the points file's order
    aircraft_file: str  #: the aircraft file's name
    points_file: str  #: the points file's name
    settings_file: str  #: the settings file's name (or the packaged defaults)
    noise_from: str | None  #: the results directory whose noise was measured (None: the default noise)
    settings: Settings  #: the settings used (requirement, confidence level, [plan])


__all__ = ["PAD_S", "NzResponse", "Trial", "TestCard", "Plan", "score", "pulse_grid", "recommend", "plan_card"]

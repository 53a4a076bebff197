"""The settings tables of the estimation stage, in one light module.

:class:`SpectrumConfig` (``[methods.spectrum]``), :class:`ExclusionZone`
(``[methods.zone]``), :class:`MethodConfig` (``[methods]``), :class:`QualityConfig`
(``[quality]``), :class:`SegmentConfig` (``[segments]``) and :class:`RequirementConfig`
(``[requirement]``) are defined here rather than next to the numerics that use them
(:mod:`~pipeline.estimate.spectra.transform`, :mod:`~pipeline.estimate.margins.classical`,
:mod:`~pipeline.estimate.methods.paper`, :mod:`~pipeline.estimate.quality.grade`,
:mod:`~pipeline.estimate.segments.label`, :mod:`~pipeline.estimate.clearance.verdict`), which
re-export them, so that :mod:`pipeline.settings` (and a campaign that only plans
and hashes its inputs) can be imported without numpy, scipy, pandas or pyarrow.
This module imports pydantic and the settings base only; numpy is imported by the
functions that compute with it (:meth:`ExclusionZone.metric`, :meth:`ExclusionZone.outline`,
:func:`wrap180`), when they are called.  ``tests/test_imports.py`` keeps it so.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field, model_validator

from ..io.toml import Section

if TYPE_CHECKING:
    import numpy as np


def wrap180(x):
    """Degrees ``x`` (scalar or array) wrapped into (-180, 180], as an ndarray: the phase convention of the
    exclusion zone (:meth:`ExclusionZone.metric`) and of the phase margins (:mod:`pipeline.estimate.margins.classical`)."""
    import numpy as np

    return 180.0 - np.mod(180.0 - np.asarray(x, dtype=float), 360.0)


class SpectrumConfig(Section):
    """How segment spectra are taken (the ``[methods.spectrum]`` settings table)."""

    band_hz: tuple[float, float] = (0.1, 5.0)
    """Analysis band [low, high], Hz (paper: up to ~4.5-5 Hz); 0 < low < high."""
    method: Literal["fft", "czt"] = "fft"
    """``"fft"`` (bins of the whole segment) or ``"czt"`` (zoom transform over the band)."""
    n_freq: int = Field(200, ge=2)
    """Number of frequencies for ``method = "czt"``."""
    trim_s: float = Field(1.5, ge=0.0)
    """Seconds of trim before the input used to de-bias (0: the segment mean)."""
    coherence_n_avg: int = Field(5, ge=2)
    """Adjacent bins averaged for the coherence and the Bendat–Piersol random errors of the Method I/II
    responses (frequency averaging of one record; fewer near the band edges)."""

    @model_validator(mode="after")
    def _band(self):
        lo, hi = self.band_hz
        if not 0 < lo < hi:
            raise ValueError(f"band_hz must be [low, high] with 0 < low < high, got {list(self.band_hz)}")
        return self


class ExclusionZone(Section):
    """Nichols exclusion template (the ``[methods.zone]`` settings table) about (-180 deg, 0 dB) (MIL-F-9490D / SAE AS94900 style).

    ``shape`` is ``"diamond"`` (the default: vertices at +-gain_db on the
    -180 deg line and +-phase_deg on the 0 dB line; normalised distances summing
    to < 1 are inside), ``"ellipse"`` or ``"rectangle"`` (|dB| < gain_db and
    |phase+180| < phase_deg).  The diamond is the template that enforces exactly
    "GM >= 6 dB and PM >= 45 deg" on the axes while letting a curve that meets
    both pass between them; the rectangle also rejects the corners (a stricter
    reading some programmes use).
    """

    gain_db: float = Field(6.0, gt=0.0)
    """Half-height of the zone, dB."""
    phase_deg: float = Field(45.0, gt=0.0)
    """Half-width of the zone, deg."""
    shape: Literal["diamond", "ellipse", "rectangle"] = "diamond"
    """``"diamond"`` | ``"ellipse"`` | ``"rectangle"``."""

    def metric(self, gain_db, phase_deg) -> np.ndarray:
        """Normalised distance to the zone boundary (< 1 inside the zone)."""
        import numpy as np

        g = np.abs(np.asarray(gain_db, dtype=float)) / self.gain_db
        p = np.abs(wrap180(np.asarray(phase_deg, dtype=float) + 180.0)) / self.phase_deg
        if self.shape == "rectangle":
            return np.maximum(g, p)
        if self.shape == "diamond":
            return g + p
        if self.shape == "ellipse":
            return np.hypot(g, p)
        raise ValueError(f"unknown exclusion-zone shape {self.shape!r}")

    def outline(self, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
        """(phase_deg, gain_db) of the boundary, for figures."""
        import numpy as np

        t = np.linspace(0, 2 * np.pi, n)
        if self.shape == "rectangle":
            ph = np.array([-1, 1, 1, -1, -1]) * self.phase_deg - 180.0
            g = np.array([-1, -1, 1, 1, -1]) * self.gain_db
            return ph, g
        if self.shape == "diamond":
            ph = np.array([-1, 0, 1, 0, -1]) * self.phase_deg - 180.0
            g = np.array([0, -1, 0, 1, 0]) * self.gain_db
            return ph, g
        return self.phase_deg * np.cos(t) - 180.0, self.gain_db * np.sin(t)


class EstimatorConfig(Section):
    """Settings of Method IV, the product's estimator (the ``[methods.iv]`` settings table).

    Method IV fits the closed-loop responses from P1 (q/P1 and Nz/P1 of the
    exact sampled-data loop), each bin weighted by the noise measured in it, with
    a weak prior from the design table (:mod:`pipeline.estimate.methods.method_iv`).
    """

    iterations: int = Field(3, ge=0, le=50)
    """Reweighting passes: fit, estimate each bin's noise from the residuals, refit (0: one unweighted-by-noise fit)."""
    smooth_bins: int = Field(4, ge=0)
    """Half-width, in bins, of the running mean that turns squared residuals into a noise spectrum."""
    prior_scatter: float = Field(1.0, ge=0.0)
    """Prior 1-sigma of each parameter about the design table, in units of half its width in the ``[bounds]`` box
    (the table's stated scatter: 20 % of the table value with the paper's bounds; 0: no prior).  The box is
    Method III's bounds; for Method IV it sets the prior's width only, never a bound (``bound_factor``)."""
    bound_factor: float = Field(4.0, gt=1.0, le=100.0)
    """Method IV's bounds, which are physical only: each parameter keeps the sign of its table value and lies
    within 1/bound_factor to bound_factor times it; ``b`` (which may change sign: a stable airframe where the
    table's is unstable) within ``b0 ± (bound_factor - 1) max(|b0|, a0²)``."""
    prior_alpha: float = Field(0.01, gt=0.0, lt=1.0)
    """Level of the prior-data conflict test: where the fit's pull away from the table is larger than the table's
    scatter and the data's noise explain at this false-alarm probability, the prior is released, the estimate
    follows the data, and the status says ``off table``."""
    channel_correlation: float = Field(0.8, ge=0.0, le=1.0)
    """Fraction of the measured q-Nz residual cross-spectrum kept in the weights (turbulence moves both channels
    at once; 0: the channels' noise independent, 1: all of the cross-spectrum, whose estimate is biased away from
    zero by the smoothing; 0.8 chosen by benchmarks/estimators.py)."""
    max_nfev: int = Field(300, ge=1)
    """Least-squares evaluation budget of each pass."""
    nz_structure: Literal["paper", "auto"] = "auto"
    """Nz numerator of the fit: "paper" (eq. 4's real zeros) or "auto" (the general quadratic, whose zeros may be
    complex: about the aircraft file's general-form table where it has one, else where a likelihood-ratio test on
    the same noise weights rejects the paper's form at ``nz_alpha``)."""
    nz_alpha: float = Field(0.01, gt=0.0, lt=1.0)
    """Level of that test: the paper's form is kept unless the data reject it at this false-alarm probability."""
    whiteness_lags: int = Field(6, ge=1)
    """Frequency lags of the portmanteau test of the final fit's whitened residuals (``unmodelled`` note)."""
    whiteness_alpha: float = Field(1e-4, gt=0.0, lt=1.0)
    """False-alarm probability of that test on white residuals, both channels together (0 < alpha < 1)."""


class MethodConfig(Section):
    """Settings of Methods I-IV (the ``[methods]`` settings table); the paper's by default for I-III.

    The cut-offs are the only ones of the product: the input-quality grading
    reports the bins these settings select (:func:`pipeline.estimate.spectra.transform.cutoff_masks`).
    """

    spectrum: SpectrumConfig = SpectrumConfig()
    """Band, transform, de-biasing (``[methods.spectrum]``)."""
    q_cutoff_db: float = -35.0
    """P2 level (dB re its band peak) above which a bin is used for q."""
    nz_cutoff_db: float = -20.0
    """P2 level (dB re its band peak) above which a bin is used for Nz."""
    min_bins: int = Field(4, ge=1)
    """Fewer usable bins than this: Method III reports NaN (status ``too short``)."""
    weighted: bool = False
    """False: the paper's RSS cost; True: each channel normalised by its mean |H|."""
    max_nfev: int = Field(200, ge=1)
    """Least-squares evaluation budget."""
    zone: ExclusionZone = ExclusionZone()
    """The Nichols requirement (``[methods.zone]``)."""
    iv: EstimatorConfig = EstimatorConfig()
    """Method IV, the product's estimator (``[methods.iv]``)."""
    confidence: float = Field(0.95, gt=0.0, lt=1.0)
    """Confidence level of the margin intervals of Methods III and IV."""


class QualityConfig(Section):
    """Settings of the input-quality grading (the ``[quality]`` settings table; defaults: the paper's).

    The spectra (band, transform, trim) and the cut-offs are not here: the grading
    uses those of ``[methods]`` (:class:`pipeline.estimate.methods.paper.MethodConfig`),
    the very numbers Method III uses.
    """

    pulse_bounds_s: tuple[float, float] = (0.5, 2.0)
    """Search range of the pulse unit T, s."""
    start_search_s: float = Field(1.0, gt=0.0)
    """Start searched within ± this of the labelled start, s."""
    grid_start_step_s: float = Field(0.02, gt=0.0)
    """Coarse-grid step of the start, s."""
    grid_pulse_step_s: float = Field(0.01, gt=0.0)
    """Coarse-grid step of T, s."""
    f_gc_hz: float = Field(1.0, gt=0.0)
    """Gain-crossover frequency for the excitation check (the 1/T null)."""
    f_pc_hz: float = Field(3.0, gt=0.0)
    """Phase-crossover frequency for the excitation check."""
    bandwidth_energy_fraction: float = Field(0.90, gt=0.0, lt=1.0)
    """Bandwidth = frequency holding this energy fraction."""
    spectral_floor_db: float = -40.0
    """Floor of the dB levels in the spectral distance."""
    score_weights: tuple[float, float, float] = (1.0, 1.0, 0.5)
    """Weights of terms (a), (b), (c)."""
    fit_scale_pct: float = Field(10.0, gt=0.0)
    """Residual_pct counting one unit of score."""
    spectrum_scale_db: float = Field(3.0, gt=0.0)
    """Spectral distance (dB rms) counting one unit."""
    excitation_scale_db: float = Field(10.0, gt=0.0)
    """P2 shortfall at w_pc (dB) counting one unit."""


class SegmentConfig(Section):
    """Labelling settings of :func:`find_segments` (the ``[segments]`` settings table).

    Times in s, fractions of the amplitude.
    """

    pre_s: float = Field(3.0, ge=0.0)
    """Trim before the input included in the analysis window."""
    post_s: float = Field(9.0, ge=0.0)
    """Settling after the input included in the analysis window."""
    min_pulse_s: float = Field(0.5, gt=0.0)
    """Smallest nominal pulse unit T (the 1 of 3-2-1-1)."""
    max_pulse_s: float = Field(2.0, gt=0.0)
    """Largest nominal pulse unit T."""
    timing_tol: float = Field(0.4, ge=0.0)
    """Accepted relative error of each pulse duration vs r_i*T (pilot timing errors ~25 %)."""
    amp_ratio_max: float = Field(3.0, ge=1.0)
    """Largest ratio between pulse amplitudes of one 3-2-1-1."""
    max_pause_frac: float = Field(0.5, ge=0.0)
    """Longest pause near trim between two pulses, in units of T."""
    noise_k: float = Field(6.0, ge=0.0)
    """Activity threshold: at least noise_k x the stick noise level."""
    activity_frac: float = Field(0.08, ge=0.0, le=1.0)
    """... and at least this fraction of the flight's largest stick input."""
    min_activity: float = Field(0.0, ge=0.0)
    """... and at least this (stick units); 0: no absolute floor."""
    pulse_frac: float = Field(0.3, gt=0.0, lt=1.0)
    """A pulse is a run beyond this fraction of the burst amplitude."""
    edge_frac: float = Field(0.1, gt=0.0, lt=0.5)
    """Departure / return to trim: within this fraction of the amplitude of trim."""
    merge_quiet_s: float = Field(1.0, ge=0.0)
    """Activity separated by less quiet than this is one burst."""
    min_run_s: float = Field(0.12, ge=0.0)
    """Runs shorter than this are spikes, not pulses."""
    smooth_s: float = Field(0.05, ge=0.0)
    """Moving-average length applied to the stick before detection."""
    trim_window_s: float = Field(30.0, gt=0.0)
    """Running-median length used for the stick trim."""
    p1_min_corr: float = Field(0.8, ge=0.0, le=1.0)
    """P1 cross-check: smallest |correlation| of P1 with the stick over the segment."""
    neighbour_margin_s: float = Field(0.0, ge=0.0)
    """Windows stop this long before neighbouring stick activity."""
    max_residual: float = Field(0.15, gt=0.0)
    """Largest rms misfit of the plateaus-and-ramps model, over the amplitude."""
    min_amp_frac: float = Field(0.2, ge=0.0, le=1.0)
    """Smallest 3-2-1-1 amplitude, as a fraction of the flight's largest stick input (smaller: corrections)."""

    @model_validator(mode="after")
    def _pulse_range(self):
        if self.min_pulse_s > self.max_pulse_s:
            raise ValueError(f"min_pulse_s ({self.min_pulse_s}) must not exceed max_pulse_s ({self.max_pulse_s})")
        return self


class RequirementConfig(Section):
    """The stability requirement (the ``[requirement]`` settings table; MIL-F-9490D style defaults)."""

    gm_db_min: float = Field(6.0, ge=0.0)
    """Smallest upper gain margin that clears a test point, dB (≥ 0: a gain margin is how far the gain may rise)."""
    gm_lower_db_max: float = Field(-6.0, le=0.0)
    """Largest (least negative) lower gain margin that clears a test point, dB (≤ 0: how far the gain may fall)."""
    pm_deg_min: float = Field(45.0, ge=0.0, lt=180.0)
    """Smallest phase margin that clears a test point, deg (0 to 180)."""


class FusionConfig(Section):
    """How manoeuvres flown at the same flight condition are fused into one estimate with its interval.

    Two manoeuvres are at the same condition when their gear states are equal and their Mach
    and altitude lie within ``mach_tol`` and ``alt_tol_ft`` of the first manoeuvre of the group
    (the rule is in :func:`pipeline.fusion.fuse.group`).
    """

    enabled: bool = True
    """False: no fused estimates are made."""
    method: str = Field("IV", min_length=1)
    """The method whose estimates are fused (the ``method`` column, e.g. ``"IV"``); needs intervals."""
    source: Literal["flight", "replay"] = "flight"
    """Fuse the estimates from the logged data (``"flight"``) or from the replay (``"replay"``)."""
    mach_tol: float = Field(0.02, ge=0.0)
    """|ΔMach| to a group's first manoeuvre within which a manoeuvre is at the same condition, –."""
    alt_tol_ft: float = Field(1000.0, ge=0.0)
    """|Δaltitude| to a group's first manoeuvre within which a manoeuvre is at the same condition, ft."""
    min_manoeuvres: int = Field(2, ge=1)
    """Fewest usable manoeuvres a group needs to give a fused estimate."""


__all__ = ["FusionConfig", "SpectrumConfig", "ExclusionZone", "EstimatorConfig", "MethodConfig", "QualityConfig",
           "SegmentConfig", "RequirementConfig", "wrap180"]

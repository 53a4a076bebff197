"""The typed, versioned results of one flight: what ``results.json`` holds.

:func:`pipeline.run.run_flight` builds one :class:`FlightResults`; ``margins.csv``
(:mod:`pipeline.results.table`), ``results.json`` (:mod:`pipeline.results.io`), the
figures and the report are all derived from it.  Every field is documented
(the attribute docstrings become the JSON Schema's descriptions and
``docs/results.md``), with its unit in its name or its description.

Conventions
-----------
* A missing number (no crossing, a method that could not run) is ``null`` in JSON
  and ``None`` here, never NaN; the CSV prints it as ``NaN``.
* Floats are rounded to 10 decimals when the record is built, so that writing a
  record and reading it back gives an equal record, and the same inputs give
  byte-identical files.
* A frequency response is given as gain (dB) and phase (deg, unwrapped from the
  low-frequency end) on its own frequency grid (Hz).
* Sign conventions are DESIGN.md §2 / ``docs/conventions.md``: negative feedback,
  ``gm_db`` the upper gain margin (positive), ``gm_lower_db`` the lower one
  (negative), ``pm_deg = 180 + angle(beta)`` at the gain crossover.

Versioning: :data:`SCHEMA_VERSION` changes whenever a field is removed, renamed or
changes meaning; a reader refuses a file of another version
(:func:`pipeline.results.io.read_results`).  Fields the next versions of the
product fill are here already, optional: nominal closed-loop stability and the
per-margin qualification flags of every margin set, confidence intervals, further
methods (``method`` is a name, not a closed list), estimates fused across
segments, and the provenance of every input.
"""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..settings import Settings
from .quality import ExcitationRecord, IdealFitRecord, Quality, ScoreTermsRecord, SegmentInfo
from .types import (Bools, CrossingRecord, Floats, FreqResponse, IssueRecord, MarginInterval, MarginSet, NoiseSpectrum, Num,
                    Record, RobustSet, ZoneCheckRecord)

#: Version of the results schema written by this software.
SCHEMA_VERSION = 2


# --------------------------------------------------------------------------- estimates


class IdentifiedParameter(Record):
    """One parameter of Method IV's identified model against its design-table value (docs/conventions.md,
    Off the design table)."""

    name: str
    """The parameter (``K_q``, ``z_th2``, ``a``, ``b``, ``K_nz``, ``z_h2``, ``z_h3``; ``nz_sum``, ``nz_prod`` in the
    general form), units as in :class:`Fit`."""
    value: Num
    """Identified value."""
    table: Num
    """Design-table value at the segment's flight condition (the prior's centre)."""
    lo: Num
    """Lower end of its confidence interval (the margins' level; Student-t ends as theirs)."""
    hi: Num
    """Upper end of its confidence interval."""
    ratio: Num
    """``value / table`` (None for a zero table value)."""
    ratio_lo: Num
    """Lower end of the ratio's interval (``lo / table``, or ``hi / table`` for a negative table value)."""
    ratio_hi: Num
    """Upper end of the ratio's interval."""
    table_sd: Num
    """The table's declared scatter: the prior's 1-sigma (``prior_scatter`` x half the ``[bounds]`` box), same unit."""
    conflict_z: Num
    """Its prior-data conflict z (displacement from the table over its sd under the table's scatter); None where
    the data do not inform it."""
    released: bool
    """True when the conflict test released its prior (status ``off table``): the estimate follows the data."""


class PriorConflict(Record):
    """Method IV's prior-data conflict test of its first fit (docs/conventions.md, Off the design table)."""

    chi2: Num
    """The statistic over the parameters the data inform."""
    dof: int
    """Its degrees of freedom."""
    p: Num
    """Its tail probability (the prior is rejected below ``[methods.iv] prior_alpha``)."""
    released: list[str]
    """The parameters whose prior was released (empty: the data agree with the table)."""


class Fit(Record):
    """Method III's fit of the short-period parameters X (docs/conventions.md, Method III), or Method IV's."""

    x: dict[str, Num]
    """Fitted parameters (K_q (deg/s)/deg, z_th2 1/s, a 1/s, b 1/s², K_nz g/deg, z_h2 1/s, z_h3 1/s); Method IV
    with the general Nz numerator (status ``structure``): nz_sum 1/s and nz_prod 1/s² in place of z_h2, z_h3."""
    x0: dict[str, Num]
    """Design-table values at the segment's flight condition (Method III: the centre of the bounds; Method IV: the
    prior's centre)."""
    lower: Floats
    """Lower bounds, in the order of ``x``: Method III's XLB (the ``[bounds]`` box); Method IV's physical bounds
    (``[methods.iv] bound_factor``)."""
    upper: Floats
    """Upper bounds, in the order of ``x`` (XUB; Method IV's physical ones)."""
    cost: Num
    """J(X) at the optimum (docs/conventions.md, Method III)."""
    cost0: Num
    """J(x0)."""
    n_q: int
    """Bins used for q."""
    n_nz: int
    """Bins used for Nz."""
    on_bound: list[str]
    """Parameters within 0.1 % (of the bound width) of a bound."""
    nfev: int
    """Function evaluations of the least-squares fit."""
    beta_lower: FreqResponse
    """beta of the XLB model (dense grid)."""
    beta_upper: FreqResponse
    """beta of the XUB model (dense grid)."""
    H_q: FreqResponse
    """The fitted model's q/P2 on the dense grid, (deg/s)/deg."""
    H_nz: FreqResponse
    """The fitted model's Nz/P2 on the dense grid, g/deg."""
    identified: list[IdentifiedParameter] | None = None
    """Method IV: the identified model, each parameter with its interval and its ratio to the table."""
    conflict: PriorConflict | None = None
    """Method IV: the prior-data conflict test (None: no prior)."""
    noise: NoiseSpectrum | None = None
    """Method IV: the noise spectrum of (q, Nz) it measured from its final fit's residuals, on flight data and
    replay alike (None: Method III)."""


class Estimate(Record):
    """One method on one source of one segment: a row of ``margins.csv``."""

    source: Literal["flight", "replay"]
    """``flight``: the logged data; ``replay``: the recorded stick through the design model."""
    method: str = Field(pattern=r"^[A-Za-z0-9_-]+$")
    """``I``, ``II``, ``III`` (the paper's), or the name of a product estimator."""
    status: str
    """The status words (``ok`` or the issues most severe first, joined by ``; ``)."""
    issues: list[IssueRecord] = []
    """The same status as fixed words with details (empty: ``ok``)."""
    usable: bool
    """True when nothing worse than a qualifier (on bound, extrapolated) applies."""
    margins: MarginSet
    """The margins of beta."""
    beta: FreqResponse | None = None
    """The broken-loop response the margins come from (measured bins or the fitted model)."""
    fit: Fit | None = None
    """Method III's or IV's fit (None for the other methods or when it did not run)."""
    verdict: Literal["cleared", "not cleared", "inconclusive"] = "not cleared"
    """Against the requirement (``[requirement]`` and the exclusion zone): ``cleared``, ``not cleared``, or
    ``inconclusive`` when a margin's confidence interval straddles its requirement or a qualifier bars a
    clearance (``on bound``, ``unmodelled``, ``structure``: :mod:`pipeline.estimate.clearance.verdict`)."""
    verdict_reason: str = ""
    """Why, in words (e.g. ``lower gain margin -3.40 dB, the requirement is ≤ -6.00 dB``)."""


class ResponseCoherence(Record):
    """Coherence and random error of one measured response (Bendat & Piersol, *Random Data*, §9.2.3)."""

    response: Literal["G", "H_q", "H_nz"]
    """``G``: P1 -> P2 (Method I); ``H_q``: P2 -> q and ``H_nz``: P2 -> Nz (Method II)."""
    n_avg: int
    """Adjacent bins averaged (fewer near the band edges), bins."""
    coherence: Floats
    """Squared coherence gamma² at the spectra's bins, in [0, 1] (NaN where a signal is zero)."""
    gain_error_db: Floats
    """One-sigma random error of the gain, dB (20 log10(1 + eps), eps = sqrt(1 - gamma²) / (|gamma| sqrt(2 n_d)))."""
    phase_error_deg: Floats
    """One-sigma random error of the phase, deg."""


class SpectraRecord(Record):
    """Segment spectra over the band (finite Fourier transforms of the de-biased window)."""

    f_hz: Floats
    """Frequencies of the bins, Hz."""
    p1: Floats
    """|P1(f)|, deg·s."""
    p2: Floats
    """|P2(f)|, deg·s."""
    q: Floats
    """|q(f)|, (deg/s)·s."""
    nz: Floats
    """|Nz(f)|, g·s."""
    p2_db: Floats
    """P2 level, dB re its peak over the band."""
    q_bins: Bools
    """Bins above the q cut-off (used for q by Method III)."""
    nz_bins: Bools
    """Bins above the Nz cut-off (used for Nz by Method III)."""
    H_q: FreqResponse
    """Measured q/P2 (Method II), (deg/s)/deg."""
    H_nz: FreqResponse
    """Measured Nz/P2 (Method II), g/deg."""
    H_q_fit: FreqResponse | None = None
    """Method III's fitted q/P2 at the same bins."""
    H_nz_fit: FreqResponse | None = None
    """Method III's fitted Nz/P2 at the same bins."""
    coherence: list[ResponseCoherence] = []
    """Coherence and random errors of the measured responses G, H_q, H_nz (empty in older files)."""


class Signals(Record):
    """The signals of an analysis window (as logged: trim included; replay: deviations from trim)."""

    time_s: Floats | None = None
    """Log time, s (flight only)."""
    stick: Floats | None = None
    """Pitch stick, stick units (flight only)."""
    p1: Floats
    """P1, deg."""
    p2: Floats
    """P2, deg."""
    q: Floats
    """Pitch rate, deg/s."""
    nz: Floats
    """Normal acceleration at the sensor, g."""


class SourceData(Record):
    """What one source of a segment was estimated from."""

    source: Literal["flight", "replay"]
    """``flight`` or ``replay``."""
    window: Signals
    """The analysis window's signals."""
    spectra: SpectraRecord
    """Their spectra, the measured responses and the bins used."""


class LinearModel(Record):
    """The design-table model at the segment's flight condition (the paper's "linear" margins)."""

    params: dict[str, Num]
    """Short-period parameters interpolated at the mean Mach and altitude."""
    margins: MarginSet
    """Its exact sampled-data margins."""
    beta: FreqResponse | None = None
    """Its broken-loop response (dense grid)."""
    H_q: FreqResponse | None = None
    """Its q/P2, (deg/s)/deg."""
    H_nz: FreqResponse | None = None
    """Its Nz/P2, g/deg."""


class SegmentResult(Record):
    """Everything computed for one segment."""

    segment: SegmentInfo
    """The labelled segment."""
    failed: str | None = None
    """Why the segment failed as a whole, in words (None: it was analysed)."""
    linear: LinearModel
    """The design-table model at the segment's flight condition."""
    quality: Quality | None = None
    """Input quality of the flight data (None when the segment failed)."""
    sources: list[SourceData] = []
    """The windows and spectra of each source analysed."""
    estimates: list[Estimate]
    """Every method on every source: the rows of ``margins.csv``."""
    verdict: Literal["cleared", "not cleared", "inconclusive"] = "not cleared"
    """The test point's verdict: that of its headline method (IV) on flight data."""
    verdict_reason: str = ""
    """Why, in words."""

    def estimate(self, source: str, method: str) -> Estimate | None:
        """The estimate of ``method`` on ``source`` (None if absent)."""
        return next((e for e in self.estimates if e.source == source and e.method == method), None)

    def source_data(self, source: str) -> SourceData | None:
        """The window and spectra of ``source`` (None if absent)."""
        return next((s for s in self.sources if s.source == source), None)


class RankEntry(Record):
    """The segments of a flight ranked by input quality."""

    segment: str
    """Segment name."""
    score: Num
    """Quality score (lower is better)."""
    rank: int
    """1 = closest to the ideal 3-2-1-1."""


class FusedEstimate(Record):
    """An estimate fused from several segments at one flight condition (beyond the paper)."""

    segments: list[str]
    """The segments fused."""
    estimate: Estimate
    """The fused estimate."""


# --------------------------------------------------------------------------- the flight


class FileRef(Record):
    """An input file and its hash."""

    path: str
    """The file's name, without its directory (where it lay is no input: its SHA-256 identifies it)."""
    sha256: str
    """SHA-256 of the file's bytes, hex."""


class Provenance(Record):
    """What produced these results."""

    software: str = "stability-margins"
    """Software name."""
    version: str
    """Software version."""
    commit: str
    """Git commit the software was built from (``unknown`` when not recorded)."""
    input: FileRef
    """The flight log."""
    aircraft_file: FileRef
    """The aircraft definition used."""
    settings_file: FileRef | None = None
    """The settings file used (None: the built-in defaults)."""
    overrides_file: FileRef | None = None
    """The segment override file used (None: none)."""


class FlightVerdict(Record):
    """The flight's verdict over its test points (:func:`pipeline.estimate.clearance.verdict.flight_verdict`, the one
    rule of every level), stored so that the report, the console, the live page and the campaign only read it."""

    verdict: Literal["cleared", "not cleared", "inconclusive"]
    """``cleared`` when the flight has test points and every one is cleared; ``not cleared`` when it has none
    or one is not cleared; else ``inconclusive``."""
    reason: str
    """The verdict in a sentence, without its word, e.g. ``1 of 5 test points not cleared (F8_seg3)``."""
    counts: dict[str, int]
    """Test points per verdict word."""
    members: dict[str, str]
    """Each test point's verdict, by segment name, in time order."""

    @property
    def headline(self) -> str:
        """The verdict's word in capitals, then its reason: ``NOT CLEARED: 1 of 5 test points not cleared (…)``."""
        return f"{self.verdict.upper()}: {self.reason}"


class FlightResults(Record):
    """The results of one flight (``results.json``)."""

    schema_version: Literal[2] = SCHEMA_VERSION
    """Version of this schema; a reader refuses any other."""
    flight: int
    """Flight number."""
    aircraft: str
    """Aircraft name (``configs/aircraft/<name>.toml``)."""
    sample_rate_hz: float
    """Sample rate of the log, Hz."""
    provenance: Provenance
    """Software and input files, with hashes."""
    settings: Settings
    """Every run setting used, but where the override file lies: ``run.overrides_dir`` is null (``provenance.overrides_file`` names the file used)."""
    warnings: list[str] = []
    """Defects of the log outside the segments (NaN runs, gaps), in words."""
    segments: list[SegmentResult] = []
    """The segments, in time order."""
    ranking: list[RankEntry] = []
    """Input-quality ranking, best first."""
    verdict: FlightVerdict
    """The flight's verdict over its test points (``segments``' ``verdict``)."""
    fused: list[FusedEstimate] = []
    """The flight's manoeuvres at the same flight condition fused (``[fusion]``; :mod:`pipeline.fusion.flight`):
    one entry per condition flown by at least ``min_manoeuvres`` usable ones (empty: none repeats)."""


__all__ = ["SCHEMA_VERSION", "IdentifiedParameter", "PriorConflict", "Record", "FreqResponse", "CrossingRecord", "ZoneCheckRecord", "MarginInterval", "RobustSet", "MarginSet",
           "IssueRecord", "NoiseSpectrum", "Fit", "Estimate", "ResponseCoherence", "SpectraRecord", "Signals", "SourceData", "LinearModel", "SegmentInfo", "IdealFitRecord",
           "ExcitationRecord", "ScoreTermsRecord", "Quality", "SegmentResult", "RankEntry", "FusedEstimate", "FileRef",
           "Provenance", "FlightVerdict", "FlightResults", "Bools", "Floats", "Num"]

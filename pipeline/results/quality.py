"""Results records of a segment's labelling and input quality (docs/conventions.md, the paper's Appendix A)."""
from __future__ import annotations

from typing import Literal

from .types import Bools, Floats, Num, Record


class SegmentInfo(Record):
    """A labelled 3-2-1-1 and its analysis window (log time, s)."""

    name: str
    """``F<flight>_seg<n>``, in time order after the overrides."""
    start_s: Num
    """First departure of the stick from trim, s."""
    end_s: Num
    """Return to trim after the last pulse, s."""
    win_start_s: Num
    """Start of the analysis window, s."""
    win_end_s: Num
    """End of the analysis window, s."""
    pulse_s: Num
    """Estimated pulse unit T, s."""
    amplitude: Num
    """Mean pulse amplitude, stick units off trim."""
    mach: Num
    """Mean Mach number over the window."""
    alt_ft: Num
    """Mean pressure altitude over the window, ft."""
    gear_down: bool
    """Undercarriage down over most of the window."""
    origin: Literal["detected", "override"]
    """Found by the detector or given in the override file."""
    sign: int
    """Sign of the first pulse (+1 / -1)."""
    pulses: list[tuple[Num, Num]]
    """(start, end) of each of the four pulses, s (empty for an override)."""
    stick_trim: Num
    """Stick trim before the input, stick units."""
    flags: list[str]
    """Remarks in words (gear change, truncated window, P1 mismatch, override ...)."""
    problem: str | None = None
    """Why the segment cannot be analysed (None: it can)."""
    detected_name: str | None = None
    """The detector's name before overrides and renumbering."""
    residual: Num = None
    """Rms misfit of the plateaus-and-ramps model over the amplitude (detected segments)."""
    cut: str | None = None
    """The window cut short of ``[segments] pre_s`` / ``post_s`` by the start or end of the log, in words (None:
    not cut); every estimate then carries the note ``window cut`` and is never ``cleared``."""


class IdealFitRecord(Record):
    """The ideal 3-2-1-1 fitted to one signal, and the pilot's timing against it (Appendix A)."""

    pulse_s: Num
    """Fitted pulse unit T, s."""
    amplitude: Num
    """Fitted amplitude A (unit of the signal; sign of the first pulse)."""
    start_s: Num
    """Fitted start (first switch), log time, s."""
    offset: Num
    """Fitted trim level of the signal."""
    residual_rms: Num
    """Rms of (signal - offset - ideal) over the ideal's 7T span."""
    residual_pct: Num
    """residual_rms / |A|, %."""
    ideal_switch_s: Floats
    """The fitted ideal's five switching instants, s."""
    switch_s: Floats
    """The pilot's five switching instants, s (None where not found)."""
    switch_error_s: Floats
    """Pilot minus ideal switching instants, s."""
    pulse_duration_s: Floats
    """The pilot's four pulse durations, s."""
    pulse_duration_error_s: Floats
    """Pulse durations minus 3T, 2T, T, T, s."""
    pulse_duration_error_pct: Floats
    """The same in % of T."""


class ExcitationRecord(Record):
    """Levels at one frequency, dB relative to each signal's peak over the band."""

    f_hz: Num
    """Frequency, Hz."""
    stick_db: Num
    """Pilot stick, dB."""
    ideal_db: Num
    """The ideal fitted to the stick, dB."""
    p1_db: Num
    """P1, dB."""
    p2_db: Num
    """P2, dB."""


class ScoreTermsRecord(Record):
    """The three terms of the quality score (weighted and scaled; the score is their sum)."""

    fit: Num
    """(a) stick-fit residual."""
    spectrum: Num
    """(b) spectral distance stick vs ideal."""
    excitation: Num
    """(c) P2 shortfall at the phase crossover."""


class Quality(Record):
    """Spectral quality of a segment's input against the ideal 3-2-1-1 (docs/conventions.md, input quality)."""

    stick_fit: IdealFitRecord
    """Ideal fitted to the pilot stick."""
    p1_fit: IdealFitRecord
    """Ideal fitted to P1."""
    f_hz: Floats
    """Band frequencies of the spectra, Hz."""
    stick_mag: Floats
    """|X| of the de-biased stick, stick unit·s."""
    ideal_mag: Floats
    """|X| of the fitted ideal."""
    p1_mag: Floats
    """|X| of the de-biased P1, deg·s."""
    p2_mag: Floats
    """|X| of the de-biased P2, deg·s."""
    stick_db: Floats
    """Stick spectrum, dB re its band peak."""
    ideal_db: Floats
    """Ideal's spectrum, dB re its band peak."""
    p1_db: Floats
    """P1 spectrum, dB re its band peak."""
    p2_db: Floats
    """P2 spectrum, dB re its band peak."""
    bandwidth_hz: Num
    """Stick bandwidth (90 % of the energy below it), Hz."""
    p1_bandwidth_hz: Num
    """P1 bandwidth, Hz."""
    ideal_bandwidth_hz: Num
    """Bandwidth of the fitted ideal, Hz."""
    excitation_gc: ExcitationRecord
    """Levels at the gain crossover (the linear model's)."""
    excitation_pc: ExcitationRecord
    """Levels at the phase crossover (the linear model's)."""
    q_mask: Bools
    """Bins above the q cut-off: the bins Method III fits for q (flight data)."""
    nz_mask: Bools
    """Bins above the Nz cut-off: the bins Method III fits for Nz."""
    n_q_bins: int
    """Number of q bins."""
    n_nz_bins: int
    """Number of Nz bins."""
    spectral_distance_db: Num
    """Rms dB difference stick vs ideal over the band (floored), dB."""
    terms: ScoreTermsRecord
    """The terms of the score."""
    score: Num
    """Quality score, lower is closer to the ideal (0 for a perfect input)."""


__all__ = ["SegmentInfo", "IdealFitRecord", "ExcitationRecord", "ScoreTermsRecord", "Quality"]

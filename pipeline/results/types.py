"""Building blocks of the results model: numbers, arrays, responses, noise spectra, margins, status entries.

See :mod:`pipeline.results.schema` for the conventions (missing numbers are ``None``,
floats rounded to 10 decimals, phases unwrapped, the sign conventions).
"""
from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, WithJsonSchema

from ..estimate.status import Status

_DECIMALS = 10


def _num(v):
    if v is None:
        return None
    if isinstance(v, (bool, np.bool_)):
        raise ValueError("a number is expected, not a boolean")
    if isinstance(v, (int, float, np.integer, np.floating)):
        x = float(v)
        return round(x, _DECIMALS) if math.isfinite(x) else None
    return v


def _floats(v):
    if isinstance(v, np.ndarray) or isinstance(v, (list, tuple)) and v and not isinstance(v[0], (int, float,
                                                                                                 type(None))):
        a = np.round(np.asarray(v, dtype=float).ravel(), _DECIMALS)
        fin = np.isfinite(a)
        return a.tolist() if fin.all() else np.where(fin, a, None).tolist()
    if isinstance(v, (list, tuple)) and any(isinstance(x, float) and not math.isfinite(x) for x in v):
        return [x if x is None or math.isfinite(x) else None for x in v]
    return v


def _bools(v):
    return np.asarray(v, dtype=bool).tolist() if isinstance(v, np.ndarray) else v


_NUM_SCHEMA = {"anyOf": [{"type": "number"}, {"type": "null"}]}

#: A number, ``None`` (JSON ``null``) when missing; rounded to 10 decimals.
Num = Annotated[float | None, BeforeValidator(_num), WithJsonSchema(_NUM_SCHEMA)]
#: An array of numbers (``None`` where missing); rounded to 10 decimals.
Floats = Annotated[list[float | None], BeforeValidator(_floats),
                   WithJsonSchema({"type": "array", "items": _NUM_SCHEMA})]
#: An array of flags (e.g. the bins a fit used).
Bools = Annotated[list[bool], BeforeValidator(_bools)]


class Record(BaseModel):
    """Base of every results record: documented, frozen, no unknown fields."""

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)


# --------------------------------------------------------------------------- responses and margins


class FreqResponse(Record):
    """A complex frequency response: gain and unwrapped phase on a frequency grid."""

    f_hz: Floats
    """Frequencies, Hz."""
    gain_db: Floats
    """20 log10 |H|, dB (None where the response is zero or undefined)."""
    phase_deg: Floats
    """Phase, deg, unwrapped from the lowest frequency."""

    @classmethod
    def of(cls, f_hz, z) -> "FreqResponse":
        """From complex values ``z`` at ``f_hz``."""
        z = np.asarray(z, dtype=complex)
        with np.errstate(divide="ignore", invalid="ignore"):
            g = 20 * np.log10(np.abs(z))
        ph = np.degrees(np.angle(z))
        ok = np.isfinite(ph)
        if ok.any():
            ph[ok] = np.degrees(np.unwrap(np.radians(ph[ok])))
        return cls(f_hz=np.asarray(f_hz, dtype=float), gain_db=g, phase_deg=ph)


class NoiseSpectrum(Record):
    """The noise power spectral density of (q, Nz) per frequency bin of Method IV's band, measured from its final
    fit's residuals as its weights are (docs/conventions.md, Method IV's noise model): each bin's 2x2 noise
    covariance of the residuals' finite Fourier transforms ``e`` (the smoothed leave-one-out power and
    cross-spectrum), divided by the analysis window's length ``T = n dt``.  Two-sided: a white noise of variance
    ``sigma^2`` sampled at ``fs`` has the density ``sigma^2 / fs`` (the one-sided density is twice the value)."""

    f_hz: Floats
    """Frequencies of the bins (every bin of the band), Hz."""
    s_qq: Floats
    """Pitch rate's noise density ``E|e_q|^2 / T``, (deg/s)²/Hz."""
    s_nn: Floats
    """Normal acceleration's noise density ``E|e_nz|^2 / T``, g²/Hz."""
    s_qn_re: Floats
    """Real part of the cross-spectral density ``E[e_q conj(e_nz)] / T``, (deg/s)·g/Hz: the smoothed estimate
    times ``[methods.iv] channel_correlation``, as the weights use it."""
    s_qn_im: Floats
    """Imaginary part of the cross-spectral density, (deg/s)·g/Hz (positive: the common noise reaches q first)."""


class CrossingRecord(Record):
    """One crossing of the broken-loop response beta."""

    kind: Literal["gain", "phase"]
    """``gain``: |beta| = 1; ``phase``: angle beta = -180 deg (mod 360)."""
    f_hz: Num
    """Frequency of the crossing, Hz."""
    gain_db: Num
    """Loop gain there, dB."""
    phase_deg: Num
    """Unwrapped loop phase there, deg."""


class ZoneCheckRecord(Record):
    """The Nichols exclusion-zone check of one loop response."""

    passed: bool
    """True when beta stays outside the zone over the checked band."""
    min_metric: Num
    """Closest normalised approach to the zone (< 1: inside)."""
    f_hz: Num
    """Frequency of the closest approach, Hz."""
    gain_db: Num
    """Loop gain at the closest approach, dB."""
    phase_deg: Num
    """Loop phase at the closest approach, wrapped to (-360, 0], deg."""


class MarginInterval(Record):
    """Confidence interval of each margin (filled by the estimators that give one)."""

    level: float = Field(gt=0.0, lt=1.0)
    """Confidence level, e.g. 0.95."""
    method: str
    """How the interval was obtained, in words."""
    gm_db_lo: Num = None
    """Lower end of the upper gain margin's interval, dB."""
    gm_db_hi: Num = None
    """Upper end of the upper gain margin's interval, dB."""
    gm_lower_db_lo: Num = None
    """Lower end of the lower gain margin's interval, dB."""
    gm_lower_db_hi: Num = None
    """Upper end of the lower gain margin's interval, dB."""
    pm_deg_lo: Num = None
    """Lower end of the phase margin's interval, deg."""
    pm_deg_hi: Num = None
    """Upper end of the phase margin's interval, deg."""
    gm_db_prior_sd: Num = None
    """Standard deviation of the upper gain margin under the estimator's prior alone (the design table and its
    declared scatter), dB; None for an estimator without a prior.  Fusion counts the prior once with it."""
    gm_lower_db_prior_sd: Num = None
    """Standard deviation of the lower gain margin under the prior alone, dB."""
    pm_deg_prior_sd: Num = None
    """Standard deviation of the phase margin under the prior alone, deg."""


class RobustSet(Record):
    """Modern margins beside the classical ones, of a model's exact loop (:mod:`pipeline.estimate.margins.robust`)."""

    disk_alpha: Num = None
    """Symmetric disk margin alpha = 1 / max |S - 1/2| (Seiler, Packard & Gahinet 2020), no unit."""
    disk_gm_db: Num = None
    """Disk-based gain margin, dB (the gain may rise this far and fall as far, with phase variation at once)."""
    disk_pm_deg: Num = None
    """Disk-based phase margin 2 atan(alpha/2), deg."""
    disk_f_hz: Num = None
    """Frequency of the disk margin's worst case, Hz."""
    delay_margin_ms: Num = None
    """Smallest added time delay that destabilises the loop (min over gain crossovers of PM / omega), ms."""
    delay_f_hz: Num = None
    """Gain crossover that sets the delay margin, Hz."""
    status: str = "ok"
    """Why a modern margin is missing, in words (``ok``: none missing)."""


class MarginSet(Record):
    """Stability margins of one broken loop (docs/conventions.md); ``None`` where a margin does not exist."""

    gm_db: Num
    """Upper gain margin, dB (positive: how far the loop gain may rise)."""
    wpc_hz: Num
    """Phase crossover of ``gm_db``, Hz."""
    gm_lower_db: Num
    """Lower gain margin, dB (negative: how far the loop gain may fall)."""
    wpc_lower_hz: Num
    """Phase crossover of ``gm_lower_db``, Hz."""
    pm_deg: Num
    """Phase margin, deg (smallest over the gain crossovers)."""
    wgc_hz: Num
    """Gain crossover of ``pm_deg``, Hz."""
    crossings: list[CrossingRecord] = []
    """Every crossing found, in frequency order."""
    zone: ZoneCheckRecord | None = None
    """The Nichols exclusion-zone check (None: no loop response to check)."""
    closed_loop_stable: bool | None = None
    """Whether the nominal closed loop is stable (None: not determined)."""
    gm_flag: str = ""
    """Qualification of ``gm_db`` in words (e.g. ``extrapolated: …``); empty when clean."""
    gm_lower_flag: str = ""
    """Qualification of ``gm_lower_db``; empty when clean."""
    pm_flag: str = ""
    """Qualification of ``pm_deg``; empty when clean."""
    interval: MarginInterval | None = None
    """Confidence intervals of the margins (None: the method gives none)."""
    robust: RobustSet | None = None
    """Disk and delay margins of a model's loop (None: a measured response, Methods I and II)."""

    @property
    def n_gain_crossings(self) -> int:
        return sum(c.kind == "gain" for c in self.crossings)

    @property
    def n_phase_crossings(self) -> int:
        return sum(c.kind == "phase" for c in self.crossings)


class IssueRecord(Record):
    """One entry of a status: a fixed word and its details (:mod:`pipeline.estimate.status`)."""

    code: Status
    """The fixed status word."""
    detail: str = ""
    """Details in words."""


__all__ = ["Num", "Floats", "Bools", "Record", "FreqResponse", "NoiseSpectrum", "CrossingRecord", "ZoneCheckRecord",
           "MarginInterval", "RobustSet", "MarginSet", "IssueRecord"]

"""The ``[data]`` settings table: :class:`PlausibilityConfig`, the thresholds of the flight-data checks.

Defined here, apart from the checks themselves (:mod:`pipeline.io.plausibility`, which
re-exports it and imports numpy and the array helpers), so that :mod:`pipeline.settings`
can be imported without numpy or pandas.  This module imports pydantic and the settings
base only (``tests/test_imports.py`` keeps it so).
"""
from __future__ import annotations

from pydantic import Field, model_validator

from .toml import Section


class PlausibilityConfig(Section):
    """Plausibility thresholds of the flight data (the ``[data]`` settings table).

    The limits are physical: far beyond any real value of the channel, so that they only catch
    corrupted samples, wrong units or a wrong channel map, never a hard manoeuvre.
    """

    p1_max_deg: float = Field(60.0, gt=0.0)
    """|P1| limit, deg of elevon command: twice a delta-wing fighter's elevon travel (about ±30 deg), so that a command
    driven into the travel stops is still accepted and only corrupted values (or P1 logged in another unit) are
    refused."""
    p2_max_deg: float = Field(60.0, gt=0.0)
    """|P2| limit, deg: as for P1; P2 is the actuator command, which cannot exceed the elevon's travel by much."""
    q_max_dps: float = Field(300.0, gt=0.0)
    """|q| limit, deg/s: the range of a flight-control rate gyro (±300 deg/s); the pitch rate at a 3-2-1-1 test point
    is a few tens of deg/s."""
    nz_max_g: float = Field(15.0, gt=0.0)
    """|Nz| limit, g: the range of a flight-control accelerometer (±15 g), above any fighter's structural limit
    (+9 / -3 g)."""
    mach_min: float = 0.0
    """Lowest Mach number: a Mach number is never negative."""
    mach_max: float = Field(3.0, gt=0.0)
    """Highest Mach number: above any fly-by-wire fighter's flight envelope (about Mach 2.5)."""
    alt_min_ft: float = -2000.0
    """Lowest pressure altitude, ft: below the lowest airfield (Dead Sea, -1300 ft) with a margin for a high QNH."""
    alt_max_ft: float = Field(80000.0, gt=0.0)
    """Highest pressure altitude, ft: above any fighter's ceiling (about 65000 ft)."""
    stick_max: float | None = Field(1.0e6, gt=0.0)
    """|stick| limit, stick units: the stick's unit is the logger's (deg, mm, N, ADC counts up to 65535), so only a
    value no unit gives is refused; such a value would otherwise hide every 3-2-1-1 of the flight from the
    detection."""
    merge_s: float = Field(1.0, ge=0.0)
    """Samples beyond a limit closer than this (s) are one bad span (a corrupted block gives one message, not
    hundreds)."""
    frozen_min_s: float = Field(0.25, gt=0.0)
    """Frozen sensor: a channel (P1, P2, q, Nz) holding exactly one value for this long (s) during the pilot's
    input is frozen.  While the input is in progress the aircraft's responses (q, Nz, and P2, which feeds them
    back) change by tens of deg/s (or g, deg) per second, with sensor noise and turbulence on top: even at a peak
    a real sensor repeats its value for a sample or two, never for a quarter of a second (20 samples at 80 Hz,
    half the shortest pulse of a 3-2-1-1).  P1 (the stick through its filter) counts only while the stick is off
    trim: a stick deadband holds it at trim."""
    frozen_min_samples: int = Field(10, ge=2)
    """... and for at least this many samples (at a low logging rate, two or three equal samples can be chance)."""
    frozen_stick_frac: float = Field(0.2, gt=0.0, le=1.0)
    """The stick is off trim where it is off its window median (the trim) by more than this fraction of its
    largest excursion; the pilot's input lasts from the first to the last such sample.  Outside the input a
    constant channel is not a fault."""
    q_p2_min_ratio: float = Field(0.0, ge=0.0)
    """Pitch-rate units, an absolute floor: the rms of q over the rms of P2 in the window, (deg/s)/deg, must be at
    least this; 0 (the default): none, the floor is the aircraft's own (``q_model_min_frac``).  A fixed floor refuses
    the healthy flights of an airframe whose pitch-rate gain is small (0.6-0.9 (deg/s)/deg was seen on a JSBSim
    airframe with a law of its own; 4-7 in the default campaign)."""
    q_model_min_frac: float = Field(0.2, gt=0.0, le=1.0)
    """Pitch-rate units, from the aircraft file: the window's q/P2 rms ratio must be at least this fraction of the
    design model's, the table's P2 -> q response at the segment's condition applied to the window's own P2
    spectrum.  q logged in rad/s is 1/57.3 = 0.017 of it and a dead q about 0; an airframe whose pitch-rate gain
    is off its table by a factor of up to 5 still passes."""
    sign_min_corr: float = Field(-0.2, ge=-1.0, le=1.0)
    """Signs: the correlation of q and of Nz with the design model's response to the window's P2 (above twice the
    design airframe's short-period frequency, where the sign is the control power's, not the static stability's:
    :func:`pipeline.estimate.clearance.qualifiers.sign_band_min_hz`), and of P1 with the stick through the aircraft's stick
    filter, must be at least this (-1 to 1): the response has the model's sign.  Measured on the default campaign:
    q 1.00, Nz 0.86-0.97, P1 1.00; the same channels reversed: the negatives.  A correlation near zero says
    nothing about the sign: the JSBSim F-15 (its elevon barely moves Nz directly; flown 42 in aft of its table's
    CG) read Nz -0.14 to +0.1 in turbulence over the whole band, and was refused as reversed in 50 of its 270
    benchmark flights at a threshold of 0; hence -0.2 and the band."""
    nz_trim_min_g: float = 0.5
    """Nz trim: the window mean of nz_g (total, 1 g trim included) must be at least this, g; a level test point is
    flown at 1 g, so a mean far from it is Nz logged without its trim, in m/s², or the wrong channel."""
    nz_trim_max_g: float = 1.5
    """... and at most this, g."""

    @model_validator(mode="after")
    def _ranges(self):
        for lo, hi in (("mach_min", "mach_max"), ("alt_min_ft", "alt_max_ft"), ("nz_trim_min_g", "nz_trim_max_g")):
            if getattr(self, lo) >= getattr(self, hi):
                raise ValueError(f"{lo} ({getattr(self, lo)}) must be less than {hi} ({getattr(self, hi)})")
        return self

    def limits(self) -> dict[str, tuple[float, float]]:
        """``{channel: (lowest, highest)}`` of the whole-log limit check."""
        out = {"p1_deg": (-self.p1_max_deg, self.p1_max_deg), "p2_deg": (-self.p2_max_deg, self.p2_max_deg),
               "q_dps": (-self.q_max_dps, self.q_max_dps), "nz_g": (-self.nz_max_g, self.nz_max_g),
               "mach": (self.mach_min, self.mach_max), "alt_ft": (self.alt_min_ft, self.alt_max_ft)}
        if self.stick_max is not None:
            out = {"stick_pitch": (-self.stick_max, self.stick_max), **out}
        return out


__all__ = ["PlausibilityConfig"]

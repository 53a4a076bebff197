"""The simulator's settings: :class:`SimConfig` and its ``[simulator]`` TOML table."""
from __future__ import annotations

from dataclasses import dataclass, fields

from ..errors import CampaignConfigError

__all__ = ["SimConfig", "sim_config_from"]


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings.  The defaults are a realistic light-turbulence test flight.

    Every field carries its unit in its name.
    """

    #: pitch-rate sensor noise, deg/s rms (white at the FCS rate)
    q_noise_dps: float = 0.08
    #: normal-acceleration sensor noise, g rms (white; Nz is relatively the noisier channel)
    nz_noise_g: float = 0.015
    #: vertical Dryden gust intensity, m/s rms (0.5 m/s: light turbulence)
    turbulence_sigma_mps: float = 0.5
    #: Dryden vertical scale length L_w, m (MIL-F-8785C, 1750 ft above 2000 ft)
    turbulence_length_m: float = 533.0
    #: 1-sigma error of each physical derivative of the "flight" aircraft vs the design table, %
    mismatch_pct: float = 3.0
    #: with offset_max_pct > 0: instead of ``mismatch_pct``, each of the seven short-period parameters
    #: of the "flight" aircraft is off its table value by a uniform draw in [offset_min_pct,
    #: offset_max_pct] %, of random sign, inside Method III's bounds (a far-from-table airframe)
    offset_min_pct: float = 0.0
    #: upper end of the far-from-table offset, % (0: off, the default)
    offset_max_pct: float = 0.0
    #: the offset range of the denominator's ``a`` and ``b`` instead, % (negative: the same range as the others);
    #: an airframe off its table in its gains and zeros, whose short-period mode is near the table's
    offset_denominator_min_pct: float = -1.0
    #: upper end of that range, % (negative: the same as ``offset_max_pct``)
    offset_denominator_max_pct: float = -1.0
    #: keep a far-from-table airframe inside Method III's bounds (the paper's ±20 % box); false: beyond it too
    offset_within_bounds: bool = True
    #: sub-steps per FCS frame for the continuous part and the gust hold
    substeps: int = 8
    #: pilot timing error, 1-sigma fraction of each pulse's nominal duration
    pilot_timing_error_frac: float = 0.06
    #: pilot amplitude error, 1-sigma fraction of the nominal amplitude, per pulse
    pilot_amplitude_error_frac: float = 0.10
    #: finite stick rate, stick units per second (0 -> A takes A / rate s)
    stick_rate_per_s: float = 8.0
    #: mean pulse unit T of the 3-2-1-1, s (drawn uniformly in mean +- pulse_spread_s)
    pulse_mean_s: float = 1.0
    #: half-width of the uniform spread of T about its mean, s
    pulse_spread_s: float = 0.1
    #: nominal 3-2-1-1 amplitude, stick units (the stick filter maps stick units to P1 deg)
    stick_amplitude: float = 1.0
    #: rms of the small stick corrections between manoeuvres, stick units
    correction_rms: float = 0.06
    #: bandwidth of the corrections (2nd-order low-pass corner), Hz
    correction_bandwidth_hz: float = 0.4
    #: rms of the tiny stick motion during "quiet" trim, stick units (0: exactly still)
    quiet_stick_rms: float = 0.004
    #: multiplies the whole feedback C_q q + C_nz Nz (1.0: the aircraft as designed)
    loop_gain: float = 1.0
    #: elevon rate limit, deg/s (None: no limit)
    actuator_rate_limit_dps: float | None = None
    #: elevon position limit, +- deg about trim (None: no limit)
    actuator_position_limit_deg: float | None = None
    #: Mach measurement noise in the log, rms
    mach_noise: float = 0.0004
    #: altitude measurement noise in the log, ft rms
    alt_noise_ft: float = 4.0


def sim_config_from(table: dict, *, where: str = "campaign") -> SimConfig:
    """A :class:`SimConfig` from a ``[simulator]`` TOML table; unknown keys are named.

    Parameters
    ----------
    table : dict
        The ``[simulator]`` table: any :class:`SimConfig` field, numbers only
        (``substeps`` is made an integer, everything else a float) except the booleans
        (``offset_within_bounds``: true or false).
    where : str
        Names the source in error messages (e.g. the campaign file).

    Returns
    -------
    SimConfig
        The defaults updated by ``table``.

    Raises
    ------
    CampaignConfigError
        For an unknown key (the known ones are listed) or a value that is not a number.
    """
    known = {f.name: f for f in fields(SimConfig)}
    bad = sorted(set(table) - set(known))
    if bad:
        raise CampaignConfigError(f"{where}: unknown key(s) in [simulator]: {', '.join(bad)} "
                         f"(known: {', '.join(sorted(known))})")
    out = {}
    for k, v in table.items():
        if known[k].type in (bool, "bool"):
            if not isinstance(v, bool):
                raise CampaignConfigError(f"{where}: [simulator].{k} must be true or false, got {v!r}")
            out[k] = v
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise CampaignConfigError(f"{where}: [simulator].{k} must be a number, got {v!r}")
        out[k] = int(v) if k == "substeps" else float(v)
    return SimConfig(**out)

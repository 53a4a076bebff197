"""The campaign's noise model, stored: ``OUT/noise.json``, Method IV's flight-data noise spectrum of every test point.

A test planner reads it: for each test point of the campaign, the noise power spectral density of (q, Nz) that
Method IV measured from its final fit's residuals on the flight data (``fit.noise`` of the point's flight ``IV``
estimate in its flight's ``results.json``, :class:`~pipeline.results.types.NoiseSpectrum`: two-sided densities,
docs/conventions.md, Method IV's noise model), with the point's flight condition::

    [
    {"flight": 6, "segment": "F6_seg1", "mach": 0.6, "alt_ft": 10000.0, "gear_down": false, "f_hz": [0.1, …], "s_qq": […], "s_nn": […], "s_qn_re": […], "s_qn_im": […]},
    {"flight": 6, "segment": "F6_seg2", …}
    ]

A JSON list of :class:`NoisePoint`, one object a line, keys in this order; flights in ascending number, each
flight's test points in time order (its ``results.json``'s order); a test point without a Method IV
flight-data noise spectrum (a failed segment) is left out, and so is every flight without current results
(failed in this run).  Numbers as ``results.json`` stores them (rounded to 10 decimals, ``null`` where
missing); UTF-8, one trailing newline: the same campaign gives the same bytes.
"""
from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from pydantic import ValidationError

from ..errors import ResultsFileError
from .types import Floats, NoiseSpectrum, Num, Record

#: the file name of the campaign's noise model, in the campaign's output directory
NOISE_JSON = "noise.json"


class NoisePoint(Record):
    """One test point's noise spectrum in ``noise.json``: where it was flown, and what Method IV measured there."""

    flight: int
    """Flight number."""
    segment: str
    """The test point's segment name (``F<flight>_seg<n>``)."""
    mach: Num
    """Mean Mach number over the analysis window."""
    alt_ft: Num
    """Mean pressure altitude over the analysis window, ft."""
    gear_down: bool
    """Undercarriage down (the gear-down control law)."""
    f_hz: Floats
    """Frequencies of the bins of Method IV's band, Hz."""
    s_qq: Floats
    """Pitch rate's noise density, two-sided, (deg/s)²/Hz (as ``results.json``'s ``NoiseSpectrum``)."""
    s_nn: Floats
    """Normal acceleration's noise density, two-sided, g²/Hz."""
    s_qn_re: Floats
    """Real part of the cross-spectral density ``E[e_q conj(e_nz)] / T``, (deg/s)·g/Hz."""
    s_qn_im: Floats
    """Imaginary part of the cross-spectral density, (deg/s)·g/Hz."""

    @property
    def spectrum(self) -> NoiseSpectrum:
        """The spectrum alone, as ``results.json`` holds it."""
        return NoiseSpectrum(f_hz=self.f_hz, s_qq=self.s_qq, s_nn=self.s_nn, s_qn_re=self.s_qn_re,
                             s_qn_im=self.s_qn_im)


def flight_noise_points(flight: int, results: dict) -> list[NoisePoint]:
    """The noise points of one flight's ``results.json`` read as plain JSON (any schema version that has
    ``fit.noise``): its segments' flight-data Method IV noise, in the file's order; segments without it are
    skipped.

    Raises
    ------
    KeyError, TypeError, AttributeError, pydantic.ValidationError
        When ``results`` is not a results file's structure or a spectrum is malformed.
    """
    points = []
    for s in results.get("segments") or []:
        seg = s["segment"]
        e = next((e for e in s.get("estimates") or [] if e.get("source") == "flight" and e.get("method") == "IV"),
                 None)
        noise = ((e or {}).get("fit") or {}).get("noise")
        if noise is not None:
            points.append(NoisePoint(flight=flight, segment=seg["name"], mach=seg["mach"], alt_ft=seg["alt_ft"],
                                     gear_down=seg["gear_down"], **noise))
    return points


def noise_points(out: Path, flights: Iterable[int]) -> list[NoisePoint]:
    """Every test point's noise of ``flights`` (ascending), read from ``OUT/flight_<NNN>/results.json``; a flight
    whose file is missing or unreadable has none.  Read as plain JSON, as the campaign's verdict is
    (:func:`pipeline.results.campaign.stored_flight_verdict`)."""
    points = []
    for n in sorted(flights):
        path = Path(out) / f"flight_{n:03d}" / "results.json"
        try:
            points += flight_noise_points(n, json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            continue  # no current results (pydantic's ValidationError is a ValueError)
    return points


def noise_json(points: Iterable[NoisePoint]) -> bytes:
    """The bytes of ``noise.json`` (the module's notes)."""
    lines = [json.dumps(p.model_dump(mode="json"), ensure_ascii=False) for p in points]
    return ("[\n" + ",\n".join(lines) + ("\n" if lines else "") + "]\n").encode("utf-8")


def read_noise_json(out: Path) -> list[NoisePoint]:
    """The campaign's stored noise model, ``OUT/noise.json``.

    Raises
    ------
    ResultsFileError
        If the file cannot be read or is not a noise file.
    """
    path = Path(out) / NOISE_JSON
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ResultsFileError(f"{path}: the campaign's noise model cannot be read ({exc.strerror or exc}): run "
                               "'margins campaign' on this directory", file=path) from None
    except ValueError as exc:
        raise ResultsFileError(f"{path}: not a noise file ({exc})", file=path) from None
    if not isinstance(raw, list):
        raise ResultsFileError(f"{path}: not a noise file (a JSON list is expected)", file=path)
    points = []
    for i, d in enumerate(raw):
        try:
            points.append(NoisePoint.model_validate(d))
        except ValidationError as exc:
            first = exc.errors()[0]
            loc = ".".join([str(i)] + [str(x) for x in first["loc"]])
            raise ResultsFileError(f"{path}: not a noise file: '{loc}': {first['msg']}", file=path, key=loc) from None
    return points


__all__ = ["NOISE_JSON", "NoisePoint", "flight_noise_points", "noise_points", "noise_json", "read_noise_json"]

"""Generated campaigns: N flights of 3-8 test points inside the envelope of a base campaign.

:func:`plan_campaign` draws a campaign (the same ``dict`` as
:func:`pipeline.sim.campaign.load_campaign` returns: ``aircraft``, ``segment``,
``simulator``) from a seed.  The test points stay where the design aircraft is
validated: per undercarriage configuration, inside the convex hull of the base
campaign's own test points (:func:`envelope_regions`; the default base is the
packaged ``configs/campaign/default.toml``, the paper's Table 1).  Durations are
drawn between the base's shortest and longest analysis window, the gear down with
the base's share of gear-down points, and the ``[simulator]`` table is the base's.

Flight ``f``'s plan depends only on ``(seed, f)`` and the segment-count range, not
on the number of flights: ``--n-flights 40`` starts with the flights of
``--n-flights 4``.  :func:`campaign_toml` writes a plan as a campaign file, so that
``margins simulate --campaign FILE --seed S`` writes the same logs again.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import CampaignConfigError
from ..io.atomic import atomic_write

__all__ = ["Region", "envelope_regions", "plan_campaign", "plan_header", "campaign_toml", "write_campaign_file",
           "parse_count_range", "SEGMENTS_PER_FLIGHT", "MAX_FLIGHT"]

#: Segments per flight of a generated campaign (inclusive range).
SEGMENTS_PER_FLIGHT: tuple[int, int] = (3, 8)
#: The largest flight number a log name ``flight_<NNN>`` holds.
MAX_FLIGHT = 999
_PLAN_KEY = 0x706C616E  # "plan": the planner's stream, apart from the simulator's (seed, flight)
_EPS = 1e-9


def _hull(pts: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """The convex hull, counter-clockwise, collinear points dropped (Andrew's monotone chain)."""
    p = sorted(set(pts))
    if len(p) < 3:
        return tuple(p)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    upper: list = []
    for seq, chain in ((p, lower), (reversed(p), upper)):
        for q in seq:
            while len(chain) >= 2 and cross(chain[-2], chain[-1], q) <= 0:
                chain.pop()
            chain.append(q)
    return tuple(lower[:-1] + upper[:-1])


@dataclass(frozen=True)
class Region:
    """The test-point region of one configuration: a convex polygon in (Mach, altitude ft).

    With fewer than three non-collinear base points the region is their bounding box.
    """

    gear_down: bool
    vertices: tuple[tuple[float, float], ...]  #: hull vertices (mach, alt_ft), counter-clockwise
    mach: tuple[float, float]  #: bounding box, Mach
    alt_ft: tuple[float, float]  #: bounding box, ft

    def _unit(self, mach: float, alt: float) -> tuple[float, float]:
        dm, dh = self.mach[1] - self.mach[0], self.alt_ft[1] - self.alt_ft[0]
        return ((mach - self.mach[0]) / dm if dm else 0.0, (alt - self.alt_ft[0]) / dh if dh else 0.0)

    def contains(self, mach: float, alt_ft: float) -> bool:
        """Whether (``mach``, ``alt_ft``) is inside the region (its edge included)."""
        if not (self.mach[0] - _EPS <= mach <= self.mach[1] + _EPS
                and self.alt_ft[0] - _EPS <= alt_ft <= self.alt_ft[1] + _EPS):
            return False
        if len(self.vertices) < 3:
            return True
        x, y = self._unit(mach, alt_ft)
        v = [self._unit(*q) for q in self.vertices]
        for (ax, ay), (bx, by) in zip(v, v[1:] + v[:1]):
            if (bx - ax) * (y - ay) - (by - ay) * (x - ax) < -_EPS:
                return False
        return True

    def sample(self, rng: np.random.Generator) -> tuple[float, float]:
        """A point drawn uniformly in the region: Mach to 3 decimals, altitude to 100 ft."""
        for _ in range(10_000):
            m = round(float(rng.uniform(*self.mach)), 3)
            h = round(float(rng.uniform(*self.alt_ft)), -2)
            if self.contains(m, h):
                return m, h
        return self.vertices[0]  # not reached for any region of positive area

    def describe(self) -> str:
        cfg = "gear down" if self.gear_down else "gear up"
        return (f"{cfg}: Mach {self.mach[0]:.3f}-{self.mach[1]:.3f} x {self.alt_ft[0]:.0f}-{self.alt_ft[1]:.0f} ft, "
                f"hull of {len(self.vertices)} points")


def envelope_regions(segments: list[dict]) -> dict[bool, Region]:
    """Per configuration (key: ``gear_down``) the region of the segments' test points.

    A configuration without any test point in ``segments`` has no region.
    """
    out: dict[bool, Region] = {}
    for gd in (False, True):
        pts = [(float(s["mach"]), float(s["alt_ft"])) for s in segments if bool(s["gear_down"]) == gd]
        if not pts:
            continue
        ms, hs = [p[0] for p in pts], [p[1] for p in pts]
        out[gd] = Region(gd, _hull(pts), (min(ms), max(ms)), (min(hs), max(hs)))
    return out


def parse_count_range(text: str) -> tuple[int, int]:
    """``"79"`` -> (79, 79), ``"3:8"`` -> (3, 8); ``ValueError`` unless 1 <= min <= max."""
    parts = str(text).split(":")
    if len(parts) > 2:
        raise ValueError(f"expected N or MIN:MAX, got {text!r}")
    try:
        lo, hi = int(parts[0]), int(parts[-1])
    except ValueError:
        raise ValueError(f"expected N or MIN:MAX (whole numbers), got {text!r}") from None
    if not 1 <= lo <= hi:
        raise ValueError(f"expected 1 <= MIN <= MAX, got {text!r}")
    return lo, hi


def _base_campaign(base) -> dict:
    from .campaign import load_campaign

    return base if isinstance(base, dict) else load_campaign(base)


def _flight_segments(flight: int, rng: np.random.Generator, n: int, regions: dict[bool, Region],
                     p_down: float, durations: tuple[float, float]) -> list[dict]:
    segs = []
    for k in range(1, n + 1):
        gd = bool(rng.random() < p_down) if len(regions) == 2 else next(iter(regions))
        mach, alt = regions[gd].sample(rng)
        dur = round(float(rng.uniform(*durations)), 1)
        segs.append({"name": f"F{flight}_seg{k}", "flight": flight, "duration_s": dur, "gear_down": gd,
                     "mach": mach, "alt_ft": alt})
    return segs


def plan_campaign(n_flights: int, *, seed: int = 0, segments_per_flight: tuple[int, int] = SEGMENTS_PER_FLIGHT,
                  base: dict | str | Path | None = None, first_flight: int = 1) -> dict:
    """A generated campaign of ``n_flights`` flights, numbered ``first_flight``, ``first_flight + 1``, ...

    Parameters
    ----------
    n_flights : int
        Number of flights (>= 1; the last flight number at most 999).
    seed : int
        Flight ``f``'s segment count, configurations, points and durations come from ``(seed, f)`` alone.
    segments_per_flight : (int, int)
        Inclusive range of the segment count per flight, drawn uniformly (``(79, 79)``: 79 each).
    base : dict, str or Path, optional
        The campaign whose test points bound the region, whose durations bound the
        windows and whose ``aircraft`` and ``[simulator]`` table are kept (a dict as
        :func:`~pipeline.sim.campaign.load_campaign` returns, or a file; default: the
        packaged default campaign).
    first_flight : int
        The first flight number.

    Returns
    -------
    dict
        ``{"aircraft", "segment": [...], "simulator": {...}}`` for
        :func:`~pipeline.sim.campaign.write_campaign` (``campaign=``) or :func:`campaign_toml`.

    Raises
    ------
    CampaignConfigError
        For a flight count, numbering or segment range that cannot be used.
    """
    lo, hi = (int(v) for v in segments_per_flight)
    last = int(first_flight) + int(n_flights) - 1
    if n_flights < 1 or first_flight < 1 or last > MAX_FLIGHT:
        raise CampaignConfigError(f"flights {first_flight}..{last}: need 1 <= flight number <= {MAX_FLIGHT}")
    if not 1 <= lo <= hi:
        raise CampaignConfigError(f"segments per flight {lo}:{hi}: need 1 <= min <= max")
    camp = _base_campaign(base)
    segs = camp["segment"]
    regions = envelope_regions(segs)
    p_down = sum(bool(s["gear_down"]) for s in segs) / len(segs)
    durations = (min(float(s["duration_s"]) for s in segs), max(float(s["duration_s"]) for s in segs))
    out = []
    for f in range(int(first_flight), last + 1):
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), f, _PLAN_KEY]))
        n = int(rng.integers(lo, hi + 1))
        out.extend(_flight_segments(f, rng, n, regions, p_down, durations))
    return {"aircraft": camp.get("aircraft", "lca-like"), "segment": out, "simulator": dict(camp.get("simulator", {}))}


def plan_header(n_flights: int, *, seed: int, segments_per_flight: tuple[int, int], base_name: str,
                regions: dict[bool, Region]) -> str:
    """The comment that heads a generated campaign file: how it was made and how to simulate it."""
    lo, hi = segments_per_flight
    lines = [f"A generated campaign: margins simulate --n-flights {n_flights} --seed {seed} "
             f"--segments-per-flight {lo}:{hi}",
             f"Test points inside the convex hull of {base_name}'s points, per configuration:"]
    lines += [f"  {regions[gd].describe()}" for gd in sorted(regions)]
    lines.append(f"Simulate it with: margins simulate --campaign THIS_FILE --seed {seed} --out DIR")
    return "\n".join(lines)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"cannot write {type(v).__name__} {v!r} in a campaign file")


def campaign_toml(campaign: dict, *, header: str = "") -> str:
    """A campaign as TOML text (``aircraft``, one ``[[segment]]`` per point, ``[simulator]``).

    Floats are written exactly (shortest round-trip form), so reading the text back
    gives the same campaign and the same simulated logs.  ``header`` lines become comments.
    """
    lines = [f"# {ln}".rstrip() for ln in header.splitlines()]
    lines.append(f"aircraft = {_toml_value(campaign.get('aircraft', 'lca-like'))}")
    for s in campaign["segment"]:
        lines += ["", "[[segment]]"] + [f"{k} = {_toml_value(v)}" for k, v in s.items()]
    sim = campaign.get("simulator") or {}
    if sim:
        lines += ["", "[simulator]"] + [f"{k} = {_toml_value(v)}" for k, v in sim.items()]
    return "\n".join(lines) + "\n"


def write_campaign_file(path: str | Path, campaign: dict, *, header: str = "") -> Path:
    """Write :func:`campaign_toml` of ``campaign`` to ``path`` atomically (UTF-8); ``path``."""
    return atomic_write(Path(path), campaign_toml(campaign, header=header).encode("utf-8"))

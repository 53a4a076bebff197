"""Test cases for the estimator benchmarks: simulated segments with their truth.

One *case* is one labelled 3-2-1-1 of a simulated campaign: the flight and
replay windows (as the pipeline sees them), the segment's flight condition and
the truth sidecar's entry (the flown airframe's parameters and exact
sampled-data margins, the design table's).  The estimators under test see only
what :func:`pipeline.analyse.analyse_segment` sees; the truth is used to score
them, never passed in.

Worlds (``world``):

* ``default``: the simulator's defaults (each physical derivative off its table
  value by 3 % rms);
* ``far``: every short-period parameter off its table value by 10-15 % (random
  sign), inside Method III's bounds, where an estimator that trusts the table is
  wrong (``SimConfig.offset_min_pct`` / ``offset_max_pct``);
* ``alt``: a second aircraft configuration the estimators were not tuned on
  (``benchmarks/aircraft/alt-60hz.toml``: 60 Hz, 21 ms of delay, another
  controller), flown with the default mismatch;
* ``very_far``: airframes 30-50 % off their tables in ``K_q``, ``K_nz`` and the
  three zeros (random sign, beyond the paper's ±20 % box), their short-period
  mode (``a``, ``b``) within 10 % of the table's: the design table is wrong by
  more than a flight-test team would accept, and some of the truths fail the
  requirement where their tables clear it.
"""
from __future__ import annotations

import json
import pickle
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
AIRCRAFT_DIRS = {"default": ROOT / "configs" / "aircraft", "far": ROOT / "configs" / "aircraft",
                 "alt": ROOT / "benchmarks" / "aircraft", "very_far": ROOT / "configs" / "aircraft"}
CAMPAIGNS = {"default": ROOT / "configs" / "campaign" / "default.toml",
             "far": ROOT / "configs" / "campaign" / "default.toml",
             "alt": ROOT / "benchmarks" / "aircraft" / "alt-campaign.toml",
             "very_far": ROOT / "configs" / "campaign" / "default.toml"}
WORLDS = tuple(CAMPAIGNS)


@dataclass
class Case:
    """One simulated segment: what the estimators see and the truth that scores them."""

    world: str
    seed: int
    name: str
    flight: int
    mach: float
    alt_ft: float
    gear_down: bool
    aircraft_dir: Path
    aircraft_name: str
    fs: float
    input_start_s: float
    windows: dict  #: {"flight": {p1, p2, q, nz}, "replay": {...}}
    truth: dict  #: the truth sidecar's segment entry
    stick_trim: float = 0.0


def sim_config(world: str):
    """The simulator settings of ``world``."""
    from pipeline.sim import SimConfig

    if world == "far":
        return SimConfig(offset_min_pct=10.0, offset_max_pct=15.0)
    if world == "very_far":
        return SimConfig(offset_min_pct=30.0, offset_max_pct=50.0, offset_denominator_min_pct=0.0,
                         offset_denominator_max_pct=10.0, offset_within_bounds=False)
    return SimConfig()


def collect(world: str, seed: int) -> list[Case]:
    """Every labelled segment of ``world``'s campaign simulated with ``seed``."""
    from pipeline.analyse import _replay, window
    from pipeline.io.flightlog import read_flight
    from pipeline.estimate.segments.label import find_segments
    from pipeline.settings import Settings
    from pipeline.sim import write_campaign
    from pipeline.sim.campaign import load_campaign
    from pipeline.threads import single_blas_thread

    settings = Settings()
    camp = load_campaign(CAMPAIGNS[world])
    flights = sorted({int(s["flight"]) for s in camp["segment"]})
    out: list[Case] = []
    with tempfile.TemporaryDirectory() as d, single_blas_thread():
        d = Path(d)
        write_campaign(d, seed=seed, campaign=camp, aircraft_dir=AIRCRAFT_DIRS[world], config=sim_config(world))
        for n in flights:
            truth = json.loads((d / f"flight_{n:03d}.truth.json").read_text())["segments"]
            fl = read_flight(d / f"flight_{n:03d}.parquet", aircraft_dir=AIRCRAFT_DIRS[world], extra_columns=False)
            ac = fl.aircraft_def
            for seg in find_segments(fl, config=settings.segments, overrides_dir=settings.run.overrides_dir):
                # matched by time, not by name: a spurious detection would shift every later name
                t = next((t for t in truth if abs(t["start_s"] - seg.start_s) < 2.0), None)
                if t is None or not seg.ok:
                    continue
                w = window(fl, seg)
                rp = _replay(fl, ac, seg, ac.model_at(seg.mach, seg.alt_ft, seg.gear_down), w, settings)
                out.append(Case(world, seed, seg.name, n, seg.mach, seg.alt_ft, seg.gear_down,
                                AIRCRAFT_DIRS[world], ac.name, fl.sample_rate_hz, seg.start_s - seg.win_start_s,
                                {"flight": {k: w[k] for k in ("p1", "p2", "q", "nz")}, "replay": rp},
                                t, seg.stick_trim))
    return out


def cached_cases(world: str, seed: int, cache: str | None) -> list[Case]:
    """:func:`collect`, kept in ``<cache>/<world>_<seed>.pkl`` and read from there on the next run (None: no cache)."""
    path = Path(cache) / f"{world}_{seed}.pkl" if cache else None
    if path is not None and path.exists():
        return pickle.loads(path.read_bytes())
    cases = collect(world, seed)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(pickle.dumps(cases))
    return cases


def case_spectra(case: Case, source: str, methods):
    """The segment spectra the estimators see for ``source`` of ``case`` (``methods``: the ``[methods]`` settings)."""
    from pipeline.estimate.methods.paper import SegmentSignals, segment_spectra

    w = case.windows[source]
    sig = SegmentSignals.from_window(fs=case.fs, p1=w["p1"], p2=w["p2"], q=w["q"], nz=w["nz"],
                                     input_start_s=case.input_start_s, config=methods.spectrum)
    return segment_spectra(sig, methods)


def reference(case: Case, source: str) -> dict:
    """The margins an estimate of ``source`` is scored against.

    Flight data: the flown airframe's exact margins; the replay: the design model's
    (the replay *is* the design model driven by the recorded stick).
    """
    return case.truth["true_margins"] if source == "flight" else case.truth["linear_margins"]


def truth_passes(gm_db: float, gm_lower_db: float, pm_deg: float, requirement) -> bool:
    """The truth's verdict on the margins (NaN ``gm_lower_db``: no lower gain margin; the exclusion zone is not
    in the truth sidecars, so not judged): both estimator benchmarks count wrong clearances against it."""
    r = requirement
    return bool(gm_db >= r.gm_db_min and pm_deg >= r.pm_deg_min and not gm_lower_db > r.gm_lower_db_max)


def with_world(case: Case, world: str) -> Case:
    return replace(case, world=world)


__all__ = ["Case", "WORLDS", "collect", "reference", "sim_config", "truth_passes"]

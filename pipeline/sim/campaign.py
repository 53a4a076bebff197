"""The synthetic test campaign: the campaign file, and the flight logs with their truth sidecars.

Each flight is written as ``flight_<NNN>.parquet`` (DESIGN.md §5, by
:func:`pipeline.io.flightlog.write_flight`) and ``flight_<NNN>.truth.json``
(what the simulator knows and the pipeline must find), both atomically.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import CampaignConfigError
from ..io.aircraft_file import load_aircraft
from ..io.atomic import atomic_write
from ..io.flightlog import write_flight
from ..io.toml import read_toml
from ..resources import default_campaign_path
from .config import SimConfig, sim_config_from
from .flight import simulate_flight

__all__ = ["CAMPAIGN_FLIGHTS", "load_campaign", "write_truth", "write_flight_files", "write_campaign"]

#: Flights of the default campaign (the paper's Table 1).
CAMPAIGN_FLIGHTS: tuple[int, ...] = (6, 7, 8, 10)


def load_campaign(campaign_path: str | Path | None = None) -> dict:
    """Read a campaign TOML (``aircraft`` and a ``[[segment]]`` list).

    Parameters
    ----------
    campaign_path : str or Path, optional
        The campaign file (default: the packaged ``configs/campaign/default.toml``).

    Returns
    -------
    dict
        The parsed file.

    Raises
    ------
    CampaignConfigError
        If it is missing, not TOML, or has no ``[[segment]]`` entries (the file named).
    """
    p = Path(campaign_path) if campaign_path is not None else default_campaign_path()
    raw = read_toml(p, CampaignConfigError, "campaign definition")
    if "segment" not in raw:
        raise CampaignConfigError(f"{p}: no [[segment]] entries", file=p)
    return raw


def _clean(o):
    """JSON-ready copy: floats at a fixed 12 significant digits, non-finite -> None."""
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (int, np.integer)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        v = float(o)
        return float(f"{v:.12g}") if math.isfinite(v) else None
    return o


def write_truth(path: str | Path, truth: dict) -> Path:
    """Write a truth sidecar atomically: sorted keys, floats at 12 significant digits, UTF-8.

    Parameters
    ----------
    path : str or Path
        ``flight_<NNN>.truth.json``.
    truth : dict
        As returned by :func:`pipeline.sim.simulate_flight`.

    Returns
    -------
    Path
        ``path``.
    """
    text = json.dumps(_clean(truth), sort_keys=True, indent=1, allow_nan=False) + "\n"
    return atomic_write(Path(path), text.encode("utf-8"))


def write_flight_files(out_dir: str | Path, df, truth: dict) -> tuple[Path, Path]:
    """Write ``flight_<NNN>.parquet`` and ``flight_<NNN>.truth.json`` atomically in ``out_dir``.

    The log has exactly the contract channels and schema metadata
    (``contract_types=True``), so the same data give the same bytes.

    Returns
    -------
    (Path, Path)
        The log and the sidecar.
    """
    out = Path(out_dir)
    f = int(truth["flight"])
    pq_path = write_flight(df, out / f"flight_{f:03d}.parquet", flight=f, aircraft=str(truth["aircraft"]),
                           sample_rate_hz=float(truth["sample_rate_hz"]), contract_types=True)
    js_path = write_truth(out / f"flight_{f:03d}.truth.json", truth)
    return pq_path, js_path


def write_campaign(out_dir: str | Path, *, seed: int = 0,
                   campaign_path: str | Path | None = None, aircraft_dir: str | Path | None = None,
                   config: SimConfig | None = None, flights=None, campaign: dict | None = None,
                   fmt: str = "parquet", style=None) -> list[Path]:
    """Write the synthetic campaign: ``flight_<NNN>.parquet`` + ``.truth.json`` per flight.

    Deterministic: the same seed gives byte-identical files.  ``flights`` restricts
    the flights written (default: every flight of the campaign, in order).
    ``config`` defaults to :class:`SimConfig` updated by the campaign file's
    ``[simulator]`` table (noise, turbulence, mismatch, pilot: any SimConfig field).
    ``campaign``, a campaign already read or generated (:func:`pipeline.sim.plan.plan_campaign`),
    is used instead of ``campaign_path``.  One flight is simulated and written at a time,
    so memory follows the longest flight, not the campaign.  ``fmt`` other than ``parquet`` (``csv``,
    ``mat``, ``mat73``, ``h5``, ``mf4``) writes each log as that format's file with its ``MAP.toml``
    instead (:func:`pipeline.convert.export.export_flight`, ``style`` its jitter and rates).
    Returns the paths written (parquet, truth, parquet, truth, ...; other formats: file, map, truth, ...).
    """
    camp = campaign if campaign is not None else load_campaign(campaign_path)
    where = "generated campaign" if campaign is not None else str(campaign_path or default_campaign_path())
    if config is None:
        config = sim_config_from(camp.get("simulator", {}), where=where)
    ac = load_aircraft(camp.get("aircraft", "lca-like"), aircraft_dir)
    segs = camp["segment"]
    order = []
    for s in segs:
        if int(s["flight"]) not in order:
            order.append(int(s["flight"]))
    if flights is not None:
        order = [f for f in order if f in set(int(x) for x in flights)]
    paths: list[Path] = []
    for f in order:
        df, truth = simulate_flight(ac, f, segs, config=config, seed=seed)
        if fmt == "parquet":
            paths.extend(write_flight_files(out_dir, df, truth))
        else:
            from ..convert.export import export_flight

            paths.extend(export_flight(df, out_dir, fmt, flight=f, aircraft=str(truth["aircraft"]),
                                       fs=float(truth["sample_rate_hz"]), style=style))
            paths.append(write_truth(Path(out_dir) / f"flight_{f:03d}.truth.json", truth))
        del df, truth  # the next flight is simulated without this one's log in memory
    return paths

"""Shared fixtures of the import tests: one short simulated flight (one 8.9 s test point, ~100 s of log), its
Parquet log and the margins of its run, made once per test run for all the xdist workers (``run_once.once``)."""
from __future__ import annotations

from pathlib import Path

import pytest

from run_once import once
from convert_cases import ADIR, CAMPAIGN, FLIGHT, margin_rows


@pytest.fixture(scope="session")
def small_flight(tmp_path_factory) -> dict:
    """``{"data": dir of flight_003.parquet, "log": its path, "rows": the margins rows of its run}`` (read only)."""
    from pipeline.run import run_flight
    from pipeline.sim.campaign import write_campaign

    def build(d: Path) -> dict:
        write_campaign(d / "data", seed=0, campaign=CAMPAIGN, aircraft_dir=ADIR)
        run = run_flight(FLIGHT, data_dir=d / "data", out_dir=d / "out", aircraft_dir=ADIR, report=False)
        return {"data": d / "data", "log": d / "data" / f"flight_{FLIGHT:03d}.parquet", "rows": margin_rows(run)}

    return once(tmp_path_factory, "convert-small-flight", build)


@pytest.fixture(scope="session")
def small_log(small_flight):
    """``(df, fs, aircraft name)`` of the small flight's log."""
    import pyarrow.parquet as pq

    t = pq.read_table(small_flight["log"])
    md = {k.decode(): v.decode() for k, v in t.schema.metadata.items()}
    return t.to_pandas(), float(md["sample_rate_hz"]), md["aircraft"]

"""Fixtures of the report tests: flight 8 of the session's synthetic campaign (``campaign_dir``),
run once without its report (the cases built from it are in ``report_cases.py``)."""
from pathlib import Path

import pytest

from pipeline.results.io import read_results
from pipeline.run import run_flight

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"


@pytest.fixture(scope="session")
def run8(campaign_dir, tmp_path_factory):
    """Flight 8 (five segments) run without its report."""
    return run_flight(8, data_dir=campaign_dir, out_dir=tmp_path_factory.mktemp("run8"), aircraft_dir=ADIR,
                      report=False)


@pytest.fixture(scope="session")
def results8(run8):
    """Flight 8's results as run_flight hands them to the report."""
    return run8.results


@pytest.fixture(scope="session")
def results8_json(run8):
    """The same results read back from results.json."""
    return read_results(run8.out_dir / "results.json")


@pytest.fixture(scope="session")
def aircraft8():
    from pipeline.io.aircraft_file import load_aircraft

    return load_aircraft("lca-like", ADIR)

"""The Dask executor runs the same per-flight tasks: the same margins.csv bytes as the local one."""
import shutil
from pathlib import Path

import pytest

from pipeline.batch.executors import executor, run_pool
from pipeline.cli import main
from pipeline.errors import UsageError
from pipeline.run import FlightRecord

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_margins_as_local_processes(campaign_dir, tmp_path, capsys):
    pytest.importorskip("distributed")
    data = tmp_path / "data"
    data.mkdir()
    for n in (6, 10):
        shutil.copy(campaign_dir / f"flight_{n:03d}.parquet", data)
    base = ["campaign", "--data", str(data), "--aircraft-dir", str(ADIR), "--no-report", "--workers", "2"]
    assert main(base + ["--out", str(tmp_path / "local")]) == 0
    assert main(base + ["--out", str(tmp_path / "dask"), "--executor", "dask"]) == 0
    assert "flight  10: 1 segment," in capsys.readouterr().out
    for n in (6, 10):
        rel = Path(f"flight_{n:03d}") / "margins.csv"
        assert (tmp_path / "dask" / rel).read_bytes() == (tmp_path / "local" / rel).read_bytes()
    assert (tmp_path / "dask" / "campaign.csv").read_bytes() == (tmp_path / "local" / "campaign.csv").read_bytes()


def test_scheduler_without_dask_is_a_usage_error(tmp_path):
    with pytest.raises(UsageError):
        executor("local", 2, "tcp://nowhere:8786")
    data = tmp_path / "data"
    data.mkdir()
    assert main(["campaign", "--data", str(data), "--scheduler", "tcp://x:1"]) == 2


def _crash_on_11(flight_no, **_):
    import os

    if flight_no == 11:
        os._exit(9)  # the worker process dies: no exception, no record from it
    return FlightRecord(flight_no, "ok", 0, f"flight {flight_no:3d}: fine")


def test_a_dying_worker_fails_its_flight_only():
    recs = {r.flight: r for r in run_pool([{"flight_no": n} for n in (10, 11, 12, 13)], 2, fn=_crash_on_11)}
    assert sorted(recs) == [10, 11, 12, 13]
    assert recs[11].status == "failed" and recs[11].stage == "worker" and "died" in recs[11].message
    assert all(recs[n].status == "ok" for n in (10, 12, 13))

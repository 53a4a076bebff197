"""A campaign killed part-way (SIGKILL) loses nothing, a rerun does only what is missing; one campaign at a time."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _cmd(data, out, *extra):
    # with the reports: each flight takes seconds, so the second campaign surely starts while the first runs
    return [sys.executable, "-m", "pipeline", "campaign", "--data", str(data), "--out", str(out),
            "--aircraft-dir", str(ROOT / "configs" / "aircraft"), *extra]


def _wait(pred, timeout_s=120.0):
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout_s:
            raise AssertionError("timed out")
        time.sleep(0.05)


def _records(out: Path) -> list[dict]:
    p = out / "runs.jsonl"
    return [json.loads(x) for x in p.read_text().splitlines() if x.strip()] if p.is_file() else []


@pytest.mark.slow
def test_sigkill_part_way_then_rerun_finishes_only_what_is_missing(campaign_dir, tmp_path):
    data, out = tmp_path / "data", tmp_path / "out"
    data.mkdir()
    flights = (6, 7, 8, 10)
    for n in flights:
        shutil.copy(campaign_dir / f"flight_{n:03d}.parquet", data)
    proc = subprocess.Popen(_cmd(data, out, "--workers", "1"), cwd=tmp_path, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait(lambda: (out / ".campaign.lock").exists())
        # a second campaign on the same OUT while the first runs is refused, and does no work
        second = subprocess.run(_cmd(data, out, "--workers", "1"), cwd=tmp_path, capture_output=True, text=True)
        assert proc.poll() is None and len(_records(out)) < len(flights), "the first campaign ended too soon"
        assert second.returncode == 1 and "another campaign" in second.stderr
        _wait(lambda: len(_records(out)) >= 1 or proc.poll() is not None)
        assert proc.poll() is None, "the campaign ended before it could be killed"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = {r["flight"] for r in _records(out)}
    assert done and done != set(flights)
    # every visible flight directory is one complete run: its CSV and results whole, its stamp written
    for d in out.glob("flight_*"):
        assert (d / "margins.csv").is_file() and json.loads((d / "results.json").read_text())["flight"] in flights
        assert (d / "report.html").is_file() and (d / "report.pdf").read_bytes()[:5] == b"%PDF-"
        assert int(d.name[-3:]) in done and (d / "stamp.json").is_file()
    rerun = subprocess.run(_cmd(data, out, "--workers", "1"), cwd=tmp_path, capture_output=True, text=True)
    assert rerun.returncode == 0, rerun.stderr
    assert "stale lock" in rerun.stderr
    for n in flights:
        line = next(x for x in rerun.stdout.splitlines() if f"flight {n:3d}:" in x)
        assert ("up to date" in line) == (n in done), line
    assert sorted(int(d.name[-3:]) for d in out.glob("flight_*")) == list(flights)
    assert not list(out.glob(".*.tmp-*")) and not list(out.glob(".*.old-*")) and not (out / ".campaign.lock").exists()

"""Fault isolation: bad logs are recorded (flight, stage, reason) and the rest completes; reruns touch nothing."""
import json
import os
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from pipeline.cli import main

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
#: the good flight among the bad logs (one test point: the report and its PDF at the least cost)
GOOD = (10,)


def _tree(d: Path) -> dict[str, tuple[int, int, int]]:
    """Every file under ``d``: (inode, size, mtime in ns): what a rewrite would change."""
    return {str(p.relative_to(d)): (p.stat().st_ino, p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(d.rglob("*")) if p.is_file()}


def _bad_campaign(campaign_dir: Path, data: Path) -> None:
    data.mkdir()
    for n in GOOD:
        shutil.copy(campaign_dir / f"flight_{n:03d}.parquet", data)
    (data / "flight_011.parquet").write_bytes(os.urandom(4096))  # random bytes
    t = pq.read_table(campaign_dir / "flight_010.parquet")
    pq.write_table(t.drop_columns(["nz_g"]).replace_schema_metadata({**t.schema.metadata, b"flight": b"12"}),
                   data / "flight_012.parquet")  # a log missing a contract channel
    pq.write_table(t.replace_schema_metadata({**t.schema.metadata, b"flight": b"15", b"aircraft": b"no-such-jet"}),
                   data / "flight_015.parquet")  # a log whose aircraft file is missing
    (data / "flight_013.parquet").mkdir()  # a directory with a log's name
    (data / "flight_014.parquet").symlink_to(data / "nowhere.parquet")  # a dangling symlink


@pytest.mark.slow
def test_bad_logs_are_recorded_the_rest_completes_and_a_rerun_touches_nothing(campaign_dir, tmp_path, capsys):
    data, out = tmp_path / "data", tmp_path / "out"
    _bad_campaign(campaign_dir, data)
    args = ["campaign", "--data", str(data), "--out", str(out), "--aircraft-dir", str(ADIR), "--workers", "2"]
    assert main(args) == 1
    text = capsys.readouterr().out
    for n in GOOD:
        assert (out / f"flight_{n:03d}" / "report.html").is_file() and (out / f"flight_{n:03d}" / "report.pdf").is_file()
    for n in (11, 12, 13, 14, 15):
        assert f"flight  {n}: FAILED at ingest" in text and not (out / f"flight_{n:03d}").exists()
    runs = {r["flight"]: r for r in map(json.loads, (out / "runs.jsonl").read_text().splitlines())}
    assert {n: runs[n]["status"] for n in runs} == {10: "ok", 11: "failed", 12: "failed", 13: "failed",
                                                    14: "failed", 15: "failed"}
    assert runs[12]["stage"] == "ingest" and "nz_g" in runs[12]["message"]
    index = (out / "index.html").read_text(encoding="utf-8")
    for name, why in (("flight_011.parquet", "Parquet"), ("flight_012.parquet", "nz_g"),
                      ("flight_013.parquet", "directory"), ("flight_014.parquet", "No such file"),
                      ("flight_015.parquet", "no-such-jet")):
        assert name in index and why in index, name
    assert (out / "index.pdf").read_bytes()[:4] == b"%PDF"
    # a rerun: nothing is run again, nothing rewritten (the bad logs did not change: said again, still exit 1)
    before = _tree(out)
    assert main(args) == 1
    text = capsys.readouterr().out
    assert "flight  10: up to date" in text and "[1/" not in text
    for n in (11, 12, 13, 14, 15):
        assert f"flight  {n}: FAILED at ingest" in text and "not run again" in text
    assert text.splitlines()[-1].startswith("campaign: NOT CLEARED: ") and "5 flights failed" in text
    assert _tree(out) == before


def test_a_no_change_rerun_rewrites_nothing(campaign_dir, tmp_path, capsys):
    data, out = tmp_path / "data", tmp_path / "out"
    data.mkdir()
    shutil.copy(campaign_dir / "flight_010.parquet", data)
    args = ["campaign", "--data", str(data), "--out", str(out), "--aircraft-dir", str(ADIR), "--no-report"]
    assert main(args) == 0
    before = _tree(out)
    assert main(args) == 0 and "flight  10: up to date" in capsys.readouterr().out
    after = _tree(out)
    runs = after.pop("runs.jsonl")  # the run log is appended to ... by nothing, when nothing ran
    assert before.pop("runs.jsonl") == runs and after == before

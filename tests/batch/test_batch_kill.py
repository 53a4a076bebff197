"""A campaign killed part-way (SIGKILL) loses nothing, a rerun does only what is missing; one campaign at a time."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

ROOT = Path(__file__).resolve().parents[2]


#: ``python -c GATED campaign …``: the campaign of ``margins``, each flight held at its start until the test
#: creates ``$GATE/go_<n>`` (after writing ``$GATE/started_<n>``): the kill lands where the test wants it,
#: whatever the machine's speed, and the first campaign cannot end before the second is refused.
GATED = """
import os, sys, time
from pathlib import Path
import pipeline.run as run
real, gate = run.process_flight, Path(os.environ["GATE"])
def gated(**kw):
    n = int(kw["flight_no"])
    (gate / f"started_{n}").write_text(str(os.getpid()))
    while not (gate / f"go_{n}").exists():
        time.sleep(0.05)
    return real(**kw)
run.process_flight = gated
from pipeline.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _cmd(data, out, *extra, gated=False):
    head = [sys.executable, "-c", GATED] if gated else [sys.executable, "-m", "pipeline"]
    return [*head, "campaign", "--data", str(data), "--out", str(out), "--aircraft-dir",
            str(ROOT / "configs" / "aircraft"), *extra]


def _wait(pred, timeout_s=600.0):
    """Until ``pred()`` holds: an event, with a ceiling far above what any machine needs."""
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
    data, out, gate = tmp_path / "data", tmp_path / "out", tmp_path / "gate"
    data.mkdir()
    gate.mkdir()
    flights = (10, 11)  # flight 10 (one test point) and the same log as flight 11: two flights at the least cost
    t = pq.read_table(campaign_dir / "flight_010.parquet")
    for n in flights:
        pq.write_table(t.replace_schema_metadata({**t.schema.metadata, b"flight": str(n).encode()}),
                       data / f"flight_{n:03d}.parquet")
    env = {**os.environ, "GATE": str(gate)}
    proc = subprocess.Popen(_cmd(data, out, "--workers", "1", gated=True), cwd=tmp_path, start_new_session=True,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait(lambda: (gate / "started_10").exists() or proc.poll() is not None)
        assert proc.poll() is None and (out / ".campaign.lock").exists()
        # a second campaign on the same OUT while the first runs (held at its first flight) is refused, does no work
        second = subprocess.run(_cmd(data, out, "--workers", "1"), cwd=tmp_path, capture_output=True, text=True)
        assert second.returncode == 1 and "another campaign" in second.stderr
        assert proc.poll() is None and _records(out) == []
        (gate / "go_10").touch()  # flight 10 runs, with its report; the kill comes while flight 11 is under way
        _wait(lambda: (gate / "started_11").exists() or proc.poll() is not None)
        assert proc.poll() is None, "the campaign ended before it could be killed"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = {r["flight"] for r in _records(out)}
    assert done == {10}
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


def _children(pid: int) -> list[int]:
    """The live child processes of ``pid`` (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        try:
            fields = (d / "stat").read_text().split(")")[-1].split()
        except (OSError, ValueError):
            continue
        if d.name.isdigit() and int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (ended, not yet reaped by its new parent) counts as gone
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["local", "dask"])
def test_the_workers_end_with_a_killed_campaign(campaign_dir, tmp_path, executor):
    """Issue 24: ``kill -9`` of ``campaign --workers 2`` left both workers alive (one for 15 min).  Each worker
    now ends within a second or two of its parent (``die_with_parent``), for the local pool and Dask's
    LocalCluster alike."""
    if executor == "dask":
        pytest.importorskip("distributed")
    data, out, gate = tmp_path / "data", tmp_path / "out", tmp_path / "gate"
    data.mkdir()
    gate.mkdir()
    t = pq.read_table(campaign_dir / "flight_010.parquet")
    for n in (10, 11):
        pq.write_table(t.replace_schema_metadata({**t.schema.metadata, b"flight": str(n).encode()}),
                       data / f"flight_{n:03d}.parquet")
    env = {**os.environ, "GATE": str(gate)}
    # the local pool's workers are held at their flights' start (GATED); Dask's workers are fresh interpreters the
    # gate does not reach: they are found as the campaign's child processes while its flights run
    proc = subprocess.Popen(_cmd(data, out, "--workers", "2", "--executor", executor, gated=executor == "local"),
                            cwd=tmp_path, start_new_session=True, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        if executor == "local":
            _wait(lambda: all((gate / f"started_{n}").exists() for n in (10, 11)) or proc.poll() is not None)
            pids = [int((gate / f"started_{n}").read_text()) for n in (10, 11)]
        else:
            _wait(lambda: len(_children(proc.pid)) >= 2 or proc.poll() is not None)
            pids = _children(proc.pid)
        assert proc.poll() is None
        assert proc.pid not in pids and all(_alive(p) for p in pids)  # the workers, at work
        os.kill(proc.pid, signal.SIGKILL)  # the campaign alone, not its process group
        proc.wait()
        _wait(lambda: not any(_alive(p) for p in pids), timeout_s=30.0)
    finally:
        os.killpg(proc.pid, signal.SIGKILL) if _alive(proc.pid) else None
        for n in (10, 11):
            (gate / f"go_{n}").touch()

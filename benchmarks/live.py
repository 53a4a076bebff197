"""Live: the delay from the end of a test point's analysis window to its printed verdict.

The shortest default flight (flight 10) is played at real time through a pipe into
:func:`pipeline.live.watch.watch`, as ``margins simulate --live --flight 10 | margins watch
--stream -`` would; for each segment the delay is the wall-clock time between the instant the
last sample of its analysis window was released (1x: its log time after the first sample's) and
the printed line (target <= 1 s).  Then flight 8 is played at 10x, and each live verdict is
compared with the batch ``margins run`` on the same log.
"""
from __future__ import annotations

import csv
import os
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ADIR = ROOT / "configs" / "aircraft"


def _play(df, md, *, speed: float, out: Path):
    """Play ``df`` through a pipe at ``speed`` into a watcher; (verdicts, lines, wall time of the first sample)."""
    from pipeline.live.stream import write_stream
    from pipeline.live.watch import watch
    from pipeline.settings import Settings
    from pipeline.threads import single_blas_thread

    r_fd, w_fd = os.pipe()
    start = {}

    def writer():
        with os.fdopen(w_fd, "wb") as fh:
            start["t0"] = time.monotonic()
            write_stream(df, fh, flight=int(md["flight"]), aircraft=md["aircraft"],
                         sample_rate_hz=float(md["sample_rate_hz"]), speed=speed, clock=time.monotonic)

    stamps = []
    th = threading.Thread(target=writer)
    th.start()
    with os.fdopen(r_fd, "rb") as fh, single_blas_thread():
        res = watch(fh, name="pipe", out=out, settings=Settings(), aircraft_dir=ADIR, report=False,
                    say=lambda s: stamps.append((time.monotonic(), s)))
    th.join()
    return res, stamps, start["t0"]


def _screenshot_midway(page: Path, results_dir: Path, shot: dict, *, rows: int = 3, timeout_s: float = 120.0):
    """Once the live page shows ``rows`` test points, keep a screenshot of it (``live-page.png``)."""
    from .browser import keep_screenshot

    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if page.is_file() and page.read_text(encoding="utf-8").count('<tr class="point"') >= rows:
            results_dir.mkdir(parents=True, exist_ok=True)
            shot["note"] = keep_screenshot(page, results_dir / "live-page.png")
            return
        time.sleep(0.2)
    shot["note"] = f"not taken: the page did not show {rows} test points within {timeout_s:.0f} s"


def run_live(results_dir: Path) -> str:
    import pyarrow.parquet as pq

    from pipeline.run import run_flight
    from pipeline.sim import write_campaign

    lines = ["# Live", ""]
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_campaign(d / "data", seed=0, campaign_path=ROOT / "configs" / "campaign" / "default.toml",
                       aircraft_dir=ADIR)

        def log(n):
            t = pq.read_table(d / "data" / f"flight_{n:03d}.parquet")
            return t.to_pandas(), {k.decode(): v.decode() for k, v in t.schema.metadata.items()}

        df, md = log(10)
        t_first = float(df["time_s"].iloc[0])
        res, stamps, c0 = _play(df, md, speed=1.0, out=d / "live1")
        lines += ["Flight 10 played at 1x through a pipe into `margins watch`: delay from the end of each analysis "
                  "window to the printed verdict (target <= 1 s).", "",
                  "| segment | window ends (log s) | verdict | delay (s) |", "|---|---|---|---|"]
        printed = {s.split()[0]: t for t, s in stamps}
        for v in res.verdicts:
            delay = printed[v.segment] - (c0 + (v.window_end_s - t_first)) if v.segment in printed else float("nan")
            lines.append(f"| {v.segment} | {v.window_end_s:.2f} | {v.verdict} | {delay:.2f} |")
        df, md = log(8)
        shot = {}
        th = threading.Thread(target=_screenshot_midway, args=(d / "live10" / "live.html", results_dir, shot))
        th.start()
        res, _, _ = _play(df, md, speed=10.0, out=d / "live10")
        th.join()
        run_flight(8, data_dir=d / "data", out_dir=d / "batch", aircraft_dir=ADIR, report=False)
        batch = {r["segment"]: r for r in csv.DictReader(open(d / "batch" / "flight_008" / "margins.csv"))
                 if (r["source"], r["method"]) == ("flight", "IV")}
        same = [v.segment in batch and v.verdict == batch[v.segment]["verdict"]
                and f"GM {batch[v.segment]['gm_db']} dB" in v.line for v in res.verdicts]
        lines += ["", f"Flight 8 played at 10x: {sum(same)} of {len(batch)} live verdicts (and margins) equal to the "
                  f"batch run's{' — all' if all(same) and len(same) == len(batch) else ' — MISMATCH'}.", "",
                  f"The live page midway through the 10x play: {shot.get('note', 'not taken')}.", ""]
    text = "\n".join(lines)
    results_dir.mkdir(parents=True, exist_ok=True)
    (results_dir / "live.md").write_text(text)
    return text


__all__ = ["run_live"]

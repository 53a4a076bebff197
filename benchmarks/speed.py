"""Speed: per-segment estimation time by stage, and the whole ``margins run --flight 8``."""
from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_speed(results_dir: Path, *, repeats: int = 5) -> str:
    from pipeline.run import STAGES, run_flight
    from pipeline.sim import write_campaign

    lines = ["# Speed", ""]
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_campaign(d / "data", seed=0, campaign_path=ROOT / "configs" / "campaign" / "default.toml",
                       aircraft_dir=ROOT / "configs" / "aircraft")
        per_seg, split = [], {s: [] for s in STAGES}
        for _ in range(repeats):
            for n in (6, 7, 8, 10):
                o = run_flight(n, data_dir=d / "data", out_dir=d / "out", aircraft_dir=ROOT / "configs" / "aircraft",
                               report=False)
                k = max(1, len(o.segments))
                per_seg += [s.elapsed_s for s in o.segments]
                for s in STAGES:
                    split[s].append(o.timings_s[s] / k)
        med = statistics.median(per_seg)
        lines += [f"median per-segment estimation (quality + Methods I-III + margins + replay + linear model), "
                  f"over {len(per_seg)} segment runs: **{med * 1000:.0f} ms** (target <= 100 ms); "
                  f"90th percentile {sorted(per_seg)[int(0.9 * (len(per_seg) - 1))] * 1000:.0f} ms", "",
                  "| stage | median per segment (ms) |", "|---|---|"]
        for s in STAGES:
            lines.append(f"| {s} | {statistics.median(split[s]) * 1000:.1f} |")
        # the whole command, report included
        walls = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "pipeline", "run", "--flight", "8", "--data", str(d / "data"),
                            "--out", str(d / "rep"), "--aircraft-dir", str(ROOT / "configs" / "aircraft"),
                            "--config", str(ROOT / "configs" / "methods.toml")],
                           check=True, capture_output=True, cwd=ROOT)
            walls.append(time.perf_counter() - t0)
        o = run_flight(8, data_dir=d / "data", out_dir=d / "rep2", aircraft_dir=ROOT / "configs" / "aircraft",
                       report=True)
        lines += ["", f"`margins run --flight 8` with the report, wall time (process start included): "
                  f"median **{statistics.median(walls):.1f} s** of {len(walls)} (target <= 20 s)", ""]
        rep = getattr(o, "report_timings_s", None) or {}
        if rep:
            tot = sum(rep.values())
            lines += ["| report part | s | share |", "|---|---|---|"]
            for k, v in rep.items():
                lines.append(f"| {k} | {v:.2f} | {100 * v / tot:.0f} % |")
        else:
            lines.append(f"report stage: {o.timings_s['report']:.2f} s")
    text = "\n".join(lines) + "\n"
    (results_dir / "speed.md").write_text(text)
    return text

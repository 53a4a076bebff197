"""Speed: per-segment estimation time by part, and the whole ``margins run --flight 8`` with and without the report.

Per segment (flights 6, 7, 8 and 10 of the default campaign, ``repeats`` times, in this process
after one untimed run): the exclusive time of each part (:mod:`pipeline.estimate.timing`), flight
data and replay together — Methods I-III with their classical margins (target <= 15 ms median),
Method IV, the intervals of III and IV, the disk and delay margins — and of each stage.

The command: each run is a new process (``python -m pipeline run --flight 8``) with the file cache
warm (one untimed run of each kind first), runs with and without the report alternating, the median
of ``runs`` each; targets: without the report <= 1.5 s, with the report <= 2x without.  The load
average is printed with the numbers: on a shared machine they move with it.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .campaign import _load, _row  # the benchmarks' one table-row and load-average format

ROOT = Path(__file__).resolve().parents[1]
ADIR = ROOT / "configs" / "aircraft"
#: the parts of Methods I-III with their classical margins (the target's sum)
I_III = ("I", "II", "III")


def _segments(data: Path, out: Path, repeats: int) -> list[str]:
    from pipeline.run import STAGES, run_flight
    from pipeline.threads import single_blas_thread

    parts: dict[str, list[float]] = {}
    whole, stages = [], {s: [] for s in STAGES}
    with single_blas_thread():  # as margins run does
        for k in range(repeats + 1):
            for n in (6, 7, 8, 10):
                o = run_flight(n, data_dir=data, out_dir=out, aircraft_dir=ADIR, report=False)
                if k == 0:
                    continue  # warm-up: imports, caches
                for s in o.segments:
                    if s.failed:
                        continue
                    t = s.timings_s
                    parts.setdefault("I-III", []).append(sum(t.get(p, 0.0) for p in I_III))
                    for p in ("IV", "intervals", "robust"):
                        parts.setdefault(p, []).append(t.get(p, 0.0))
                    whole.append(s.elapsed_s)
                n_seg = max(1, len(o.segments))
                if k:
                    for st in STAGES:
                        stages[st].append(o.timings_s[st] / n_seg)
    ms = {p: 1000 * statistics.median(v) for p, v in parts.items()}
    lines = [f"Per segment: {len(whole)} segment runs (flights 6, 7, 8, 10 x {repeats}), flight data and "
             "replay together, exclusive times (pipeline.estimate.timing).", "",
             "| part | median per segment | target | result |", "|---|---|---|---|",
             _row("Methods I-III with their classical margins (fits, crossings, closed-loop poles, bound models)",
                  f"{ms['I-III']:.1f} ms", "<= 15 ms", ms["I-III"] <= 15.0),
             _row("Method IV (fit and classical margins)", f"{ms['IV']:.1f} ms"),
             _row("confidence intervals of III and IV (margin gradients)", f"{ms['intervals']:.1f} ms"),
             _row("disk and delay margins (linear model, III, IV)", f"{ms['robust']:.1f} ms"),
             _row("the whole segment (spectra, quality, replay simulation, linear model, all methods, results)",
                  f"{1000 * statistics.median(whole):.1f} ms"), "",
             "| stage | median per segment (ms) |", "|---|---|"]
    lines += [f"| {s} | {1000 * statistics.median(v):.1f} |" for s, v in stages.items() if s != "report"]
    return lines


def _command(data: Path, out: Path, runs: int) -> tuple[list[str], dict[str, list[float]]]:
    base = [sys.executable, "-m", "pipeline", "run", "--flight", "8", "--data", str(data), "--aircraft-dir",
            str(ADIR), "--config", str(ROOT / "configs" / "methods.toml"), "-q"]
    kinds = {"without": ["--no-report"], "with": []}
    walls: dict[str, list[float]] = {k: [] for k in kinds}
    for i in range(runs + 1):
        for kind, extra in kinds.items():
            t0 = time.perf_counter()
            subprocess.run(base + ["--out", str(out / kind)] + extra, check=True, capture_output=True, cwd=ROOT)
            if i:  # the first of each: the file cache warmed
                walls[kind].append(time.perf_counter() - t0)
    imp = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import pipeline.run"], check=True, cwd=ROOT)
        imp.append(time.perf_counter() - t0)
    wo, wi = statistics.median(walls["without"]), statistics.median(walls["with"])
    lines = [f"`margins run --flight 8`, a new process each run (start and imports included), file cache warm, "
             f"median of {runs}:", "", "| run | wall time | target | result |", "|---|---|---|---|",
             _row("without the report (`--no-report`)", f"{wo:.2f} s (min {min(walls['without']):.2f})", "<= 1.5 s",
                  wo <= 1.5),
             _row("with the report (HTML, PDF, figures)", f"{wi:.2f} s (min {min(walls['with']):.2f})",
                  f"<= 3x without ({3 * wo:.2f} s)", wi <= 3 * wo),
             _row("ratio, with / without (issue 25: at most 3x)", f"{wi / wo:.1f}x", "<= 3x", wi <= 3 * wo),
             _row("of which process start and imports (`python -c 'import pipeline.run'`)",
                  f"{statistics.median(imp):.2f} s")]
    return lines, walls


def _report_parts(data: Path, out: Path) -> list[str]:
    from pipeline.run import run_flight
    from pipeline.threads import single_blas_thread

    with single_blas_thread():
        o = run_flight(8, data_dir=data, out_dir=out, aircraft_dir=ADIR, report=True)
    rep = o.report_timings_s or {}
    tot = sum(rep.values()) or 1.0
    lines = ["", "Where the report's time goes (flight 8, in this process):", "",
             "| report part | s | share |", "|---|---|---|"]
    lines += [f"| {k} | {v:.2f} | {100 * v / tot:.0f} % |" for k, v in rep.items()]
    lines.append(f"| estimation (every stage before the report) | "
                 f"{sum(v for k, v in o.timings_s.items() if k != 'report'):.2f} | |")
    return lines


def run_speed(results_dir: Path, *, repeats: int = 5, runs: int = 5) -> str:
    from pipeline.sim import write_campaign

    lines = ["# Speed", "", f"{os.cpu_count()} cores; load average (1/5/15 min) at the start: {_load()}", ""]
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_campaign(d / "data", seed=0, campaign_path=ROOT / "configs" / "campaign" / "default.toml",
                       aircraft_dir=ADIR)
        lines += _segments(d / "data", d / "out", repeats) + [""]
        cmd, _ = _command(d / "data", d / "cmd", runs)
        lines += cmd + _report_parts(d / "data", d / "rep")
    lines += ["", f"load average at the end: {_load()}", ""]
    text = "\n".join(lines)
    results_dir.mkdir(parents=True, exist_ok=True)
    (results_dir / "speed.md").write_text(text)
    return text


__all__ = ["run_speed"]

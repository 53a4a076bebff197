"""Campaign: ``margins campaign`` on a generated campaign, and the memory of one 2-hour flight.

A campaign of ``flights`` flights (default 40) is generated with
``margins simulate --n-flights N --seed S`` into a temporary directory (not timed).
Then, each run a fresh subprocess with the venv's ``margins`` and a fresh OUT (reports
rendered, the default; ``--workers`` always given):

* the full run with ``--workers 1`` and with ``--workers 2``, and their speed-up;
* the no-change rerun on the ``--workers 1`` OUT, and its share of the full run;
* the per-flight time (median of ``runs.jsonl``'s ``duration_s`` of the ``--workers 1`` run);
* the full run with ``--workers 2 --no-report`` (no target: what the reports cost);
* the peak RSS of ``margins run --flight 1`` on one long flight
  (``--n-flights 1 --segments-per-flight 79``: about two hours of log), from
  ``os.wait4`` of that one process (its ``ru_maxrss``, descendants included).
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ["--config", str(ROOT / "configs" / "methods.toml"), "--aircraft-dir", str(ROOT / "configs" / "aircraft")]
GIB = 1024**3


def _margins() -> list[str]:
    exe = Path(sys.executable).with_name("margins")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "pipeline"]


def _timed(args: list[str], ok=(0, 1)) -> tuple[float, int, int, str]:
    """Run ``margins ARGS``: (wall s, exit code, peak RSS bytes of it and its descendants, stdout).

    An exit code not in ``ok`` raises, with the end of stderr (1 is "a flight or segment failed": kept)."""
    with tempfile.TemporaryFile("w+") as fo, tempfile.TemporaryFile("w+") as fe:
        t0 = time.perf_counter()
        p = subprocess.Popen(_margins() + args, cwd=ROOT, stdout=fo, stderr=fe, text=True)
        _, status, ru = os.wait4(p.pid, 0)  # this one child's rusage (RUSAGE_CHILDREN would be the max so far)
        wall = time.perf_counter() - t0
        p.returncode = code = os.waitstatus_to_exitcode(status)
        fo.seek(0)
        fe.seek(0)
        out, err = fo.read(), fe.read()
    print(f"  margins {' '.join(a for a in args if not a.startswith('/'))}: {wall:.1f} s, exit {code}, "
          f"peak RSS {ru.ru_maxrss / 1024:.0f} MiB", file=sys.stderr, flush=True)  # progress of a long benchmark
    if code:
        print(err[-1500:], file=sys.stderr, flush=True)
    if code not in ok:
        raise RuntimeError(f"margins {' '.join(args)}: exit {code}\n{err[-2000:]}")
    return wall, code, int(ru.ru_maxrss) * 1024, out  # ru_maxrss: KiB on Linux


def _records(out: Path) -> list[dict]:
    """``runs.jsonl``: one record per flight actually run (an up-to-date flight adds none)."""
    f = out / "runs.jsonl"
    return [json.loads(ln) for ln in f.read_text().splitlines() if ln.strip()] if f.is_file() else []


def _row(what: str, value: str, target: str = "-", ok: bool | None = None) -> str:
    return f"| {what} | {value} | {target} | {'-' if ok is None else ('pass' if ok else 'FAIL')} |"


def _load() -> str:
    return "/".join(f"{v:.1f}" for v in os.getloadavg())


def _rerun(data: Path, out: Path, t_full: float, n_flights: int) -> tuple[str, list[str]]:
    """The no-change rerun; once more if flights re-ran (the software changed meanwhile: a working tree)."""
    notes = []
    for attempt in (1, 2):
        before = len(_records(out))
        wall, code = _timed(["campaign", "-q", "--data", str(data), "--out", str(out), *CONFIG, "--workers", "1"])[:2]
        ran = len(_records(out)) - before
        if ran:
            notes.append(f"rerun {attempt}: {ran} of {n_flights} flights re-ran ({wall:.1f} s): their stamp changed "
                         "(software, configs or settings edited during the benchmark)")
        if not ran:
            break
    share = wall / t_full
    value = f"{wall:.2f} s = {100 * share:.2f} % of the full run" + (f", {ran} flights re-ran" if ran else "")
    return _row(f"no-change rerun, `--workers 1` (exit {code})", value, "<= 2 %", share <= 0.02), notes


def _campaign_rows(d: Path, flights: int, seed: int, results_dir: Path) -> tuple[list[str], dict]:
    data = d / "data"
    t_sim = _timed(["simulate", "-q", "--n-flights", str(flights), "--seed", str(seed), "--out", str(data),
                    "--aircraft-dir", str(ROOT / "configs" / "aircraft")], ok=(0,))[0]
    n_seg = sum(len(json.loads(p.read_text())["segments"]) for p in data.glob("*.truth.json"))
    runs, loads = {}, [_load()]
    runs[1] = _timed(["campaign", "-q", "--data", str(data), "--out", str(d / "out1"), *CONFIG, "--workers", "1"])
    per = [float(r["duration_s"]) for r in _records(d / "out1")]
    loads.append(_load())
    rerun_row, notes = _rerun(data, d / "out1", runs[1][0], flights)  # at once: less time for edits meanwhile
    loads.append(_load())
    runs[2] = _timed(["campaign", "-q", "--data", str(data), "--out", str(d / "out2"), *CONFIG, "--workers", "2"])
    t1, t2 = runs[1][0], runs[2][0]
    bare = _timed(["campaign", "-q", "--data", str(data), "--out", str(d / "bare"), *CONFIG, "--workers", "2",
                   "--no-report"])
    speedup = t1 / t2
    rows = [_row(f"full run, `--workers 1` (exit {runs[1][1]})", f"{t1:.1f} s"),
            _row(f"full run, `--workers 2` (exit {runs[2][1]})", f"{t2:.1f} s"),
            _row("speed-up, 2 workers over 1", f"{speedup:.2f}x", ">= 1.7x", speedup >= 1.7), rerun_row,
            _row(f"per-flight time, median of {len(per)} (`--workers 1`, runs.jsonl)",
                 f"{statistics.median(per):.1f} s (min {min(per):.1f}, max {max(per):.1f})"),
            _row(f"full run, `--workers 2 --no-report` (exit {bare[1]})", f"{bare[0]:.1f} s")]
    from .browser import keep_screenshot

    notes.append(keep_screenshot(d / "out2" / "index.html", results_dir / "overview.png"))
    notes.append(f"load average (1/5/15 min) before the `--workers 1` run, the rerun and the `--workers 2` run: "
                 f"{', '.join(loads)}; after: {_load()}")
    return rows, {"segments": n_seg, "simulate_s": t_sim, "notes": notes}


def _long_flight_rows(d: Path, seed: int, segments: int) -> tuple[list[str], dict]:
    data = d / "long"
    _timed(["simulate", "-q", "--n-flights", "1", "--segments-per-flight", str(segments), "--seed", str(seed),
            "--out", str(data), "--aircraft-dir", str(ROOT / "configs" / "aircraft")], ok=(0,))
    hours = json.loads((data / "flight_001.truth.json").read_text())["duration_s"] / 3600
    wall, code, rss, out = _timed(["run", "--flight", "1", "--data", str(data), "--out", str(d / "long_out"),
                                   *CONFIG])
    row = out.strip().splitlines()[-1] if out.strip() else ""
    wall2, code2, rss2, _ = _timed(["run", "--flight", "1", "--data", str(data), "--out", str(d / "long_bare"),
                                    *CONFIG, "--no-report"])
    rows = [_row(f"peak RSS, `margins run --flight 1` on a {hours:.2f}-hour flight of {segments} test points "
                 f"(exit {code}, {wall:.0f} s)", f"{rss / 2**20:.0f} MiB", "<= 1024 MiB", 0 < rss <= GIB),
            _row(f"the same with `--no-report` (exit {code2}, {wall2:.0f} s)", f"{rss2 / 2**20:.0f} MiB")]
    return rows, {"hours": hours, "row": row}


def run_campaign_bench(results_dir: Path, *, flights: int = 40, seed: int = 0, long_segments: int = 79) -> str:
    """Run the campaign benchmark; the markdown table, also written to ``results_dir/campaign.md``."""
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as d:
        rows, info = _campaign_rows(Path(d), flights, seed, results_dir)
        long_rows, linfo = _long_flight_rows(Path(d), seed, long_segments)
    lines = [f"# Campaign: {flights} generated flights (`margins simulate --n-flights {flights} --seed {seed}`, "
             f"{info['segments']} test points), {os.cpu_count()} cores", "",
             "Each run is a fresh `margins` process with a fresh OUT, reports rendered (HTML, PDF, figures) "
             "unless `--no-report`; wall time, process start included; generation "
             f"({info['simulate_s']:.0f} s) not counted.", "",
             "| measure | value | target | result |", "|---|---|---|---|", *rows, *long_rows, "",
             f"long flight's log row: `{linfo['row']}`", "", *[f"- {n}" for n in info["notes"]], ""]
    text = "\n".join(lines)
    (results_dir / "campaign.md").write_text(text)
    return text

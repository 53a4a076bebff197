"""Accuracy: Monte Carlo over noise seeds x the 12 default segments.

For every seed the default campaign is simulated anew (sensor noise,
turbulence, pilot errors and the flight aircraft's mismatch all drawn from
the seed; the simulator's settings are its defaults, never tuned here) and
the whole pipeline runs on it.  Errors of each method and source are taken
against (a) the true margins of the simulated aircraft and (b) the linear
model, the paper's own reference; the paper's Table 3 / 5 errors are shown
beside them.
"""
from __future__ import annotations

import csv
import json
import math
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "tests" / "data" / "paper_tables.csv"


def _one_seed(seed: int) -> list[dict]:
    from pipeline.results.table import rows as margin_rows
    from pipeline.run import run_flight
    from pipeline.sim import write_campaign

    out = []
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_campaign(d / "data", seed=seed, campaign_path=ROOT / "configs" / "campaign" / "default.toml",
                       aircraft_dir=ROOT / "configs" / "aircraft")
        for n in (6, 7, 8, 10):
            truth = {t["name"]: t for t in json.loads((d / "data" / f"flight_{n:03d}.truth.json").read_text())["segments"]}
            o = run_flight(n, data_dir=d / "data", out_dir=d / "out", aircraft_dir=ROOT / "configs" / "aircraft",
                           report=False)
            names = {s.segment.name for s in o.segments}
            nan = lambda v: math.nan if v is None else v  # noqa: E731 - the model's missing number
            for name in truth:
                if name not in names:
                    out.append({"seed": seed, "segment": name, "source": "-", "method": "-",
                                "status": "not labelled"})
            for r in margin_rows(o.results):
                t = truth.get(r["segment"])
                ref_true = t["true_margins"] if (t and r["source"] == "flight") else (t["linear_margins"] if t else None)
                out.append({"seed": seed, "segment": r["segment"], "source": r["source"], "method": r["method"],
                            "status": r["status"], "gm_db": nan(r["gm_db"]), "pm_deg": nan(r["pm_deg"]),
                            "true_gm_db": ref_true["gm_db"] if ref_true else math.nan,
                            "true_pm_deg": ref_true["pm_deg"] if ref_true else math.nan,
                            "linear_gm_db": nan(r["linear_gm_db"]), "linear_pm_deg": nan(r["linear_pm_deg"])})
    return out


def _stats(e: np.ndarray) -> tuple[float, float, float]:
    e = e[np.isfinite(e)]
    if not e.size:
        return math.nan, math.nan, math.nan
    return float(np.max(np.abs(e))), float(np.sqrt(np.mean(e**2))), float(np.mean(e))


def _paper_errors() -> dict[str, tuple]:
    rows = list(csv.DictReader(open(PAPER)))
    out = {}
    for tag, src in (("t3", "replay"), ("t5", "flight")):
        # paper prints -gm: est - linear in our sign is -(t_gm_est - t_gm_lin)
        egm = np.array([-(float(r[f"{tag}_gm_est_db"]) - float(r[f"{tag}_gm_linear_db"])) for r in rows])
        epm = np.array([float(r[f"{tag}_pm_est_deg"]) - float(r[f"{tag}_pm_linear_deg"]) for r in rows])
        out[src] = (_stats(egm), _stats(epm))
    return out


def run_accuracy(results_dir: Path, *, seeds: int = 20, workers: int = 2) -> str:
    with ProcessPoolExecutor(max_workers=workers) as ex:
        recs = [r for rs in ex.map(_one_seed, range(seeds)) for r in rs]
    with open(results_dir / "accuracy_rows.csv", "w", newline="") as fh:
        keys = ["seed", "segment", "source", "method", "status", "gm_db", "pm_deg", "true_gm_db", "true_pm_deg",
                "linear_gm_db", "linear_pm_deg"]
        w = csv.DictWriter(fh, fieldnames=keys, lineterminator="\n", extrasaction="ignore")
        w.writeheader()
        for r in recs:
            w.writerow({k: (f"{r[k]:.4f}" if isinstance(r.get(k), float) else r.get(k, "")) for k in keys})
    n_seg = seeds * 12
    unlabelled = sum(1 for r in recs if r["status"] == "not labelled")
    paper = _paper_errors()
    lines = [f"# Accuracy: {seeds} seeds x 12 segments (simulator defaults)", "",
             f"segments labelled: {n_seg - unlabelled}/{n_seg}", "",
             "Errors in dB (gain margin gm_db) and deg (phase margin); 'vs true': against the simulated aircraft's "
             "exact sampled-data margins (replay: the design model's); 'vs linear': against the design-table model, "
             "the paper's reference. max |e|, rms, bias.  'valid' = rows with a finite margin.", "",
             "| source | method | valid | gm vs true max/rms/bias | pm vs true max/rms/bias | gm vs linear max/rms/bias | pm vs linear max/rms/bias |",
             "|---|---|---|---|---|---|---|"]
    for src in ("flight", "replay"):
        for m in ("I", "II", "III"):
            rr = [r for r in recs if r["source"] == src and r["method"] == m]
            gm = np.array([r["gm_db"] for r in rr], float)
            pm = np.array([r["pm_deg"] for r in rr], float)
            valid = int(np.sum(np.isfinite(gm) & np.isfinite(pm)))
            egt = gm - np.array([r["true_gm_db"] for r in rr], float)
            ept = pm - np.array([r["true_pm_deg"] for r in rr], float)
            egl = gm - np.array([r["linear_gm_db"] for r in rr], float)
            epl = pm - np.array([r["linear_pm_deg"] for r in rr], float)
            f = lambda s: "/".join("nan" if math.isnan(v) else f"{v:.2f}" for v in s)  # noqa: E731
            lines.append(f"| {src} | {m} | {valid}/{len(rr)} | {f(_stats(egt))} | {f(_stats(ept))} | "
                         f"{f(_stats(egl))} | {f(_stats(epl))} |")
    for src in ("flight", "replay"):
        (g, p) = paper[src]
        f = lambda s: "/".join(f"{v:.2f}" for v in s)  # noqa: E731
        lines.append(f"| paper {'Table 5' if src == 'flight' else 'Table 3'} ({src}) | III | 12/12 | - | - | "
                     f"{f(g)} | {f(p)} |")
    text = "\n".join(lines) + "\n"
    (results_dir / "accuracy.md").write_text(text)
    return text

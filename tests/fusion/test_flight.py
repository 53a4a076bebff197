"""Per-flight fusion (FlightResults.fused): a test point flown twice in one flight gets one fused estimate."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
#: flight 3: F3_seg1 and F3_seg2 at one condition, F3_seg3 at another
CAMPAIGN = 'aircraft = "lca-like"\n' + "".join(
    f'\n[[segment]]\nname = "F3_seg{i}"\nflight = 3\nduration_s = 20.0\ngear_down = false\nmach = {m}\nalt_ft = {h}\n'
    for i, (m, h) in enumerate(((0.538, 9500.0), (0.538, 9500.0), (0.409, 27000.0)), start=1))


@pytest.mark.slow  # a simulated flight of three test points, run in two processes
def test_a_test_point_flown_twice_in_one_flight_is_fused_in_results_json(tmp_path):
    camp = tmp_path / "c.toml"
    camp.write_text(CAMPAIGN)
    exe = [sys.executable, "-m", "pipeline"]
    sim = subprocess.run(exe + ["simulate", "--campaign", str(camp), "--out", str(tmp_path / "d"), "--aircraft-dir",
                                str(ADIR), "--seed", "2"], capture_output=True, text=True)
    assert sim.returncode == 0, sim.stderr
    run = subprocess.run(exe + ["run", "--flight", "3", "--data", str(tmp_path / "d"), "--out", str(tmp_path / "o"),
                                "--aircraft-dir", str(ADIR), "--no-report", "-q"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    res = json.loads((tmp_path / "o" / "flight_003" / "results.json").read_text())
    (fused,) = res["fused"]  # the third test point is at another condition: not fused
    assert fused["segments"] == ["F3_seg1", "F3_seg2"]
    e = fused["estimate"]
    assert e["method"] == "IV-fused" and e["source"] == "flight" and e["usable"]
    members = [(x, s["linear"]) for s in res["segments"] for x in s["estimates"]
               if s["segment"]["name"] in fused["segments"] and (x["source"], x["method"]) == ("flight", "IV")]
    assert len(members) == 2
    z = 1.959963984540054
    for k in ("gm_db", "pm_deg"):
        iv = [(m["margins"][k], m["margins"]["interval"][k + "_lo"], m["margins"]["interval"][k + "_hi"]) for m, _ in members]
        w = [1.0 / ((hi - lo) / (2 * z)) ** 2 for _, lo, hi in iv]
        # each member is a posterior holding the design table's prior: the prior counted once
        p0 = [1.0 / m["margins"]["interval"][k + "_prior_sd"] ** 2 for m, _ in members]
        m0 = [lin["margins"][k] for _, lin in members]
        assert all(p < wi for p, wi in zip(p0, w))  # the data say more than the table alone
        prec = sum(wi - p for wi, p in zip(w, p0)) + sum(p0) / 2
        mean = (sum(wi * v - p * c for wi, (v, _, _), p, c in zip(w, iv, p0, m0))
                + sum(p0) / 2 * sum(p * c for p, c in zip(p0, m0)) / sum(p0)) / prec
        assert e["margins"][k] == pytest.approx(mean, abs=1e-6)
        half = 0.5 * (e["margins"]["interval"][k + "_hi"] - e["margins"]["interval"][k + "_lo"])
        # narrower than either member's, as 1/sqrt(prec) (or wider by the Birge ratio when they disagree)
        assert half >= z / math.sqrt(prec) - 1e-6
        if "widened" not in e["verdict_reason"]:
            assert half == pytest.approx(z / math.sqrt(prec), rel=1e-6)
            assert all(half < 0.5 * (hi - lo) for _, lo, hi in iv)
    assert e["verdict"] in ("cleared", "not cleared", "inconclusive") and e["verdict_reason"]
    # the report's summary shows it, members and interval (the HTML alone: no figures, no PDF)
    from pipeline.report.html import render_html
    from pipeline.results.io import read_results

    html = render_html(read_results(tmp_path / "o" / "flight_003" / "results.json"))
    assert "Test points flown more than once" in html and "F3_seg1 + F3_seg2" in html
    # margins.csv keeps its rows: per segment and method, no fused rows
    rows = (tmp_path / "o" / "flight_003" / "margins.csv").read_text().splitlines()
    assert not any("IV-fused" in r for r in rows)

"""End to end on the default campaign: labelling, Method III against the simulator's truth,
results contract, determinism, exit codes and bad input."""
import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pipeline.cli import main
from pipeline.run import run_flight
from pipeline.settings import sha256_file

ROOT = Path(__file__).resolve().parents[1]
ADIR = ROOT / "configs" / "aircraft"
CONTRACT = ["segment", "start_s", "end_s", "mach", "alt_ft", "gear_down", "source", "method", "gm_db",
            "wpc_hz", "gm_lower_db", "pm_deg", "wgc_hz", "linear_gm_db", "linear_pm_deg", "status"]


@pytest.fixture(scope="module")
def runs(campaign_runs):
    return campaign_runs


def _rows(out, n):
    with open(out / f"flight_{n:03d}" / "margins.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_margins_csv_contract(runs):
    out, _ = runs
    rows = _rows(out, 8)
    assert list(rows[0].keys())[: len(CONTRACT)] == CONTRACT
    assert {r["method"] for r in rows} == {"I", "II", "III", "IV"}
    assert {r["source"] for r in rows} == {"flight", "replay"}
    assert len(rows) == 5 * 2 * 4
    for r in rows:  # a number or NaN with a reason, never an empty margin
        for k in ("gm_db", "pm_deg", "linear_gm_db", "linear_pm_deg"):
            assert r[k] == "NaN" or math.isfinite(float(r[k]))
        if r["gm_db"] == "NaN" or r["pm_deg"] == "NaN":
            assert r["status"] != "ok"


def test_labelling_matches_truth(runs, campaign_dir):
    out, res = runs
    found = 0
    for n, o in res.items():
        truth = json.loads((campaign_dir / f"flight_{n:03d}.truth.json").read_text())["segments"]
        segs = [s.segment for s in o.segments]
        assert [s.name for s in segs] == [t["name"] for t in truth]
        for s, t in zip(segs, truth):
            assert abs(s.start_s - t["start_s"]) <= 0.2 and abs(s.end_s - t["end_s"]) <= 0.2
            found += 1
    assert found == 12


def test_method_iii_flight_margins_within_paper_accuracy_of_truth(runs, campaign_dir):
    """Every segment: Method III's flight margins within 1.5 dB and 4 deg of the true margins
    of the simulated ("flight") aircraft, which differs from the design table."""
    out, _ = runs
    worst_gm = worst_pm = 0.0
    for n in (6, 7, 8, 10):
        truth = {t["name"]: t for t in json.loads((campaign_dir / f"flight_{n:03d}.truth.json").read_text())["segments"]}
        for r in _rows(out, n):
            if r["method"] != "III":
                continue
            t = truth[r["segment"]]["true_margins" if r["source"] == "flight" else "linear_margins"]
            assert r["status"].startswith(("ok", "on bound", "extrapolated")), r  # usable (DESIGN.md §5)
            dgm, dpm = float(r["gm_db"]) - t["gm_db"], float(r["pm_deg"]) - t["pm_deg"]
            assert abs(dgm) <= 1.5 and abs(dpm) <= 4.0, (r["segment"], r["source"], dgm, dpm)
            worst_gm, worst_pm = max(worst_gm, abs(dgm)), max(worst_pm, abs(dpm))
    assert worst_gm > 0 and worst_pm > 0  # noisy data: not a copy of the truth


def test_linear_margins_are_the_design_table(runs, campaign_dir):
    out, _ = runs
    truth = {t["name"]: t for t in json.loads((campaign_dir / "flight_008.truth.json").read_text())["segments"]}
    for r in _rows(out, 8):
        lm = truth[r["segment"]]["linear_margins"]
        # the pipeline interpolates the table at the logged (noisy) mean Mach / altitude
        assert float(r["linear_gm_db"]) == pytest.approx(lm["gm_db"], abs=0.1)
        assert float(r["linear_pm_deg"]) == pytest.approx(lm["pm_deg"], abs=0.3)


def test_results_are_byte_identical(campaign_dir, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    run_flight(10, data_dir=campaign_dir, out_dir=a, aircraft_dir=ADIR, report=False)
    run_flight(10, data_dir=campaign_dir, out_dir=b, aircraft_dir=ADIR, report=False)
    for f in ("margins.csv", "results.json"):
        assert (a / "flight_010" / f).read_bytes() == (b / "flight_010" / f).read_bytes()


def test_cli_exit_codes_and_clear_errors(campaign_dir, tmp_path, capsys):
    assert main(["run", "--help"]) == 0
    assert main(["run"]) == 2  # --flight missing
    capsys.readouterr()
    assert main(["run", "--flight", "99", "--data", str(campaign_dir), "--out", str(tmp_path)]) == 2
    assert f"no such flight log (the flights in {campaign_dir} are 6, 7, 8, 10)" in capsys.readouterr().err
    assert main(["evidence", "--flight", "99", "--data", str(campaign_dir), "--out", str(tmp_path / "ev")]) == 2
    assert f"no such flight log (the flights in {campaign_dir} are 6, 7, 8, 10)" in capsys.readouterr().err
    assert main(["run", "--flight", "99", "--data", str(tmp_path / "nowhere")]) == 2
    assert "no such flight log (" in capsys.readouterr().err
    assert main(["--help"]) == 0 and "Methods I–IV" in capsys.readouterr().out
    # a log whose q channel has a NaN run inside a segment: that segment fails, the rest is produced
    data = tmp_path / "data"
    data.mkdir()
    src = campaign_dir / "flight_010.parquet"
    table = pq.read_table(src)
    df = table.to_pandas()
    truth = json.loads((campaign_dir / "flight_010.truth.json").read_text())["segments"][0]
    bad = (df.time_s > truth["start_s"] + 1) & (df.time_s < truth["start_s"] + 1.5)
    df.loc[bad, "q_dps"] = np.nan
    t2 = pa.Table.from_pandas(df, preserve_index=False).replace_schema_metadata(table.schema.metadata)
    pq.write_table(t2, data / "flight_010.parquet")
    rc = main(["run", "--flight", "10", "--data", str(data), "--out", str(tmp_path / "o"), "--no-report"])
    assert rc == 1
    rows = list(csv.DictReader(open(tmp_path / "o" / "flight_010" / "margins.csv")))
    assert rows and all(r["gm_db"] == "NaN" and "q_dps" in r["status"] for r in rows)
    err = capsys.readouterr().err
    assert "F10_seg1" in err and "Traceback" not in err
    # a log that breaks the contract: exit 1, message names file and channel, nothing written
    df2 = df.drop(columns=["nz_g"])
    t3 = pa.Table.from_pandas(df2, preserve_index=False).replace_schema_metadata(table.schema.metadata)
    pq.write_table(t3, data / "flight_010.parquet")
    rc = main(["run", "--flight", "10", "--data", str(data), "--out", str(tmp_path / "p"), "--no-report"])
    err = capsys.readouterr().err
    assert rc == 1 and "flight_010.parquet" in err and "nz_g" in err and "Traceback" not in err
    assert not (tmp_path / "p" / "flight_010").exists()


def test_campaign_goes_on_past_a_bad_flight(campaign_dir, tmp_path, capsys):
    data = tmp_path / "data"
    data.mkdir()
    shutil.copy(campaign_dir / "flight_010.parquet", data)
    (data / "flight_011.parquet").write_bytes(b"not a parquet file")
    rc = main(["campaign", "--data", str(data), "--out", str(tmp_path / "o"), "--no-report"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "flight  10: 1 segment," in out and "flight  11: FAILED" in out
    assert (tmp_path / "o" / "flight_010" / "margins.csv").is_file()
    # incremental: nothing changed, nothing is redone; the failed flight is said again and still gives 1
    args = ["campaign", "--data", str(data), "--out", str(tmp_path / "o"), "--no-report"]
    rc = main(args)
    out = capsys.readouterr().out
    assert "flight  10: up to date" in out and rc == 1
    assert "flight  11: FAILED at ingest" in out and "not run again" in out and "[1/" not in out
    # --retry-failed runs it again; so does a change of its log
    rc = main(args + ["--retry-failed"])
    out = capsys.readouterr().out
    assert rc == 1 and "[1/1] flight  11: FAILED" in out and "flight  10: up to date" in out
    (data / "flight_011.parquet").write_bytes(b"still not a parquet file")
    rc = main(args)
    out = capsys.readouterr().out
    assert rc == 1 and "[1/1] flight  11: FAILED" in out
    runs = [json.loads(x) for x in (tmp_path / "o" / "runs.jsonl").read_text().splitlines()]
    assert [r["flight"] for r in runs].count(11) == 3 and [r["flight"] for r in runs].count(10) == 1


def test_run_writes_the_stamp_the_campaign_reads_and_ends_with_the_verdict(campaign_dir, tmp_path, capsys):
    data, out = tmp_path / "data", tmp_path / "o"
    data.mkdir()
    shutil.copy(campaign_dir / "flight_010.parquet", data)
    assert main(["run", "--flight", "10", "--data", str(data), "--out", str(out), "--no-report"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("flight  10: 1 segment, 8 margin rows, 0 failed")
    verdict = lines[-1]
    assert verdict.startswith("flight 10: ") and verdict.endswith(f"-> {out / 'flight_010' / 'margins.csv'}")
    word = verdict.split(": ")[1]
    assert word in ("CLEARED", "NOT CLEARED", "INCONCLUSIVE") and "of 1 test point cleared" in verdict
    rows = list(csv.DictReader(open(out / "flight_010" / "margins.csv")))
    head = next(r for r in rows if r["source"] == "flight" and r["method"] == "IV")
    if head["verdict"] != "cleared":  # one line per test point not cleared, in margins.csv's words
        i = lines.index(f"  F10_seg1  {head['verdict'].upper()} — {head['verdict_reason']}")
        if head["verdict"] == "inconclusive":  # then what to fly next (SegmentResult.next)
            nxt = json.loads((out / "flight_010" / "results.json").read_text())["segments"][0]["next"]
            assert lines[i + 1] == f"    next: {nxt['advice']}" and i + 2 == len(lines) - 1
        else:
            assert i == len(lines) - 2
    assert (out / "flight_010" / "stamp.json").is_file()
    before = (out / "flight_010" / "margins.csv").stat().st_mtime_ns
    # the campaign right after: flight 10 is up to date, nothing of it rewritten; the verdict names campaign.csv
    assert main(["campaign", "--data", str(data), "--out", str(out), "--no-report"]) == 0
    text = capsys.readouterr().out
    assert "flight  10: up to date" in text and "[1/" not in text
    assert text.splitlines()[-1].startswith(f"campaign: {word}: ") and text.endswith(f"-> {out / 'campaign.csv'}\n")
    assert (out / "flight_010" / "margins.csv").stat().st_mtime_ns == before
    # a test point not cleared is a result, not a failure: said in margins.csv's words, exit 0
    strict = tmp_path / "strict.toml"
    strict.write_text("[requirement]\ngm_db_min = 40.0\n")
    assert main(["run", "--flight", "10", "--data", str(data), "--out", str(tmp_path / "s"), "--no-report",
                 "--config", str(strict)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1].startswith("flight 10: NOT CLEARED: 0 of 1 test point cleared, 1 not cleared -> ")
    assert lines[-2].startswith("  F10_seg1  NOT CLEARED — ") and "40.00 dB" in lines[-2]


def test_missing_pango_is_a_message_not_a_traceback(campaign_dir, tmp_path, capsys, monkeypatch):
    import pipeline.report.pdf as pdf

    monkeypatch.setattr(pdf, "weasyprint_available", lambda: (False, "cannot load library 'libpango-1.0-0'"))
    rc = main(["run", "--flight", "10", "--data", str(campaign_dir), "--out", str(tmp_path)])
    said = capsys.readouterr()
    err = said.err
    assert rc == 1 and "Pango" in err and "apt-get install libpango" in err and "Traceback" not in err
    # the rest was written: the verdict is still said, pointing at margins.csv (the report is not complete)
    assert said.out.splitlines()[-1].endswith(f"-> {tmp_path / 'flight_010' / 'margins.csv'}")
    d = tmp_path / "flight_010"
    assert (d / "report.html").is_file() and (d / "margins.csv").is_file() and not (d / "report.pdf").exists()


def test_settings_file_is_used(campaign_dir, tmp_path):
    cfg = tmp_path / "m.toml"
    cfg.write_text('[methods.zone]\nshape = "rectangle"\ngain_db = 12.0\n[run]\nreplay = false\n')
    assert main(["run", "--flight", "10", "--data", str(campaign_dir), "--out", str(tmp_path), "--no-report",
                 "--config", str(cfg)]) == 0
    rows = list(csv.DictReader(open(tmp_path / "flight_010" / "margins.csv")))
    assert {r["source"] for r in rows} == {"flight"}
    res = json.loads((tmp_path / "flight_010" / "results.json").read_text())
    assert res["settings"]["methods"]["zone"] == {"gain_db": 12.0, "phase_deg": 45.0, "shape": "rectangle"}
    assert res["provenance"]["settings_file"] == {"path": "m.toml", "sha256": sha256_file(cfg)}  # its name, no path
    bad = tmp_path / "bad.toml"
    bad.write_text("[methods]\nq_cutof_db = 1\n")
    assert main(["run", "--flight", "10", "--data", str(campaign_dir), "--out", str(tmp_path), "--config", str(bad)]) == 2
    assert main(["campaign", "--data", str(campaign_dir), "--out", str(tmp_path), "--config", str(bad)]) == 2


def _growth(ac, sp, gear_down, mach, alt, gain, seconds, probe):
    """Ratio of the late to the early pitch-rate amplitude after a small stick pulse,
    noise-free, with the whole feedback scaled by ``gain``: > 1 grows, < 1 decays."""
    from pipeline.sim import simulate_closed_loop

    n = int(seconds * ac.sample_rate_hz)
    st = np.zeros(n)
    st[8:8 + probe] = 0.05
    q = simulate_closed_loop(ac, sp, gear_down=gear_down, stick=st, mach=mach, alt_ft=alt,
                             rng=np.random.default_rng(0), loop_gain=gain, turbulence=False, noise=False)["q_dps"]
    w = n // 8
    return np.abs(q[-w:]).max() / np.abs(q[2 * w:3 * w]).max()


@pytest.mark.parametrize("segment", ["F8_seg3", "F8_seg4", "F8_seg5"])
def test_estimated_margins_predict_the_stability_boundary_of_the_flown_aircraft(runs, campaign_dir, segment):
    """Independent truth in the time domain: the simulated ("flight") aircraft, with its loop
    gain raised by Method III's *estimated* upper margin + 1 dB, diverges; at the estimate
    - 1 dB it does not; likewise at the estimated lower margin."""
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.model.aircraft import ShortPeriod

    out, _ = runs
    row = next(r for r in _rows(out, 8) if r["segment"] == segment and r["source"] == "flight"
               and r["method"] == "III")
    t = next(s for s in json.loads((campaign_dir / "flight_008.truth.json").read_text())["segments"]
             if s["name"] == segment)
    ac = load_aircraft("lca-like", ADIR)
    sp = ShortPeriod(**t["true_params"])
    gd, mach, alt = t["gear_down"], t["mach"], t["alt_ft"]
    gm, gml = float(row["gm_db"]), float(row["gm_lower_db"])
    assert _growth(ac, sp, gd, mach, alt, 10 ** ((gm + 1.0) / 20), 30, 4) > 10
    assert _growth(ac, sp, gd, mach, alt, 10 ** ((gm - 1.0) / 20), 30, 4) < 1
    assert _growth(ac, sp, gd, mach, alt, 10 ** ((gml - 1.0) / 20), 240, 80) > 3
    assert _growth(ac, sp, gd, mach, alt, 10 ** ((gml + 1.0) / 20), 240, 80) < 1


@pytest.mark.slow  # renders the PDF
def test_bad_segment_report_says_why_quietly(campaign_dir, tmp_path, capfd):
    data = tmp_path / "data"
    data.mkdir()
    table = pq.read_table(campaign_dir / "flight_010.parquet")
    df = table.to_pandas()
    t = json.loads((campaign_dir / "flight_010.truth.json").read_text())["segments"][0]
    df.loc[(df.time_s > t["start_s"] + 1) & (df.time_s < t["start_s"] + 1.4), "nz_g"] = np.nan
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False).replace_schema_metadata(table.schema.metadata),
                   data / "flight_010.parquet")
    assert main(["run", "--flight", "10", "--data", str(data), "--out", str(tmp_path / "o")]) == 1
    cap = capfd.readouterr()
    assert "Warning" not in cap.err and "Traceback" not in cap.err
    html = (tmp_path / "o" / "flight_010" / "report.html").read_text()
    assert "bad data: channel &#39;nz_g&#39;" in html or "bad data: channel 'nz_g'" in html


def _bad_aircraft_dir(tmp_path):
    adir = tmp_path / "aircraft"
    adir.mkdir()
    src = (ADIR / "lca-like.toml").read_text().replace("delay_s = 0.008", "delay_ms = 8")
    (adir / "lca-like.toml").write_text(src)
    return adir


def test_bad_aircraft_file_same_message_run_exits_2_campaign_records_it_and_exits_1(campaign_dir, tmp_path, capsys):
    adir = _bad_aircraft_dir(tmp_path)
    shutil.copy(ADIR / "lca-like.toml", adir / "good.toml")
    data = tmp_path / "data"
    data.mkdir()
    shutil.copy(campaign_dir / "flight_010.parquet", data)
    t = pq.read_table(campaign_dir / "flight_006.parquet")  # flight 6 flies the good aircraft file
    pq.write_table(t.replace_schema_metadata({**t.schema.metadata, b"aircraft": b"good"}), data / "flight_006.parquet")
    rc = main(["run", "--flight", "10", "--data", str(data), "--out", str(tmp_path / "r"), "--no-report",
               "--aircraft-dir", str(adir)])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    message = err[err.index("margins run: ") + len("margins run: "):].strip()
    assert f"{adir / 'lca-like.toml'}: unknown key 'fcs.delay_ms' (did you mean 'fcs.delay_s'?)" in message
    assert f"{adir / 'lca-like.toml'}: missing key 'fcs.delay_s'" in message
    assert not (tmp_path / "r" / "flight_010").exists()
    # the campaign: the same message for that flight (stage and reason), the other flights finish, exit 1
    rc = main(["campaign", "--data", str(data), "--out", str(tmp_path / "c"), "--no-report", "--aircraft-dir", str(adir)])
    out = capsys.readouterr().out
    assert rc == 1
    assert "flight   6: 2 segments" in out
    assert f"flight  10: FAILED at ingest: {message}" in out  # the same message
    assert (tmp_path / "c" / "flight_006" / "margins.csv").is_file()
    assert not (tmp_path / "c" / "flight_010").exists()


def test_a_bug_inside_a_segment_is_an_internal_error_and_debug_shows_the_traceback(campaign_dir, tmp_path, capsys,
                                                                                     monkeypatch):
    import pipeline.analyse as analyse

    def boom(*a, **k):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(analyse, "grade_segment", boom)
    rc = main(["run", "--flight", "10", "--data", str(campaign_dir), "--out", str(tmp_path / "o"), "--no-report"])
    err = capsys.readouterr().err
    assert rc == 1 and "Traceback" not in err and "internal error" in err and "ZeroDivisionError: a bug" in err
    rows = list(csv.DictReader(open(tmp_path / "o" / "flight_010" / "margins.csv")))
    assert rows and all(r["status"].startswith("internal error: ZeroDivisionError: a bug") and r["gm_db"] == "NaN"
                        for r in rows)
    rc = main(["run", "--flight", "10", "--data", str(campaign_dir), "--out", str(tmp_path / "d"), "--no-report",
               "--debug"])
    err = capsys.readouterr().err
    assert rc == 1 and "Traceback" in err and "ZeroDivisionError: a bug" in err


def test_version_help_and_no_abbreviations(capsys):
    import pipeline

    assert main(["--version"]) == 0
    assert pipeline.__version__ in capsys.readouterr().out
    for cmd in ("simulate", "run", "campaign"):
        assert main([cmd, "--help"]) == 0
        out = capsys.readouterr().out
        assert "exit codes" in out and "--debug" in out and "--quiet" in out
        for line in out.splitlines():  # every option has a help text
            if line.strip().startswith("--") and "  " not in line.strip():
                nxt = out.splitlines()[out.splitlines().index(line) + 1]
                assert nxt.startswith(" " * 10), line
    assert main(["run", "--fli", "8"]) == 2  # abbreviations are refused


def test_a_methods_internal_error_counts_as_failed(campaign_dir, tmp_path, monkeypatch):
    """A segment that ran but whose Method IV fit failed (an internal error in its rows) is counted in the log row
    and the exit code: it used to read "0 failed", exit 0."""
    from pipeline.estimate.methods import method_iv
    from pipeline.run import process_flight

    def broken(*a, **kw):
        raise ValueError("no physical (alpha, q) realisation")

    monkeypatch.setattr(method_iv, "_structure", broken)
    o = run_flight(10, data_dir=campaign_dir, out_dir=tmp_path, aircraft_dir=ADIR, report=False)
    (seg,) = o.segments
    assert not seg.failed and o.n_method_errors == 1 and o.n_failed == 1
    assert "1 failed (1 with a method's internal error)" in o.log_row()
    rows = list(csv.DictReader(open(tmp_path / "flight_010" / "margins.csv")))
    assert {r["status"] for r in rows if r["method"] == "IV"} == {"internal error: Method IV fit failed: no physical "
                                                                   "(alpha, q) realisation"}
    rec = process_flight(flight_no=10, data_dir=campaign_dir, out_dir=tmp_path / "p", aircraft_dir=ADIR, report=False)
    assert rec.exit_code == 1 and rec.status == "partial"

"""The campaign: a flight is redone exactly when something its results depend on changed."""
import json
import shutil
from pathlib import Path

from pipeline.results.noise import NOISE_JSON, read_noise_json
from pipeline.stamp import flight_stamp, software_hash
from pipeline.cli import main
from pipeline.settings import Settings, with_overrides_dir

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"


def _campaign(data, out, ov, adir, capsys):
    rc = main(["campaign", "--data", str(data), "--out", str(out), "--no-report", "--aircraft-dir", str(adir),
               "--overrides-dir", str(ov)])
    return rc, capsys.readouterr().out


def test_only_the_flight_whose_inputs_changed_is_redone(campaign_dir, tmp_path, capsys):
    data, out, ov, adir = tmp_path / "data", tmp_path / "out", tmp_path / "overrides", tmp_path / "aircraft"
    for d in (data, ov, adir):
        d.mkdir()
    for n in (6, 10):
        shutil.copy(campaign_dir / f"flight_{n:03d}.parquet", data)
    shutil.copy(ADIR / "lca-like.toml", adir)
    rc, o = _campaign(data, out, ov, adir, capsys)
    assert rc == 0 and "flight   6: 2 segments" in o and "flight  10: 1 segment," in o
    rc, o = _campaign(data, out, ov, adir, capsys)
    assert rc == 0 and "flight   6: up to date" in o and "flight  10: up to date" in o
    # an override file in the configured (non-default) overrides directory: only its flight is redone
    (ov / "flight_010.toml").write_text('[[drop]]\nname = "F10_seg1"\nreason = "aborted"\n')
    rc, o = _campaign(data, out, ov, adir, capsys)
    assert "flight   6: up to date" in o and "flight  10: 0 segments" in o
    # another file in the aircraft directory is not a dependency; the flight's own aircraft file is
    (adir / "unrelated.toml").write_text("x = 1\n")
    rc, o = _campaign(data, out, ov, adir, capsys)
    assert "flight   6: up to date" in o and "flight  10: up to date" in o
    (adir / "lca-like.toml").write_text((ADIR / "lca-like.toml").read_text() + "\n# a comment\n")
    rc, o = _campaign(data, out, ov, adir, capsys)
    assert "flight   6: 2 segments" in o and "flight  10: 0 segments" in o
    # a damaged stamp means "recompute", never a crash
    (out / "flight_006" / "stamp.json").write_text("")
    rc, o = _campaign(data, out, ov, adir, capsys)
    assert rc == 0 and "flight   6: 2 segments" in o and "flight  10: up to date" in o


def test_stamp_depends_on_settings_override_file_and_software_not_on_places(campaign_dir, tmp_path):
    kw = dict(data=campaign_dir, aircraft_dir=ADIR, settings_file=None, report=False)
    base = flight_stamp(8, settings=Settings(), software="a", **kw)
    assert flight_stamp(8, settings=Settings(), software="a", **kw) == base
    assert flight_stamp(8, settings=Settings(), software="b", **kw) != base
    # an overrides directory without a file for the flight changes nothing the flight's results depend on
    assert flight_stamp(8, settings=with_overrides_dir(Settings(), tmp_path / "none"), software="a", **kw) == base
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        d.mkdir()
        (d / "flight_008.toml").write_text('[[drop]]\nname = "F8_seg2"\n')
    with_a = flight_stamp(8, settings=with_overrides_dir(Settings(), a), software="a", **kw)
    assert with_a != base  # an override file is an input
    assert flight_stamp(8, settings=with_overrides_dir(Settings(), b), software="a", **kw) == with_a  # moved: same
    (b / "flight_008.toml").write_text('[[drop]]\nname = "F8_seg3"\n')
    assert flight_stamp(8, settings=with_overrides_dir(Settings(), b), software="a", **kw) != with_a  # edited
    moved = tmp_path / "data"  # the logs moved elsewhere: the same stamp
    shutil.copytree(campaign_dir, moved)
    assert flight_stamp(8, settings=Settings(), software="a", **{**kw, "data": moved}) == base
    changed = Settings().model_copy(update={"methods": Settings().methods.model_copy(update={"q_cutoff_db": -30.0})})
    assert flight_stamp(8, settings=changed, software="a", **kw) != base


def test_software_hash_covers_sub_packages_templates_and_configs(monkeypatch, tmp_path):
    import pipeline.stamp as camp

    h = software_hash()
    assert h == software_hash()
    fake = tmp_path / "templates"
    shutil.copytree(ROOT / "templates", fake)
    monkeypatch.setattr(camp, "templates_dir", lambda: fake)
    assert software_hash() == h  # same content, same hash
    (fake / "report.css").write_text((fake / "report.css").read_text() + "\n/* changed */\n")
    assert software_hash() != h


def _flights_6_and_10(campaign_dir: Path, tmp_path: Path) -> tuple[Path, Path, list[str]]:
    """``(data, out, args)``: flights 6 and 10 of the campaign copied to ``tmp_path/data``, and the command line of
    a campaign on them into ``tmp_path/out`` without reports."""
    data, out = tmp_path / "data", tmp_path / "out"
    data.mkdir()
    for n in (6, 10):
        shutil.copy(campaign_dir / f"flight_{n:03d}.parquet", data)
    return data, out, ["campaign", "--data", str(data), "--out", str(out), "--no-report"]


def test_run_log_campaign_table_force_and_lock(campaign_dir, tmp_path, capsys):
    import json
    import os
    import socket

    import pandas as pd

    data, out, args = _flights_6_and_10(campaign_dir, tmp_path)
    assert main(args) == 0
    assert main(args) == 0 and "flight  10: up to date" in capsys.readouterr().out
    noise = (out / NOISE_JSON).read_bytes()
    assert main(args + ["--force"]) == 0 and "flight  10: 1 segment," in capsys.readouterr().out
    assert (out / NOISE_JSON).read_bytes() == noise  # the same inputs, the same bytes
    _check_noise_json(out, (6, 10))
    runs = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    assert sorted(r["flight"] for r in runs) == [6, 6, 10, 10] and {r["status"] for r in runs} == {"ok"}
    table = pd.read_parquet(out / "campaign.parquet")
    n_rows = sum(len((out / f"flight_{n:03d}" / "margins.csv").read_text().splitlines()) - 1 for n in (6, 10))
    # the margins rows, then the campaign's own row: its stored verdict (campaign.json), over the flights' stored ones
    assert len(table) == n_rows + 1 == len((out / "campaign.csv").read_text().splitlines()) - 1
    assert list(table["flight"][:n_rows].unique()) == [6, 10] and table["gm_db"].dtype == float
    last = table.iloc[-1]
    stored = json.loads((out / "campaign.json").read_text())
    flights = {n: json.loads((out / f"flight_{n:03d}" / "results.json").read_text())["verdict"] for n in (6, 10)}
    assert (last["method"], last["verdict"], last["verdict_reason"]) == ("campaign", stored["verdict"], stored["reason"])
    assert stored["flights"] == {str(n): v["verdict"] for n, v in flights.items()}
    assert stored["counts"] == {k: sum(v["counts"].get(k, 0) for v in flights.values())
                                for k in {k for v in flights.values() for k in v["counts"]}}
    # a live campaign's lock refuses a second one; a stale lock is taken over
    lock = out / ".campaign.lock"
    lock.write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "started": "now"}))
    assert main(args) == 1
    assert "another campaign" in capsys.readouterr().err and lock.exists()
    lock.write_text(json.dumps({"pid": 2 ** 22 + 12345, "host": socket.gethostname(), "started": "long ago"}))
    assert main(args) == 0 and not lock.exists()
    assert "stale lock" in capsys.readouterr().err


def test_a_failed_flight_is_retried_only_when_its_stamp_changes_or_the_machine_failed(campaign_dir, tmp_path):
    import json

    from pipeline.batch.campaign import plan

    out = tmp_path / "out"
    out.mkdir()
    kw = dict(data=campaign_dir, out=out, aircraft_dir=ADIR, settings=Settings(), settings_file=None, report=False,
              force=False)
    stamp = plan([10], **kw).stamps[10]

    def last(**row):
        (out / "runs.jsonl").write_text(json.dumps({"flight": 10, "stamp": stamp, **row}) + "\n")

    last(status="failed", kind="flight-log error", stage="ingest", message="flight  10: FAILED at ingest: x")
    p = plan([10], **kw)
    assert p.todo == [] and p.change[10] == "unchanged" and p.failed_before[10]["kind"] == "flight-log error"
    assert plan([10], retry_failed=True, **kw).change[10] == "retried"
    last(status="partial", kind=None)  # a failed segment: the same
    assert plan([10], **kw).todo == [] and plan([10], retry_failed=True, **kw).todo == [10]
    for kind in ("worker lost", "output error", "report error"):  # the machine's fault, not the inputs'
        last(status="failed", kind=kind)
        assert plan([10], **kw).change[10] == "retried"
    last(status="failed", kind="flight-log error", stamp="another")  # its inputs or the software changed
    assert plan([10], **kw).change[10] == "changed"


def _check_noise_json(out: Path, flights) -> None:
    """``OUT/noise.json`` is one object a line per test point, in flight then time order, equal to the flight data's
    Method IV ``fit.noise`` of each flight's results.json, with the point's condition."""
    from pipeline.results.io import read_results

    points = read_noise_json(out)
    want = [(n, s.segment, s.estimate("flight", "IV").fit.noise) for n in flights
            for s in read_results(out / f"flight_{n:03d}" / "results.json").segments if s.failed is None]
    assert len(points) == len(want) > 0
    for p, (n, seg, noise) in zip(points, want):
        assert (p.flight, p.segment, p.mach, p.alt_ft, p.gear_down) == (n, seg.name, seg.mach, seg.alt_ft, seg.gear_down)
        assert noise is not None and p.spectrum == noise
    text = (out / NOISE_JSON).read_text(encoding="utf-8")
    assert list(json.loads(text)[0]) == ["flight", "segment", "mach", "alt_ft", "gear_down", "f_hz", "s_qq", "s_nn",
                                         "s_qn_re", "s_qn_im"]
    assert len(text.splitlines()) == 2 + len(points)


def test_noise_json_leaves_a_failed_flight_out(campaign_dir, tmp_path, capsys):
    """A flight that fails is left out of ``noise.json``, though its previous results stay in its directory."""
    data, out, args = _flights_6_and_10(campaign_dir, tmp_path)
    assert main(args) == 0
    _check_noise_json(out, (6, 10))
    (data / "flight_010.parquet").write_bytes(b"not a log")  # flight 10 fails now
    assert main(args) == 1 and (out / "flight_010" / "results.json").is_file()
    assert [p.flight for p in read_noise_json(out)] == [6, 6]
    _check_noise_json(out, (6,))
    capsys.readouterr()

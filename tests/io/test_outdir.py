"""A flight's output directory holds one complete run, or the previous one; output faults are named."""
import errno
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.errors import OutputError
from pipeline.run import run_flight

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"


def test_no_report_run_leaves_no_stale_report_and_dropped_segments_leave_no_figures(campaign_dir, tmp_path):
    from pipeline.settings import Settings, with_overrides_dir

    s = Settings().model_copy(update={"report": Settings().report.model_copy(update={"pdf": False})})
    run_flight(10, data_dir=campaign_dir, out_dir=tmp_path, aircraft_dir=ADIR, settings=s)
    d = tmp_path / "flight_010"
    assert (d / "report.html").is_file() and any((d / "figures").glob("F10_seg1_*.png"))
    ov = tmp_path / "ov"
    ov.mkdir()
    (ov / "flight_010.toml").write_text('[[drop]]\nname = "F10_seg1"\n')
    o = run_flight(10, data_dir=campaign_dir, out_dir=tmp_path, aircraft_dir=ADIR, settings=with_overrides_dir(s, ov))
    assert not any((d / "figures").glob("F10_seg1_*.png"))  # the dropped segment's figures are gone
    assert all(p.exists() for p in o.files)
    run_flight(10, data_dir=campaign_dir, out_dir=tmp_path, aircraft_dir=ADIR, report=False)
    assert sorted(p.name for p in d.iterdir()) == ["margins.csv", "results.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight_010", "ov"]  # no staging litter


def test_a_full_disk_is_an_output_error_and_the_previous_results_stay(campaign_dir, tmp_path, monkeypatch):
    run_flight(10, data_dir=campaign_dir, out_dir=tmp_path, aircraft_dir=ADIR, report=False)
    before = (tmp_path / "flight_010" / "margins.csv").read_bytes()
    import pipeline.run as run

    def full(path, data):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(run, "atomic_write", full)
    with pytest.raises(OutputError, match=r"margins\.csv: cannot write the results: the disk is full"):
        run_flight(10, data_dir=campaign_dir, out_dir=tmp_path, aircraft_dir=ADIR, report=False)
    assert (tmp_path / "flight_010" / "margins.csv").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight_010"]


def test_output_directory_that_is_a_file(campaign_dir, tmp_path, capsys):
    out = tmp_path / "out"
    out.write_text("not a directory")
    rc = main(["run", "--flight", "10", "--data", str(campaign_dir), "--out", str(out), "--no-report"])
    err = capsys.readouterr().err
    assert rc == 2 and f"{out}: output directory is a file, not a directory" in err and "Traceback" not in err
    rc = main(["run", "--flight", "10", "--data", str(campaign_dir), "--out", str(out / "sub"), "--no-report"])
    assert rc == 2 and "is a file" in capsys.readouterr().err


def test_a_file_where_the_flights_results_go_is_never_replaced(campaign_dir, tmp_path, capsys):
    """Issue 24: a file at OUT/flight_010 used to be moved aside silently."""
    (tmp_path / "flight_010").write_text("mine")
    rc = main(["run", "--flight", "10", "--data", str(campaign_dir), "--out", str(tmp_path), "--no-report"])
    assert rc == 2 and "flight_010: is a file, not a flight's results directory: nothing was replaced" in \
        capsys.readouterr().err
    assert (tmp_path / "flight_010").read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == \
        ["flight_010"]


@pytest.mark.parametrize("text", ["+1_0", "\u0661\u0660", "1e1", "10.0", " 10", "1234567"])
def test_a_flight_number_is_ascii_digits(text, capsys):
    assert main(["run", "--flight", text, "--no-report"]) == 2
    assert "is not a flight number" in capsys.readouterr().err


@pytest.mark.parametrize("body, words", [("a = " + "[" * 50000 + "]" * 50000, "nested too deeply"),
                                         ("[methods]\nmin_bins = 1" + "0" * 5000, "digits"),
                                         ("\ufeff[methods]\nmin_bins = 4\n", None)])
def test_settings_parser_errors_are_named_and_a_bom_is_accepted(body, words, tmp_path):
    from pipeline.errors import SettingsError
    from pipeline.settings import load_settings

    p = tmp_path / "s.toml"
    p.write_text(body, encoding="utf-8")
    if words is None:
        assert load_settings(p).methods.min_bins == 4
        return
    with pytest.raises(SettingsError, match=words) as exc:
        load_settings(p)
    assert str(p) in str(exc.value)


def test_a_stream_that_is_a_directory_is_a_usage_error(tmp_path, capsys):
    assert main(["watch", "--stream", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "is a directory, not a telemetry stream" in capsys.readouterr().err

"""The command line: ``margins simulate --format`` then ``margins import`` give the simulator's log back; the help
says what the modules do; errors exit 2 (usage, configuration) or 1 (data), naming the file, and write nothing."""
import numpy as np
import pyarrow.parquet as pq
import pytest

from pipeline.cli import main
from pipeline.convert import cli as ccli
from pipeline.convert.timebase import LOWPASS, STOPBAND_DB
from pipeline.convert.units import units_of
from pipeline.io.plausibility import GAP_FACTOR

from convert_cases import ADIR, FLIGHT

ONE = """aircraft = "lca-like"

[[segment]]
name = "F3_seg1"
flight = 3
duration_s = 8.9
gear_down = false
mach = 0.58
alt_ft = 14000.0
"""


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """``margins simulate --format h5 --jitter-ms 0.5 --rate nz_g=40`` of the small flight's campaign."""
    d = tmp_path_factory.mktemp("simulated")
    (d / "one.toml").write_text(ONE)
    code = main(["simulate", "-q", "--campaign", str(d / "one.toml"), "--aircraft-dir", str(ADIR), "--out",
                 str(d / "h5"), "--format", "h5", "--jitter-ms", "0.5", "--rate", "nz_g=40"])
    assert code == 0
    return d / "h5"


def test_simulate_format_then_import(simulated, small_flight, tmp_path, capsys):
    assert sorted(p.name for p in simulated.iterdir()) == ["flight_003.h5", "flight_003.map.toml",
                                                           "flight_003.truth.json"]
    code = main(["import", str(simulated / "flight_003.h5"), "--map", str(simulated / "flight_003.map.toml"),
                 "--out", str(tmp_path / "data")])
    out = capsys.readouterr().out
    assert code == 0 and "flight_003.h5 (HDF5) -> flight 3, aircraft lca-like: 8036 samples at 80 Hz" in out
    assert "nz_g         <- '/imu/az_mps2' [m/s² -> g (x 0.1019716), sign -1]: 40 Hz, cubic" in out
    assert f"-> {tmp_path / 'data' / 'flight_003.parquet'} (summary: " in out
    a = pq.read_table(small_flight["log"]).to_pandas()  # the same campaign and seed: the same flight
    b = pq.read_table(tmp_path / "data" / "flight_003.parquet").to_pandas()
    assert np.allclose(a["q_dps"], b["q_dps"], atol=1e-9) and np.array_equal(a["time_s"], b["time_s"])
    assert np.nanmax(np.abs(a["nz_g"] - b["nz_g"])) < 0.05  # 40 Hz and back: the band above 20 Hz is gone
    assert (tmp_path / "data" / "flight_003.import.json").is_file()


def test_the_help_describes_the_map_the_units_the_time_base_and_the_exit_codes(capsys):
    assert main(["import", "--help"]) == 0
    text = capsys.readouterr().out
    for words in ("--map MAP.toml", "--out DIR", "--flight N", "--aircraft NAME", "[time]", "[channels.<column>]",
                  "[metadata]", "sign = -1", "full_scale", "struct.field", "low-passed first", "NaN", "exit codes:",
                  "flight_<NNN>.import.json", "stability-margins[import]"):
        assert words in text, words
    for ch, units in ccli.HELP_UNITS.items():  # the help's table is the unit table
        assert units.split(", ") == units_of(ch)
    assert (ccli.HELP_LOWPASS, ccli.HELP_STOPBAND_DB, ccli.HELP_GAP) == (LOWPASS, STOPBAND_DB, GAP_FACTOR)
    assert main(["simulate", "--help"]) == 0
    assert "--format {parquet,csv,mat,mat73,h5,mf4}" in capsys.readouterr().out


def test_usage_and_configuration_errors_exit_2(simulated, tmp_path, capsys):
    src, mp = simulated / "flight_003.h5", simulated / "flight_003.map.toml"
    out = tmp_path / "out"
    bad_map = tmp_path / "bad.toml"
    bad_map.write_text(mp.read_text().replace('unit = "rad/s"', 'unit = "rad"'))
    no_flight = tmp_path / "noflight.toml"
    no_flight.write_text(mp.read_text().replace(f"flight = {FLIGHT}\n", ""))
    cases = [
        (["import", str(src), "--map", str(bad_map), "--out", str(out)], f"{bad_map}: [channels.q_dps] 'rad' is a unit"),
        (["import", str(tmp_path / "none.csv"), "--map", str(mp), "--out", str(out)], "none.csv: no such source file"),
        (["import", str(mp), "--map", str(mp), "--out", str(out)], "cannot tell the format from the suffix '.toml'"),
        (["import", str(src), "--map", str(mp), "--out", str(out), "--aircraft", "nope"], "nope.toml: aircraft definition not found"),
        (["import", str(src), "--map", str(no_flight), "--out", str(out)], "no flight number: --flight N"),
        (["import", str(src), "--map", str(mp)], "--out"),
        (["simulate", "--out", str(out), "--format", "csv", "--live", "--flight", "3"], "--format goes with"),
        (["simulate", "--out", str(out), "--jitter-ms", "1"], "--jitter-ms and --rate go with --format"),
        (["simulate", "--out", str(out), "--format", "csv", "--rate", "q=200"], "--rate 'q=200': expected CHANNEL=HZ"),
        (["simulate", "--out", str(out), "--format", "csv", "--jitter-ms", "7"], "--jitter-ms must be in [0, 5) ms"),
    ]
    for argv, words in cases:
        assert main(argv) == 2, argv
        assert words in capsys.readouterr().err, argv
    assert not out.exists()


def test_data_errors_exit_1_and_write_nothing(simulated, tmp_path, capsys):
    src, mp = simulated / "flight_003.h5", simulated / "flight_003.map.toml"
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(mp.read_text().replace('"/imu/q_rads"', '"/imu/q"'))
    out = tmp_path / "out"
    assert main(["import", str(src), "--map", str(wrong), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"margins import: {src}: missing channel '/imu/q' ([channels.q_dps] from)" in err
    assert not out.exists() or not any(out.iterdir())

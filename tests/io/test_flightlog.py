"""Flight-log ingest: every contract violation is a clear FlightLogError (file, channel, time)."""
import hashlib
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pipeline.errors import AircraftConfigError

from pipeline.io.flightlog import CHANNELS, FlightLogError, read_flight, write_flight

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
FS = 80.0


def make_df(n: int = 1600, fs: float = FS, seed: int = 0) -> pd.DataFrame:
    """A small contract-conformant log: 20 s at 80 Hz, stick at trim with a little noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    stick = 0.01 * rng.standard_normal(n)
    return pd.DataFrame({
        "time_s": t,
        "stick_pitch": stick,
        "p1_deg": 1.6 * stick,
        "p2_deg": 0.2 * rng.standard_normal(n),
        "q_dps": 0.1 * rng.standard_normal(n),
        "nz_g": 1.0 + 0.01 * rng.standard_normal(n),
        "mach": np.full(n, 0.5),
        "alt_ft": np.full(n, 10000.0),
        "gear_down": np.zeros(n, dtype=bool),
        "extra_temp_c": np.full(n, 15.0),
    })


def write(path: Path, df: pd.DataFrame, meta: dict | None = None, drop: tuple = ()) -> Path:
    """Parquet with schema metadata written directly with pyarrow (the contract, not our writer)."""
    md = {"flight": "8", "aircraft": "lca-like", "sample_rate_hz": "80.0"}
    md.update(meta or {})
    for k in drop:
        md.pop(k)
    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           **{k.encode(): str(v).encode() for k, v in md.items()}})
    pq.write_table(table, path)
    return path


def read(p, **kw):
    return read_flight(p, aircraft_dir=ADIR, **kw)


def test_good_log(tmp_path):
    p = write(tmp_path / "flight_008.parquet", make_df())
    f = read(p)
    assert f.flight == 8 and f.aircraft == "lca-like" and f.sample_rate_hz == 80.0
    assert list(f.data.columns[:len(CHANNELS)]) == list(CHANNELS) and "extra_temp_c" in f.data
    assert f.data["gear_down"].dtype == bool and f.data["q_dps"].dtype == np.float64
    assert f.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()
    assert f.warnings == [] and f.bad_spans == []
    assert f.span_is_clean(0.0, 20.0) is None
    assert f.name == "flight_008" and f.aircraft_def.name == "lca-like"


def test_write_flight_roundtrip(tmp_path):
    p = write_flight(make_df(), tmp_path / "flight_003.parquet", flight=3, aircraft="lca-like", sample_rate_hz=80)
    f = read(p)
    assert f.flight == 3 and f.warnings == []


def test_write_flight_keeps_an_off_contract_frame_as_it_is(tmp_path):
    df = make_df()
    df["q_dps"] = df["q_dps"].astype(np.float32)
    df["gear_down"] = df["gear_down"].astype(np.int8)
    p = write_flight(df, tmp_path / "flight_003.parquet", flight=3, aircraft="lca-like", sample_rate_hz=80,
                     extra_metadata={"tail": "PV-1"})
    schema = pq.read_schema(p)
    assert schema.field("q_dps").type == pa.float32() and schema.field("gear_down").type == pa.int8()
    assert "extra_temp_c" in schema.names and b"pandas" in schema.metadata
    f = read(p)
    assert f.metadata["tail"] == "PV-1"
    assert any("'q_dps'" in w and "float32" in w for w in f.warnings)
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob(".*"))


def test_write_flight_contract_types(tmp_path):
    df = make_df()
    df["alt_ft"] = df["alt_ft"].astype(np.float32)
    p = write_flight(df, tmp_path / "flight_003.parquet", flight=3, aircraft="lca-like", sample_rate_hz=80,
                     contract_types=True)
    schema = pq.read_schema(p)
    assert schema.names == list(CHANNELS)
    assert [str(t) for t in schema.types] == ["double"] * 8 + ["bool"]
    assert schema.metadata == {b"flight": b"3", b"aircraft": b"lca-like", b"sample_rate_hz": b"80.0"}
    f = read(p)
    assert f.flight == 3 and f.warnings == [] and "extra_temp_c" not in f.data
    # the bytes depend on the values only
    q = write_flight(df, tmp_path / "again" / "flight_003.parquet", flight=3, aircraft="lca-like",
                     sample_rate_hz=80.0, contract_types=True)
    assert q.read_bytes() == p.read_bytes()


@pytest.mark.parametrize("key", ["flight", "aircraft", "sample_rate_hz"])
def test_metadata_missing(tmp_path, key):
    p = write(tmp_path / "flight_008.parquet", make_df(), drop=(key,))
    with pytest.raises(FlightLogError, match=rf"flight_008\.parquet.*'{key}'"):
        read(p)


@pytest.mark.parametrize("key,value", [("flight", "eight"), ("sample_rate_hz", "fast"), ("sample_rate_hz", "-80")])
def test_metadata_invalid(tmp_path, key, value):
    p = write(tmp_path / "flight_008.parquet", make_df(), {key: value})
    with pytest.raises(FlightLogError, match=rf"flight_008\.parquet.*{key}"):
        read(p)


def test_unknown_aircraft(tmp_path):
    """An aircraft the log names but the aircraft directory lacks: a configuration error (exit 2 for
    `run`) naming the missing file and the log that names it."""
    p = write(tmp_path / "flight_008.parquet", make_df(), {"aircraft": "no-such-jet"})
    with pytest.raises(AircraftConfigError, match=r"no-such-jet\.toml: aircraft definition not found.*flight_008\.parquet") as exc:
        read(p)
    assert exc.value.exit_code == 2


def test_missing_channel_named(tmp_path):
    p = write(tmp_path / "flight_008.parquet", make_df().drop(columns=["q_dps", "nz_g"]))
    with pytest.raises(FlightLogError, match=r"flight_008\.parquet.*'q_dps', 'nz_g'"):
        read(p)


def test_wrong_dtype_named(tmp_path):
    df = make_df()
    df["q_dps"] = df["q_dps"].astype(str)
    with pytest.raises(FlightLogError, match=r"flight_008\.parquet: channel 'q_dps': dtype"):
        read(write(tmp_path / "flight_008.parquet", df))
    df = make_df()
    df["gear_down"] = np.where(df["gear_down"], "down", "up")
    with pytest.raises(FlightLogError, match=r"channel 'gear_down'.*not bool"):
        read(write(tmp_path / "flight_008.parquet", df))


def test_integer_channels_converted_with_warning(tmp_path):
    df = make_df()
    df["alt_ft"] = df["alt_ft"].astype(np.int32)
    df["gear_down"] = df["gear_down"].astype(np.int8)
    f = read(write(tmp_path / "flight_008.parquet", df))
    assert f.data["alt_ft"].dtype == np.float64 and f.data["gear_down"].dtype == bool
    assert any("'alt_ft'" in w and "int32" in w for w in f.warnings)
    assert any("'gear_down'" in w for w in f.warnings)


def test_time_backwards_names_time(tmp_path):
    df = make_df()
    t = df["time_s"].to_numpy().copy()
    t[1000] = t[998]  # 12.475 after 12.4875
    df["time_s"] = t
    with pytest.raises(FlightLogError, match=r"flight_008\.parquet: channel 'time_s': time goes backwards at t=12\.488 s"):
        read(write(tmp_path / "flight_008.parquet", df))
    t[1000] = t[999]
    df["time_s"] = t
    with pytest.raises(FlightLogError, match=r"channel 'time_s': time repeats at t=12\.488 s"):
        read(write(tmp_path / "flight_008.parquet", df))


def test_nan_time_is_fatal(tmp_path):
    df = make_df()
    df.loc[10, "time_s"] = np.nan
    with pytest.raises(FlightLogError, match=r"channel 'time_s': non-finite.*t=0\.113 s"):
        read(write(tmp_path / "flight_008.parquet", df))


def test_wrong_rate_vs_metadata(tmp_path):
    df = make_df()
    df["time_s"] = np.arange(len(df)) / 100.0  # logged at 100 Hz, metadata says 80
    with pytest.raises(FlightLogError, match=r"flight_008\.parquet: channel 'time_s': median sample interval.*80"):
        read(write(tmp_path / "flight_008.parquet", df))


def test_wrong_rate_vs_aircraft(tmp_path):
    df = make_df()
    df["time_s"] = np.arange(len(df)) / 100.0
    with pytest.raises(FlightLogError, match=r"channel 'time_s': sample_rate_hz=100.*FCS rate 80 Hz"):
        read(write(tmp_path / "flight_008.parquet", df, {"sample_rate_hz": "100"}))


def test_rate_within_one_percent_accepted(tmp_path):
    df = make_df()
    df["time_s"] = np.arange(len(df)) / 80.5
    f = read(write(tmp_path / "flight_008.parquet", df, {"sample_rate_hz": "80.5"}))
    assert f.sample_rate_hz == 80.5


def test_nan_run_is_a_warning_and_bad_span(tmp_path):
    df = make_df()
    df.loc[800:836, "q_dps"] = np.nan  # 37 samples, t = 10.000 .. 10.450
    f = read(write(tmp_path / "flight_008.parquet", df))
    assert f.bad_spans == [(10.0, 10.45, "q_dps", "37 NaN samples")]
    assert len(f.warnings) == 1
    assert re.search(r"flight_008\.parquet: channel 'q_dps': 37 NaN samples from t=10\.000 s to t=10\.450 s",
                     f.warnings[0])
    assert f.span_is_clean(0.0, 9.9) is None and f.span_is_clean(10.5, 20.0) is None
    why = f.span_is_clean(5.0, 10.2)
    assert "q_dps" in why and "t=10.000 s" in why and "flight_008.parquet" in why
    with pytest.raises(FlightLogError, match="q_dps"):
        f.require_clean(9.0, 11.0)
    assert np.isnan(f.data["q_dps"].iloc[810])  # data kept as recorded


def test_infinite_values_like_nan(tmp_path):
    df = make_df()
    df.loc[100:104, "nz_g"] = np.inf
    f = read(write(tmp_path / "flight_008.parquet", df))
    assert f.bad_spans == [(1.25, 1.3, "nz_g", "5 infinite samples")]


def test_gap_is_a_bad_span(tmp_path):
    df = make_df().drop(index=range(400, 440)).reset_index(drop=True)  # 0.5 s missing after t=4.9875
    f = read(write(tmp_path / "flight_008.parquet", df))
    (a, b, ch, why), = f.bad_spans
    assert ch == "time_s" and a == pytest.approx(4.9875) and b == pytest.approx(5.5) and "gap" in why
    assert "from t=4.98" in f.warnings[0] and f.span_is_clean(4.0, 6.0) is not None
    assert f.span_is_clean(6.0, 10.0) is None


def test_gear_nulls_are_a_bad_span(tmp_path):
    df = make_df()
    g = pd.array(df["gear_down"].to_numpy(), dtype="boolean")
    g[200:210] = pd.NA
    df["gear_down"] = g
    f = read(write(tmp_path / "flight_008.parquet", df))
    assert f.data["gear_down"].dtype == bool
    assert f.bad_spans == [(2.5, 2.6125, "gear_down", "10 null samples")]


def test_channel_map_argument(tmp_path):
    df = make_df().rename(columns={"q_dps": "QRATE_VOTED", "nz_g": "NZ_SENSOR"})
    p = write(tmp_path / "flight_008.parquet", df)
    with pytest.raises(FlightLogError, match="'q_dps'"):
        read(p)
    f = read(p, channel_map={"QRATE_VOTED": "q_dps", "NZ_SENSOR": "nz_g"})
    assert "q_dps" in f.data and "QRATE_VOTED" not in f.data
    np.testing.assert_array_equal(f.data["q_dps"].to_numpy(), df["QRATE_VOTED"].to_numpy())


def test_channel_map_from_aircraft(tmp_path):
    adir = tmp_path / "aircraft"
    adir.mkdir()
    src = (ADIR / "lca-like.toml").read_text() + '\n[channels]\nQRATE_VOTED = "q_dps"\n'
    (adir / "mapped.toml").write_text(src)
    df = make_df().rename(columns={"q_dps": "QRATE_VOTED"})
    p = write(tmp_path / "flight_008.parquet", df, {"aircraft": "mapped"})
    f = read_flight(p, aircraft_dir=adir)
    assert "q_dps" in f.data


def test_channel_map_conflict(tmp_path):
    df = make_df()
    df["QRATE"] = df["q_dps"]
    with pytest.raises(FlightLogError, match="'QRATE' maps onto 'q_dps'"):
        read(write(tmp_path / "flight_008.parquet", df), channel_map={"QRATE": "q_dps"})


def test_empty_and_unreadable_files(tmp_path):
    e = tmp_path / "flight_001.parquet"
    e.write_bytes(b"")
    with pytest.raises(FlightLogError, match=r"flight_001\.parquet: file is empty"):
        read(e)
    g = tmp_path / "flight_002.parquet"
    g.write_bytes(b"this is not parquet at all" * 10)
    with pytest.raises(FlightLogError, match=r"flight_002\.parquet: not a readable Parquet"):
        read(g)
    with pytest.raises(FlightLogError, match=r"flight_003\.parquet: cannot read"):
        read(tmp_path / "flight_003.parquet")
    z = write(tmp_path / "flight_004.parquet", make_df().iloc[:0], {"flight": "4"})
    with pytest.raises(FlightLogError, match=r"flight_004\.parquet: log has no samples"):
        read(z)


# --------------------------------------------------------------------------- metadata against the file


def test_flight_number_must_match_the_file_name(tmp_path):
    p = write(tmp_path / "flight_008.parquet", make_df(), {"flight": "7"})
    with pytest.raises(FlightLogError) as exc:
        read(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}: schema metadata 'flight' = 7 disagrees with the file name, which says flight 8")
    assert exc.value.key == "flight" and exc.value.file == str(p)
    assert read(write(tmp_path / "flight_0008.parquet", make_df())).flight == 8  # the number, not its digits
    assert read(write(tmp_path / "test-log.parquet", make_df())).flight == 8  # no flight_<NNN> name: nothing to check


@pytest.mark.parametrize("name", ["../aircraft/lca-like", str(ADIR / "lca-like"), "sub/lca-like", "sub\\lca-like",
                                  "lca like", "lca-like;x", "..", "lca-like\u00e9"])
def test_aircraft_must_be_a_name_in_the_aircraft_dir(tmp_path, name):
    # before, an absolute path loaded any *.toml on the disk; now only <aircraft-dir>/<name>.toml
    p = write(tmp_path / "flight_008.parquet", make_df(), {"aircraft": name})
    with pytest.raises(FlightLogError, match=r"flight_008\.parquet: schema metadata 'aircraft' = .*not an aircraft name"
                       ) as exc:
        read(p)
    assert exc.value.key == "aircraft" and exc.value.exit_code == 1
    assert "letters, digits, '_', '.' and '-' only" in str(exc.value)


def test_aircraft_name_with_dots_is_a_name(tmp_path):
    adir = tmp_path / "aircraft"
    adir.mkdir()
    (adir / "lca-like.v2_0.toml").write_text((ADIR / "lca-like.toml").read_text())
    f = read_flight(write(tmp_path / "flight_008.parquet", make_df(), {"aircraft": "lca-like.v2_0"}), aircraft_dir=adir)
    assert f.aircraft_def.path == adir / "lca-like.v2_0.toml"

"""The issue's round trips: the small flight exported in every format (its own clock and time unit, other channel
names, P1 in rad, q in rad/s, Nz as an acceleration in m/s² positive down, P2 counted the other way round, the
altitude in m, the stick in percent, MDF's airspeed in kt), imported back and run, gives the margins of the
original Parquet log within 1e-6 dB / deg; exported with a jittered time base and q at 200 Hz, within 0.05 dB /
0.2 deg.  The import's summary and the evidence pack of an imported log."""
import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipeline.convert.export import FORMATS, Style, export_flight
from pipeline.convert.importer import import_flight, sha256_of
from pipeline.run import run_flight

from convert_cases import ADIR, FLIGHT, margin_rows

MARGINS = ("gm_db", "gm_lower_db", "pm_deg")
JITTERED = Style(jitter_s=1e-3, rates={"q_dps": 200.0}, seed=1)  # 1 ms: 0.08 of a log frame, 0.2 of q's


def _round_trip(small_log, d, fmt, style=None):
    df, fs, aircraft = small_log
    data, mp = export_flight(df, d / "src", fmt, flight=FLIGHT, aircraft=aircraft, fs=fs, style=style)
    imp = import_flight(data, mp, d / "data", aircraft_dir=ADIR)
    run = run_flight(FLIGHT, data_dir=d / "data", out_dir=d / "out", aircraft_dir=ADIR, report=False)
    return imp, margin_rows(run)


def _numbers(row):
    return {k: v for k, v in row.items() if isinstance(v, float) or v is None}


def _worst(a_rows, b_rows, keys, *, relative=False):
    """The largest difference of ``keys`` over the rows (NaN in both: none; NaN in one: infinite); ``relative``:
    over ``max(1, |a|)`` (the rows' numbers are rounded to 10 significant digits)."""
    worst = 0.0
    for a, b in zip(a_rows, b_rows, strict=True):
        for k in keys:
            x, y = (math.nan if v is None else v for v in (a[k], b[k]))
            if not (math.isnan(x) and math.isnan(y)):
                d = abs(x - y) / (max(1.0, abs(x)) if relative else 1.0)
                worst = max(worst, d if not (math.isnan(x) or math.isnan(y)) else math.inf)
    return worst


@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_gives_the_same_margins(fmt, small_flight, small_log, tmp_path):
    imp, rows = _round_trip(small_log, tmp_path, fmt)
    ref = small_flight["rows"]
    assert [(r["segment"], r["source"], r["method"], r["status"]) for r in rows] == \
        [(r["segment"], r["source"], r["method"], r["status"]) for r in ref]
    assert _worst(ref, rows, MARGINS) <= 1e-6
    assert _worst(ref, rows, list(_numbers(ref[0])), relative=True) <= 1e-6  # every number: frequencies, intervals
    a, b = pq.read_table(small_flight["log"]).to_pandas(), pq.read_table(imp.log).to_pandas()
    assert list(b.columns) == list(a.columns) and len(a) == len(b)
    for c in a.columns:
        assert np.allclose(b[c].to_numpy(dtype=float), a[c].to_numpy(dtype=float), rtol=1e-12, atol=1e-9), c
    rec = imp.record
    assert all(ch["method"] == "on grid" and ch["gaps"] == [] for ch in rec["channels"].values())


@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_with_jitter_and_a_channel_at_another_rate(fmt, small_flight, small_log, tmp_path):
    imp, rows = _round_trip(small_log, tmp_path, fmt, JITTERED)
    q = imp.record["channels"]["q_dps"]
    assert q["method"] == "low-pass + cubic" and q["rate_hz"] == pytest.approx(200.0, rel=1e-4)
    assert q["jitter_frames"] == pytest.approx(0.2, abs=0.01)
    assert imp.record["channels"]["nz_g"]["method"] == "on grid"
    ref = small_flight["rows"]
    assert _worst(ref, rows, ("gm_db", "gm_lower_db")) <= 0.05
    assert _worst(ref, rows, ("pm_deg",)) <= 0.2


def test_the_summary_beside_the_log(small_log, tmp_path):
    df, fs, aircraft = small_log
    data, mp = export_flight(df, tmp_path / "src", "mf4", flight=FLIGHT, aircraft=aircraft, fs=fs, style=JITTERED)
    imp = import_flight(data, mp, tmp_path / "data", flight=7, aircraft_dir=ADIR)  # the command line's flight wins
    assert imp.log.name == "flight_007.parquet" and imp.summary_path == tmp_path / "data" / "flight_007.import.json"
    rec = json.loads(imp.summary_path.read_text(encoding="utf-8"))
    assert rec == imp.record and rec["schema"] == "margins-import/1" and rec["format"] == "MDF"
    assert (rec["flight"], rec["aircraft"], rec["sample_rate_hz"]) == (7, aircraft, fs)
    assert rec["source"] == {"file": data.name, "sha256": sha256_of(data)[0], "size": data.stat().st_size}
    assert rec["map"]["sha256"] == sha256_of(mp)[0] and rec["log"]["sha256"] == sha256_of(imp.log)[0]
    assert rec["time"]["origin_s"] == pytest.approx(1000.0, abs=1e-3) and rec["time"]["samples"] == len(df)
    mach, nz = rec["channels"]["mach"], rec["channels"]["nz_g"]
    assert mach["from"] == "ADC.TAS_KT" and mach["unit"] == "kt" and "ISA speed of sound" in mach["conversion"]
    assert nz["conversion"] == "m/s² -> g (x 0.1019716)" and nz["sign"] == -1
    assert nz["range"][0] < 1.0 < nz["range"][1] and nz["unit_out"] == "g"
    assert set(rec["channels"]["q_dps"]) >= {"rate_hz", "method", "jitter_frames", "gaps", "nan_samples", "range"}
    assert imp.lines[0].startswith(f"{data.name} (MDF) -> flight 7") and len(imp.lines) == 9
    assert any("q_dps" in line and "200 Hz, low-pass + cubic" in line for line in imp.lines)
    md = pq.read_schema(imp.log).metadata
    assert md[b"import_source"] == data.name.encode() and md[b"flight"] == b"7"
    again = import_flight(data, mp, tmp_path / "again", flight=7, aircraft_dir=ADIR)  # the same bytes again
    assert again.summary_path.read_bytes() == imp.summary_path.read_bytes()
    assert again.log.read_bytes() == imp.log.read_bytes()


def test_the_evidence_pack_records_the_import_summary(small_log, tmp_path):
    import zipfile

    from pipeline.evidence import layout
    from pipeline.evidence.pack import build_pack

    df, fs, aircraft = small_log
    data, mp = export_flight(df, tmp_path / "src", "csv", flight=FLIGHT, aircraft=aircraft, fs=fs)
    imp = import_flight(data, mp, tmp_path / "data", aircraft_dir=ADIR)
    pk = build_pack(FLIGHT, data_dir=tmp_path / "data", out_dir=tmp_path / "ev", aircraft_dir=ADIR, report=False)
    name = layout.import_name(FLIGHT)
    with zipfile.ZipFile(pk.path) as zf:
        man = json.loads(zf.read(layout.MANIFEST))
        readme = zf.read(layout.README).decode("utf-8")
        assert zf.read(name) == imp.summary_path.read_bytes()
    assert man["files"][name]["sha256"] == sha256_of(imp.summary_path)[0]
    assert f"| `{name}` |" in readme and layout.file_of(name, FLIGHT).shown == layout.IMPORT


def test_a_summary_not_of_the_log_is_packed_with_a_warning(small_log, tmp_path, monkeypatch):
    from pipeline.evidence import pack
    from pipeline.evidence.pack import build_pack

    said = []  # the logger itself (the command line's set-up stops 'pipeline' records at its own handler)
    monkeypatch.setattr(pack.log, "warning", lambda msg, *args: said.append(msg % args))

    df, fs, aircraft = small_log
    data, mp = export_flight(df, tmp_path / "src", "csv", flight=FLIGHT, aircraft=aircraft, fs=fs)
    imp = import_flight(data, mp, tmp_path / "data", aircraft_dir=ADIR)
    rec = json.loads(imp.summary_path.read_text(encoding="utf-8"))
    rec["log"]["sha256"] = "0" * 64  # as if the log had been changed after the import
    imp.summary_path.write_text(json.dumps(rec), encoding="utf-8")
    build_pack(FLIGHT, data_dir=tmp_path / "data", out_dir=tmp_path / "ev", aircraft_dir=ADIR, report=False)
    assert any("flight_003.import.json: not the summary of this flight log" in m for m in said), said

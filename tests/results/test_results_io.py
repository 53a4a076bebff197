"""results.json: validates against the shipped JSON Schema, reads back equal, refuses other versions;
margins.csv is derived from the same model; the docs are generated from it."""
import csv
import io
import json
import math
from pathlib import Path

import jsonschema
import pytest

from pipeline.errors import ResultsFileError
from pipeline.results.doc import markdown
from pipeline.results.io import read_results, results_json, results_schema, shipped_schema
from pipeline.results.schema import SCHEMA_VERSION, FlightResults
from pipeline.results.table import CSV_COLUMNS, csv_bytes
from pipeline.run import run_flight

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def flight10(campaign_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("res")
    o = run_flight(10, data_dir=campaign_dir, out_dir=out, aircraft_dir=ROOT / "configs" / "aircraft", report=False)
    return o, out / "flight_010"


def test_results_json_validates_against_the_shipped_schema(flight10):
    _, d = flight10
    doc = json.loads((d / "results.json").read_text())
    assert doc["schema_version"] == SCHEMA_VERSION
    jsonschema.Draft202012Validator(shipped_schema()).validate(doc)
    # the schema has teeth: a margin that is not a number, or an unknown field, is refused
    bad = json.loads(json.dumps(doc))
    bad["segments"][0]["estimates"][0]["margins"]["gm_db"] = "9 dB"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, shipped_schema())
    bad = json.loads(json.dumps(doc))
    bad["segments"][0]["surprise"] = 1
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, shipped_schema())


def test_shipped_schema_is_generated_from_the_model():
    assert shipped_schema() == results_schema()


def test_round_trip_gives_an_equal_object(flight10):
    o, d = flight10
    back = read_results(d / "results.json")
    assert isinstance(back, FlightResults)
    assert back == o.results
    assert results_json(back) == (d / "results.json").read_bytes()
    assert csv_bytes(back) == (d / "margins.csv").read_bytes()  # the CSV is derived from the model alone


@pytest.mark.parametrize("version", [0, 1, 3, "2", None])
def test_other_schema_versions_are_refused_with_a_message(flight10, tmp_path, version):
    _, d = flight10
    doc = json.loads((d / "results.json").read_text())
    if version is None:
        del doc["schema_version"]
    else:
        doc["schema_version"] = version
    p = tmp_path / "results.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(ResultsFileError, match=rf"{p.name}: .*(schema version|no schema_version).*reads version "
                                               rf"{SCHEMA_VERSION} only"):
        read_results(p)


def test_a_foreign_file_is_refused(tmp_path):
    p = tmp_path / "x.json"
    p.write_text(f'{{"schema_version": {SCHEMA_VERSION}, "flight": "eight"}}')
    with pytest.raises(ResultsFileError, match=f"not a valid version-{SCHEMA_VERSION} results file"):
        read_results(p)
    p.write_text("not json")
    with pytest.raises(ResultsFileError, match="not a readable results file"):
        read_results(p)


def test_margins_csv_rows_follow_the_model(flight10):
    o, d = flight10
    rows = list(csv.DictReader(io.StringIO((d / "margins.csv").read_text())))
    assert list(rows[0]) == CSV_COLUMNS
    ests = [(s, e) for s in o.results.segments for e in s.estimates]
    assert len(rows) == len(ests) == 8
    for r, (s, e) in zip(rows, ests):
        assert (r["segment"], r["source"], r["method"], r["status"]) == (s.segment.name, e.source, e.method, e.status)
        gm = e.margins.gm_db
        assert (r["gm_db"] == "NaN") if gm is None else math.isclose(float(r["gm_db"]), gm, abs_tol=0.005)
        # usable exactly when the status starts with ok, on bound or extrapolated (DESIGN.md §5)
        assert e.usable == r["status"].startswith(("ok", "on bound", "extrapolated"))


def test_only_method_iv_stores_a_noise_spectrum_on_its_band(flight10):
    """``fit.noise``: Method IV's estimates (flight and replay) on every bin of their source's spectra, densities
    positive; every other estimate without one."""
    o, _ = flight10
    seen = 0
    for s in o.results.segments:
        for e in s.estimates:
            noise = e.fit.noise if e.fit is not None else None
            if e.method != "IV":
                assert noise is None, (s.segment.name, e.source, e.method)
                continue
            seen += 1
            assert noise.f_hz == s.source_data(e.source).spectra.f_hz
            assert min(noise.s_qq) > 0 and min(noise.s_nn) > 0
            assert len(noise.s_qq) == len(noise.s_nn) == len(noise.s_qn_re) == len(noise.s_qn_im) == len(noise.f_hz)
            # a covariance: the cross-density never exceeds the geometric mean of the two powers
            assert all(re * re + im * im <= qq * nn * (1 + 1e-6) for re, im, qq, nn in
                       zip(noise.s_qn_re, noise.s_qn_im, noise.s_qq, noise.s_nn))
    assert seen == 2 * len(o.results.segments) > 0  # flight data and replay of every segment


def test_results_doc_is_generated_from_the_model():
    assert (ROOT / "docs" / "results.md").read_text() == markdown()

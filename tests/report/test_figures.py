"""Figures of the flight report (pipeline.figures): every figure draws for the flight-8 results,
from the in-memory results and from results.json alike, and a segment without Method III (or
without data) gets its figures with the reason written on them instead of an exception."""
import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.text import Text

from pipeline.report import figures
from pipeline.results import fmt
from pipeline.run import RunConfig, run_flight

ROOT = Path(__file__).resolve().parents[2]
REASON = "too few excited bins (q: 2, Nz: 1; need 4) above the -35/-20 dB cut-offs"


def _data_dir(tmp_path_factory) -> Path:
    if (ROOT / "data" / "flight_008.parquet").exists():
        return ROOT / "data"
    from pipeline.sim import write_campaign

    out = tmp_path_factory.mktemp("data8")
    write_campaign(out, seed=0, campaign_path=ROOT / "configs" / "campaign" / "default.toml",
                   aircraft_dir=ROOT / "configs" / "aircraft", flights=[8])
    return out


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Flight 8's results as run_flight hands them to the report (numpy arrays)."""
    import pipeline.report.html as rep

    captured = {}

    def capture(results, rows, out_dir, **kw):
        captured["results"], captured["rows"] = results, rows
        return []

    mp = pytest.MonkeyPatch()
    mp.setattr(rep, "write_report", capture)
    try:
        run_flight(8, data_dir=_data_dir(tmp_path_factory), out_dir=tmp_path_factory.mktemp("out8"),
                   aircraft_dir=ROOT / "configs" / "aircraft",
                   config=RunConfig(overrides_dir=ROOT / "configs" / "segments"), report=True)
    finally:
        mp.undo()
    return captured["results"]


@pytest.fixture(scope="module")
def results_json(results):
    """The same results read back from JSON (lists, None for NaN)."""
    return json.loads(fmt.json_bytes(results))


def _texts(fig: Figure) -> str:
    return " ".join(t.get_text() for t in fig.findobj(Text))


def _no_method_iii(seg: dict) -> dict:
    """A segment whose Method III could not give margins (NaN, status with the reason)."""
    s = copy.deepcopy(seg)
    for src in ("flight", "replay"):
        for m in s[src]["methods"]:
            if m["method"] == "III":
                m["margins"] = {k: math.nan for k in m["margins"]}
                m["status"] = REASON
                m["crossings"], m["zone"] = [], None
                m["fit"] = None
                n = len(np.asarray(m["beta"]["f_hz"]))
                m["beta"] = {"f_hz": m["beta"]["f_hz"], "gain_db": [None] * n, "phase_deg": [None] * n}
        s[src].pop("fit_plant", None)
        s[src]["spectra"].pop("H_q_fit", None)
        s[src]["spectra"].pop("H_nz_fit", None)
    return s


def _bad_data(seg: dict) -> dict:
    """A segment that was not analysed (what run.py keeps for bad data)."""
    return {"segment": copy.deepcopy(seg["segment"]), "linear": copy.deepcopy(seg["linear"]),
            "failed": "NaN run in q_dps from 350.000 s to 351.000 s"}


def _all(seg, res):
    return {"input": figures.fig_input_quality(seg), "methods": figures.fig_methods_nichols(seg, res),
            "spectra": figures.fig_spectra(seg, "flight", res), "freqresp": figures.fig_freq_response(seg, "flight"),
            "nichols_replay": figures.fig_nichols(seg, "replay", res),
            "nichols_flight": figures.fig_nichols(seg, "flight", res)}


@pytest.mark.parametrize("which", ["memory", "json"])
def test_every_figure_draws_for_every_segment(results, results_json, which):
    res = results if which == "memory" else results_json
    assert isinstance(figures.fig_envelope(res), Figure)
    assert len(res["segments"]) == 5
    for seg in res["segments"]:
        for name, fig in _all(seg, res).items():
            assert isinstance(fig, Figure), name
            fig.canvas.draw()  # drawing, not only building, must work


def test_nichols_axes_in_degrees_and_db(results):
    seg = next(s for s in results["segments"] if s["segment"]["name"] == "F8_seg4")
    ax = figures.fig_nichols(seg, "flight", results).axes[0]
    assert ax.get_xlim() == (-360.0, 0.0)
    assert "deg" in ax.get_xlabel() and "dB" in ax.get_ylabel()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for want in ("Method III", "linear model", "XLB (lower bounds)", "XUB (upper bounds)", "exclusion zone"):
        assert want in labels


def test_wrap_phase():
    np.testing.assert_allclose(figures.wrap_phase([-180.0, 0.0, 10.0, -370.0, 246.0]),
                               [-180.0, -360.0, -350.0, -10.0, -114.0])
    assert np.isnan(figures.wrap_phase([None])[0])


@pytest.mark.parametrize("which", ["memory", "json"])
def test_method_iii_nan_shows_reason(results, results_json, which):
    res = results if which == "memory" else results_json
    seg = _no_method_iii(res["segments"][0])
    figs = _all(seg, res)
    for name, fig in figs.items():
        assert isinstance(fig, Figure), name
        fig.canvas.draw()
    for name in ("nichols_flight", "nichols_replay", "freqresp"):
        assert "too few excited bins" in _texts(figs[name]).replace("\n", " "), name


def test_bad_data_segment_shows_reason(results_json):
    seg = _bad_data(results_json["segments"][1])
    for name, fig in _all(seg, results_json).items():
        assert isinstance(fig, Figure), name
        fig.canvas.draw()
        assert "NaN run in q_dps" in _texts(fig).replace("\n", " "), name


def test_render_all_writes_png_files(results_json, tmp_path):
    res = copy.deepcopy(results_json)
    res["segments"] = res["segments"][:1] + [_bad_data(res["segments"][1])]
    out = figures.render_all(res, tmp_path, workers=1)
    assert set(out) == set(figures.figure_names(res))
    for name, (path, uri) in out.items():
        assert path.exists() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert uri.startswith("data:image/png;base64,")

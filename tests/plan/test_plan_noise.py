"""The noise model (pipeline/plan/noise.py): the default against the simulator, and the campaign's own read from
hand-written results (``RESULTS_DIR/noise.json`` and ``flight_*/results.json``'s ``estimates[i].fit.noise``)."""
import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import UsageError
from pipeline.io.aircraft_file import load_aircraft
from pipeline.plan.noise import (MAX_COHERENCE, NoiseModel, default_noise, noise_from_results, read_measured_noise,
                                 select_noise)

ROOT = Path(__file__).resolve().parents[2]
F = [0.1, 1.0, 2.0, 5.0]


@pytest.fixture(scope="module")
def aircraft():
    return load_aircraft("lca-like", ROOT / "configs" / "aircraft")


def _arrays(k: float, cross=(0.0, 0.0)) -> dict:
    return {"f_hz": F, "s_qq": [k * 1e-3] * 4, "s_nn": [k * 1e-5] * 4, "s_qn_re": [cross[0]] * 4,
            "s_qn_im": [cross[1]] * 4}


def _entry(segment, mach, alt, gear, k, flight=8) -> dict:
    return {"flight": flight, "segment": segment, "mach": mach, "alt_ft": alt, "gear_down": gear, **_arrays(k)}


def _results(segments) -> dict:
    """A results.json as plain JSON: only the fields the reader looks at (and a few it must skip)."""
    out = []
    for name, mach, alt, gear, k in segments:
        est = [{"source": "flight", "method": "III", "fit": {"x": {}}},
               {"source": "replay", "method": "IV", "fit": {"noise": _arrays(100.0)}},
               {"source": "flight", "method": "IV", "fit": {"x": {}, "noise": _arrays(k)}}]
        out.append({"segment": {"name": name, "mach": mach, "alt_ft": alt, "gear_down": gear}, "estimates": est})
    out.append({"segment": {"name": "F9_seg9", "mach": 0.5, "alt_ft": 1e4, "gear_down": False},
                "estimates": [{"source": "flight", "method": "IV", "fit": None}]})  # a failed fit: no noise
    return {"schema_version": 2, "flight": 8, "segments": out}


def test_the_default_is_the_simulators_noise_through_the_closed_loop(aircraft):
    """Sensor noise alone is white at the outputs before the loop closes (density sigma^2 dt); the model is a
    stationary density from 0 to Nyquist whose window covariance of white noise is sigma^2 dt T exactly."""
    from pipeline.sim.config import SimConfig

    quiet = SimConfig(turbulence_sigma_mps=0.0)
    nz = default_noise(aircraft, mach=0.58, alt_ft=14000.0, gear_down=False, sim=quiet)
    assert nz.stationary and nz.f_hz[0] == 0.0 and nz.f_hz[-1] == 40.0
    assert nz.label == "default" and "simulator" in nz.source
    hi = nz.f_hz > 30.0  # far above the loop's bandwidth the feedback is gone: the sensors' own noise
    assert np.allclose(nz.s_qq[hi], 0.08 ** 2 / 80.0, rtol=0.05) and np.allclose(nz.s_nn[hi], 0.015 ** 2 / 80.0,
                                                                                rtol=0.05)
    white = NoiseModel(nz.f_hz, np.full(len(nz.f_hz), 2.0), np.full(len(nz.f_hz), 3.0),
                       np.full(len(nz.f_hz), 0.5 + 0j), "white", (), True)
    C = white.covariance([0.3, 1.0, 4.0], 1600, 80.0)
    assert np.allclose(C[:, 0, 0], 2.0 * 20.0) and np.allclose(C[:, 1, 1], 3.0 * 20.0)
    assert np.allclose(C[:, 0, 1], 0.5 * 20.0) and np.allclose(C[:, 1, 0], 0.5 * 20.0)
    turb = default_noise(aircraft, mach=0.58, alt_ft=14000.0, gear_down=False)
    lo = (nz.f_hz > 0.1) & (nz.f_hz < 1.0)
    assert np.all(turb.s_qq[lo] > nz.s_qq[lo])  # turbulence adds where the airframe responds


def test_without_a_physical_realisation_the_turbulence_is_left_out_and_said():
    """The F-16 file's tables (fitted to JSBSim's elevon responses) realise Z_alpha > 0: no gust response can be
    derived from them; the default is the sensors' noise through the loop, labelled."""
    f16 = load_aircraft("f16", ROOT / "configs" / "aircraft")
    nz = default_noise(f16, mach=0.5, alt_ft=10000.0, gear_down=False)
    assert nz.label == "default (no turbulence)" and "Z_alpha = +25 1/s" in nz.source and "optimistic" in nz.source
    from pipeline.sim.config import SimConfig

    quiet = default_noise(f16, mach=0.5, alt_ft=10000.0, gear_down=False, sim=SimConfig(turbulence_sigma_mps=0.0))
    assert np.allclose(quiet.s_qq, nz.s_qq) and quiet.label == "default"


@pytest.mark.slow
def test_the_default_is_what_the_simulator_leaves_in_method_ivs_residuals(aircraft):
    """The planned input flown by the design airframe in the simulator's default noise and turbulence (20 seeds):
    the residuals of the true closed-loop model have the default model's window covariance, within 15 % on
    average over the band in each channel."""
    from types import SimpleNamespace

    from pipeline.estimate.methods.closed_loop import ClosedLoop
    from pipeline.estimate.spectra.transform import spectrum
    from pipeline.plan.bound import planned_window
    from pipeline.sim.closed_loop import simulate_closed_loop

    mach, alt, gear = 0.546, 12000.0, False
    sp = aircraft.model_at(mach, alt, gear)
    stick, _ = planned_window(aircraft, 1.0, 1.0)
    fs, lead = aircraft.sample_rate_hz, 1600
    acc = []
    for seed in range(20):
        out = simulate_closed_loop(aircraft, sp, gear_down=gear, stick=np.r_[np.zeros(lead), stick], mach=mach,
                                   alt_ft=alt, rng=np.random.default_rng(seed))
        f, P1 = spectrum(out["p1_deg"][lead:], fs=fs)
        pq, pn = ClosedLoop(aircraft, SimpleNamespace(f_hz=f, P1=P1), gear, mach, alt)(sp.as_vector())
        e = np.stack([spectrum(out["q_dps"][lead:], fs=fs)[1] - pq, spectrum(out["nz_g"][lead:], fs=fs)[1] - pn])
        acc.append(np.einsum("if,jf->fij", e, e.conj()))
    S = np.mean(acc, axis=0)
    C = default_noise(aircraft, mach=mach, alt_ft=alt, gear_down=gear).covariance(f, len(stick), fs)
    for i in range(2):
        assert 0.85 < np.mean(S[:, i, i].real / C[:, i, i].real) < 1.15


def test_the_campaigns_noise_json_is_read_and_the_nearest_points_used(tmp_path, aircraft):
    (tmp_path / "noise.json").write_text(json.dumps([
        _entry("F8_seg3", 0.58, 14000.0, False, 1.0), _entry("F8_seg4", 0.538, 9500.0, False, 3.0),
        _entry("F7_seg4", 0.447, 4000.0, True, 9.0, flight=7)]))
    got, where = read_measured_noise(tmp_path)
    assert where.endswith("noise.json") and [m.label for m in got] == ["F8_seg3", "F8_seg4", "F7_seg4"]
    one = noise_from_results(tmp_path, aircraft=aircraft, mach=0.57, alt_ft=13000.0, gear_down=False,
                             mach_tol=0.02, alt_tol_ft=2000.0)
    assert one.points == ("F8_seg3",) and not one.stationary and one.label == "measured: F8_seg3"
    assert "F8_seg3 (Mach 0.580, 14000 ft)" in one.source
    assert np.allclose(one.at([1.0])[0, 0, 0], 1e-3)
    both = noise_from_results(tmp_path, aircraft=aircraft, mach=0.55, alt_ft=11000.0, gear_down=False,
                              mach_tol=0.05, alt_tol_ft=5000.0)
    assert both.points == ("F8_seg4", "F8_seg3")  # nearest first, both averaged
    assert np.allclose(both.at(F)[:, 0, 0], 2e-3) and np.allclose(both.at(F)[:, 1, 1], 2e-5)
    assert np.allclose(both.covariance([1.0], 800, 80.0)[0, 0, 0], 2e-3 * 10.0)  # measured: density x T


def test_nothing_near_falls_back_to_the_default_and_says_why(tmp_path, aircraft):
    (tmp_path / "noise.json").write_text(json.dumps([_entry("F8_seg3", 0.58, 14000.0, False, 1.0)]))
    fb = noise_from_results(tmp_path, aircraft=aircraft, mach=0.58, alt_ft=14000.0, gear_down=True)
    assert fb.stationary and fb.label == "default" and fb.source.startswith("no measured test point within")
    assert "same gear" in fb.source and "the simulator's sensor noise" in fb.source
    empty = tmp_path / "empty"
    empty.mkdir()
    fb = noise_from_results(empty, aircraft=aircraft, mach=0.58, alt_ft=14000.0, gear_down=False)
    assert fb.source.startswith("no measured noise spectrum in") and fb.stationary


def test_results_json_files_are_read_as_plain_json(tmp_path, aircraft):
    """Without noise.json: Method IV's flight-data estimates of each flight_*/results.json (replay, other methods
    and estimates without ``fit.noise`` skipped)."""
    for n, segs in ((8, [("F8_seg3", 0.58, 14000.0, False, 2.0)]), (10, [("F10_seg1", 0.385, 2000.0, True, 5.0)])):
        (tmp_path / f"flight_{n:03d}").mkdir()
        (tmp_path / f"flight_{n:03d}" / "results.json").write_text(json.dumps(_results(segs)))
    got, where = read_measured_noise(tmp_path)
    assert [m.label for m in got] == ["F8_seg3", "F10_seg1"] and "2 files" in where
    sel = select_noise(got, mach=0.38, alt_ft=2500.0, gear_down=True, mach_tol=0.05, alt_tol_ft=5000.0)
    assert sel.points == ("F10_seg1",) and np.allclose(sel.s_qq, 5e-3)
    (tmp_path / "noise.json").write_text(json.dumps([_entry("X_seg1", 0.38, 2500.0, True, 7.0)]))
    got, _ = read_measured_noise(tmp_path)  # the campaign's file, when there is one, is read instead
    assert [m.label for m in got] == ["X_seg1"]


def test_an_overshooting_cross_spectrum_is_shrunk_to_a_valid_density(tmp_path):
    e = _entry("F8_seg3", 0.58, 14000.0, False, 1.0)
    e["s_qn_re"] = [1e-3] * 4  # |s_qn|^2 > s_qq s_nn: not a density
    (tmp_path / "noise.json").write_text(json.dumps([e]))
    (m,), _ = read_measured_noise(tmp_path)
    c = np.abs(m.noise.s_qn) / np.sqrt(m.noise.s_qq * m.noise.s_nn)
    assert np.allclose(c, MAX_COHERENCE)
    assert np.all(np.linalg.eigvalsh(m.noise.at(F)) > 0)


@pytest.mark.parametrize("change, match", [
    (lambda e: e.pop("s_nn"), r"'0\.s_nn': Field required"),
    (lambda e: e.update(f_hz=[0.1, 1.0, 0.5, 5.0]), "f_hz must be strictly increasing"),
    (lambda e: e.update(s_qq=[1e-3, -1.0, 1e-3, 1e-3]), "s_qq and s_nn must be positive"),
    (lambda e: e.update(s_qq=[1e-3, 1e-3]), "must be lists of one length"),
    (lambda e: e.update(s_qq=["a"] * 4), r"'0\.s_qq': Value error, could not convert"),
    (lambda e: e.update(gear_down="maybe"), r"'0\.gear_down': Input should be a valid boolean"),
])
def test_a_malformed_spectrum_names_the_file_and_the_entry(tmp_path, change, match):
    e = _entry("F8_seg3", 0.58, 14000.0, False, 1.0)
    change(e)
    (tmp_path / "noise.json").write_text(json.dumps([e]))
    with pytest.raises(UsageError, match=match) as ei:
        read_measured_noise(tmp_path)
    assert "noise.json" in str(ei.value)


def test_a_bad_results_directory_or_file_is_a_usage_error(tmp_path):
    with pytest.raises(UsageError, match="not a directory"):
        read_measured_noise(tmp_path / "nowhere")
    (tmp_path / "flight_008").mkdir()
    (tmp_path / "flight_008" / "results.json").write_text("{not json")
    with pytest.raises(UsageError, match=r"flight_008/results.json: cannot be read as JSON"):
        read_measured_noise(tmp_path)
    bad = _results([("F8_seg3", 0.58, 14000.0, False, 1.0)])
    bad["segments"][0]["estimates"][2]["fit"]["noise"]["s_qq"] = [0.0] * 4
    (tmp_path / "flight_008" / "results.json").write_text(json.dumps(bad))
    with pytest.raises(UsageError, match=r"F8_seg3: fit\.noise: s_qq and s_nn must be positive"):
        read_measured_noise(tmp_path)

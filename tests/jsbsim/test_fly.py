"""Flights flown by JSBSim (margins simulate --engine jsbsim): the truth's margins against JSBSim's own flight,
and logs the pipeline reads."""
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from pipeline.estimate.margins.classical import loop_margins  # noqa: E402
from pipeline.io.aircraft_file import load_aircraft  # noqa: E402
from pipeline.jsbsim.fly import fly_block, true_loop  # noqa: E402
from pipeline.jsbsim.model import JSBSimAirframe, working_copy  # noqa: E402
from pipeline.sim.config import SimConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    root, name, half = working_copy("f16", tmp_path_factory.mktemp("f16"), cg_shift_in=9.0)
    return JSBSimAirframe(root, name, half), load_aircraft(ADIR / "f16.toml")


def _growth(af, ac, seg, gain) -> tuple[float, float]:
    """q's rms (deg/s) 2-5 s after a stick pulse and over the last 4 s of 20, in still air without sensor noise."""
    still = SimConfig(turbulence_sigma_mps=0.0, q_noise_dps=0.0, nz_noise_g=0.0)
    stick = np.zeros(80 * 20)
    stick[80:100] = 0.2
    cols, _ = fly_block(af, ac, seg, stick, config=still, rng=np.random.default_rng(0), loop_gain=gain)
    q = cols["q_dps"]
    return float(np.std(q[160:400])), float(np.std(q[-320:]))


def test_the_truths_gain_margins_are_where_jsbsim_goes_unstable(flown):
    """Independent truth: the loop gain raised (lowered) past the predicted upper (lower) gain margin makes
    JSBSim's nonlinear flight unstable; just inside it, the flight settles."""
    af, ac = flown
    seg = dict(mach=0.55, alt_ft=10000.0, gear_down=False)
    loop = true_loop(ac, af.linearise(0.55, 10000.0, False))
    m = loop_margins(loop)
    # stable but for one neutral pole at z = 1: the Nz integral cancels Nz's zero at s = 0 (Nz = V/g gamma'),
    # so the flight-path angle is free, as in the aircraft (the truth sidecar keeps the margins only)
    z = np.linalg.eigvals(loop.closed_loop_matrix())
    neutral = np.abs(z - 1.0) < 1e-9
    assert neutral.sum() == 1 and np.max(np.abs(z[~neutral])) < 1.0
    assert 8.0 < m.gm_db < 16.0 and -12.0 < m.gm_lower_db < -6.0
    up, low = 10 ** (m.gm_db / 20), 10 ** (m.gm_lower_db / 20)
    assert _growth(af, ac, seg, up * 1.15)[1] > 1.0  # a sustained (saturating) oscillation at the phase crossover
    assert _growth(af, ac, seg, up / 1.15)[1] < 0.02  # settled
    early, late = _growth(af, ac, seg, low / 1.15)
    assert late > 1.2 * early  # the unstable airframe diverges without enough gain
    early, late = _growth(af, ac, seg, low * 1.15)
    assert late < early


@pytest.mark.slow  # three processes, two JSBSim flights
def test_simulate_engine_jsbsim_writes_logs_the_pipeline_reads(tmp_path):
    camp = tmp_path / "c.toml"
    camp.write_text('aircraft = "f16"\n\n[[segment]]\nname = "F3_seg1"\nflight = 3\nduration_s = 20.0\n'
                    'gear_down = false\nmach = 0.5\nalt_ft = 9000.0\n')
    exe = [sys.executable, "-m", "pipeline"]
    sim = subprocess.run(exe + ["simulate", "--engine", "jsbsim", "--campaign", str(camp), "--out", str(tmp_path / "d"),
                                "--aircraft-dir", str(ADIR), "--seed", "4"], capture_output=True, text=True)
    assert sim.returncode == 0, sim.stderr
    assert sim.stdout.split() == [str(tmp_path / "d" / "flight_003.parquet"), str(tmp_path / "d" / "flight_003.truth.json")]
    truth = json.loads((tmp_path / "d" / "flight_003.truth.json").read_text())
    assert truth["engine"] == {"name": "jsbsim", "model": "f16", "cg_shift_in": 9.0, "rate_hz": 960.0}
    (t,) = truth["segments"]
    assert t["complex_nz_zeros"] and t["true_params"]["b"] < 0 < t["design_params"]["b"]  # flown aft, table stock
    run = subprocess.run(exe + ["run", "--flight", "3", "--data", str(tmp_path / "d"), "--out", str(tmp_path / "o"),
                                "--aircraft-dir", str(ADIR), "--no-report", "-q"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    rows = list(csv.DictReader(open(tmp_path / "o" / "flight_003" / "margins.csv", encoding="utf-8")))
    iv = [r for r in rows if (r["source"], r["method"]) == ("flight", "IV")]
    assert [r["segment"] for r in iv] == ["F3_seg1"]
    assert abs(float(iv[0]["start_s"]) - t["start_s"]) < 0.5
    assert abs(float(iv[0]["pm_deg"]) - t["true_margins"]["pm_deg"]) < 5.0  # a margin, of the right size
    assert "about the aircraft file's general table" in iv[0]["status"]
    # the replay flies the paper's table: IV fits it as such (not about the general table) and recovers its margins
    (rp,) = [r for r in rows if (r["source"], r["method"]) == ("replay", "IV")]
    assert "general table" not in rp["status"], rp["status"]
    assert abs(float(rp["gm_db"]) - float(rp["linear_gm_db"])) < 0.1 and abs(float(rp["pm_deg"]) - float(rp["linear_pm_deg"])) < 0.5
    # the truth is at the condition the pipeline reports the segment at: the window's mean Mach and altitude
    assert abs(float(iv[0]["mach"]) - t["window_mach"]) < 2e-3 and abs(float(iv[0]["alt_ft"]) - t["window_alt_ft"]) < 20
    again = subprocess.run(exe + ["simulate", "--engine", "jsbsim", "--campaign", str(camp), "--out",
                                  str(tmp_path / "d2"), "--aircraft-dir", str(ADIR), "--seed", "4"], capture_output=True)
    assert again.returncode == 0
    for f in ("flight_003.parquet", "flight_003.truth.json"):  # reproducible: the same seed, the same bytes
        assert (tmp_path / "d" / f).read_bytes() == (tmp_path / "d2" / f).read_bytes()


def test_engine_options_go_with_the_jsbsim_engine():
    out = subprocess.run([sys.executable, "-m", "pipeline", "simulate", "--jsbsim-model", "f16"], capture_output=True,
                         text=True)
    assert out.returncode == 2 and "go with --engine jsbsim" in out.stderr


@pytest.mark.slow  # two JSBSim flights, each estimated
def test_method_iv_says_when_its_model_does_not_hold_a_jsbsim_flight(flown, tmp_path):
    """Still air, the F-16 9 in aft: at the campaign's stick amplitude (about -1 to +2.7 g) the airframe's
    response is not the linear two-state model's, and IV's whitened residual shows it (the ``unmodelled``
    note); at 0.3 of it the response is linear enough, the residual is white and the lower gain margin
    is much closer to the linearisation's."""
    import dataclasses

    from pipeline.jsbsim.fly import fly_flight
    from pipeline.run import run_flight
    from pipeline.sim.campaign import write_flight_files

    af, ac = flown
    seg = {"name": "F1_seg1", "flight": 1, "duration_s": 20.0, "gear_down": False, "mach": 0.45, "alt_ft": 6000.0}
    err, status = {}, {}
    for amp in (1.0, 0.3):
        cfg = dataclasses.replace(SimConfig(), turbulence_sigma_mps=0.0, stick_amplitude=amp)
        df, truth = fly_flight(ac, 1, [seg], airframe=af, config=cfg, seed=0)
        write_flight_files(tmp_path / f"d{amp}", df, truth)
        out = run_flight(1, data_dir=tmp_path / f"d{amp}", out_dir=tmp_path / f"o{amp}", aircraft_dir=ADIR, report=False)
        (t,) = truth["segments"]
        (e,) = [e for s in out.results.segments if abs(s.segment.start_s - t["start_s"]) < 1.0
                for e in s.estimates if (e.source, e.method) == ("flight", "IV")]
        status[amp] = e.status
        err[amp] = abs(e.margins.gm_lower_db - t["true_margins"]["gm_lower_db"])
    assert status[1.0].startswith("ok; ") and "unmodelled: residual not white" in status[1.0], status
    assert "unmodelled" not in status[0.3], status
    assert err[0.3] < 1.0 < err[1.0], err


@pytest.mark.slow  # a JSBSim flight and two linearisations
def test_the_truth_is_the_airframe_at_the_windows_mean_condition(flown):
    """The full 3-2-1-1 slows the airframe: the truth is JSBSim's linearisation at the mean Mach and altitude of
    the log over the analysis window (independently recomputed here), the trim point's kept beside it."""
    from pipeline.jsbsim.fly import fly_flight

    af, ac = flown
    seg = {"name": "F1_seg1", "flight": 1, "duration_s": 20.0, "gear_down": False, "mach": 0.45, "alt_ft": 6000.0}
    df, truth = fly_flight(ac, 1, [seg], airframe=af, config=SimConfig(turbulence_sigma_mps=0.0), seed=0)
    (t,) = truth["segments"]
    w = (df["time_s"] >= t["window_start_s"]) & (df["time_s"] <= t["window_end_s"])
    m, h = float(df["mach"][w].mean()), float(df["alt_ft"][w].mean())
    assert t["window_mach"] == pytest.approx(m, abs=1e-9) and t["window_alt_ft"] == pytest.approx(h, abs=1e-6)
    assert m < 0.445  # the manoeuvre's drag: slower than the trim point on the mean
    at_mean = loop_margins(true_loop(ac, af.linearise(m, h, False)))
    at_trim = loop_margins(true_loop(ac, af.linearise(0.45, 6000.0, False)))
    assert t["true_margins"]["gm_db"] == pytest.approx(at_mean.gm_db, abs=1e-9)
    # (0.01 dB: the flight has burnt fuel since its trim, and JSBSim trims the lighter airframe here)
    assert t["true_margins_trim"]["gm_db"] == pytest.approx(at_trim.gm_db, abs=0.01)
    assert at_mean.gm_db - at_trim.gm_db > 0.2  # lower dynamic pressure, less elevon power: more gain margin

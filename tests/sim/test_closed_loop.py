"""The closed loop (pipeline/sim/closed_loop.py) against independent references: margins, lsim, noise."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lsim

from pipeline.estimate.margins.classical import loop_margins
from pipeline.model.aircraft import G0
from pipeline.model.loop import broken_loop
from pipeline.sim import SimConfig, flight_aircraft, pilot_3211, pilot_doublet, simulate_closed_loop


def _sp(ac, seg):
    return ac.model_at(seg["mach"], seg["alt_ft"], seg["gear_down"])


def _quiet(ac, sp, seg, stick, **kw):
    return simulate_closed_loop(ac, sp, gear_down=seg["gear_down"], stick=stick, mach=seg["mach"],
                                alt_ft=seg["alt_ft"], turbulence=False, noise=False, **kw)


# --------------------------------------------------------------------------- basic behaviour


def test_zero_stick_noise_free_stays_at_zero(ac, points):
    seg = points["F8_seg4"]
    out = _quiet(ac, _sp(ac, seg), seg, np.zeros(800))
    for k in ("p1_deg", "p2_deg", "q_dps", "nz_g"):
        assert len(out[k]) == 800
        assert np.all(out[k] == 0.0), k


def test_step_stick_settles(ac, points):
    for name in ("F8_seg4", "F7_seg4"):
        seg = points[name]
        st = np.zeros(80 * 30)
        st[80:] = 0.3
        out = _quiet(ac, _sp(ac, seg), seg, st)
        q = out["q_dps"]
        assert np.all(np.isfinite(q)) and np.abs(q).max() < 20.0
        # settled: the last 5 s hardly move
        assert np.ptp(q[-400:]) < 0.05 * np.abs(q).max()
        assert np.ptp(out["nz_g"][-400:]) < 0.05 * np.abs(out["nz_g"]).max()


# --------------------------------------------------------------------------- margins in the time domain


def _growth(ac, sp, seg, gain, n, probe):
    st = np.zeros(n)
    st[8:8 + probe] = 0.05
    q = _quiet(ac, sp, seg, st, loop_gain=gain)["q_dps"]
    w = n // 8
    return np.abs(q[-w:]).max() / np.abs(q[2 * w:3 * w]).max(), q


@pytest.mark.parametrize("name", ["F8_seg4", "F6_seg2", "F8_seg5"])
def test_upper_gain_margin_is_where_the_loop_diverges(ac, points, name):
    seg = points[name]
    sp = _sp(ac, seg)
    m = loop_margins(broken_loop(ac, sp, seg["gear_down"], mach=seg["mach"], alt_ft=seg["alt_ft"]))
    n = 80 * 30
    r_up, q = _growth(ac, sp, seg, 10 ** ((m.gm_db + 0.5) / 20), n, 4)
    r_dn, _ = _growth(ac, sp, seg, 10 ** ((m.gm_db - 0.5) / 20), n, 4)
    assert r_up > 10.0, r_up
    assert r_dn < 1.0, r_dn
    # the growing oscillation is at the phase crossover
    tail = q[-800:] * np.hanning(800)
    f = np.fft.rfftfreq(8 * 800, ac.dt)
    peak = f[np.argmax(np.abs(np.fft.rfft(tail, 8 * 800)))]
    assert abs(peak - m.wpc_hz) < 0.05 * m.wpc_hz, (peak, m.wpc_hz)


@pytest.mark.parametrize("name", ["F8_seg4", "F8_seg5"])
def test_lower_gain_margin_is_where_the_loop_diverges(ac, points, name):
    seg = points[name]
    sp = _sp(ac, seg)
    m = loop_margins(broken_loop(ac, sp, seg["gear_down"], mach=seg["mach"], alt_ft=seg["alt_ft"]))
    n = 80 * 240
    r_lo, _ = _growth(ac, sp, seg, 10 ** ((m.gm_lower_db - 0.5) / 20), n, 80)
    r_hi, _ = _growth(ac, sp, seg, 10 ** ((m.gm_lower_db + 0.5) / 20), n, 80)
    assert r_lo > 3.0, r_lo
    assert r_hi < 1.0, r_hi


def test_time_domain_stability_agrees_with_the_exact_loop(ac, points):
    """Away from the margins the simulator and BrokenLoop.spectral_radius agree on stability."""
    seg = points["F7_seg4"]
    sp = _sp(ac, seg)
    bl = broken_loop(ac, sp, True, mach=seg["mach"], alt_ft=seg["alt_ft"])
    for g in (0.5, 1.0, 2.0):
        assert bl.spectral_radius(g) < 1
        r, _ = _growth(ac, sp, seg, g, 80 * 20, 4)
        assert r < 1.0


# --------------------------------------------------------------------------- independent reference


@pytest.mark.parametrize("name", ["F8_seg4", "F7_seg4"])
def test_matches_lsim_of_recorded_p2_through_delayed_hold(ac, points, name):
    """Feed the recorded P2 through an explicit delayed ZOH into the continuous
    actuator x airframe built from eqs. 2-4 (not from loop.py) and integrate with
    scipy's lsim at a fine rate: q and Nz at the frame instants must agree."""
    seg = points[name]
    sp = flight_aircraft(_sp(ac, seg), np.random.default_rng(3), 3.0)
    fs = ac.sample_rate_hz
    man = pilot_doublet(np.random.default_rng(4), fs=fs, pulse_s=0.7, amplitude=0.6, lead_s=0.3, tail_s=4.0)
    out = _quiet(ac, sp, seg, man.stick)
    n_sub = 25  # 0.5 ms: the 8 ms delay is 16 fine steps
    h = ac.dt / n_sub
    m_del = int(round(ac.delay_s / h))
    assert abs(m_del * h - ac.delay_s) < 1e-12
    K = len(out["p2_deg"])
    u = np.zeros(K * n_sub + 1)
    for k, v in enumerate(out["p2_deg"]):
        u[k * n_sub + m_del: (k + 1) * n_sub + m_del] = v
    t = np.arange(len(u)) * h
    act_num, act_den = np.array(ac.actuator.num), np.array(ac.actuator.den)
    den = np.polymul(act_den, [1.0, sp.a, sp.b])
    q_num = np.polymul(act_num, sp.K_q * np.array([1.0, sp.z_th2]))
    k_s = ac.nz_offset_m / G0 * math.pi / 180
    nz_num = np.polyadd(sp.K_nz * np.polymul([1.0, sp.z_h2], [1.0, sp.z_h3]),
                        k_s * np.polymul([1.0, 0.0], sp.K_q * np.array([1.0, sp.z_th2])))
    nz_num = np.polymul(act_num, nz_num)
    _, yq, _ = lsim((q_num, den), u, t, interp=False)
    _, yn, _ = lsim((nz_num, den), u, t, interp=False)
    idx = np.arange(K) * n_sub
    scale_q = np.abs(out["q_dps"]).max()
    scale_n = np.abs(out["nz_g"]).max()
    assert scale_q > 1.0
    np.testing.assert_allclose(out["q_dps"], yq[idx], atol=1e-6 * scale_q)
    np.testing.assert_allclose(out["nz_g"], yn[idx], atol=1e-6 * scale_n)


def test_p1_is_the_stick_filter(ac, points):
    seg = points["F8_seg4"]
    st = np.zeros(400)
    st[10:] = 1.0
    out = _quiet(ac, _sp(ac, seg), seg, st)
    assert out["p1_deg"][-1] == pytest.approx(ac.stick_filter.dc_gain(), rel=1e-6)


def test_limits_wide_open_match_the_linear_path(ac, points):
    seg = points["F8_seg4"]
    sp = _sp(ac, seg)
    man = pilot_3211(np.random.default_rng(1), fs=ac.sample_rate_hz, pulse_s=1.0, amplitude=1.0, tail_s=3.0)
    lin = _quiet(ac, sp, seg, man.stick)
    wide = _quiet(ac, sp, seg, man.stick, config=SimConfig(actuator_rate_limit_dps=1e6,
                                                            actuator_position_limit_deg=1e6))
    np.testing.assert_allclose(wide["q_dps"], lin["q_dps"], atol=0.01 * np.abs(lin["q_dps"]).max())
    tight = _quiet(ac, sp, seg, man.stick, config=SimConfig(actuator_rate_limit_dps=5.0))
    assert np.all(np.isfinite(tight["q_dps"]))
    assert np.abs(tight["q_dps"] - lin["q_dps"]).max() > 0.05 * np.abs(lin["q_dps"]).max()


# --------------------------------------------------------------------------- noise and turbulence


def test_sensor_noise_levels(ac, points):
    seg = points["F8_seg4"]
    cfg = SimConfig()
    out = simulate_closed_loop(ac, _sp(ac, seg), gear_down=False, stick=np.zeros(80 * 300), mach=seg["mach"],
                               alt_ft=seg["alt_ft"], config=cfg, rng=np.random.default_rng(7), turbulence=False)
    assert out["q_dps"].std() == pytest.approx(cfg.q_noise_dps, rel=0.10)
    assert out["nz_g"].std() == pytest.approx(cfg.nz_noise_g, rel=0.10)


def test_turbulence_intensity_and_response(ac, points):
    seg = points["F8_seg4"]
    cfg = SimConfig()
    out = simulate_closed_loop(ac, _sp(ac, seg), gear_down=False, stick=np.zeros(80 * 600), mach=seg["mach"],
                               alt_ft=seg["alt_ft"], config=cfg, rng=np.random.default_rng(8), noise=False)
    assert out["wg_mps"].std() == pytest.approx(cfg.turbulence_sigma_mps, rel=0.25)
    assert 0.002 < out["nz_g"].std() < 0.3
    assert 0.01 < out["q_dps"].std() < 2.0



def test_a_gear_change_between_controllers_of_different_orders_is_bumpless(tmp_path):
    """The gear-down q path of a first order, the gear-up one of a second: the chunk after the change goes on
    from the state of the one before (it used to crash), each path's state output carrying over without a jump."""
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.sim.closed_loop import controller_ss, simulate_chunk, transfer_controller_state

    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "configs" / "aircraft" / "lca-like.toml").read_text()
    head, rest = text.split("[controller.gear_down.q]", 1)
    rest = rest.split("[controller.gear_down.nz]", 1)[1]
    a = math.exp(-2 * math.pi * 4.0 / 80.0)  # a 4 Hz first-order filter at 80 Hz with the original's gain
    first = f'[controller.gear_down.q]\ndomain = "z"\nnum = [{0.24 * (1 - a)}]\nden = [1.0, {-a}]\n\n[controller.gear_down.nz]'
    (tmp_path / "mixed.toml").write_text(head + first + rest)
    mixed = load_aircraft("mixed", tmp_path)
    mach, alt = 0.4, 11000.0
    up, down = (controller_ss(mixed, g, mach, alt) for g in (False, True))
    assert (up.nq, down.nq) == (2, 1) and up.A.shape != down.A.shape  # the case: different state counts
    kw = dict(mach=mach, alt_ft=alt, config=SimConfig(), loop_gain=None, turbulence=False, noise=False,
              rng=np.random.default_rng(0))
    out1, st1 = simulate_chunk(mixed, mixed.model_at(mach, alt, False), gear_down=False,
                               stick=np.r_[np.ones(40), np.zeros(8)], state=None, **kw)
    assert np.any(st1.xc != 0)  # the transfer has something to carry
    out2, st2 = simulate_chunk(mixed, mixed.model_at(mach, alt, True), gear_down=True, stick=np.zeros(80),
                               state=st1, **kw)
    assert st2.xc.shape == (down.A.shape[0],)
    assert np.all(np.isfinite(out2["p2_deg"])) and np.all(np.isfinite(out2["q_dps"]))
    xc = transfer_controller_state(st1.xc, up, down)
    for old, new, s_old, s_new in ((up, down, slice(0, 2), slice(0, 1)), (up, down, slice(2, None), slice(1, None))):
        assert new.C[s_new] @ xc[s_new] == pytest.approx(old.C[s_old] @ st1.xc[s_old], rel=1e-12)
    # the same orders: the state carries over as it is (the filters go on, only their gains change)
    assert transfer_controller_state(st1.xc, up, up) is st1.xc

"""Method IV's stored noise spectrum against independent truths: white noise of a known density through the
product's own transform, and the closed-loop noise of the simulator's sensors (its settings and the loop algebra).

The stored density is two-sided, ``E|X|^2 / T`` of the finite Fourier transform ``X = dt sum x e^(-j w n dt)``:
a white noise of variance ``sigma^2`` sampled at ``fs`` has ``S = sigma^2 / fs``
(:mod:`pipeline.estimate.methods.weights`).  Each bin's ``|X|^2`` is exponential about ``S T``, so a band mean
over ``n`` bins is within a few ``1 / sqrt(n)`` of the truth (the smoothing averages neighbours, which leaves the
band mean's scatter as it is).
"""
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate.config import MethodConfig, SpectrumConfig
from pipeline.estimate.methods.method_iv import method_iv
from pipeline.estimate.methods.paper import SegmentSignals, segment_spectra
from pipeline.estimate.methods.weights import noise_psd
from pipeline.estimate.spectra.transform import spectrum
from pipeline.io.aircraft_file import load_aircraft
from pipeline.model.modal import ModalPlant
from pipeline.sim import SimConfig, pilot_3211, simulate_closed_loop

ROOT = Path(__file__).resolve().parents[3]
AC = load_aircraft("lca-like", ROOT / "configs" / "aircraft")
FS = 80.0


def _band_ratio_ok(est: np.ndarray, truth: np.ndarray, k: float = 4.0) -> tuple[float, float]:
    """``(mean est/truth over the band, its k-sigma sampling tolerance 1/sqrt(n))``."""
    return float(np.mean(est / truth)), k / math.sqrt(len(est))


def test_white_noise_of_known_density_is_recovered():
    """Time-domain white q and Nz noise (Nz partly q delayed by one sample): the densities ``sigma^2 / fs``, and the
    cross-density ``rho a sigma_q^2 / fs exp(+j 2 pi f dt)`` (q leads: ``E[e_q conj(e_nz)]``), through the product's
    transform and the weights' smoothing."""
    rng = np.random.default_rng(1)
    n, sq, sw, a = int(400 * FS), 0.08, 0.015, 0.3  # 400 s: 1961 bins in 0.1-5 Hz; coherence 0.72
    xq = sq * rng.standard_normal(n + 1)
    q, nz = xq[1:], a * xq[:-1] + sw * rng.standard_normal(n)  # nz[k] = a q[k-1] + white
    cfg = SpectrumConfig()
    f, Q = spectrum(q, fs=FS, config=cfg)
    _, NZ = spectrum(nz, fs=FS, config=cfg)
    rho = 0.8
    s_qq, s_nn, s_qn = noise_psd(Q, NZ, 4, rho, n / FS)
    tq, tn = sq ** 2 / FS, (a ** 2 * sq ** 2 + sw ** 2) / FS
    tqn = rho * a * sq ** 2 / FS * np.exp(2j * np.pi * f / FS)
    for est, truth in ((s_qq, tq), (s_nn, tn)):
        m, tol = _band_ratio_ok(est, np.full(len(f), truth))
        assert abs(m - 1.0) < tol, (m, tol)
    # the cross-density: its band mean against the truth's, and its phase turning with f as the delay says
    m = np.mean(s_qn * np.exp(-2j * np.pi * f / FS)) / (rho * a * sq ** 2 / FS)
    assert abs(m - 1.0) < 4.0 * math.sqrt(tq * tn) / abs(tqn[0]) / math.sqrt(len(f)), m
    hi = f > 3.0
    assert np.angle(np.mean(s_qn[hi])) == pytest.approx(np.angle(np.mean(tqn[hi])), abs=0.1)
    # a density, not a per-bin variance: the same noise over a window half as long gives the same S
    f2, Q2 = spectrum(q[: n // 2], fs=FS, config=cfg)
    _, NZ2 = spectrum(nz[: n // 2], fs=FS, config=cfg)
    m2, tol2 = _band_ratio_ok(noise_psd(Q2, NZ2, 4, rho, n / 2 / FS)[0], np.full(len(f2), tq))
    assert abs(m2 - 1.0) < tol2, (m2, tol2)


def _closed_loop_noise(x, mach, alt, gd, f, cfg: SimConfig):
    """The residual densities of the closed loop driven by white sensor noise alone (no turbulence), from the loop
    algebra: ``e = n - H (C_q n_q + C_nz n_nz) / (1 + beta)`` per channel, ``n`` the sensors' ``sigma^2 dt``."""
    dt = AC.dt
    ctl = AC.controller(gd, mach, alt)
    cq, cn = ctl.q.discrete(dt).freqresp(f, dt), ctl.nz.discrete(dt).freqresp(f, dt)
    hq, hn = ModalPlant(AC)(x.as_vector(), f)
    d = 1.0 + cq * hq + cn * hn
    sq, sn = cfg.q_noise_dps ** 2 * dt, cfg.nz_noise_g ** 2 * dt
    a11, a12, a21, a22 = 1 - hq * cq / d, -hq * cn / d, -hn * cq / d, 1 - hn * cn / d
    return (abs(a11) ** 2 * sq + abs(a12) ** 2 * sn, abs(a21) ** 2 * sq + abs(a22) ** 2 * sn,
            a11 * np.conj(a21) * sq + a12 * np.conj(a22) * sn)


def test_method_iv_stores_the_closed_loop_noise_of_the_simulators_sensors():
    """A simulated 3-2-1-1 with the simulator's sensor noise on and still air: Method IV's stored density of its
    final fit's residuals is the sensors' white noise (``q_noise_dps``, ``nz_noise_g`` of SimConfig) shaped by the
    closed loop, as the loop algebra says, within sampling error; at low frequency well below the sensors' own."""
    mach, alt, gd = 0.538, 9500.0, False  # F8_seg4 of the default campaign
    x = AC.model_at(mach, alt, gd)
    cfg = SimConfig()
    rng = np.random.default_rng(5)
    man = pilot_3211(rng, fs=AC.sample_rate_hz, pulse_s=1.0, amplitude=1.0, lead_s=3.0, tail_s=80.0)
    out = simulate_closed_loop(AC, x, gear_down=gd, stick=man.stick, mach=mach, alt_ft=alt, rng=rng,
                               turbulence=False, noise=True, config=cfg)
    sp = segment_spectra(SegmentSignals.from_window(fs=AC.sample_rate_hz, p1=out["p1_deg"], p2=out["p2_deg"],
                                                    q=out["q_dps"], nz=out["nz_g"], input_start_s=man.start_s))
    assert sp.window_s == pytest.approx(len(out["q_dps"]) / AC.sample_rate_hz)
    r = method_iv(sp, AC, x0=x, gear_down=gd, mach=mach, alt_ft=alt)
    assert r.usable, r.status
    noise = r.fit.noise
    np.testing.assert_array_equal(noise.f_hz, sp.f_hz)
    tq, tn, tqn = _closed_loop_noise(x, mach, alt, gd, sp.f_hz, cfg)
    for est, truth in ((noise.s_qq, tq), (noise.s_nn, tn)):
        m, tol = _band_ratio_ok(est, truth)
        assert abs(m - 1.0) < tol, (m, tol)
    rho = MethodConfig().iv.channel_correlation  # the weights' cross-spectrum is shrunk by it
    sd = rho * math.sqrt(float(np.mean(tq * tn)) / len(tq))
    assert abs(np.mean(noise.s_qn) - rho * np.mean(tqn)) < 4.0 * sd
    low = sp.f_hz < 0.5  # the loop suppresses q's sensor noise there to about a third: the shape is measured
    assert np.mean(noise.s_qq[low]) < 0.6 * cfg.q_noise_dps ** 2 * AC.dt

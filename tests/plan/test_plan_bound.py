"""The planner's bound (pipeline/plan/bound.py) against what is known independently: the information of a linear
model, how the variance scales with the noise, the number of manoeuvres and the amplitude, and the oracle bound of
``benchmarks/bound.py`` computed from flown seeds."""
from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate.config import EstimatorConfig, MethodConfig
from pipeline.io.aircraft_file import load_aircraft
from pipeline.plan.bound import (central_gradient, data_information, fisher_information, half_widths, margin_sd,
                                 planned_window, point_model, prior_precision)
from pipeline.plan.noise import default_noise

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
#: F8_seg3 of the default campaign (gear up) and F8_seg1 (gear down)
POINTS = ((0.58, 14000.0, False), (0.373, 6000.0, True))
NO_PRIOR = MethodConfig(iv=EstimatorConfig(prior_scatter=0.0))


@pytest.fixture(scope="module")
def aircraft():
    return load_aircraft("lca-like", ADIR)


def test_fisher_information_of_a_linear_model_is_the_textbook_one():
    """y_f = u_f a + e_f, e_f complex Gaussian of variance s_f in each channel: F = sum 2 |u_f|^2 / s_f (and with
    correlated channels, 2 Re u^H C^-1 u), computed here without the vectorised sum."""
    rng = np.random.default_rng(1)
    u = rng.standard_normal((3, 2, 40)) + 1j * rng.standard_normal((3, 2, 40))
    s = rng.uniform(0.5, 2.0, (40, 2))
    C = np.zeros((40, 2, 2), complex)
    C[:, 0, 0], C[:, 1, 1] = s[:, 0], s[:, 1]
    C[:, 0, 1] = 0.3 * np.sqrt(s[:, 0] * s[:, 1]) * np.exp(1j * 0.7)
    C[:, 1, 0] = C[:, 0, 1].conj()
    want = sum(2.0 * np.real(u[:, :, f].conj() @ np.linalg.inv(C[f]) @ u[:, :, f].T) for f in range(40))
    assert np.allclose(fisher_information(u, C), want, rtol=1e-12)
    diag = C.copy()
    diag[:, 0, 1] = diag[:, 1, 0] = 0
    assert fisher_information(u[:1, :1], diag[:, :1, :1])[0, 0] == pytest.approx(
        np.sum(2 * np.abs(u[0, 0]) ** 2 / s[:, 0]), rel=1e-12)


def test_the_stacked_gradient_is_the_gradient():
    def fun(X):
        X = np.asarray(X)
        return np.stack([np.sin(X[..., 0]) * X[..., 1], X[..., 0] ** 2], axis=-1)

    x = np.array([0.4, -2.0])
    a, b = central_gradient(fun, x), central_gradient(fun, x, stacked=True)
    assert np.allclose(a, b, rtol=1e-12)
    assert np.allclose(a, [[np.cos(0.4) * -2.0, 0.8], [np.sin(0.4), 0.0]], rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("cond", POINTS)
def test_doubling_the_noise_doubles_the_variance_and_n_manoeuvres_divide_it(aircraft, cond):
    """Without a prior: the variance is the noise density times a constant (2 S: twice the variance), falls as
    1/n with n manoeuvres fused and as 1/A^2 with the amplitude."""
    mach, alt, gear = cond
    pm = point_model(aircraft, mach=mach, alt_ft=alt, gear_down=gear, methods=NO_PRIOR)
    assert pm.prior_sd is None
    nz = default_noise(aircraft, mach=mach, alt_ft=alt, gear_down=gear)
    F1 = data_information(pm, nz, 1.0, 1.0, methods=NO_PRIOR)
    F2 = data_information(pm, nz.scaled(2.0), 1.0, 1.0, methods=NO_PRIOR)
    Fa = data_information(pm, nz, 1.0, 0.5, methods=NO_PRIOR)
    for k in ("gm_db", "gm_lower_db", "pm_deg"):
        g = pm.grads[k]
        v1 = margin_sd(g, F1) ** 2
        assert margin_sd(g, F2) ** 2 == pytest.approx(2.0 * v1, rel=1e-6)
        assert margin_sd(g, Fa) ** 2 == pytest.approx(4.0 * v1, rel=1e-6)
    h = half_widths(pm, F1, ns=(1, 2, 3))
    for n in (2, 3):
        assert h[n - 1].pm_deg_half == pytest.approx(h[0].pm_deg_half / np.sqrt(n), rel=1e-9)
        assert h[n - 1].gm_db_half == pytest.approx(h[0].gm_db_half / np.sqrt(n), rel=1e-9)
    assert h[0].pm_deg_half == pytest.approx(1.959964 * margin_sd(pm.grads["pm_deg"], F1), rel=1e-6)


def test_the_prior_counts_once_and_only_narrows(aircraft):
    """With Method IV's prior: n manoeuvres narrow less than 1/sqrt(n) (the table counted once), every half-width
    is below the data's alone and below the prior's alone."""
    mach, alt, gear = POINTS[1]
    pm = point_model(aircraft, mach=mach, alt_ft=alt, gear_down=gear)
    assert pm.prior_sd is not None and len(pm.prior_sd) == 7
    F = data_information(pm, default_noise(aircraft, mach=mach, alt_ft=alt, gear_down=gear), 1.0, 1.0)
    P = prior_precision(pm.prior_sd, 7)
    h = half_widths(pm, F, ns=(1, 2, 3))
    data_only = half_widths(pm, F + 1e-12 * P, ns=(1,))[0]
    for k in ("gm_db_half", "gm_lower_db_half", "pm_deg_half"):
        one = getattr(h[0], k)
        assert getattr(h[2], k) < getattr(h[1], k) < one <= getattr(data_only, k) * (1 + 1e-9)
        assert getattr(h[2], k) >= one / np.sqrt(3) - 1e-12
    assert h[0].pm_deg_half < 1.96 * margin_sd(pm.grads["pm_deg"], P)


def test_the_planned_window_is_the_pipelines(aircraft):
    """3 s of trim, the 7 T input, 9 s of settling ([segments]); P1 the stick filter's output, zero in trim."""
    stick, p1 = planned_window(aircraft, 1.2, 0.8)
    assert len(stick) == round((3.0 + 8.4 + 9.0) * aircraft.sample_rate_hz)
    on = np.flatnonzero(stick)
    assert on[0] == round(3.0 * 80) and abs(on[-1] + 1 - round(11.4 * 80)) <= 1
    assert set(np.round(np.unique(stick), 9)) == {-0.8, 0.0, 0.8}
    assert np.all(p1[: on[0]] == 0.0) and np.max(np.abs(p1)) > 0


def test_an_aircraft_with_a_general_table_is_planned_in_that_form():
    """The F-16 file (margins aircraft from-jsbsim) has general Nz tables: Method IV fits those, so the bound is of
    that form; with nz_structure = "paper" of the paper's."""
    f16 = load_aircraft("f16", ADIR)
    pm = point_model(f16, mach=0.5, alt_ft=10000.0, gear_down=False)
    assert pm.form == "coefficients"
    paper = point_model(f16, mach=0.5, alt_ft=10000.0, gear_down=False,
                        methods=MethodConfig(iv=EstimatorConfig(nz_structure="paper")))
    assert paper.form == "zeros"
    F = data_information(pm, default_noise(f16, mach=0.5, alt_ft=10000.0, gear_down=False), 1.0, 1.0)
    h = half_widths(pm, F)[0]
    assert np.isfinite(h.pm_deg_half) and h.pm_deg_half > 0


@pytest.mark.slow
def test_the_prediction_agrees_with_the_benchmarks_oracle_bound(aircraft):
    """Flown seeds of the planned input (the design airframe, the simulator's default noise and turbulence, the
    window cut from a flight already under way as the pipeline cuts it): the oracle bound of benchmarks/bound.py
    (the noise density measured from the seeds, smoothed as it smooths it, the same information and gradients)
    and the planner's prediction (the default noise model, no seed) agree within 15 % (measured with 40 seeds:
    1-6 % for GM and PM, 1-9 % for the lower GM, whose information lies in the band's lowest bins, where the
    oracle's smoothing over 5 bins reaches up into noisier ones)."""
    from types import SimpleNamespace

    from benchmarks.bound import SMOOTH, _density
    from pipeline.estimate.methods.closed_loop import ClosedLoop
    from pipeline.estimate.spectra.transform import spectrum
    from pipeline.sim.closed_loop import simulate_closed_loop

    mach, alt, gear = POINTS[1]
    sp = aircraft.model_at(mach, alt, gear)
    pm = point_model(aircraft, mach=mach, alt_ft=alt, gear_down=gear)
    stick, _ = planned_window(aircraft, 1.0, 1.0)
    fs, T = aircraft.sample_rate_hz, len(stick) / aircraft.sample_rate_hz
    dens = []
    lead = int(20 * fs)  # the loop's noise stationary when the window opens, as in a flight
    for seed in range(12):
        out = simulate_closed_loop(aircraft, sp, gear_down=gear, stick=np.r_[np.zeros(lead), stick], mach=mach,
                                   alt_ft=alt, rng=np.random.default_rng(seed))
        out = {k: v[lead:] for k, v in out.items()}
        f, P1 = spectrum(out["p1_deg"], fs=fs)
        Q, NZ = spectrum(out["q_dps"], fs=fs)[1], spectrum(out["nz_g"], fs=fs)[1]
        pq, pn = ClosedLoop(aircraft, SimpleNamespace(f_hz=f, P1=P1), gear, mach, alt)(sp.as_vector())
        dens.append(_density(f, np.stack([Q - pq, NZ - pn]), T, f))
    S = np.mean(dens, axis=0)
    S = np.array([S[max(0, i - SMOOTH):i + SMOOTH + 1].mean(axis=0) for i in range(len(f))]) * T
    model = ClosedLoop(aircraft, SimpleNamespace(f_hz=f, P1=P1), gear, mach, alt)
    oracle = fisher_information(central_gradient(lambda x: np.stack(model(x)), pm.x0), S)
    planned = data_information(pm, default_noise(aircraft, mach=mach, alt_ft=alt, gear_down=gear), 1.0, 1.0)
    P = prior_precision(pm.prior_sd, 7)
    for k in ("gm_db", "gm_lower_db", "pm_deg"):
        ratio = margin_sd(pm.grads[k], planned + P) / margin_sd(pm.grads[k], oracle + P)
        assert 0.85 < ratio < 1.15, (k, ratio)


def test_the_quantile_is_student_t_on_the_dof_given(aircraft):
    """half_widths' dof: the Student-t quantile instead of the normal one, the same sd."""
    from pipeline.estimate.margins.intervals import t_of, z_of

    mach, alt, gear = POINTS[0]
    pm = point_model(aircraft, mach=mach, alt_ft=alt, gear_down=gear)
    F = data_information(pm, default_noise(aircraft, mach=mach, alt_ft=alt, gear_down=gear), 1.0, 1.0)
    for level, dof in ((0.95, 16.0), (0.9, 5.0)):
        z, t = half_widths(pm, F, level=level)[0], half_widths(pm, F, level=level, dof=dof)[0]
        assert t.pm_deg_half == pytest.approx(z.pm_deg_half * t_of(level, dof) / z_of(level), rel=1e-12)
        assert t.gm_db_half == pytest.approx(z.gm_db_half * t_of(level, dof) / z_of(level), rel=1e-12)

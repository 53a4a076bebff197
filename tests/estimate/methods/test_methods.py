"""Methods I-III against independent truth: noise-free simulations and analytic checks."""
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.io.aircraft_file import load_aircraft
from pipeline.model.loop import broken_loop
from pipeline.estimate.margins.classical import loop_margins
from pipeline.estimate.methods.paper import MethodConfig, SegmentSignals, method_i, method_ii, method_iii, segment_spectra
from pipeline.sim import pilot_3211, simulate_closed_loop

ROOT = Path(__file__).resolve().parents[3]
AC = load_aircraft("lca-like", ROOT / "configs" / "aircraft")

# (mach, alt_ft, gear_down): F8_seg4, F6_seg2 and F8_seg5 of the default campaign
POINTS = [(0.538, 9500.0, False), (0.521, 27000.0, False), (0.409, 11000.0, True)]


def _noise_free(mach, alt, gd, *, lead=3.0, tail=80.0, seed=3):
    # a long settling tail: the finite-transform ratio is exact only once the slow
    # (Nz-integrator) closed-loop mode has died away; windowing error is not the method's
    rng = np.random.default_rng(seed)
    man = pilot_3211(rng, fs=AC.sample_rate_hz, pulse_s=1.0, amplitude=1.0, lead_s=lead, tail_s=tail)
    sp = AC.model_at(mach, alt, gd)
    out = simulate_closed_loop(AC, sp, gear_down=gd, stick=man.stick, mach=mach, alt_ft=alt,
                               rng=rng, turbulence=False, noise=False)
    sig = SegmentSignals.from_window(fs=AC.sample_rate_hz, p1=out["p1_deg"], p2=out["p2_deg"],
                                     q=out["q_dps"], nz=out["nz_g"], input_start_s=man.start_s)
    return sp, sig


@pytest.mark.parametrize("mach,alt,gd", POINTS)
def test_noise_free_method_ii_and_iii_recover_the_true_margins(mach, alt, gd):
    sp, sig = _noise_free(mach, alt, gd)
    truth = loop_margins(broken_loop(AC, sp, gd, mach=mach, alt_ft=alt))
    spec = segment_spectra(sig)
    # Method II: the exact frequency response of the sampled-data loop, bin by bin
    ii = method_ii(spec, AC, gd, mach=mach, alt_ft=alt)
    beta_true = broken_loop(AC, sp, gd, mach=mach, alt_ft=alt).freqresp(spec.f_hz)
    ok = spec.q_bins
    np.testing.assert_allclose(ii.beta[ok], beta_true[ok], rtol=2e-3)
    assert ii.margins.gm_db == pytest.approx(truth.gm_db, abs=0.05)
    assert ii.margins.pm_deg == pytest.approx(truth.pm_deg, abs=0.1)
    # Method III from a start 10 % off the truth (the table of a neighbouring condition)
    x0 = AC.model_at(mach + 0.03, alt + 1500.0, gd)
    iii = method_iii(spec, AC, x0=x0, gear_down=gd, mach=mach, alt_ft=alt)
    assert iii.status == "ok"
    assert iii.margins.gm_db == pytest.approx(truth.gm_db, abs=0.05)
    assert iii.margins.pm_deg == pytest.approx(truth.pm_deg, abs=0.1)
    assert iii.margins.gm_lower_db == pytest.approx(truth.gm_lower_db, abs=0.05)


def test_noise_free_method_i_is_exact_where_p2_is_excited():
    mach, alt, gd = POINTS[0]
    sp, sig = _noise_free(mach, alt, gd)
    spec = segment_spectra(sig)
    i = method_i(spec)
    beta_true = broken_loop(AC, sp, gd, mach=mach, alt_ft=alt).freqresp(spec.f_hz)
    ok = spec.q_bins
    np.testing.assert_allclose(i.beta[ok], beta_true[ok], rtol=5e-3)


def test_method_iii_says_why_without_excitation():
    mach, alt, gd = POINTS[0]
    sp, sig = _noise_free(mach, alt, gd)
    spec = segment_spectra(sig, MethodConfig(q_cutoff_db=-0.01, nz_cutoff_db=-0.01))
    r = method_iii(spec, AC, x0=sp, gear_down=gd, mach=mach, alt_ft=alt, config=MethodConfig(q_cutoff_db=-0.01, nz_cutoff_db=-0.01))
    assert math.isnan(r.margins.gm_db) and math.isnan(r.margins.pm_deg)
    assert "too few excited bins" in r.status


def test_bounds_follow_the_paper_rules():
    x0 = AC.model_at(0.538, 9500.0, False)
    lo, hi = AC.bounds.around(x0)
    v = x0.as_vector()
    for i in range(7):
        if i == 3:  # b: b0/3 - 3 .. b0/3 + 17
            assert lo[i] == pytest.approx(v[i] / 3 - 3) and hi[i] == pytest.approx(v[i] / 3 + 17)
        else:
            assert sorted([lo[i], hi[i]]) == pytest.approx(sorted([0.8 * v[i], 1.2 * v[i]]))

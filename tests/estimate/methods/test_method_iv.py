"""Method IV against independent truth: noise-free recovery off the table, and its intervals' coverage."""
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate.margins.classical import loop_margins
from pipeline.estimate.methods.method_iv import method_iv
from pipeline.estimate.methods.paper import SegmentSignals, method_iii, segment_spectra
from pipeline.io.aircraft_file import load_aircraft
from pipeline.model.loop import broken_loop
from pipeline.sim import SimConfig, pilot_3211, simulate_closed_loop
from pipeline.sim.airframe import offset_aircraft

ROOT = Path(__file__).resolve().parents[3]
AC = load_aircraft("lca-like", ROOT / "configs" / "aircraft")
# (mach, alt_ft, gear_down): F8_seg4, F6_seg2 and F8_seg5 of the default campaign
POINTS = [(0.538, 9500.0, False), (0.521, 27000.0, False), (0.409, 11000.0, True)]


def _far(mach, alt, gd, seed):
    """An airframe 10-15 % off its design table in every parameter (inside the bounds), stable in closed loop."""
    design = AC.model_at(mach, alt, gd)
    return design, offset_aircraft(design, np.random.default_rng(seed), min_pct=10.0, max_pct=15.0,
                                   bounds=AC.bounds.around(design),
                                   accept=lambda x: broken_loop(AC, x, gd, mach=mach, alt_ft=alt).spectral_radius() < 1)


def _fly(sp, mach, alt, gd, rng, *, noisy: bool, tail=80.0):
    man = pilot_3211(rng, fs=AC.sample_rate_hz, pulse_s=1.0, amplitude=1.0, lead_s=3.0, tail_s=tail)
    out = simulate_closed_loop(AC, sp, gear_down=gd, stick=man.stick, mach=mach, alt_ft=alt, rng=rng,
                               turbulence=noisy, noise=noisy)
    return segment_spectra(SegmentSignals.from_window(fs=AC.sample_rate_hz, p1=out["p1_deg"], p2=out["p2_deg"],
                                                      q=out["q_dps"], nz=out["nz_g"], input_start_s=man.start_s))


# the first point in make test-fast, all three in make test
@pytest.mark.parametrize("k", [0] + [pytest.param(k, marks=pytest.mark.slow) for k in range(1, len(POINTS))])
def test_noise_free_method_iv_recovers_a_far_from_table_airframe(k):
    """No noise: IV within 0.05 dB / 0.1 deg of the flown airframe's exact margins, though the table is 10-15 % off."""
    mach, alt, gd = POINTS[k]
    design, sp = _far(mach, alt, gd, seed=20 + k)
    truth = loop_margins(broken_loop(AC, sp, gd, mach=mach, alt_ft=alt))
    table = loop_margins(broken_loop(AC, design, gd, mach=mach, alt_ft=alt))
    spec = _fly(sp, mach, alt, gd, np.random.default_rng(3), noisy=False)
    iv = method_iv(spec, AC, x0=design, gear_down=gd, mach=mach, alt_ft=alt)
    assert iv.usable, iv.status
    assert "unmodelled" not in iv.status  # a misfit of 1e-4 of the response is not tested: nothing it could bias
    assert iv.margins.gm_db == pytest.approx(truth.gm_db, abs=0.05)
    assert iv.margins.pm_deg == pytest.approx(truth.pm_deg, abs=0.1)
    assert iv.margins.gm_lower_db == pytest.approx(truth.gm_lower_db, abs=0.05)
    # the test can fail: the design table itself is far off the truth here
    assert abs(table.pm_deg - truth.pm_deg) > 0.5 or abs(table.gm_db - truth.gm_db) > 0.3
    # noise-free: the intervals are (nearly) points about the truth
    lo, hi = iv.interval.pm_deg
    assert hi - lo < 0.2 and lo - 0.05 <= truth.pm_deg <= hi + 0.05
    # the modern margins of the fitted loop: the disk-based phase margin never exceeds the classical one
    assert 0 < iv.robust.disk.pm_deg <= iv.margins.pm_deg + 1e-9
    assert iv.robust.delay.dm_ms > 0


@pytest.mark.slow  # 24 simulated manoeuvres, ~9 s: in make test, not make test-fast
def test_intervals_cover_the_truth_on_a_fixed_seed_set():
    """24 noisy manoeuvres of one far-from-table airframe: the 95 % intervals of IV (and III) cover the truth
    in most of them, and IV's errors are no larger than III's."""
    mach, alt, gd = POINTS[0]
    design, sp = _far(mach, alt, gd, seed=7)
    truth = loop_margins(broken_loop(AC, sp, gd, mach=mach, alt_ft=alt))
    rng = np.random.default_rng(11)
    hits = {"III": [], "IV": []}
    err = {"III": [], "IV": []}
    notes = 0
    for _ in range(24):
        spec = _fly(sp, mach, alt, gd, rng, noisy=True, tail=14.0)
        for r in (method_iii(spec, AC, x0=design, gear_down=gd, mach=mach, alt_ft=alt),
                  method_iv(spec, AC, x0=design, gear_down=gd, mach=mach, alt_ft=alt)):
            assert r.usable and r.interval is not None, r.status
            notes += "unmodelled" in r.status
            for name in ("gm_db", "pm_deg"):
                lo, hi = getattr(r.interval, name)
                t = getattr(truth, name)
                assert math.isfinite(lo) and lo < getattr(r.margins, name) < hi
                hits[r.method].append(lo <= t <= hi)
                err[r.method].append((getattr(r.margins, name) - t) / (1.0 if name == "gm_db" else 5.0))
    cover = {m: float(np.mean(h)) for m, h in hits.items()}
    assert cover["IV"] >= 0.85 and cover["III"] >= 0.8, cover
    rms = {m: float(np.sqrt(np.mean(np.square(e)))) for m, e in err.items()}
    assert rms["IV"] <= rms["III"], rms
    # the model holds this airframe: the whiteness test of IV's residuals (alpha 1e-4) stays quiet
    assert notes <= 1, notes


def test_default_sim_config_keeps_far_offsets_off():
    assert SimConfig().offset_max_pct == 0.0


def test_offset_airframe_is_far_and_inside_the_bounds():
    mach, alt, gd = POINTS[1]
    design, sp = _far(mach, alt, gd, seed=5)
    lo, hi = AC.bounds.around(design)
    x, x0 = sp.as_vector(), design.as_vector()
    rel = np.abs(x / x0 - 1.0) * 100
    assert np.all((rel >= 10.0 - 1e-9) & (rel <= 15.0 + 1e-9)), rel
    assert np.all((x >= lo) & (x <= hi))



F16 = load_aircraft("f16", ROOT / "configs" / "aircraft")  # its tables from JSBSim: real-pair Nz zeros near 15/s


def _without_general(ac):
    """The aircraft without its general-form tables: IV's likelihood-ratio test chooses the Nz form."""
    import dataclasses

    return dataclasses.replace(ac, models={k: dataclasses.replace(t, general=None) for k, t in ac.models.items()})


F16_PAPER = _without_general(F16)


def _complex_zero_airframe(design):
    """The design airframe with its Nz zeros moved to a complex pair inside the bounds (sum 0.85x, product 1.3x:
    zeros about -12.5 +- 11.2j 1/s), the structure of JSBSim's F-16 that eq. 4's real zeros cannot hold."""
    from pipeline.model.aircraft import NzQuadratic

    q = NzQuadratic.of(design)
    return NzQuadratic(q.K_q, q.z_th2, q.a, q.b, q.K_nz, 0.85 * q.nz_sum, 1.3 * q.nz_prod)


@pytest.mark.parametrize("noisy", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_method_iv_fits_complex_nz_zeros_where_the_data_need_them(noisy):
    """An airframe with complex Nz zeros flown by the simulator (the F-16 file's law, its general tables left out): IV's test rejects the
    paper's real zeros, fits the general numerator (status ``structure``) and recovers the exact margins
    (noise-free within 0.05 dB / 0.1 deg; with sensor noise closer than the paper's form over 8 manoeuvres);
    the paper's form (``nz_structure = "paper"``) cannot.  (In turbulence the test has no power on these
    manoeuvres: the paper's form is kept, as the JSBSim benchmark shows too.)"""
    from pipeline.estimate.config import EstimatorConfig, MethodConfig
    from pipeline.model.loop import LoopFactory

    mach, alt, gd = 0.55, 10000.0, False
    design = F16_PAPER.model_at(mach, alt, gd)
    flown = _complex_zero_airframe(design)
    assert flown.complex_zeros
    truth = loop_margins(LoopFactory(F16_PAPER, gd, mach=mach, alt_ft=alt)(flown))
    paper_only = MethodConfig(iv=EstimatorConfig(nz_structure="paper"))
    rng = np.random.default_rng(5)
    err = {"auto": [], "paper": []}
    for _ in range(8 if noisy else 1):
        man = pilot_3211(rng, fs=F16_PAPER.sample_rate_hz, pulse_s=1.0, amplitude=1.0, lead_s=3.0, tail_s=14.0)
        out = simulate_closed_loop(F16_PAPER, flown, gear_down=gd, stick=man.stick, mach=mach, alt_ft=alt, rng=rng,
                                   turbulence=False, noise=noisy)
        spec = segment_spectra(SegmentSignals.from_window(fs=F16_PAPER.sample_rate_hz, p1=out["p1_deg"], p2=out["p2_deg"],
                                                          q=out["q_dps"], nz=out["nz_g"], input_start_s=man.start_s))
        auto = method_iv(spec, F16_PAPER, x0=design, gear_down=gd, mach=mach, alt_ft=alt)
        paper = method_iv(spec, F16_PAPER, x0=design, gear_down=gd, mach=mach, alt_ft=alt, config=paper_only)
        assert auto.usable and "structure: Nz zeros complex" in auto.status, auto.status
        assert "structure" not in paper.status
        for k, r in (("auto", auto), ("paper", paper)):
            err[k].append((r.margins.gm_db - truth.gm_db, r.margins.pm_deg - truth.pm_deg))
    e = {k: np.sqrt(np.mean(np.square(v), axis=0)) for k, v in err.items()}
    if not noisy:
        assert e["auto"][0] < 0.05 and e["auto"][1] < 0.1, e
        assert e["paper"][0] > 0.1 or e["paper"][1] > 0.3, e  # the test can fail: the paper's form is off here
    else:
        assert e["auto"][0] < e["paper"][0] and e["auto"][1] < e["paper"][1], e


def test_method_iv_fits_the_general_form_about_the_files_general_table():
    """JSBSim's F-16 flown 9 in aft of the file's CG (its (alpha, q) block, complex Nz zeros): noise-free, IV
    fits the general form about the file's general-form table and recovers the exact margins (0.05 dB,
    0.1 deg).  Without that table the paper's table, a compromise of all seven parameters for this
    airframe (beyond its own ±20 % box), gives the prior: the data conflict with it, the prior is released
    and IV follows the data to the same margins, saying ``off table`` (before issue 23 the box fenced the
    fit in and it missed the margins)."""
    import tempfile

    from pipeline.jsbsim.fit import truncation_general
    from pipeline.jsbsim.model import JSBSimAirframe, working_copy
    from pipeline.model.aircraft import NzQuadratic
    from pipeline.model.loop import LoopFactory

    mach, alt, gd = 0.45, 6000.0, False
    with tempfile.TemporaryDirectory() as d:
        root, name, half = working_copy("f16", Path(d) / "jsb", cg_shift_in=9.0)
        flown = NzQuadratic.from_vector(truncation_general(JSBSimAirframe(root, name, half).linearise(mach, alt, gd)))
    assert flown.complex_zeros and flown.b < 0
    truth = loop_margins(LoopFactory(F16, gd, mach=mach, alt_ft=alt, nz_form="coefficients")(flown.as_vector()))
    man = pilot_3211(np.random.default_rng(3), fs=F16.sample_rate_hz, pulse_s=1.0, amplitude=1.0, lead_s=3.0,
                     tail_s=14.0)
    out = simulate_closed_loop(F16, flown, gear_down=gd, stick=man.stick, mach=mach, alt_ft=alt,
                               rng=np.random.default_rng(4), turbulence=False, noise=False)
    spec = segment_spectra(SegmentSignals.from_window(fs=F16.sample_rate_hz, p1=out["p1_deg"], p2=out["p2_deg"],
                                                      q=out["q_dps"], nz=out["nz_g"], input_start_s=man.start_s))
    design = F16.model_at(mach, alt, gd)
    r = method_iv(spec, F16, x0=design, gear_down=gd, mach=mach, alt_ft=alt)
    assert r.usable and "about the aircraft file's general table" in r.status, r.status
    assert abs(r.margins.gm_db - truth.gm_db) < 0.05 and abs(r.margins.pm_deg - truth.pm_deg) < 0.1, (r.margins, truth)
    old = method_iv(spec, F16_PAPER, x0=design, gear_down=gd, mach=mach, alt_ft=alt)
    assert "off table" in old.status and "the data conflict with the design table" in old.status, old.status
    assert abs(old.margins.gm_db - truth.gm_db) < 0.05 and abs(old.margins.pm_deg - truth.pm_deg) < 0.1, (old.margins, truth)
    assert "off table" not in r.status, r.status  # about its own general table the airframe is on its table


def test_physical_bounds_keep_signs_and_let_b_change_sign():
    """Method IV's bounds: each parameter within 1/4-4 x its table value, its sign kept; b about b0 by 3 x its
    scale, across zero (a stable airframe where the table's is unstable)."""
    from pipeline.estimate.methods.prior import physical_bounds

    x0 = np.array([2.0, 0.8, 1.9, -4.0, 0.3, -30.0, 0.5])
    lo, hi = physical_bounds(x0, 4.0)
    for i in (0, 1, 2, 4, 5, 6):
        assert np.sign(lo[i]) == np.sign(hi[i]) == np.sign(x0[i])
        assert sorted((abs(lo[i]), abs(hi[i]))) == pytest.approx([abs(x0[i]) / 4, abs(x0[i]) * 4])
    assert lo[3] == pytest.approx(-4.0 - 3 * 4.0) and hi[3] == pytest.approx(-4.0 + 3 * 4.0) and lo[3] < 0 < hi[3]
    box_lo, box_hi = AC.bounds.around(AC.model_at(*POINTS[0]))
    xv = AC.model_at(*POINTS[0]).as_vector()
    plo, phi = physical_bounds(xv, 4.0)
    assert np.all(plo <= box_lo) and np.all(phi >= box_hi)  # never tighter than the paper's box


def test_prior_conflict_is_chi_squared_under_the_prior_and_rejects_a_wrong_table():
    """A linear-Gaussian model, x drawn from the prior: the statistic rejects at about its level (independent
    truth: the Gaussian prior predictive); x 4 sigma off the table along an informed direction: always."""
    from pipeline.estimate.methods.prior import prior_conflict

    rng = np.random.default_rng(5)
    k, n = 7, 60
    A = rng.normal(size=(n, k)) * np.r_[3.0, 2.0, 1.0, 0.5, 0.3, 0.05, 0.01]  # some directions barely informed
    x0, sd = np.zeros(k), np.full(k, 1.0)

    def stat(x_true):
        y = A @ x_true + rng.normal(size=n)
        J = np.vstack([A, np.diag(1.0 / sd)])
        x = np.linalg.lstsq(J, np.r_[y, x0 / sd], rcond=None)[0]
        fun = np.r_[A @ x - y, (x - x0) / sd]
        return prior_conflict(J, fun, n, x, x0, sd)

    draws = [stat(rng.normal(size=k) * sd) for _ in range(1500)]
    rate = np.mean([c.p < 0.05 for c in draws])
    assert 0.03 < rate < 0.075, rate
    assert all(4 <= c.dof <= 6 for c in draws)  # the barely informed directions are not tested
    off = [stat(x0 + 6.0 * sd * np.r_[1, 0, 0, 0, 0, 0, 0]) for _ in range(100)]
    assert np.mean([c.p < 0.01 for c in off]) > 0.95
    assert np.median([abs(c.z[0]) for c in off]) > 4.0


def _beyond(mach, alt, gd, factors):
    design = AC.model_at(mach, alt, gd)
    return design, design.__class__.from_vector(design.as_vector() * np.asarray(factors))


@pytest.mark.slow  # 6 noisy manoeuvres x III and IV
def test_method_iv_follows_the_data_beyond_the_papers_box_and_says_off_table():
    """An airframe 35-45 % off its table in K_q, z_th2 and K_nz (beyond the ±20 % box): Method III sits on its
    bounds, Method IV (physical bounds, prior released) recovers the margins within its intervals, says ``off
    table``, and its verdict is never ``cleared``.  The same flights of the table's own airframe: no note."""
    from pipeline.estimate.clearance.verdict import RequirementConfig, verdict

    mach, alt, gd = POINTS[0]
    design, flown = _beyond(mach, alt, gd, [1.45, 0.6, 1.0, 1.0, 1.35, 1.0, 1.0])
    assert broken_loop(AC, flown, gd, mach=mach, alt_ft=alt).spectral_radius() < 1
    truth = loop_margins(broken_loop(AC, flown, gd, mach=mach, alt_ft=alt))
    table = loop_margins(broken_loop(AC, design, gd, mach=mach, alt_ft=alt))
    assert abs(table.gm_db - truth.gm_db) > 1.0  # the test can fail: the table is far off the truth
    rng = np.random.default_rng(21)
    hits, on_bound_iii, notes = 0, 0, 0
    for _ in range(4):
        spec = _fly(flown, mach, alt, gd, rng, noisy=True, tail=14.0)
        iii = method_iii(spec, AC, x0=design, gear_down=gd, mach=mach, alt_ft=alt)
        iv = method_iv(spec, AC, x0=design, gear_down=gd, mach=mach, alt_ft=alt)
        on_bound_iii += "on bound" in iii.status
        assert iv.usable and "on bound" not in iv.status, iv.status
        notes += "off table" in iv.status
        for name in ("gm_db", "pm_deg"):
            lo, hi = getattr(iv.interval, name)
            hits += lo <= getattr(truth, name) <= hi
        assert abs(iv.margins.gm_db - truth.gm_db) < 0.6 and abs(iv.margins.pm_deg - truth.pm_deg) < 3.0
        ident = {i.name: i for i in iv.fit.identified}
        if "off table" in iv.status:
            assert all(i.released for i in ident.values())
            assert ident["K_q"].ratio == pytest.approx(1.45, abs=0.15)
            v, why = verdict(usable=iv.usable, status=iv.status, gm_db=iv.margins.gm_db,
                             gm_lower_db=iv.margins.gm_lower_db, pm_deg=iv.margins.pm_deg, zone_passed=True,
                             issues=iv.issues, requirement=RequirementConfig())
            assert v != "cleared" and ("off table" in why or v == "not cleared"), (v, why)
    assert on_bound_iii >= 3 and notes >= 3 and hits >= 6, (on_bound_iii, notes, hits)
    rng = np.random.default_rng(21)
    for _ in range(2):  # the table's own airframe: the prior holds, no note
        iv = method_iv(_fly(design, mach, alt, gd, rng, noisy=True, tail=14.0), AC, x0=design, gear_down=gd,
                       mach=mach, alt_ft=alt)
        assert "off table" not in iv.status and not any(i.released for i in iv.fit.identified), iv.status
        assert iv.fit.conflict is not None and iv.fit.conflict.p > 0.01

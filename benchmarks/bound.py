"""The information bound: how close Method IV comes to the best any estimator could do on the same data.

For one test point flown over many noise seeds, the **oracle Cramér–Rao bound** of each margin is
computed from what no estimator has: the flown airframe's true parameters and the noise's true
spectrum.  The noise of each seed is the data minus the true closed loop's response from P1
(``Q - H_q/(1 + beta) P1`` and the same for Nz); its 2x2 (q, Nz) spectral density per frequency is
the mean over the seeds (each seed's periodogram divided by its window length, interpolated to a
common grid, and smoothed over +-2 bins).  The Fisher information of the seven parameters in one
seed's spectra is then ``sum_f 2 Re(J_f^H S_f^-1 J_f)`` (complex Gaussian bins, ``J_f`` the
derivative of the predicted spectra at the true parameters), plus the precision of Method IV's
prior (``prior_scatter`` times half each bound width: the same prior, so the bound is that of an
estimator with the same knowledge of the table); the bound of a margin is ``g' F^-1 g`` with ``g``
its gradient through the exact loop margins.

It is a lower bound on the scatter of any unbiased estimator with that prior: one that knew the
noise spectrum exactly (Method IV estimates it from the residuals, each bin from its neighbours).
So ``IV sd / bound`` near 1 means the estimator is efficient, and a criterion on the largest error
over many seeds is then a statement about the data, not about the estimator: the table gives the
probability that ``seeds`` draws of an efficient estimator's normal error all stay within the limit.
Only the benchmark reads the truth; the estimator never does.
"""
from __future__ import annotations

import math

import numpy as np

from .cases import cached_cases, case_spectra

MARGINS = ("gm_db", "pm_deg")
#: smoothing of the ensemble spectral density, bins each side
SMOOTH = 2


def _seed_noise(case, settings):
    """``(aircraft, spectra, true parameters, the model, its noise (2, n_f), window length s)`` of one seed's
    flight data."""
    from pipeline.estimate.methods.closed_loop import ClosedLoop
    from pipeline.io.aircraft_file import load_aircraft
    from pipeline.model.aircraft import PARAM_NAMES

    ac = load_aircraft(case.aircraft_name, case.aircraft_dir)
    sp = case_spectra(case, "flight", settings.methods)
    xt = np.array([case.truth["true_params"][k] for k in PARAM_NAMES])
    model = ClosedLoop(ac, sp, case.gear_down, case.mach, case.alt_ft)
    pq, pn = model(xt)
    return ac, sp, xt, model, np.stack([sp.Q - pq, sp.NZ - pn]), len(case.windows["flight"]["p1"]) / case.fs


def _density(f_src: np.ndarray, e: np.ndarray, t_s: float, f_dst: np.ndarray) -> np.ndarray:
    """The periodogram ``e e^H / T`` ``(n_f, 2, 2)`` of one seed, interpolated to ``f_dst``."""
    C = np.einsum("if,jf->fij", e, e.conj()) / t_s
    out = np.empty((len(f_dst), 2, 2), complex)
    for i in range(2):
        for j in range(2):
            out[:, i, j] = np.interp(f_dst, f_src, C[:, i, j].real) + 1j * np.interp(f_dst, f_src, C[:, i, j].imag)
    return out


def point_bound(world: str, segment: str, seeds: int, cache: str | None) -> dict:
    """The oracle bound of each margin at one test point (its flight data over ``seeds`` seeds).

    The information and the margins' gradients are the test planner's (:mod:`pipeline.plan.bound`), with the
    noise spectrum measured from the seeds and the true parameters in place of the table's."""
    from pipeline.estimate.methods.prior import physical_bounds, prior_form
    from pipeline.plan.bound import central_gradient, fisher_information, loop_gradients, margin_sd, prior_precision
    from pipeline.settings import Settings

    settings = Settings()
    iv = settings.methods.iv
    cases = [c for s in range(seeds) for c in cached_cases(world, s, cache) if c.name == segment]
    got = [_seed_noise(c, settings) for c in cases]
    dens = [(g[1].f_hz, g[4], g[5]) for g in got]
    var = {k: [] for k in MARGINS}
    for case, (ac, sp, xt, model, _, t_s) in zip(cases, got):
        f = sp.f_hz
        S = np.mean([_density(fs, e, t, f) for fs, e, t in dens], axis=0)
        S = np.array([S[max(0, i - SMOOTH):i + SMOOTH + 1].mean(axis=0) for i in range(len(f))]) * t_s
        J = central_gradient(lambda x: np.stack(model(x)), xt)  # (7, 2, n_f)
        x0 = ac.model_at(case.mach, case.alt_ft, case.gear_down).as_vector()
        pf = prior_form(x0, ac.bounds.around(ac.model_at(case.mach, case.alt_ft, case.gear_down)),
                        physical_bounds(x0, iv.bound_factor), iv)
        info = fisher_information(J, S) + prior_precision(pf.prior_sd, len(xt))
        # the margins' total derivatives as the intervals take them (crossovers moving with the parameters)
        _, g = loop_gradients(ac, xt, pf.scale, gear_down=case.gear_down, mach=case.mach, alt_ft=case.alt_ft)
        for k in MARGINS:
            var[k].append(margin_sd(g[k], info) ** 2)
    return {"world": world, "segment": segment, "n": len(cases),
            **{f"bound_{k}": math.sqrt(float(np.mean(v))) for k, v in var.items()}}


def within(limit: float, sd: float, draws: int) -> float:
    """Probability that ``draws`` normal errors of standard deviation ``sd`` all stay within ``+-limit``."""
    return math.erf(limit / (sd * math.sqrt(2.0))) ** draws


def bound_table(rows: list[dict], *, seeds: int, cache: str | None, per_world: int = 2,
                limits: dict[str, float] | None = None) -> list[str]:
    """Markdown table: the ``per_world`` flight test points of each world where IV's PM scatters most."""
    limits = limits or {"gm_db": 0.8, "pm_deg": 2.0}
    out = ["| world | test point | seeds | margin | IV sd | IV max | oracle bound | IV sd / bound | "
           "P(all within the limit), efficient | limit |", "|---|---|---|---|---|---|---|---|---|---|"]
    for world in dict.fromkeys(r["world"] for r in rows):
        spread = {}
        for r in rows:
            if r["world"] == world and r["source"] == "flight" and r["IV_usable"]:
                spread.setdefault(r["segment"], []).append(r)
        sd_pm = {s: float(np.std([r["IV_pm_deg"] - r["true_pm_deg"] for r in rs])) for s, rs in spread.items()}
        for seg in sorted(sd_pm, key=sd_pm.get, reverse=True)[:per_world]:
            b = point_bound(world, seg, seeds, cache)
            for k in MARGINS:
                e = np.array([r[f"IV_{k}"] - r[f"true_{k}"] for r in spread[seg]])
                sd, bk = float(np.std(e)), b[f"bound_{k}"]
                out.append(f"| {world} | {seg} | {b['n']} | {k} | {sd:.2f} | {np.max(np.abs(e)):.2f} | {bk:.2f} | "
                           f"{sd / bk:.2f} | {within(limits[k], bk, b['n']):.2f} | {limits[k]:g} |")
    return out


__all__ = ["point_bound", "bound_table", "within"]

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


def _gradient(fun, x: np.ndarray, rel: float = 1e-6) -> np.ndarray:
    """Central differences of an array function of the parameters (rows: parameters)."""
    h = rel * np.maximum(1.0, np.abs(x))
    return np.array([(np.asarray(fun(x + hi)) - np.asarray(fun(x - hi))) / (2 * hi[i])
                     for i, hi in enumerate(np.diag(h))])


def point_bound(world: str, segment: str, seeds: int, cache: str | None) -> dict:
    """The oracle bound of each margin at one test point (its flight data over ``seeds`` seeds)."""
    from pipeline.estimate.margins.intervals import margin_gradients
    from pipeline.estimate.margins.classical import loop_margins
    from pipeline.model.loop import LoopFactory
    from pipeline.settings import Settings

    settings = Settings()
    cases = [c for s in range(seeds) for c in cached_cases(world, s, cache) if c.name == segment]
    got = [_seed_noise(c, settings) for c in cases]
    dens = [(g[1].f_hz, g[4], g[5]) for g in got]
    var = {k: [] for k in MARGINS}
    for case, (ac, sp, xt, model, _, t_s) in zip(cases, got):
        f = sp.f_hz
        S = np.mean([_density(fs, e, t, f) for fs, e, t in dens], axis=0)
        S = np.array([S[max(0, i - SMOOTH):i + SMOOTH + 1].mean(axis=0) for i in range(len(f))]) * t_s
        J = _gradient(lambda x: np.stack(model(x)), xt)  # (7, 2, n_f)
        F = sum(2.0 * np.real(J[:, :, i].conj() @ np.linalg.inv(S[i]) @ J[:, :, i].T) for i in range(len(f)))
        x0 = ac.model_at(case.mach, case.alt_ft, case.gear_down)
        lo, hi = ac.bounds.around(x0)
        sd = settings.methods.iv.prior_scatter * 0.5 * (hi - lo)
        Finv = np.linalg.inv(F + np.diag(1.0 / sd ** 2))
        # the margins' total derivatives as the intervals take them (crossovers moving with the parameters)
        loops = LoopFactory(ac, case.gear_down, mach=case.mach, alt_ft=case.alt_ft)
        g = margin_gradients(loops, xt, loop_margins(loops(xt)), step=1e-5 * (hi - lo),
                             nyquist_hz=0.5 * ac.sample_rate_hz)
        for k in MARGINS:
            var[k].append(float(g[k] @ Finv @ g[k]))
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

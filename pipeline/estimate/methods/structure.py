"""Does the fitted model hold the data?  A whiteness test of a fit's residuals across frequency.

A fit's noise-whitened residuals (Method IV's, :mod:`pipeline.estimate.methods.method_iv`) are, when the
model structure holds the airframe and the disturbance is stationary noise, independent from one
frequency bin to the next: the bins of one rectangular record's discrete Fourier transform are
uncorrelated for stationary noise, and the whitening gives each bin unit variance.  What the model
cannot hold is not like that:

* a misfit that is smooth in frequency (a zero pair the paper's ``(s + z_h2)(s + z_h3)`` cannot
  make, a mode the two-state short period does not have) moves neighbouring bins' residuals
  together: the weights, estimated from the residuals of the neighbours, absorb its size but not
  its coherence;
* a response localised in time, at ``t0`` into the record (the harmonics of a nonlinear
  aerodynamic response during the 3-2-1-1's biggest pulse, a gust burst), adds a term whose phase
  turns by ``2 pi t0 / T`` from bin to bin: correlated at every frequency lag.

The test is the portmanteau (Box-Pierce) statistic over frequency lags ``k = 1 … lags`` of each
channel's complex whitened residual ``w``,

    r_k = sum_i w_{i+k} conj(w_i) / sum_i |w_i|^2,        Q = 2 n sum_k |r_k|^2,

which for independent circular complex residuals is chi-squared with ``2 lags`` degrees of freedom
(each ``r_k`` has independent real and imaginary parts of variance ``1 / 2n``).  Each channel is
tested at ``alpha / 2`` (Bonferroni over the two channels).  The test cannot tell which of the
causes it sees (structure, nonlinearity, a non-stationary gust, the transient of a record that does
not start and end at rest, for which the output-error model has no term), and says so; on the
built-in simulator, where the structure holds and the aircraft is linear, it fires on 2-5 % of the
lca-like's flight estimates, and on most of an F-16-like airframe's in turbulence (record
transients: ``benchmarks/ESTIMATORS.md``).

No plotting here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import gammaincc

from ..status import Issue, Status

#: the channels' names in the order of the residuals
CHANNELS = ("q", "Nz")


@dataclass(frozen=True)
class Whiteness:
    """Portmanteau test of one fit's whitened residuals, per channel."""

    q_stat: tuple[float, ...]  #: portmanteau statistic Q of each channel (:data:`CHANNELS` order)
    p_value: tuple[float, ...]  #: chi-squared (2 ``lags`` dof) upper-tail probability of each Q
    lags: int  #: frequency lags summed
    n_bins: int  #: bins tested
    alpha: float  #: family-wise false-alarm probability of the test (both channels)

    def variance_inflation(self) -> float:
        """How much the residuals' correlation across bins inflates an estimate's variance: ``1 + 2 L r`` with
        ``r = sqrt(max(Q - 2L, 0) / (2 n L))`` the rms lag correlation of the worst channel beyond its expectation
        (``Q = 2 n sum |r_k|^2`` over ``L`` lags; a sum over ``n`` bins correlated by ``r`` at each of ``L`` lags
        has ``1 + 2 L r`` times the variance of one over white bins).  1 for white residuals."""
        if self.white or not self.n_bins:
            return 1.0
        q = max((x for x in self.q_stat if math.isfinite(x)), default=0.0)
        r = math.sqrt(max(q - 2 * self.lags, 0.0) / (2.0 * self.n_bins * self.lags))
        return 1.0 + 2.0 * self.lags * min(r, 1.0)

    @property
    def white(self) -> bool:
        """True when no channel rejects whiteness at ``alpha / 2``."""
        return all(not p < 0.5 * self.alpha for p in self.p_value)

    def issue(self) -> Issue | None:
        """The ``unmodelled`` note when a channel is not white (None: white)."""
        if self.white:
            return None
        bad = [f"{c} (Q = {q:.0f} on {2 * self.lags} dof, p = {p:.0e})"
               for c, q, p in zip(CHANNELS, self.q_stat, self.p_value) if p < 0.5 * self.alpha]
        return Issue(Status.UNMODELLED,
                     "residual not white in " + ", ".join(bad) + ": the model does not hold all of the data "
                     "(unmodelled dynamics, a nonlinear response, a gust burst, a record not at rest at its ends); "
                     f"the interval is widened x{math.sqrt(self.variance_inflation()):.2f} by the residuals' "
                     "correlation across bins, and the margins may still be biased")


def portmanteau(w: np.ndarray, lags: int) -> float:
    """Box-Pierce statistic ``2 n sum_k |r_k|^2`` of a complex sequence over frequency lags 1 … ``lags``."""
    w = np.asarray(w, dtype=complex)
    n = len(w)
    p = float(np.sum(np.abs(w) ** 2))
    if n <= lags or p <= 0.0:
        return math.nan
    r = np.array([np.sum(w[k:] * np.conj(w[:-k])) for k in range(1, lags + 1)]) / p
    return float(2 * n * np.sum(np.abs(r) ** 2))


def whiteness(channels: tuple[np.ndarray, ...], *, lags: int = 6, alpha: float = 1e-4) -> Whiteness:
    """Test each channel's whitened complex residuals (one per bin, in frequency order) for whiteness.

    Parameters
    ----------
    channels
        Whitened residuals of q and Nz, complex, unit variance per bin under the noise model.
    lags
        Frequency lags of the portmanteau statistic.
    alpha
        False-alarm probability of the whole test (both channels) when the residuals are white.
    """
    qs = tuple(portmanteau(w, lags) for w in channels)
    ps = tuple(float(gammaincc(lags, 0.5 * q)) if math.isfinite(q) else math.nan for q in qs)
    return Whiteness(qs, ps, lags, min(len(w) for w in channels), alpha)


#: relative rms misfit of the fit below which the whiteness test is not run: a misfit of 1e-4 of the
#: response moves a margin by about 1e-3 dB (20 log10(1 + 1e-4)); noise-free data fit that closely,
#: and their residual is the record's numerical remainder, never white and never of consequence
NEGLIGIBLE_MISFIT = 1e-4


def fit_whiteness(data: tuple[np.ndarray, np.ndarray], predicted: tuple[np.ndarray, np.ndarray],
                  fun: np.ndarray, n_data: int, c) -> Whiteness | None:
    """:func:`whiteness` of Method IV's final whitened residuals ``fun`` (``[Re w_q, Im w_q, Re w_nz, Im w_nz,
    prior rows]``), or None where not tested.

    ``data``, ``predicted``: the (Q, NZ) spectra and the fit's prediction of them; ``c``: the ``[methods.iv]``
    settings.  Only after a reweighting pass are the residuals whitened by the noise measured in each bin,
    and only a misfit above :data:`NEGLIGIBLE_MISFIT` of the response is tested."""
    if c.iterations == 0:
        return None
    rel = max(float(np.linalg.norm(d - p) / (np.linalg.norm(d) or 1.0)) for d, p in zip(data, predicted))
    if rel < NEGLIGIBLE_MISFIT:
        return None
    n = n_data // 4
    w = (fun[:n] + 1j * fun[n:2 * n], fun[2 * n:3 * n] + 1j * fun[3 * n:4 * n])
    return whiteness(w, lags=c.whiteness_lags, alpha=c.whiteness_alpha)


def chi2_1_quantile(p: float) -> float:
    """Quantile of chi-squared with 1 degree of freedom (the square of a normal quantile): the threshold of
    Method IV's likelihood-ratio test of the paper's Nz zeros against the general numerator."""
    from scipy.special import ndtri

    return float(ndtri(0.5 + 0.5 * p) ** 2)


__all__ = ["Whiteness", "whiteness", "portmanteau", "fit_whiteness", "chi2_1_quantile", "NEGLIGIBLE_MISFIT", "CHANNELS"]

"""What an estimation method returns for one segment: plain data, no numerics.

* :class:`MethodResult`: the outcome of one method (I-IV) on one segment: its margins, beta, status issues,
  and for the model-based Methods III and IV their fit, intervals and disk/delay margins;
* :class:`FitResult`: Method III's (or IV's) fit;
* :class:`Identified`: one parameter of Method IV's identified model against its design-table value;
* :class:`NoiseDensity`: the noise spectrum of (q, Nz) Method IV measured from its fit's residuals.

Made by :mod:`pipeline.estimate.methods.paper` (Methods I-III), :mod:`pipeline.estimate.methods.method_iv` and
:func:`pipeline.estimate.methods.prior.identified_model`, run together by :mod:`pipeline.estimate.methods.run_all`;
recorded by :mod:`pipeline.results.build`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...model.aircraft import ShortPeriod
from ..margins.intervals import Interval
from ..margins.classical import Margins
from ..margins.robust import RobustMargins
from ..status import Issue, status_text, usable


@dataclass(frozen=True)
class MethodResult:
    """Outcome of one method on one segment."""

    method: str  #: "I", "II", "III", "IV"
    margins: Margins  #: margins of beta (NaN where none)
    f_hz: np.ndarray  #: frequencies of beta, Hz
    beta: np.ndarray  #: broken-loop response at f_hz
    issues: tuple[Issue, ...]  #: status issues (empty: ok)
    fit: "FitResult | None" = None  #: Methods III and IV
    interval: "Interval | None" = None  #: confidence intervals of the margins (Methods III and IV)
    robust: "RobustMargins | None" = None  #: disk and delay margins of the fitted loop (Methods III and IV)

    @property
    def status(self) -> str:
        """The status words (:func:`pipeline.estimate.status.status_text`)."""
        return status_text(self.issues)

    @property
    def usable(self) -> bool:
        """True when nothing worse than a qualifier applies."""
        return usable(self.issues)


@dataclass(frozen=True)
class FitResult:
    """Method III's (or IV's) fit."""

    x: ShortPeriod  #: fitted parameters
    x0: ShortPeriod  #: table values (centre of the bounds)
    lower: np.ndarray  #: XLB
    upper: np.ndarray  #: XUB
    cost: float  #: J(X) of DESIGN.md §3 at the optimum
    cost0: float  #: J(x0)
    n_q: int  #: bins used for q
    n_nz: int  #: bins used for Nz
    on_bound: tuple[str, ...]  #: parameters within 0.1 % (of the bound width) of a bound
    nfev: int  #: function evaluations
    H_q: np.ndarray  #: fitted model q/P2 at the spectra frequencies
    H_nz: np.ndarray  #: fitted model Nz/P2 at the spectra frequencies
    beta_lower: np.ndarray  #: beta of the XLB model at the dense frequencies
    beta_upper: np.ndarray  #: beta of the XUB model
    f_dense_hz: np.ndarray  #: dense frequencies of beta / beta_lower / beta_upper
    #: Method IV: the identified model, each parameter against its table value (empty for Method III)
    identified: tuple["Identified", ...] = ()
    #: Method IV: the prior-data conflict test of its first fit (None: no prior, or Method III)
    conflict: object | None = None
    #: Method IV: the noise spectrum measured from its final fit's residuals (None: Method III, or the window's
    #: length unknown)
    noise: "NoiseDensity | None" = None


@dataclass(frozen=True)
class NoiseDensity:
    """The noise power spectral density of (q, Nz) per frequency bin of Method IV's band: the 2x2 covariance its
    weights whiten by (:func:`pipeline.estimate.methods.weights.noise_psd`), measured from its final fit's
    residuals, over the analysis window's length.

    Two-sided: a white noise of density ``S`` sampled at ``fs`` has variance ``S fs``; the one-sided density is
    ``2 S``.  ``s_qn = E[e_q conj(e_nz)] / T`` of the residual spectra ``e`` (unit x s) and the window length
    ``T`` (s), shrunk by ``channel_correlation`` as the weights are."""

    f_hz: np.ndarray  #: the band's bins, Hz
    s_qq: np.ndarray  #: q's noise density, (deg/s)^2/Hz
    s_nn: np.ndarray  #: Nz's noise density, g^2/Hz
    s_qn: np.ndarray  #: their cross-spectral density ``E[e_q conj(e_nz)] / T`` (complex), (deg/s) g/Hz


@dataclass(frozen=True)
class Identified:
    """One parameter of an identified model against its design-table value."""

    name: str  #: the parameter (PARAM_NAMES, or NZQ_NAMES in the general form)
    value: float  #: identified value, in the parameter's unit
    table: float  #: design-table value at the condition
    lo: float  #: lower end of its confidence interval (the margins' level and quantile)
    hi: float  #: upper end
    table_sd: float  #: the table's declared scatter (the prior's 1-sigma), same unit
    released: bool  #: True when the prior-data conflict test released its prior (``off table``)
    z: float  #: its conflict z (displacement over its sd under the table), NaN where the data do not inform it

    @property
    def ratio(self) -> float:
        """``value / table`` (NaN for a zero table value)."""
        return self.value / self.table if self.table != 0 else math.nan


__all__ = ["MethodResult", "FitResult", "Identified", "NoiseDensity"]

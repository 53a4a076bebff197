"""Method IV's prior and bounds: the design table as a prior, never a box (issue 23).

* :func:`physical_bounds`: the bounds of the fit, physical only (signs, a broad factor);
* :class:`PriorForm`, :func:`prior_form`: a model form's prior (the table's declared scatter: half its
  ``[bounds]`` box times ``prior_scatter``) beside those bounds;
* :func:`prior_conflict`: the prior-data conflict test of a MAP fit (:class:`Conflict`), on which Method IV
  releases the prior (:mod:`pipeline.estimate.methods.method_iv`, the ``off table`` note);
* :func:`identified_model`: each parameter of the fit against its table value (the identified model).

No plotting, no fitting here: the fit that uses them is Method IV's.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from ..config import EstimatorConfig
from .results import Identified


def physical_bounds(x0: np.ndarray, factor: float) -> tuple[np.ndarray, np.ndarray]:
    """Method IV's bounds about a table vector ``x0`` (either form: ``b`` is the 4th parameter in both).

    Physical only, never the table's box: each parameter keeps the sign of its table value (the plant class:
    which zeros are non-minimum-phase, the sign of the control power) within ``1/factor`` to ``factor`` times
    it; ``b = w_n^2`` (negative: an unstable airframe) may change sign, within ``b0 ± (factor - 1) s`` with
    ``s = max(|b0|, a0^2)`` (the short period's own scale).  A parameter whose table value is zero gets
    ``±1`` in its unit."""
    v = np.asarray(x0, float)
    lo, hi = np.empty(len(v)), np.empty(len(v))
    for i, x in enumerate(v):
        if i == 3:
            s = max(abs(x), v[2] ** 2, 1e-9)
            lo[i], hi[i] = x - (factor - 1.0) * s, x + (factor - 1.0) * s
        elif x == 0.0:
            lo[i], hi[i] = -1.0, 1.0
        else:
            a, b = x / factor, x * factor
            lo[i], hi[i] = min(a, b), max(a, b)
    return lo, hi


def general_bounds(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the general numerator's (nz_sum, nz_prod) from the paper's on (z_h2, z_h3): their sums and the
    extreme corner products (the same box of zeros, closed under complex pairs of that size)."""
    corners = [lo[5] * lo[6], lo[5] * hi[6], hi[5] * lo[6], hi[5] * hi[6]]
    return np.r_[lo[:5], lo[5] + lo[6], min(corners)], np.r_[hi[:5], hi[5] + hi[6], max(corners)]


class PriorForm(NamedTuple):
    """One model form's prior and bounds: centre, physical bounds, prior 1-sigma, scale."""

    x0: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    prior_sd: np.ndarray | None
    scale: np.ndarray


def prior_form(x0: np.ndarray, box: tuple[np.ndarray, np.ndarray], bounds: tuple[np.ndarray, np.ndarray],
          c: EstimatorConfig) -> PriorForm:
    """A form's prior (1-sigma ``prior_scatter`` x half the table's ``box``) and its physical ``bounds``."""
    width = box[1] - box[0]
    return PriorForm(x0, *bounds, c.prior_scatter * 0.5 * width if c.prior_scatter > 0 else None, width)


#: a released prior's 1-sigma, in units of the table's scatter: flat over any physical range
RELEASED = 1e3
#: an eigen-direction of the parameters whose data supply less than this fraction of its information (against
#: the prior's) is not tested for conflict: the fit did not move along it
INFORMED = 0.05


@dataclasses.dataclass(frozen=True)
class Conflict:
    """The prior-data conflict test of a MAP fit (Box 1980; Evans & Moshonov 2006, in its Gaussian form).

    Linearised at the fit, the MAP's displacement from the table ``d = x - x0`` has, when the airframe is a
    draw from the table's scatter, the covariance ``P - S`` (``P``: the prior's, ``S``: the posterior's): the
    prior's spread less what the data did not resolve.  ``chi2 = d' (P - S)^+ d`` over the directions the data
    inform (:data:`INFORMED`) is then chi-squared with ``dof`` degrees of freedom."""

    chi2: float  #: the statistic over the tested parameters
    dof: int  #: its degrees of freedom (informed directions)
    p: float  #: its tail probability
    z: np.ndarray  #: each parameter's displacement over its own sd under the table, NaN where uninformed


def prior_conflict(jac: np.ndarray, fun: np.ndarray, n_data: int, x: np.ndarray, x0: np.ndarray,
                   prior_sd: np.ndarray) -> Conflict:
    """:class:`Conflict` of the fit (``jac``, ``fun``: the stacked whitened data and prior rows of Method IV's
    fit)."""
    from scipy.stats import chi2 as chi2_dist

    k = len(x)
    s2 = float(np.sum(fun[:n_data] ** 2)) / max(n_data - k, 1)
    z = np.full(k, math.nan)
    try:
        S = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return Conflict(math.nan, 0, math.nan, z)
    sd = math.sqrt(s2) * prior_sd  # the prior as the fit weighs it (its rows beside data rows of variance s2)
    C = (np.diag(sd ** 2) - S) / np.outer(sd, sd)  # I - P^-1/2 S P^-1/2
    lam, U = np.linalg.eigh(0.5 * (C + C.T))
    keep = lam > INFORMED
    y = U.T @ ((x - x0) / sd)
    chi2 = float(np.sum(y[keep] ** 2 / lam[keep]))
    dof = int(keep.sum())
    c_ii = np.diag(C)
    z = np.where(c_ii > INFORMED, (x - x0) / (sd * np.sqrt(np.maximum(c_ii, 1e-300))), math.nan)
    return Conflict(chi2, dof, float(chi2_dist.sf(chi2, dof)) if dof else 1.0, z)


def identified_model(names, x: np.ndarray, x0: np.ndarray, table_sd: np.ndarray, released: np.ndarray,
                     cov: np.ndarray | None, z: np.ndarray, q: float) -> tuple:
    """Each parameter of a fit against its table value (:class:`pipeline.estimate.methods.results.Identified`): its
    interval ``x ± q sd`` (``sd`` from ``cov``; ``q`` the margins' quantile), the table's scatter ``table_sd``,
    whether its prior was ``released`` and its conflict ``z``."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0)) if cov is not None else np.full(len(x), math.nan)
    return tuple(Identified(n, float(x[i]), float(x0[i]), float(x[i] - q * sd[i]), float(x[i] + q * sd[i]),
                            float(table_sd[i]), bool(released[i]), float(z[i])) for i, n in enumerate(names))


__all__ = ["identified_model", "physical_bounds", "general_bounds", "PriorForm", "prior_form", "Conflict", "prior_conflict",
           "RELEASED", "INFORMED"]

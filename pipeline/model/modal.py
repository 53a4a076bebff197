"""The exact sampled-data plant P2 -> (q, Nz) in closed form, for many parameter vectors at once.

Methods III and IV evaluate the plant's response hundreds of times per segment (every residual
and every column of the finite-difference Jacobian).  :func:`~pipeline.model.loop.discretize_delayed`
computes it from two matrix exponentials and an eigen-decomposition of the transition matrix per
evaluation, ~50 µs of LAPACK and as much again of Python on 5x5 matrices.  The same exact map has a
closed form here, because the continuous plant is the actuator (fixed) in series with the
short-period airframe (eqs. 2-4), whose poles are the roots of a quadratic:

    G_y(s) = A_n(s) N_y(s) / (A_d(s) (s^2 + a s + b)) = sum_i r_iy / (s - p_i)

(distinct poles ``p_i``, residues ``r_iy = A_n(p_i) N_y(p_i) / prod_{j != i} (p_i - p_j)``, ``A_d``
monic), with ``N_q = K_q (s + z_th2)`` and, Nz at the sensor ``x_s`` ahead of the CG,
``N_nz = K_nz (s + z_h2)(s + z_h3) + k K_q s (s + z_th2)``, ``k = x_s (pi/180) / g``.  Each mode
behind the hold and the delay ``tau = N T + t_f`` is discretised exactly as in
:mod:`pipeline.model.loop` (Franklin, Powell & Workman §4.3.4), in its own eigenbasis:

    H_y(z) = z^-N sum_i r_iy (g0_i + g1_i / z) / (z - e^{p_i T}),
    g0_i = (e^{p_i (T - t_f)} - 1) / p_i,   g1_i = e^{p_i (T - t_f)} (e^{p_i t_f} - 1) / p_i.

That is the modal form :class:`~pipeline.model.loop.DelayedZOH` uses, with the eigenvalues known
analytically: no matrix exponential, no eigen-solver, every array operation broadcast over the
parameter vectors and the frequencies.  Where two poles (nearly) coincide the partial fractions
lose precision (residues grow as 1 / separation), so those vectors — and any actuator that is not
strictly proper with distinct poles — are computed by the state-space path instead.  The tests
check the two paths against each other.
"""
from __future__ import annotations

import math

import numpy as np

from .aircraft import G0, Aircraft, NzQuadratic, ShortPeriod

#: pole separation (relative to the largest pole magnitude, at least 1/s) below which a
#: parameter vector goes through the state-space path: the partial fractions' rounding grows as
#: eps / separation, 1e-12 here, far below the finite-difference steps of the fits (1.5e-8)
MIN_SEPARATION = 1e-4


class ModalPlant:
    """P2 (deg, at the actuator command) -> (q deg/s, Nz g) of the exact sampled-data plant.

    Parameters
    ----------
    aircraft : Aircraft
        Its actuator (continuous), frame time, computation delay and Nz sensor offset.
    """

    def __init__(self, aircraft: Aircraft, *, nz_form: str = "zeros"):
        from .loop import split_delay

        self.aircraft = aircraft
        #: columns 5 and 6 of a vector: "zeros" (z_h2, z_h3) or "coefficients" (nz_sum, nz_prod)
        self.nz_form = nz_form
        act = aircraft.actuator
        num = np.trim_zeros(np.asarray(act.num, dtype=float), "f")
        den = np.trim_zeros(np.asarray(act.den, dtype=float), "f")
        self.dt = float(aircraft.dt)
        self.N, self.frac_s = split_delay(aircraft.delay_s, self.dt)
        self.k_off = aircraft.nz_offset_m * math.pi / 180.0 / G0
        poles = np.roots(den) if len(den) > 1 else np.zeros(0)
        sep = (min(abs(a - b) for i, a in enumerate(poles) for b in poles[i + 1:])
               if len(poles) > 1 else np.inf)
        #: the closed form holds: a continuous, strictly proper actuator with distinct poles
        self.closed_form = (getattr(act, "domain", "s") == "s" and len(num) < len(den)
                            and sep > MIN_SEPARATION * max(1.0, float(np.max(np.abs(poles), initial=0.0))))
        self.act_num = num / den[0]
        self.act_poles = poles.astype(complex)
        self._exact = None
        self._grid = None
        self.n_poles = len(poles) + 2
        self._eye = np.eye(self.n_poles)
        self._big = np.where(np.eye(self.n_poles) > 0, np.inf, -0.0)  # masks the diagonal out of the gap

    def _nz_numerator(self, p: np.ndarray, c5: np.ndarray, c6: np.ndarray) -> np.ndarray:
        """The monic Nz numerator at ``p``: ``(p + z_h2)(p + z_h3)``, or ``p^2 + nz_sum p + nz_prod``."""
        if self.nz_form == "coefficients":
            return p * p + c5 * p + c6
        return (p + c5) * (p + c6)  # factored: the rounding of the paper's form as it always was

    def _act_num_at(self, p: np.ndarray) -> np.ndarray:
        """The actuator's numerator (over its leading denominator coefficient) at the poles."""
        if len(self.act_num) == 1:
            return self.act_num[0]
        return np.polyval(self.act_num, p)

    def _unit_circle(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``z = e^{j 2 pi f T}``, ``1/z`` and ``z^-N`` at ``f``; kept for the last grid (a fit asks the same one)."""
        last = self._grid
        if last is None or last[0].shape != f.shape or not np.array_equal(last[0], f):
            z = np.exp(2j * np.pi * f * self.dt)
            self._grid = last = (f.copy(), z, 1.0 / z, z ** (-self.N))
        return last[1:]

    def _state_space(self, x: np.ndarray, f_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One vector through :func:`~pipeline.model.loop.discretize_delayed` (the reference path)."""
        from .loop import airframe_ss, discretize_delayed, series, tf_ss

        if self._exact is None:
            self._exact = tf_ss(self.aircraft.actuator)
        sp = (NzQuadratic if self.nz_form == "coefficients" else ShortPeriod).from_vector(x)
        af, _ = airframe_ss(sp, self.aircraft.nz_offset_m)
        H = discretize_delayed(series(self._exact, af), self.aircraft.dt, self.aircraft.delay_s).freqresp(f_hz)
        return H[0, 0], H[1, 0]

    def __call__(self, x, f_hz) -> tuple[np.ndarray, np.ndarray]:
        """``(H_q, H_nz)`` at ``f_hz`` for ``x`` (7 parameters, :data:`PARAM_NAMES` order) or a stack
        ``(k, 7)`` of them (then arrays ``(k, n_f)``).

        Raises
        ------
        ValueError
            For a vector without a physical (alpha, q) realisation (as :func:`physical_derivatives`).
        """
        X = np.asarray(x, dtype=float)
        one = X.ndim == 1
        X = np.atleast_2d(X)
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        K_q, z_th2, a, b, K_nz, c5, c6 = X.T
        # the realisability test of physical_derivatives, so that both paths refuse the same vectors
        Mq = -(c5 if self.nz_form == "coefficients" else c5 + c6)
        Ma = (-a - Mq) * Mq - b
        if np.any(np.abs(Ma) < 1e-9) or np.any(np.abs(K_q) < 1e-12):
            bad = X[int(np.argmax((np.abs(Ma) < 1e-9) | (np.abs(K_q) < 1e-12)))]
            raise ValueError(f"short-period parameters {ShortPeriod.from_vector(bad)} have no physical "
                             f"(alpha, q) realisation")
        if not self.closed_form:
            Hs = [self._state_space(v, f) for v in X]
            Hq, Hn = np.array([h[0] for h in Hs]), np.array([h[1] for h in Hs])
            return (Hq[0], Hn[0]) if one else (Hq, Hn)
        root = np.sqrt((a * a - 4.0 * b).astype(complex))
        p = np.empty((len(X), self.n_poles), complex)
        p[:, :-2] = self.act_poles
        p[:, -2] = 0.5 * (-a + root)
        p[:, -1] = 0.5 * (-a - root)
        diff = p[:, :, None] - p[:, None, :]  # (k, n, n)
        diff += self._eye  # the diagonal (zero) becomes 1: the product over j != i
        dprime = diff.prod(axis=2)
        # separation of the closest pair and the smallest pole (the closed form divides by both)
        gap = np.abs(diff + self._big).min(axis=(1, 2))
        small = np.abs(p).min(axis=1)
        scale = np.maximum(1.0, np.abs(p).max(axis=1))
        close = (gap < MIN_SEPARATION * scale) | (small * self.dt < 1e-8)
        pz = p + z_th2[:, None]
        nq = K_q[:, None] * pz
        nn = K_nz[:, None] * self._nz_numerator(p, c5[:, None], c6[:, None]) + self.k_off * p * nq
        an = self._act_num_at(p)
        T, tf = self.dt, self.frac_s
        z, zi, shift = self._unit_circle(f)
        with np.errstate(divide="ignore", invalid="ignore"):  # the `close` rows are recomputed below
            rq, rn = an * nq / dprime, an * nn / dprime  # (k, n)
            pt = p * (T - tf)
            g0 = np.expm1(pt) / p
            if tf > 0:
                g1 = np.exp(pt) * np.expm1(p * tf) / p
                modes = (g0[:, :, None] + g1[:, :, None] * zi) / (z - np.exp(p * T)[:, :, None])  # (k, n, n_f)
            else:
                modes = g0[:, :, None] / (z - np.exp(p * T)[:, :, None])
            Hq = (rq[:, None, :] @ modes)[:, 0, :] * shift
            Hn = (rn[:, None, :] @ modes)[:, 0, :] * shift
        for i in np.nonzero(close)[0]:  # (nearly) repeated poles: the state-space path
            Hq[i], Hn[i] = self._state_space(X[i], f)
        return (Hq[0], Hn[0]) if one else (Hq, Hn)


__all__ = ["ModalPlant", "MIN_SEPARATION"]

"""Exact zero-order-hold discretisation with a computation delay (the plant side of DESIGN.md §2).

``x[k+1] = Phi x[k] + Gamma0 u[k-N] + Gamma1 u[k-N-1]`` with ``tau = N T + tf``: the continuous
plant behind a hold, the delay cutting each frame in two (Franklin, Powell & Workman, *Digital
Control*, §4.3.4); :class:`DelayedZOH` and its exact frequency response.  Used by
:mod:`pipeline.model.loop`, which re-exports these names.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class StateSpace:
    """Continuous or discrete linear system ``x' = A x + B u``, ``y = C x + D u``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray


# --------------------------------------------------------------------------- discretisation


def zoh_integrals(A: np.ndarray, B: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{A t}, int_0^t e^{A s} ds B)`` by one matrix exponential."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * t)
    return E[:n, :n], E[:n, n:]


@dataclass(frozen=True)
class DelayedZOH:
    """Exact discretisation of a continuous system behind a hold and a delay."""

    Phi: np.ndarray  #: state transition over one frame
    Gamma0: np.ndarray  #: input matrix of u[k-N]
    Gamma1: np.ndarray  #: input matrix of u[k-N-1]
    C: np.ndarray
    D: np.ndarray
    N: int  #: whole frames of delay
    frac_s: float  #: fractional delay tf, s (0 <= tf < T)
    dt: float  #: frame time T, s

    @functools.cached_property
    def _modal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """``(lam, C V, V^-1 Gamma0, V^-1 Gamma1)`` of the transition matrix, or None when its
        eigenvectors are too ill-conditioned for the modal form (computed once per system: the
        margins' root finders ask for the response at one frequency at a time)."""
        lam, V = np.linalg.eig(self.Phi)
        try:
            Vi = np.linalg.inv(V)
            # 1-norm condition number of the eigenvectors (cheap; an SVD is not needed)
            cond = np.abs(V).sum(axis=0).max() * np.abs(Vi).sum(axis=0).max()
        except np.linalg.LinAlgError:
            cond = np.inf
        if not cond < 1e8:
            return None
        return lam, self.C @ V, Vi @ self.Gamma0, Vi @ self.Gamma1

    def freqresp(self, f_hz) -> np.ndarray:
        """Response at ``z = exp(j 2 pi f T)``: array (n_out, n_in, n_f)."""
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        z = np.exp(2j * np.pi * f * self.dt)
        n = self.Phi.shape[0]
        modal = self._modal
        if modal is not None:
            # modal form: C (zI - Phi)^-1 G = (C V) diag(1 / (z - lam)) (V^-1 G), cheap for many z
            lam, CV, W0, W1 = modal
            R = 1.0 / (z[None, :] - lam[:, None])  # (n, n_f)
            G = W0[:, :, None] * R[:, None, :] + W1[:, :, None] * (R / z[None, :])[:, None, :]
            H = np.einsum("oi,ikf->okf", CV, G)
        else:  # (nearly) defective transition matrix: solve at each frequency
            zI = z[:, None, None] * np.eye(n)[None]
            Gs = np.linalg.solve(zI - self.Phi[None],
                                 np.broadcast_to(self.Gamma0, (len(z),) + self.Gamma0.shape)
                                 + self.Gamma1[None] / z[:, None, None])
            H = np.einsum("ij,fjk->ikf", self.C, Gs)
        H = H * z[None, None, :] ** (-self.N)
        # D acts on the input value held at t = kT: u[k-N] if tf == 0 else u[k-N-1]
        lag = self.N + (1 if self.frac_s > 0 else 0)
        H = H + self.D[:, :, None] * z[None, None, :] ** (-lag)
        return H


def real_polyval(coeffs, x: float) -> float:
    """A polynomial at a real point, 0.0 when the value is within its rounding error.

    Horner's scheme in floating point errs by up to about ``2 n eps sum|c_i x^i|``
    (Higham, *Accuracy and Stability of Numerical Algorithms*, §5.1); a value
    below that bound cannot be told from an exact root.

    Parameters
    ----------
    coeffs : sequence of float
        Coefficients in descending powers.
    x : float
        The point.

    Returns
    -------
    float
    """
    c = np.asarray(coeffs, dtype=float)
    v = float(np.polyval(c, x))
    bound = 4 * len(c) * np.finfo(float).eps * float(np.polyval(np.abs(c), abs(x)))
    return 0.0 if abs(v) <= bound else v


def split_delay(delay_s: float, dt: float) -> tuple[int, float]:
    """Split a computation delay into whole frames and a fraction: ``tau = N T + t_f``.

    Parameters
    ----------
    delay_s : float
        The delay ``tau``, s (>= 0).
    dt : float
        The frame time ``T``, s.

    Returns
    -------
    N : int
        Whole frames of delay.
    frac_s : float
        The fractional delay ``t_f``, s, ``0 <= t_f < T``; a remainder below
        ``1e-12 T`` (floating-point residue of a whole number of frames) is 0.
    """
    N = int(math.floor(delay_s / dt + 1e-12))
    tf = delay_s - N * dt
    if tf < 1e-12 * dt:
        tf = 0.0
    return N, tf


def discretize_delayed(ss: StateSpace, dt: float, delay_s: float) -> DelayedZOH:
    """Exact ZOH discretisation with an input delay of ``delay_s`` (any value >= 0)."""
    N, tf = split_delay(delay_s, dt)
    if tf == 0.0:
        Phi, G_all = zoh_integrals(ss.A, ss.B, dt)
        return DelayedZOH(Phi, G_all, np.zeros_like(G_all), ss.C, ss.D, N, 0.0, dt)
    E0, G0_ = zoh_integrals(ss.A, ss.B, dt - tf)
    E1, G1_ = zoh_integrals(ss.A, ss.B, tf)
    # e^{AT} = e^{A(T - tf)} e^{A tf}: two exponentials serve the whole frame
    return DelayedZOH(E0 @ E1, G0_, E0 @ G1_, ss.C, ss.D, N, tf, dt)


__all__ = ["StateSpace", "DelayedZOH", "zoh_integrals", "real_polyval", "split_delay", "discretize_delayed"]

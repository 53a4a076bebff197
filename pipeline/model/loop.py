"""The exact sampled-data broken loop (DESIGN.md §2).

P2 leaves the flight computer through a zero-order hold, waits the computation
delay ``tau`` (not a whole number of frames in general), drives the actuator and
the airframe, and q and Nz are sampled at the frame instants.  The discrete-time
map P2[k] -> (q[k], Nz[k]) is therefore exact when the continuous part is
discretised with the hold over the two sub-intervals the delay cuts each frame
into (Franklin, Powell & Workman, *Digital Control*, §4.3.4):

    x[k+1] = Phi x[k] + Gamma0 u[k-N] + Gamma1 u[k-N-1]
    Gamma0 = int_0^{T-tf} e^{A s} ds B,   Gamma1 = e^{A (T-tf)} int_0^{tf} e^{A s} ds B

with ``tau = N T + tf``, ``0 <= tf < T``.  The broken-loop response is then
``beta(z) = C_q(z) H_q(z) + C_nz(z) H_nz(z)`` at ``z = exp(j w T)``: no
continuous approximation of the hold, exact for every frequency below Nyquist.

No plotting here; results are plain arrays and dataclasses.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import tf2ss

from .aircraft import G0, Aircraft, Controller, ShortPeriod, TransferFunction

#: deg -> rad
D2R = math.pi / 180.0


# --------------------------------------------------------------------------- airframe


@dataclass(frozen=True)
class StateSpace:
    """Continuous or discrete linear system ``x' = A x + B u``, ``y = C x + D u``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray


def physical_derivatives(sp: ShortPeriod) -> dict[str, float]:
    """The dimensional derivatives ``Z_a, Z_d, M_a, M_q, M_d`` realising ``sp``.

    The short-period structure ``alpha' = Z_a alpha + q + Z_d d``,
    ``q' = M_a alpha + M_q q + M_d d`` reproduces eqs. (2)-(4) exactly when
    ``M_d = K_q``, ``M_q = -(z_h2 + z_h3)``, ``Z_a = -a - M_q``,
    ``M_a = Z_a M_q - b`` and ``Z_d = (K_q z_th2 + Z_a M_d) / M_a``.  Used by
    :func:`airframe_ss` and by the simulator's "flight" airframe.

    Parameters
    ----------
    sp : ShortPeriod
        Transfer-function parameters of the short-period airframe.

    Returns
    -------
    dict
        ``{"Z_a", "Z_d", "M_a", "M_q", "M_d"}`` (1/s, deg/s per deg, ...).

    Raises
    ------
    ValueError
        If ``sp`` has no physical (alpha, q) realisation (``M_a`` or ``M_d`` ~ 0).
    """
    Md = sp.K_q
    Mq = -(sp.z_h2 + sp.z_h3)  # the Nz numerator's zeros sum to -M_q for a short-period model
    Za = -sp.a - Mq
    Ma = Za * Mq - sp.b
    if abs(Ma) < 1e-9 or abs(Md) < 1e-12:
        raise ValueError(f"short-period parameters {sp} have no physical (alpha, q) realisation")
    Zd = (sp.K_q * sp.z_th2 + Za * Md) / Ma
    return {"Z_a": Za, "Z_d": Zd, "M_a": Ma, "M_q": Mq, "M_d": Md}


def airframe_ss(sp: ShortPeriod, nz_offset_m: float) -> tuple[StateSpace, np.ndarray]:
    """Short-period airframe as a 2-state system with a physical angle-of-attack state.

    Input: elevon (deg).  Outputs: ``[q (deg/s), Nz at the sensor (g)]``.  The
    states are (alpha, q) in deg and deg/s, with the usual short-period structure
    ``alpha' = Z_a alpha + q + Z_d d``, ``q' = M_a alpha + M_q q + M_d d``, chosen so
    that q/d is exactly eq. (2) and Nz/d exactly eq. (4) with eq. (3).

    Returns
    -------
    ss : StateSpace
    gust_col : ndarray, shape (2,)
        Input column of an angle-of-attack disturbance ``alpha_g`` (deg): the
        aerodynamics see ``alpha + alpha_g`` (vertical gust ``w_g / V``).  Its
        direct effect on Nz is ``ss.C[1, 0] * alpha_g``.
    """
    d = physical_derivatives(sp)
    Za, Zd, Ma, Mq, Md = d["Z_a"], d["Z_d"], d["M_a"], d["M_q"], d["M_d"]
    A = np.array([[Za, 1.0], [Ma, Mq]])
    B = np.array([[Zd], [Md]])
    # Nz_cg = K_nz + K_nz[(z2+z3-a) s + (z2 z3 - b)]/den : solve the strictly proper part for C
    n1 = sp.K_nz * (sp.z_h2 + sp.z_h3 - sp.a)
    n0 = sp.K_nz * (sp.z_h2 * sp.z_h3 - sp.b)
    # alpha/d numerator: Zd s + (Md - Mq Zd); q/d numerator: Md s + (Ma Zd - Za Md)
    M = np.array([[Zd, Md], [Md - Mq * Zd, Ma * Zd - Za * Md]])
    c = np.linalg.solve(M, np.array([n1, n0]))
    k = nz_offset_m * D2R / G0  # (g) per (deg/s^2) of pitch acceleration at x_s
    c_nz = c + k * A[1, :]
    d_nz = sp.K_nz + k * Md
    C = np.vstack([[0.0, 1.0], c_nz])
    D = np.array([[0.0], [d_nz]])
    return StateSpace(A, B, C, D), A[:, 0].copy()


def tf_ss(tf: TransferFunction) -> StateSpace:
    """State-space realisation of a SISO transfer function (continuous or discrete)."""
    A, B, C, D = tf2ss(tf.num, tf.den)
    return StateSpace(np.atleast_2d(A).astype(float), np.atleast_2d(B).astype(float),
                      np.atleast_2d(C).astype(float), np.atleast_2d(D).astype(float))


def series(first: StateSpace, second: StateSpace) -> StateSpace:
    """``second`` driven by the (single) output of ``first``."""
    n1, n2 = first.A.shape[0], second.A.shape[0]
    A = np.block([[first.A, np.zeros((n1, n2))], [second.B @ first.C, second.A]])
    B = np.vstack([first.B, second.B @ first.D])
    C = np.hstack([second.D @ first.C, second.C])
    D = second.D @ first.D
    return StateSpace(A, B, C, D)


def actuated_airframe(aircraft: Aircraft, sp: ShortPeriod) -> StateSpace:
    """Actuator followed by the airframe: P2-at-the-actuator (deg) -> [q, Nz]."""
    af, _ = airframe_ss(sp, aircraft.nz_offset_m)
    return series(tf_ss(aircraft.actuator), af)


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

    def freqresp(self, f_hz) -> np.ndarray:
        """Response at ``z = exp(j 2 pi f T)``: array (n_out, n_in, n_f)."""
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        z = np.exp(2j * np.pi * f * self.dt)
        n = self.Phi.shape[0]
        lam, V = np.linalg.eig(self.Phi)
        try:
            Vi = np.linalg.inv(V)
            # 1-norm condition number of the eigenvectors (cheap; an SVD is not needed)
            cond = np.abs(V).sum(axis=0).max() * np.abs(Vi).sum(axis=0).max()
        except np.linalg.LinAlgError:
            cond = np.inf
        if cond < 1e8:
            # modal form: C (zI - Phi)^-1 G = (C V) diag(1 / (z - lam)) (V^-1 G), cheap for many z
            CV = self.C @ V
            W0, W1 = Vi @ self.Gamma0, Vi @ self.Gamma1  # (n, n_in)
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


# --------------------------------------------------------------------------- the broken loop


@dataclass(frozen=True)
class BrokenLoop:
    """The sampled-data loop broken at the actuator command (DESIGN.md §2).

    ``beta = C_q H_q + C_nz H_nz`` with ``H = q/P2, Nz/P2`` of the exact
    discretisation; the closed loop is ``P2 = P1 - k * (C_q q + C_nz Nz)``.
    """

    plant: DelayedZOH  #: P2 -> [q, Nz]
    c_q: TransferFunction  #: discrete q feedback path
    c_nz: TransferFunction  #: discrete Nz feedback path
    dt: float  #: frame time, s

    def plant_freqresp(self, f_hz) -> tuple[np.ndarray, np.ndarray]:
        """``(H_q, H_nz)`` at ``f_hz``: deg/s per deg and g per deg."""
        H = self.plant.freqresp(f_hz)
        return H[0, 0], H[1, 0]

    def freqresp(self, f_hz) -> np.ndarray:
        """Broken-loop response beta at ``f_hz`` (complex, dimensionless)."""
        f = np.asarray(f_hz, dtype=float)
        Hq, Hnz = self.plant_freqresp(f)
        return self.c_q.freqresp(f, self.dt) * Hq + self.c_nz.freqresp(f, self.dt) * Hnz

    def real_response(self, z: float) -> float | None:
        """beta at a real ``z`` (1: f = 0, -1: Nyquist), computed in real arithmetic.

        There beta of a real loop is real, so a phase crossover at an end of the
        band is found exactly, not approached on a grid.  A factor that vanishes
        within the rounding of its evaluation is taken as exactly zero: the
        Tustin-mapped filters have (z + 1) zeros at Nyquist and an integral path
        a pole at z = 1, which rounding would otherwise turn into a huge or tiny
        value of random sign.

        Parameters
        ----------
        z : float
            A real point of the unit circle, normally 1.0 or -1.0.

        Returns
        -------
        float or None
            beta(z); ``None`` where the loop has a pole.
        """
        p = self.plant
        M = z * np.eye(p.Phi.shape[0]) - p.Phi
        if np.linalg.cond(M) > 1e12:  # a plant pole on the real axis of the circle
            return None
        lag = p.N + (1 if p.frac_s > 0 else 0)
        H = (p.C @ np.linalg.solve(M, p.Gamma0 + p.Gamma1 / z)) * z ** (-p.N) + p.D * z ** (-lag)
        beta = 0.0
        for c, h in ((self.c_q, H[0, 0]), (self.c_nz, H[1, 0])):
            num, den = real_polyval(c.num, z), real_polyval(c.den, z)
            if den == 0.0:
                return None
            beta += num / den * float(h)
        return beta

    def closed_loop_matrix(self, gain: float = 1.0) -> np.ndarray:
        """State matrix of the discrete closed loop with the loop gain scaled by ``gain``.

        State: plant x, the delay line u[k-1] ... u[k-N-1], controller states.
        """
        p = self.plant
        n = p.Phi.shape[0]
        L = p.N + 1  # delay line length: u[k-1] ... u[k-L]
        cq, cn = tf_ss(self.c_q), tf_ss(self.c_nz)
        nq, nn = cq.A.shape[0], cn.A.shape[0]
        # Outputs at kT depend on x and (through D) on the held input.
        # y = C x + D h, with h = u[k-N] (tf == 0, N >= 1 or N == 0 -> u[k] algebraic) or u[k-L].
        # u[k] = -g (Dq yq + Dn yn + Cq xq + Cn xn); a D term on u[k] itself would be an algebraic
        # loop, so we require it to be absent (true for any strictly proper actuator).
        if p.N == 0 and p.frac_s == 0.0 and np.any(p.D != 0):
            raise ValueError("algebraic loop: zero delay with a biproper actuator")
        ntot = n + L + nq + nn
        # Build u[k] = K_x x + K_l line + K_cq xq + K_cn xn
        # first the output map y = Cy_x x + Cy_l line
        Cy_x = p.C
        Cy_l = np.zeros((2, L))
        held = p.N if p.frac_s == 0.0 else p.N + 1  # index into u[k-held]
        if held >= 1:
            Cy_l[:, held - 1] = p.D[:, 0]
        # controller outputs: cq.C xq + cq.D yq
        yq_x, yq_l = Cy_x[0], Cy_l[0]
        yn_x, yn_l = Cy_x[1], Cy_l[1]
        fb_x = -gain * (cq.D[0, 0] * yq_x + cn.D[0, 0] * yn_x)
        fb_l = -gain * (cq.D[0, 0] * yq_l + cn.D[0, 0] * yn_l)
        fb_q = -gain * cq.C[0]
        fb_n = -gain * cn.C[0]
        urow = np.concatenate([fb_x, fb_l, fb_q, fb_n])  # u[k] as a row on the state
        Acl = np.zeros((ntot, ntot))
        ix, il = slice(0, n), slice(n, n + L)
        iq, inn = slice(n + L, n + L + nq), slice(n + L + nq, ntot)
        # plant: x+ = Phi x + Gamma0 u[k-N] + Gamma1 u[k-N-1]
        Acl[ix, ix] = p.Phi
        for lag, G in ((p.N, p.Gamma0), (p.N + 1, p.Gamma1)):
            if lag == 0:
                Acl[ix, :] += G @ urow[None, :]
            else:
                Acl[ix, n + lag - 1] += G[:, 0]
        # delay line: line0+ = u[k], line_i+ = line_{i-1}
        Acl[n, :] = urow
        for i in range(1, L):
            Acl[n + i, n + i - 1] = 1.0
        # controllers: xq+ = Aq xq + Bq yq
        Acl[iq, iq] = cq.A
        Acl[iq, ix] += cq.B @ yq_x[None, :]
        Acl[iq, il] += cq.B @ yq_l[None, :]
        Acl[inn, inn] = cn.A
        Acl[inn, ix] += cn.B @ yn_x[None, :]
        Acl[inn, il] += cn.B @ yn_l[None, :]
        return Acl

    def spectral_radius(self, gain: float = 1.0) -> float:
        """Largest closed-loop pole magnitude; < 1 means stable."""
        return float(np.max(np.abs(np.linalg.eigvals(self.closed_loop_matrix(gain)))))


def broken_loop(aircraft: Aircraft, sp: ShortPeriod, gear_down: bool, *, mach: float, alt_ft: float) -> BrokenLoop:
    """The exact sampled-data broken loop of ``aircraft`` with airframe ``sp``.

    ``mach`` and ``alt_ft`` are the flight condition whose control law is flown
    (:meth:`Aircraft.controller`: the gain schedule, if the aircraft has one); they are
    required so that no caller silently gets an unscheduled law.
    """
    ctl: Controller = aircraft.controller(gear_down, mach, alt_ft)
    plant = discretize_delayed(actuated_airframe(aircraft, sp), aircraft.dt, aircraft.delay_s)
    return BrokenLoop(plant, ctl.q.discrete(aircraft.dt), ctl.nz.discrete(aircraft.dt), aircraft.dt)

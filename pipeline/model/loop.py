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

import cmath
import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import tf2ss

from .aircraft import G0, Aircraft, Controller, NzQuadratic, ShortPeriod, TransferFunction
# the discretisation lives in its own module; its names are part of this one's interface
from .discrete import (DelayedZOH, StateSpace, discretize_delayed, real_polyval, split_delay,  # noqa: F401
                       zoh_integrals)

#: deg -> rad
D2R = math.pi / 180.0


# --------------------------------------------------------------------------- airframe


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
    Mq = -sp.nz_sum  # the Nz numerator's zeros sum to -M_q for a short-period model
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
    n1 = sp.K_nz * (sp.nz_sum - sp.a)  # nz_sum, nz_prod: z_h2 + z_h3, z_h2 z_h3 of a ShortPeriod
    n0 = sp.K_nz * (sp.nz_prod - sp.b)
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


def tf_lfilter(tf: TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    """``(b, a)`` of a discrete transfer function for :func:`scipy.signal.lfilter`: the numerator
    left-padded with zeros to the denominator's length (the same filter, its delay kept)."""
    num = np.asarray(tf.num, dtype=float)
    den = np.asarray(tf.den, dtype=float)
    if len(num) < len(den):
        num = np.concatenate([np.zeros(len(den) - len(num)), num])
    return num, den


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
    #: the control law's responses per frequency grid, shared by the loops of one :class:`LoopFactory`
    #: (the same law on the same grids, airframe after airframe); None: computed each time
    law_cache: dict | None = field(default=None, compare=False, repr=False)

    def law_freqresp(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(C_q, C_nz)`` at ``f`` (Hz)."""
        cache = self.law_cache
        if cache is None:
            return self.c_q.freqresp(f, self.dt), self.c_nz.freqresp(f, self.dt)
        key = (f.shape, f.tobytes())
        got = cache.get(key)
        if got is None:
            if len(cache) >= 16:  # a few grids per segment: keep the memory bounded all the same
                cache.clear()
            got = cache[key] = (self.c_q.freqresp(f, self.dt), self.c_nz.freqresp(f, self.dt))
        return got

    def plant_freqresp(self, f_hz) -> tuple[np.ndarray, np.ndarray]:
        """``(H_q, H_nz)`` at ``f_hz``: deg/s per deg and g per deg."""
        H = self.plant.freqresp(f_hz)
        return H[0, 0], H[1, 0]

    def freqresp(self, f_hz) -> np.ndarray:
        """Broken-loop response beta at ``f_hz`` (complex, dimensionless)."""
        f = np.asarray(f_hz, dtype=float)
        if f.size == 1 and self.plant._modal is not None:
            return np.full(f.shape, self._beta_at(float(f.reshape(-1)[0])), dtype=complex)
        Hq, Hnz = self.plant_freqresp(f)
        cq, cn = self.law_freqresp(f)
        return cq * Hq + cn * Hnz

    @functools.cached_property
    def _scalar_terms(self):
        lam, CV, W0, W1 = self.plant._modal
        p = self.plant
        lag = p.N + (1 if p.frac_s > 0 else 0)
        return ([complex(v) for v in lam], [complex(v) for v in CV[0]], [complex(v) for v in CV[1]],
                [complex(v) for v in W0[:, 0]], [complex(v) for v in W1[:, 0]], p.N, lag,
                float(p.D[0, 0]), float(p.D[1, 0]))

    def _beta_at(self, f_hz: float) -> complex:
        """beta at one frequency in Python's complex arithmetic, the modal form of
        :meth:`DelayedZOH.freqresp`: the margins' root finders ask one frequency at a time, where
        numpy's per-call overhead is ten times the arithmetic."""
        lam, cq, cn, w0, w1, N, lag, dq, dn = self._scalar_terms
        z = cmath.exp(2j * math.pi * f_hz * self.dt)
        zi = 1.0 / z
        hq = hn = 0j
        for li, a, b, g0, g1 in zip(lam, cq, cn, w0, w1):
            r = (g0 + g1 * zi) / (z - li)
            hq += a * r
            hn += b * r
        shift, held = zi ** N, zi ** lag
        hq, hn = hq * shift + dq * held, hn * shift + dn * held

        def tf(c: TransferFunction) -> complex:
            num = den = 0j
            for v in c.num:
                num = num * z + v
            for v in c.den:
                den = den * z + v
            return num / den
        return tf(self.c_q) * hq + tf(self.c_nz) * hn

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
    return LoopFactory(aircraft, gear_down, mach=mach, alt_ft=alt_ft)(sp)


class LoopFactory:
    """The broken loops of many airframes at one flight condition: ``factory(sp) -> BrokenLoop``.

    The control law at the condition (its gain schedule interpolated, Tustin-mapped at the FCS
    rate) and the actuator's realisation are computed once, not per airframe: the fits' margins,
    intervals and bound models build dozens of loops per segment.
    """

    def __init__(self, aircraft: Aircraft, gear_down: bool, *, mach: float, alt_ft: float,
                 nz_form: str = "zeros"):
        ctl: Controller = aircraft.controller(gear_down, mach, alt_ft)
        self.aircraft = aircraft
        #: what a parameter vector is: "zeros" a ShortPeriod's, "coefficients" an NzQuadratic's
        self.nz_form = nz_form
        self.c_q, self.c_nz = ctl.q.discrete(aircraft.dt), ctl.nz.discrete(aircraft.dt)
        self.actuator = tf_ss(aircraft.actuator)
        self._law: dict = {}

    def __call__(self, sp) -> BrokenLoop:
        """The loop of ``sp`` (a :class:`ShortPeriod`, an :class:`NzQuadratic` or a parameter vector)."""
        if not isinstance(sp, (ShortPeriod, NzQuadratic)):
            sp = (NzQuadratic if self.nz_form == "coefficients" else ShortPeriod).from_vector(sp)
        ac = self.aircraft
        af, _ = airframe_ss(sp, ac.nz_offset_m)
        plant = discretize_delayed(series(self.actuator, af), ac.dt, ac.delay_s)
        return BrokenLoop(plant, self.c_q, self.c_nz, ac.dt, law_cache=self._law)

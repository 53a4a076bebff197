"""Method IV's model: the predicted closed-loop Q and NZ spectra from P1 for parameters X.

P1 is the stick through the stick filter, computed in the flight computer: free of sensor noise and
uncorrelated with the turbulence.  For parameters X the exact sampled-data plant ``H_q(X), H_nz(X)``
(actuator, hold, delay: :class:`pipeline.model.modal.ModalPlant`) and the known control law at the
condition give ``beta = C_q H_q + C_nz H_nz`` and the predicted outputs

    Q(X) = H_q / (1 + beta) P1,        NZ(X) = H_nz / (1 + beta) P1.

Method IV fits them (:mod:`pipeline.estimate.methods.method_iv`); the test planner's information bound
differentiates them (:mod:`pipeline.plan.bound`).
"""
from __future__ import annotations

import numpy as np

from ...model.aircraft import Aircraft
from ...model.modal import ModalPlant


class ClosedLoop:
    """Predicted Q and NZ spectra from P1 for parameters X (the exact plant and the known law).

    Parameters
    ----------
    aircraft
        The aircraft (its actuator, delay, FCS rate, control law).
    sp
        Anything with ``f_hz`` (the bins, Hz) and ``P1`` (P1's spectrum at them, deg·s), e.g. a segment's
        :class:`~pipeline.estimate.methods.paper.Spectra`.
    gear_down, mach, alt_ft
        The configuration and condition whose control law is flown.
    nz_form
        What a parameter vector is: ``"zeros"`` (a ShortPeriod's) or ``"coefficients"`` (an NzQuadratic's).
    """

    def __init__(self, aircraft: Aircraft, sp, gear_down: bool, mach: float, alt_ft: float, nz_form: str = "zeros"):

        ctl = aircraft.controller(gear_down, mach, alt_ft)
        self.f = sp.f_hz
        self.cq = ctl.q.discrete(aircraft.dt).freqresp(self.f, aircraft.dt)
        self.cn = ctl.nz.discrete(aircraft.dt).freqresp(self.f, aircraft.dt)
        self.plant = ModalPlant(aircraft, nz_form=nz_form)  # the exact P2 -> (q, Nz) response of X, as III's
        self.P1 = sp.P1

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted (Q, NZ) for ``x`` or a stack ``(k, 7)`` of vectors (then ``(k, n_f)`` each)."""
        hq, hn = self.plant(x, self.f)
        s = self.P1 / (1.0 + self.cq * hq + self.cn * hn)
        return hq * s, hn * s


__all__ = ["ClosedLoop"]

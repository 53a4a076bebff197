"""Aircraft definition: the objects every numerical stage reads the aircraft through.

Everything downstream (the exact sampled-data loop, the simulator, Method III)
reads the aircraft through these objects, never through the TOML, which
:func:`pipeline.io.aircraft_file.load_aircraft` reads and validates
(the contract: DESIGN.md §5, ``docs/aircraft.md``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar
from pathlib import Path

import numpy as np

#: Names of the short-period parameters, in the order of the paper's X vector
#: (eqs. 2-3).  The TOML model tables use exactly these keys.
PARAM_NAMES: tuple[str, ...] = ("K_q", "z_th2", "a", "b", "K_nz", "z_h2", "z_h3")

#: Standard gravity, m/s^2 (DESIGN.md §3).
G0 = 9.80665




@dataclass(frozen=True)
class TransferFunction:
    """A SISO transfer function given by polynomial coefficients.

    Attributes
    ----------
    num, den : tuple of float
        Coefficients in descending powers of ``s`` (``domain="s"``) or of ``z``
        (``domain="z"``).
    domain : {"s", "z"}
        Continuous (``s``) or discrete at the FCS frame time (``z``).
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    domain: str = "s"

    def discrete(self, dt: float) -> "TransferFunction":
        """The form the flight computer runs at frame time ``dt`` (s).

        A ``z`` function is returned as is.  An ``s`` function is mapped with the
        Tustin (bilinear) transform: a continuous controller or stick filter
        given in ``s`` is, in the aircraft, code running at the FCS rate, and the
        simulator and the exact loop must see the same code.
        """
        if self.domain == "z":
            return self
        # s = (2/dt)(z-1)/(z+1); multiply through by (z+1)^n, n = deg(den), so that no
        # spurious pole-zero pair appears (scipy's cont2discrete adds one at z = 1 for a
        # static gain)
        n = len(self.den) - 1
        k = 2.0 / dt

        def sub(c):
            c = np.asarray(c, dtype=float)
            m = len(c) - 1
            out = np.zeros(n + 1)
            for i, ci in enumerate(c):  # ci * s^(m-i)
                p = m - i
                term = ci * k**p * np.polymul(np.poly1d([1.0, -1.0]) ** p, np.poly1d([1.0, 1.0]) ** (n - p))
                term = np.atleast_1d(np.asarray(term, dtype=float))
                out[n + 1 - len(term):] += term
            return out

        numd, dend = sub(self.num), sub(self.den)
        numd, dend = numd / dend[0], dend / dend[0]
        return TransferFunction(tuple(float(c) for c in numd), tuple(float(c) for c in dend), "z")

    def freqresp(self, f_hz, dt: float | None = None) -> np.ndarray:
        """Complex response at frequencies ``f_hz`` (Hz).

        ``z`` functions are evaluated exactly at ``z = exp(j w dt)``; ``s``
        functions at ``s = j w``.
        """
        w = 2 * np.pi * np.asarray(f_hz, dtype=float)
        if self.domain == "z":
            if dt is None:
                raise ValueError("a z-domain transfer function needs dt")
            x = np.exp(1j * w * dt)
        else:
            x = 1j * w
        return np.polyval(self.num, x) / np.polyval(self.den, x)

    def dc_gain(self) -> float:
        x = 1.0 if self.domain == "z" else 0.0
        return float(np.polyval(self.num, x) / np.polyval(self.den, x))


class _ParamVector:
    """The vector and dict forms of a frozen dataclass of floats, in the order of its ``_names``."""

    _names: tuple[str, ...] = ()

    def as_vector(self) -> np.ndarray:
        return np.array([getattr(self, n) for n in self._names], dtype=float)

    @classmethod
    def from_vector(cls, x):
        return cls(*(float(v) for v in x))

    def as_dict(self) -> dict[str, float]:
        return {n: float(getattr(self, n)) for n in self._names}


@dataclass(frozen=True)
class ShortPeriod(_ParamVector):
    """Short-period transfer-function parameters (DESIGN.md §3, eqs. 2-4).

    ``P_q(s) = K_q (s + z_th2) / (s^2 + a s + b)`` (deg/s per deg of elevon) and
    ``P_nzcg(s) = K_nz (s + z_h2)(s + z_h3) / (s^2 + a s + b)`` (g per deg).
    ``b < 0`` is an unstable airframe.
    """

    K_q: float  #: pitch-rate gain, (deg/s)/deg
    z_th2: float  #: pitch-rate numerator zero, 1/s
    a: float  #: 2 zeta w_n, 1/s
    b: float  #: w_n^2, 1/s^2 (negative: unstable)
    K_nz: float  #: normal-acceleration gain at the CG, g/deg
    z_h2: float  #: first Nz numerator zero, 1/s
    z_h3: float  #: second Nz numerator zero, 1/s
    _names: ClassVar[tuple[str, ...]] = PARAM_NAMES

    @property
    def nz_sum(self) -> float:
        """``z_h2 + z_h3``: the Nz numerator is ``K_nz (s^2 + nz_sum s + nz_prod)``, 1/s."""
        return self.z_h2 + self.z_h3

    @property
    def nz_prod(self) -> float:
        """``z_h2 z_h3``, 1/s^2."""
        return self.z_h2 * self.z_h3

    @property
    def unstable_root(self) -> float:
        """Largest real part of the short-period roots, 1/s."""
        return float(np.max(np.roots([1.0, self.a, self.b]).real))

    @property
    def time_to_double_s(self) -> float:
        """Time to double amplitude of the divergent mode, s (inf if stable)."""
        p = self.unstable_root
        return math.log(2.0) / p if p > 0 else math.inf


#: The parameters of :class:`NzQuadratic`, in its vector order.
NZQ_NAMES: tuple[str, ...] = ("K_q", "z_th2", "a", "b", "K_nz", "nz_sum", "nz_prod")


@dataclass(frozen=True)
class NzQuadratic(_ParamVector):
    """The short-period airframe with a general second-order Nz numerator (beyond the paper).

    ``P_q`` as :class:`ShortPeriod`; ``P_nzcg(s) = K_nz (s^2 + nz_sum s + nz_prod) / (s^2 + a s + b)``,
    whose zeros may be a complex pair (``nz_sum^2 < 4 nz_prod``), which eq. (4)'s
    ``(s + z_h2)(s + z_h3)`` with real zeros cannot hold (an airframe whose Nz/elevon zeros are
    complex, as JSBSim's F-16's are).  It has the same (alpha, q) realisation
    (:func:`pipeline.model.loop.physical_derivatives` needs only the sum and the product).
    """

    K_q: float  #: pitch-rate gain, (deg/s)/deg
    z_th2: float  #: pitch-rate numerator zero, 1/s
    a: float  #: 2 zeta w_n, 1/s
    b: float  #: w_n^2, 1/s^2 (negative: unstable)
    K_nz: float  #: normal-acceleration gain at the CG, g/deg
    nz_sum: float  #: Nz numerator's s coefficient (the zeros' sum, negated roots), 1/s
    nz_prod: float  #: Nz numerator's constant coefficient (the zeros' product), 1/s^2
    _names: ClassVar[tuple[str, ...]] = NZQ_NAMES

    @classmethod
    def of(cls, sp: ShortPeriod) -> "NzQuadratic":
        """The same airframe as ``sp``, in these parameters."""
        return cls(sp.K_q, sp.z_th2, sp.a, sp.b, sp.K_nz, sp.nz_sum, sp.nz_prod)

    @property
    def complex_zeros(self) -> bool:
        """True when the Nz numerator's zeros are a complex pair."""
        return self.nz_sum ** 2 < 4.0 * self.nz_prod

    @property
    def nz_zeros(self) -> tuple[complex, complex]:
        """The Nz numerator's roots (the zeros ``s`` of ``s^2 + nz_sum s + nz_prod``), 1/s."""
        r = np.roots([1.0, self.nz_sum, self.nz_prod])
        return complex(r[0]), complex(r[1])


@dataclass(frozen=True)
class ModelTable:
    """Short-period look-up table over Mach x altitude (bilinear)."""

    mach: np.ndarray
    alt_ft: np.ndarray
    values: dict[str, np.ndarray]  #: name -> array (len(mach), len(alt_ft))
    #: the general form's tables on the same grid (:data:`NZQ_NAMES` -> array), or None: the file has none
    general: dict[str, np.ndarray] | None = None

    def at(self, mach: float, alt_ft: float) -> ShortPeriod:
        """Bilinear interpolation at (``mach``, ``alt_ft``), clamped to the table edge."""
        return ShortPeriod(**grid_interpolate(self.mach, self.alt_ft, self.values, PARAM_NAMES, mach, alt_ft))

    def general_at(self, mach: float, alt_ft: float) -> NzQuadratic | None:
        """The general form's parameters at (``mach``, ``alt_ft``) as :meth:`at`; None without its tables."""
        if self.general is None:
            return None
        return NzQuadratic(**grid_interpolate(self.mach, self.alt_ft, self.general, NZQ_NAMES, mach, alt_ft))


def grid_interpolate(mach_grid: np.ndarray, alt_grid: np.ndarray, values: dict[str, np.ndarray], names,
                     mach: float, alt_ft: float) -> dict[str, float]:
    """Bilinear interpolation of the tables ``values[n]`` (rows: Mach, columns: altitude) at a condition.

    The one rule of every Mach x altitude table of the aircraft (the short-period
    tables and the gain schedule): the point is clamped to the table edge (no
    extrapolation), then interpolated bilinearly between the four nodes around it.
    """
    from scipy.interpolate import RegularGridInterpolator

    pt = np.array([[np.clip(mach, mach_grid[0], mach_grid[-1]), np.clip(alt_ft, alt_grid[0], alt_grid[-1])]])
    out = {}
    for n in names:
        f = RegularGridInterpolator((mach_grid, alt_grid), values[n], method="linear")
        out[n] = float(f(pt)[0])
    return out


#: The feedback paths a gain schedule may scale, in the order of :class:`Controller`'s fields.
SCHEDULE_PATHS: tuple[str, ...] = ("q", "nz")


@dataclass(frozen=True)
class GainSchedule:
    """Gain schedule of one configuration: multiplicative factors on the q and Nz feedback paths.

    ``values["q"]`` and ``values["nz"]`` are dimensionless gain factors over the
    Mach x altitude grid (rows: Mach, columns: altitude), interpolated exactly like
    the short-period tables (:func:`grid_interpolate`: bilinear, clamped to the
    edge).  At a flight condition the controller flown is ``f_q(M, h) C_q`` and
    ``f_nz(M, h) C_nz``: the dynamic filters are those of ``[controller]``, only
    their gains are scheduled.
    """

    mach: np.ndarray
    alt_ft: np.ndarray
    values: dict[str, np.ndarray]  #: "q" / "nz" -> array (len(mach), len(alt_ft))

    def at(self, mach: float, alt_ft: float) -> tuple[float, float]:
        """``(f_q, f_nz)`` at (``mach``, ``alt_ft``)."""
        f = grid_interpolate(self.mach, self.alt_ft, self.values, SCHEDULE_PATHS, mach, alt_ft)
        return f["q"], f["nz"]


def dynamic_pressure_kpa(mach: float, alt_ft: float) -> float:
    """Dynamic pressure 0.5 rho V^2 in the ISA at (``mach``, pressure altitude ``alt_ft``), kPa."""
    from .atmosphere import isa  # the one ISA of the product

    rho, a = isa(alt_ft)
    return 0.5 * rho * (mach * a) ** 2 / 1000.0


@dataclass(frozen=True)
class Envelope:
    """Declared flight envelope of one configuration: a Mach x altitude box, optionally cut by q-bar limits."""

    mach: tuple[float, float]  #: (min, max) Mach
    alt_ft: tuple[float, float]  #: (min, max) pressure altitude, ft
    qbar_kpa: tuple[float, float] | None = None  #: (min, max) ISA dynamic pressure, kPa; None: no limit

    def contains(self, mach: float, alt_ft: float) -> bool:
        """Whether (``mach``, ``alt_ft``) is inside the envelope (its boundary included)."""
        if not (self.mach[0] <= mach <= self.mach[1] and self.alt_ft[0] <= alt_ft <= self.alt_ft[1]):
            return False
        if self.qbar_kpa is None:
            return True
        return self.qbar_kpa[0] <= dynamic_pressure_kpa(mach, alt_ft) <= self.qbar_kpa[1]

    def grid(self, n_mach: int, n_alt: int) -> list[tuple[float, float]]:
        """The points of an ``n_mach`` x ``n_alt`` grid over the box that are inside the envelope."""
        return [(float(m), float(h)) for m in np.linspace(*self.mach, n_mach)
                for h in np.linspace(*self.alt_ft, n_alt) if self.contains(float(m), float(h))]



@dataclass(frozen=True)
class Controller:
    """Feedback paths of one undercarriage configuration (negative feedback, DESIGN.md §2)."""

    q: TransferFunction  #: deg of P2 per deg/s of pitch rate
    nz: TransferFunction  #: deg of P2 per g of normal acceleration

    def scaled(self, f_q: float, f_nz: float) -> "Controller":
        """The same paths with their gains multiplied by ``f_q`` and ``f_nz`` (numerators scaled)."""
        return Controller(TransferFunction(tuple(f_q * c for c in self.q.num), self.q.den, self.q.domain),
                          TransferFunction(tuple(f_nz * c for c in self.nz.num), self.nz.den, self.nz.domain))


@dataclass(frozen=True)
class Bounds:
    """Method III bound rules (DESIGN.md §3); the paper's by default."""

    lower_factor: float = 0.8  #: lower bound = lower_factor * x0 (sign-aware) for the first six parameters
    upper_factor: float = 1.2  #: upper bound = upper_factor * x0 (sign-aware)
    b_scale: float = 1.0 / 3.0  #: b bounds are b_scale * b0 + b_lower_offset ... b_scale * b0 + b_upper_offset
    b_lower_offset: float = -3.0  #: paper: b0/3 - 3
    b_upper_offset: float = 17.0  #: paper: b0/3 + 17

    def around(self, x0: ShortPeriod) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bound vectors (XLB, XUB) about the table value ``x0``."""
        v = x0.as_vector()
        lo = np.empty(7)
        hi = np.empty(7)
        for i, n in enumerate(PARAM_NAMES):
            if n == "b":
                lo[i] = self.b_scale * v[i] + self.b_lower_offset
                hi[i] = self.b_scale * v[i] + self.b_upper_offset
            else:
                p, m = self.upper_factor * v[i], self.lower_factor * v[i]
                lo[i], hi[i] = min(p, m), max(p, m)
        return lo, hi

    def around_general(self, x0: NzQuadratic) -> tuple[np.ndarray, np.ndarray]:
        """The same rules about a general-form table value: ``b`` by the b rule, the other six by the factors."""
        return self.around(ShortPeriod.from_vector(x0.as_vector()))  # the rules go by position: b is 4th in both


@dataclass(frozen=True)
class Aircraft:
    """A validated aircraft definition (DESIGN.md §5)."""

    name: str
    path: Path
    sample_rate_hz: float  #: flight-control computer rate, Hz
    delay_s: float  #: computation delay between P2 and the actuator, s
    nz_offset_m: float  #: accelerometer distance ahead of the CG (x_s), m
    actuator: TransferFunction  #: elevon actuator, deg/deg, continuous
    controllers: dict[str, Controller]  #: "gear_up" / "gear_down"
    stick_filter: TransferFunction  #: stick -> P1 (deg per stick unit)
    models: dict[str, ModelTable]  #: "gear_up" / "gear_down"
    bounds: Bounds = field(default_factory=Bounds)
    channel_map: dict[str, str] = field(default_factory=dict)  #: raw log name -> contract name
    raw: dict = field(default_factory=dict, repr=False)  #: the TOML as read
    schedules: dict[str, GainSchedule] = field(default_factory=dict)  #: per configuration; absent: fixed law
    envelopes: dict[str, Envelope] = field(default_factory=dict)  #: declared flight envelope per configuration
    dnz_max_g: float | None = None  #: largest Nz increment from trim a planned test input may reach, g (None: not set)

    @property
    def dt(self) -> float:
        """FCS frame time, s."""
        return 1.0 / self.sample_rate_hz

    def config(self, gear_down: bool) -> str:
        return "gear_down" if gear_down else "gear_up"

    def controller(self, gear_down: bool, mach: float, alt_ft: float) -> Controller:
        """The control law flown at (``mach``, ``alt_ft``) in configuration ``gear_down``.

        Without a gain schedule for the configuration this is ``controllers[config]``
        itself, whatever the condition; with one, its paths scaled by the schedule's
        factors at the condition (:meth:`GainSchedule.at`).
        """
        cfg = self.config(gear_down)
        sched = self.schedules.get(cfg)
        if sched is None:
            return self.controllers[cfg]
        return self.controllers[cfg].scaled(*sched.at(mach, alt_ft))

    def envelope(self, gear_down: bool) -> Envelope | None:
        """The declared flight envelope of the configuration (None when the file declares none)."""
        return self.envelopes.get(self.config(gear_down))

    def model_at(self, mach: float, alt_ft: float, gear_down: bool) -> ShortPeriod:
        """Design-table short-period parameters at a flight condition."""
        return self.models[self.config(gear_down)].at(mach, alt_ft)

    def general_model_at(self, mach: float, alt_ft: float, gear_down: bool) -> NzQuadratic | None:
        """The design table of the general Nz form at a flight condition (None when the file has none)."""
        return self.models[self.config(gear_down)].general_at(mach, alt_ft)

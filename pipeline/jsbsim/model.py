"""A JSBSim aircraft as this project's airframe: a working copy with the pitch law bypassed, trim, linearisation.

JSBSim (PyPI ``jsbsim``) flies the nonlinear six-degree-of-freedom model; the digital pitch law
of the aircraft TOML is run in Python (:mod:`pipeline.jsbsim.fly`).  For that the model's own
pitch control is taken out of the loop in a **working copy** of the model directory (the
user's files are never written):

* the FCS channel named ``Pitch`` is rewritten up to the first component after the elevator's
  ``aerosurface_scale``: what is left is ``fcs/elevator-cmd-norm + fcs/pitch-trim-cmd-norm``
  times one slope (the larger side of the elevator's travel, rad per unit: :func:`bypass_pitch`),
  clipped to that travel, into ``fcs/elevator-pos-rad`` — no feedback, no filter, no rate
  limit — so that the elevator is exactly what the Python actuator commands
  (``fcs/elevator-cmd-norm``) and JSBSim's trim can still use the pitch trim.  The components
  after it (e.g. the F-16's differential tail mixers) are kept;
* a relaxed-stability CG shift: the empty-weight CG (``<location name="CG">``, inches, the
  structural frame's x positive aft) moved ``cg_shift_in`` aft.

Sign: the project's elevon is positive trailing edge **up** (positive elevon, positive pitch
rate: ``K_q > 0``); JSBSim's elevator is positive trailing edge down.  ``ELEVON_SIGN`` maps one
onto the other.  Units here: angles deg, rates deg/s, Nz g (DESIGN.md §5).
"""
from __future__ import annotations

import math
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MarginsError

#: the JSBSim model flown by default (shipped with the jsbsim package)
DEFAULT_MODEL = "f16"
#: project elevon (deg, trailing edge up) = ELEVON_SIGN * JSBSim elevator (deg, trailing edge down)
ELEVON_SIGN = -1.0
#: the JSBSim integration rate, Hz: a multiple of the usual FCS rates (80, 60, 40 Hz) and fine enough for
#: a 10-20 Hz actuator
SIM_RATE_HZ = 960.0
G_FTPS2 = 32.174


class JSBSimError(MarginsError):
    """A JSBSim model that cannot be used (not found, no pitch channel to bypass, no trim)."""


def jsbsim_root() -> Path:
    """The data directory of the installed jsbsim package (its aircraft, engines, systems)."""
    try:
        import jsbsim
    except ImportError:
        raise JSBSimError("the jsbsim package is not installed (pip install jsbsim)") from None
    return Path(jsbsim.get_default_root_dir())


def _model_dir(model: str | Path, root: Path | None) -> tuple[Path, str]:
    """``(the model's directory, its name)`` of a model name in ``root/aircraft`` or a directory."""
    p = Path(model)
    if p.is_dir():
        return p, p.name
    base = Path(root) if root else jsbsim_root()
    d = base / "aircraft" / str(model)
    if not (d / f"{model}.xml").is_file():
        raise JSBSimError(f"JSBSim model {model!r}: no {d / (str(model) + '.xml')}")
    return d, str(model)


_PITCH = re.compile(r'<channel\s+name="Pitch"\s*>')
_SCALE = re.compile(r'<aerosurface_scale\s+name="[^"]*"\s*>(?:(?!</aerosurface_scale\s*>).)*?<output>\s*fcs/elevator-pos-rad\s*'
                    r'</output>\s*</aerosurface_scale\s*>', re.S)
_NUM = r"\s*([-+\d.eE]+)\s*"
_RANGE = re.compile(rf"<range>\s*<min>{_NUM}</min>\s*<max>{_NUM}</max>\s*</range>", re.S)
_GAIN = re.compile(rf"<gain>{_NUM}</gain>", re.S)
_CG = re.compile(r'(<location\s+name="CG"\s+unit="IN"\s*>\s*<x>)\s*([-+\d.eE]+)\s*(</x>)', re.S)


def elevator_travel_rad(scale_xml: str) -> tuple[float, float]:
    """The elevator's travel ``(min, max)`` in rad from its ``aerosurface_scale`` element (JSBSim's rule).

    The output is ``gain x`` the input mapped from its ``<domain>`` onto the ``<range>``: the range is in
    whatever unit the model wrote it (degrees, with ``<gain>0.01745</gain>``, in the F-15 and the
    Cessna 172), the gain makes it rad.  Without a range JSBSim's default is ±0.436 rad (25°)."""
    r = _RANGE.search(scale_xml)
    lo, hi = (float(r.group(1)), float(r.group(2))) if r else (-0.436, 0.436)
    g = _GAIN.search(scale_xml)
    k = float(g.group(1)) if g else 1.0
    return min(k * lo, k * hi), max(k * lo, k * hi)


def bypass_pitch(xml: str, *, cg_shift_in: float = 0.0, name: str = "model") -> tuple[str, float]:
    """The model's XML with its pitch law bypassed and its CG moved (module docstring); and the
    elevator's slope, rad per unit of ``fcs/elevator-cmd-norm``.

    The command is mapped onto the elevator by one slope, the larger side of its travel (rad per unit),
    clipped to the travel.  JSBSim's own zero-centred ``aerosurface_scale`` maps the two sides of an
    asymmetric travel (the F-15's −26…+15°) with two slopes: a linearisation about a trim on one side
    and a manoeuvre across zero then see different control powers, and a half-span slope made the
    fitted table's control power 0.73x the flown airframe's (issue 23)."""
    m = _PITCH.search(xml)
    if not m:
        raise JSBSimError(f"{name}: no FCS channel named 'Pitch': cannot bypass the model's pitch control")
    end = xml.index("</channel>", m.end())
    s = _SCALE.search(xml, m.end(), end)
    if not s:
        raise JSBSimError(f"{name}: its Pitch channel has no aerosurface_scale writing fcs/elevator-pos-rad")
    lo, hi = elevator_travel_rad(s.group(0))
    if not hi > lo:
        raise JSBSimError(f"{name}: the elevator's travel {lo!r} to {hi!r} rad is empty")
    slope = max(abs(lo), abs(hi))
    new = (f'{m.group(0)}\n'
           '   <!-- margins: the pitch law runs in Python; this channel only maps the command onto the elevator,\n'
           '        one slope (rad per unit command) clipped to the travel -->\n'
           '   <summer name="fcs/margins-elevator-cmd">\n'
           '     <input>fcs/elevator-cmd-norm</input>\n     <input>fcs/pitch-trim-cmd-norm</input>\n'
           '   </summer>\n'
           '   <pure_gain name="fcs/margins-elevator-position">\n'
           '     <input>fcs/margins-elevator-cmd</input>\n'
           f'     <gain>{slope!r}</gain>\n'
           f'     <clipto><min>{lo!r}</min><max>{hi!r}</max></clipto>\n'
           '     <output>fcs/elevator-pos-rad</output>\n   </pure_gain>\n')
    xml = xml[:m.start()] + new + xml[s.end():]
    if cg_shift_in:
        c = _CG.search(xml)
        if not c:
            raise JSBSimError(f"{name}: no <location name=\"CG\" unit=\"IN\"> to move")
        xml = xml[:c.start()] + f"{c.group(1)} {float(c.group(2)) + cg_shift_in!r} {c.group(3)}" + xml[c.end():]
    return xml, slope


def working_copy(model: str | Path, dest: Path, *, root: Path | None = None, cg_shift_in: float = 0.0) -> tuple[Path, str, float]:
    """Copy ``model`` (a name under ``root/aircraft``, or a model directory) with its engines and systems
    into ``dest`` (a JSBSim root), bypass its pitch law and move its CG; ``(root, model name, elevator
    slope in rad per unit command)``."""
    src, name = _model_dir(model, root)
    base = Path(root) if root else (src.parent.parent if (src.parent.parent / "engine").is_dir() else jsbsim_root())
    dest = Path(dest)
    shutil.copytree(src, dest / "aircraft" / name, dirs_exist_ok=True)
    for d in ("engine", "systems"):
        if (base / d).is_dir():
            shutil.copytree(base / d, dest / d, dirs_exist_ok=True)
    path = dest / "aircraft" / name / f"{name}.xml"
    xml, half = bypass_pitch(path.read_text(encoding="utf-8"), cg_shift_in=cg_shift_in, name=f"{name}.xml")
    path.write_text(xml, encoding="utf-8")
    return dest, name, half


@dataclass(frozen=True)
class Longitudinal:
    """The linearised longitudinal airframe at a trim point: states (V ft/s, alpha deg, theta deg,
    q deg/s), input the project's elevon (deg), outputs (q deg/s, Nz at the CG g)."""

    A: np.ndarray  #: (4, 4)
    B: np.ndarray  #: (4, 1)
    C: np.ndarray  #: (2, 4)
    D: np.ndarray  #: (2, 1)
    mach: float
    alt_ft: float
    gear_down: bool
    alpha_deg: float  #: trim angle of attack
    elevon_deg: float  #: trim elevon (project sign)
    vt_fps: float  #: true airspeed

    def short_period_poles(self) -> np.ndarray:
        """Eigenvalues of the (alpha, q) block, 1/s."""
        return np.linalg.eigvals(self.A[np.ix_([1, 3], [1, 3])])

    def freqresp(self, w_rad_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q/elevon, Nz/elevon)`` at ``s = j w``."""
        out = []
        for s in 1j * np.asarray(w_rad_s, dtype=float):
            x = np.linalg.solve(s * np.eye(4) - self.A, self.B[:, 0])
            out.append(self.C @ x + self.D[:, 0])
        H = np.array(out)
        return H[:, 0], H[:, 1]


class JSBSimAirframe:
    """One JSBSim model (a working copy: :func:`working_copy`) to trim, linearise and fly."""

    def __init__(self, root: Path, name: str, elevator_rad_per_norm: float, *, rate_hz: float = SIM_RATE_HZ):
        import jsbsim

        jsbsim.FGJSBBase().debug_lvl = 0  # no banner on standard output (the CLI's output is the user's)
        self.root, self.name, self.slope = Path(root), name, float(elevator_rad_per_norm)
        self.fdm = jsbsim.FGFDMExec(str(self.root))
        self.fdm.set_debug_level(0)
        if not self.fdm.load_model(name):
            raise JSBSimError(f"JSBSim could not load the model {name!r} from {self.root}")
        self.fdm.set_dt(1.0 / rate_hz)
        self.rate_hz = rate_hz
        #: project elevon deg per unit of fcs/elevator-cmd-norm
        self.deg_per_norm = ELEVON_SIGN * math.degrees(self.slope)

    def trim(self, mach: float, alt_ft: float, gear_down: bool) -> None:
        """Trim straight and level at ``mach`` and ``alt_ft`` (engine running, gear as given)."""
        f = self.fdm
        f["atmosphere/turb-type"] = 0  # still air: a trim (and a linearisation) in turbulence does not converge
        f["ic/h-sl-ft"], f["ic/mach"], f["ic/gamma-deg"], f["ic/psi-true-deg"] = alt_ft, mach, 0.0, 0.0
        f["ic/phi-deg"] = 0.0
        f["gear/gear-cmd-norm"] = 1.0 if gear_down else 0.0
        f["fcs/elevator-cmd-norm"] = 0.0
        if not f.run_ic():
            raise JSBSimError(f"{self.name}: initial conditions failed at Mach {mach:g}, {alt_ft:g} ft")
        f["propulsion/set-running"] = -1
        try:
            f["simulation/do_simple_trim"] = 1
        except Exception as exc:  # jsbsim raises its own TrimFailureError
            raise JSBSimError(f"{self.name}: no trim at Mach {mach:g}, {alt_ft:g} ft "
                              f"(gear {'down' if gear_down else 'up'}): {exc}") from None

    def elevon_deg(self) -> float:
        """The elevon now (project sign, deg)."""
        return ELEVON_SIGN * math.degrees(self.fdm["fcs/elevator-pos-rad"])

    def linearise(self, mach: float, alt_ft: float, gear_down: bool) -> Longitudinal:
        """Trim at the condition and linearise (JSBSim's FGLinearization) to :class:`Longitudinal`."""
        import jsbsim

        self.trim(mach, alt_ft, gear_down)
        f = self.fdm
        lin = jsbsim.FGLinearization(f)
        f.set_dt(1.0 / self.rate_hz)  # FGLinearization leaves the integration suspended (dt = 0)
        xn, un = list(lin.x_names), list(lin.u_names)
        idx = [xn.index(n) for n in ("Vt", "Alpha", "Theta", "Q")]
        A = np.array(lin.system_matrix)[np.ix_(idx, idx)]
        B = np.array(lin.input_matrix)[idx, un.index("DeCmd")][:, None]
        # to deg, deg/s (V stays ft/s), and per deg of the project's elevon
        T = np.diag([1.0, math.degrees(1), math.degrees(1), math.degrees(1)])
        A = T @ A @ np.linalg.inv(T)
        B = T @ B / self.deg_per_norm
        vt = float(f["velocities/vt-fps"])
        # Nz at the CG (g, up positive) = V/g * (q - alpha') in rad: flight-path rate, wings level
        k = vt / G_FTPS2 * math.radians(1)
        C = np.vstack([[0.0, 0.0, 0.0, 1.0], k * (np.array([0.0, 0.0, 0.0, 1.0]) - A[1])])
        D = np.array([[0.0], [-k * B[1, 0]]])
        return Longitudinal(A, B, C, D, mach, alt_ft, gear_down, float(f["aero/alpha-deg"]), self.elevon_deg(), vt)


@dataclass(frozen=True)
class ControlPower:
    """The linearisation's control power against a finite difference of JSBSim's own pitch acceleration."""

    mach: float
    alt_ft: float
    gear_down: bool
    linearised: float  #: dq'/d(elevon) of :meth:`JSBSimAirframe.linearise`, (deg/s²)/deg
    finite_difference: float  #: the same from JSBSim's ``accelerations/qdot-rad_sec2`` about trim, (deg/s²)/deg

    @property
    def ratio(self) -> float:
        """``linearised / finite_difference``."""
        return self.linearised / self.finite_difference


def control_power(af: "JSBSimAirframe", mach: float, alt_ft: float, gear_down: bool, *,
                  step_norm: float = 0.002) -> ControlPower:
    """Check :meth:`JSBSimAirframe.linearise`'s control power independently (issue 23).

    The pitch acceleration JSBSim computes one 0.1 ms step after the elevator command is moved by
    ``± step_norm`` from trim, over the elevator's own change (``fcs/elevator-pos-rad``): a central
    difference that knows nothing of the command's scaling, which is where a wrong slope hides.  It leaves
    out what the elevator does through the angle-of-attack rate (``CLadot``, ``Cmadot`` terms: their
    ``alphadot`` is the previous step's), which the linearisation includes: the two agree to about 5 %
    on the F-15, to 1 % on the F-16, A-4 and T-37."""
    q, e = [], []
    for sign in (1.0, -1.0):
        af.trim(mach, alt_ft, gear_down)
        f = af.fdm
        f.set_dt(1e-4)
        f["fcs/elevator-cmd-norm"] = f["fcs/elevator-cmd-norm"] + sign * step_norm
        f.run()
        q.append(f["accelerations/qdot-rad_sec2"])
        e.append(f["fcs/elevator-pos-rad"])
        f.set_dt(1.0 / af.rate_hz)
    fd = ELEVON_SIGN * (q[0] - q[1]) / (e[0] - e[1])  # rad/s² per rad = (deg/s²) per deg
    lon = af.linearise(mach, alt_ft, gear_down)
    return ControlPower(mach, alt_ft, gear_down, float(lon.B[3, 0]), float(fd))


__all__ = ["ControlPower", "control_power", "DEFAULT_MODEL", "ELEVON_SIGN", "SIM_RATE_HZ", "JSBSimError", "JSBSimAirframe", "Longitudinal",
           "bypass_pitch", "elevator_travel_rad", "working_copy", "jsbsim_root"]

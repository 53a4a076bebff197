"""``margins aircraft from-jsbsim``: an aircraft file (DESIGN.md §5, docs/aircraft.md) built from a JSBSim model.

The model is trimmed and linearised over a Mach x altitude grid in each configuration
(:mod:`pipeline.jsbsim.model`), the paper's seven parameters fitted at each point
(:mod:`pipeline.jsbsim.fit`) and written as the ``[model.gear_up]`` / ``[model.gear_down]``
tables, with each point's fit residual and whether its Nz zeros are complex in comments and in a
``[jsbsim]`` table.  The rest of the file is this tool's default digital pitch law for a
relaxed-stability fighter (:data:`LAW`: q and Nz feedback with an Nz integral behind a 4 Hz
filter, at 80 Hz with one frame of computation delay, a 12 Hz actuator), in the s domain so that
the pipeline maps it onto the FCS rate itself; edit the file to fly another law.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_write
from ..model.aircraft import NZQ_NAMES, PARAM_NAMES
from .fit import fit_short_period
from .grid import GRID
from .model import DEFAULT_MODEL, JSBSimAirframe, JSBSimError, control_power, working_copy

@dataclass(frozen=True)
class PitchLaw:
    """The default pitch law written into the file (s domain; DESIGN.md §2 negative feedback)."""

    kq: float = 0.45  #: q gain, deg of elevon per deg/s
    knz: float = 2.0  #: Nz gain, deg per g
    ki: float = 1.5  #: Nz integral, 1/s
    filter_hz: float = 4.0  #: second-order noise filter on both paths, Hz
    filter_zeta: float = 0.7
    sample_rate_hz: float = 80.0
    delay_frames: int = 1
    actuator_hz: float = 12.0
    actuator_zeta: float = 0.6
    stick_gain_deg: float = 4.0  #: stick (unit) -> P1, deg
    stick_tau_s: float = 0.1


LAW = PitchLaw()


def _arr(a) -> str:
    return "[" + ", ".join(repr(float(x)) for x in a) + "]"


def law_toml(law: PitchLaw = LAW, gear_down_kq_factor: float = 1.2) -> list[str]:
    """The ``[fcs]`` ... ``[stick_filter]`` tables of the default law."""
    wf = 2 * math.pi * law.filter_hz
    filt = (wf * wf, [1.0, 2 * law.filter_zeta * wf, wf * wf])
    wa = 2 * math.pi * law.actuator_hz
    L = ["[fcs]", f"sample_rate_hz = {law.sample_rate_hz!r}",
         f"delay_s = {law.delay_frames / law.sample_rate_hz!r}  # {law.delay_frames} frame(s)", "",
         "[sensor]", "# Nz measured at the CG", "nz_offset_m = 0.0", "",
         "[actuator]", f"# 2nd order, {law.actuator_hz:g} Hz, zeta {law.actuator_zeta:g}; deg/deg",
         f"num = {_arr([wa * wa])}", f"den = {_arr([1.0, 2 * law.actuator_zeta * wa, wa * wa])}", ""]
    for cfg, f in (("gear_up", 1.0), ("gear_down", gear_down_kq_factor)):
        kq = law.kq * f
        L += [f"[controller.{cfg}.q]", f"# kq = {kq:g} deg/(deg/s) through a {law.filter_hz:g} Hz 2nd-order filter",
              'domain = "s"', f"num = {_arr([kq * filt[0]])}", f"den = {_arr(filt[1])}", "",
              f"[controller.{cfg}.nz]",
              f"# knz = {law.knz:g} deg/g, integral {law.ki:g}/s, through the same filter",
              'domain = "s"', f"num = {_arr([law.knz * filt[0], law.knz * law.ki * filt[0]])}",
              f"den = {_arr(list(filt[1]) + [0.0])}", ""]
    L += ["[stick_filter]", f"# stick (unit) -> P1 (deg): gain {law.stick_gain_deg:g} deg, lag {law.stick_tau_s:g} s",
          'domain = "s"', f"num = {_arr([law.stick_gain_deg])}", f"den = {_arr([law.stick_tau_s, 1.0])}", ""]
    return L


def build_tables(model: str | Path = DEFAULT_MODEL, *, root: Path | None = None, cg_shift_in: float = 0.0,
                 grid: dict | None = None, work: Path, say=print) -> dict:
    """Trim, linearise and fit over ``grid``; per configuration ``{"mach", "alt_ft", "values", "fits"}``."""
    grid = grid or GRID
    jroot, name, slope = working_copy(model, work, root=root, cg_shift_in=cg_shift_in)
    af = JSBSimAirframe(jroot, name, slope)
    out = {}
    for cfg, (machs, alts) in grid.items():
        values = {n: np.zeros((len(machs), len(alts))) for n in PARAM_NAMES}
        general = {n: np.zeros((len(machs), len(alts))) for n in NZQ_NAMES}
        fits = []
        for i, m in enumerate(machs):
            for j, h in enumerate(alts):
                lon = af.linearise(m, h, cfg == "gear_down")
                f = fit_short_period(lon)
                for n, v in zip(PARAM_NAMES, f.sp.as_vector()):
                    values[n][i, j] = v
                if f.general is None:  # no elevon feedthrough to Nz anywhere: no general tables
                    general = None
                elif general is not None:
                    for n, v in zip(NZQ_NAMES, f.general.as_vector()):
                        general[n][i, j] = v
                fits.append((m, h, f))
                say(f"{name} {cfg} Mach {m:.2f} {h:7.0f} ft: short-period poles "
                    + ", ".join(f"{p.real:+.3f}{p.imag:+.3f}j" for p in lon.short_period_poles())
                    + f"; fit residual {100 * f.residual:.1f} % (general Nz form {100 * f.general_residual:.1f} %)"
                    + ("; Nz zeros complex" if f.complex_nz_zeros else ""))
        out[cfg] = {"mach": machs, "alt_ft": alts, "values": values, "general": general, "fits": fits}
        # the control power checked independently at the grid's first point (control_power's docstring)
        m0, h0 = machs[0], alts[0]
        cp = control_power(af, m0, h0, cfg == "gear_down")
        kq = values["K_q"][0, 0]
        out[cfg]["control_power"] = cp
        say(f"{name} {cfg} Mach {m0:.2f} {h0:7.0f} ft: control power check (elevator {af.slope:.4g} rad per unit "
            f"command): pitch acceleration per elevon deg, linearisation {cp.linearised:.3f}, finite difference "
            f"{cp.finite_difference:.3f} (ratio {cp.ratio:.3f}); the table's K_q / finite difference "
            f"{kq / cp.finite_difference:.3f}")
    return out


def _grid_lines(values: dict, names) -> list[str]:
    """``name = [ rows ]`` of Mach x altitude tables, 6 decimals."""
    L = []
    for n in names:
        L.append(f"{n} = [")
        L += ["  " + _arr(np.round(row, 6)) + "," for row in values[n]]
        L.append("]")
    return L


def aircraft_text(tables: dict, *, title: str, source: str, cg_shift_in: float, law: PitchLaw = LAW) -> str:
    """The aircraft file's text."""
    L = [f"# {title}", f"# Built by `margins aircraft from-jsbsim` from the JSBSim model {source} "
         f"(CG moved {cg_shift_in:g} in aft);", "# the short-period tables are the paper's parameters fitted to "
         "JSBSim's linearisation at each grid point (pipeline/jsbsim/fit.py).",
         "# Units: q deg/s, Nz g, elevon and P1/P2 deg (positive trailing edge up), time s.", "",
         "[aircraft]", f"title = {title!r}".replace("'", '"'), "",
         "[jsbsim]", f'model = "{source}"', f"cg_shift_in = {float(cg_shift_in)!r}",
         "# the fit's rms relative error over 0.5-40 rad/s per grid point (rows: mach, columns: alt_ft), and",
         "# whether the model's Nz/elevon zeros are complex there (the paper's (s + z_h2)(s + z_h3) cannot hold them)"]
    for cfg, t in tables.items():
        res = np.array([f.residual for _, _, f in t["fits"]]).reshape(len(t["mach"]), len(t["alt_ft"]))
        cplx = np.array([f.complex_nz_zeros for _, _, f in t["fits"]]).reshape(res.shape)
        L.append(f"fit_residual_{cfg} = [" + ", ".join(_arr(np.round(r, 4)) for r in res) + "]")
        if t.get("general") is not None:
            g = np.array([f.general_residual for _, _, f in t["fits"]]).reshape(res.shape)
            L.append(f"general_fit_residual_{cfg} = [" + ", ".join(_arr(np.round(r, 4)) for r in g) + "]")
        L.append(f"complex_nz_zeros_{cfg} = [" + ", ".join("[" + ", ".join("true" if c else "false" for c in r) + "]"
                                                          for r in cplx) + "]")
    L.append("")
    L += law_toml(law)
    for cfg, t in tables.items():
        L += [f"[envelope.{cfg}]", "# the grid's box", f"mach = {_arr([min(t['mach']), max(t['mach'])])}",
              f"alt_ft = {_arr([min(t['alt_ft']), max(t['alt_ft'])])}", ""]
        L += [f"[model.{cfg}]", "# rows: mach, columns: alt_ft", f"mach = {_arr(t['mach'])}", f"alt_ft = {_arr(t['alt_ft'])}"]
        L += _grid_lines(t["values"], PARAM_NAMES)
        L.append("")
        if t.get("general") is not None:
            L += [f"[model.{cfg}.general]", "# the general Nz form fitted to the same linearisation (Method IV's prior "
                  "where it fits that form): Nz = K_nz (s^2 + nz_sum s + nz_prod) / (s^2 + a s + b)"]
            L += _grid_lines(t["general"], NZQ_NAMES)
            L.append("")
    L += ["[bounds]", "# the paper's rules: 0.8 x0 .. 1.2 x0, and b0/3 - 3 .. b0/3 + 17", "lower_factor = 0.8",
          "upper_factor = 1.2", "b_scale = 0.3333333333333333", "b_lower_offset = -3.0", "b_upper_offset = 17.0", ""]
    return "\n".join(L)


def from_jsbsim(model: str | Path, *, aircraft_dir: Path, name: str, cg_shift_in: float = 0.0,
                root: Path | None = None, grid: dict | None = None, law: PitchLaw = LAW, say=print) -> Path:
    """Build and write ``aircraft_dir/name.toml`` (atomically; checked by loading it back); its path.

    ``law``: the digital pitch law written into the file (default: :data:`LAW`, this tool's default for a
    relaxed-stability fighter; the benchmark's F-15 has a law designed for it, ``benchmarks/jsbsim.py``)."""
    import tempfile

    from ..io.aircraft_file import load_aircraft

    with tempfile.TemporaryDirectory(prefix="margins-jsbsim-") as work:
        tables = build_tables(model, root=root, cg_shift_in=cg_shift_in, grid=grid, work=Path(work), say=say)
    source = str(model)
    title = f"{Path(source).name} from JSBSim, CG {cg_shift_in:+g} in"
    text = aircraft_text(tables, title=title, source=source, cg_shift_in=cg_shift_in, law=law)
    out = Path(aircraft_dir) / f"{name}.toml"
    with tempfile.TemporaryDirectory() as chk:  # the reader must accept what the writer wrote
        p = Path(chk) / f"{name}.toml"
        p.write_text(text, encoding="utf-8")
        try:
            load_aircraft(p)
        except Exception as exc:  # pragma: no cover - a bug here, not the user's
            raise JSBSimError(f"the aircraft file built from {source} does not load: {exc}") from exc
    Path(aircraft_dir).mkdir(parents=True, exist_ok=True)
    return atomic_write(out, text.encode("utf-8"))


__all__ = ["from_jsbsim", "build_tables", "aircraft_text", "law_toml", "PitchLaw", "LAW", "GRID"]

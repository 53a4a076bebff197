"""The JSBSim working copy (pitch law bypassed, CG moved), its trim and linearisation against JSBSim's own flight."""
import math
import re

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from pipeline.jsbsim.model import (ELEVON_SIGN, JSBSimAirframe, JSBSimError, bypass_pitch, jsbsim_root,  # noqa: E402
                                   working_copy)


@pytest.fixture(scope="module")
def aft(tmp_path_factory):
    """The jsbsim package's F-16 with its CG 9 in aft: a statically unstable short period."""
    root, name, half = working_copy("f16", tmp_path_factory.mktemp("f16aft"), cg_shift_in=9.0)
    return JSBSimAirframe(root, name, half)


def test_the_pitch_channel_is_bypassed_and_the_cg_moved():
    xml = (jsbsim_root() / "aircraft" / "f16" / "f16.xml").read_text()
    new, half = bypass_pitch(xml, cg_shift_in=9.0, name="f16.xml")
    pitch = new[new.index('<channel name="Pitch">'):]
    pitch = pitch[:pitch.index("</channel>")]
    assert "fcs/g-load-pid" in xml and "fcs/g-load-pid" not in pitch  # the stock law's feedback is gone
    assert "<input>fcs/elevator-cmd-norm</input>" in pitch and "<output>fcs/elevator-pos-rad</output>" in pitch
    assert "fcs/dht-left-pos-rad" in pitch  # what came after the elevator (the tail mixers) is kept
    assert half == pytest.approx(0.436)
    cg = lambda t: float(re.search(r'<location name="CG" unit="IN">\s*<x>\s*([-\d.]+)', t).group(1))  # noqa: E731
    assert cg(new) == cg(xml) + 9.0
    with pytest.raises(JSBSimError, match="no FCS channel named 'Pitch'"):
        bypass_pitch("<fdm_config><flight_control/></fdm_config>", name="x.xml")


def test_an_unknown_model_is_a_clear_error(tmp_path):
    with pytest.raises(JSBSimError, match="JSBSim model 'no-such-jet'"):
        working_copy("no-such-jet", tmp_path)


def test_the_elevator_is_what_the_command_says(aft):
    aft.trim(0.5, 10000.0, False)
    f = aft.fdm
    trim = f["fcs/elevator-cmd-norm"] + f["fcs/pitch-trim-cmd-norm"]
    f["fcs/elevator-cmd-norm"] = f["fcs/elevator-cmd-norm"] + 0.1
    f.run()
    assert f["fcs/elevator-pos-rad"] == pytest.approx((trim + 0.1) * 0.436, abs=1e-9)  # no lag, no rate limit
    assert aft.elevon_deg() == pytest.approx(ELEVON_SIGN * math.degrees(f["fcs/elevator-pos-rad"]))


@pytest.mark.parametrize("mach, alt_ft", [(0.5, 10000.0), (0.6, 15000.0)])
def test_the_linearised_unstable_root_is_the_divergence_jsbsim_flies(aft, mach, alt_ft):
    """Independent truth: JSBSim's nonlinear flight with the elevator held after a small pulse diverges at
    the linearisation's unstable short-period root (the issue's +0.6 to +1.0 1/s)."""
    lon = aft.linearise(mach, alt_ft, False)
    p = float(np.max(lon.short_period_poles().real))
    assert 0.5 < p < 1.2 and lon.B[3, 0] > 0  # unstable; positive elevon pitches up (the project's sign)
    f = aft.fdm
    a0, cmd = f["aero/alpha-deg"], f["fcs/elevator-cmd-norm"]
    n = int(4 * aft.rate_hz)
    t, da = np.arange(n) / aft.rate_hz, np.zeros(n)
    for k in range(n):
        f["fcs/elevator-cmd-norm"] = cmd + (0.01 if k < 0.1 * aft.rate_hz else 0.0)
        f.run()
        da[k] = f["aero/alpha-deg"] - a0
    sel = (t > 1.5) & (t < 3.5)
    growth = np.polyfit(t[sel], np.log(np.abs(da[sel])), 1)[0]
    assert growth == pytest.approx(p, rel=0.06)


def test_stock_cg_is_stable(tmp_path):
    root, name, half = working_copy("f16", tmp_path)
    lon = JSBSimAirframe(root, name, half).linearise(0.5, 10000.0, False)
    assert np.all(lon.short_period_poles().real < 0)


# (model, Mach, altitude ft, the elevator's travel in rad as the model writes it)
TRAVELS = [("f16", 0.5, 10000.0, (-0.436, 0.436)),  # symmetric, rad
           ("f15", 0.6, 15000.0, (-26 * 0.01745, 15 * 0.01745)),  # asymmetric, in degrees with <gain>0.01745</gain>
           ("A4", 0.5, 10000.0, (-0.35, 0.30))]  # asymmetric, rad


@pytest.mark.parametrize("model, mach, alt_ft, travel", TRAVELS)
def test_the_control_power_is_right_for_any_elevator_mapping(model, mach, alt_ft, travel, tmp_path):
    """Issue 23: the command maps onto the elevator by one slope (the larger side of its travel, read with its
    units and gain), clipped to the travel, and the linearisation's pitch acceleration per elevon degree agrees
    with JSBSim's own (a finite difference about trim) to 6 % (the alpha-rate terms: control_power's
    docstring).  Before, the F-15's range in degrees was taken as rad and an asymmetric travel's half span as
    the slope: ratios 1.20 (F-15) and 1.07 (A-4)."""
    from pipeline.jsbsim.model import control_power

    root, name, slope = working_copy(model, tmp_path)
    assert slope == pytest.approx(max(abs(travel[0]), abs(travel[1])), rel=1e-9)
    af = JSBSimAirframe(root, name, slope)
    af.trim(mach, alt_ft, False)
    f = af.fdm
    for cmd in (0.2, -0.2, 0.9, -0.9):  # inside the travel: one slope; beyond it: clipped
        f["fcs/elevator-cmd-norm"], f["fcs/pitch-trim-cmd-norm"] = cmd, 0.0
        f.run()
        assert f["fcs/elevator-pos-rad"] == pytest.approx(min(max(cmd * slope, travel[0]), travel[1]), abs=1e-9)
    cp = control_power(af, mach, alt_ft, False)
    assert cp.finite_difference > 0 and cp.ratio == pytest.approx(1.0, abs=0.06), cp

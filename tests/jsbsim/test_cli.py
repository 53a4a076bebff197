"""margins aircraft from-jsbsim: a working aircraft file from the jsbsim package's F-16, in one command."""
import subprocess
import sys

import pytest

pytest.importorskip("jsbsim")

from pipeline.estimate.margins.classical import loop_margins  # noqa: E402
from pipeline.io.aircraft_file import load_aircraft  # noqa: E402
from pipeline.model.loop import broken_loop  # noqa: E402


def test_from_jsbsim_writes_an_aircraft_that_loads_and_flies_stable(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pipeline", "aircraft", "from-jsbsim", "f16", "--aircraft-dir",
                          str(tmp_path), "--name", "f16-aft", "--cg-shift-in", "9",
                          "--grid", "gear_up:0.45,0.55:8000,12000", "--grid", "gear_down:0.35,0.4:5000,8000"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[-1] == str(tmp_path / "f16-aft.toml") and "JSBSim" not in out.stdout.split("\n")[0]
    assert sum("fit residual" in x and "Nz zeros complex" in x for x in lines) == 8
    ac = load_aircraft(tmp_path / "f16-aft.toml")
    j = ac.raw["jsbsim"]
    assert j["model"] == "f16" and j["cg_shift_in"] == 9.0 and len(j["fit_residual_gear_up"]) == 2
    for gear, mach, alt in ((False, 0.5, 10000.0), (True, 0.38, 6000.0)):
        sp = ac.model_at(mach, alt, gear)
        assert sp.b < 0  # the tables hold the relaxed-stability airframe
        m = loop_margins(broken_loop(ac, sp, gear, mach=mach, alt_ft=alt))
        assert m.closed_loop_stable and m.gm_db > 6.0 and m.pm_deg > 45.0  # the default law flies it


def test_bad_grid_is_a_usage_error(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pipeline", "aircraft", "from-jsbsim", "f16", "--aircraft-dir",
                          str(tmp_path), "--name", "x", "--grid", "gear_up:0.5:8000"], capture_output=True, text=True)
    assert out.returncode == 2 and "at least two increasing Mach" in out.stderr
    out = subprocess.run([sys.executable, "-m", "pipeline", "aircraft", "from-jsbsim", "no-such-jet", "--aircraft-dir",
                          str(tmp_path), "--name", "x"], capture_output=True, text=True)
    assert out.returncode != 0 and "JSBSim model 'no-such-jet'" in out.stderr and "Traceback" not in out.stderr

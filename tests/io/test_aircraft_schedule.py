"""The optional [schedule.*] and [envelope.*] tables of an aircraft file: loading and clear errors."""
from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import AircraftConfigError
from pipeline.io.aircraft_file import load_aircraft

ROOT = Path(__file__).resolve().parents[2]
SRC = (ROOT / "configs" / "aircraft" / "lca-like.toml").read_text()

SMALL = """
[schedule.gear_up]
mach = [0.3, 0.6]
alt_ft = [0.0, 20000.0]
q = [[1.0, 1.2], [0.8, 1.0]]
nz = [[1.0, 2.0], [1.0, 1.5]]
"""


def _without_schedule_and_envelope() -> str:
    out, keep = [], True
    for line in SRC.splitlines():
        if line.startswith("["):
            keep = not line.startswith(("[schedule.", "[envelope."))
        if keep:
            out.append(line)
    return "\n".join(out) + "\n"


def _load(tmp_path, text):
    p = tmp_path / "x.toml"
    p.write_text(text)
    return load_aircraft(p)


def test_packaged_file_has_a_schedule_and_an_envelope_per_configuration():
    ac = load_aircraft("lca-like", ROOT / "configs" / "aircraft")
    assert set(ac.schedules) == set(ac.envelopes) == {"gear_up", "gear_down"}
    e = ac.envelope(False)
    assert e.mach[0] <= 0.3 and e.mach[1] >= 0.7 and e.alt_ft == (0.0, 40000.0) and e.qbar_kpa is not None
    for s in ac.schedules.values():
        assert s.values["q"].shape == s.values["nz"].shape == (len(s.mach), len(s.alt_ft))
        assert np.all(s.values["q"] > 0) and np.all(s.values["nz"] > 0)


def test_schedule_and_envelope_are_optional(tmp_path):
    ac = _load(tmp_path, _without_schedule_and_envelope())
    assert ac.schedules == {} and ac.envelopes == {} and ac.envelope(True) is None


def test_one_configuration_one_table(tmp_path):
    ac = _load(tmp_path, _without_schedule_and_envelope() + SMALL.replace("nz = [[1.0, 2.0], [1.0, 1.5]]\n", ""))
    assert set(ac.schedules) == {"gear_up"}
    assert ac.schedules["gear_up"].at(0.45, 10000.0) == pytest.approx((1.0, 1.0))  # q mean of 4 nodes; nz absent: 1
    assert ac.controller(True, 0.45, 10000.0) is ac.controllers["gear_down"]


def test_envelope_contains(tmp_path):
    ac = _load(tmp_path, _without_schedule_and_envelope()
               + '\n[envelope.gear_up]\nmach = [0.3, 0.7]\nalt_ft = [0, 40000]\nqbar_kpa = [5.0, 30]\n')
    e = ac.envelope(False)
    assert e.contains(0.5, 10000.0) and not e.contains(0.3, 40000.0)  # 1.2 kPa: below the q-bar limit
    assert not e.contains(0.71, 10000.0) and not e.contains(0.5, 40001.0) and not e.contains(0.7, 0.0)  # 35 kPa
    pts = e.grid(5, 5)
    assert pts and all(e.contains(*p) for p in pts)


@pytest.mark.parametrize("extra,match", [
    (SMALL.replace("q = [[1.0, 1.2], [0.8, 1.0]]", "q = [[1.0, 1.2]]"),
     r"'schedule\.gear_up': .*q has shape \(1, 2\), expected \(len\(mach\), len\(alt_ft\)\) = \(2, 2\)"),
    (SMALL.replace("nz = [[1.0, 2.0], [1.0, 1.5]]", "nz = [[1.0, 2.0, 3.0], [1.0, 1.5, 2.0]]"),
     r"'schedule\.gear_up': .*nz has shape \(2, 3\)"),
    (SMALL.replace("[0.8, 1.0]]", "[0.0, 1.0]]"), r"'schedule\.gear_up': .*q must hold factors > 0"),
    (SMALL.replace("[0.8, 1.0]]", "[-1.0, 1.0]]"), r"'schedule\.gear_up': .*q must hold factors > 0"),
    (SMALL.replace("mach = [0.3, 0.6]", "mach = [0.6, 0.3]"), r"'schedule\.gear_up': .*mach must be strictly increasing"),
    (SMALL.replace("q = [[1.0, 1.2], [0.8, 1.0]]\nnz = [[1.0, 2.0], [1.0, 1.5]]\n", ""),
     r"'schedule\.gear_up': .*at least one of the gain tables q, nz"),
    (SMALL.replace("q = [", "kq = ["), r"unknown key 'schedule\.gear_up\.kq' \(did you mean 'schedule\.gear_up\.q'\?\)"),
    (SMALL.replace("[schedule.gear_up]", "[schedule.gearup]"), r"unknown table \[schedule\.gearup\]"),
    (SMALL.replace("[0.8, 1.0]]", '[0.8, "1.0"]]'), r"schedule\.gear_up\.q\[1\]\[1\]"),
    ('\n[envelope.gear_up]\nmach = [0.7, 0.3]\nalt_ft = [0, 40000]\n', r"'envelope\.gear_up': .*mach must be \[min, max\]"),
    ('\n[envelope.gear_up]\nmach = [0.3, 0.5, 0.7]\nalt_ft = [0, 40000]\n', r"envelope\.gear_up\.mach"),
    ('\n[envelope.gear_up]\nmach = [0.3, 0.7]\n', r"missing key 'envelope\.gear_up\.alt_ft'"),
    ('\n[envelope.gear_down]\nmach = [0.25, 0.6]\nalt_ft = [0, 15000]\n',
     r"'envelope\.gear_down\.mach': \[0\.25, 0\.6\] leaves the model table \(model\.gear_down\.mach spans 0\.15 \.\. 0\.5\)"),
    ('\n[envelope.gear_up]\nmach = [0.3, 0.7]\nalt_ft = [0, 40000]\nqbar_kpa = [30, 5]\n',
     r"'envelope\.gear_up': .*qbar_kpa must be \[min, max\]"),
])
def test_bad_schedule_or_envelope_is_named(tmp_path, extra, match):
    with pytest.raises(AircraftConfigError, match=match) as exc:
        _load(tmp_path, _without_schedule_and_envelope() + extra)
    assert str(tmp_path / "x.toml") in str(exc.value) and exc.value.exit_code == 2

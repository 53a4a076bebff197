"""The checks at the door, on the small flight exported as CSV: a unit the values do not fit (q in rad/s declared
deg/s, Nz in m/s² declared g, a reversed sign), a missing channel, a time base that goes backwards: each an error
naming the source file, the path and the time, and nothing written."""
import numpy as np
import pytest

from pipeline.convert.checks import RANGES, check_range, misfit
from pipeline.convert.export import export_flight
from pipeline.convert.importer import import_flight
from pipeline.errors import EXIT_FAILED, FlightLogError

from convert_cases import ADIR, FLIGHT


@pytest.fixture(scope="module")
def exported(small_log, tmp_path_factory):
    df, fs, aircraft = small_log
    d = tmp_path_factory.mktemp("exported-csv")
    data, mp = export_flight(df, d, "csv", flight=FLIGHT, aircraft=aircraft, fs=fs)
    return data, mp


def _import_fails(tmp_path, data, map_text, *, csv_text=None):
    mp = tmp_path / "map.toml"
    mp.write_text(map_text, encoding="utf-8")
    if csv_text is not None:
        data = tmp_path / data.name
        data.write_text(csv_text)
    out = tmp_path / "out"
    with pytest.raises(FlightLogError) as e:
        import_flight(data, mp, out, aircraft_dir=ADIR)
    assert not out.exists() or not any(out.iterdir())  # nothing written
    assert e.value.exit_code == EXIT_FAILED and str(data) in str(e.value)
    return str(e.value)


def test_q_in_rad_s_declared_deg_s(exported, tmp_path):
    data, mp = exported
    msg = _import_fails(tmp_path, data, mp.read_text().replace('unit = "rad/s"', 'unit = "deg/s"'))
    assert "'IMU_Q_RADS': declared deg/s, but as q_dps (deg/s) its largest excursion from its median is" in msg
    assert "(at t=" in msg and "source time 10" in msg and ": is it in rad/s?" in msg


def test_nz_in_m_s2_declared_g_and_a_reversed_sign(exported, tmp_path):
    data, mp = exported
    text = mp.read_text()
    msg = _import_fails(tmp_path, data, text.replace('unit = "m/s\\u00b2"', 'unit = "g"'))
    assert "'IMU_AZ_MPS2': declared g, but as nz_g (g)" in msg and "at t=" in msg
    nz = text.split("[channels.nz_g]")[1].split("[channels.mach]")[0]
    msg = _import_fails(tmp_path, data, text.replace(nz, nz.replace("sign = -1\n", "")))
    assert "'IMU_AZ_MPS2'" in msg and "its median is -1" in msg and "is its sign reversed (sign = -1)?" in msg


def test_a_missing_channel(exported, tmp_path):
    data, mp = exported
    msg = _import_fails(tmp_path, data, mp.read_text().replace('"IMU_Q_RADS"', '"IMU_Q_RAD"'))
    assert "missing channel 'IMU_Q_RAD' ([channels.q_dps] from); did you mean 'IMU_Q_RADS'?" in msg


def test_a_time_base_going_backwards(exported, tmp_path):
    data, mp = exported
    lines = data.read_text().splitlines(keepends=True)
    lines[101], lines[102] = lines[102], lines[101]  # rows 100 and 101 swapped: the time goes back
    msg = _import_fails(tmp_path, data, mp.read_text(), csv_text="".join(lines))
    assert "time base 'TIME_MS': time goes backwards at t=1001.2625 s" in msg


def test_the_range_rules():
    q = 5.0 * np.sin(np.linspace(0, 20, 800))
    assert misfit(q, RANGES["q_dps"]) is None
    assert "largest excursion" in misfit(q / 57.3, RANGES["q_dps"])[0]
    assert "outside" in misfit(q * 100.0, RANGES["q_dps"])[0]
    spikes = q.copy()
    spikes[[10, 20]] = 1e4  # a spike or two: the run's own checks, not the unit's
    assert misfit(spikes, RANGES["q_dps"]) is None
    check_range(q, "q_dps", unit="deg/s", full_scale=None, where="w", origin_s=0.0, fs=80.0)
    with pytest.raises(FlightLogError, match=r"w: declared rad/s, but as q_dps \(deg/s\) .*is it in deg/s\?"):
        check_range(3 * q * 57.29578, "q_dps", unit="rad/s", full_scale=None, where="w", origin_s=0.0, fs=80.0)

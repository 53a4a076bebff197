"""The format readers, each on a file its writer made (pipeline/convert/writers.py): paths, units the file states,
a channel's own time, empty samples, and the errors (missing channel, not a vector, unknown format, missing
optional package)."""
import numpy as np
import pytest

from pipeline.convert import sources
from pipeline.convert.sources import format_of, open_source
from pipeline.convert.writers import Clock, Column, write_csv, write_h5, write_mat, write_mat73, write_mf4
from pipeline.errors import EXIT_USAGE, FlightLogError, UsageError

T = np.arange(5) * 0.0125 + 10.0
FAST = Clock("t_fast", np.arange(9) * 0.00625 + 10.0, 160.0)


def _cols(fmt_paths):
    base = Clock(fmt_paths["t"], T, 80.0)
    return base, [Column(fmt_paths["q"], "rad/s", np.linspace(0.0, 0.4, 5), base),
                  Column(fmt_paths["g"], "bool", np.array([0, 0, 1, 1, 1], dtype=bool), base),
                  Column(fmt_paths["f"], "m", np.arange(9.0), Clock(fmt_paths["tf"], FAST.stamps, 160.0))]


def _check(src, paths, *, own_time=False):
    q = src.get(paths["q"], mapped="[channels.q_dps] from")
    assert q.values == pytest.approx(np.linspace(0.0, 0.4, 5))
    g = src.get(paths["g"], mapped="[channels.gear_down] from")
    assert list(np.asarray(g.values, dtype=float)) == [0, 0, 1, 1, 1]
    f = src.get(paths["f"], mapped="")
    if own_time:
        assert f.time == pytest.approx(FAST.stamps)
    with pytest.raises(FlightLogError) as e:
        src.get(paths["q"] + "x", mapped="[channels.q_dps] from")
    assert str(src.path) in str(e.value) and "missing channel" in str(e.value) and "[channels.q_dps] from" in \
        str(e.value) and f"did you mean {paths['q']!r}" in str(e.value)
    return q, f


def test_csv(tmp_path):
    paths = {"t": "TIME", "q": "Q_RADS", "g": "GEAR", "f": "H_M", "tf": "unused"}
    base, cols = _cols(paths)
    p = tmp_path / "x.csv"
    p.write_bytes(write_csv(cols, "TIME"))
    assert format_of(p) == "csv"
    src = open_source(p)
    t = src.get("TIME", mapped="[time] from").values
    assert len(t) == 9 and t == pytest.approx(FAST.stamps)  # one row per stamp of either clock
    q = src.get("Q_RADS", mapped="").values
    assert np.isnan(q[1::2]).all() and q[0::2] == pytest.approx(np.linspace(0.0, 0.4, 5))  # empty: no sample
    with pytest.raises(FlightLogError, match="missing channel 'Q_RAD'.*did you mean 'Q_RADS'"):
        src.get("Q_RAD", mapped="[channels.q_dps] from")


def test_csv_with_a_units_row_a_header_and_another_delimiter(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("exported by the DAU\nt;q;name\ns;rad/s;\n0;0.1;a\n0.0125;0.2;b\n", encoding="utf-8")
    src = sources.CsvSource(p, delimiter=";", skip_rows=1, units_row=True)
    s = src.get("q", mapped="")
    assert s.values == pytest.approx([0.1, 0.2]) and s.unit == "rad/s"
    with pytest.raises(FlightLogError, match="column 'name' is not numeric"):
        src.get("name", mapped="")
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"a,b\n1,2,3\n")
    with pytest.raises(FlightLogError, match="not a readable CSV file"):
        open_source(bad)


def test_matlab_v5(tmp_path):
    paths = {"t": "ft.t", "q": "ft.imu.q", "g": "ft.lg.down", "f": "ft.adc.h", "tf": "ft.adc.h_t"}
    base, cols = _cols(paths)
    p = tmp_path / "x.mat"
    p.write_bytes(write_mat(cols, "ft.t", base))
    assert format_of(p) == "mat"
    src = open_source(p)
    _check(src, paths)
    assert src.get("ft.adc.h_t", mapped="").values == pytest.approx(FAST.stamps)
    assert "ft.imu.q" in src.names() and src.series("ft.imu") is None  # a structure is not a channel


def test_matlab_v73(tmp_path):
    paths = {"t": "ft.t", "q": "ft.imu.q", "g": "ft.lg.down", "f": "ft.adc.h", "tf": "ft.adc.h_t"}
    base, cols = _cols(paths)
    p = tmp_path / "x.mat"
    p.write_bytes(write_mat73(cols, "ft.t", base))
    assert format_of(p) == "mat73"  # by its content: HDF5 behind MATLAB's header
    src = open_source(p)
    try:
        assert src.format == "MATLAB v7.3"
        _check(src, paths)
        assert src.get("ft.lg.down", mapped="").values.dtype == bool  # MATLAB_class logical
    finally:
        src.close()


def test_hdf5(tmp_path):
    paths = {"t": "/time", "q": "/imu/q", "g": "/lg/down", "f": "/adc/h", "tf": "/adc/h_t"}
    base, cols = _cols(paths)
    p = tmp_path / "x.hdf5"
    p.write_bytes(write_h5(cols, "/time", base, {"/imu/q": "rad/s"}))
    src = open_source(p)
    try:
        q, _ = _check(src, paths)
        assert q.unit == "rad/s" and src.get("/adc/h", mapped="").unit is None
        assert "/imu/q" in src.names()
        with pytest.raises(FlightLogError, match="missing channel '/imu'"):  # a group is not a dataset
            src.get("/imu", mapped="")
    finally:
        src.close()


def test_mdf(tmp_path):
    paths = {"t": "unused", "q": "IMU.Q", "g": "LG.DOWN", "f": "ADC.H", "tf": "unused"}
    base, cols = _cols(paths)
    p = tmp_path / "x.mf4"
    p.write_bytes(write_mf4(cols))
    assert format_of(tmp_path / "y.MDF") == "mf4"
    src = open_source(p)
    try:
        q, f = _check(src, paths, own_time=True)
        assert q.time == pytest.approx(T) and q.unit == "rad/s" and f.unit == "m"  # its group's master
    finally:
        src.close()
    dup = [Column("X", "m", np.arange(5.0), base), Column("X", "m", np.arange(9.0), FAST)]
    p2 = tmp_path / "dup.mf4"
    p2.write_bytes(write_mf4(dup))
    src = open_source(p2)
    try:
        with pytest.raises(FlightLogError, match="'X' occurs in 2 channel groups"):
            src.get("X", mapped="")
    finally:
        src.close()


def test_not_a_vector_and_not_a_file(tmp_path):
    import scipy.io

    p = tmp_path / "m.mat"
    scipy.io.savemat(p, {"a": np.ones((3, 4)), "s": "text"})
    src = open_source(p)
    with pytest.raises(FlightLogError, match="'a' is not a vector of numbers"):
        src.get("a", mapped="")
    junk = tmp_path / "junk.mat"
    junk.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(FlightLogError, match="not a readable MATLAB file"):
        open_source(junk)
    with pytest.raises(UsageError, match="cannot tell the format from the suffix '.txt'") as e:
        format_of(tmp_path / "x.txt")
    assert e.value.exit_code == EXIT_USAGE


def test_a_missing_optional_package_names_the_extra(tmp_path, monkeypatch):
    real = sources.importlib.import_module

    def no_h5py(name, *a):
        if name == "h5py":
            raise ImportError("No module named 'h5py'")
        return real(name, *a)

    monkeypatch.setattr(sources.importlib, "import_module", no_h5py)
    with pytest.raises(UsageError, match=r"x.h5: reading HDF5 files needs the 'h5py' package: pip install "
                                         r"'stability-margins\[import\]'") as e:
        sources.HdfSource(tmp_path / "x.h5")
    assert e.value.exit_code == EXIT_USAGE

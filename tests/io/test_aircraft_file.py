"""Aircraft loader: the committed definition is valid and errors name the key."""
from pathlib import Path

import pytest

from pipeline.errors import AircraftConfigError
from pipeline.io.aircraft_file import load_aircraft

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"


def test_lca_like_loads_and_is_unstable():
    ac = load_aircraft("lca-like", ADIR)
    assert ac.sample_rate_hz == 80.0 and ac.delay_s == 0.008 and ac.nz_offset_m == 3.485
    assert len(ac.actuator.den) >= 3  # at least second order
    for gd in (False, True):
        t = ac.models[ac.config(gd)]
        for i, m in enumerate(t.mach):  # bilinear interpolation returns the table entries at its nodes
            for j, h in enumerate(t.alt_ft):
                sp = t.at(m, h)
                assert sp.as_vector() == pytest.approx([t.values[n][i, j] for n in sp.as_dict()], rel=1e-12)
        sp = ac.model_at(0.5, 10000.0, gd) if not gd else ac.model_at(0.4, 5000.0, gd)
        assert sp.b < 0
        assert 0.3 <= sp.time_to_double_s <= 0.8


def _write(tmp_path, text):
    p = tmp_path / "x.toml"
    p.write_text(text)
    return p


def test_missing_key_is_named(tmp_path):
    src = (ADIR / "lca-like.toml").read_text().replace("delay_s = 0.008", "")
    with pytest.raises(AircraftConfigError, match=r"fcs\.delay_s"):
        load_aircraft(_write(tmp_path, src))


def test_misspelt_key_is_named(tmp_path):
    src = (ADIR / "lca-like.toml").read_text().replace("[sensor]", "[sensors]")
    with pytest.raises(AircraftConfigError, match="sensors"):
        load_aircraft(_write(tmp_path, src))


def test_bad_table_shape_is_named(tmp_path):
    src = (ADIR / "lca-like.toml").read_text()
    i = src.index("[model.gear_up]")
    j = src.index("K_q = [", i)
    src = src[:j] + "K_q = [[1.0]]\nK_q_old = [" + src[j + len("K_q = ["):]
    with pytest.raises(AircraftConfigError, match=r"model\.gear_up"):
        load_aircraft(_write(tmp_path, src))


def test_general_nz_tables_are_read_where_the_file_has_them(tmp_path):
    """The F-16 file carries the general Nz form beside eqs. 2-4 (``[model.<cfg>.general]``); lca-like does not."""
    from pipeline.model.aircraft import NzQuadratic

    f16 = load_aircraft("f16", ADIR)
    t = f16.models["gear_up"]
    g = f16.general_model_at(t.mach[1], t.alt_ft[2], False)
    assert isinstance(g, NzQuadratic) and g.complex_zeros  # JSBSim's F-16: complex Nz zeros
    assert g.as_vector() == pytest.approx([t.general[n][1, 2] for n in g.as_dict()], rel=1e-12)
    assert load_aircraft("lca-like", ADIR).general_model_at(0.5, 10000.0, False) is None
    # a general table off the parent's grid is named
    src = (ADIR / "f16.toml").read_text()
    i = src.index("[model.gear_down.general]")
    j = src.index("nz_prod = [", i)
    src = src[:j] + "nz_prod = [[1.0]]" + src[src.index("\n]\n", j) + 2:]
    with pytest.raises(AircraftConfigError, match=r"model\.gear_down.*general\.nz_prod has shape"):
        load_aircraft(_write(tmp_path, src))


def test_not_found():
    with pytest.raises(AircraftConfigError, match="not found"):
        load_aircraft("no-such-aircraft", ADIR)


def test_packaged_aircraft_is_the_default_directory():
    ac = load_aircraft("lca-like")
    assert ac.path.name == "lca-like.toml" and ac.path.read_bytes() == (ADIR / "lca-like.toml").read_bytes()


@pytest.mark.parametrize("old,new,match", [
    ("delay_s = 0.008", "delay_s = 0.008\ndelay_ms = 8", r"unknown key 'fcs\.delay_ms' \(did you mean 'fcs\.delay_s'\?\)"),
    ("nz_offset_m = 3.485", "nz_offset_m = true", r"'sensor\.nz_offset_m': .*number.*True"),
    ("delay_s = 0.008", "delay_s = -0.008", r"'fcs\.delay_s': .*greater than or equal to 0"),
    ("[stick_filter]\n", "[stick_filter]\nmode = 2\n", r"unknown key 'stick_filter\.mode'"),
    # values that used to load and fail later (an internal error, a 4-minute hang), or never be noticed
    ("nz_offset_m = 3.485", "nz_offset_m = nan", r"'sensor\.nz_offset_m': input should be a finite number"),
    ("delay_s = 0.008", "delay_s = 1e6", r"'fcs\.delay_s': .*less than 1"),
    ("lower_factor = 0.8\nupper_factor = 1.2", "lower_factor = 1.2\nupper_factor = 0.8",
     r"lower_factor \(1\.2\) must be > 0 and below"),
    ("lower_factor = 0.8\nupper_factor = 1.2", "lower_factor = 1.0\nupper_factor = 1.0", r"lower_factor \(1\) must be > 0 and below"),
    ("b_lower_offset = -3.0", "b_lower_offset = 17.0", r"b_lower_offset \(17\) must be below"),
])
def test_wrong_values_and_keys_are_named_with_a_hint(tmp_path, old, new, match):
    src = (ADIR / "lca-like.toml").read_text()
    assert old in src
    with pytest.raises(AircraftConfigError, match=match) as exc:
        load_aircraft(_write(tmp_path, src.replace(old, new, 1)))
    assert str(tmp_path / "x.toml") in str(exc.value) and exc.value.exit_code == 2


@pytest.mark.parametrize("old,new,match", [
    ('title = "', 'ttle = "', r"unknown key 'aircraft\.ttle' \(did you mean 'aircraft\.title'\?\)"),
    ("[bounds]\n", "[simulator]\nq_noise_dps = 0.1\n\n[bounds]\n", r"unknown table \[simulator\]"),
    ("lower_factor = 0.8\n", "lower_factr = 0.8\n", r"unknown key 'bounds\.lower_factr' \(did you mean 'bounds\.lower_factor'\?\)"),
])
def test_unknown_keys_anywhere_are_errors_with_a_hint(tmp_path, old, new, match):
    src = (ADIR / "lca-like.toml").read_text()
    assert old in src
    with pytest.raises(AircraftConfigError, match=match):
        load_aircraft(_write(tmp_path, src.replace(old, new, 1)))


def test_the_optional_load_factor_limit_is_read(tmp_path):
    """``[limits] dnz_max_g`` (margins plan's amplitude cap) is optional: absent in the packaged files, read where
    given, refused when not positive."""
    assert load_aircraft("lca-like", ADIR).dnz_max_g is None
    src = (ADIR / "lca-like.toml").read_text()
    assert load_aircraft(_write(tmp_path, src + "\n[limits]\ndnz_max_g = 2.5\n")).dnz_max_g == 2.5
    with pytest.raises(AircraftConfigError, match=r"limits\.dnz_max_g"):
        load_aircraft(_write(tmp_path, src + "\n[limits]\ndnz_max_g = -1\n"))

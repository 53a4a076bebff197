"""Aircraft loader: the committed definition is valid and errors name the key."""
from pathlib import Path

import pytest

from pipeline.model.aircraft import AircraftConfigError, load_aircraft

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"


def test_lca_like_loads_and_is_unstable():
    ac = load_aircraft("lca-like", ADIR)
    assert ac.sample_rate_hz == 80.0 and ac.delay_s == 0.008 and ac.nz_offset_m == 3.485
    assert len(ac.actuator.den) >= 3  # at least second order
    for gd in (False, True):
        t = ac.models[ac.config(gd)]
        for m in t.mach:
            for h in t.alt_ft:
                sp = t.at(m, h)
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


def test_not_found():
    with pytest.raises(AircraftConfigError, match="not found"):
        load_aircraft("no-such-aircraft", ADIR)

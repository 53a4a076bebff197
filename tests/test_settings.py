"""Run settings file: the committed defaults are the paper's; errors name file and key."""
from pathlib import Path

import pytest

from pipeline.settings import RunConfigError, load_run_config
from pipeline.run import RunConfig

ROOT = Path(__file__).resolve().parents[1]


def test_committed_settings_are_the_defaults():
    assert load_run_config(ROOT / "configs" / "methods.toml") == RunConfig()


def test_settings_override_the_defaults(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text('[methods]\nq_cutoff_db = -30\n[methods.spectrum]\nband_hz = [0.2, 4.0]\nmethod = "czt"\n'
                 '[methods.zone]\nshape = "ellipse"\n[segments]\npost_s = 12.0\n[run]\nreplay = false\n')
    c = load_run_config(p)
    assert c.methods.q_cutoff_db == -30.0 and c.methods.nz_cutoff_db == -20.0
    assert c.methods.spectrum.band_hz == (0.2, 4.0) and c.methods.spectrum.method == "czt"
    assert c.methods.zone.shape == "ellipse" and c.methods.zone.gain_db == 6.0
    assert c.segments.post_s == 12.0 and c.replay is False


@pytest.mark.parametrize("text,match", [
    ("[methods]\nq_cutof_db = -30\n", r"m\.toml.*q_cutof_db"),
    ("[methods]\nq_cutoff_db = \"low\"\n", r"methods\.q_cutoff_db"),
    ("[methods.zone]\nshape = \"square\"\n", r"methods\.zone\.shape"),
    ("[methods.spectrum]\nband_hz = [5.0, 1.0]\n", r"band_hz"),
    ("[method]\n", r"unknown table"),
    ("[run]\nmethods = 1\n", r"\[run\]: methods"),
    ("[segments]\npre_s = true\n", r"segments\.pre_s"),
])
def test_bad_settings_name_file_and_key(tmp_path, text, match):
    p = tmp_path / "m.toml"
    p.write_text(text)
    with pytest.raises(RunConfigError, match=match):
        load_run_config(p)


def test_missing_explicit_file(tmp_path):
    with pytest.raises(RunConfigError, match="not found"):
        load_run_config(tmp_path / "nope.toml")

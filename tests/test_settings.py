"""Run settings: one typed object from one TOML file; the committed file is the defaults; errors name
file and key (with a hint); the quality grading and Method III use the same cut-offs."""
from pathlib import Path

import pytest

from pipeline.errors import SettingsError
from pipeline.settings import Settings, default_toml, load_settings, with_overrides_dir

ROOT = Path(__file__).resolve().parents[1]


def test_committed_settings_are_the_defaults_and_generated_from_the_model():
    assert load_settings(ROOT / "configs" / "methods.toml") == Settings()
    assert load_settings() == Settings()  # the packaged copy
    # the committed file is exactly what the model documents (it cannot drift from the code)
    assert (ROOT / "configs" / "methods.toml").read_text() == default_toml()


def test_settings_override_the_defaults(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text('[methods]\nq_cutoff_db = -30\n[methods.spectrum]\nband_hz = [0.2, 4.0]\nmethod = "czt"\n'
                 '[methods.zone]\nshape = "ellipse"\n[segments]\npost_s = 12.0\n[run]\nreplay = false\n'
                 'overrides_dir = "ov"\n[quality]\nf_pc_hz = 2.5\n[report]\npdf = false\n')
    c = load_settings(p)
    assert c.methods.q_cutoff_db == -30.0 and c.methods.nz_cutoff_db == -20.0
    assert c.methods.spectrum.band_hz == (0.2, 4.0) and c.methods.spectrum.method == "czt"
    assert c.methods.zone.shape == "ellipse" and c.methods.zone.gain_db == 6.0
    assert c.segments.post_s == 12.0 and c.run.replay is False
    assert c.quality.f_pc_hz == 2.5 and c.report.pdf is False
    assert c.run.overrides_dir == tmp_path / "ov"  # relative to the settings file, not the current directory
    assert with_overrides_dir(c, tmp_path / "x").run.overrides_dir == tmp_path / "x"


@pytest.mark.parametrize("text,match", [
    ("[methods]\nq_cutof_db = -30\n", r"m\.toml: unknown key 'methods\.q_cutof_db' \(did you mean 'methods\.q_cutoff_db'\?\)"),
    ("[methods]\nq_cutoff_db = \"low\"\n", r"m\.toml: 'methods\.q_cutoff_db': .*number.*'low'"),
    ("[methods.zone]\nshape = \"square\"\n", r"'methods\.zone\.shape'"),
    ("[methods.spectrum]\nband_hz = [5.0, 1.0]\n", r"band_hz"),
    ("[methods.zone]\ngain_db = -6.0\n", r"'methods\.zone\.gain_db': .*greater than 0"),
    ("[method]\n", r"unknown table \[method\] \(did you mean 'methods'\?\)"),
    ("[run]\nmethods = 1\n", r"unknown key 'run\.methods'"),
    ("[segments]\npre_s = true\n", r"'segments\.pre_s': .*number.*True"),
    ("[segments]\nmin_pulse_s = 3.0\n", r"min_pulse_s .* must not exceed max_pulse_s"),
    ("[report]\nfigure_dpi = 1.5\n", r"'report\.figure_dpi'"),
    ("[quality\n", r"not valid TOML"),
    # a NaN requirement used to clear every test point ("≥ nan dB"); nan / inf reach no key, signs are checked
    ("[requirement]\npm_deg_min = nan\n", r"'requirement\.pm_deg_min': input should be a finite number"),
    ("[requirement]\ngm_db_min = inf\n", r"'requirement\.gm_db_min': input should be a finite number"),
    ("[requirement]\ngm_lower_db_max = 6.0\n", r"'requirement\.gm_lower_db_max': .*less than or equal to 0"),
    ("[requirement]\ngm_db_min = -6.0\n", r"'requirement\.gm_db_min': .*greater than or equal to 0"),
    ("[data]\nq_max_dps = nan\n", r"'data\.q_max_dps': input should be a finite number"),
    ("[data]\nsign_min_corr = 2.0\n", r"'data\.sign_min_corr'"),
])
def test_bad_settings_name_file_and_key(tmp_path, text, match):
    p = tmp_path / "m.toml"
    p.write_text(text)
    with pytest.raises(SettingsError, match=match) as exc:
        load_settings(p)
    assert exc.value.exit_code == 2 and exc.value.file == str(p)


def test_missing_explicit_file(tmp_path):
    with pytest.raises(SettingsError, match="not found"):
        load_settings(tmp_path / "nope.toml")


def test_quality_statements_and_method_iii_use_the_same_cut_offs(campaign_dir, run8, tmp_path):
    """Changed cut-offs change the quality section's bins and Method III's bins alike (they used to
    disagree: the quality grading had cut-offs of its own)."""
    from pipeline.run import run_flight

    p = tmp_path / "m.toml"
    p.write_text("[methods]\nq_cutoff_db = -20.0\nnz_cutoff_db = -12.0\n[run]\nreplay = false\n")
    counts = {}
    for name, settings in (("default", None), ("changed", load_settings(p))):
        o = run8 if settings is None else run_flight(8, data_dir=campaign_dir, out_dir=tmp_path / name,
                                                     aircraft_dir=ROOT / "configs" / "aircraft", settings=settings,
                                                     report=False)
        for s in o.results.segments:
            fit = s.estimate("flight", "III").fit
            spectra = s.source_data("flight").spectra
            assert fit is not None
            assert s.quality.n_q_bins == fit.n_q == sum(spectra.q_bins)
            assert s.quality.n_nz_bins == fit.n_nz == sum(spectra.nz_bins)
            assert s.quality.q_mask == spectra.q_bins and s.quality.nz_mask == spectra.nz_bins
            counts[name, s.segment.name] = (fit.n_q, fit.n_nz)
    names = {k[1] for k in counts}
    # the changed cut-offs select fewer bins on every segment
    assert all(counts["changed", n][0] < counts["default", n][0] for n in names)
    assert all(counts["changed", n][1] < counts["default", n][1] for n in names)

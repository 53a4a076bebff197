"""``margins plan`` on the command line: the default campaign's test points, an aircraft file, the campaign's own
noise, byte-identical plan.csv, and every bad input a one-line error with exit 2."""
import csv
import json
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.sim.campaign import load_campaign

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
COLUMNS = ["mach", "alt_ft", "gear_down", "pulse_width_s", "amplitude", "n", "gm_db", "gm_lower_db", "pm_deg",
           "gm_db_half", "gm_lower_db_half", "pm_deg_half", "noise_source"]


def _points(path: Path, segments) -> Path:
    """A points file of the default campaign's test points (configs/campaign/default.toml)."""
    rows = ["mach,alt_ft,gear_down"] + [f"{s['mach']},{s['alt_ft']},{str(s['gear_down']).lower()}" for s in segments]
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.fixture
def coarse(tmp_path) -> Path:
    """Settings with coarse pulse widths (the rule unchanged, the test faster)."""
    p = tmp_path / "coarse.toml"
    p.write_text("[plan]\npulse_step_s = 0.5\n")
    return p


def _plan(*args) -> list[str]:
    return ["plan", "--aircraft-dir", str(ADIR), *map(str, args)]


def test_the_default_campaigns_points_give_a_card_each_and_a_byte_identical_csv(tmp_path, coarse, capsys):
    segs = load_campaign()["segment"][:3]
    pts = _points(tmp_path / "points.csv", segs)
    assert main(_plan("--aircraft", "lca-like", "--points", pts, "--out", tmp_path / "a", "--config", coarse,
                      "--no-report")) == 0
    out = capsys.readouterr().out
    assert out.count("test point ") == 3 and "expected 95 % half-widths" in out
    assert out.rstrip().splitlines()[-1] == f"plan: 3 test points -> {tmp_path / 'a' / 'plan.csv'}"
    rows = list(csv.DictReader((tmp_path / "a" / "plan.csv").open()))
    assert list(rows[0]) == COLUMNS and len(rows) == 9 and [r["n"] for r in rows[:3]] == ["1", "2", "3"]
    assert [(r["mach"], r["alt_ft"], r["gear_down"]) for r in rows[::3]] == [
        (f"{s['mach']:.3f}", f"{s['alt_ft']:.0f}", str(s["gear_down"]).lower()) for s in segs]
    for r in rows:
        assert r["noise_source"] == "default" and float(r["pm_deg_half"]) > 0 and float(r["amplitude"]) > 0
        assert 0.5 <= float(r["pulse_width_s"]) <= 2.0
    for a, b in zip(rows[::3], rows[2::3]):  # three manoeuvres fused are narrower than one
        assert float(b["pm_deg_half"]) < float(a["pm_deg_half"]) and float(b["gm_db_half"]) < float(a["gm_db_half"])
    assert main(_plan("--aircraft", "lca-like", "--points", pts, "--out", tmp_path / "b", "--config", coarse,
                      "--no-report", "-q")) == 0
    assert capsys.readouterr().out == ""
    assert (tmp_path / "a" / "plan.csv").read_bytes() == (tmp_path / "b" / "plan.csv").read_bytes()


def test_an_aircraft_files_load_factor_limit_caps_the_amplitude(tmp_path, coarse, capsys):
    (tmp_path / "ac").mkdir()
    (tmp_path / "ac" / "mine.toml").write_text((ADIR / "lca-like.toml").read_text() + "\n[limits]\ndnz_max_g = 0.5\n")
    pts = _points(tmp_path / "p.csv", load_campaign()["segment"][8:9])
    assert main(["plan", "--aircraft-dir", str(tmp_path / "ac"), "--aircraft", "mine", "--points", str(pts),
                 "--out", str(tmp_path / "o"), "--config", str(coarse), "--no-report"]) == 0
    out = capsys.readouterr().out
    assert "the largest within the Nz limit ±0.5 g of the aircraft file's [limits] dnz_max_g (mine.toml)" in out


def test_the_campaigns_own_noise_is_used_where_near(tmp_path, coarse, capsys):
    seg = load_campaign()["segment"][8]  # F8_seg3
    f = [0.05, 1.0, 6.0]
    (tmp_path / "res").mkdir()
    (tmp_path / "res" / "noise.json").write_text(json.dumps([{
        "flight": 8, "segment": "F8_seg3", "mach": seg["mach"], "alt_ft": seg["alt_ft"], "gear_down": False,
        "f_hz": f, "s_qq": [4e-4] * 3, "s_nn": [2e-5] * 3, "s_qn_re": [0.0] * 3, "s_qn_im": [0.0] * 3}]))
    pts = tmp_path / "p.csv"
    pts.write_text(f"mach,alt_ft,gear_down\n{seg['mach']},{seg['alt_ft']},false\n{seg['mach']},{seg['alt_ft']},true\n")
    assert main(_plan("--aircraft", "lca-like", "--points", pts, "--out", tmp_path / "o", "--config", coarse,
                      "--noise-from", tmp_path / "res", "--no-report")) == 0
    out = capsys.readouterr().out
    assert "noise: measured at F8_seg3" in out and "noise: default: no measured test point within" in out
    rows = list(csv.DictReader((tmp_path / "o" / "plan.csv").open()))
    assert [r["noise_source"] for r in rows] == ["measured: F8_seg3"] * 3 + ["default"] * 3


@pytest.mark.parametrize("text, words", [
    ("mach,gear_down\n0.5,false\n", "missing column 'alt_ft'"),
    ("mach,alt_ft,gear_down\n0.5,10000,false\n0.4,high,true\n", "row 3, column 'alt_ft': 'high' is not a number"),
    ("mach,alt_ft,gear_down,amplitude\n0.5,10000,false,-2\n", "row 2, column 'amplitude': '-2' is not a positive"),
])
def test_a_bad_points_file_exits_2_naming_file_row_and_column(tmp_path, capsys, text, words):
    pts = tmp_path / "points.csv"
    pts.write_text(text)
    assert main(_plan("--aircraft", "lca-like", "--points", pts, "--out", tmp_path / "o")) == 2
    err = capsys.readouterr().err
    assert err == f"margins plan: {pts}: {words}" + err.split(words, 1)[1] and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


def test_bad_inputs_are_usage_errors(tmp_path, capsys):
    pts = _points(tmp_path / "p.csv", load_campaign()["segment"][:1])
    cases = [
        (_plan("--aircraft", "../lca-like", "--points", pts, "--out", tmp_path / "o"), "not an aircraft name"),
        (_plan("--aircraft", "nosuch", "--points", pts, "--out", tmp_path / "o"), "nosuch.toml: aircraft definition not found"),
        (_plan("--aircraft", "lca-like", "--points", tmp_path / "none.csv", "--out", tmp_path / "o"), "none.csv: cannot read"),
        (_plan("--aircraft", "lca-like", "--points", pts, "--out", tmp_path / "o", "--noise-from", tmp_path / "x"),
         "--noise-from is not a directory"),
        (_plan("--aircraft", "lca-like", "--points", pts, "--out", pts), "output directory is a file"),
        (_plan("--aircraft", "lca-like", "--points", pts), "the following arguments are required: --out"),
    ]
    bad = tmp_path / "bad.toml"
    bad.write_text("[plan]\ndnz_max_g = -1\n")
    cases.append((_plan("--aircraft", "lca-like", "--points", pts, "--out", tmp_path / "o", "--config", bad),
                  "plan.dnz_max_g"))
    for argv, words in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err, (argv, err)
    assert not (tmp_path / "o").exists()


def test_help(capsys):
    assert main(["plan", "--help"]) == 0
    out = capsys.readouterr().out
    for opt in ("--aircraft-dir", "--aircraft", "--points", "--noise-from", "--out", "--config", "--no-report",
                "exit codes"):
        assert opt in out
    assert main(["--help"]) == 0 and "plan" in capsys.readouterr().out


@pytest.mark.slow
def test_every_point_of_the_default_campaign_with_the_html_and_pdf_cards(tmp_path, capsys):
    """The whole default campaign (12 points), the packaged aircraft (no --aircraft-dir), the default settings:
    plan.csv, plan.html and plan.pdf; the cards print the CSV's numbers."""
    segs = load_campaign()["segment"]
    pts = _points(tmp_path / "points.csv", segs)
    assert main(["plan", "--aircraft", "lca-like", "--points", str(pts), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert out.count("test point ") == 12 and out.rstrip().endswith("plan.pdf")
    rows = list(csv.DictReader((tmp_path / "o" / "plan.csv").open()))
    assert len(rows) == 36
    html = (tmp_path / "o" / "plan.html").read_text()
    for r in rows:
        assert f"<td>{r['pulse_width_s']}</td><td>{r['amplitude']}</td>" in html
    assert (tmp_path / "o" / "plan.pdf").read_bytes()[:5] == b"%PDF-"


def test_an_aircraft_file_built_by_from_jsbsim(tmp_path, capsys):
    """configs/aircraft/f16.toml (margins aircraft from-jsbsim, with the general Nz tables) at points of its
    envelope, a manoeuvre given at one.  Its tables have no physical angle-of-attack realisation (they hold the
    elevon responses): the default noise leaves the turbulence out and says so."""
    pts = tmp_path / "f16.csv"
    pts.write_text("mach,alt_ft,gear_down,pulse_width_s,amplitude\n0.5,10000,false,,\n0.6,15000,false,1.0,0.5\n"
                   "0.35,5000,true,,\n")
    assert main(_plan("--aircraft", "f16", "--points", pts, "--out", tmp_path / "o", "--no-report")) == 0
    rows = list(csv.DictReader((tmp_path / "o" / "plan.csv").open()))
    assert len(rows) == 9 and all(float(r["pm_deg_half"]) > 0 for r in rows)
    assert (rows[3]["pulse_width_s"], rows[3]["amplitude"]) == ("1.000", "0.500")
    out = capsys.readouterr().out
    assert "given in the points file" in out
    assert out.count("noise: default (no turbulence): the design table has no physical angle-of-attack") == 3
    assert {r["noise_source"] for r in rows} == {"default (no turbulence)"}

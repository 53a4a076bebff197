"""Building an evidence pack: its layout and manifest, a deterministic zip (two packs of the same inputs
are byte-identical), no absolute path inside, the key pair of ``margins keygen``, the command line."""
import json
import re
import stat
import zipfile
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.evidence import layout
from pipeline.evidence.layout import MANIFEST, SIGNATURE
from pipeline.evidence.pack import build_pack
from pipeline.evidence.signing import keygen
from pipeline.evidence.zipio import zip_date
from pipeline.errors import UsageError
from pipeline.results.io import read_results
from pipeline.trace import SHORT, input_hash

ROOT = Path(__file__).resolve().parents[2]
ADIR = ROOT / "configs" / "aircraft"
CONFIGS = ["--config", str(ROOT / "configs" / "methods.toml"), "--aircraft-dir", str(ADIR),
           "--overrides-dir", str(ROOT / "configs" / "segments")]


def _names(p):
    with zipfile.ZipFile(p) as zf:
        return [i.filename for i in zf.infolist()]


def check_layout(path: Path, flight: int, *, signed: bool) -> None:
    """Every file of the pack is one of the layout's (:mod:`pipeline.evidence.layout`), its README's table lists
    exactly the layout's files the pack holds, in order, and every file always there is."""
    names = _names(path)
    outside = [n for n in names if layout.file_of(n, flight) is None]
    assert not outside, f"files of the pack not in the layout: {outside}"
    listed = layout.listed(flight, [n for n in names if n not in (layout.README, *layout.OWN)], signed=signed)
    with zipfile.ZipFile(path) as zf:
        rows = re.findall(r"^\| `([^`]+)` \|", zf.read(layout.README).decode("utf-8"), flags=re.M)
    assert rows == [f.name(flight) for f in listed]
    assert all(any(f.holds(n, flight) for f in listed) for n in names)  # every file has its row
    for f in layout.FILES:  # and every file always there is (the override file: when there is one)
        if f.when == layout.ALWAYS and f.shown != f"{layout.OVERRIDES_DIR}/":
            assert any(f.holds(n, flight) for n in names), f.shown
    assert (layout.SIGNATURE in names) == signed


def test_pack_layout_and_manifest(pack, tmp_path):
    names = _names(pack.path)
    assert names == sorted(names)
    for n in ("README.md", MANIFEST, "results/margins.csv", "results/results.json", "results/results.schema.json",
              "inputs/flight_010.parquet", "inputs/aircraft/lca-like.toml", "inputs/settings.toml",
              "environment/software.json", "environment/requirements.lock", "environment/platform.json",
              "source/pipeline/cli.py", "source/pipeline/run.py", "source/pipeline/evidence/pack.py",
              "source/pipeline/templates/report.html.j2", "source/pipeline/configs/methods.toml",
              "source/pipeline/configs/aircraft/lca-like.toml", "source/pipeline/results/results.schema.json"):
        assert n in names, n
    assert SIGNATURE not in names and not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    check_layout(pack.path, 10, signed=False)
    with zipfile.ZipFile(pack.path) as zf:
        man = json.loads(zf.read(MANIFEST))
        assert sorted(man["files"]) == sorted(set(names) - {MANIFEST})
        assert zf.read(MANIFEST).decode() == json.dumps(man, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
        for i in zf.infolist():
            assert i.date_time == zip_date() and (i.external_attr >> 16) == 0o100644, i.filename
            assert not i.filename.startswith("/") and ".." not in i.filename.split("/")
        lock = zf.read("environment/requirements.lock").decode()
        assert "numpy==" in lock and "scipy==" in lock and "pydantic==" in lock
        assert json.loads(zf.read("environment/software.json"))["version"] == man["software"]["version"]
        zf.extract("results/results.json", tmp_path)
        text = {n: zf.read(n).decode() for n in ("results/results.json", "results/margins.csv", "README.md")}
    res = read_results(tmp_path / "results" / "results.json")
    assert pack.path.name == f"flight_010_{input_hash(res)[:SHORT]}.zip"
    assert man["input_hash"] == input_hash(res)
    p = res.provenance
    # files by their names (the settings by the name of the file packed as inputs/settings.toml): no path
    assert (p.input.path, p.aircraft_file.path, p.settings_file.path) == (
        "flight_010.parquet", "lca-like.toml", "methods.toml")
    assert res.settings.run.overrides_dir is None  # a place, not recorded (the override file is, by name)
    for n, t in text.items():  # no absolute path: neither the staging directory nor the data's
        assert "/tmp" not in t and str(ROOT) not in t, n


def test_two_packs_of_the_same_inputs_are_byte_identical(pack, campaign_dir, tmp_path):
    # the session's pack and one built now, of the same inputs (the source is packed too: an edit of the checkout
    # during the test run would rightly change the pack)
    a, b = pack, build_pack(10, data_dir=campaign_dir, out_dir=tmp_path / "b", aircraft_dir=ADIR, report=False)
    assert a.path.name == b.path.name
    assert a.path.read_bytes() == b.path.read_bytes() and a.sha256 == b.sha256


def test_no_inputs_pack_holds_the_log_hash_only(no_inputs_pack, campaign_dir):
    import hashlib

    names = _names(no_inputs_pack.path)
    assert "inputs/flight_010.parquet" not in names
    with zipfile.ZipFile(no_inputs_pack.path) as zf:
        ref = json.loads(zf.read("inputs/flight_010.parquet.json"))
        assert "--no-inputs" in zf.read("README.md").decode()
    log = (campaign_dir / "flight_010.parquet").read_bytes()
    assert (ref["sha256"], ref["size"]) == (hashlib.sha256(log).hexdigest(), len(log))
    check_layout(no_inputs_pack.path, 10, signed=False)  # the README lists the log's hash, not the log


def test_signed_pack_has_the_signature_and_names_the_key(signed_pack, keys):
    from pipeline.evidence.signing import fingerprint, load_public_key

    with zipfile.ZipFile(signed_pack.path) as zf:
        assert SIGNATURE in zf.namelist()
        assert json.loads(zf.read(MANIFEST))["signed_by"] == fingerprint(load_public_key(keys[1]))
    check_layout(signed_pack.path, 10, signed=True)


def test_keygen_writes_a_private_key_only_its_owner_reads_and_never_overwrites(tmp_path):
    assert main(["keygen", "--out", str(tmp_path / "k")]) == 0
    key, pub = tmp_path / "k" / "signing.key", tmp_path / "k" / "signing.pub"
    assert stat.S_IMODE(key.stat().st_mode) == 0o600 and stat.S_IMODE(pub.stat().st_mode) == 0o644
    assert b"PRIVATE KEY" in key.read_bytes() and b"PUBLIC KEY" in pub.read_bytes()
    before = key.read_bytes()
    with pytest.raises(UsageError, match="never overwritten"):
        keygen(tmp_path / "k")
    assert main(["keygen", "--out", str(tmp_path / "k")]) == 2 and key.read_bytes() == before


def test_evidence_refuses_a_missing_log_and_an_unusable_key(campaign_dir, tmp_path, capsys):
    assert main(["evidence", "--flight", "99", "--data", str(campaign_dir), "--out", str(tmp_path)]) == 2
    (tmp_path / "bad.key").write_text("not a key")
    assert main(["evidence", "--flight", "10", "--data", str(campaign_dir), "--out", str(tmp_path),
                 "--sign", str(tmp_path / "bad.key")]) == 2
    err = capsys.readouterr().err
    assert "flight_099.parquet: no such flight log" in err and "bad.key: not a usable private key" in err
    assert not list(tmp_path.glob("*.zip"))


def _cli_pack(campaign_dir, out, key, capsys):
    assert main(["-q", "evidence", "--flight", "10", "--data", str(campaign_dir), "--out", out, *CONFIGS,
                 "--sign", str(key)]) == 0
    sha, path = capsys.readouterr().out.split()
    return sha, Path(path)


@pytest.fixture
def cli_packs(campaign_dir, tmp_path, keys, capsys, monkeypatch):
    """Two full packs of flight 10 from the command line with the repository's configs (as `make evidence`), the
    report with its PDF, signed, back to back, run from an unrelated current directory (nothing depends on it):
    ``[(printed sha256, path relative to it), …]``."""
    monkeypatch.chdir(tmp_path)
    return [_cli_pack(campaign_dir, f"ev{k}", keys[0], capsys) for k in range(2)]


@pytest.mark.slow
def test_full_packs_from_the_command_line_print_their_sha256_verify_and_are_byte_identical(cli_packs, keys, capsys):
    import hashlib

    (sha, p), (sha1, p1) = cli_packs
    assert sha == hashlib.sha256(p.read_bytes()).hexdigest() and p.parent == Path("ev0")
    names = _names(p)
    assert {"results/report.html", "results/report.pdf", SIGNATURE} <= set(names)
    assert any(n.startswith("results/figures/") and n.endswith(".png") for n in names)
    check_layout(p, 10, signed=True)  # the report's rows too
    assert main(["verify", str(p), "--pubkey", str(keys[1])]) == 0
    out = capsys.readouterr().out
    assert "VERIFIED." in out and "signature: valid" in out and "bit for bit" in out
    # the second, with the PDF: the same bytes
    p0, sha0 = p, sha
    assert p0.name == p1.name
    with zipfile.ZipFile(p0) as a, zipfile.ZipFile(p1) as b:
        differ = [n for n in a.namelist() if n != MANIFEST and a.read(n) != b.read(n)]
    assert differ == [] and sha0 == sha1 and p0.read_bytes() == p1.read_bytes()


@pytest.mark.slow
def test_packs_without_pdf_are_byte_identical(campaign_dir, tmp_path):
    # figures and HTML, no PDF ([report] pdf = false): byte-identical whatever the PDF writer does
    cfg = tmp_path / "nopdf.toml"
    cfg.write_text("[report]\npdf = false\n")
    a, b = (build_pack(10, data_dir=campaign_dir, out_dir=tmp_path / d, aircraft_dir=ADIR, config=cfg)
            for d in ("a", "b"))
    assert "results/report.html" in _names(a.path) and "results/report.pdf" not in _names(a.path)
    assert a.path.read_bytes() == b.path.read_bytes()


def test_evidence_all_builds_one_pack_per_flight(campaign_dir, tmp_path, capsys, monkeypatch):
    # --all: every flight of DIR (two of them here, copied), the command's own loop; report left out for speed
    import shutil

    import pipeline.evidence.pack as pk

    data = tmp_path / "data"
    data.mkdir()
    for n in (10,):
        shutil.copy(campaign_dir / f"flight_{n:03d}.parquet", data)
    shutil.copy(campaign_dir / "flight_010.parquet", data / "flight_011.parquet")  # names flight 10 inside: fails
    real = pk.build_pack
    monkeypatch.setattr(pk, "build_pack", lambda *a, **kw: real(*a, **{**kw, "report": False}))
    code = main(["-q", "evidence", "--all", "--data", str(data), "--out", str(tmp_path / "ev"), "--aircraft-dir",
                 str(ADIR)])
    cap = capsys.readouterr()
    assert code == 1 and "flight 11:" in cap.err
    assert len(cap.out.split()) == 2 and Path(cap.out.split()[1]).name.startswith("flight_010_")

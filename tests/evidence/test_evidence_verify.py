"""``margins verify``: a pack verifies (bit for bit here); one altered byte in any packed file, a removed or an
added file is named; a rewritten manifest fails the signature check; a ``--no-inputs`` pack verifies its hashes,
says it cannot re-run without the log and re-runs with ``--data``; the tolerance when the environment differs."""
import json
import zipfile
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.evidence import rerun
from pipeline.evidence.layout import MANIFEST, SIGNATURE
from pipeline.evidence.verify import verify_pack

ADIR = Path(__file__).resolve().parents[2] / "configs" / "aircraft"


def flip_byte(data: bytes, at: int | None = None) -> bytes:
    """``data`` with one bit of one byte (the middle one by default) changed."""
    k = len(data) // 2 if at is None else at
    return data[:k] + bytes([data[k] ^ 0x01]) + data[k + 1:]


def _text(res) -> str:
    return "\n".join(res.lines())


def _failed(res) -> str:
    return "\n".join(line for line in res.lines() if line.startswith("FAILED"))


def _fresh(campaign_dir, out, **kw):
    # a pack made just now: the session's packs may predate an edit of the source by someone else (a checkout
    # being worked on), and verify would then rightly compare within the tolerance, not bit for bit
    from pipeline.evidence.pack import build_pack

    return build_pack(10, data_dir=campaign_dir, out_dir=out, aircraft_dir=ADIR, report=False, **kw)


def test_a_pack_verifies_bit_for_bit(campaign_dir, tmp_path, capsys):
    pack = _fresh(campaign_dir, tmp_path)
    assert main(["verify", str(pack.path)]) == 0
    out = capsys.readouterr().out
    assert "VERIFIED." in out and "NOT VERIFIED" not in out
    assert "match MANIFEST.json" in out and "reproduced bit for bit" in out and "not signed" in out
    assert pack.sha256 in out


@pytest.mark.parametrize("name", ["results/margins.csv", "results/results.json", "results/results.schema.json",
                                  "inputs/flight_010.parquet", "inputs/aircraft/lca-like.toml",
                                  "inputs/settings.toml", "environment/requirements.lock",
                                  "environment/platform.json", "source/pipeline/estimate/margins/classical.py", "README.md"])
def test_one_altered_byte_fails_and_names_the_file(pack, rewrite, name):
    with zipfile.ZipFile(pack.path) as zf:
        data = zf.read(name)
    res = verify_pack(rewrite(pack.path, change={name: flip_byte(data)}))
    assert not res.ok
    assert f"FAILED: {name}: differs from MANIFEST.json" in _failed(res)
    assert _failed(res).count("FAILED") == 1  # that file only
    assert "re-run: not done" in _text(res)


def test_every_packed_file_is_covered_by_the_manifest(pack):
    # the test above alters a sample; every other file is hashed the same way (all of them are in the manifest)
    with zipfile.ZipFile(pack.path) as zf:
        names = set(zf.namelist()) - {MANIFEST}
        assert set(json.loads(zf.read(MANIFEST))["files"]) == names


def test_one_altered_byte_in_the_zip_itself_names_the_file(pack, tmp_path):
    # a byte of the compressed data, not rewritten through zipfile: the entry cannot be read back (CRC)
    raw = bytearray(pack.path.read_bytes())
    with zipfile.ZipFile(pack.path) as zf:
        info = zf.getinfo("inputs/settings.toml")
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    raw[start + info.compress_size // 2] ^= 0x01
    bad = tmp_path / pack.path.name
    bad.write_bytes(bytes(raw))
    res = verify_pack(bad)
    assert not res.ok and "FAILED: inputs/settings.toml: " in _failed(res)


def test_a_removed_and_an_added_file_are_named(pack, rewrite):
    res = verify_pack(rewrite(pack.path, remove={"inputs/settings.toml"}, add={"results/extra.txt": b"x\n"}))
    assert not res.ok
    assert "inputs/settings.toml: is missing" in _failed(res) and "results/extra.txt: is extra" in _failed(res)


def test_a_removed_manifest_is_not_a_pack(pack, rewrite):
    res = verify_pack(rewrite(pack.path, remove={MANIFEST}))
    assert not res.ok and "no MANIFEST.json" in _failed(res)


def _rewrite_with_manifest(pack, rewrite, name: str):
    """Alter ``name`` and rewrite MANIFEST.json to match, as whoever altered it could."""
    import hashlib

    with zipfile.ZipFile(pack.path) as zf:
        data, man = flip_byte(zf.read(name)), json.loads(zf.read(MANIFEST))
    man["files"][name] = {"sha256": hashlib.sha256(data).hexdigest(), "size": len(data)}
    return rewrite(pack.path, change={name: data, MANIFEST: json.dumps(man, indent=1, sort_keys=True).encode()})


def test_a_file_and_manifest_both_rewritten_fail_the_signature(signed_pack, rewrite, keys):
    bad = _rewrite_with_manifest(signed_pack, rewrite, "inputs/settings.toml")
    res = verify_pack(bad, pubkey=keys[1])
    assert not res.ok and "the signature does not match" in _failed(res)
    assert "files: all" in _text(res)  # the hashes alone pass: the manifest was rewritten
    assert main(["verify", str(bad), "--pubkey", str(keys[1])]) == 1


def test_a_removed_signature_fails(signed_pack, rewrite, keys):
    res = verify_pack(rewrite(signed_pack.path, remove={SIGNATURE}))
    assert not res.ok and "MANIFEST.sig is missing: the signature was removed" in _failed(res)


def test_an_unsigned_pack_fails_with_pubkey(pack, keys):
    res = verify_pack(pack.path, pubkey=keys[1], rerun=False)
    assert not res.ok and "the pack is not signed" in _failed(res)


def test_a_signature_by_another_key_fails(signed_pack, tmp_path):
    from pipeline.evidence.signing import keygen

    _, other, _ = keygen(tmp_path / "other")
    res = verify_pack(signed_pack.path, pubkey=other, rerun=False)
    assert not res.ok and "the signature does not match" in _failed(res)


def test_a_signed_pack_verifies_with_its_key_and_says_when_it_could_not_check(signed_pack, keys):
    res = verify_pack(signed_pack.path, pubkey=keys[1], rerun=False)
    assert res.ok and "signature: valid" in _text(res) and "not re-derived" in _text(res)
    res = verify_pack(signed_pack.path, rerun=False)
    assert res.ok and "NOT CHECKED: no --pubkey" in _text(res)


def test_rewritten_results_without_pubkey_fail_on_the_rerun(signed_pack, rewrite):
    # no --pubkey: the rewritten manifest is not caught by the signature, the re-run catches the altered number
    with zipfile.ZipFile(signed_pack.path) as zf:
        csv = zf.read("results/margins.csv").decode()
    line = csv.splitlines()[1].split(",")
    line[8] = repr(float(line[8]) + 0.5) if line[8] != "NaN" else "1.0"  # gm_db
    new = "\n".join([csv.splitlines()[0], ",".join(line), *csv.splitlines()[2:]]) + "\n"
    import hashlib

    man = json.loads(zipfile.ZipFile(signed_pack.path).read(MANIFEST))
    man["files"]["results/margins.csv"] = {"sha256": hashlib.sha256(new.encode()).hexdigest(), "size": len(new.encode())}
    bad = rewrite(signed_pack.path, change={"results/margins.csv": new.encode(),
                                            MANIFEST: json.dumps(man, indent=1, sort_keys=True).encode()})
    res = verify_pack(bad)
    assert not res.ok and "NOT CHECKED" in _text(res)
    assert "not reproduced: line 2 " in _failed(res) and "gm_db" in _failed(res)


def test_no_inputs_pack_verifies_its_hashes_and_needs_the_log_to_rerun(campaign_dir, tmp_path, capsys):
    no_inputs_pack = _fresh(campaign_dir, tmp_path / "p", no_inputs=True)
    assert main(["verify", str(no_inputs_pack.path)]) == 1
    out = capsys.readouterr().out
    assert "files: all" in out and "cannot re-run" in out and "--data DIR" in out
    assert main(["verify", str(no_inputs_pack.path), "--no-rerun"]) == 0
    # another log under the right name is refused
    import shutil

    (tmp_path / "d").mkdir()
    shutil.copy(campaign_dir / "flight_008.parquet", tmp_path / "d" / "flight_010.parquet")
    res = verify_pack(no_inputs_pack.path, data=tmp_path / "d")
    assert not res.ok and "is not this pack's flight log" in _failed(res)
    assert main(["verify", str(no_inputs_pack.path), "--data", str(campaign_dir)]) == 0
    assert "reproduced bit for bit" in capsys.readouterr().out


def test_another_environment_compares_within_the_tolerance(pack, monkeypatch):
    from pipeline.evidence import environment

    real = environment.platform_info
    monkeypatch.setattr(environment, "platform_info", lambda: {**real(), "python_version": "3.99.0"})
    res = verify_pack(pack.path)
    assert res.ok, _text(res)
    assert "platform python_version" in _text(res) and "within the tolerance" in _text(res)


def test_csv_comparison_rule():
    head = "segment,source,method,gm_db,status\n"
    a = (head + "S1,flight,I,6.5,ok\n").encode()
    near = (head + "S1,flight,I,6.5000001,ok\n").encode()
    far = (head + "S1,flight,I,6.6,ok\n").encode()
    word = (head + "S1,flight,I,6.5,too short\n").encode()
    assert rerun.compare_csv(a, a, exact=True).reproduced
    assert not rerun.compare_csv(a, near, exact=True).reproduced
    assert rerun.compare_csv(a, near, exact=False).reproduced
    c = rerun.compare_csv(a, far, exact=False)
    assert not c.reproduced and "line 2 (S1, flight, method I), gm_db: 6.5 in the pack, 6.6 in the re-run" in \
        c.differences[0]
    assert not rerun.compare_csv(a, word, exact=False).reproduced
    nan = (head + "S1,flight,I,NaN,ok\n").encode()
    assert rerun.compare_csv(nan, nan, exact=False).reproduced and not rerun.compare_csv(a, nan, exact=False).reproduced


# --------------------------------------------------------------------------- bounded (issue 24)

def _zero_member(pack, rewrite, name: str, size: int):
    """``name`` replaced by ``size`` zero bytes with its true SHA-256 and size in MANIFEST.json (no signature)."""
    import hashlib

    data = bytes(size)
    with zipfile.ZipFile(pack.path) as zf:
        man = json.loads(zf.read(MANIFEST))
    man["files"][name] = {"sha256": hashlib.sha256(data).hexdigest(), "size": size, "mode": "100644"}
    return rewrite(pack.path, change={name: data, MANIFEST: json.dumps(man).encode()})


def test_verify_is_bounded_by_its_limits(pack, rewrite):
    """A manifest of blanks, a member that unpacks past the member limit (its true hash listed) and a pack whose
    members declare more than the total limit are refused, each named, without reading past the limit (the
    issue's 1 GiB manifest peaked at 2 GiB of memory and said VERIFIED; here the limits are small, the rule the
    same)."""
    from pipeline.evidence.verify import Limits

    with zipfile.ZipFile(pack.path) as zf:
        man = zf.read(MANIFEST)
    blank = rewrite(pack.path, change={MANIFEST: man + b" " * (3 << 20)})
    res = verify_pack(blank, limits=Limits(manifest_mib=1.0), rerun=False)
    assert not res.ok and "MANIFEST.json: not a readable manifest (it declares" in _failed(res)
    bomb = _zero_member(pack, rewrite, "inputs/settings.toml", 3 << 20)
    res = verify_pack(bomb, limits=Limits(member_mib=1.0), rerun=False)
    assert not res.ok and "inputs/settings.toml: declares 3 MiB, more than 1 MiB (--max-member-mib)" in _failed(res)
    assert verify_pack(bomb, limits=Limits(member_mib=8.0), rerun=False).ok  # the limit raised: the hashes hold
    res = verify_pack(bomb, limits=Limits(total_mib=2.0), rerun=False)
    assert not res.ok and "more than 2 MiB (--max-total-mib): not read" in _failed(res)


def test_a_symlink_entry_or_a_changed_mode_is_refused(pack, rewrite, tmp_path):
    """Entry types and modes are covered: a symlink-type entry is refused, and a file whose mode differs from the
    one MANIFEST.json records (under the signature) fails."""
    with zipfile.ZipFile(pack.path) as zf:
        man = json.loads(zf.read(MANIFEST))
    assert all(v["mode"] == "100644" for v in man["files"].values())
    link = zipfile.ZipInfo("results/link")
    link.create_system, link.external_attr = 3, (0o120777 << 16)
    dst = tmp_path / "symlink.zip"
    with zipfile.ZipFile(pack.path) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            if info.filename == "inputs/settings.toml":
                info.external_attr = 0o100755 << 16  # made executable
            zout.writestr(info, zin.read(info.filename))
        zout.writestr(link, "/etc/passwd")
    res = verify_pack(dst, rerun=False)
    assert not res.ok
    assert "results/link: is a symbolic link, not a regular file: refused" in _failed(res)
    assert "inputs/settings.toml: has mode 100755; MANIFEST.json says 100644" in _failed(res)


def test_verify_limits_on_the_command_line(pack, capsys):
    assert main(["verify", str(pack.path), "--no-rerun", "--max-member-mib", "0.0001"]) == 1
    assert "(--max-member-mib)" in capsys.readouterr().out
    assert main(["verify", str(pack.path), "--no-rerun", "--max-total-mib", "nan"]) == 2

"""The report and its evidence pack name each other: ``margins run`` and then ``margins evidence`` of the same
inputs, from other working directories and with relative and absolute paths, write the pack the report names
(read from ``report.html``, and from ``report.pdf``'s text), and the renders are the same bytes (issue 25).

Flight 10 (one segment) of the session's campaign; the fast test writes no PDF (``[report] pdf = false``), the
slow one does."""
import re
import shutil
from pathlib import Path

import pytest

from pipeline.cli import main

ROOT = Path(__file__).resolve().parents[2]
FLIGHT = 10
PACK = re.compile(r"flight_010_[0-9a-f]{12}\.zip")


def _site(campaign_dir: Path, where: Path, *, pdf: bool) -> Path:
    """``where`` holding ``data/flight_010.parquet`` and a copy of the repository's ``configs/`` (without the PDF
    unless ``pdf``): the inputs, named relative to ``where`` or absolutely."""
    (where / "data").mkdir(parents=True)
    shutil.copy(campaign_dir / f"flight_{FLIGHT:03d}.parquet", where / "data")
    shutil.copytree(ROOT / "configs", where / "configs", ignore=shutil.ignore_patterns("campaign"))
    if not pdf:
        cfg = where / "configs" / "methods.toml"
        text = cfg.read_text(encoding="utf-8")
        assert re.search(r"(?m)^pdf = true", text)
        cfg.write_text(re.sub(r"(?m)^pdf = true", "pdf = false", text), encoding="utf-8")
    return where


def _configs(base: str) -> list[str]:
    return ["--config", f"{base}configs/methods.toml", "--aircraft-dir", f"{base}configs/aircraft",
            "--overrides-dir", f"{base}configs/segments"]


def _run(cwd: Path, base: str, out: str, monkeypatch) -> Path:
    """``margins run`` of flight 10 from ``cwd``, its inputs named under ``base`` ("" relative): the flight's dir."""
    monkeypatch.chdir(cwd)
    assert main(["-q", "run", "--flight", str(FLIGHT), "--data", f"{base}data", "--out", out, *_configs(base)]) == 0
    return Path(out if Path(out).is_absolute() else cwd / out) / f"flight_{FLIGHT:03d}"


def _evidence(cwd: Path, base: str, out: str, monkeypatch, capsys) -> Path:
    """``margins evidence`` of flight 10 from ``cwd``: the zip it wrote (as it prints it)."""
    monkeypatch.chdir(cwd)
    capsys.readouterr()
    assert main(["-q", "evidence", "--flight", str(FLIGHT), "--data", f"{base}data", "--out", out,
                 *_configs(base)]) == 0
    line = capsys.readouterr().out.split()
    assert len(line) == 2  # "<sha256>  <path>"
    return Path(line[1]) if Path(line[1]).is_absolute() else cwd / line[1]


def _named(html: Path) -> str:
    names = set(PACK.findall(html.read_text(encoding="utf-8")))
    assert len(names) == 1, names
    return names.pop()


def _member(zip_path: Path, name: str) -> bytes:
    import zipfile

    with zipfile.ZipFile(zip_path) as zf:
        return zf.read(name)


@pytest.mark.slow  # two runs and two packs: 8 s, too much for test-fast's minute
def test_run_and_evidence_from_other_directories_name_the_same_pack(campaign_dir, tmp_path, monkeypatch, capsys):
    a = _site(campaign_dir, tmp_path / "a", pdf=False)  # the inputs, named relative to a/
    b = _site(campaign_dir, tmp_path / "b" / "deeper", pdf=False)  # a second copy, named absolutely
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    rel = _run(a, "", "reports", monkeypatch)
    absolute = _run(elsewhere, f"{b}/", str(tmp_path / "abs-reports"), monkeypatch)
    # the same inputs (by content) from another directory, by other paths: the same document, byte for byte
    for f in ("report.html", "margins.csv", "results.json"):
        assert (rel / f).read_bytes() == (absolute / f).read_bytes(), f
    name = _named(rel / "report.html")
    assert f"SM-F010-{name[11:23]}" in (rel / "report.html").read_text(encoding="utf-8")
    # the pack, from a third directory: relative paths from a/, then absolute ones to the other copy
    for cwd, base, out in ((a, "", "evidence"), (elsewhere, f"{b}/", str(tmp_path / "abs-evidence"))):
        z = _evidence(cwd, base, out, monkeypatch, capsys)
        assert z.name == name and [p.name for p in z.parent.iterdir()] == [name]
        # ... whose report is the one the run wrote, byte for byte
        assert _member(z, "results/report.html") == (rel / "report.html").read_bytes()
        assert _member(z, "results/margins.csv") == (rel / "margins.csv").read_bytes()


@pytest.mark.slow
def test_the_pdf_names_the_pack_that_evidence_writes(campaign_dir, tmp_path, monkeypatch, capsys):
    from pypdf import PdfReader

    a = _site(campaign_dir, tmp_path / "a", pdf=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    run = _run(a, "", "reports", monkeypatch)
    text = " ".join((p.extract_text() or "") for p in PdfReader(str(run / "report.pdf")).pages[:1])
    in_pdf = set(PACK.findall(re.sub(r"\s+", "", text)))  # a long name may be broken across lines
    assert in_pdf == {_named(run / "report.html")}
    z = _evidence(elsewhere, f"{a}/", "evidence", monkeypatch, capsys)
    assert {z.name} == in_pdf
    for f in ("report.html", "report.pdf"):  # the pack holds the very report that names it
        assert _member(z, f"results/{f}") == (run / f).read_bytes(), f

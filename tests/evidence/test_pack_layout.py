"""The pack's layout (:mod:`pipeline.evidence.layout`) is the one list of its files: every file a pack holds is
one of the layout's, the README's table lists exactly the layout's files that the pack holds, in its order, and
the table of ``docs/evidence.md`` names the same files in the same order."""
import re
import zipfile
from pathlib import Path

import pytest

from pipeline.evidence import layout
from pipeline.evidence.pack import build_pack

ROOT = Path(__file__).resolve().parents[2]
FLIGHT = 10


def _names(path: Path) -> list[str]:
    with zipfile.ZipFile(path) as zf:
        return zf.namelist()


def _readme_rows(path: Path) -> list[str]:
    """The first cells of the README's table of files, in order."""
    with zipfile.ZipFile(path) as zf:
        text = zf.read(layout.README).decode("utf-8")
    return re.findall(r"^\| `([^`]+)` \|", text, flags=re.M)


def _check(path: Path, *, signed: bool) -> None:
    names = _names(path)
    outside = [n for n in names if layout.file_of(n, FLIGHT) is None]
    assert not outside, f"files of the pack not in the layout: {outside}"
    listed = layout.listed(FLIGHT, [n for n in names if n not in (layout.README, *layout.OWN)], signed=signed)
    assert _readme_rows(path) == [f.name(FLIGHT) for f in listed]
    assert all(any(f.holds(n, FLIGHT) for f in listed) for n in names)  # every file has its row
    for f in layout.FILES:  # and every row that is always there has its files (an override file: if any)
        if f.when == layout.ALWAYS and f.shown != f"{layout.OVERRIDES_DIR}/":
            assert any(f.holds(n, FLIGHT) for n in names), f.shown
    assert (layout.SIGNATURE in names) == signed


def test_a_pack_holds_the_layout_and_its_readme_lists_it(pack):
    _check(pack.path, signed=False)
    assert layout.log_name(FLIGHT) in _names(pack.path) and layout.log_ref_name(FLIGHT) not in _names(pack.path)


def test_a_signed_pack_lists_its_signature(signed_pack):
    _check(signed_pack.path, signed=True)
    assert layout.SIGNATURE in _readme_rows(signed_pack.path)


def test_a_no_inputs_pack_lists_the_log_hash_instead_of_the_log(no_inputs_pack):
    _check(no_inputs_pack.path, signed=False)
    rows = _readme_rows(no_inputs_pack.path)
    assert layout.log_ref_name(FLIGHT) in rows and layout.log_name(FLIGHT) not in rows


@pytest.mark.slow
def test_a_full_pack_holds_the_layout_and_lists_its_report(campaign_dir, tmp_path, keys):
    p = build_pack(FLIGHT, data_dir=campaign_dir, out_dir=tmp_path, aircraft_dir=ROOT / "configs" / "aircraft",
                   sign_key=keys[0])
    _check(p.path, signed=True)
    assert {"results/report.html", "results/report.pdf", "results/figures/"} <= set(_readme_rows(p.path))


def test_the_table_follows_the_layout():
    names = ["results/report.html", "results/figures/F10_envelope.png", layout.log_ref_name(7)]
    text = layout.table(7, names, signed=False)
    rows = re.findall(r"^\| `([^`]+)` \| (.*) \|$", text, flags=re.M)
    assert [r[0] for r in rows] == [f.name(7) for f in layout.FILES if f.when == layout.ALWAYS
                                    or f.shown in ("results/report.html", "results/figures/", layout.LOG_REF)]
    assert "inputs/flight_007.parquet.json" in text and layout.SIGNATURE not in [r[0] for r in rows]
    assert text.startswith("| file | what it is |\n|---|---|\n") and text.endswith(" |\n")
    assert layout.file_of("inputs/aircraft/sub/x.toml", 7) is None  # a pattern does not reach into subdirectories


def test_the_docs_table_names_the_layouts_files_in_order():
    """docs/evidence.md says in its own words what each file is; its names are the layout's (a ``<name>`` or
    ``…`` standing for any file name), each file once, in the README's order."""
    doc = (ROOT / "docs" / "evidence.md").read_text(encoding="utf-8")
    head = "| file in the zip | what it is |\n|---|---|\n"
    assert doc.count(head) == 1
    rows = doc.split(head, 1)[1].split("\n\n", 1)[0].splitlines()
    cells = [re.findall(r"`([^`]+)`", row.split(" | ", 1)[0]) for row in rows]
    named = [n.replace("<name>", "x").replace("…", "x") for c in cells for n in c]
    found = [layout.file_of(n, FLIGHT) for n in (layout.of_flight(n, FLIGHT) for n in named)]
    assert None not in found, [n for n, f in zip(named, found) if f is None]
    assert [f.shown for f in found] == [f.shown for f in layout.FILES]  # each once, in order

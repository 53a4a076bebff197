"""The pack's layout (:mod:`pipeline.evidence.layout`) is the one list of its files: the README's table is made
from it, and the table of ``docs/evidence.md`` names the same files in the same order.  That every file a pack
holds is one of the layout's, and that its README lists exactly those, is checked on the packs themselves
(``test_evidence_pack.py``: :func:`check_layout`)."""
import re
from pathlib import Path

from pipeline.evidence import layout

ROOT = Path(__file__).resolve().parents[2]
FLIGHT = 10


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

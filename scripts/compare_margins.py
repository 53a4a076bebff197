"""Compare the margins.csv of two output directories (e.g. before and after a refactor).

Usage: python scripts/compare_margins.py OLD_OUT NEW_OUT.  Every column common to both must be
byte-identical but `status`, whose changes are listed; new columns must be empty.
"""
import csv, sys
from pathlib import Path
a, b = Path(sys.argv[1]), Path(sys.argv[2])
bad = 0
changes = {}
for fa in sorted(a.glob("flight_*/margins.csv")):
    fb = b / fa.parent.name / "margins.csv"
    ra, rb = list(csv.DictReader(open(fa))), list(csv.DictReader(open(fb)))
    if len(ra) != len(rb):
        print(fa.parent.name, "row count", len(ra), len(rb)); bad += 1; continue
    ca, cb = list(ra[0].keys()), list(rb[0].keys())
    if cb[:len(ca)] != ca:
        print("column order differs", ca, cb); bad += 1
    extra = cb[len(ca):]
    for x, y in zip(ra, rb):
        for k in ca:
            if k == "status":
                if x[k] != y[k]:
                    changes.setdefault((x[k], y[k]), []).append(f"{x['segment']}/{x['source']}/{x['method']}")
            elif x[k] != y[k]:
                print("DIFF", fa.parent.name, x["segment"], x["source"], x["method"], k, x[k], "->", y[k]); bad += 1
        for k in extra:
            if y[k] != "":
                print("new column non-empty", k, y[k])
print("new columns:", extra if ra else None)
for (o, n), where in changes.items():
    print(f"status {o!r} -> {n!r}: {len(where)} rows: {', '.join(where)}")
print("DIFFERENCES:", bad)

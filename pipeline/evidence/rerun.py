"""Re-derive a pack's numbers: re-run the estimation from its inputs and compare ``margins.csv``.

The comparison is **bit for bit** (the re-run's ``margins.csv`` must be the packed one, byte for
byte) when the software that runs the check is the one that made the pack: the same version,
the same source (every packed ``source/`` file equal to the installed one), the same locked
dependency versions and the same platform (:data:`pipeline.evidence.environment.PLATFORM_KEYS`).
Otherwise every number must agree within ``|a - b| <= ABS_TOL + REL_TOL * |b|`` (in the column's
own unit), every word (segment, source, method, status, flags, verdict, reason) must be equal,
and the differences are listed; ``input_hash`` then differs when the software version differs
(it hashes the version) and is reported, not counted as a failure.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from ..version import __version__
from . import environment, stage
from .layout import LOCK, PLATFORM, SOFTWARE, SOURCE, log_name, log_ref_name

REL_TOL = 1e-6  #: relative tolerance on every number of margins.csv when the environment differs
ABS_TOL = 1e-6  #: absolute tolerance, in the column's unit (dB, deg, Hz, s, ft, ...)
MAX_LISTED = 20  #: differences listed one by one (the rest counted)


@dataclass
class Environment:
    """How the checking environment compares with the pack's."""

    differences: list[str] = field(default_factory=list)
    version_same: bool = True

    @property
    def same(self) -> bool:
        return not self.differences


def _source_differences(files: dict[str, dict]) -> list[str]:
    packed = {k[len(SOURCE) + 1:]: v["sha256"] for k, v in files.items() if k.startswith(f"{SOURCE}/")}
    here = environment.source_files()
    out = []
    changed = sorted(k for k in packed.keys() & here.keys()
                     if hashlib.sha256(here[k].read_bytes()).hexdigest() != packed[k])
    only_pack, only_here = sorted(packed.keys() - here.keys()), sorted(here.keys() - packed.keys())
    for what, names in (("packed files that differ from the installed ones", changed),
                        ("packed files not installed here", only_pack),
                        ("files installed here, not in the pack", only_here)):
        if names:
            more = f" (and {len(names) - 3} more)" if len(names) > 3 else ""
            out.append(f"source: {what}: {', '.join(names[:3])}{more}")
    return out


def compare_environment(root: Path, files: dict[str, dict]) -> Environment:
    """The checking environment against the one recorded in the unpacked pack ``root``."""
    env = Environment()
    sw = json.loads((root / SOFTWARE).read_text(encoding="utf-8"))
    if sw.get("version") != __version__:
        env.version_same = False
        env.differences.append(f"software version {sw.get('version')} in the pack, {__version__} here")
    env.differences += _source_differences(files)
    packed = environment.parse_lock((root / LOCK).read_text(encoding="utf-8"))
    here = environment.installed_versions(packed)
    for n in sorted(packed):
        if packed.get(n) != here.get(n):
            env.differences.append(f"dependency {n} {packed[n]} in the pack, "
                                   f"{here.get(n) or 'not installed'} here")
    plat, now = json.loads((root / PLATFORM).read_text(encoding="utf-8")), environment.platform_info()
    for k in environment.PLATFORM_KEYS:
        if plat.get(k) != now.get(k):
            env.differences.append(f"platform {k} {plat.get(k)} in the pack, {now.get(k)} here")
    return env


def _float(s: str) -> float | None:
    try:
        return float(s)
    except ValueError:
        return None


def _cell(a: str, b: str, exact: bool) -> bool:
    """Whether the packed value ``a`` and the re-run's ``b`` agree."""
    if a == b:
        return True
    x, y = _float(a), _float(b)
    if exact or x is None or y is None or a.strip().lower() in ("true", "false"):
        return False
    if math.isnan(x) or math.isnan(y) or math.isinf(x) or math.isinf(y):
        return (math.isnan(x) and math.isnan(y)) or x == y
    return abs(x - y) <= ABS_TOL + REL_TOL * abs(y)


@dataclass
class Comparison:
    """The packed ``margins.csv`` against the re-run's."""

    exact: bool
    identical: bool = False  #: the re-run's margins.csv is the packed one, byte for byte
    n_rows: int = 0
    n_numbers: int = 0
    differences: list[str] = field(default_factory=list)
    expected: list[str] = field(default_factory=list)  #: differences that follow from the environment

    @property
    def reproduced(self) -> bool:
        return not self.differences


def _rows(data: bytes) -> list[dict]:
    return list(csv.DictReader(io.StringIO(data.decode("utf-8"))))


def compare_csv(packed: bytes, rerun: bytes, *, exact: bool, version_same: bool = True) -> Comparison:
    """Every cell of the packed ``margins.csv`` against the re-run's (see the module for the rule)."""
    c = Comparison(exact, identical=packed == rerun)
    a, b = _rows(packed), _rows(rerun)
    c.n_rows = len(a)
    if len(a) != len(b):
        c.differences.append(f"margins.csv has {len(a)} rows in the pack, {len(b)} in the re-run")
    if a and b and list(a[0]) != list(b[0]):
        c.differences.append(f"margins.csv columns differ: {list(a[0])} in the pack, {list(b[0])} in the re-run")
    for i, (ra, rb) in enumerate(zip(a, b), start=2):
        for col, va in ra.items():
            vb = rb.get(col, "")
            c.n_numbers += _float(va) is not None
            if _cell(va, vb or "", exact):
                continue
            where = f"line {i} ({ra.get('segment')}, {ra.get('source')}, method {ra.get('method')}), {col}"
            text = f"{where}: {va} in the pack, {vb} in the re-run"
            (c.expected if col == "input_hash" and not version_same else c.differences).append(text)
    if exact and packed != rerun and not c.differences:
        c.differences.append("margins.csv differs from the re-run's in its bytes (not in any cell)")
    return c


def extract(zf, names: list[str], root: Path) -> None:
    """Write the entries ``names`` of the open zip ``zf`` under ``root`` (names already checked safe)."""
    for n in names:
        p = root / n
        p.parent.mkdir(parents=True, exist_ok=True)
        with zf.open(n) as src, open(p, "wb") as dst:
            shutil.copyfileobj(src, dst, 1 << 20)


def provide_log(root: Path, flight: int, data: Path) -> str | None:
    """Put ``data/flight_<NNN>.parquet`` in the unpacked ``--no-inputs`` pack; None, or why it cannot."""
    from .zipio import Entry

    ref = json.loads((root / log_ref_name(flight)).read_text(encoding="utf-8"))
    src = Path(data) / ref["file"]
    if not src.is_file():
        return f"{src}: no such flight log"
    sha, size = Entry(path=src).digest()
    if (sha, size) != (ref["sha256"], ref["size"]):
        return (f"{src} is not this pack's flight log: SHA-256 {sha}, {size} bytes; the pack records "
                f"{ref['sha256']}, {ref['size']} bytes")
    shutil.copyfile(src, root / log_name(flight))
    return None


def rerun(root: Path, flight: int) -> bytes:
    """Run the flight from the unpacked pack ``root`` (no report); the re-run's ``margins.csv`` bytes."""
    o = stage.run_inside(root, flight, "rerun", report=False)
    return (root / o.out_dir / "margins.csv").read_bytes()


__all__ = ["compare_environment", "compare_csv", "extract", "provide_log", "rerun", "Comparison", "Environment",
           "REL_TOL", "ABS_TOL", "MAX_LISTED"]

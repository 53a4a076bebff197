"""A whole campaign: every ``flight_<NNN>.parquet`` in a directory, incrementally.

A flight is re-run only when its log, the aircraft definition, or the
software changed since its last results (a stamp beside its margins.csv);
one flight's failure never stops the others.
"""
from __future__ import annotations

import hashlib
import json
import re
import sys
from pathlib import Path

from .. import __version__

_NAME = re.compile(r"flight_(\d{3})\.parquet$")


def _stamp(log: Path, aircraft_dir: Path, report: bool, overrides_dir: Path = Path("configs/segments"),
           config_path: Path | None = None) -> str:
    """Hash of everything a flight's results depend on: its log, the aircraft
    definitions, its segment override file, the run settings, the software."""
    from ..settings import DEFAULT_PATH

    h = hashlib.sha256()
    h.update(log.read_bytes())
    cfg = Path(config_path) if config_path is not None else DEFAULT_PATH
    if cfg.is_file():
        h.update(cfg.read_bytes())
    for p in sorted(Path(aircraft_dir).glob("*.toml")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    ov = Path(overrides_dir) / log.name.replace(".parquet", ".toml")
    if ov.is_file():
        h.update(ov.read_bytes())
    pkg = Path(__file__).resolve().parent
    for p in sorted(pkg.glob("*.py")) + sorted((pkg.parent / "templates").glob("*")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    h.update(f"{__version__}:{report}".encode())
    return h.hexdigest()


def flights_in(data: Path) -> list[int]:
    return sorted(int(m.group(1)) for p in Path(data).glob("flight_*.parquet") if (m := _NAME.search(p.name)))


def run_campaign(data: Path, out: Path, *, aircraft_dir: Path, workers: int = 1, executor: str = "local",
                 scheduler: str | None = None, report: bool = True, config_path: Path | None = None) -> int:
    """Run every flight of ``data`` that changed; print one log row per flight; exit code."""
    from ..cli import EXIT_OK, EXIT_PARTIAL, EXIT_USAGE, _run_one

    flights = flights_in(data)
    if not flights:
        print(f"margins campaign: no flight_<NNN>.parquet in {data}", file=sys.stderr)
        return EXIT_USAGE
    todo, stamps = [], {}
    for n in flights:
        log = Path(data) / f"flight_{n:03d}.parquet"
        stamps[n] = _stamp(log, aircraft_dir, report, config_path=config_path)
        sf = Path(out) / f"flight_{n:03d}" / "stamp.json"
        if sf.is_file() and json.loads(sf.read_text()).get("stamp") == stamps[n]:
            print(f"flight {n:3d}: up to date")
            continue
        todo.append(n)
    args = [(n, Path(data), Path(out), Path(aircraft_dir), report, config_path) for n in todo]
    if executor == "dask":
        try:
            from dask.distributed import Client
        except ImportError:
            print("margins campaign: --executor dask needs dask[distributed] (pip install '.[dask]')",
                  file=sys.stderr)
            return EXIT_USAGE
        client = Client(scheduler) if scheduler else Client(n_workers=max(1, workers), processes=True)
        results = client.gather([client.submit(_run_one, *a, pure=False) for a in args])
        client.close()
    elif workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as ex:
            results = list(ex.map(_run_one, *zip(*args))) if args else []
    else:
        results = [_run_one(*a) for a in args]
    code = EXIT_OK
    for n, row, rc in sorted(results):
        print(row)
        if rc == EXIT_OK:
            d = Path(out) / f"flight_{n:03d}"
            (d / "stamp.json").write_text(json.dumps({"stamp": stamps[n]}) + "\n")
        else:
            code = EXIT_PARTIAL
    return code

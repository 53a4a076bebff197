"""The pack as a deterministic zip, and its manifest.

The same files give the same zip, byte for byte: entries in sorted order, every one dated
``SOURCE_DATE_EPOCH`` (else 1980-01-01 00:00:00, the earliest date a zip can hold), mode
0644 (a regular file, recorded in the manifest beside each file's SHA-256 and size), "made on Unix", deflated at level 9, no directory entries, no extra fields, no comment.
An entry's name is a relative POSIX path (never absolute, never ``..``).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..io.atomic import atomic_write
from .layout import OWN

FORMAT = "stability-margins evidence pack"
FORMAT_VERSION = 1

_CHUNK = 1 << 20
EPOCH_1980 = 315532800  # 1980-01-01T00:00:00Z
#: every entry's Unix mode: a regular file, rw-r--r-- (recorded per file in the manifest: under the signature)
ENTRY_MODE = 0o100644


def source_date_epoch() -> int:
    """``SOURCE_DATE_EPOCH`` (seconds, clamped to 1980 .. 2107), else 1980-01-01."""
    try:
        t = int(os.environ.get("SOURCE_DATE_EPOCH", ""))
    except ValueError:
        t = EPOCH_1980
    return min(max(t, EPOCH_1980), 4354819199)


def zip_date(epoch: int | None = None) -> tuple[int, int, int, int, int, int]:
    t = time.gmtime(source_date_epoch() if epoch is None else epoch)
    return (t.tm_year, t.tm_mon, t.tm_mday, t.tm_hour, t.tm_min, t.tm_sec - t.tm_sec % 2)


def safe_name(name: str) -> bool:
    """A relative POSIX path without ``..``, drive or backslash: safe to extract."""
    parts = name.split("/")
    return bool(name) and not name.startswith("/") and "\\" not in name and ":" not in parts[0] \
        and all(p not in ("", ".", "..") for p in parts)


@dataclass(frozen=True)
class Entry:
    """One file of the pack: its bytes, or the file on disk holding them."""

    data: bytes | None = None
    path: Path | None = None

    def open(self):
        import io

        return io.BytesIO(self.data) if self.data is not None else open(self.path, "rb")

    def digest(self) -> tuple[str, int]:
        """SHA-256 (hex) and size."""
        h, n = hashlib.sha256(), 0
        with self.open() as fh:
            while chunk := fh.read(_CHUNK):
                h.update(chunk)
                n += len(chunk)
        return h.hexdigest(), n


def manifest(entries: dict[str, Entry], head: dict) -> dict:
    """The manifest: ``head`` and the SHA-256 and size of every entry but the pack's own files."""
    files = {}
    for name in sorted(entries):
        if name not in OWN:
            sha, size = entries[name].digest()
            files[name] = {"sha256": sha, "size": size, "mode": f"{ENTRY_MODE:o}"}
    return {"format": FORMAT, "format_version": FORMAT_VERSION, **head, "files": files}


def _write_zip(tmp: Path, entries: dict[str, Entry]) -> None:
    date = zip_date()
    with zipfile.ZipFile(tmp, "w") as zf:
        for name in sorted(entries):
            if not safe_name(name):
                raise ValueError(f"not a relative pack path: {name!r}")
            info = zipfile.ZipInfo(name, date_time=date)
            info.compress_type = zipfile.ZIP_DEFLATED
            info._compresslevel = 9  # noqa: SLF001 - ZipInfo has no public setter (Python 3.11)
            info.create_system = 3
            info.external_attr = (ENTRY_MODE << 16)
            e = entries[name]
            big = (e.path.stat().st_size if e.path is not None else len(e.data)) > 0x7FFF0000
            with e.open() as src, zf.open(info, "w", force_zip64=big) as dst:
                shutil.copyfileobj(src, dst, _CHUNK)


def write_zip(path: Path, entries: dict[str, Entry]) -> Path:
    """Write the zip of ``entries`` atomically at ``path``."""
    return atomic_write(path, lambda tmp: _write_zip(tmp, entries))


def sha256_file(path: Path) -> str:
    return Entry(path=Path(path)).digest()[0]


__all__ = ["ENTRY_MODE", "Entry", "manifest", "write_zip", "safe_name", "source_date_epoch", "zip_date", "sha256_file", "FORMAT",
           "FORMAT_VERSION"]

"""``margins verify``: check a pack's files, its signature, and re-derive its numbers.

1. **Files**: every file is re-hashed (SHA-256 and size) against ``MANIFEST.json``; each one
   that differs (or cannot be read back from the zip), is missing, or is extra (in the zip, not
   in the manifest) is named, and so is an entry whose name is not a safe relative path.
2. **Signature**: with ``--pubkey``, ``MANIFEST.sig`` must be that key's Ed25519 signature of
   ``MANIFEST.json`` (no signature: a failure).  Without ``--pubkey``, a signed pack's signature
   is reported as *not checked* (not a failure: the files were still checked against the
   manifest, as for an unsigned pack); a manifest that names a signing key with no
   ``MANIFEST.sig`` beside it fails.
3. **Re-run** (:mod:`pipeline.evidence.rerun`): only when 1 and 2 hold.  A ``--no-inputs``
   pack needs ``--data DIR`` holding the log whose SHA-256 and size the pack records; without
   it the re-run cannot be done and the check fails, unless ``--no-rerun`` asked for the
   files and the signature only.

Bounded (:class:`Limits`, ``--max-member-mib``, ``--max-total-mib``): a manifest larger than
``manifest_mib``, a member whose declared or actual size exceeds ``member_mib``, or a pack whose
members declare more than ``total_mib`` unpacked fails before (or while) it is read, and every
hash is streamed; nothing is unpacked past a limit.  Every entry must be a regular file: a
symlink or a special entry (its Unix mode) fails, and the mode the manifest records for a file
(``mode``, under the signature) must be the entry's.

The verdict is exit 0 only when every check that was asked for holds.
"""
from __future__ import annotations

import json
import tempfile
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UsageError
from . import rerun as rr
from . import signing
from .layout import MANIFEST, MARGINS, OWN, SIGNATURE, log_ref_name
from .zipio import safe_name, sha256_file


@dataclass(frozen=True)
class Limits:
    """What ``margins verify`` reads at most (MiB = 2^20 bytes).  The defaults hold a pack of a 12-hour flight's
    log (a 6-hour log is about 560 MiB) and refuse a decompression bomb; raise them for a larger pack."""

    manifest_mib: float = 64.0  #: MANIFEST.json (a pack's is a few kB)
    member_mib: float = 1024.0  #: any one file of the pack, unpacked
    total_mib: float = 4096.0  #: all files of the pack together, unpacked

    def bytes(self, which: str) -> int:
        return int(getattr(self, which) * (1 << 20))


@dataclass
class Result:
    """What ``margins verify`` found; :meth:`lines` says it in words."""

    pack: Path
    sha256: str
    ok: bool = True
    lines_: list[str] = field(default_factory=list)
    proven: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)

    def say(self, text: str) -> None:
        self.lines_.append(text)

    def fail(self, text: str) -> None:
        self.ok = False
        self.failed.append(text)
        self.say(f"FAILED: {text}")

    def lines(self) -> list[str]:
        end = ["", "VERIFIED." if self.ok else "NOT VERIFIED."]
        if self.proven:
            end += ["What this proves:"] + [f"  - {p}" for p in self.proven]
        if self.failed:
            end += ["What failed:"] + [f"  - {p}" for p in self.failed]
        return [f"pack: {self.pack} (SHA-256 {self.sha256})"] + self.lines_ + end


def _entry_digest(zf: zipfile.ZipFile, name: str, limit: int) -> tuple[str, int] | str:
    """Streamed SHA-256 and size of an entry, never reading more than ``limit`` bytes of it."""
    import hashlib

    h, n = hashlib.sha256(), 0
    try:
        with zf.open(name) as fh:
            while chunk := fh.read(1 << 20):
                h.update(chunk)
                n += len(chunk)
                if n > limit:
                    return f"unpacks to more than {limit / (1 << 20):g} MiB (--max-member-mib): refused"
    except (zipfile.BadZipFile, zlib.error, OSError, EOFError) as exc:
        return f"cannot be read back from the zip ({exc})"
    return h.hexdigest(), n


def _modes(zf: zipfile.ZipFile, res: Result) -> dict[str, int]:
    """Each entry's Unix mode (a zip made elsewhere than Unix: a regular file); symlinks and special entries
    failed."""
    import stat

    modes = {}
    for i in zf.infolist():
        mode = (i.external_attr >> 16) if i.create_system == 3 else 0
        kind = stat.S_IFMT(mode)
        if kind not in (0, stat.S_IFREG) and not i.is_dir():
            what = "a symbolic link" if kind == stat.S_IFLNK else f"a special entry (mode {mode:o})"
            res.fail(f"{i.filename}: is {what}, not a regular file: refused")
        modes[i.filename] = mode or (stat.S_IFREG | 0o644)
    return modes


def _read_manifest(zf: zipfile.ZipFile, limits: Limits) -> dict:
    """MANIFEST.json, read no further than ``limits.manifest_mib``."""
    cap = limits.bytes("manifest_mib")
    if zf.getinfo(MANIFEST).file_size > cap:
        raise ValueError(f"it declares {zf.getinfo(MANIFEST).file_size} bytes, more than {limits.manifest_mib:g} MiB")
    with zf.open(MANIFEST) as fh:
        raw = fh.read(cap + 1)
    if len(raw) > cap:
        raise ValueError(f"it unpacks to more than {limits.manifest_mib:g} MiB")
    return json.loads(raw)


def _listed(res: Result, what: str, names: list[str]) -> None:
    for n in names[:rr.MAX_LISTED]:
        res.fail(f"{n}: {what}")
    if len(names) > rr.MAX_LISTED:
        res.fail(f"... and {len(names) - rr.MAX_LISTED} more files {what}")


def check_files(zf: zipfile.ZipFile, res: Result, limits: Limits = Limits()) -> dict | None:
    """Step 1; the manifest (None when there is none to check against)."""
    names = [i.filename for i in zf.infolist() if not i.is_dir()]
    dup = sorted({n for n in names if names.count(n) > 1})
    _listed(res, "stands more than once in the zip", dup)
    _listed(res, "is not a safe relative path (absolute, '..' or a drive)", [n for n in names if not safe_name(n)])
    modes = _modes(zf, res)
    if MANIFEST not in names:
        res.fail(f"no {MANIFEST}: not an evidence pack, or its manifest was removed")
        return None
    try:
        man = _read_manifest(zf, limits)
        files, _ = man["files"], int(man["flight"])
        if not all(isinstance(v, dict) for v in files.values()):
            raise ValueError("an entry of 'files' is not {sha256, size}")
    except (ValueError, KeyError, TypeError, AttributeError, OverflowError, RecursionError, zipfile.BadZipFile,
            zlib.error) as exc:
        res.fail(f"{MANIFEST}: not a readable manifest ({exc})")
        return None
    declared = sum(i.file_size for i in zf.infolist())
    if declared > limits.bytes("total_mib"):
        res.fail(f"the pack's files declare {declared / (1 << 20):.0f} MiB unpacked, more than {limits.total_mib:g} "
                 "MiB (--max-total-mib): not read")
        return None
    member = limits.bytes("member_mib")
    differ, missing = [], sorted(n for n in files if n not in names)
    for n in sorted(set(files) - set(missing)):
        mode = files[n].get("mode")
        if mode is not None and mode != f"{modes.get(n, 0):o}":
            differ.append((n, f"has mode {modes.get(n, 0):o}; {MANIFEST} says {mode}"))
            continue
        if zf.getinfo(n).file_size > member:
            differ.append((n, f"declares {zf.getinfo(n).file_size / (1 << 20):.0f} MiB, more than "
                              f"{limits.member_mib:g} MiB (--max-member-mib): not read"))
            continue
        got = _entry_digest(zf, n, member)
        if isinstance(got, str):
            differ.append((n, got))
        elif got != (files[n].get("sha256"), files[n].get("size")):
            differ.append((n, f"differs from {MANIFEST} (SHA-256 {got[0]}, {got[1]} bytes; the manifest says "
                              f"{files[n].get('sha256')}, {files[n].get('size')} bytes)"))
    extra = sorted(n for n in set(names) - set(files) - set(OWN))
    for n, why in differ[:rr.MAX_LISTED]:
        res.fail(f"{n}: {why}")
    _listed(res, f"is missing (listed in {MANIFEST}, not in the zip)", missing)
    _listed(res, f"is extra (in the zip, not listed in {MANIFEST})", extra)
    if not (differ or missing or extra or dup) and res.ok:
        res.say(f"files: all {len(files)} files match {MANIFEST} (SHA-256 and size); none missing, none extra")
        res.proven.append(f"no file of the pack was altered, removed or added since {MANIFEST} was written")
    return man


def check_signature(zf: zipfile.ZipFile, man: dict, pubkey: Path | None, res: Result) -> None:
    """Step 2."""
    signed = SIGNATURE in zf.namelist()
    by = man.get("signed_by")
    if not signed:
        if by:
            res.fail(f"{MANIFEST} names the signing key {by} but {SIGNATURE} is missing: the signature was removed")
        elif pubkey is not None:
            res.fail(f"the pack is not signed ({SIGNATURE} is missing), and --pubkey asks for a signed pack")
        else:
            res.say("signature: the pack is not signed; only the manifest vouches for its files (compare the zip's "
                    "SHA-256 with the one recorded when it was made)")
        return
    if pubkey is None:
        res.say(f"signature: the pack is signed (key {by}) but NOT CHECKED: no --pubkey was given, so whoever "
                f"altered a file could also have rewritten {MANIFEST}")
        return
    key = signing.load_public_key(pubkey)
    fp = signing.fingerprint(key)
    if signing.check(key, zf.read(MANIFEST), zf.read(SIGNATURE)):
        res.say(f"signature: valid: {MANIFEST} was signed with the private key of {pubkey} (fingerprint {fp})")
        res.proven.append(f"{MANIFEST} is exactly what the holder of the signing key {fp} signed")
    else:
        res.fail(f"the signature does not match: {MANIFEST} was altered after it was signed, or it was signed with "
                 f"another key than {pubkey} (fingerprint {fp}; the manifest names {by})")


def _rerun_and_compare(zf: zipfile.ZipFile, man: dict, data: Path | None, res: Result) -> None:
    """Step 3."""
    from ..errors import MarginsError

    flight, files = int(man["flight"]), man["files"]
    with tempfile.TemporaryDirectory(prefix=f"verify-{flight:03d}-") as tmp:
        root = Path(tmp)
        rr.extract(zf, sorted(files), root)
        if log_ref_name(flight) in files:
            if data is None:
                res.fail(f"cannot re-run: the pack was made with --no-inputs and holds only the SHA-256 and size "
                         f"of flight_{flight:03d}.parquet; give --data DIR holding that log (or --no-rerun to check "
                         "the files and the signature only)")
                return
            why = rr.provide_log(root, flight, data)
            if why is not None:
                res.fail(f"cannot re-run: {why}")
                return
            res.say(f"flight log: {data}/flight_{flight:03d}.parquet has the SHA-256 and size the pack records")
        elif data is not None:
            res.say(f"flight log: the pack holds it; --data {data} is not used")
        try:
            env = rr.compare_environment(root, files)
        except (OSError, ValueError, AttributeError) as exc:
            res.fail(f"the pack's record of its environment (environment/) cannot be read: {exc}")
            return
        try:
            new = rr.rerun(root, flight)
        except MarginsError as exc:
            res.fail(f"the re-run from the packed inputs failed: {exc}")
            return
        _report(rr.compare_csv((root / MARGINS).read_bytes(), new, exact=env.same,
                               version_same=env.version_same), env, res)


def _report(c: rr.Comparison, env: rr.Environment, res: Result) -> None:
    if env.same:
        res.say("environment: the same software version, source, locked dependency versions and platform as the "
                "pack's: the numbers must be reproduced bit for bit")
    else:
        res.say(f"environment: differs from the pack's, so the numbers are compared within |a - b| <= "
                f"{rr.ABS_TOL:g} + {rr.REL_TOL:g} * |b| (each in its column's unit), the words exactly:")
        for d in env.differences[:rr.MAX_LISTED]:
            res.say(f"  - {d}")
    for e in c.expected[:3]:
        res.say(f"  (expected with another software version) {e}")
    for d in c.differences[:rr.MAX_LISTED]:
        res.fail(f"not reproduced: {d}")
    if len(c.differences) > rr.MAX_LISTED:
        res.fail(f"... and {len(c.differences) - rr.MAX_LISTED} more values not reproduced")
    if c.reproduced:
        how = "bit for bit" if c.exact else f"within the tolerance ({rr.ABS_TOL:g} + {rr.REL_TOL:g} * |b|)" + (
            ", in fact bit for bit" if c.identical else "")
        res.say(f"re-run: all {c.n_numbers} numbers of margins.csv ({c.n_rows} rows) reproduced {how}")
        res.proven.append(f"re-running the estimation from the packed inputs and configuration reproduces every "
                          f"number of margins.csv {how}")


def verify_pack(pack: Path, *, pubkey: Path | None = None, data: Path | None = None, rerun: bool = True,
                limits: Limits = Limits()) -> Result:
    """Check ``pack``; the :class:`Result` (``ok`` only when every check asked for holds); nothing read past
    ``limits``."""
    pack = Path(pack)
    if not pack.is_file():
        raise UsageError(f"{pack}: no such evidence pack", file=pack)
    if pubkey is not None:
        signing.load_public_key(pubkey)  # an unusable key is a usage error, before any work
    res = Result(pack, sha256_file(pack))
    try:
        zf = zipfile.ZipFile(pack)
    except (zipfile.BadZipFile, OSError) as exc:
        res.fail(f"not a readable zip file ({exc})")
        return res
    with zf:
        man = check_files(zf, res, limits)
        if man is None:
            return res
        check_signature(zf, man, pubkey, res)
        if not rerun:
            res.say("re-run: not done (--no-rerun): the numbers were not re-derived")
        elif not res.ok:
            res.say("re-run: not done: the files or the signature did not hold, so re-deriving would prove nothing")
        else:
            _rerun_and_compare(zf, man, data, res)
    return res


__all__ = ["verify_pack", "check_files", "check_signature", "Result", "Limits"]

"""Ed25519 signing of a pack's manifest (the ``cryptography`` library).

``margins keygen --out DIR`` writes ``DIR/signing.key`` (PKCS#8 PEM, mode 0600) and
``DIR/signing.pub`` (SubjectPublicKeyInfo PEM).  The signature, ``MANIFEST.sig``, is the
hex of the 64-byte Ed25519 signature of the exact bytes of ``MANIFEST.json`` and a newline.
A key is named by its *fingerprint*: the SHA-256 (hex) of its 32 raw public-key bytes; the
manifest records the fingerprint of the key that signed it.

A private key may be stored encrypted (PKCS#8 with a passphrase); its passphrase is then read
from the environment variable ``MARGINS_KEY_PASSPHRASE``.
"""
from __future__ import annotations

import hashlib
import logging
import os
import stat
from pathlib import Path

from ..errors import UsageError

log = logging.getLogger(__name__)

KEY_NAME = "signing.key"
PUB_NAME = "signing.pub"
PASSPHRASE_ENV = "MARGINS_KEY_PASSPHRASE"


def _serialization():
    from cryptography.hazmat.primitives import serialization

    return serialization


def fingerprint(public_key) -> str:
    """SHA-256 (hex) of the raw public-key bytes."""
    s = _serialization()
    return hashlib.sha256(public_key.public_bytes(s.Encoding.Raw, s.PublicFormat.Raw)).hexdigest()


def _write_new(path: Path, data: bytes, mode: int) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    try:
        os.write(fd, data)
    finally:
        os.close(fd)
    os.chmod(path, mode)  # whatever the umask


def keygen(out_dir: Path) -> tuple[Path, Path, str]:
    """A new key pair in ``out_dir``: (private key file, public key file, fingerprint); never overwrites."""
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

    s = _serialization()
    out_dir = Path(out_dir)
    key, pub = out_dir / KEY_NAME, out_dir / PUB_NAME
    for p in (key, pub):
        if p.exists():
            raise UsageError(f"{p}: exists; a signing key is never overwritten (move it away first)", file=p)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        k = Ed25519PrivateKey.generate()
        _write_new(key, k.private_bytes(s.Encoding.PEM, s.PrivateFormat.PKCS8, s.NoEncryption()), 0o600)
        _write_new(pub, k.public_key().public_bytes(s.Encoding.PEM, s.PublicFormat.SubjectPublicKeyInfo), 0o644)
    except OSError as exc:
        raise UsageError(f"{exc.filename or out_dir}: cannot write the key pair: {exc.strerror or exc}",
                         file=out_dir) from None
    return key, pub, fingerprint(k.public_key())


def _read(path: Path, what: str) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise UsageError(f"{path}: cannot read the {what}: {exc.strerror or exc}", file=path) from None


def load_private_key(path: Path):
    """The Ed25519 private key of ``path`` (a warning when others can read the file)."""
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

    data = _read(path, "signing key")
    try:
        if Path(path).stat().st_mode & (stat.S_IRWXG | stat.S_IRWXO):
            log.warning("%s: the signing key is readable by others (chmod 600 it)", path)
    except OSError:
        pass
    pw = os.environ.get(PASSPHRASE_ENV)
    try:
        k = _serialization().load_pem_private_key(data, password=pw.encode() if pw else None)
    except (ValueError, TypeError) as exc:
        raise UsageError(f"{path}: not a usable private key ({exc}; an encrypted key needs {PASSPHRASE_ENV})",
                         file=path) from None
    if not isinstance(k, Ed25519PrivateKey):
        raise UsageError(f"{path}: not an Ed25519 private key (made by 'margins keygen')", file=path)
    return k


def load_public_key(path: Path):
    """The Ed25519 public key of ``path``."""
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey

    data = _read(path, "public key")
    try:
        k = _serialization().load_pem_public_key(data)
    except ValueError as exc:
        raise UsageError(f"{path}: not a public key in PEM ({exc})", file=path) from None
    if not isinstance(k, Ed25519PublicKey):
        raise UsageError(f"{path}: not an Ed25519 public key (made by 'margins keygen')", file=path)
    return k


def sign(private_key, data: bytes) -> bytes:
    """The content of ``MANIFEST.sig`` for the manifest bytes ``data``."""
    return private_key.sign(data).hex().encode("ascii") + b"\n"


def check(public_key, data: bytes, sig_file: bytes) -> bool:
    """Whether ``sig_file`` (the content of ``MANIFEST.sig``) is ``public_key``'s signature of ``data``."""
    from cryptography.exceptions import InvalidSignature

    try:
        public_key.verify(bytes.fromhex(sig_file.decode("ascii").strip()), data)
    except (InvalidSignature, ValueError, UnicodeDecodeError):
        return False
    return True


__all__ = ["keygen", "load_private_key", "load_public_key", "sign", "check", "fingerprint", "KEY_NAME", "PUB_NAME",
           "PASSPHRASE_ENV"]

"""The command line's side of the evidence packs: ``margins evidence``, ``margins verify``, ``margins keygen``."""
from __future__ import annotations

from pathlib import Path

from ..record import flight_number


def add_evidence_parsers(sub, kw: dict, *, inputs) -> None:
    """``margins evidence``, ``margins verify``, ``margins keygen`` (docs/evidence.md); ``inputs`` adds the options
    of every command that runs flights (``--data``, ``--out``, ...: the command line's own)."""
    e = sub.add_parser("evidence", help="one certification evidence pack per flight (a signed, reproducible zip)",
                       description="Run the flight afresh from copies of its inputs and write OUT/flight_<NNN>_<short "
                                   "input hash>.zip: reports, margins.csv, results.json and its schema, figures, the "
                                   "inputs and configuration, the software (version, commit, source, locked "
                                   "dependencies, platform) and MANIFEST.json (optionally signed). Prints the zip's "
                                   "SHA-256 and path on stdout (sha256sum format), also with --quiet.", **kw)
    which = e.add_mutually_exclusive_group(required=True)
    which.add_argument("--flight", type=flight_number, metavar="N", help="flight number N (reads flight_<NNN>.parquet)")
    which.add_argument("--all", action="store_true", help="every flight_<NNN>.parquet of DIR, one pack each")
    inputs(e, out="evidence", out_help="where the packs are written", report=False)
    e.add_argument("--no-inputs", action="store_true",
                   help="leave the flight log out of the pack: only its SHA-256 and size ('margins verify --data "
                        "DIR' re-runs from DIR)")
    e.add_argument("--sign", type=Path, default=None, metavar="KEY",
                   help="sign MANIFEST.json with this Ed25519 private key (from 'margins keygen') into MANIFEST.sig")
    v = sub.add_parser("verify", help="check an evidence pack: files, signature, and re-derive every number",
                       description="Re-hash every file of PACK against MANIFEST.json, check its signature (with "
                                   "--pubkey), re-run the estimation from the packed inputs and configuration and "
                                   "compare every number of margins.csv (bit for bit in the same environment, else "
                                   "within the stated tolerance). Exit 0 only when all of it holds.", **kw)
    v.add_argument("pack", type=Path, metavar="PACK", help="the evidence pack flight_<NNN>_<hash>.zip")
    v.add_argument("--pubkey", type=Path, default=None, metavar="KEY",
                   help="the signer's public key (signing.pub): the signature must be valid (an unsigned pack fails)")
    v.add_argument("--data", type=Path, default=None, metavar="DIR",
                   help="for a pack made with --no-inputs: the directory holding its flight log flight_<NNN>.parquet")
    v.add_argument("--no-rerun", action="store_true",
                   help="check the files and the signature only (the numbers are not re-derived)")
    v.add_argument("--max-member-mib", type=float, default=1024.0, metavar="MIB",
                   help="the largest file of the pack read, unpacked (default 1024 MiB: a 12-hour flight's log)")
    v.add_argument("--max-total-mib", type=float, default=4096.0, metavar="MIB",
                   help="the most all files of the pack may unpack to together (default 4096 MiB)")
    k = sub.add_parser("keygen", help="a new Ed25519 key pair for signing evidence packs",
                       description="Write DIR/signing.key (the private key, mode 0600: keep it secret) and "
                                   "DIR/signing.pub (the public key: give it to whoever verifies). Never "
                                   "overwrites a key.", **kw)
    k.add_argument("--out", type=Path, required=True, metavar="DIR", help="directory of the new key pair")


__all__ = ["add_evidence_parsers"]

"""The README inside a pack: what each file is (the table made from :mod:`pipeline.evidence.layout`) and how to
verify the pack."""
from __future__ import annotations

from ..version import __version__
from . import layout
from .rerun import ABS_TOL, REL_TOL

_TOP = """# Evidence pack: flight {flight}

Made by stability-margins {version}. It holds everything a flight's stability-margin results
were derived from and everything derived, so that the results can be checked and re-derived
years later. Unpack it with `unzip -d DIR PACK.zip` (the files stand at the top of the zip).

## What each file is

{table}
The run that made these results read the files under `inputs/` with paths relative to the pack
(`inputs/flight_<NNN>.parquet`, `inputs/aircraft/`, `inputs/settings.toml`,
`inputs/overrides/`): `results.json` names each by its file name (the settings by the name of
the file `inputs/settings.toml` is a copy of) with its SHA-256. No path enters the input hash,
so this pack's name, the report's document identifier and the report that `margins run` wrote
from the same inputs all carry the same hash.

## How to verify it

    margins verify {name}{key_opt}{data_opt}

1. Every file is re-hashed against `MANIFEST.json`; each file that differs, is missing or is
   extra is named.
2. {sig_step}
3. The estimation is re-run from the packed inputs and configuration, and every number of
   `results/margins.csv` is compared with the re-run's: bit for bit when the software (version
   and source), the locked dependency versions and the platform all match this pack's, otherwise
   within |a - b| <= {atol:g} + {rtol:g} * |b| in the column's unit, the words equal (and what
   differs is listed).

It exits 0 only when all of this holds and says, in words, what was proven. Whoever altered a
file could also rewrite `MANIFEST.json`; the signature (checked with the public key, obtained
from its owner by another channel) and the zip's own SHA-256 (printed by `margins evidence` when
the pack was made, kept in the test log) show such a rewrite.

Without `margins`: check the hashes with `sha256sum` against `MANIFEST.json`; install the locked
dependencies (`pip install -r environment/requirements.lock`) and run the packed code itself with
`PYTHONPATH=source python -m pipeline run --flight {flight} --data inputs --aircraft-dir inputs/aircraft
--config inputs/settings.toml --overrides-dir inputs/overrides --no-report --out rerun` from the
unpacked directory, then compare `rerun/flight_{nnn}/margins.csv` with `results/margins.csv`.
"""


def text(flight: int, names: list[str], *, signed: bool, no_inputs: bool, pack_name: str) -> str:
    """The README of the pack of ``flight`` whose files are ``names`` (the README, the manifest and its signature
    apart: ``signed`` says whether there is one)."""
    nnn = f"{flight:03d}"
    sig_step = ("`MANIFEST.sig` is checked against `MANIFEST.json` with the public key given by\n"
                "   `--pubkey` (without it, the signature is reported as not checked)." if signed else
                "This pack is not signed (`--pubkey` would make the check fail): compare the zip's\n"
                "   SHA-256 with the one recorded when it was made.")
    data_opt = f" --data DIR   (DIR holding flight_{nnn}.parquet)" if no_inputs else ""
    return _TOP.format(flight=flight, nnn=nnn, version=__version__, table=layout.table(flight, names, signed=signed),
                       sig_step=sig_step, data_opt=data_opt, name=pack_name,
                       key_opt=" --pubkey signing.pub" if signed else "", atol=ABS_TOL, rtol=REL_TOL)


__all__ = ["text"]

"""The README inside a pack: what each file is and how to verify the pack."""
from __future__ import annotations

from ..version import __version__
from .rerun import ABS_TOL, REL_TOL

_TOP = """# Evidence pack: flight {flight}

Made by stability-margins {version}. It holds everything a flight's stability-margin results
were derived from and everything derived, so that the results can be checked and re-derived
years later. Unpack it with `unzip -d DIR PACK.zip` (the files stand at the top of the zip).

## What each file is

| file | what it is |
|---|---|
| `README.md` | this file |
| `MANIFEST.json` | SHA-256 and size of every other file (`files`), the flight, the input hash, the software, the fingerprint of the signing key (`signed_by`, null: not signed); keys sorted |
{sig_row}| `results/margins.csv` | the margins: one row per segment, source and method; each row carries its segment window, settings hash and input hash |
| `results/results.json` | everything behind the CSV and the report (typed, versioned results; provenance of every input with its SHA-256) |
| `results/results.schema.json` | the JSON Schema of `results.json` |
{report_rows}{log_row}| `inputs/aircraft/*.toml` | the exact aircraft file the run used |
| `inputs/settings.toml` | the exact settings file the run used (its `[run] overrides_dir` is replaced by `inputs/overrides`) |
| `inputs/overrides/` | the segment override file the run used, if any (`flight_<NNN>.toml`) |
| `environment/software.json` | the software's name, version and git commit (`unknown` when not recorded) |
| `environment/requirements.lock` | the exact version of every runtime dependency: `pip install -r environment/requirements.lock` |
| `environment/platform.json` | the Python version, operating system, machine and C library it ran on |
| `source/pipeline/` | the source of the code that ran: every installed file of the `pipeline` package, its report templates (`source/pipeline/templates/`) and default configurations (`source/pipeline/configs/`) |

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
    """The README of the pack of ``flight`` whose files are ``names``."""
    nnn = f"{flight:03d}"
    sig_row = ("| `MANIFEST.sig` | the Ed25519 signature of the exact bytes of `MANIFEST.json` (hex); "
               "check it with the signer's public key |\n") if signed else ""
    report_rows = ""
    if "results/report.html" in names:
        report_rows += "| `results/report.html` | the flight report (self-contained HTML) |\n"
    if "results/report.pdf" in names:
        report_rows += "| `results/report.pdf` | the same report as PDF |\n"
    if any(n.startswith("results/figures/") for n in names):
        report_rows += "| `results/figures/` | the report's figures (PNG) |\n"
    if no_inputs:
        log_row = (f"| `inputs/flight_{nnn}.parquet.json` | the SHA-256 and size of the flight log "
                   "(made with `--no-inputs`: the log itself is not in the pack) |\n")
    else:
        log_row = f"| `inputs/flight_{nnn}.parquet` | the flight log, exactly as read |\n"
    sig_step = ("`MANIFEST.sig` is checked against `MANIFEST.json` with the public key given by\n"
                "   `--pubkey` (without it, the signature is reported as not checked)." if signed else
                "This pack is not signed (`--pubkey` would make the check fail): compare the zip's\n"
                "   SHA-256 with the one recorded when it was made.")
    data_opt = f" --data DIR   (DIR holding flight_{nnn}.parquet)" if no_inputs else ""
    return _TOP.format(flight=flight, nnn=nnn, version=__version__, sig_row=sig_row, report_rows=report_rows,
                       log_row=log_row, sig_step=sig_step, data_opt=data_opt, name=pack_name,
                       key_opt=" --pubkey signing.pub" if signed else "", atol=ABS_TOL, rtol=REL_TOL)


__all__ = ["text"]

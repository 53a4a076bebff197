"""The pack's file layout: every file an evidence pack holds, its name inside the zip, what it is.

The one place the layout is written down.  :mod:`.pack` builds a pack by these names,
:mod:`.stage` lays the inputs out under :data:`INPUTS` for the run (the pack's and the re-run of
``margins verify``), :mod:`.rerun` and :mod:`.verify` read a pack by them, :mod:`.zipio` leaves
:data:`OWN` out of the manifest, and the README's table of what each file is (:func:`table`) is
made from :data:`FILES`, in its order.  ``docs/evidence.md`` lists the same files in the same
order (``tests/evidence/test_pack_layout.py``).  This module imports nothing of the package.

Names are relative POSIX paths; ``<NNN>`` in a shown name stands for the flight's three digits.
"""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass

README = "README.md"
MANIFEST = "MANIFEST.json"
SIGNATURE = "MANIFEST.sig"
#: the pack's own files, not listed in the manifest
OWN = (MANIFEST, SIGNATURE)

RESULTS = "results"  #: the flight's output directory (``margins run``'s ``flight_<NNN>/``), as it was written
MARGINS = f"{RESULTS}/margins.csv"
RESULTS_JSON = f"{RESULTS}/results.json"
SCHEMA = f"{RESULTS}/results.schema.json"

NNN = "<NNN>"  #: the flight's three digits, in a name of :data:`FILES`

INPUTS = "inputs"  #: the files the run read, laid out as it read them (:mod:`.stage`)
LOG = f"{INPUTS}/flight_{NNN}.parquet"
LOG_REF = f"{LOG}.json"  #: with --no-inputs, in the log's stead: its SHA-256 and size
IMPORT = f"{INPUTS}/flight_{NNN}.import.json"  #: ``margins import``'s summary, when it lies beside the log
SETTINGS = f"{INPUTS}/settings.toml"
AIRCRAFT_DIR = f"{INPUTS}/aircraft"
OVERRIDES_DIR = f"{INPUTS}/overrides"
OVERRIDES = f"{OVERRIDES_DIR}/flight_{NNN}.toml"

SOFTWARE = "environment/software.json"
LOCK = "environment/requirements.lock"
PLATFORM = "environment/platform.json"
SOURCE = "source"  #: the installed files of the software, under ``source/pipeline/``

#: when a file is in the pack (and has its row in the README's table)
ALWAYS = "always"
SIGNED = "signed"  #: signed packs only
IF_PRESENT = "if present"  #: the run wrote it (the report), or the pack was made so (the log or its hash)


def of_flight(name: str, flight: int) -> str:
    """``name`` with :data:`NNN` replaced by the three digits of ``flight``."""
    return name.replace(NNN, f"{flight:03d}")


def log_name(flight: int) -> str:
    """The packed flight log."""
    return of_flight(LOG, flight)


def log_ref_name(flight: int) -> str:
    """The flight log's SHA-256 and size, in its stead in a ``--no-inputs`` pack."""
    return of_flight(LOG_REF, flight)


def import_name(flight: int) -> str:
    """The packed import summary (``flight_<NNN>.import.json``, when the log was made by ``margins import``)."""
    return of_flight(IMPORT, flight)


def overrides_name(flight: int) -> str:
    """The packed segment override file (when the flight has one)."""
    return of_flight(OVERRIDES, flight)


@dataclass(frozen=True)
class File:
    """One file (or a directory of them: ``shown`` ends in ``/``, or a pattern with ``*``) of a pack."""

    shown: str  #: its name in the README's table, :data:`NNN` for the flight
    what: str  #: what it is, in the README's words
    when: str = ALWAYS  #: :data:`ALWAYS`, :data:`SIGNED` or :data:`IF_PRESENT`

    def name(self, flight: int) -> str:
        """The name (directory, pattern) in the pack of ``flight``."""
        return of_flight(self.shown, flight)

    def holds(self, name: str, flight: int) -> bool:
        """Whether the pack's file ``name`` is this file (or one of its directory's)."""
        pattern = self.name(flight)
        if pattern.endswith("/"):
            return name.startswith(pattern)
        return fnmatch.fnmatchcase(name, pattern) and name.count("/") == pattern.count("/")


#: every file of a pack, in the README's order
FILES: tuple[File, ...] = (
    File(README, "this file"),
    File(MANIFEST, "SHA-256 and size of every other file (`files`), the flight, the input hash, the software, the "
                   "fingerprint of the signing key (`signed_by`, null: not signed); keys sorted"),
    File(SIGNATURE, f"the Ed25519 signature of the exact bytes of `{MANIFEST}` (hex); check it with the signer's "
                    "public key", SIGNED),
    File(MARGINS, "the margins: one row per segment, source and method; each row carries its segment window, "
                  "settings hash and input hash"),
    File(RESULTS_JSON, "everything behind the CSV and the report (typed, versioned results; provenance of every "
                       "input with its SHA-256)"),
    File(SCHEMA, "the JSON Schema of `results.json`"),
    File(f"{RESULTS}/report.html", "the flight report (self-contained HTML)", IF_PRESENT),
    File(f"{RESULTS}/report.pdf", "the same report as PDF", IF_PRESENT),
    File(f"{RESULTS}/figures/", "the report's figures (PNG)", IF_PRESENT),
    File(LOG, "the flight log, exactly as read", IF_PRESENT),
    File(LOG_REF, "the SHA-256 and size of the flight log (made with `--no-inputs`: the log itself is not in the "
                  "pack)", IF_PRESENT),
    File(IMPORT, "the summary `margins import` wrote beside the log it made: the SHA-256 of the source file, of "
                 "its map and of the log (`log.sha256`), and how each channel was converted and resampled", IF_PRESENT),
    File(f"{AIRCRAFT_DIR}/*.toml", "the exact aircraft file the run used"),
    File(SETTINGS, f"the exact settings file the run used (its `[run] overrides_dir` is replaced by `{OVERRIDES_DIR}`)"),
    File(f"{OVERRIDES_DIR}/", "the segment override file the run used, if any (`flight_<NNN>.toml`)"),
    File(SOFTWARE, "the software's name, version and git commit (`unknown` when not recorded)"),
    File(LOCK, f"the exact version of every runtime dependency: `pip install -r {LOCK}`"),
    File(PLATFORM, "the Python version, operating system, machine and C library it ran on"),
    File(f"{SOURCE}/pipeline/", f"the source of the code that ran: every installed file of the `pipeline` package, "
                                f"its report templates (`{SOURCE}/pipeline/templates/`) and default configurations "
                                f"(`{SOURCE}/pipeline/configs/`)"),
)


def file_of(name: str, flight: int) -> File | None:
    """The :class:`File` of the layout that the pack's file ``name`` is (None: not a file of the layout)."""
    return next((f for f in FILES if f.holds(name, flight)), None)


def listed(flight: int, names: list[str], *, signed: bool) -> list[File]:
    """The files the README's table lists for the pack of ``flight`` holding ``names`` (its own files apart)."""
    return [f for f in FILES if f.when == ALWAYS or (f.when == SIGNED and signed)
            or (f.when == IF_PRESENT and any(f.holds(n, flight) for n in names))]


def table(flight: int, names: list[str], *, signed: bool) -> str:
    """The README's table of what each file is (Markdown, a line per file), for the pack of ``flight``."""
    rows = [f"| `{f.name(flight)}` | {f.what} |\n" for f in listed(flight, names, signed=signed)]
    return "| file | what it is |\n|---|---|\n" + "".join(rows)


__all__ = ["FILES", "File", "file_of", "listed", "table", "of_flight", "log_name", "log_ref_name", "import_name",
           "overrides_name",
           "NNN", "README", "MANIFEST", "SIGNATURE", "OWN", "RESULTS", "MARGINS", "RESULTS_JSON", "SCHEMA", "INPUTS",
           "LOG", "LOG_REF", "IMPORT", "SETTINGS", "AIRCRAFT_DIR", "OVERRIDES_DIR", "OVERRIDES", "SOFTWARE", "LOCK", "PLATFORM",
           "SOURCE", "ALWAYS", "SIGNED", "IF_PRESENT"]

"""One family of errors, one rule from errors to exit codes.

Every fault the product anticipates is a :class:`MarginsError`.  Its message is
complete on its own (it names the file and, where they apply, the key, the
channel and the time range), and its context is also kept in attributes so that
a campaign record or a log line can show it without parsing the text.

Exit codes (the same for every command, DESIGN.md §5 and ``docs/cli.md``):

* ``0``: everything asked for was produced.
* ``1``: something failed and the rest was still produced: a flight log that
  breaks the contract, a report that could not be completed, an output that
  could not be written, a segment that failed, an internal error.
* ``2``: a usage or configuration fault (command line, settings file, aircraft
  file, segment overrides).  ``margins campaign`` returns 2 only for its own
  command line or settings file, before any flight runs; a flight that fails for
  any reason, its aircraft file included, is recorded and gives 1.

Anything else raised inside the pipeline is a bug: the command reports it as an
*internal error* in one line (``--debug`` or ``MARGINS_DEBUG=1`` shows the
traceback) and exits 1.
"""
from __future__ import annotations

import os

EXIT_OK = 0  #: everything produced
EXIT_FAILED = 1  #: some flight, segment, log, report or output failed; the rest was produced
EXIT_USAGE = 2  #: usage or configuration fault


class MarginsError(Exception):
    """Base of every anticipated fault.

    Parameters
    ----------
    message
        The whole message, file (and key, channel, time) included.
    file, key, channel
        Context: the file at fault, the TOML key, the flight-log channel.
    t0_s, t1_s
        Log time range concerned, s.
    stage
        The pipeline stage in which it arose (set by :func:`pipeline.run.run_flight`).
    """

    exit_code: int = EXIT_FAILED
    #: what kind of fault, in words (campaign records, log rows)
    kind: str = "error"

    def __init__(self, message: str, *, file=None, key: str | None = None, channel: str | None = None,
                 t0_s: float | None = None, t1_s: float | None = None, stage: str | None = None):
        super().__init__(message)
        self.file = None if file is None else str(file)
        self.key = key
        self.channel = channel
        self.t0_s = t0_s
        self.t1_s = t1_s
        self.stage = stage

    @property
    def message(self) -> str:
        return str(self)


class UsageError(MarginsError):
    """A command line that cannot be used (missing flight log, bad option value)."""

    exit_code = EXIT_USAGE
    kind = "usage error"


class ConfigError(MarginsError):
    """A configuration file that cannot be used; the message names file and key."""

    exit_code = EXIT_USAGE
    kind = "configuration error"


class SettingsError(ConfigError):
    """The run settings file (``--config``)."""


class AircraftConfigError(ConfigError):
    """An aircraft TOML that breaks the contract."""


class SegmentOverrideError(ConfigError):
    """A manual segment override file."""


class CampaignConfigError(ConfigError):
    """A simulator campaign definition."""


class FlightLogError(MarginsError):
    """A flight log that breaks the contract; the message names file, channel and time."""

    kind = "flight-log error"


class ReportError(MarginsError):
    """The report could not be completed (e.g. no PDF without Pango); the message says why."""

    kind = "report error"


class OutputError(MarginsError):
    """An output that could not be written (directory, permissions, full disk)."""

    kind = "output error"


class OutputUsageError(OutputError):
    """An output the command line's ``--out`` cannot take: a file where a directory goes, no write permission
    (a usage error: nothing was written or replaced)."""

    exit_code = EXIT_USAGE


class ResultsFileError(MarginsError):
    """A results file that cannot be read back (another schema version, not a results file)."""

    kind = "results-file error"


class SegmentError(MarginsError):
    """A segment whose data cannot support the analysis; fails that segment only.

    ``status`` is the status word (:class:`pipeline.estimate.status.Status`) the
    segment's rows carry, e.g. ``"too short"`` or ``"bad data"``.
    """

    kind = "segment error"

    def __init__(self, message: str, *, status: str = "bad data", **context):
        super().__init__(message, **context)
        self.status = status


class InternalError(MarginsError):
    """A bug: an exception the pipeline did not anticipate, wrapped with its stage."""

    kind = "internal error"


def exit_code(exc: BaseException) -> int:
    """The exit code of a command that stopped on ``exc`` (the module's rule)."""
    return exc.exit_code if isinstance(exc, MarginsError) else EXIT_FAILED


def debug_enabled(flag: bool = False) -> bool:
    """``--debug`` or ``MARGINS_DEBUG`` set to anything but empty / ``0``."""
    return bool(flag) or os.environ.get("MARGINS_DEBUG", "") not in ("", "0")


__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "MarginsError", "UsageError", "ConfigError", "SettingsError",
           "AircraftConfigError", "SegmentOverrideError", "CampaignConfigError", "FlightLogError", "ReportError",
           "OutputError", "OutputUsageError", "ResultsFileError", "SegmentError", "InternalError", "exit_code", "debug_enabled"]

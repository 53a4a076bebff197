"""Foreign flight logs in: ``margins import`` of CSV, MATLAB (v5 and v7.3), HDF5 and ASAM MDF files into the
contract's Parquet log, and the same formats out for ``margins simulate --format`` (docs/import.md).

A floor of its own, right above :mod:`pipeline.io` (whose contract it writes, and whose checks it runs on what it
makes) and below everything that reads logs.  The format readers sit here, not in ``io``: ``io`` reads and writes
the one contract; h5py and asammdf are optional (the ``import`` extra).

* :mod:`.units` -- the unit table: each unit's quantity and conversion (percent of stick travel, an airspeed's Mach number).
* :mod:`.mapfile` -- ``MAP.toml``: the source path, unit, sign, scale and offset of each contract column, validated.
* :mod:`.sources` -- the format readers: CSV (pyarrow), MATLAB v5 (scipy.io), MATLAB v7.3 and HDF5 (h5py), MDF (asammdf).
* :mod:`.timebase` -- every channel onto the log's uniform grid: jitter absorbed, anti-aliased when faster, gaps kept.
* :mod:`.checks` -- the checks at the door: values that do not fit their declared unit's physical range.
* :mod:`.summary` -- the per-channel summary, printed and kept as ``flight_<NNN>.import.json``.
* :mod:`.importer` -- one import: read, convert, resample, check, then write the log and its summary together.
* :mod:`.writers` -- the format writers (the readers' inverse), as bytes.
* :mod:`.export` -- a log exported as a data unit's file with its ``MAP.toml`` (``margins simulate --format``).
* :mod:`.cli` -- ``margins import`` and ``margins simulate --format``: the command line's side.
"""

"""Files in and out: the configuration files, the flight log, segment overrides, the outputs.

* :mod:`.toml` -- TOML configuration files: the typed-table base and the one validator, its messages reworded.
* :mod:`.model_tables` -- the ``[model.<configuration>]`` short-period tables of an aircraft file, their grid rules.
* :mod:`.aircraft_file` -- aircraft definition files ``<aircraft_dir>/<name>.toml``: their schema and loader.
* :mod:`.channels` -- the flight-log contract's columns, in order.
* :mod:`.plausibility_config` -- the ``[data]`` settings table: the thresholds of the flight-data checks.
* :mod:`.plausibility` -- the flight-data checks: values no sensor can give, windows no aircraft can fly.
* :mod:`.flightlog` -- flight-log ingest: read ``flight_<NNN>.parquet`` and check it against the contract.
* :mod:`.flightlog_write` -- writing flight logs, the inverse of reading them.
* :mod:`.overrides` -- manual segment override files: where they are, how they are read and validated.
* :mod:`.outdir` -- a flight's output directory, replaced as a whole (never half of one run's results).
* :mod:`.atomic` -- atomic file writes, the one writer of every output (a reader sees the old or the whole new file).
"""

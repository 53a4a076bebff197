"""Writing flight logs: the inverse of :func:`pipeline.io.flightlog.read_flight`."""
from __future__ import annotations

from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .atomic import atomic_write
from .channels import BOOL_CHANNELS, FLOAT_CHANNELS


def flight_table(df: pd.DataFrame, *, flight: int, aircraft: str, sample_rate_hz: float,
                 extra_metadata: dict[str, str] | None = None, contract_types: bool = False) -> pa.Table:
    """The Arrow table :func:`write_flight` writes (its parameters); for a caller that writes the bytes itself."""
    meta = {"flight": str(int(flight)), "aircraft": str(aircraft), "sample_rate_hz": repr(float(sample_rate_hz))}
    meta.update(extra_metadata or {})
    md = {k.encode(): str(v).encode() for k, v in meta.items()}
    if contract_types:
        fields = [pa.field(c, pa.float64()) for c in FLOAT_CHANNELS] + [pa.field(c, pa.bool_()) for c in BOOL_CHANNELS]
        return pa.Table.from_arrays([pa.array(df[fl.name].to_numpy(), type=fl.type) for fl in fields],
                                    schema=pa.schema(fields, metadata=md))
    table = pa.Table.from_pandas(df, preserve_index=False)  # as it is, pandas' own metadata kept
    return table.replace_schema_metadata({**(table.schema.metadata or {}), **md})


def write_flight(df: pd.DataFrame, path, *, flight: int, aircraft: str, sample_rate_hz: float,
                 extra_metadata: dict[str, str] | None = None, contract_types: bool = False) -> Path:
    """Write ``df`` as a flight log with the contract's schema metadata; the inverse of :func:`read_flight`.

    Parameters
    ----------
    df : DataFrame
        The samples.
    path : str or path-like
        ``flight_<NNN>.parquet``, written atomically (:func:`pipeline.io.atomic.atomic_write`).
    flight, aircraft, sample_rate_hz
        The schema metadata (stored as ``str(int)``, ``str``, ``repr(float)``).
    extra_metadata : dict, optional
        More schema-metadata keys (values stored as ``str``), after those three.
    contract_types : bool
        ``True`` (the simulator): exactly the contract channels in contract order as
        float64 / bool and no other schema metadata (no pandas metadata), so the bytes
        depend on the values only.  ``False`` (default, for tests): ``df`` as it is (extra
        columns, float32 / integer dtypes, NaN, pandas metadata), to write off-contract logs.

    Returns
    -------
    Path
        ``path``.
    """
    table = flight_table(df, flight=flight, aircraft=aircraft, sample_rate_hz=sample_rate_hz,
                         extra_metadata=extra_metadata, contract_types=contract_types)
    return atomic_write(Path(path), lambda tmp: pq.write_table(table, tmp))


__all__ = ["flight_table", "write_flight"]

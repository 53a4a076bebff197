"""The live tests' helpers: a flight log of the campaign with its metadata, and its bytes as a telemetry stream."""
import io

import pyarrow.parquet as pq

from pipeline.live.stream import write_stream


def flight_log(campaign_dir, n):
    """``(DataFrame, schema metadata)`` of ``flight_<n>.parquet``."""
    t = pq.read_table(campaign_dir / f"flight_{n:03d}.parquet")
    return t.to_pandas(), {k.decode(): v.decode() for k, v in t.schema.metadata.items()}


def stream_bytes(df, md) -> bytes:
    """``df`` as the Arrow IPC stream ``margins simulate --live`` writes (end-of-stream marker included)."""
    buf = io.BytesIO()
    write_stream(df, buf, flight=int(md["flight"]), aircraft=md["aircraft"], sample_rate_hz=float(md["sample_rate_hz"]),
                 speed=None)
    return buf.getvalue()

"""Writing and reading one run's folder (SPEC §7), atomically: temp name, then rename."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

TIMESERIES, METRICS, PROVENANCE = "timeseries.parquet", "metrics.json", "provenance.json"
MCAP, LAYOUT, CONFIG = "run.mcap", "foxglove_layout.json", "config.yaml"


def atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")


def write_json(path: Path, obj) -> None:
    """JSON with NaN and Infinity tokens allowed (Python's json reads them back)."""
    atomic_write_bytes(Path(path), json.dumps(obj, indent=2, sort_keys=True, default=_json_default).encode())


def write_timeseries(path: Path, series: dict, dtype: str = "float32") -> None:
    """Full-rate series as parquet (zstd, byte-stream-split); ``t`` always float64."""
    table = pa.table({k: np.ascontiguousarray(v, dtype=np.float64 if k == "t" else dtype)
                      for k, v in series.items()})
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp, compression="zstd", compression_level=3, use_byte_stream_split=True,
                   use_dictionary=False)
    os.replace(tmp, path)


def finished_record(run_dir: Path) -> dict | None:
    """A run folder's metrics.json when the run is complete (status ok or diverged), else None."""
    try:
        rec = json.loads((Path(run_dir) / METRICS).read_text())
    except (OSError, ValueError):
        return None
    return rec if rec.get("status") in ("ok", "diverged") else None

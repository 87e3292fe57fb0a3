"""Writing and reading one run's folder (SPEC §7), atomically: temp name, then rename.

A kill at any moment leaves every file either complete or absent (rename is atomic), and
metrics.json, written last, marks the run complete. Files are not fsynced, which would cost
milliseconds a file on local disks and far more on cluster file systems; after a power cut,
:func:`finished_record` also checks the time series' parquet footer, so a run whose data did
not reach the disk is redone rather than reused.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ...core.status import FINISHED
from ...names import HYDRA_DIR, METRICS, TIMESERIES


def run_dirs(sweep_dir: Path) -> list[Path]:
    """Folders below ``sweep_dir`` holding a run record (``metrics.json``), sorted."""
    return sorted(p.parent for p in Path(sweep_dir).rglob(METRICS) if HYDRA_DIR not in p.parts)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
    os.replace(tmp, path)


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")


def json_bytes(obj) -> bytes:
    """JSON with NaN and Infinity tokens allowed (Python's json reads them back)."""
    return json.dumps(obj, indent=2, sort_keys=True, default=_json_default).encode()


def write_json(path: Path, obj) -> None:
    atomic_write_bytes(Path(path), json_bytes(obj))


def write_timeseries(path: Path, series: dict, dtype: str = "float32") -> None:
    """Full-rate series as parquet (zstd, byte-stream-split); ``t`` always float64."""
    table = pa.table({k: np.ascontiguousarray(v, dtype=np.float64 if k == "t" else dtype)
                      for k, v in series.items()})
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp, compression="zstd", compression_level=3, use_byte_stream_split=True,
                   use_dictionary=False)
    os.replace(tmp, path)


def _has_parquet_footer(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            fh.seek(-4, os.SEEK_END)
            return fh.read(4) == b"PAR1"
    except OSError:
        return False


def finished_record(run_dir: Path) -> dict | None:
    """A run folder's metrics.json when the run is complete (status ok, lost or diverged, and its
    timeseries.parquet ends in a parquet footer), else None."""
    try:
        rec = json.loads((Path(run_dir) / METRICS).read_text())
    except (OSError, ValueError):
        return None
    if rec.get("status") not in FINISHED or not _has_parquet_footer(Path(run_dir) / TIMESERIES):
        return None
    return rec

"""Writing and reading one run's folder (SPEC §7), atomically: temp name, then rename.

A kill at any moment leaves every file either complete or absent (rename is atomic), and
metrics.json, written last, marks the run complete. Temporary names are unique per writer
(process id and a random part), so two processes writing one folder never share one, and a
write that fails removes its temporary file. :func:`run_lock` serialises the processes that
compute one run (two identical sweeps into one folder: the second waits, then reuses). Files are not fsynced, which would cost
milliseconds a file on local disks and far more on cluster file systems; after a power cut,
:func:`finished_record` also checks the time series' parquet footer and every file against the
checksums recorded when the run was written, so a run whose data did not reach the disk, or
changed since, is redone rather than reused.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import secrets
import stat
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ...core.status import FINISHED
from ...names import HYDRA_DIR, METRICS, RUN_LOCK, TIMESERIES, TMP_SUFFIX

#: timeseries.parquet's key-value metadata key of what the loops logged (:func:`write_timeseries`)
LOOPS_KEY = "wmr_exp.loops"
MAX_LOOPS_BYTES = 1 << 16
CHECKSUMS = "checksums.json"  # a run's files' SHA-256 and sizes, as written (before metrics.json)


def run_dirs(sweep_dir: Path) -> list[Path]:
    """Folders below ``sweep_dir`` holding a run record (``metrics.json``), sorted; symbolic
    links are not followed (a run folder is a real folder inside the sweep)."""
    out = []
    for folder, dirs, files in os.walk(sweep_dir):
        dirs[:] = sorted(d for d in dirs if d != HYDRA_DIR)
        path = Path(folder)
        if METRICS in files and not (path / METRICS).is_symlink():
            out.append(path)
    return sorted(out)


def temp_path(path: Path) -> Path:
    """A temporary name beside ``path``, unique to this writer (hidden, ends in .tmp)."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}{TMP_SUFFIX}")


@contextlib.contextmanager
def atomic_target(path: Path):
    """Yield a temporary path to write; on success it is renamed onto ``path``, on any
    failure (including an interrupt) it is removed and the error goes on."""
    path = Path(path)
    tmp = temp_path(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: Path, data: bytes) -> None:
    with atomic_target(path) as tmp, open(tmp, "xb") as fh:
        fh.write(data)


@contextlib.contextmanager
def run_lock(run_dir: Path):
    """Hold an exclusive ``flock`` on ``run_dir/.lock`` (created if needed) while computing or
    writing that run: a second process blocks until the first is done. The lock goes with the
    process (a killed holder releases it)."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    fd = os.open(run_dir / RUN_LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    try:
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
                break
            except InterruptedError:  # pragma: no cover - retried as the docs advise
                continue
        yield
    finally:
        os.close(fd)  # releases the lock


def is_disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` says that nothing more can be written (disk full, quota, read-only)."""
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS)


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")


def json_bytes(obj) -> bytes:
    """JSON with NaN and Infinity tokens allowed (Python's json reads them back)."""
    return json.dumps(obj, indent=2, sort_keys=True, default=_json_default).encode()


def write_json(path: Path, obj) -> None:
    atomic_write_bytes(Path(path), json_bytes(obj))


def write_timeseries(path: Path, series: dict, dtype: str = "float32", loops: dict | None = None) -> None:
    """Full-rate series as parquet (LZ4, byte-stream-split: read by pandas, polars and DuckDB);
    ``t`` always float64. ``loops`` (:func:`wmr_exp.core.controllers.loop.loop_outputs`: the
    shared columns each loop filled, its own signals and their units) goes into the file's
    key-value metadata as JSON under :data:`LOOPS_KEY` (:func:`read_loop_outputs`)."""
    with np.errstate(over="ignore"):  # a diverged run's last sample may exceed float32: inf, as it diverged
        table = pa.table({k: np.ascontiguousarray(v, dtype=np.float64 if k == "t" else dtype)
                          for k, v in series.items()})
    if loops:
        table = table.replace_schema_metadata({LOOPS_KEY: json.dumps(loops, sort_keys=True)})
    with atomic_target(Path(path)) as tmp:
        pq.write_table(table, tmp, compression="lz4", use_byte_stream_split=True,
                       use_dictionary=False)


def read_loop_outputs(path: Path) -> dict:
    """What the loops of a run logged, from its timeseries.parquet at ``path`` (the footer only):
    ``{part: {"name", "module", "columns": [...], "signals": [{"name", "unit"}, ...]}}`` as
    :func:`write_timeseries` stored it, ``{}`` for a file written without it. The file is
    untrusted: ValueError for a record that is too large or not of that shape."""
    from ...untrusted import read_parquet_kv

    try:
        raw = read_parquet_kv(path, LOOPS_KEY, max_value=MAX_LOOPS_BYTES)
    except OSError as exc:
        raise ValueError(f"{path}: {exc}") from None
    return parse_loop_outputs(raw, str(path))


def parse_loop_outputs(raw: bytes | None, what: str) -> dict:
    """The record of :func:`read_loop_outputs` from the metadata value ``raw`` (None: ``{}``);
    ValueError naming ``what`` for a value that is too large, too deep or not of that shape."""
    from ...untrusted import Unsafe, load_json_bounded

    if not raw:
        return {}
    if len(raw) > MAX_LOOPS_BYTES:
        raise ValueError(f"{what}: {LOOPS_KEY} is {len(raw)} bytes, more than a run writes ({MAX_LOOPS_BYTES})")
    try:
        loops = load_json_bounded(raw, f"{what}: {LOOPS_KEY}", max_depth=6, max_values=5000)
    except Unsafe as exc:
        raise ValueError(str(exc)) from None

    def strings(items, keys=None) -> bool:
        return isinstance(items, list) and all(
            isinstance(x, str) if keys is None else
            isinstance(x, dict) and set(x) == keys and all(isinstance(v, str) for v in x.values()) for x in items)

    def params(items) -> bool:  # absent from a series written before the record had them
        return isinstance(items, list) and all(
            isinstance(x, dict) and set(x) == {"name", "unit", "allowed", "default"}
            and all(isinstance(x[k], str) for k in ("name", "unit", "allowed")) for x in items)

    ok = isinstance(loops, dict) and set(loops) <= {"outer", "inner"} and all(
        isinstance(rec, dict) and set(rec) - {"params"} == {"name", "module", "columns", "signals"}
        and isinstance(rec["name"], str) and isinstance(rec["module"], str) and strings(rec["columns"])
        and strings(rec["signals"], {"name", "unit"}) and params(rec.get("params", [])) for rec in loops.values())
    if not ok:
        raise ValueError(f"{what}: {LOOPS_KEY} is not a record of the loops' columns and signals")
    return loops


def _has_parquet_footer(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            fh.seek(-4, os.SEEK_END)
            return fh.read(4) == b"PAR1"
    except OSError:
        return False


def file_digest(path: Path) -> dict:
    """``{"sha256": ..., "bytes": ...}`` of a regular file (no link followed), streamed."""
    h, n = hashlib.sha256(), 0
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise OSError(errno.EINVAL, "not a regular file", str(path))
        while block := fh.read(1 << 20):
            h.update(block)
            n += len(block)
    return {"sha256": h.hexdigest(), "bytes": n}


def write_checksums(run_dir: Path, names) -> None:
    """Record the SHA-256 and size of the run's files ``names`` (those that exist) in
    ``checksums.json``: written before metrics.json, checked when the run is reused."""
    run_dir = Path(run_dir)
    write_json(run_dir / CHECKSUMS, {n: file_digest(run_dir / n) for n in names if (run_dir / n).is_file()})


def checksums_match(run_dir: Path) -> bool:
    """Whether every file ``checksums.json`` names (timeseries.parquet among them) still has the
    size and SHA-256 recorded when the run was written."""
    from ...untrusted import Unsafe, read_json

    try:
        sums = read_json(Path(run_dir) / CHECKSUMS, 2**20)
        if not isinstance(sums, dict) or TIMESERIES not in sums:
            return False
        for name, want in sums.items():
            path = Path(run_dir) / str(name)
            if not isinstance(want, dict) or "/" in str(name) or path.lstat().st_size != want.get("bytes") \
                    or file_digest(path) != want:
                return False
    except (OSError, Unsafe):
        return False
    return True


def finished_record(run_dir: Path) -> dict | None:
    """A run folder's metrics.json when the run is complete: a finished status (ok, diverged or
    lost), its timeseries.parquet ends in a parquet footer, and its files have the checksums
    recorded when it was written (``checksums.json``: flipped bytes, a truncated or replaced
    file make it be redone); else None."""
    from ...untrusted import Unsafe, read_json

    try:
        rec = read_json(Path(run_dir) / METRICS, 2**24)
    except Unsafe:
        return None
    if not isinstance(rec, dict) or rec.get("status") not in FINISHED \
            or not _has_parquet_footer(Path(run_dir) / TIMESERIES) or not checksums_match(run_dir):
        return None
    return rec

"""Bounded parquet reading (part of :mod:`wmr_exp.untrusted`): caps from the footer, then from
every page's own header (walked in Thrift's compact protocol, never trusting the footer's sizes),
then string columns read as dictionaries and their decoded size checked before decoding."""

from __future__ import annotations

import os
from pathlib import Path

from .files import MiB, TooLarge, Unsafe, open_inside, open_regular, shown

_WIDTH = {"BOOLEAN": 1, "INT32": 4, "INT64": 8, "INT96": 12, "FLOAT": 4, "DOUBLE": 8}


def check_parquet_metadata(meta, what: str, max_rows: int, max_columns: int, max_bytes: int,
                           columns=None) -> int:
    """The bytes the columns (``columns``: those only) take uncompressed, from the footer: per
    column chunk its ``total_uncompressed_size`` (dictionary page included) or its values times
    their width, whichever is larger. TooLarge when rows, columns or bytes pass their caps."""
    if meta.num_rows > max_rows:
        raise TooLarge(what, "rows", meta.num_rows, max_rows)
    if meta.num_columns > max_columns:
        raise TooLarge(what, "columns", meta.num_columns, max_columns)
    schema = meta.schema
    for j in range(meta.num_columns):
        if schema.column(j).max_repetition_level > 0 or schema.column(j).max_definition_level > 1:
            raise Unsafe(f"{what}: column {shown(schema.column(j).path, 60)} is nested (not read: a table of "
                         "plain columns is expected)")
    total = 0
    for i in range(meta.num_row_groups):
        rg = meta.row_group(i)
        for j in range(rg.num_columns):
            c = rg.column(j)
            if columns is not None and c.path_in_schema not in columns:
                continue
            width = _WIDTH.get(c.physical_type, 0) or (schema.column(j).length or 0)
            size = max(c.total_uncompressed_size, max(c.num_values, rg.num_rows) * width, 0)
            total += size
            if total > max_bytes:
                raise TooLarge(what, f"bytes uncompressed (at column {shown(c.path_in_schema, 40)} of row group "
                                     f"{i}, dictionary pages included)", total, max_bytes)
    return total


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    n = shift = 0
    while True:
        b = buf[i]
        n, i, shift = n | (b & 0x7F) << shift, i + 1, shift + 7
        if not b & 0x80:
            return n, i
        if shift > 63:
            raise ValueError("varint too long")


def _thrift(buf: bytes, i: int, t: int, depth: int = 0, in_list: bool = False):
    """(a Thrift compact value of type ``t`` at ``i``: ints decoded, structs as {field: value}, the
    rest skipped as None; the next offset)."""
    if depth > 16:
        raise ValueError("nested too deep")
    if t in (1, 2):
        return t == 1, i + in_list
    if t == 3:
        return buf[i], i + 1
    if t in (4, 5, 6):
        v, i = _varint(buf, i)
        return v >> 1 ^ -(v & 1), i
    if t in (7, 8):
        n, i = (8, i) if t == 7 else _varint(buf, i)
        return None, i + n
    if t in (9, 10, 11):
        if t == 11:
            n, i = _varint(buf, i)
            kinds = (buf[i] >> 4, buf[i] & 15) if n else ()
            i += bool(n)
        else:
            n, kinds, i = buf[i] >> 4, (buf[i] & 15,), i + 1
            n, i = _varint(buf, i) if n == 15 else (n, i)
        for _ in range(n):
            for k in kinds:
                i = _thrift(buf, i, k, depth + 1, True)[1]
        return None, i
    if t != 12:
        raise ValueError(f"Thrift type {t}")
    fields, fid = {}, 0
    while buf[i]:
        h, i = buf[i], i + 1
        fid, i = (fid + (h >> 4), i) if h >> 4 else _thrift(buf, i, 4)
        fields[fid], i = _thrift(buf, i, h & 15, depth + 1)
    return fields, i + 1


def check_pages(fh, meta, what: str, max_bytes: int, columns=None) -> None:
    """Every page header of the column chunks read (``columns``), walked from the file: the sizes
    a reader decompresses to are the pages' own, which the footer need not state truly.
    TooLarge when they pass ``max_bytes`` in all; Unsafe for a header that is not one."""
    total = 0
    for r in range(meta.num_row_groups):
        rg = meta.row_group(r)
        for j in range(rg.num_columns):
            c = rg.column(j)
            if columns is not None and c.path_in_schema not in columns:
                continue
            pos = c.dictionary_page_offset if c.has_dictionary_page and c.dictionary_page_offset else c.data_page_offset
            end = pos + c.total_compressed_size
            while pos < end:
                fh.seek(pos)
                buf = fh.read(min(end - pos, 2**16))
                while True:
                    try:
                        header, n = _thrift(buf, 0, 12)
                        break
                    except IndexError:
                        if len(buf) >= min(end - pos, 16 * MiB):
                            raise Unsafe(f"{what}: a damaged page header in column "
                                         f"{shown(c.path_in_schema, 40)}") from None
                        buf += fh.read(min(end - pos, 16 * MiB) - len(buf))
                    except ValueError as exc:
                        raise Unsafe(f"{what}: a damaged page header ({exc})") from None
                size, packed = header.get(2), header.get(3)
                if not (isinstance(size, int) and isinstance(packed, int) and size >= 0 and packed >= 0):
                    raise Unsafe(f"{what}: a page header with no sizes in column {shown(c.path_in_schema, 40)}")
                total += size
                if total > max_bytes:
                    raise TooLarge(what, f"bytes of pages uncompressed (their own headers, at column "
                                         f"{shown(c.path_in_schema, 40)})", total, max_bytes)
                pos += n + packed


def _is_text(t) -> bool:
    import pyarrow as pa

    return pa.types.is_string(t) or pa.types.is_large_string(t) or pa.types.is_binary(t) \
        or pa.types.is_large_binary(t)


def read_parquet_bounded(path, what: str | None = None, *, root: Path | None = None, columns=None,
                         max_rows: int = 10_000_000, max_columns: int = 10_000, max_bytes: int = 256 * MiB,
                         pandas: bool = False, use_threads: bool = True):
    """A parquet file as a ``pyarrow.Table`` (``columns``: those only; ``pandas``: as a DataFrame,
    its pandas metadata applied, which may be damaged too), bounded: the file is a
    regular one (``root``: ``path`` is a name inside it, :func:`open_inside`), its size, rows,
    columns and uncompressed bytes are checked on the footer (:func:`check_parquet_metadata`),
    its string columns are read as dictionaries and their decoded size (each row's string,
    however often a dictionary repeats it) is checked before they are decoded; ``use_threads``:
    pyarrow's thread pool (False is cheaper for a small file). Unsafe otherwise."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    what = what or shown(Path(path).name if root is None else path, 80)
    fd = open_inside(root, path) if root is not None else open_regular(str(path), None, what)
    with os.fdopen(fd, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size > max_bytes:
            raise TooLarge(what, "bytes", size, max_bytes)
        try:
            meta = pq.read_metadata(fh)
            schema = meta.schema.to_arrow_schema()
        except (pa.ArrowException, OSError, ValueError) as exc:
            raise Unsafe(f"{what}: not a readable parquet file ({shown(exc, 100)})") from None
        if columns is not None:
            columns = [c for c in columns if c in schema.names]
        budget = max_bytes - check_parquet_metadata(meta, what, max_rows, max_columns, max_bytes, columns)
        check_pages(fh, meta, what, max_bytes, columns)
        text = [f.name for f in schema if _is_text(f.type) and (columns is None or f.name in columns)]
        try:
            table = pq.ParquetFile(fh, metadata=meta, read_dictionary=text).read(
                columns=columns, use_pandas_metadata=True, use_threads=use_threads)
        except (pa.ArrowException, OSError, ValueError) as exc:
            raise Unsafe(f"{what}: not a readable parquet file ({shown(exc, 100)})") from None
    for i, name in enumerate(table.column_names):
        col = table.column(i)
        if not (pa.types.is_dictionary(col.type) and _is_text(col.type.value_type)):
            continue
        for chunk in col.chunks:  # what decoding it would take (pandas' astype(str) of a categorical too)
            budget -= pc.sum(pc.take(pc.binary_length(chunk.dictionary), chunk.indices)).as_py() or 0
            if budget < 0:
                raise TooLarge(what, f"bytes of strings decoded (column {shown(name, 40)}, its dictionary's "
                                     "values repeated)", max_bytes - budget, max_bytes)
        if name in text:  # read as a dictionary here only: decoded, as pyarrow would have read it
            value_type = col.type.value_type
            table = table.set_column(i, table.schema.field(i).with_type(value_type), pa.chunked_array(
                [c.dictionary_decode() for c in col.chunks], type=value_type))
    if not pandas:
        return table
    try:
        return table.to_pandas()
    except Exception as exc:  # noqa: BLE001 - damaged pandas metadata raises KeyError, TypeError, ...
        raise Unsafe(f"{what}: not a readable parquet file (pandas metadata: {type(exc).__name__}: "
                     f"{shown(exc, 80)})") from None


def read_parquet_kv(path, key: str, *, root: Path | None = None, max_footer: int = 16 * MiB,
                    max_value: int = MiB) -> bytes | None:
    """The value of ``key`` in a parquet file's key-value metadata (None when absent), read from
    its footer only: a regular file (``root``: ``path`` is a name inside it) whose footer, as its
    last 8 bytes state it, is at most ``max_footer`` bytes, the value at most ``max_value``.
    Unsafe otherwise."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    what = shown(Path(path).name if root is None else path, 80)
    fd = open_inside(root, path) if root is not None else open_regular(str(path), None, what)
    with os.fdopen(fd, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size < 12:
            raise Unsafe(f"{what}: not a readable parquet file ({size} bytes)")
        fh.seek(size - 8)
        tail = fh.read(8)
        footer = int.from_bytes(tail[:4], "little")
        if tail[4:] != b"PAR1" or footer > size - 12:
            raise Unsafe(f"{what}: not a readable parquet file (no footer)")
        if footer > max_footer:
            raise TooLarge(what, "bytes of its footer", footer, max_footer)
        fh.seek(0)
        try:
            value = (pq.read_metadata(fh).metadata or {}).get(key.encode())
        except (pa.ArrowException, OSError, ValueError) as exc:
            raise Unsafe(f"{what}: not a readable parquet file ({shown(exc, 100)})") from None
    if value is not None and len(value) > max_value:
        raise TooLarge(what, f"bytes of the metadata value {shown(key, 40)}", len(value), max_value)
    return value

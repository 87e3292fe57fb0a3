"""A forger's tools: unpack an archive, edit it, and reseal it as the packer would (archive.json's
sizes, the RO-Crate, MANIFEST.sha256, repacked with the project's own ``zipio.write_zip``), so
that only the verifier's own checks can tell. Used by the hostile-archive tests and by
``benchmarks``-style measurements of them."""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from wmr_exp.archive import meta
from wmr_exp.archive.zipio import write_zip


def unpack(archive: Path, dest: Path) -> Path:
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(dest)
    return dest


def files(root: Path) -> dict[str, Path]:
    return {p.relative_to(root).as_posix(): p for p in sorted(root.rglob("*")) if p.is_file() and not p.is_symlink()}


def index(root: Path) -> dict:
    return json.loads((root / "archive.json").read_text())


def set_index(root: Path, doc: dict) -> None:
    (root / "archive.json").write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")


def _crate(root: Path, doc: dict) -> None:
    version = json.loads((root / "code/version.json").read_text())
    env = json.loads((root / "environment/environment.json").read_text())
    code = {k: version.get(k) for k in ("package_version", "git_commit", "git_dirty", "code_hash")}
    sizes = {k: p.stat().st_size for k, p in files(root).items()
             if k not in ("ro-crate-metadata.json", "MANIFEST.sha256")}
    sizes["MANIFEST.sha256"] = None
    data = meta.crate_json(sizes, doc["runs"], doc["sweeps"], code, env, doc["created"], doc["options"])
    (root / "ro-crate-metadata.json").write_bytes(data)


def reseal(root: Path, out: Path | None = None, sizes: bool = True, crate: bool = True) -> Path:
    """Rewrite archive.json's sizes, the RO-Crate and MANIFEST.sha256 for the (edited) tree, as a
    forger would; repack it with write_zip when ``out``."""
    try:
        doc = index(root)
    except (ValueError, RecursionError):
        doc = None
    if sizes and isinstance(doc, dict) and isinstance(doc.get("sizes"), dict):
        doc["sizes"] = {k: p.stat().st_size for k, p in files(root).items() if k in doc["sizes"]}
        set_index(root, doc)
    if crate and isinstance(doc, dict):
        try:
            _crate(root, doc)
        except (OSError, ValueError, KeyError, TypeError):
            pass  # an index too broken for a crate: the forgery is elsewhere
    listed = {k: p for k, p in files(root).items() if k != "MANIFEST.sha256"}
    lines = "".join(f"{hashlib.sha256(p.read_bytes()).hexdigest()}  {k}\n" for k, p in sorted(listed.items()))
    (root / "MANIFEST.sha256").write_text(lines)
    if out is None:
        return root
    write_zip(out, dict(files(root)))
    return out


def summary(root: Path, sweep: str = "tiny") -> pd.DataFrame:
    return pd.read_parquet(root / "sweeps" / sweep / "metrics.parquet")


def set_summary(root: Path, df: pd.DataFrame, sweep: str = "tiny") -> None:
    df.to_parquet(root / "sweeps" / sweep / "metrics.parquet", index=False)


def dictionary_bomb(path: Path, rows: int, columns: dict | None = None, size: int = 2**20) -> None:
    """A parquet of ``rows`` rows whose string column ``run_dir`` is one ``size``-byte string
    (dictionary-encoded: a few KB on disk, rows x size decoded), beside ``columns``."""
    arr = pa.DictionaryArray.from_arrays(pa.array([0] * rows, pa.int32()), pa.array(["x" * size]))
    table = pa.table({"run_dir": arr, **(columns or {})})
    pq.write_table(table, path, compression="zstd", store_schema=False)


# ---------------------------------------------------------------- hostile archives (issue 19, points 2-4)

def series_dictionary_bomb(root: Path, run: str, size: int = 2**20) -> None:
    """The run's timeseries.parquet with its rows and columns, plus a dictionary-encoded string
    column of one ``size``-byte string: a few KB more on disk, rows x size decoded."""
    path = root / run / "timeseries.parquet"
    table = pq.read_table(path)
    arr = pa.DictionaryArray.from_arrays(pa.array([0] * table.num_rows, pa.int32()), pa.array(["x" * size]))
    pq.write_table(table.append_column("note", arr), path, compression="zstd", store_schema=False)


def nested_json(depth: int) -> bytes:
    return b'{"a":' * depth + b"1" + b"}" * depth


def empty_objects(nbytes: int) -> bytes:
    """A JSON list of empty objects, ``nbytes`` long (json.loads: ~25 bytes of memory a byte)."""
    return b"[" + b"{}," * (nbytes // 3) + b"{}]"


def stored_zip(out: Path, root: Path, replace: dict[str, bytes]) -> Path:
    """The tree as a plain stored ZIP (not canonical), with ``replace``'s members instead: what a
    forger who does not use write_zip writes, to get a member past the ratio check."""
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as zf:
        for name, p in files(root).items():
            zf.writestr(name, replace.get(name, p.read_bytes()))
    return out


def set_config(root: Path, run: str, **sim) -> None:
    """Set ``sim.KEY = VALUE`` in the run's config.yaml."""
    import yaml

    path = root / run / "config.yaml"
    cfg = yaml.safe_load(path.read_text())
    cfg["sim"].update(sim)
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))

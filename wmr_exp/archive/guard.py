"""What ``--verify`` trusts: its own tolerances and budget, never the archive's.

An archive may come from a stranger, so everything in it is data to check, not an instruction:
the tolerances and limits are the verifier's (command-line flags, defaults here). Every file is
read through :mod:`wmr_exp.untrusted`: a regular file inside the unpacked tree (no absolute path,
no ``..``, no symbolic link on the way, no FIFO or device), its bytes capped before it is read and
its structure (JSON and YAML depth, values and aliases; parquet rows, columns and decoded bytes)
before it is parsed. The cost of the re-runs is capped too (samples a run and in all), from the
archived configs, before anything is simulated. Any text from the archive is printed on one
line, cut short, with control characters escaped.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..untrusted import (MiB, TooLarge, Unsafe, check_rel, inside, load_json_bounded,  # noqa: F401 - one place
                         load_yaml_bounded, open_inside, read_bounded, read_inside, read_parquet_bounded, shown)

# what a re-run is compared with when the code or the environment differs (README of the archive)
TOLERANCES = {
    "series_float32": {"rtol": 1e-6, "atol": 1e-9},
    "series_float64": {"rtol": 1e-9, "atol": 1e-12},
    "metrics": {"rtol": 1e-6, "atol": 1e-9},
}


@dataclass(frozen=True)
class Limits:
    """The verifier's budget: caps on unpacking, on every file it parses and on the re-runs."""

    max_bytes: int = 8 * 2**30         # total unpacked size (--max-size)
    max_ratio: float = 100.0           # unpacked / packed size, per member of at least ratio_from bytes and in all
    ratio_from: int = MiB              # smaller members are not held to max_ratio
    max_entries: int = 0xFFFF          # a plain ZIP holds no more
    max_unlisted: int = 64 * MiB       # a member whose size archive.json does not state (its metadata files)
    max_text: int = 64 * MiB           # a JSON or text file read into memory (archive.json, MANIFEST.sha256, ...)
    max_json_values: int = 1_000_000   # values (objects, arrays, items) in one JSON file
    max_depth: int = 64                # nesting of a JSON or YAML file
    max_config: int = MiB              # a run's config.yaml
    max_yaml_values: int = 100_000     # values in a YAML file, every alias expanded
    max_aliases: int = 100             # aliases in a YAML file
    max_rows: int = 10_000_000         # rows of a parquet file
    max_parquet_bytes: int = 512 * MiB  # uncompressed (and decoded) bytes of a parquet file
    max_run_samples: int = 300_000     # sim.duration / sim.dt of one re-run (--max-run-samples)
    max_total: int = 50_000_000        # samples of all re-runs together (--max-total)

    def json(self, root: Path, name: str, limit: int | None = None):
        """The JSON value of the archive's file ``name`` (bounded); Unsafe otherwise."""
        data = read_inside(root, name, self.max_text if limit is None else limit)
        return load_json_bounded(data, shown(name, 100), self.max_depth, self.max_json_values)

    def json_object(self, root: Path, name: str) -> dict:
        """:meth:`json`, which must be an object; Unsafe otherwise."""
        doc = self.json(root, name)
        if not isinstance(doc, dict):
            raise Unsafe(f"{shown(name, 100)}: not a JSON object")
        return doc

    def yaml(self, root: Path, name: str, limit: int | None = None):
        """The YAML value of the archive's file ``name`` (bounded, no tags); Unsafe otherwise."""
        data = read_inside(root, name, self.max_config if limit is None else limit)
        return load_yaml_bounded(data, shown(name, 100), self.max_depth, self.max_aliases, self.max_yaml_values)

    def parquet(self, root: Path, name: str, columns=None, max_rows: int | None = None, pandas: bool = False):
        """The archive's parquet file ``name`` as a pyarrow Table (``pandas``: a DataFrame), bounded;
        Unsafe otherwise."""
        return read_parquet_bounded(name, shown(name, 100), root=root, columns=columns,
                                    max_rows=self.max_rows if max_rows is None else max_rows,
                                    max_bytes=self.max_parquet_bytes, pandas=pandas)

    def text(self, root: Path, name: str) -> str:
        """The archive's text file ``name`` (bounded, undecodable bytes replaced)."""
        return read_inside(root, name, self.max_text).decode("utf-8", "replace")


def load_json(root: Path, name: str, limits: Limits) -> tuple[object, str]:
    """(the JSON value, "") or (None, why it cannot be read)."""
    try:
        return limits.json(root, name), ""
    except Unsafe as exc:
        return None, str(exc)

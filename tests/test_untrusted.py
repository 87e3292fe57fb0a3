"""The bounded readers of wmr_exp.untrusted (issue 19, points 2-4): files that would hang, leave
their folder or blow up an unbounded reader are refused in one line, fast, in little memory."""

from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from hostile_util import run_py
from wmr_exp.untrusted import (TooLarge, Unsafe, load_json_bounded, load_yaml_bounded, read_bounded, read_inside, shown,
                               read_parquet_bounded, read_run_file)

# an alias bomb: 9 aliases a level, 6 levels: 9**6 = 531441 strings from 300 bytes
ALIAS_BOMB = ("a: &a [x,x,x,x,x,x,x,x,x]\n" + "".join(
    f"{n}: &{n} [{','.join(['*' + p] * 9)}]\n" for p, n in zip("abcde", "bcdef"))).encode()


def _bomb_parquet(path, rows=2000, size=2**20, schema=True):
    """One 1 MiB string, dictionary-encoded, referenced by every row: a few KB on disk."""
    arr = pa.DictionaryArray.from_arrays(pa.array(np.zeros(rows, np.int32)), pa.array(["x" * size]))
    pq.write_table(pa.table({"run_dir": arr, "status": ["ok"] * rows}), path, compression="zstd", store_schema=schema)


# ---------------------------------------------------------------- files

def test_fifo_device_and_links_are_not_read(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "real").write_text("{}")
    (tmp_path / "link").symlink_to(tmp_path / "real")
    (tmp_path / "dirlink").symlink_to(tmp_path, target_is_directory=True)
    cases = {"fifo": "fifo: a FIFO (not read)", "link": "link: a symbolic link (not followed)",
             "dirlink/real": "dirlink: a symbolic link (not followed)", "nope": "nope: missing"}
    for name, msg in cases.items():
        with pytest.raises(Unsafe, match="^" + msg.replace("(", r"\(").replace(")", r"\)") + "$"):
            read_inside(tmp_path, name, 100)
    with pytest.raises(Unsafe, match="a device"):
        read_bounded("/dev/zero", 100)
    assert read_inside(tmp_path, "real", 100) == b"{}"


@pytest.mark.parametrize("run_dir", ["/etc", "../x", "a/../../b", "", ".", "a//b", "a\\b"])
def test_run_dir_must_name_a_folder_inside(tmp_path, run_dir):
    with pytest.raises(Unsafe, match="unsafe path"):
        read_run_file(tmp_path, run_dir, "provenance.json", 100)


def test_a_fifo_never_blocks_in_a_child(tmp_path):
    """The case that hung the report: a FIFO as provenance.json, no writer."""
    (tmp_path / "run").mkdir()
    os.mkfifo(tmp_path / "run" / "provenance.json")
    proc, _ = run_py("""
        import sys
        from wmr_exp.untrusted import Unsafe, read_run_file
        try:
            read_run_file(sys.argv[1], "run", "provenance.json", 1000)
        except Unsafe as exc:
            print(exc)
    """, tmp_path, timeout=20)
    assert proc.stdout.strip() == "run/provenance.json: a FIFO (not read)", proc.stderr


def test_size_cap_names_the_key_the_value_and_the_limit(tmp_path):
    (tmp_path / "big").write_bytes(b"x" * 5000)
    with pytest.raises(TooLarge) as info:
        read_inside(tmp_path, "big", 4096)
    assert (info.value.key, info.value.value, info.value.limit) == ("bytes", 5000, 4096)
    assert str(info.value) == "big: bytes 5000 B, more than the limit 4096 B"


# ---------------------------------------------------------------- JSON

def test_json_depth_is_known_before_parsing():
    deep = b"[" * 200_000 + b"]" * 200_000  # json.loads: RecursionError
    with pytest.raises(TooLarge, match="JSON nesting depth 200,000, more than the limit 64"):
        load_json_bounded(deep, "archive.json")
    brackets_in_strings = json.dumps({"a": "[" * 1000 + '\\"{', "b": [[1, 2], {"c": None}], "d": float("nan")})
    doc = load_json_bounded(brackets_in_strings.encode(), "x.json")
    assert doc["a"].startswith("[[[") and doc["b"] == [[1, 2], {"c": None}] and doc["d"] != doc["d"]
    assert load_json_bounded(b"[" * 64 + b"]" * 64, "x.json", max_depth=64) is not None
    with pytest.raises(Unsafe, match="not valid JSON"):
        load_json_bounded(b'{"a": 1', "x.json")
    with pytest.raises(Unsafe, match="not valid JSON"):
        load_json_bounded(b"1" * 5000, "x.json")  # Python's integer digit limit


def test_a_json_value_bomb_is_refused_in_little_memory():
    """8 MiB of {} (json.loads: 2.8 million dicts, ~250 MB): refused by the values cap."""
    proc, mb = run_py("""
        import json
        from wmr_exp.untrusted import TooLarge, load_json_bounded
        data = b"[" + b"{}," * (8 * 2**20 // 3) + b"{}]"
        try:
            load_json_bounded(data, "archive.json", max_values=1_000_000)
        except TooLarge as exc:
            print(exc.key, exc.value > exc.limit)
    """)
    assert proc.stdout.strip() == "JSON values True", proc.stderr
    assert mb < 150, mb


# ---------------------------------------------------------------- YAML

def test_yaml_alias_bomb_depth_recursion_and_tags():
    with pytest.raises(TooLarge, match=r"YAML values \(aliases expanded\)"):
        load_yaml_bounded(ALIAS_BOMB, "config.yaml")
    with pytest.raises(Unsafe, match="alias \\*a names no finished node"):
        load_yaml_bounded(b"a: &a [1, *a]\n", "config.yaml")
    with pytest.raises(TooLarge, match="YAML nesting depth"):
        load_yaml_bounded(b"- " * 100 + b"x\n", "config.yaml")
    for doc in (b"a: !!python/object/apply:os.system [echo]\n", b"a: !!binary aGk=\n", b"a: !custom 1\n"):
        with pytest.raises(Unsafe, match="explicit YAML tag"):
            load_yaml_bounded(doc, "config.yaml")
    with pytest.raises(Unsafe, match="not valid YAML .*4300 digits"):
        load_yaml_bounded(b"m: " + b"1" * 5000 + b"\n", "config.yaml")
    assert load_yaml_bounded(b"a: &x {b: 1}\nc: *x\nd: [1, 2.5, null, true]\n", "config.yaml") == \
        {"a": {"b": 1}, "c": {"b": 1}, "d": [1, 2.5, None, True]}


def test_an_alias_bomb_in_a_child_stays_small():
    proc, mb = run_py(f"""
        from wmr_exp.untrusted import TooLarge, load_yaml_bounded
        try:
            load_yaml_bounded({ALIAS_BOMB!r}, "config.yaml")
        except TooLarge as exc:
            print(exc.key)
    """, timeout=30)
    assert proc.stdout.strip() == "YAML values (aliases expanded)", proc.stderr
    assert mb < 120, mb


# ---------------------------------------------------------------- parquet

@pytest.mark.parametrize("schema", [True, False], ids=["categorical", "string"])
def test_a_dictionary_bomb_is_refused_before_it_is_decoded(tmp_path, schema):
    """2,000 rows of one 1 MiB string: 2 GB decoded (issue 19: 2.4-2.9 GB RSS), ~1 KB on disk."""
    _bomb_parquet(tmp_path / "metrics.parquet", schema=schema)
    assert (tmp_path / "metrics.parquet").stat().st_size < 20_000
    proc, mb = run_py("""
        import sys
        from wmr_exp.untrusted import TooLarge, read_parquet_bounded
        try:
            read_parquet_bounded("metrics.parquet", root=sys.argv[1], pandas=True)
        except TooLarge as exc:
            print(exc)
    """, tmp_path, timeout=60)
    assert "metrics.parquet: bytes of strings decoded (column run_dir" in proc.stdout, proc.stderr
    assert "more than the limit 256.0 MiB" in proc.stdout
    assert mb < 200, mb


def test_parquet_caps_and_damage(tmp_path):
    table = pa.table({"run_dir": ["a", None, "c"], "x": [1.0, float("nan"), 3.0], "n.m": [1, 2, 3]})
    pq.write_table(table, tmp_path / "ok.parquet")
    got, plain = read_parquet_bounded("ok.parquet", root=tmp_path), pq.read_table(tmp_path / "ok.parquet")
    assert got.schema.equals(plain.schema) and got.to_pandas().equals(plain.to_pandas())  # NaN equal to NaN
    with pytest.raises(TooLarge, match="rows 3, more than the limit 2"):
        read_parquet_bounded("ok.parquet", root=tmp_path, max_rows=2)
    pq.write_table(pa.table({"x": np.zeros(100_000)}), tmp_path / "zeros.parquet", compression="zstd")
    assert (tmp_path / "zeros.parquet").stat().st_size < 10_000  # 800 kB of zeros
    with pytest.raises(TooLarge, match=r"^zeros.parquet: bytes uncompressed \(at column x of row group 0, "
                                       r"dictionary pages included\) 800000 B, more than the limit 100000 B$"):
        read_parquet_bounded(tmp_path / "zeros.parquet", max_bytes=100_000)
    pq.write_table(pa.table({"s": [{"a": 1}]}), tmp_path / "nested.parquet")
    with pytest.raises(Unsafe, match="is nested"):
        read_parquet_bounded("nested.parquet", root=tmp_path)
    (tmp_path / "junk.parquet").write_bytes(b"PAR1" + os.urandom(100) + b"PAR1")
    with pytest.raises(Unsafe, match="not a readable parquet file"):
        read_parquet_bounded("junk.parquet", root=tmp_path)
    pd.DataFrame({"a": [1.0]}).to_parquet(tmp_path / "pd.parquet", index=False)
    data = (tmp_path / "pd.parquet").read_bytes().replace(b'"numpy_type"', b'"numpy_tipe"')
    (tmp_path / "damaged.parquet").write_bytes(data)
    with pytest.raises(Unsafe, match="pandas metadata"):
        read_parquet_bounded("damaged.parquet", root=tmp_path, pandas=True)


# ---------------------------------------------------------------- a hostile sweep folder, as the report reads it

def test_a_hostile_sweep_folder_through_the_report_readers(tmp_path):
    """The report's cases of issue 19 (points 2-3), read the way wmr_exp/report/load.py is to read
    them: a FIFO config.yaml and provenance.json, run_dir absolute or '../', a symbolic-link
    provenance.json, an alias-bomb config.yaml, a dictionary-bomb metrics.parquet. Each is one
    line; nothing blocks, nothing outside the sweep is read, memory stays small."""
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "provenance.json").write_text('{"secret": "H19-SECRET"}')
    (victim / "config.yaml").write_text("secret: H19-SECRET\n")
    sweep = tmp_path / "sweep"
    for run in ("ok", "fifo", "linked", "bomb"):
        (sweep / run).mkdir(parents=True)
    (sweep / "ok" / "config.yaml").write_text("seed: 0\n")
    (sweep / "ok" / "provenance.json").write_text('{"seed": "0"}')
    os.mkfifo(sweep / "fifo" / "config.yaml")
    os.mkfifo(sweep / "fifo" / "provenance.json")
    (sweep / "linked" / "provenance.json").symlink_to(victim / "provenance.json")
    (sweep / "linked" / "config.yaml").write_text("seed: 1\n")
    (sweep / "bomb" / "config.yaml").write_bytes(ALIAS_BOMB)
    (sweep / "bomb" / "provenance.json").write_text("{}")
    run_dirs = ["ok", "fifo", "linked", "bomb", str(victim), "../victim"]
    pq.write_table(pa.table({"run_dir": run_dirs, "status": ["ok"] * len(run_dirs)}), sweep / "metrics.parquet")
    _bomb_parquet(tmp_path / "bomb.parquet")
    proc, mb = run_py("""
        import sys
        from wmr_exp.untrusted import Unsafe, read_parquet_bounded, read_run_json, read_run_yaml
        sweep = sys.argv[1]
        df = read_parquet_bounded("metrics.parquet", root=sweep, pandas=True)
        for rd in df["run_dir"]:
            for read, name in ((read_run_yaml, "config.yaml"), (read_run_json, "provenance.json")):
                try:
                    print("read", rd, name, read(sweep, rd, name))
                except Unsafe as exc:
                    print("problem", exc)
        try:
            read_parquet_bounded(sys.argv[2], pandas=True)
        except Unsafe as exc:
            print("problem", exc)
    """, sweep, tmp_path / "bomb.parquet", timeout=30)
    lines = proc.stdout.splitlines()
    assert lines[:2] == ["read ok config.yaml {'seed': 0}", "read ok provenance.json {'seed': '0'}"], proc.stderr
    assert lines[2:] == [
        "problem fifo/config.yaml: a FIFO (not read)",
        "problem fifo/provenance.json: a FIFO (not read)",
        "read linked config.yaml {'seed': 1}",
        "problem linked/provenance.json: a symbolic link (not followed)",
        "problem bomb/config.yaml: YAML values (aliases expanded) 141,170, more than the limit 100,000",
        "read bomb provenance.json {}",
        f"problem unsafe path {shown(repr(str(victim)), 80)} (absolute, '..', or empty parts)",
        f"problem unsafe path {shown(repr(str(victim)), 80)} (absolute, '..', or empty parts)",
        "problem unsafe path '../victim' (absolute, '..', or empty parts)",
        "problem unsafe path '../victim' (absolute, '..', or empty parts)",
        "problem bomb.parquet: bytes of strings decoded (column run_dir, its dictionary's values repeated) "
        "2001.0 MiB, more than the limit 256.0 MiB"]
    assert "H19-SECRET" not in proc.stdout and mb < 200, mb


def _lying_footer(path, values: int, size: int) -> None:
    """``values`` distinct strings of ``size`` bytes (zstd: a few KB), then the footer's
    uncompressed sizes rewritten to 1000 (same-length varints): a footer that lies."""
    import struct

    pq.write_table(pa.table({"s": [chr(97 + i) * size for i in range(values)]}), path, compression="zstd",
                   use_dictionary=False, write_statistics=False, data_page_size=2**40)
    data = bytearray(path.read_bytes())
    flen = struct.unpack("<I", data[-8:-4])[0]
    footer = bytes(data[-8 - flen:-8])
    meta = pq.read_metadata(path)
    for value in {meta.row_group(0).column(0).total_uncompressed_size, meta.row_group(0).total_byte_size}:
        z, enc = value << 1, bytearray()
        while True:
            enc.append(z & 0x7F | (0x80 if z >> 7 else 0))
            z >>= 7
            if not z:
                break
        small = bytes([(2000 >> 7 * k) & 0x7F | (0x80 if k < len(enc) - 1 else 0) for k in range(len(enc))])
        footer = footer.replace(bytes(enc), small)
    data[-8 - flen:-8] = footer
    path.write_bytes(bytes(data))


def test_a_footer_that_lies_about_its_sizes_is_caught_by_the_page_headers(tmp_path):
    """Variation: the footer says 1000 bytes, the pages decompress to 24 MiB (with 100 MB strings:
    1 GB RSS behind a footer check alone): each page header is walked before any page is read."""
    from wmr_exp.untrusted import check_parquet_metadata

    path = tmp_path / "lie.parquet"
    _lying_footer(path, 3, 8 * 2**20)
    assert path.stat().st_size < 10_000
    meta = pq.read_metadata(path)
    assert check_parquet_metadata(meta, "lie.parquet", 10, 10, 16 * 2**20) < 2**20  # the footer alone is fooled
    with pytest.raises(TooLarge, match=r"^lie.parquet: bytes of pages uncompressed \(their own headers, at column "
                                       r"s\) 24.0 MiB, more than the limit 16.0 MiB$"):
        read_parquet_bounded(path, max_bytes=16 * 2**20)
    assert read_parquet_bounded(path, max_bytes=64 * 2**20).num_rows == 3  # within a larger cap, read as written

"""Hostile archives that cost memory or time (issue 19, points 2-4), and variations: each verify
runs in a child and must end with the right exit code, say what it refused in one line, stay
under 600 MB of peak RSS and finish in seconds, where an unbounded verifier took gigabytes."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

import archive_forge as F
from hostile_util import run_module
from sweep_util import tiny_sweep
from wmr_exp.archive import pack

pytestmark = pytest.mark.xdist_group("archive-bounded")  # one worker builds its fixtures (conftest.py)

RUN = "sweeps/tiny/controller=paper,output.mcap=False,sim.duration=1"
MAX_MB = 600


@pytest.fixture(scope="module")
def archive(tmp_path_factory) -> Path:
    d = tiny_sweep(tmp_path_factory, "bounded")
    out = tmp_path_factory.mktemp("bounded_zip") / "tiny.zip"
    pack([d], out, log=lambda m: None)
    return out


def _verify(target: Path, *flags: str, timeout: float = 60) -> tuple[int, str, float]:
    proc, mb = run_module("wmr_exp.archive", "--verify", target, "--jobs", "1", *flags, timeout=timeout)
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    return proc.returncode, proc.stdout, mb


def _forged(archive: Path, tmp_path: Path, edit) -> Path:
    root = F.unpack(archive, tmp_path / "root")
    edit(root)
    return F.reseal(root, tmp_path / "hostile.zip")


def _one_line(out: str) -> str:
    lines = out.strip().splitlines()
    assert len(lines) == 1, out
    return lines[0]


# ---------------------------------------------------------------- refused before anything is read or run

def test_a_huge_archive_json_is_refused_before_it_is_parsed(archive, tmp_path):
    """61 MiB of {} as archive.json (1.78 GB before the ratio refusal, issue 19): one line."""
    def edit(root):
        (root / "archive.json").write_bytes(F.empty_objects(61 * 2**20))

    code, out, mb = _verify(_forged(archive, tmp_path, edit))
    line = _one_line(out)
    assert code == 1 and "not unpacked: member archive.json would expand" in line and "--max-ratio" in line, line
    assert mb < MAX_MB, mb


def test_a_stored_archive_json_bomb_is_refused_by_its_values(archive, tmp_path):
    """Variation: stored, not deflated (no ratio to refuse), 24 MiB of {}: the JSON values cap."""
    root = F.unpack(archive, tmp_path / "root")
    bomb = F.stored_zip(tmp_path / "stored.zip", root, {"archive.json": F.empty_objects(24 * 2**20)})
    code, out, mb = _verify(bomb, "--sample", "0")
    assert code == 1, out
    assert re.search(r"FAIL archive.json: archive.json: JSON values [\d,]{10}, more than the limit 1,000,000", out), out
    assert mb < MAX_MB, mb


def test_a_deeply_nested_archive_json_is_one_line_not_a_recursion_error(archive, tmp_path):
    """5,000 levels in 30 KB (json.loads: RecursionError, a traceback in issue 19)."""
    def edit(root):
        (root / "archive.json").write_bytes(F.nested_json(5_000))

    code, out, mb = _verify(_forged(archive, tmp_path, edit), "--sample", "0")
    assert code == 1, out
    assert "FAIL archive.json: archive.json: JSON nesting depth 5,000, more than the limit 64" in out
    assert mb < MAX_MB, mb


@pytest.mark.parametrize("sim, shown", [
    ({"duration": 3600.0}, "would simulate 3.6e+06 samples (sim.duration 3600.0 s / sim.dt 0.001 s)"),
    ({"dt": 1e-9}, "would simulate 1e+09 samples"),
    ({"duration": float("inf")}, "would simulate inf samples"),
], ids=["duration_3600", "dt_1e-9", "duration_inf"])
def test_a_costly_archived_config_is_refused_before_it_is_run(archive, tmp_path, sim, shown):
    """sim.duration 3600 was allowed by the default limit (1.96 GB, issue 19): the verifier's
    budget refuses it, in one line, before anything is simulated."""
    code, out, mb = _verify(_forged(archive, tmp_path, lambda root: F.set_config(root, RUN, **sim)))
    line = _one_line(out)
    assert code == 1 and shown in line and "(--max-run-samples): nothing re-run" in line, line
    assert mb < MAX_MB, mb


def test_the_total_is_capped_too_and_the_flags_raise_the_caps(archive):
    code, out, _ = _verify(archive, "--max-total", "1500")
    assert code == 1 and "re-running 2 runs would simulate 2e+03 samples, more than the verifier's 1.5e+03 in all" \
        in _one_line(out)
    code, out, _ = _verify(archive, "--max-run-samples", "999")
    assert code == 1 and "more than the verifier's 999 a run" in _one_line(out)
    code, out, _ = _verify(archive, "--max-total", "2002", "--max-run-samples", "1001")
    assert code == 0, out


# ---------------------------------------------------------------- refused when read, the rest checked

def test_a_dictionary_bomb_series_is_not_decoded(archive, tmp_path):
    """A string column of one 1 MiB value in every row (2.4 GB RSS, issue 19)."""
    code, out, mb = _verify(_forged(archive, tmp_path, lambda root: F.series_dictionary_bomb(root, RUN)))
    assert code == 1, out
    assert "cannot read timeseries.parquet: " in out and "bytes of strings decoded (column note" in out, out
    assert mb < MAX_MB, mb


def test_a_dictionary_bomb_metrics_parquet_is_not_decoded(archive, tmp_path):
    def edit(root):
        F.dictionary_bomb(root / "sweeps/tiny/metrics.parquet", rows=2000, columns={"status": ["ok"] * 2000})

    code, out, mb = _verify(_forged(archive, tmp_path, edit), "--sample", "0")
    assert code == 1, out
    assert "FAIL sweeps/tiny/metrics.parquet: sweeps/tiny/metrics.parquet: bytes of strings decoded" in out, out
    assert mb < MAX_MB, mb


def test_an_alias_bomb_config_is_not_expanded(archive, tmp_path):
    def edit(root):
        levels = "".join(f"{n}: &{n} [{','.join(['*' + p] * 9)}]\n" for p, n in zip("abcdefg", "bcdefgh"))
        (root / RUN / "config.yaml").write_text("a: &a [x,x,x,x,x,x,x,x,x]\n" + levels + "sim: {duration: 1}\n")

    code, out, mb = _verify(_forged(archive, tmp_path, edit), "--sample", "0")
    assert code == 1, out
    assert "config.yaml: YAML values (aliases expanded)" in out and "more than the limit 100,000" in out, out
    assert mb < MAX_MB, mb


@pytest.mark.parametrize("kind", ["fifo", "link"])
def test_a_fifo_or_a_link_in_an_unpacked_archive_is_not_read(archive, tmp_path, kind):
    root = F.unpack(archive, tmp_path / "root")
    target = root / RUN / "provenance.json"
    target.unlink()
    if kind == "fifo":
        os.mkfifo(target)
    else:
        (tmp_path / "elsewhere.json").write_text('{"secret": "H19-SECRET"}')
        target.symlink_to(tmp_path / "elsewhere.json")
    code, out, mb = _verify(root, "--sample", "0", timeout=60)
    assert code == 1, out
    why = "not a regular file" if kind == "fifo" else "a symbolic link (not followed)"
    assert f"FAIL {RUN}/provenance.json: {why}" in out, out
    assert "H19-SECRET" not in out and mb < MAX_MB

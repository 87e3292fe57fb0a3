"""Archives from strangers are inert (issue 9, items 1-5 and 11): crafted archives must fail
verification in a clear line, write nothing outside the verifier's temporary folder, print no
secret and stay within bounded memory and disk; packing never follows a symbolic link."""

from __future__ import annotations

import copy
import hashlib
import io
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pandas as pd
import pytest
import yaml

from archive_forge import files as _files, index as _index, reseal as _reseal, set_index as _set_index
from archive_forge import unpack as _unpack
from sweep_util import tiny_sweep
from wmr_exp.archive import Limits, pack, verify
from wmr_exp.archive import unpack as unpack_mod
from wmr_exp.archive.zipio import deflate, payload_problems, write_zip
from wmr_exp.experiment.identity import run_id

pytestmark = pytest.mark.xdist_group("archive-hostile")  # one worker builds its fixtures (conftest.py)

REPO = Path(__file__).resolve().parent.parent
RUNS = ("controller=no_adapt,output.mcap=False,sim.duration=1", "controller=paper,output.mcap=False,sim.duration=1")
SECRET = "H9-SECRET-7f3a"


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    return tiny_sweep(tmp_path_factory, "hostile")


@pytest.fixture(scope="module")
def archive(sweep, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hostile_zip") / "tiny.zip"
    pack([sweep], out, log=lambda m: None)
    return out


def _verify(target, **kwargs) -> tuple[int, str]:
    buf = io.StringIO()
    code = verify(target, out=buf, err=io.StringIO(), jobs=1, **kwargs)
    return code, buf.getvalue()


def _snapshot(folder: Path) -> dict:
    return {k: (p.stat().st_mtime_ns, p.read_bytes()) for k, p in _files(folder).items()}


# ---------------------------------------------------------------- 1. a forged archive

def test_forged_results_code_hash_and_tolerances_fail(archive, tmp_path):
    """Halved iae_pos, a made-up code hash with run_ids recomputed for it, tolerances of 1e9 in
    archive.json, a fresh manifest, repacked: the verifier's own checks must fail it."""
    root = _unpack(archive, tmp_path / "forged")
    fake = "f" * 64
    table = pd.read_parquet(root / "sweeps/tiny/metrics.parquet")
    for run in RUNS:
        rd = root / "sweeps/tiny" / run
        cfg = yaml.safe_load((rd / "config.yaml").read_text())
        rid = run_id(cfg, fake)
        rec = json.loads((rd / "metrics.json").read_text())
        rec["iae_pos"] /= 2
        rec["run_id"] = rid
        (rd / "metrics.json").write_text(json.dumps(rec))
        prov = json.loads((rd / "provenance.json").read_text())
        prov.update(code_hash=fake, run_id=rid)
        (rd / "provenance.json").write_text(json.dumps(prov))
        row = table["run_dir"] == run
        table.loc[row, "iae_pos"] /= 2
        table.loc[row, "run_id"] = rid
    table.to_parquet(root / "sweeps/tiny/metrics.parquet", index=False)
    index = _index(root)
    index["tolerances"] = {k: {"rtol": 1e9, "atol": 1e9} for k in index["tolerances"]}
    for r in index["runs"]:
        r["code_hash"] = fake
    _set_index(root, index)
    version = json.loads((root / "code/version.json").read_text())
    version["runs"]["code_hashes"] = {fake: 2}
    (root / "code/version.json").write_text(json.dumps(version))
    forged = _reseal(root, tmp_path / "forged.zip")

    code, out = _verify(forged)
    assert code == 1, out
    assert "verify: OK" not in out and "verify: FAILED" in out
    assert "checksums: all" in out  # the manifest was resealed: only the verifier's own checks can tell
    assert out.count("the archive does not hold this run's code") == 2
    assert "metric iae_pos" in out
    assert "rtol 1e-06" in out and "1e+09" not in out  # the verifier's tolerances, printed
    # the same with --rtol/--atol left at their defaults but an unpacked copy
    code, out = _verify(root)
    assert code == 1 and "metric iae_pos" in out


def test_version_json_claims_are_checked(archive, tmp_path):
    root = _unpack(archive, tmp_path / "claims")
    version = json.loads((root / "code/version.json").read_text())
    version["snapshot_code_hash"] = "0" * 64
    (root / "code/version.json").write_text(json.dumps(version))
    code, out = _verify(_reseal(root))
    assert code == 1, out
    assert "FAIL code/version.json: snapshot_code_hash is '0000000000000000" in out and "the archive gives" in out


# ---------------------------------------------------------------- 2. paths outside the tree

@pytest.mark.parametrize("how", ["absolute", "dotdot"])
def test_run_paths_outside_the_tree_are_refused(archive, sweep, tmp_path, how):
    victim = tmp_path / "victim"
    (victim / "run").mkdir(parents=True)
    for name in ("metrics.json", "config.yaml", "timeseries.parquet", "provenance.json"):
        (victim / "run" / name).write_bytes((sweep / RUNS[0] / name).read_bytes())
    before = _snapshot(victim)
    root = _unpack(archive, tmp_path / "paths")
    index = _index(root)
    target = str(victim / "run")
    index["runs"][0]["path"] = target if how == "absolute" else "sweeps/" + "../" * 40 + target.lstrip("/")
    index["runs"][1]["run_dir"] = "../../" + target.lstrip("/")
    _set_index(root, index)
    zipped = _reseal(root, tmp_path / "paths.zip")
    for candidate in (zipped, root):
        code, out = _verify(candidate)
        assert code == 1, out
        assert "archive.json: runs[0]: path must be sweeps/SWEEP/RUN_DIR" in out
        assert "archive.json: runs[1]: unsafe path" in out
        assert _snapshot(victim) == before  # not a byte written outside


def test_symbolic_links_in_an_unpacked_archive_are_not_followed(archive, tmp_path):
    secret = tmp_path / "secret.json"
    secret.write_text(json.dumps({"status": "ok", "note": SECRET}))
    root = _unpack(archive, tmp_path / "links")
    rec = root / "sweeps/tiny" / RUNS[0] / "metrics.json"
    rec.unlink()
    rec.symlink_to(secret)
    (root / "sweeps/tiny/elsewhere").symlink_to(tmp_path, target_is_directory=True)
    code, out = _verify(root)
    assert code == 1
    assert f"FAIL sweeps/tiny/{RUNS[0]}/metrics.json: a symbolic link (not followed)" in out
    assert "FAIL sweeps/tiny/elsewhere: a symbolic link (not followed)" in out
    assert SECRET not in out


# ---------------------------------------------------------------- 3. no file outside, no interpolation

def test_rerun_reads_no_file_outside_the_archive(archive, tmp_path):
    secret = tmp_path / "secret.csv"
    secret.write_text(f"t,x,y,{SECRET * 500}\n" + "".join(f"{i},{i},0,0\n" for i in range(10)))
    root = _unpack(archive, tmp_path / "outside")
    for run, path in zip(RUNS, (str(secret), "/proc/self/environ")):
        cfg_path = root / "sweeps/tiny" / run / "config.yaml"
        cfg = yaml.safe_load(cfg_path.read_text())
        cfg["trajectory"] = {"kind": "csv", "path": path}
        cfg_path.write_text(yaml.safe_dump(cfg))
    code, out = _verify(_reseal(root))
    assert code == 1
    assert out.count("names a file that is not in the archive; a re-run reads only files inside it") == 2
    assert SECRET not in out and "SHELL=" not in out and "PATH=" not in out
    assert max(len(line) for line in out.splitlines()) < 400


def test_rerun_resolves_no_interpolation(archive, tmp_path, monkeypatch):
    monkeypatch.setenv("H9_SECRET", SECRET)
    root = _unpack(archive, tmp_path / "interp")
    rd = root / "sweeps/tiny" / RUNS[0]
    (rd / "config.yaml").unlink()  # the re-run falls back to Hydra's .hydra/config.yaml
    hydra_cfg = yaml.safe_load((rd / ".hydra/config.yaml").read_text())
    hydra_cfg["controller"]["name"] = "${oc.env:H9_SECRET}"
    (rd / ".hydra/config.yaml").write_text(yaml.safe_dump(hydra_cfg))
    code, out = _verify(_reseal(root))
    assert code == 1
    assert "controller.name holds an interpolation" in out and "which a re-run does not resolve" in out
    assert SECRET not in out


def test_rerun_runs_no_code_the_archive_brings(archive, tmp_path):
    """A config naming a loop module, and that module shipped in code/loops/: never imported
    (unless --run-archived-code), so its code does not run."""
    marker = tmp_path / "ran"
    root = _unpack(archive, tmp_path / "code")
    (root / "code/loops").mkdir(parents=True)
    (root / "code/loops/evil_loops.py").write_text(f"open({str(marker)!r}, 'w').write('pwned')\n")
    for run in RUNS:
        cfg_path = root / "sweeps/tiny" / run / "config.yaml"
        cfg = yaml.safe_load(cfg_path.read_text())
        cfg["controller"]["inner"]["module"] = "evil_loops"
        cfg_path.write_text(yaml.safe_dump(cfg))
    index = _index(root)
    index["sizes"]["code/loops/evil_loops.py"] = 0
    _set_index(root, index)
    code, out = _verify(_reseal(root, tmp_path / "code.zip"))
    assert code == 1
    assert out.count("controller.inner.module = 'evil_loops' is not a loop installed here") == 2
    assert not marker.exists()


def test_archived_waypoints_are_read_from_the_archive(tmp_path):
    """An honest CSV run: its waypoint file travels in inputs/ and the re-run reads that copy."""
    d = tmp_path / "csv"
    proc = subprocess.run([sys.executable, "-m", "wmr_exp", "-m", "trajectory=csv_example", "sim.duration=0.5",
                           f"hydra.sweep.dir={d}", "hydra/launcher=basic", "sweep.report=false", "output.mcap=false"],
                          cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = tmp_path / "csv.zip"
    pack([d], out, log=lambda m: None)
    names = zipfile.ZipFile(out).namelist()
    assert any(n.startswith("inputs/") and n.endswith("/loop.csv") for n in names)
    code, text = _verify(out)
    assert code == 0, text


# ---------------------------------------------------------------- 4. sizes

def test_zip_bomb_is_refused_before_anything_is_unpacked(archive, tmp_path, monkeypatch):
    root = _unpack(archive, tmp_path / "bomb")
    (root / "sweeps/tiny/big.bin").write_bytes(b"")
    _reseal(root)
    entries = {k: p for k, p in _files(root).items()}
    entries["sweeps/tiny/big.bin"] = lambda: bytes(64 * 2**20)  # 64 MiB of zeros deflate to ~64 KiB
    bomb = tmp_path / "bomb.zip"
    write_zip(bomb, entries)
    assert bomb.stat().st_size < 2 * 2**20
    streamed = []
    monkeypatch.setattr(unpack_mod, "_stream", lambda *a: streamed.append(a) or "")
    code, out = _verify(bomb)
    assert code == 1
    assert out.strip().count("\n") == 0, out  # one line
    assert "not unpacked: member sweeps/tiny/big.bin would expand" in out and "--max-ratio" in out
    assert streamed == []  # refused from the central directory: nothing written


def test_total_size_cap_and_stated_sizes(archive, tmp_path):
    code, out = _verify(archive, limits=Limits(max_bytes=100_000))
    assert code == 1 and out.strip().count("\n") == 0 and "more than the limit" in out and "--max-size" in out
    root = _unpack(archive, tmp_path / "sizes")
    index = _index(root)
    name = f"sweeps/tiny/{RUNS[0]}/timeseries.parquet"
    index["sizes"][name] += 1
    _set_index(root, index)
    code, out = _verify(_reseal(root, tmp_path / "sizes.zip", sizes=False))
    assert code == 1 and f"FAIL {name}: not unpacked: its ZIP entry says" in out


def test_a_member_that_decodes_past_its_stated_size_is_bounded(tmp_path):
    """A deflate stream of 1 MiB whose entry states 1000 bytes (and their CRC): unpacking stops at
    1000 bytes, and the strict check says it decodes to more."""
    import zlib

    from wmr_exp.archive.zipio import central_header, end_record, local_header

    raw = os.urandom(1000) + bytes(2**20)
    payload = deflate(raw)
    name = b"sweeps/x/liar.bin"
    crc = zlib.crc32(raw[:1000])
    header = local_header(name, zipfile.ZIP_DEFLATED, crc, len(payload), 1000)
    cd = central_header(name, zipfile.ZIP_DEFLATED, crc, len(payload), 1000, 0)
    path = tmp_path / "liar.zip"
    path.write_bytes(header + payload + cd + end_record(1, len(cd), len(header) + len(payload)))
    problems, _ = payload_problems(path, zlib.ZLIB_RUNTIME_VERSION, chunk=4096)
    assert problems == ["sweeps/x/liar.bin: decodes to more than its stated 1000 bytes"]
    with zipfile.ZipFile(path) as zf:
        assert len(zf.read("sweeps/x/liar.bin")) == 1000


# ---------------------------------------------------------------- 5. clashes, wrong types, signals

def test_file_and_folder_of_the_same_name(archive, tmp_path):
    root = _unpack(archive, tmp_path / "clash")
    entries = {k: p for k, p in _files(root).items()}
    entries["sweeps/tiny/x"] = b"a file\n"
    entries["sweeps/tiny/x/y"] = b"a file in a folder of the same name\n"
    digests = {k: hashlib.sha256(v if isinstance(v, bytes) else v.read_bytes()).hexdigest()
               for k, v in entries.items() if k != "MANIFEST.sha256"}
    entries["MANIFEST.sha256"] = "".join(f"{d}  {k}\n" for k, d in sorted(digests.items())).encode()
    write_zip(tmp_path / "clash.zip", entries)
    code, out = _verify(tmp_path / "clash.zip")
    assert code == 1 and "FAIL sweeps/tiny/x/y: not unpacked: clashes with a file of the same name" in out


WRONG = {
    "runs_a_string": lambda ix: ix.update(runs="oops"),
    "run_not_an_object": lambda ix: ix["runs"].__setitem__(0, 5),
    "run_fields_wrong": lambda ix: ix["runs"].__setitem__(1, {"sweep": 1, "run_dir": [], "path": None}),
    "sweeps_a_mapping": lambda ix: ix.update(sweeps={"a": 1}),
    "options_tolerances_zip_wrong": lambda ix: ix.update(options="x", tolerances=[1], zip=3, sizes=[]),
    "not_an_object": None,
}


@pytest.mark.parametrize("case", sorted(WRONG))
def test_archive_json_with_wrong_types(archive, tmp_path, case):
    root = _unpack(archive, tmp_path / case)
    if WRONG[case] is None:
        (root / "archive.json").write_text("[1, 2, 3]")
    else:
        index = copy.deepcopy(_index(root))
        WRONG[case](index)
        _set_index(root, index)
    code, out = _verify(_reseal(root))
    assert code == 1, out
    assert "FAIL archive.json" in out and "verify: FAILED" in out


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_interrupted_verify_removes_its_temporary_folder(archive, tmp_path, sig):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "wmr_exp.archive", "--verify", str(archive), "--jobs", "1"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "TMPDIR": str(tmp)})
    deadline = time.time() + 60
    while time.time() < deadline and not any(tmp.glob("wmr_exp_verify_*/archive/MANIFEST.sha256")):
        time.sleep(0.02)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, (out, err)
    assert "verify: interrupted" in out and "Traceback" not in err
    assert not list(tmp.iterdir())


# ---------------------------------------------------------------- 11. packing

def test_packing_never_follows_symbolic_links(sweep, tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.txt").write_text(SECRET)
    work = tmp_path / "linked"
    subprocess.run(["cp", "-a", str(sweep), str(work)], check=True)
    (work / "secret.txt").symlink_to(outside / "secret.txt")
    (work / RUNS[0] / "notes.txt").symlink_to(outside / "secret.txt")
    (work / "more").symlink_to(outside, target_is_directory=True)
    logs = []
    res = pack([work], tmp_path / "linked.zip", log=logs.append)
    with zipfile.ZipFile(res["path"]) as zf:
        names = zf.namelist()
        assert not any(SECRET.encode() in zf.read(n) for n in names)
    assert not any(n.endswith(("secret.txt", "notes.txt")) or "/more/" in n for n in names)
    assert any("left out 3 symbolic links" in line for line in logs)


def test_pack_into_an_unwritable_place_is_one_line(sweep, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder\n")
    proc = subprocess.run([sys.executable, "-m", "wmr_exp.archive", str(sweep), "-o", str(blocker / "x.zip")],
                          cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "cannot write" in proc.stderr
    assert [ln for ln in proc.stderr.splitlines() if ln.startswith("wmr_exp.archive: ")][-1].count("\n") == 0
    assert not list(tmp_path.rglob("*.tmp"))

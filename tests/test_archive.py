"""Archives: pack a real sweep, unpack it elsewhere, verify; tamper and verify again; read it back
with ``rocrate``; validate its CITATION.cff against the CFF 1.2.0 schema."""

from __future__ import annotations

import hashlib
import io
import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import yaml

from wmr_exp.archive import pack, verify
from wmr_exp.archive.cli import main as archive_main
from wmr_exp.archive.zipio import container_problems

pytestmark = pytest.mark.xdist_group("archive")  # one worker builds its fixtures (conftest.py)

REPO = Path(__file__).resolve().parent.parent
RUN = "controller=paper,seed=0,sim.duration=1"


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    """A real two-run sweep made by the CLI (basic launcher, 1 s horizon), no report (a verify
    re-renders a report to check it: :func:`test_the_report_is_re_rendered_and_compared`)."""
    d = tmp_path_factory.mktemp("sweep") / "tiny"
    cmd = [sys.executable, "-m", "wmr_exp", "-m", "controller=paper,no_adapt", "seed=0", "sim.duration=1",
           f"hydra.sweep.dir={d}", "hydra/launcher=basic", "sweep.report=false"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (d / "metrics.parquet").is_file() and (d / RUN / "config.yaml").is_file()
    return d


@pytest.fixture(scope="module")
def archive(sweep, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("archive") / "tiny.zip"
    res = pack([sweep], out, log=lambda m: None)
    assert res["n_runs"] == 2 and Path(res["path"]).is_file()
    return out


def _verify(target, *args) -> tuple[int, str]:
    buf, err = io.StringIO(), io.StringIO()
    kwargs = dict(args[0]) if args else {}
    code = verify(target, out=buf, err=err, jobs=1, **kwargs)
    return code, buf.getvalue()


def _unpack(archive: Path, dest: Path) -> Path:
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(dest)
    return dest


def _fix_manifest(root: Path, name: str) -> None:
    """Make MANIFEST.sha256 agree with the (tampered) file, so only a re-run can tell."""
    digest = hashlib.sha256((root / name).read_bytes()).hexdigest()
    lines = (root / "MANIFEST.sha256").read_text().splitlines()
    fixed = [f"{digest}  {name}" if line.endswith(f"  {name}") else line for line in lines]
    assert fixed != lines
    (root / "MANIFEST.sha256").write_text("\n".join(fixed) + "\n")


def test_archive_layout(archive):
    with zipfile.ZipFile(archive) as zf:
        names = zf.namelist()
        infos = zf.infolist()
    assert names == sorted(names)
    assert {i.date_time for i in infos} == {(1980, 1, 1, 0, 0, 0)}
    for required in ("ro-crate-metadata.json", "CITATION.cff", "MANIFEST.sha256", "README.md", "archive.json",
                     "commands.txt", "environment/environment.json", "environment/pip-freeze.txt",
                     "code/version.json", "code/src/wmr_exp/experiment/runner.py", "sweeps/tiny/metrics.parquet",
                     f"sweeps/tiny/{RUN}/config.yaml", f"sweeps/tiny/{RUN}/timeseries.parquet",
                     f"sweeps/tiny/{RUN}/run.mcap"):
        assert required in names, required
    manifest = zipfile.ZipFile(archive).read("MANIFEST.sha256").decode().splitlines()
    assert {line.split("  ", 1)[1] for line in manifest} == set(names) - {"MANIFEST.sha256"}
    assert container_problems(archive) == []


def test_pack_is_deterministic(sweep, archive, tmp_path):
    again = pack([sweep], tmp_path / "again.zip", log=lambda m: None)
    assert again["sha256"] == hashlib.sha256(archive.read_bytes()).hexdigest()


def test_unpack_elsewhere_and_verify_passes(archive, tmp_path):
    root = _unpack(archive, tmp_path / "elsewhere")
    code, out = _verify(root)
    assert code == 0, out
    assert "verify: OK" in out and "2 of 2 runs re-run and matched" in out
    assert "exact" in out and "checksums: all" in out
    code, out = _verify(archive)
    assert code == 0, out
    assert "ZIP container: canonical" in out


def test_flipped_byte_in_the_zip_fails_naming_the_file(archive, tmp_path):
    name = f"sweeps/tiny/{RUN}/timeseries.parquet"
    data = bytearray(archive.read_bytes())
    with zipfile.ZipFile(archive) as zf:
        info = zf.getinfo(name)
    data[info.header_offset + 30 + len(name.encode()) + info.compress_size // 2] ^= 0xFF
    bad = tmp_path / "bad.zip"
    bad.write_bytes(bytes(data))
    code, out = _verify(bad)
    assert code == 1
    assert f"FAIL {name}" in out and "verify: FAILED" in out


def test_flipped_byte_in_a_header_fails(archive, tmp_path):
    data = bytearray(archive.read_bytes())
    with zipfile.ZipFile(archive) as zf:
        info = zf.getinfo("README.md")
    data[info.header_offset + 10] ^= 0xFF  # the local header's modification time: data and CRC unchanged
    bad = tmp_path / "bad_header.zip"
    bad.write_bytes(bytes(data))
    code, out = _verify(bad)
    assert code == 1
    assert "README.md: local header differs" in out


def test_flipped_byte_in_an_unpacked_file_fails_naming_it(archive, tmp_path):
    root = _unpack(archive, tmp_path / "unpacked")
    target = root / "sweeps/tiny/metrics.parquet"
    data = bytearray(target.read_bytes())
    data[len(data) // 2] ^= 0x01
    target.write_bytes(bytes(data))
    code, out = _verify(root)
    assert code == 1
    assert "FAIL sweeps/tiny/metrics.parquet: checksum mismatch" in out


def test_added_file_fails(archive, tmp_path):
    root = _unpack(archive, tmp_path / "added")
    (root / "sweeps/tiny/extra.txt").write_text("not packed\n")
    code, out = _verify(root)
    assert code == 1 and "sweeps/tiny/extra.txt: not in MANIFEST.sha256" in out


def test_changed_config_value_is_caught_by_the_rerun(archive, tmp_path):
    root = _unpack(archive, tmp_path / "changed")
    name = f"sweeps/tiny/{RUN}/config.yaml"
    cfg = yaml.safe_load((root / name).read_text())
    cfg["controller"]["inner"]["beta1"] = 6.0
    (root / name).write_text(yaml.safe_dump(cfg, sort_keys=False))
    _fix_manifest(root, name)
    code, out = _verify(root)
    assert code == 1, out
    assert "checksums: all" in out  # the checksums cannot tell
    row = next(line for line in out.splitlines() if line.startswith(f"tiny/{RUN} "))
    cells = re.split(r"\s{2,}", row)  # run, files, status, config, metrics, series, max|diff|, mode
    assert cells[1] == "ok" and cells[4].startswith("FAIL") and cells[5] == "FAIL", row
    assert "metric " in out and "series " in out


def test_environment_difference_is_reported_not_hidden(archive, monkeypatch):
    """Verified on another CPU (this process made to report one): reported, compared within
    tolerance; with --exact identical all the same. (Editing environment.json instead is a forgery:
    archive.json's sizes and the RO-Crate say so, test_archive_hostile.)"""
    from wmr_exp.archive import envinfo

    real = envinfo.environment
    monkeypatch.setattr(envinfo, "environment", lambda: {**real(), "cpu": "some-other-cpu"})
    code, out = _verify(archive)
    assert code == 0, out  # same numbers, compared within tolerance
    assert "-> some-other-cpu  [numeric: tolerances apply]" in out and "tol: cpu" in out
    code, out = _verify(archive, {"exact": True})
    assert code == 0 and "tol: cpu" not in out  # identical all the same


def test_sample_reruns_a_seeded_subset(archive):
    """A sample checks what it re-runs and names the rest: not "OK", exit 3."""
    code, out = _verify(archive, {"sample": 1, "seed": 3})
    assert code == 3 and "1 of 2 runs re-run and matched" in out, out
    assert "verify: OK" not in out and "verify: NOT VERIFIED IN FULL" in out
    assert "not re-run (--sample 1, seed 3): verify without --sample" in out


def test_summary_only_and_no_mcap(sweep, tmp_path):
    small = pack([sweep], tmp_path / "summary.zip", summary_only=True, log=lambda m: None)
    names = zipfile.ZipFile(small["path"]).namelist()
    assert not any(n.endswith(("timeseries.parquet", "run.mcap")) for n in names)
    assert f"sweeps/tiny/{RUN}/config.yaml" in names
    code, out = _verify(Path(small["path"]))
    assert code == 0 and "not archived" in out
    no_mcap = pack([sweep], tmp_path / "nomcap.zip", mcap=False, log=lambda m: None)
    names = zipfile.ZipFile(no_mcap["path"]).namelist()
    assert not any(n.endswith("run.mcap") for n in names) and any(n.endswith("timeseries.parquet") for n in names)


def test_citation_cff_validates_against_cff_1_2_0(archive):
    jsonschema = pytest.importorskip("jsonschema")
    # the Citation File Format 1.2.0 schema, vendored from the cffconvert 2.0.0 package (CC-BY-4.0)
    schema_path = Path(__file__).parent / "data" / "cff-1.2.0.schema.json"
    schema = json.loads(schema_path.read_text())
    assert schema["$id"].endswith("/1.2.0/schema.json")
    cff = yaml.safe_load(zipfile.ZipFile(archive).read("CITATION.cff"))
    jsonschema.Draft7Validator(schema, format_checker=jsonschema.FormatChecker()).validate(cff)
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    paper = cff["references"][0]
    assert paper["type"] == "article" and "Nonholonomic Wheeled Mobile Robots" in paper["title"]
    assert [a["family-names"] for a in paper["authors"]] == ["Ye", "Wang"]


def test_rocrate_reads_the_crate_back(archive):
    from rocrate.rocrate import ROCrate

    crate = ROCrate(archive)
    apps = crate.get_by_type("SoftwareApplication")
    assert [a.id for a in apps] == ["#wmr_exp"]
    actions = crate.get_by_type("CreateAction")
    assert len(actions) == 2
    for action in actions:
        assert action["instrument"].id == "#wmr_exp"
        objects = action["object"] if isinstance(action["object"], list) else [action["object"]]
        assert [Path(o.id).name for o in objects] == ["config.yaml"]
        results = {Path(r.id).name for r in action["result"]}
        assert {"timeseries.parquet", "metrics.json", "provenance.json"} <= results
    assert crate.get("#ye-wang-2020")["name"].startswith("Trajectory Tracking Control")
    files = {e.id for e in crate.data_entities}
    assert "CITATION.cff" in files and "MANIFEST.sha256" in files


def test_cli(sweep, tmp_path, capsys):
    out = tmp_path / "cli.zip"
    assert archive_main([str(sweep), "-o", str(out), "--no-mcap"]) == 0
    assert "sha256" in capsys.readouterr().out
    assert archive_main(["--verify", str(out), "--jobs", "1"]) == 0
    assert "verify: OK" in capsys.readouterr().out
    assert archive_main(["--verify", str(out), "--sample", "1", "--jobs", "1"]) == 3
    assert "NOT VERIFIED IN FULL" in capsys.readouterr().out
    assert archive_main([str(tmp_path / "nowhere"), "-o", str(tmp_path / "x.zip")]) == 2
    assert "no such folder" in capsys.readouterr().err

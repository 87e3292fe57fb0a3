"""Every run.mcap read with Foxglove's own TypeScript MCAP reader and validated against the schemas.

``tests/js/read_mcap.mjs`` reads a file with ``@mcap/core``'s ``McapIndexedReader`` (zstd / lz4
chunks decompressed with ``@foxglove/wasm-zstd`` / ``@foxglove/wasm-lz4``, CRCs checked) and
validates every JSON message with ``ajv`` against the schema text stored in the MCAP's schema
records; a ``foxglove.*`` schema record must also equal the vendored file in
``wmr_exp/experiment/io/foxglove_schemas/`` byte for byte.  It prints a JSON summary, which is compared
here with the Python ``mcap`` reader, ``timeseries.parquet`` and ``provenance.json`` of a real
run folder made by ``python -m wmr_exp``.

The Node dependencies (pinned by ``tests/js/package-lock.json``) are installed with ``npm ci``
into ``tests/js/node_modules`` on first use; the tests skip when ``node`` / ``npm`` are missing or
the install fails.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from wmr_exp.experiment.io import mcap_writer as mw

pytestmark = pytest.mark.xdist_group("mcap-foxglove-ts")  # one worker builds its fixtures (conftest.py)

REPO = Path(__file__).resolve().parents[1]
JS_DIR = REPO / "tests" / "js"
SCRIPT = JS_DIR / "read_mcap.mjs"
NODE = shutil.which("node")
NPM = shutil.which("npm")

FOXGLOVE_TOPICS = {
    "/robot/pose": "foxglove.PoseInFrame",
    "/reference/pose": "foxglove.PoseInFrame",
    "/tf": "foxglove.FrameTransform",
    "/paths": "foxglove.SceneUpdate",
    "/reference/path": "foxglove.PosesInFrame",
}
PLAIN_TOPICS = {
    "/errors": "wmr_exp.Errors",
    "/velocity": "wmr_exp.Velocity",
    "/torque": "wmr_exp.Torque",
    "/sliding": "wmr_exp.Sliding",
    "/adaptive": "wmr_exp.Adaptive",
    "/disturbance": "wmr_exp.Disturbance",
}
ROW_TOPICS = [t for t in [*FOXGLOVE_TOPICS, *PLAIN_TOPICS] if t not in ("/paths", "/reference/path")]

# name -> (extra overrides, whether /sliding is written)
RUNS = {
    "paper": ([], True),
    "kanayama_only": (["controller=kanayama_only"], False),
}


# --------------------------------------------------------------------------- node setup
@contextlib.contextmanager
def _file_lock(path: Path):
    """An exclusive lock held on ``path`` (between pytest-xdist workers and concurrent runs)."""
    with open(path, "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _install_lock():
    """Serialise ``npm ci`` in tests/js."""
    key = hashlib.sha256(str(JS_DIR).encode()).hexdigest()[:16]
    return _file_lock(Path(tempfile.gettempdir()) / f"wmr_exp-npm-{key}.lock")


def _installed() -> bool:
    """node_modules exists and was installed from the current package-lock.json."""
    hidden_lock = JS_DIR / "node_modules" / ".package-lock.json"  # written by npm ci / install
    return hidden_lock.is_file() and hidden_lock.stat().st_mtime >= (JS_DIR / "package-lock.json").stat().st_mtime


@pytest.fixture(scope="session")
def node() -> str:
    """Path of ``node`` with tests/js's dependencies installed; skips when that is not possible."""
    if NODE is None or NPM is None:
        pytest.skip("node and npm are needed to read MCAP files with Foxglove's TypeScript reader (@mcap/core)")
    version = subprocess.run([NODE, "--version"], capture_output=True, text=True).stdout.strip()
    try:
        major = int(version.lstrip("v").split(".")[0])
    except ValueError:
        pytest.skip(f"cannot tell the version of node ({version!r})")
    if major < 18:
        pytest.skip(f"node {version} is too old for tests/js/read_mcap.mjs (needs >= 18)")
    with _install_lock():
        if not _installed():
            env = {**os.environ, "npm_config_update_notifier": "false"}
            try:
                proc = subprocess.run(
                    [NPM, "ci", "--no-audit", "--no-fund", "--ignore-scripts"],
                    cwd=JS_DIR, capture_output=True, text=True, timeout=600, env=env,
                )
            except subprocess.TimeoutExpired:
                pytest.skip("`npm ci` in tests/js timed out (is the npm registry reachable?)")
            if proc.returncode != 0 or not _installed():
                tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
                pytest.skip(f"`npm ci` in tests/js failed (exit {proc.returncode}):\n{tail}")
    return NODE


def read_ts(node: str, mcap_path: Path, *extra: str) -> tuple[int, dict | None, str]:
    """Run read_mcap.mjs; (exit code, parsed summary or None, stderr)."""
    proc = subprocess.run([node, str(SCRIPT), str(mcap_path), *extra], capture_output=True, text=True, timeout=120)
    summary = json.loads(proc.stdout) if proc.stdout.strip() else None
    return proc.returncode, summary, proc.stderr


# --------------------------------------------------------------------------- python side
def python_view(mcap_path: Path) -> dict:
    """What the Python ``mcap`` reader sees in the file."""
    with open(mcap_path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        counts: Counter[str] = Counter()
        times: dict[str, list[int]] = {}
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            counts[channel.topic] += 1
            times.setdefault(channel.topic, []).append(message.log_time)
        attachments = [(a.name, a.media_type, bytes(a.data)) for a in reader.iter_attachments()]
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
    return {
        "stat_counts": {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()},
        "message_count": summary.statistics.message_count,
        "start": summary.statistics.message_start_time,
        "end": summary.statistics.message_end_time,
        "channels": {
            ch.topic: (summary.schemas[ch.schema_id].name, summary.schemas[ch.schema_id].encoding, ch.message_encoding)
            for ch in summary.channels.values()
        },
        "compressions": sorted({c.compression for c in summary.chunk_indexes}),
        "counts": dict(counts),
        "times": times,
        "attachments": attachments,
        "metadata": metadata,
    }


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module", params=list(RUNS), ids=list(RUNS))
def run(request, node, tmp_path_factory) -> dict:
    """A real run folder made by ``python -m wmr_exp``, read by both readers."""
    name = request.param
    extra, sliding = RUNS[name]
    # made once per pytest session: under pytest-xdist the workers share the base temp's parent
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent
    out = root / f"mcap_ts_run_{name}"
    with _file_lock(root / f"mcap_ts_run_{name}.lock"):
        if not (out / "metrics.json").is_file():  # metrics.json is written last: the run is complete
            shutil.rmtree(out, ignore_errors=True)
            subprocess.run(
                [sys.executable, "-m", "wmr_exp", "disturbance=[step,measurement_noise]", "sim.duration=4",
                 *extra, f"hydra.run.dir={out}"],
                check=True, cwd=REPO, capture_output=True, timeout=300,
            )
    mcap_path = out / "run.mcap"
    assert mcap_path.is_file(), f"no run.mcap in {out}: {sorted(p.name for p in out.iterdir())}"
    rc, ts_summary, err = read_ts(node, mcap_path, "--log-times")
    return {"name": name, "dir": out, "mcap": mcap_path, "sliding": sliding,
            "rc": rc, "ts": ts_summary, "stderr": err, "py": python_view(mcap_path)}


def expected_topics(run: dict) -> dict[str, str]:
    topics = {**FOXGLOVE_TOPICS, **PLAIN_TOPICS}
    if not run["sliding"]:
        del topics["/sliding"]
    return topics


# --------------------------------------------------------------------------- tests on real runs
def test_ts_reader_validates_every_message(run):
    ts = run["ts"]
    assert ts is not None, f"read_mcap.mjs printed no summary (exit {run['rc']}):\n{run['stderr']}"
    assert run["rc"] == 0 and ts["ok"], (
        f"read_mcap.mjs exit {run['rc']}: {ts['validation']['failure_count']} failure(s), first: "
        f"{json.dumps(ts['validation']['failures'][:1], indent=1)}\n{run['stderr']}"
    )
    assert ts["validation"]["failure_count"] == 0 and ts["validation"]["failures"] == []
    # every message was decoded and validated, and the TS reader saw every message Python sees
    assert ts["validation"]["messages_checked"] == ts["message_count"] == run["py"]["message_count"] > 0
    # each schema record compiled; the foxglove.* ones are the vendored files, byte for byte
    checks = {c["name"]: c for c in ts["schema_checks"]}
    assert set(checks) == set(expected_topics(run).values())
    for name, c in checks.items():
        assert c["encoding"] == "jsonschema" and c["compiled"], c
        if name.startswith("foxglove."):
            assert c["equals_vendored"] is True, c
            assert Path(c["vendored_file"]) == mw.FOXGLOVE_SCHEMA_DIR / f"{name.removeprefix('foxglove.')}.json"
    assert {n for n in checks if n.startswith("foxglove.")} == set(FOXGLOVE_TOPICS.values())
    # the chunks were compressed (the mcap Writer default is zstd) and decompressed by the TS reader
    assert ts["compressions"] == run["py"]["compressions"]
    assert set(ts["compressions"]) <= {"zstd", "lz4", ""}


def test_topics_and_schemas(run):
    ts = run["ts"]
    topics = expected_topics(run)
    got = {c["topic"]: c for c in ts["channels"]}
    assert set(got) == set(topics), f"topics {sorted(got)} != expected {sorted(topics)}"
    for topic, schema in topics.items():
        c = got[topic]
        assert (c["schema_name"], c["schema_encoding"], c["message_encoding"]) == (schema, "jsonschema", "json"), c
        assert run["py"]["channels"][topic] == (schema, "jsonschema", "json")
    assert ("/sliding" in got) is run["sliding"]
    assert set(ts["topics"]) == set(topics), "a channel without messages, or messages without a channel"
    assert ts["header"]["library"].startswith("wmr_exp mcap_writer")


def test_counts_match_python_reader(run):
    ts, py = run["ts"], run["py"]
    ts_counts = {topic: t["count"] for topic, t in ts["topics"].items()}
    assert ts_counts == py["counts"] == py["stat_counts"]
    assert {k: int(v) for k, v in ts["statistics"]["channel_message_counts"].items()} == py["stat_counts"]
    assert int(ts["statistics"]["message_count"]) == sum(ts_counts.values()) == ts["message_count"]
    rows = int(ts["metadata_by_name"]["wmr_exp"]["rows_logged"])
    for topic in ROW_TOPICS:
        if topic in ts_counts:
            assert ts_counts[topic] == rows, topic
    assert ts_counts["/reference/path"] == 1
    assert 2 <= ts_counts["/paths"] <= 5


def test_log_times_are_simulated_ns(run):
    ts, py = run["ts"], run["py"]
    t = pd.read_parquet(run["dir"] / "timeseries.parquet", columns=["t"])["t"].to_numpy(np.float64)
    cfg = yaml.safe_load((run["dir"] / "config.yaml").read_text())
    rate = cfg["output"]["log_rate_hz"]
    assert ts["metadata_by_name"]["wmr_exp"]["log_rate_hz"] in ("all", repr(float(rate)))
    idx = mw.decimation_indices(t, rate)
    expected_ns = [int(v) for v in np.rint(t[idx] * 1e9).astype(np.int64)]
    assert expected_ns[0] == 0
    assert expected_ns[-1] == int(np.rint(t[-1] * 1e9)) > 0
    assert len(expected_ns) == int(ts["metadata_by_name"]["wmr_exp"]["rows_logged"])

    for topic, tt in ts["topics"].items():
        log_times = [int(v) for v in tt["log_times"]]
        assert log_times == py["times"][topic], topic  # same times as the Python reader
        assert (int(tt["first_log_time"]), int(tt["last_log_time"])) == (py["times"][topic][0], py["times"][topic][-1])
        assert tt["publish_equals_log"] and tt["sequences_increasing"], (topic, tt)
        assert int(tt["first_log_time"]) == 0, topic
        if topic in ROW_TOPICS:
            assert log_times == expected_ns, topic  # one message per logged row, at round(t * 1e9)
        elif topic == "/paths":
            assert set(log_times) <= set(expected_ns) and log_times[-1] == expected_ns[-1]
        else:  # /reference/path: once, at t0
            assert log_times == [0]
    assert (int(ts["statistics"]["message_start_time"]), int(ts["statistics"]["message_end_time"])) \
        == (py["start"], py["end"]) == (0, expected_ns[-1])


def test_attachments_and_metadata(run):
    ts, py = run["ts"], run["py"]
    atts = {a["name"]: a for a in ts["attachments"]}
    assert [a["name"] for a in ts["attachments"]] == [a[0] for a in py["attachments"]]
    assert set(atts) == {"config.yaml", "foxglove_layout.json"}
    assert atts["config.yaml"]["media_type"] == "application/yaml"
    assert atts["foxglove_layout.json"]["media_type"] == "application/json"
    for name, media, data in py["attachments"]:
        assert (atts[name]["media_type"], atts[name]["size"], atts[name]["text"].encode()) == (media, len(data), data)
    assert yaml.safe_load(atts["config.yaml"]["text"]) == yaml.safe_load((run["dir"] / "config.yaml").read_text())
    layout = json.loads(atts["foxglove_layout.json"]["text"])
    assert layout == json.loads((run["dir"] / "foxglove_layout.json").read_text()) == mw.foxglove_layout()
    assert {a["log_time"] for a in ts["attachments"]} == {"0"} and {a["create_time"] for a in ts["attachments"]} == {"0"}

    assert [m["name"] for m in ts["metadata"]] == [m[0] for m in py["metadata"]]
    assert {"provenance", "wmr_exp"} <= set(ts["metadata_by_name"])
    for name, values in py["metadata"]:
        assert ts["metadata_by_name"][name] == values
    prov = json.loads((run["dir"] / "provenance.json").read_text())
    assert ts["metadata_by_name"]["provenance"] == {str(k): str(v) for k, v in prov.items()}
    info = ts["metadata_by_name"]["wmr_exp"]
    assert info["format_version"] == mw.FORMAT_VERSION == "1"
    omitted = [t for t in info["omitted_topics"].split(",") if t]
    assert ("/sliding" in omitted) is (not run["sliding"])
    assert set(omitted).isdisjoint(t["topic"] for t in ts["channels"])


# --------------------------------------------------------------------------- the checker itself
POSE_OK = b'{"timestamp":{"sec":0,"nsec":0},"frame_id":"world","pose":{"position":{"x":1,"y":2,"z":0},' \
          b'"orientation":{"x":0,"y":0,"z":0,"w":1}}}'


def write_small(path: Path, *, pose: bytes = POSE_OK, pose_schema: bytes | None = None,
                errors: bytes | None = None, compression: CompressionType = CompressionType.ZSTD) -> Path:
    """A two-channel MCAP written with the Python mcap Writer (not wmr_exp's writer)."""
    with open(path, "wb") as fh:
        w = Writer(fh, compression=compression)
        w.start(profile="", library="test")
        pose_sid = w.register_schema(name="foxglove.PoseInFrame", encoding="jsonschema",
                                     data=pose_schema if pose_schema is not None else mw.foxglove_schema_text("PoseInFrame"))
        err_sid = w.register_schema(name="wmr_exp.Errors", encoding="jsonschema",
                                    data=json.dumps(mw.plain_topic_schema("/errors")).encode())
        pose_ch = w.register_channel(topic="/robot/pose", message_encoding="json", schema_id=pose_sid)
        err_ch = w.register_channel(topic="/errors", message_encoding="json", schema_id=err_sid)
        w.add_message(pose_ch, 0, pose, 0, 0)
        if errors is None:
            errors = b'{"timestamp":{"sec":0,"nsec":0},"t":0,"x_e":1,"y_e":null,"theta_e":0,"e_pos":null}'
        w.add_message(err_ch, 10, errors, 10, 0)
        w.finish()
    return path


def test_checker_accepts_valid_lz4_and_uncompressed_files(node, tmp_path):
    for comp, name in [(CompressionType.LZ4, "lz4"), (CompressionType.NONE, "")]:
        rc, summary, err = read_ts(node, write_small(tmp_path / f"ok_{name or 'none'}.mcap", compression=comp))
        assert rc == 0 and summary["ok"], err
        assert summary["compressions"] == [name]
        assert summary["validation"]["messages_checked"] == 2
        assert {t: v["count"] for t, v in summary["topics"].items()} == {"/robot/pose": 1, "/errors": 1}


@pytest.mark.parametrize(
    "case, kwargs, kind, topic",
    [
        ("pose_without_orientation",
         {"pose": b'{"timestamp":{"sec":0,"nsec":0},"frame_id":"world","pose":{"position":{"x":1,"y":2,"z":0}}}'},
         "message", "/robot/pose"),
        ("pose_number_as_string",
         {"pose": POSE_OK.replace(b'"x":1', b'"x":"1"')}, "message", "/robot/pose"),
        ("negative_nsec", {"pose": POSE_OK.replace(b'"nsec":0', b'"nsec":-1')}, "message", "/robot/pose"),
        ("plain_field_missing",
         {"errors": b'{"timestamp":{"sec":0,"nsec":0},"t":0,"x_e":1,"y_e":null,"theta_e":0}'}, "message", "/errors"),
        ("nan_literal",
         {"errors": b'{"timestamp":{"sec":0,"nsec":0},"t":0,"x_e":NaN,"y_e":null,"theta_e":0,"e_pos":null}'},
         "message", "/errors"),
        ("foxglove_schema_reformatted",
         {"pose_schema": json.dumps(json.loads(mw.foxglove_schema_text("PoseInFrame"))).encode()}, "schema-text", None),
    ],
)
def test_checker_rejects(node, tmp_path, case, kwargs, kind, topic):
    rc, summary, err = read_ts(node, write_small(tmp_path / f"{case}.mcap", **kwargs))
    assert rc == 1, f"{case}: exit {rc}\n{err}"
    assert summary is not None and summary["ok"] is False
    first = summary["validation"]["failures"][0]
    assert first["kind"] == kind and first.get("topic") == topic, first
    assert summary["validation"]["failure_count"] == 1, summary["validation"]
    assert "first:" in err  # the first failure is printed on stderr too


def test_checker_exits_2_on_unreadable_file(node, tmp_path):
    bad = tmp_path / "not.mcap"
    bad.write_bytes(b"this is not an mcap file")
    rc, summary, err = read_ts(node, bad)
    assert rc == 2 and summary is None and "cannot read" in err

"""Tests of wmr_exp.experiment.io.mcap_writer: MCAP structure, Foxglove schemas, times, decimation."""

from __future__ import annotations

import json
import math
import os
from collections import Counter, defaultdict
from pathlib import Path

import jsonschema
import numpy as np
import pandas as pd
import pytest
from mcap.reader import NonSeekingReader, make_reader

from wmr_exp.experiment.io import mcap_writer as mw
from wmr_exp.experiment.io.mcap_writer import FOXGLOVE_SCHEMA_DIR, TOPICS, foxglove_layout, write_run_mcap

pytestmark = pytest.mark.xdist_group("mcap")  # one worker builds its fixtures (conftest.py)

CONFIG_YAML = "controller:\n  name: ye_wang_2020\n  k1: 2.5\nsim:\n  dt: 0.001\n  t_final: 2.0\n"
PROVENANCE = {"git_commit": "0123abcd", "python": "3.11", "created": "2026-01-01T00:00:00Z"}
FOXGLOVE_FILES = {
    "foxglove.PoseInFrame": "PoseInFrame.json",
    "foxglove.FrameTransform": "FrameTransform.json",
    "foxglove.SceneUpdate": "SceneUpdate.json",
    "foxglove.PosesInFrame": "PosesInFrame.json",
}
PLAIN_FIELDS = {
    "/errors": ["x_e", "y_e", "theta_e", "e_pos"],
    "/velocity": ["v", "omega", "v_c", "omega_c"],
    "/torque": ["tau_1", "tau_2"],
    "/sliding": ["s_1", "s_2"],
    "/adaptive": ["xi_0", "xi_1", "xi_2", "d_hat"],
    "/disturbance": ["d_1", "d_2"],
}


def circle_run(t_final: float = 2.0, rate: float = 1000.0, nan_sliding: str = "some") -> pd.DataFrame:
    """A robot driving around a circle (several turns of unwrapped theta), with SI columns."""
    n = int(round(t_final * rate)) + 1
    t = np.arange(n) / rate
    r, w = 1.5, 4.0  # 4 rad/s: theta goes past 2 pi within 2 s
    theta_ref = w * t + np.pi / 2
    x_ref, y_ref = r * np.cos(w * t), r * np.sin(w * t)
    x = x_ref + 0.05 * np.exp(-t)
    y = y_ref - 0.03 * np.exp(-t)
    theta = theta_ref + 0.2 * np.exp(-2 * t)
    df = pd.DataFrame(
        {
            "t": t, "x": x, "y": y, "theta": theta,
            "x_ref": x_ref, "y_ref": y_ref, "theta_ref": theta_ref,
            "x_e": 0.05 * np.exp(-t), "y_e": -0.03 * np.exp(-t), "theta_e": -0.2 * np.exp(-2 * t),
            "v": np.full(n, r * w), "omega": np.full(n, w), "v_c": np.full(n, r * w) + 0.01,
            "omega_c": np.full(n, w) - 0.01,
            "tau_1": np.sin(t), "tau_2": np.cos(t),
            "s_1": np.tanh(t - 1), "s_2": 1e-12 * np.exp(t),
            "xi_0": 1 + t, "xi_1": 2 + t, "xi_2": 3 + t, "d_hat": 0.1 * t,
            "d_1": 0.5 * np.sin(3 * t), "d_2": 0.2 * np.cos(3 * t),
        }
    )
    if nan_sliding == "some":
        df.loc[df.index[: min(200, n - 1)], ["s_1", "s_2"]] = np.nan
        if n > 500:
            df.loc[df.index[500], "s_2"] = np.inf
    elif nan_sliding == "all":
        df[["s_1", "s_2"]] = np.nan
    return df


def expected_rows(n: int, step: int) -> np.ndarray:
    idx = np.arange(0, n, step)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def strict_json(data: bytes):
    def no_constant(name):
        raise ValueError(f"non-JSON constant {name}")

    return json.loads(data, parse_constant=no_constant)


def read_all(path: Path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [(ch.topic, sch, msg) for sch, ch, msg in reader.iter_messages(log_time_order=False)]
        attachments = {a.name: a for a in reader.iter_attachments()}
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return summary, messages, attachments, metadata


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap") / "run.mcap"
    df = circle_run()
    write_run_mcap(out, df, config_yaml=CONFIG_YAML, provenance=PROVENANCE, log_rate_hz=50.0)
    return out, df, read_all(out)


def test_summary_channels_and_schemas(written):
    path, _df, (summary, _msgs, _att, _meta) = written
    topics = {ch.topic: ch for ch in summary.channels.values()}
    assert set(topics) == set(TOPICS)
    for topic, ch in topics.items():
        sch = summary.schemas[ch.schema_id]
        assert ch.message_encoding == "json"
        assert sch.encoding == "jsonschema"
        assert sch.name == TOPICS[topic]
        if sch.name.startswith("foxglove."):
            # the vendored published schema, byte for byte
            assert sch.data == (FOXGLOVE_SCHEMA_DIR / FOXGLOVE_FILES[sch.name]).read_bytes()
        else:
            schema = json.loads(sch.data)
            jsonschema.Draft7Validator.check_schema(schema)
            assert schema["title"] == sch.name
            assert {"timestamp", "t", *PLAIN_FIELDS[topic]} <= set(schema["properties"])
            for name in PLAIN_FIELDS[topic]:
                assert set(schema["properties"][name]["type"]) == {"number", "null"}
    assert summary.statistics.message_count == sum(summary.statistics.channel_message_counts.values())
    assert not os.path.exists(str(path) + ".tmp")


def test_vendored_schemas_are_foxglove_published():
    for name, fname in FOXGLOVE_FILES.items():
        schema = json.loads((FOXGLOVE_SCHEMA_DIR / fname).read_text())
        assert schema["title"] == name
        assert schema["$comment"] == "Generated by https://github.com/foxglove/foxglove-sdk"
        assert "$ref" not in (FOXGLOVE_SCHEMA_DIR / fname).read_text()  # self-contained
    assert (FOXGLOVE_SCHEMA_DIR / "README.md").is_file()


def test_every_message_is_strict_json_and_validates(written):
    _path, _df, (summary, msgs, _att, _meta) = written
    validators = {}
    for sch in summary.schemas.values():
        schema = json.loads(sch.data)
        cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft7Validator)
        validators[sch.id] = cls(schema)
    seen = Counter()
    for topic, sch, msg in msgs:
        obj = strict_json(msg.data)  # no NaN / Infinity anywhere
        validators[sch.id].validate(obj)
        seen[topic] += 1
    assert set(seen) == set(TOPICS)
    # the validators are not vacuous
    pose_sid = next(sch.id for topic, sch, _m in msgs if topic == "/robot/pose")
    assert not validators[pose_sid].is_valid({"timestamp": {"sec": 0, "nsec": 0}, "frame_id": "world"})
    torque_sid = next(sch.id for topic, sch, _m in msgs if topic == "/torque")
    assert not validators[torque_sid].is_valid({"timestamp": {"sec": 0, "nsec": 0}, "t": 0.0, "tau_1": "x"})


def test_foxglove_pose_and_tf_content(written):
    _path, df, (_s, msgs, _att, _meta) = written
    idx = expected_rows(len(df), 20)
    theta = df["theta"].to_numpy()[idx]
    theta_ref = df["theta_ref"].to_numpy()[idx]
    by_topic = defaultdict(list)
    for topic, _sch, msg in msgs:
        by_topic[topic].append((msg, strict_json(msg.data)))

    def yaw(q):
        assert q["x"] == 0.0 and q["y"] == 0.0
        assert math.isclose(q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 + q["w"] ** 2, 1.0, rel_tol=1e-9)
        return 2.0 * math.atan2(q["z"], q["w"])

    def wrapped_diff(a, b):
        return abs((a - b + math.pi) % (2 * math.pi) - math.pi)

    for topic, angles, xcol, ycol in (
        ("/robot/pose", theta, "x", "y"),
        ("/reference/pose", theta_ref, "x_ref", "y_ref"),
    ):
        rows = by_topic[topic]
        assert len(rows) == len(idx)
        for k, (msg, obj) in enumerate(rows):
            assert obj["frame_id"] == "world"
            assert wrapped_diff(yaw(obj["pose"]["orientation"]), angles[k]) < 1e-8
            assert obj["pose"]["orientation"]["w"] >= 0.0
            assert math.isclose(obj["pose"]["position"]["x"], df[xcol].iloc[idx[k]], rel_tol=1e-9, abs_tol=1e-12)
            assert math.isclose(obj["pose"]["position"]["y"], df[ycol].iloc[idx[k]], rel_tol=1e-9, abs_tol=1e-12)
            assert obj["pose"]["position"]["z"] == 0.0
            stamp = obj["timestamp"]
            assert stamp["sec"] * 1_000_000_000 + stamp["nsec"] == msg.log_time
    # theta really is unwrapped past 2 pi in this run, and the yaw still matches
    assert theta.max() > 2 * math.pi

    tfs = by_topic["/tf"]
    assert len(tfs) == len(idx)
    for k, (msg, obj) in enumerate(tfs):
        assert obj["parent_frame_id"] == "world" and obj["child_frame_id"] == "robot"
        assert wrapped_diff(yaw(obj["rotation"]), theta[k]) < 1e-8
        assert obj["translation"] == by_topic["/robot/pose"][k][1]["pose"]["position"]

    paths = by_topic["/paths"]
    assert 2 <= len(paths) <= 12
    final = paths[-1][1]
    ents = {e["id"]: e for e in final["entities"]}
    assert set(ents) == {"reference_path", "robot_path"}
    for ent in ents.values():
        (line,) = ent["lines"]
        assert line["type"] == 0  # LINE_STRIP
        assert len(line["points"]) == len(idx)
    first_robot = {e["id"]: e for e in paths[0][1]["entities"]}["robot_path"]["lines"][0]["points"]
    assert len(first_robot) == 1  # the robot path grows
    (refpath,) = by_topic["/reference/path"]
    assert refpath[0].log_time == 0 and len(refpath[1]["poses"]) == len(idx)


def test_log_times_and_decimation(written):
    _path, df, (summary, msgs, _att, _meta) = written
    n = len(df)
    idx = expected_rows(n, 20)  # 1 kHz -> 50 Hz: every 20th row, plus the last
    assert len(idx) == 101
    t_ns = np.rint(df["t"].to_numpy()[idx] * 1e9).astype(np.int64)
    times = [m.log_time for _t, _s, m in msgs]
    assert times == sorted(times)  # file order is non-decreasing
    assert all(isinstance(v, int) for v in times)
    assert times[0] == 0 and times[-1] == round(df["t"].iloc[-1] * 1e9) == 2_000_000_000
    assert all(m.publish_time == m.log_time for _t, _s, m in msgs)
    per_topic = defaultdict(list)
    for topic, _s, m in msgs:
        per_topic[topic].append(m.log_time)
    for topic in ["/robot/pose", "/reference/pose", "/tf", *PLAIN_FIELDS]:
        assert per_topic[topic] == t_ns.tolist(), topic
    assert summary.statistics.message_start_time == 0
    assert summary.statistics.message_end_time == 2_000_000_000


def test_last_row_always_logged_and_every_row_options(tmp_path):
    df = circle_run(t_final=2.013)  # 2014 rows: the last row is not on the 20-row grid
    out = tmp_path / "a.mcap"
    write_run_mcap(out, df, config_yaml="", provenance={}, log_rate_hz=50.0)
    _s, msgs, _a, meta = read_all(out)
    poses = [m.log_time for topic, _s, m in msgs if topic == "/robot/pose"]
    idx = expected_rows(len(df), 20)
    assert len(poses) == len(idx) == 102
    assert poses[-1] == 2_013_000_000 and poses[-2] == 2_000_000_000
    assert meta["wmr_exp"]["rows_logged"] == str(len(idx))

    small = circle_run(t_final=0.05)
    for rate in (None, 0, -1.0):
        write_run_mcap(out, small, config_yaml="", provenance={}, log_rate_hz=rate)
        _s, msgs, _a, _m = read_all(out)
        assert sum(topic == "/torque" for topic, _s, _m in msgs) == len(small) == 51
    write_run_mcap(out, small, config_yaml="", provenance={}, log_rate_hz=200.0)  # every 5th row
    _s, msgs, _a, _m = read_all(out)
    assert [m.log_time for topic, _s, m in msgs if topic == "/tf"] == [i * 5_000_000 for i in range(11)]


def test_nan_written_as_null(written):
    _path, df, (_s, msgs, _att, _meta) = written
    idx = expected_rows(len(df), 20)
    sliding = [strict_json(m.data) for topic, _s, m in msgs if topic == "/sliding"]
    assert len(sliding) == len(idx)
    s1 = df["s_1"].to_numpy()[idx]
    for obj, want in zip(sliding, s1):
        if np.isfinite(want):
            assert math.isclose(obj["s_1"], want, rel_tol=1e-9)
        else:
            assert obj["s_1"] is None
    assert sliding[0]["s_1"] is None and sliding[-1]["s_1"] is not None
    k = int(np.flatnonzero(idx == 500)[0])
    assert sliding[k]["s_2"] is None  # +inf -> null
    assert math.isclose(sliding[-1]["s_2"], df["s_2"].iloc[-1], rel_tol=1e-9)  # tiny values keep precision
    t_field = [strict_json(m.data)["t"] for topic, _s, m in msgs if topic == "/errors"]
    assert np.allclose(t_field, df["t"].to_numpy()[idx], rtol=0, atol=1e-12)
    err = [strict_json(m.data) for topic, _s, m in msgs if topic == "/errors"]
    assert all(math.isclose(e["e_pos"], math.hypot(e["x_e"], e["y_e"]), rel_tol=1e-9) for e in err)


def test_all_nan_topic_is_omitted(tmp_path):
    out = tmp_path / "b.mcap"
    df = circle_run(nan_sliding="all").drop(columns=["d_1", "d_2"])
    write_run_mcap(out, df, config_yaml="", provenance={})
    summary, msgs, _a, meta = read_all(out)
    topics = {ch.topic for ch in summary.channels.values()}
    assert "/sliding" not in topics and "/disturbance" not in topics
    assert topics == set(TOPICS) - {"/sliding", "/disturbance"}
    assert meta["wmr_exp"]["omitted_topics"] == "/sliding,/disturbance"
    for _topic, _s, m in msgs:
        strict_json(m.data)


def test_attachments_and_metadata_round_trip(written):
    _path, _df, (_s, _m, att, meta) = written
    assert att["config.yaml"].media_type == "application/yaml"
    assert att["config.yaml"].data.decode("utf-8") == CONFIG_YAML
    assert att["foxglove_layout.json"].media_type == "application/json"
    assert json.loads(att["foxglove_layout.json"].data) == foxglove_layout()
    assert meta["provenance"] == PROVENANCE
    assert meta["wmr_exp"]["format_version"] == "1"
    assert meta["wmr_exp"]["rows_in"] == "2001" and meta["wmr_exp"]["rows_logged"] == "101"


def test_linear_read_and_crcs(written):
    path = written[0]
    with open(path, "rb") as f:
        n = sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages())
    assert n == written[2][0].statistics.message_count


def test_layout_refers_to_written_topics_and_fields():
    layout = foxglove_layout()
    assert set(layout) >= {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"}
    panels = layout["configById"]
    three_d = [v for k, v in panels.items() if k.startswith("3D!")]
    assert len(three_d) == 1 and three_d[0]["followTf"] == "robot"
    assert set(three_d[0]["topics"]) <= set(TOPICS) and "/paths" in three_d[0]["topics"]
    plotted = set()
    for key, cfg in panels.items():
        if key.startswith("Plot!"):
            for series in cfg["paths"]:
                topic, field = series["value"].split(".", 1)
                assert field in PLAIN_FIELDS[topic]
                plotted.add(topic)
    assert plotted == {"/errors", "/torque", "/adaptive"}

    def leaves(node):
        if isinstance(node, str):
            return {node}
        return leaves(node["first"]) | leaves(node["second"])

    assert leaves(layout["layout"]) == set(panels)
    layout["configById"].clear()  # a copy: the module's layout is unaffected
    assert foxglove_layout()["configById"]


def test_a_long_recording_spans_chunks_and_reads_back_whole(tmp_path):
    df = circle_run(t_final=5.0)  # every row logged: ~45,000 messages, several 1 MiB chunks
    path = tmp_path / "long.mcap"
    write_run_mcap(path, df, config_yaml=CONFIG_YAML, provenance=PROVENANCE, log_rate_hz=None)
    summary, messages, _a, _meta = read_all(path)
    assert summary.statistics.chunk_count >= 3
    per_topic = Counter(topic for topic, _s, _m in messages)
    assert per_topic["/robot/pose"] == per_topic["/torque"] == len(df)  # every row, on each topic
    seq = [m.sequence for topic, _s, m in messages if topic == "/torque"]
    assert seq == list(range(len(df)))  # in row order, sequence = the row


def test_atomic_write(tmp_path, monkeypatch):
    out = tmp_path / "sub" / "run.mcap"
    df = circle_run(t_final=0.2)
    write_run_mcap(str(out), df, config_yaml="a: 1\n", provenance={})
    before = out.read_bytes()
    assert sorted(os.listdir(out.parent)) == ["run.mcap"]

    with pytest.raises(ValueError):
        write_run_mcap(out, df.drop(columns=["theta"]), config_yaml="", provenance={})

    def boom(self):
        raise RuntimeError("disk full")

    monkeypatch.setattr(mw.Writer, "finish", boom)
    with pytest.raises(RuntimeError):
        write_run_mcap(out, df, config_yaml="changed", provenance={})
    assert out.read_bytes() == before  # the old file is untouched
    assert sorted(os.listdir(out.parent)) == ["run.mcap"]  # and no .tmp is left


def test_bad_times_rejected(tmp_path):
    df = circle_run(t_final=0.1)
    bad = df.copy()
    bad.loc[5, "t"] = 0.0
    with pytest.raises(ValueError):
        write_run_mcap(tmp_path / "x.mcap", bad, config_yaml="", provenance={})
    neg = df.copy()
    neg["t"] -= 1.0
    with pytest.raises(ValueError):
        write_run_mcap(tmp_path / "x.mcap", neg, config_yaml="", provenance={})
    assert not list(tmp_path.iterdir())

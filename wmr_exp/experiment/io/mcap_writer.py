"""Write one simulation run as an MCAP recording that opens in Foxglove as it is.

Public API
----------
``write_run_mcap(path, ts, *, config_yaml, provenance, log_rate_hz=50.0, frame_id="world", loops=None)``
    Write the run's time series ``ts`` (one row per control sample, SI units) to ``path``.
``foxglove_layout(loop_topics=None) -> dict``
    A Foxglove layout (3D panel + Plot panels) for these recordings; it is also stored in
    every MCAP as the attachment ``foxglove_layout.json``.
``TOPICS``
    Topic name -> schema name of everything the writer may emit for any run; a loop with
    signals of its own adds its topic (:func:`.plain_topics.loop_topics`).

What is in the file
-------------------
All messages are JSON (message encoding ``json``); every schema record has schema encoding
``jsonschema``.  Log and publish times are integer nanoseconds of *simulated* time
(``round(t * 1e9)``), non-decreasing.  Rows are decimated to ``log_rate_hz`` (see
:func:`decimation_indices`); the last row is always logged.

======================  ========================  ==========================================
topic                   schema                    content
======================  ========================  ==========================================
``/robot/pose``         foxglove.PoseInFrame      robot pose (x, y, yaw=theta) in ``frame_id``
``/reference/pose``     foxglove.PoseInFrame      reference pose (x_ref, y_ref, theta_ref)
``/tf``                 foxglove.FrameTransform   ``frame_id`` -> ``robot``
``/paths``              foxglove.SceneUpdate      LINE_STRIP entities ``reference_path``
                                                  (complete, from the first message on) and
                                                  ``robot_path`` (grows): 5 messages at
                                                  evenly spaced logged rows, first and last
``/reference/path``     foxglove.PosesInFrame     the whole reference path, once, at t0
``/errors``             wmr_exp.Errors            x_e, y_e [m], theta_e [rad],
                                                  e_pos = hypot(x_e, y_e) [m]
``/velocity``           wmr_exp.Velocity          v, v_c [m/s], omega, omega_c [rad/s]
``/torque``             wmr_exp.Torque            tau_1, tau_2 [N m]
``/sliding``            wmr_exp.Sliding           s_1, s_2
``/adaptive``           wmr_exp.Adaptive          xi_0, xi_1, xi_2, d_hat
``/disturbance``        wmr_exp.Disturbance       d_1 [N], d_2 [N m]
``/loop/outer``,        wmr_exp.LoopSignals.NAME  the signals a loop declares of its own, its
``/loop/inner``                                   units in the fields' descriptions (only for
                                                  a loop with signals; NAME: the loop's name)
======================  ========================  ==========================================

The ``foxglove.*`` schemas are Foxglove's published JSON schemas, vendored byte for byte in
``wmr_exp/io/foxglove_schemas/`` (see the README there) and embedded verbatim in the MCAP.

Plain (``wmr_exp.*``) messages carry ``"timestamp": {"sec", "nsec"}`` (simulated time, the
same value as the log time) and ``"t"`` (simulated time in seconds, float), then their fields.
A non-finite value (NaN, +-inf) is written as JSON ``null`` (JSON has no NaN); the schemas allow
``null`` for every field.  A plain topic whose fields are all missing from ``ts`` or all NaN
(e.g. ``/sliding`` for a controller without sliding variables) is not written at all.
Numbers are written with 10 significant digits (``%.10g``; relative error <= 5e-11) -- the
MCAP is for viewing, ``timeseries.parquet`` keeps full precision.  Each message's MCAP
sequence number is the index of its logged row; a path line or ``/reference/path`` holds at
most 600 points (evenly thinned beyond that).
Rows whose pose (x, y, theta) is not finite are left out of ``/robot/pose``, ``/tf`` and
``robot_path`` (and likewise for the reference topics), since the Foxglove schemas need numbers.

Attachments: ``config.yaml`` (``application/yaml``, the resolved config) and
``foxglove_layout.json`` (``application/json``).  Metadata records: ``provenance`` (the
caller's dict, values coerced to ``str``) and ``wmr_exp`` (``format_version`` = "1" and a few
facts about the decimation).  Attachment times are fixed (create_time 0, log_time = first
logged time) so that the same inputs give the same bytes.

The file is written to a unique temporary name beside ``path`` (:func:`.run_files.temp_path`) and
moved onto ``path`` with :func:`os.replace`.
"""

from __future__ import annotations

import functools
import json
import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from mcap.writer import CompressionType, Writer

from ..provenance import package_version
from .foxglove_layout import ROBOT_FRAME, foxglove_layout
from .plain_topics import PLAIN_TOPICS, loop_topics, plain_schema_record, plain_topic_schema
from .run_files import temp_path

__all__ = [
    "FORMAT_VERSION",
    "TOPICS",
    "FOXGLOVE_SCHEMA_DIR",
    "decimation_indices",
    "foxglove_layout",
    "foxglove_schema_text",
    "plain_topic_schema",
    "write_run_mcap",
]

FORMAT_VERSION = "1"
FOXGLOVE_SCHEMA_DIR = Path(__file__).resolve().parent / "foxglove_schemas"

_PATH_MESSAGES = 4  # number of growing /paths messages (plus the first one at t0)
_MAX_PATH_POINTS = 600  # cap on the points of one path line / of /reference/path

TOPICS: dict[str, str] = {
    "/robot/pose": "foxglove.PoseInFrame",
    "/reference/pose": "foxglove.PoseInFrame",
    "/tf": "foxglove.FrameTransform",
    "/paths": "foxglove.SceneUpdate",
    "/reference/path": "foxglove.PosesInFrame",
    **{topic: spec[0] for topic, spec in PLAIN_TOPICS.items()},
}

# --------------------------------------------------------------------------- schemas
@functools.lru_cache(maxsize=None)
def foxglove_schema_text(name: str) -> bytes:
    """Bytes of the vendored Foxglove JSON schema ``name`` (e.g. ``"PoseInFrame"``)."""
    short = name.removeprefix("foxglove.")
    return (FOXGLOVE_SCHEMA_DIR / f"{short}.json").read_bytes()


# --------------------------------------------------------------------------- helpers
def decimation_indices(t: np.ndarray, log_rate_hz: float | None) -> np.ndarray:
    """Row indices logged for sample times ``t`` at ``log_rate_hz``.

    Every ``max(1, round(1 / (dt * log_rate_hz)))``-th row from row 0, with ``dt`` the mean
    sample step ``(t[-1] - t[0]) / (n - 1)``, and always the last row.  ``log_rate_hz`` None or
    <= 0 means every row.
    """
    n = len(t)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    step = 1
    if log_rate_hz is not None and log_rate_hz > 0 and n > 1:
        dt = (float(t[-1]) - float(t[0])) / (n - 1)
        if dt > 0 and math.isfinite(dt):
            step = max(1, int(round(1.0 / (dt * float(log_rate_hz)))))
    idx = np.arange(0, n, step, dtype=np.int64)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


# Numbers are written with "%.10g": 10 significant digits (relative error <= 5e-11), valid JSON
# for every finite float, and much faster than the shortest round-trip repr().
_NUM = "%.10g"


def _esc(s: str) -> str:
    """``s`` made safe to put inside a %-format template."""
    return s.replace("%", "%%")


def _tokens(values: np.ndarray) -> list[str]:
    """JSON number tokens of a float array (``%.10g``); non-finite values become ``null``."""
    finite = np.isfinite(values)
    if finite.all():
        return [_NUM % v for v in values.tolist()]
    return [(_NUM % v) if ok else "null" for v, ok in zip(values.tolist(), finite.tolist())]


def _wrap(theta: np.ndarray) -> np.ndarray:
    """Angle wrapped to [-pi, pi)."""
    return (theta + np.pi) % (2.0 * np.pi) - np.pi


def _quat_z(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(z, w) of the unit quaternion for a rotation by yaw ``theta`` about +z (x = y = 0).

    theta is wrapped to [-pi, pi) first, so w >= 0 and yaw = 2 atan2(z, w) = wrap(theta).
    """
    half = 0.5 * _wrap(theta)
    return np.sin(half), np.cos(half)


def _column(ts: Any, name: str, idx: np.ndarray, required: bool) -> np.ndarray | None:
    if name not in ts:
        if required:
            raise ValueError(f"write_run_mcap: column {name!r} missing from the time series")
        return None
    col = ts[name]
    if hasattr(col, "to_numpy"):  # a pandas column (pd.NA -> NaN)
        return np.asarray(col.to_numpy(dtype=np.float64, na_value=np.nan))[idx]
    return np.asarray(col, dtype=np.float64)[idx]


def _thin(indices: Sequence[int], cap: int) -> list[int]:
    """At most ``cap`` evenly spread entries of ``indices``, keeping the first and last."""
    n = len(indices)
    if n <= cap:
        return list(indices)
    pick = np.unique(np.linspace(0, n - 1, cap).round().astype(np.int64))
    return [indices[i] for i in pick.tolist()]


_POINT = '{"x":%s,"y":%s,"z":0.0}'
_QUAT = '{"x":0.0,"y":0.0,"z":%s,"w":%s}'
_STAMP = '{"sec":%d,"nsec":%d}'
_ENTITY = (
    '{"timestamp":%s,"frame_id":%s,"id":"%s","lifetime":{"sec":0,"nsec":0},"frame_locked":false,'
    '"metadata":[{"key":"source","value":"wmr_exp"}],"arrows":[],"cubes":[],"spheres":[],"cylinders":[],'
    '"lines":[{"type":0,"pose":{"position":{"x":0.0,"y":0.0,"z":0.0},'
    '"orientation":{"x":0.0,"y":0.0,"z":0.0,"w":1.0}},"thickness":0.02,"scale_invariant":false,'
    '"points":[%s],"color":%s,"colors":[],"indices":[]}],'
    '"triangles":[],"texts":[],"models":[]}'
)  # type 0 = LINE_STRIP; thickness in metres
_REF_COLOR = '{"r":0.2,"g":0.6,"b":1.0,"a":1.0}'
_ROBOT_COLOR = '{"r":1.0,"g":0.35,"b":0.1,"a":1.0}'


# --------------------------------------------------------------------------- writer
def write_run_mcap(
    path: str | os.PathLike[str],
    ts: Any,
    *,
    config_yaml: str,
    provenance: Mapping[str, str],
    log_rate_hz: float | None = 50.0,
    frame_id: str = "world",
    loops: Mapping[str, Mapping] | None = None,
) -> None:
    """Write the run time series ``ts`` (a pandas DataFrame, or a mapping of column name to
    1-D array) as an MCAP file at ``path``.

    ``ts`` needs the columns t, x, y, theta, x_ref, y_ref, theta_ref (SI units, t finite,
    >= 0 and non-decreasing); the other columns named in the module docstring are optional.
    ``loops``: what the loops log (:func:`wmr_exp.core.controllers.loop.loop_outputs`); a loop
    with signals of its own gets its topic ``/loop/outer`` or ``/loop/inner``.
    See the module docstring for the topics, schemas, attachments and metadata written.
    Raises ValueError for a missing required column or bad times.
    """
    path = os.fspath(path)
    t_all = _checked_times(ts)
    idx = decimation_indices(t_all, log_rate_hz)
    n = int(idx.size)
    t = t_all[idx]
    t_ns = np.maximum.accumulate(np.rint(t * 1e9).astype(np.int64)) if n else np.zeros(0, np.int64)
    ns_list = t_ns.tolist()
    stamps = [_STAMP % p for p in zip((t_ns // 1_000_000_000).tolist(), (t_ns % 1_000_000_000).tolist())]
    foxglove = _foxglove_messages(ts, idx, stamps, frame_id)
    own = loop_topics(loops)
    topics = {**PLAIN_TOPICS, **own}
    plain = _plain_messages(ts, idx, stamps, t, topics)
    info = {
        "format_version": FORMAT_VERSION,
        "time": "log_time = publish_time = round(t * 1e9) ns of simulated time",
        "frame_id": frame_id,
        "robot_frame_id": ROBOT_FRAME,
        "log_rate_hz": "all" if not log_rate_hz or log_rate_hz <= 0 else repr(float(log_rate_hz)),
        "rows_in": str(len(t_all)),
        "rows_logged": str(n),
        "omitted_topics": ",".join(tp for tp in topics if tp not in plain),
    }
    tmp = str(temp_path(Path(path)))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    try:
        with open(tmp, "wb") as fh:
            _write_records(fh, foxglove, plain, topics, ns_list, config_yaml, provenance, info,
                           _layout_json(tuple(own.items())))
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _checked_times(ts: Any) -> np.ndarray:
    t_all = np.asarray(_column(ts, "t", slice(None), required=True))
    if t_all.size and (not np.all(np.isfinite(t_all)) or t_all[0] < 0):
        raise ValueError("write_run_mcap: column 't' must be finite and >= 0")
    if t_all.size > 1 and np.any(np.diff(t_all) < 0):
        raise ValueError("write_run_mcap: column 't' must be non-decreasing")
    return t_all


# Foxglove topics, in channel order, and their schema names
_FOXGLOVE_TOPICS = {"/robot/pose": "PoseInFrame", "/reference/pose": "PoseInFrame", "/tf": "FrameTransform",
                    "/paths": "SceneUpdate", "/reference/path": "PosesInFrame"}


def _foxglove_messages(ts: Any, idx: np.ndarray, stamps: list[str], frame_id: str) -> dict[str, list[str | None]]:
    """The Foxglove-schema topics' messages per logged row (None: nothing at that row); pose
    strings are built once and shared by /robot/pose, /tf and the paths."""
    n = len(stamps)
    frame_json = json.dumps(frame_id)
    robot_json = json.dumps(ROBOT_FRAME)

    def pose_parts(xc: str, yc: str, thc: str) -> tuple[list[str], list[str], list[int]]:
        px, py, pth = (_column(ts, c, idx, True) for c in (xc, yc, thc))
        qz, qw = _quat_z(pth)
        xs, ys, zs, ws = (_tokens(v) for v in (px, py, qz, qw))
        pos = [_POINT % p for p in zip(xs, ys)]
        quat = [_QUAT % q for q in zip(zs, ws)]
        ok = np.flatnonzero(np.isfinite(px) & np.isfinite(py) & np.isfinite(pth)).tolist()
        return pos, quat, ok

    rob_pos, rob_quat, rob_ok = pose_parts("x", "y", "theta")
    ref_pos, ref_quat, ref_ok = pose_parts("x_ref", "y_ref", "theta_ref")
    msgs: dict[str, list[str | None]] = {topic: [None] * n for topic in _FOXGLOVE_TOPICS}
    pose_tmpl = '{"timestamp":%s,"frame_id":' + _esc(frame_json) + ',"pose":{"position":%s,"orientation":%s}}'
    tf_tmpl = ('{"timestamp":%s,"parent_frame_id":' + _esc(frame_json) + ',"child_frame_id":'
               + _esc(robot_json) + ',"translation":%s,"rotation":%s}')
    robot, tf, ref = msgs["/robot/pose"], msgs["/tf"], msgs["/reference/pose"]
    for i in rob_ok:
        robot[i] = pose_tmpl % (stamps[i], rob_pos[i], rob_quat[i])
        tf[i] = tf_tmpl % (stamps[i], rob_pos[i], rob_quat[i])
    for i in ref_ok:
        ref[i] = pose_tmpl % (stamps[i], ref_pos[i], ref_quat[i])
    if n:
        ref_sel = _thin(ref_ok, _MAX_PATH_POINTS)
        ref_line = ",".join([ref_pos[i] for i in ref_sel])
        poses = ",".join(['{"position":%s,"orientation":%s}' % (ref_pos[i], ref_quat[i]) for i in ref_sel])
        msgs["/reference/path"][0] = '{"timestamp":%s,"frame_id":%s,"poses":[%s]}' % (stamps[0], frame_json, poses)
        rob_ok_arr = np.asarray(rob_ok, dtype=np.int64)
        paths = msgs["/paths"]
        for i in sorted({0, n - 1, *np.linspace(0, n - 1, _PATH_MESSAGES + 1).round().astype(int).tolist()}):
            upto = rob_ok[: int(np.searchsorted(rob_ok_arr, i, side="right"))]
            rob_line = ",".join([rob_pos[j] for j in _thin(upto, _MAX_PATH_POINTS)])
            ents = (_ENTITY % (stamps[i], frame_json, "reference_path", ref_line, _REF_COLOR) + ","
                    + _ENTITY % (stamps[i], frame_json, "robot_path", rob_line, _ROBOT_COLOR))
            paths[i] = '{"deletions":[],"entities":[%s]}' % ents
    return msgs


def _plain_messages(ts: Any, idx: np.ndarray, stamps: list[str], t: np.ndarray,
                    topics: Mapping[str, tuple]) -> dict[str, list[str]]:
    """The plain topics' messages per logged row; a topic whose every field is missing or
    non-finite is left out."""
    plain_msgs: dict[str, list[str]] = {}
    cols: dict[str, np.ndarray | None] = {}
    prefix = ['{"timestamp":%s,"t":%s,' % p for p in zip(stamps, _tokens(t))]
    nulls = ["null"] * len(stamps)
    for topic, (_title, _desc, fields) in topics.items():
        arrays: list[np.ndarray | None] = []
        for name, _unit in fields:
            if topic == "/errors" and name == "e_pos":
                xe, ye = cols.get("x_e"), cols.get("y_e")
                arr = np.hypot(xe, ye) if xe is not None and ye is not None else None
            else:
                arr = _column(ts, name, idx, required=False)
            cols[name] = arr
            arrays.append(arr)
        if not any(a is not None and np.isfinite(a).any() for a in arrays):
            continue
        tmpl = "%s" + ",".join('"%s":%%s' % name for name, _ in fields) + "}"
        toks = [_tokens(a) if a is not None else nulls for a in arrays]
        plain_msgs[topic] = [tmpl % row for row in zip(prefix, *toks)]
    return plain_msgs


def _write_records(fh, foxglove: dict, plain: dict, topics: Mapping[str, tuple], ns_list: list[int],
                   config_yaml: str, provenance: Mapping[str, str], info: dict[str, str], layout: bytes) -> None:
    """Schemas, channels, the messages in time order (sequence = logged row), the config and
    layout attachments and the metadata records, into the open file ``fh``."""
    writer = Writer(fh, compression=CompressionType.LZ4)  # ZSTD costs ~60 % more a message; Foxglove reads both
    writer.start(profile="", library=_library_string())

    def schema(name: str, data: bytes) -> int:
        return writer.register_schema(name=name, encoding="jsonschema", data=data)

    sids = {name: schema(f"foxglove.{name}", foxglove_schema_text(name)) for name in dict.fromkeys(_FOXGLOVE_TOPICS.values())}
    channels, per_row = [], []
    for topic, name in _FOXGLOVE_TOPICS.items():
        channels.append(writer.register_channel(topic=topic, message_encoding="json", schema_id=sids[name]))
        per_row.append(foxglove[topic])
    for topic, msgs in plain.items():
        sid = schema(*plain_schema_record(topic, topics[topic]))
        channels.append(writer.register_channel(topic=topic, message_encoding="json", schema_id=sid))
        per_row.append(msgs)
    add = writer.add_message
    for i, ns, row in zip(range(len(ns_list)), ns_list, zip(*per_row)):
        for ch, m in zip(channels, row):
            if m is not None:
                add(channel_id=ch, log_time=ns, data=m.encode(), publish_time=ns, sequence=i)
    first_ns = ns_list[0] if ns_list else 0
    writer.add_attachment(create_time=0, log_time=first_ns, name="config.yaml",
                          media_type="application/yaml", data=config_yaml.encode("utf-8"))
    writer.add_attachment(create_time=0, log_time=first_ns, name="foxglove_layout.json",
                          media_type="application/json", data=layout)
    writer.add_metadata("provenance", {str(k): str(v) for k, v in provenance.items()})
    writer.add_metadata("wmr_exp", info)
    writer.finish()


@functools.lru_cache(maxsize=8)
def _layout_json(loop_topics: tuple = ()) -> bytes:
    return json.dumps(foxglove_layout(dict(loop_topics)), indent=2).encode("utf-8")


@functools.lru_cache(maxsize=1)
def _library_string() -> str:
    return f"wmr_exp mcap_writer (format {FORMAT_VERSION}); mcap-python {package_version('mcap')}"

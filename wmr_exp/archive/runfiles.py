"""A run's files besides its results: each against the others and against what derives it.

``config.yaml`` is composed again from the run's ``.hydra/overrides.yaml`` (Hydra, with this
checkout's ``conf/``, when the archived ``conf/`` is byte for byte the same): so the overrides,
which label the run in ``metrics.parquet`` and the report, are those of the config that was run.
``.hydra/config.yaml`` (Hydra's, with its interpolations) must resolve to ``config.yaml``;
``provenance.json`` must state the run's run_id, seed and overrides (its code hash is the
re-run's check); ``foxglove_layout.json`` is what the writer writes for the loops' topics the
run's series records (``wmr_exp.loops``, checked by its re-run); ``.hydra/hydra.yaml`` and
``error.txt`` are records.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..names import CONFIG, ERROR, HYDRA_DIR, INPUT_KEYS, LAYOUT, PROVENANCE, TIMESERIES
from ..untrusted import read_parquet_kv
from ..experiment.io.run_files import CHECKSUMS, file_digest
from .guard import Limits, Unsafe, check_rel, inside, read_inside, shown
from .index import HYDRA_CONFIG, OVERRIDES, RunView
from .ledger import Ledger

HYDRA_RECORD = f"{HYDRA_DIR}/hydra.yaml"


def _check_checksums(root: Path, p: str, limits: Limits, left_out: set[str], ledger: Ledger) -> None:
    """The run's checksums.json (written with it, checked when it is reused) against its files
    (``left_out``: names the packing options leave out, e.g. the series of a summary-only archive)."""
    name = f"{p}/{CHECKSUMS}"
    try:
        sums = limits.json_object(root, name)
    except Unsafe as exc:
        ledger.fail(name, str(exc))
        return
    for rel, want in sums.items():
        if rel in left_out and f"{p}/{rel}" not in ledger.files:
            continue
        try:
            got = file_digest(inside(root, f"{p}/{check_rel(str(rel))}", "file"))
        except (Unsafe, OSError) as exc:
            got = str(exc)
        if got != want:
            ledger.fail(name, f"{shown(rel, 40)}: {shown(repr(want), 60)} recorded, the archived file is "
                              f"{shown(repr(got), 60)}")
    ledger.ok(name, "every file it names has the SHA-256 and size it records")


def _leaves(node, path=""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, f"{path}.{k}" if path else str(k))
    elif isinstance(node, list) and node:
        for i, v in enumerate(node):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, node


def _template(text: str) -> re.Pattern:
    """A pattern for what an interpolated string resolves to (each ``${...}`` any text)."""
    parts = re.split(r"\$\{[^}]*\}", text)
    return re.compile("^" + ".*".join(map(re.escape, parts)) + "$", re.S)


def _subtree(flat: dict, key: str) -> dict:
    return {k[len(key):]: v for k, v in flat.items() if k == key or k.startswith((key + ".", key + "["))}


def config_differences(hydra_cfg: dict, cfg: dict) -> list[str]:
    """Where Hydra's ``.hydra/config.yaml`` does not resolve to ``config.yaml`` (``${path}`` must
    be that value or node of the config, any other interpolation a string of its shape)."""
    full = dict(_leaves(cfg))
    seen, out = set(), []
    for key, value in _leaves({k: v for k, v in hydra_cfg.items() if k != "hydra"}):
        got = _subtree(full, key)
        seen.update(key + k for k in got)
        if isinstance(value, str) and "${" in value:
            ref = re.fullmatch(r"\$\{([\w.]+)\}", value)
            ok = got == _subtree(full, ref.group(1)) if ref else \
                set(got) == {""} and isinstance(got[""], str) and bool(_template(value).match(got[""]))
        else:
            x = got.get("", "<absent>") if set(got) <= {""} else got
            ok = x == value or (x != x and value != value)
        if not ok:
            out.append(f"{shown(key, 40)} is {shown(repr(value), 40)} there, {shown(repr(got.get('', got)), 40)} "
                       f"in {CONFIG}")
    out += [f"{shown(k, 40)} is only in {CONFIG}" for k in full if k not in seen and not k.startswith("hydra")]
    return out


def composed_differences(overrides: list[str], cfg: dict) -> list[str]:
    """Where ``config.yaml`` is not what the overrides compose to here (input paths by name)."""
    from ..experiment.compose import compose_plain

    want = compose_plain(overrides)
    a, b = dict(_leaves(want)), dict(_leaves(cfg))
    out = []
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key, "<absent>"), b.get(key, "<absent>")
        if key in INPUT_KEYS and isinstance(x, str) and isinstance(y, str):
            x, y = Path(x).name, Path(y).name
        if not (x == y or (x != x and y != y)):
            out.append(f"{shown(key, 40)} is {shown(repr(y), 40)}, the overrides give {shown(repr(x), 40)}")
    return out


def key_differences(overrides: list[str], cfg: dict) -> list[str] | None:
    """Where ``config.yaml`` does not hold what each override sets, checked key by key (a value
    override: the config's value there; ``controller=NAME``: the config's controller.name), for a
    run whose overrides cannot be composed here (a preset from a package not installed); None
    when an override cannot be checked so (another group)."""
    from ..experiment.compose import Parser, conf_composer

    out, composer = [], conf_composer()
    for o in Parser()(overrides):
        key = o.key_or_group
        if o.is_delete() or (composer.is_group(key) and key != "controller") or "/" in key or o.is_sweep_override():
            return None
        node, path = cfg, ["controller", "name"] if key == "controller" else key.split(".")
        for part in path:
            node = node.get(part, "<absent>") if isinstance(node, dict) else "<absent>"
        want = o.value()
        if not (node == want or (key == "controller" and node == str(want))):
            out.append(f"{shown(key, 40)}: the config holds {shown(repr(node), 40)}, the override "
                       f"{shown(repr(want), 40)}")
    return out


def check_run_files(root: Path, v: RunView, limits: Limits, conf_same: str, ledger: Ledger,
                    left_out: set[str] = frozenset()) -> None:
    """The checks of the module docstring for run ``v``; ``conf_same``: "" when the archived
    conf/ is this checkout's, else why not; ``left_out``: the run files the packing options leave out."""
    p = v.path
    rec, prov, cfg = v.rec or {}, v.prov, v.cfg
    for name, why in v.why.items():
        ledger.fail(name, why)
    if prov is not None:
        expect = {"run_id": rec.get("run_id"), "overrides": " ".join(v.overrides or []),
                  "seed": str(cfg.get("seed")) if isinstance(cfg, dict) else None}
        for key, want in expect.items():
            if str(prov.get(key)) != str(want):
                ledger.fail(f"{p}/{PROVENANCE}", f"{key} is {shown(repr(prov.get(key)), 40)}, the run's files say "
                                                 f"{shown(repr(want), 40)}")
        ledger.ok(f"{p}/{PROVENANCE}", "run_id, seed and overrides are the run's, its code hash the archived "
                                       "source's; host, versions and command are records of the machine")
    if cfg is not None and v.overrides is not None:
        if conf_same:
            ledger.skip(f"{p}/{OVERRIDES}", f"not composed again: {conf_same}")
        else:
            how = f"composed again with conf/: gives {v.cfg_rel}"
            try:
                diffs = [f"its overrides do not compose to {v.cfg_rel}: {d}"
                         for d in composed_differences(v.overrides, cfg)]
            except Exception as exc:  # noqa: BLE001 - ConfigError, a preset not here (tuned/..., a package's)
                why = f"cannot be composed here ({type(exc).__name__}: {shown(exc, 100)})"
                try:
                    diffs = key_differences(v.overrides, cfg)
                except Exception:  # noqa: BLE001 - an override Hydra cannot parse
                    diffs = None
                diffs = None if diffs is None else [f"not what {v.cfg_rel} holds: {d}" for d in diffs]
                how = f"{why}; each override is what {v.cfg_rel} holds (controller=NAME: its controller.name)"
            if diffs is None:
                ledger.skip(f"{p}/{OVERRIDES}", why)
            else:
                for d in diffs[:5]:
                    ledger.fail(f"{p}/{OVERRIDES}", d)
                ledger.ok(f"{p}/{OVERRIDES}", how)
    if v.cfg_rel == CONFIG and f"{p}/{HYDRA_CONFIG}" in ledger.files and cfg is not None:
        try:
            hydra_cfg = limits.yaml(root, f"{p}/{HYDRA_CONFIG}")
            diffs = config_differences(hydra_cfg if isinstance(hydra_cfg, dict) else {}, cfg)
        except Unsafe as exc:
            diffs = [str(exc)]
        for d in diffs[:5]:
            ledger.fail(f"{p}/{HYDRA_CONFIG}", f"does not resolve to {CONFIG}: {d}")
        ledger.ok(f"{p}/{HYDRA_CONFIG}", f"resolves to {CONFIG}")
    if f"{p}/{HYDRA_RECORD}" in ledger.files:
        try:
            hydra = limits.yaml(root, f"{p}/{HYDRA_RECORD}", limits.max_text)
            task = ((hydra or {}).get("hydra") or {}).get("overrides", {}).get("task")
        except (Unsafe, AttributeError) as exc:
            task = f"unreadable ({exc})"
        if task != v.overrides:
            ledger.fail(f"{p}/{HYDRA_RECORD}", f"its task overrides {shown(repr(task), 60)} are not the run's")
        ledger.record(f"{p}/{HYDRA_RECORD}", "Hydra's runtime record of the job (its overrides are checked)")
    if f"{p}/{LAYOUT}" in ledger.files:
        from ..experiment.io.foxglove_layout import foxglove_layout
        from ..experiment.io.plain_topics import loop_topics
        from ..experiment.io.run_files import LOOPS_KEY, json_bytes, parse_loop_outputs

        try:  # the loops' own topics as the run's series records them (checked by its re-run)
            ts = f"{p}/{TIMESERIES}"
            loops = parse_loop_outputs(read_parquet_kv(ts, LOOPS_KEY, root=root), ts) \
                if ts in ledger.files else {}
            same = read_inside(root, f"{p}/{LAYOUT}", 2**20) == json_bytes(foxglove_layout(loop_topics(loops)))
        except (Unsafe, ValueError) as exc:
            ledger.fail(f"{p}/{LAYOUT}", str(exc))
        else:
            (ledger.ok if same else ledger.fail)(f"{p}/{LAYOUT}", "what the writer writes" if same
                                                 else "not what the writer writes")
    if f"{p}/{CHECKSUMS}" in ledger.files:
        _check_checksums(root, p, limits, left_out, ledger)
    if f"{p}/{ERROR}" in ledger.files:
        ledger.record(f"{p}/{ERROR}", "the traceback of the failed run (its error line is checked in metrics.json)")

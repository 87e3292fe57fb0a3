"""Composing configs from conf/ with Hydra, fast and with one clear error per mistake."""

from __future__ import annotations

import contextlib
import functools
import os
import re
from collections import OrderedDict
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException, MissingConfigException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ..names import non_run_override_keys
from .config import ConfigError, shorten
from ..core.controllers.registry import all_loops, available, is_builtin

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
if not OmegaConf.has_resolver("wmr_conf"):
    # ${wmr_conf:} is the conf/ folder, for data files shipped with the configs
    OmegaConf.register_new_resolver("wmr_conf", lambda: str(CONF_DIR))
if not OmegaConf.has_resolver("wmr_non_run_keys"):
    # Hydra's override_dirname.exclude_keys (conf/config.yaml): the keys that do not change a run
    OmegaConf.register_new_resolver("wmr_non_run_keys", non_run_override_keys)
if not OmegaConf.has_resolver("wmr_with_tuned"):
    # conf/controllers/tuned.yaml: "a,b" -> "a,tuned/a,b,tuned/b"
    OmegaConf.register_new_resolver("wmr_with_tuned", lambda presets: ",".join(
        f"{p},tuned/{p}" for p in (x.strip() for x in str(presets).split(",")) if p))
if not OmegaConf.has_resolver("wmr_loops"):
    # conf/sweep/factorial.yaml: every registered outer or inner loop
    OmegaConf.register_new_resolver("wmr_loops", lambda part: ",".join(available(str(part))))


def _adhoc_sweep_name(task) -> str:
    from .sweep.plan import adhoc_sweep_name

    return adhoc_sweep_name(task)


if not OmegaConf.has_resolver("wmr_sweep_name"):
    # ${wmr_sweep_name:${hydra.overrides.task}}: the default sweep folder's name, from the overrides
    # (cached under the argument's text, so a job, whose own overrides differ, gets the launcher's)
    OmegaConf.register_new_resolver("wmr_sweep_name", _adhoc_sweep_name, use_cache=True)
GROUPS = ("controller", "controller/outer", "controller/inner", "trajectory", "disturbance", "plant", "sim", "scenario", "metrics",
          "sweep", "tune", "controllers")


def register_loop_configs() -> None:
    """The options of controller/outer and controller/inner: one config node per registered
    loop (built-in or installed with an entry point), generated from its parameter dataclass,
    so its defaults are written once, in the dataclass. A loop from outside wmr_exp also
    records its ``module``, so a config names the code it needs."""
    store = ConfigStore.instance()
    for loop in all_loops():
        node = {"kind": loop.name, **({} if is_builtin(loop) else {"module": loop.module}), **loop.defaults()}
        store.store(group=f"controller/{loop.part}", name=loop.name, node=node, provider="wmr_exp")


register_loop_configs()


def group_options(group: str) -> list[str]:
    """Options of a config group as Hydra sees them: conf/, Hydra's own configs and its plugins'
    (e.g. hydra/launcher: basic, joblib, slurm, submitit_local, submitit_slurm)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.utils import create_config_search_path
    from hydra.core.plugins import Plugins

    Plugins.instance()  # plugins register their config nodes when they are scanned
    loader = ConfigLoaderImpl(config_search_path=create_config_search_path(str(CONF_DIR)))
    return sorted(set(loader.get_group_options(group)))


def explain(exc: Exception, overrides: list[str]) -> ConfigError:
    """Turn a Hydra/OmegaConf composition error into one ConfigError line."""
    msg = str(exc)
    m = re.search(r"Could not find '([^']+)'", msg) or re.search(r"Could not load '([^']+)'", msg)
    if isinstance(exc, MissingConfigException) or m:
        path = m.group(1) if m else ""
        group, _, option = path.rpartition("/")
        if path.startswith("controller/tuned/"):
            return ConfigError("controller", path.partition("/")[2], _tuned_hint())
        if group in GROUPS or (CONF_DIR / group).is_dir() or group.startswith("hydra/"):
            return ConfigError(group, option, f"unknown option; allowed: {', '.join(group_options(group))}")
    m = re.search(r"Could not override '([^']+)'", msg)
    if m:
        key = m.group(1)
        value = next((o.split("=", 1)[1] for o in overrides if o.split("=", 1)[0] == key), None)
        if "To append to your config" in msg or "not in struct" in msg:
            parent = key.rpartition(".")[0]
            return ConfigError(key, value, f"unknown key{(' in ' + parent) if parent else ''}"
                                           f"{_allowed_keys(parent, overrides, key)} (add a new key with '+')")
        return ConfigError(key, value, msg.splitlines()[-1].strip())
    m = re.search(r"Error parsing override '([^']+)'", msg)
    if m:
        return ConfigError(m.group(1), None, "cannot parse this override (use key=value)")
    first = msg.strip().splitlines()[0] if msg.strip() else type(exc).__name__
    return ConfigError("overrides", " ".join(overrides), first)


def _tuned_hint() -> str:
    from ..names import TUNED_DIR

    have = sorted(p.stem for p in Path(TUNED_DIR).glob("*.yaml"))
    return (f"no such tuned preset in {TUNED_DIR}/ (tuned: {', '.join('tuned/' + h for h in have) or 'none yet'}); "
            f"write one with python -m wmr_exp +tune=NAME")


def _allowed_keys(parent: str, overrides: list[str], bad_key: str) -> str:
    rest = [o for o in overrides if o.split("=", 1)[0] != bad_key]
    try:
        cfg = _compose(rest)
        node = OmegaConf.select(cfg, parent) if parent else cfg
        if isinstance(node, DictConfig):
            return "; allowed: " + ", ".join(str(k) for k in node.keys())
    except Exception:  # noqa: BLE001 - best effort only
        pass
    return ""


def _compose(overrides: list[str], return_hydra_config: bool = False) -> DictConfig:
    gh = GlobalHydra.instance()
    saved = gh.hydra if gh.is_initialized() else None  # e.g. called from inside a Hydra app
    if saved is not None:
        gh.clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            return compose("config", overrides=list(overrides), return_hydra_config=return_hydra_config)
    finally:
        if saved is not None:
            gh.clear()
            gh.initialize(saved)


def compose_config(overrides=(), return_hydra_config: bool = False) -> DictConfig:
    """Compose conf/config.yaml with Hydra overrides (full Hydra); raise ConfigError on any mistake."""
    overrides = list(overrides)
    try:
        return _compose(overrides, return_hydra_config)
    except (HydraException, OmegaConfBaseException) as exc:
        raise explain(exc, overrides) from None


def to_plain(cfg: DictConfig) -> dict:
    """Resolved plain dict of the job config (without the hydra node)."""
    data = OmegaConf.to_container(cfg, resolve=True)
    data.pop("hydra", None)
    return data


_PARSER = OverridesParser.create()
GRAMMAR = "https://hydra.cc/docs/advanced/override_grammar/basic/"


class InterpolationError(ConfigError):
    """A ``${...}`` in an override value that cannot be resolved here (in a sweep it may resolve in
    the job's own environment; if not, that run is recorded as failed)."""


def parse_overrides(overrides) -> list:
    """Hydra's parse of command-line overrides; a line it cannot parse is one ConfigError."""
    overrides = list(overrides)
    try:
        return _PARSER.parse_overrides(overrides)
    except HydraException:
        pass
    for line in overrides:
        try:
            _PARSER.parse_overrides([line])
        except HydraException as exc:
            key, sep, value = line.partition("=")
            first = str(exc).split("See https://")[0].split("\n")[0]
            raise ConfigError(key if sep else line, value if sep else None,
                              f"cannot parse this override ({shorten(first, 120)}); quote a value with other "
                              f"characters, e.g. {shorten(key, 40) if sep else 'key'}='...' (see {GRAMMAR})") from None
    raise ConfigError("overrides", " ".join(overrides), f"cannot parse these overrides together (see {GRAMMAR})")


@functools.lru_cache(maxsize=1)
def group_names() -> frozenset[str]:
    """Every config group Hydra knows for conf/ (its own and its plugins' included)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.utils import create_config_search_path
    from hydra.core.plugins import Plugins

    Plugins.instance()
    loader = ConfigLoaderImpl(config_search_path=create_config_search_path(str(CONF_DIR)))
    return all_groups(loader)


def all_groups(loader) -> frozenset[str]:
    """Every config group of a Hydra ``ConfigLoader``, recursively: what its ``list_groups``
    gives, asked of its config repository directly (``list_groups`` deep-copies the repository
    on every call: ~25 ms a group, ~0.6 s for conf/ at every start)."""
    from hydra.core.object_type import ObjectType

    repo = getattr(loader, "repository", None)
    list_groups = ((lambda parent: repo.get_group_options(parent, ObjectType.GROUP))
                   if callable(getattr(repo, "get_group_options", None)) else loader.list_groups)
    found, todo = set(), [""]
    while todo:
        parent = todo.pop()
        for name in list_groups(parent):
            path = f"{parent}/{name}" if parent else name
            if path not in found:
                found.add(path)
                todo.append(path)
    return frozenset(found)


def is_untyped(cfg) -> bool:
    """Whether no node of ``cfg`` carries a structured-config type (then plain containers
    behave as the DictConfig does under value overrides)."""
    from typing import Any

    from omegaconf import ListConfig

    if isinstance(cfg, DictConfig):
        if cfg._metadata.object_type not in (None, dict) or cfg._metadata.element_type is not Any:
            return False
        return all(is_untyped(cfg._get_node(k)) for k in cfg.keys())
    if isinstance(cfg, ListConfig):
        return cfg._metadata.element_type is Any and all(is_untyped(cfg._get_node(i)) for i in range(len(cfg)))
    from omegaconf import AnyNode

    return isinstance(cfg, AnyNode)


_STEPS: OrderedDict[tuple, DictConfig] = OrderedDict()  # compose_step's cache, the newest last
_PENDING: dict = {}  # step -> the future of the compose_steps helper composing it
_HELPERS: list = []  # (pid, pool, future) of each compose_steps helper task not collected yet
_DERIVED: dict = {}  # step -> the anchor step compose_steps derives it from (derive.py)
_ANCHORS: dict = {}  # anchor step -> its derive.Anchor (leaf groups), or None before analysis
STEPS_CACHED = 256


def compose_step(config_step: tuple) -> DictConfig:
    """conf/ composed by Hydra with config-step overrides (group choices, hydra.*), hydra node
    included. Cached (the last STEPS_CACHED): a multirun needs each combination of group
    choices once, whether for the up-front check or for its jobs (the wmr_exp launcher's
    workers fork after the check). A combination :func:`compose_steps` registered as a sibling
    of another is derived from that one's composition (:mod:`.derive`, ~7 ms), else composed
    by Hydra (~0.1 s). Treat the result as read-only."""
    cfg = _STEPS.get(config_step)
    if cfg is None and config_step in _PENDING:
        collect_steps(_PENDING[config_step])
        cfg = _STEPS.get(config_step)
    if cfg is None and config_step in _DERIVED:
        cfg = _derived(config_step)
        if cfg is not None:
            _remember(config_step, cfg)
    if cfg is None:
        cfg = _remember(config_step, compose_config(list(config_step), return_hydra_config=True))
    return cfg


def _derived(config_step: tuple) -> DictConfig | None:
    from .derive import analyse, derive

    anchor_step = _DERIVED[config_step]
    try:
        anchor_cfg = compose_step(anchor_step)
        if _ANCHORS.get(anchor_step) is None and _HELPERS:
            collect_steps()  # a helper may be analysing it
        if _ANCHORS.get(anchor_step) is None:
            _ANCHORS[anchor_step] = analyse(anchor_step, group_names())
        return derive(anchor_step, anchor_cfg, _ANCHORS[anchor_step], config_step)
    except Exception:  # noqa: BLE001 - Hydra composes it and reports what is wrong
        return None


def _remember(config_step: tuple, cfg: DictConfig) -> DictConfig:
    _STEPS[config_step] = cfg
    while len(_STEPS) > STEPS_CACHED:
        _STEPS.popitem(last=False)
    return cfg


def _clear_steps() -> None:
    from .derive import clear

    collect_steps()
    clear()
    _STEPS.clear()
    _DERIVED.clear()
    _ANCHORS.clear()
    _task_base.cache_clear()


compose_step.cache_clear = _clear_steps


def _siblings(steps: list) -> tuple[list, dict]:
    """(anchors, {sibling: anchor}): steps that differ only in the options of leaf-looking
    groups (:func:`.derive.candidates`) go with the first of them that chooses one option of
    each (an anchor registered earlier included); every other step is its own anchor."""
    from .derive import candidates

    groups = group_names()
    sig_of = {}
    for step in [*_ANCHORS, *steps]:
        try:
            cands = candidates(step, groups)
        except Exception:  # noqa: BLE001 - a line Hydra cannot parse: Hydra reports it
            cands = {}
        sig_of[step] = (_signature(step, cands), all("=[" not in step[i] for i in cands)) if cands else None
    by_sig = {}
    for step, sig in sig_of.items():  # the anchors: the first single choice of each family
        if sig is not None and sig[1]:
            by_sig.setdefault(sig[0], step)
    anchors, derived = [], {}
    for step in steps:
        sig = sig_of[step]
        anchor = by_sig.get(sig[0]) if sig is not None else None
        if anchor is None or anchor == step:
            anchors.append(step)
        else:
            derived[step] = anchor
    return anchors, derived


def _signature(step: tuple, cands: dict) -> tuple:
    return tuple(f"{cands[i]}=*" if i in cands else line for i, line in enumerate(step))


def compose_steps(steps) -> None:
    """Put ``steps`` into :func:`compose_step`'s reach. Steps that differ only in leaf-group
    choices are registered to be derived from one of them (their anchor) when first asked for;
    the anchors are composed by Hydra (~0.1 s of pure Python each) and analysed
    (:func:`.derive.analyse`). Where processes fork, a forked helper process does part of
    this at the same time: the anchors past the first half (the first half and one, when it
    analyses too) and every analysis, whose results come back when one of them is first asked
    for or at :func:`collect_steps`. A step that cannot be composed is left out:
    :func:`compose_step` raises its error when it is asked."""
    todo = [s for s in dict.fromkeys(tuple(s) for s in steps)
            if s not in _STEPS and s not in _PENDING and s not in _DERIVED]
    anchors, derived = _siblings(todo)
    _DERIVED.update(derived)
    analyse = [a for a in dict.fromkeys(derived.values()) if _ANCHORS.get(a) is None]
    for anchor in analyse:
        _ANCHORS[anchor] = None  # analysed when first needed
    mine = len(anchors) // 2 + (1 if analyse else 0)  # this process goes on to check and load engines
    theirs = anchors[mine:][:STEPS_CACHED // 2]
    pool = _helper() if theirs or analyse else None
    if pool is not None:
        try:
            composing = pool.submit(_compose_all, theirs)  # first: this process may wait for them
            _HELPERS.extend([(os.getpid(), pool, composing), (os.getpid(), pool, pool.submit(_analyse_all, analyse))])
            _PENDING.update((step, composing) for step in theirs)
        except Exception:  # noqa: BLE001 - e.g. no fork possible now: compose here
            pool.shutdown(wait=False)
            pool = None
    for step in anchors[:mine] if pool is not None else anchors:
        try:
            compose_step(step)
        except ConfigError:
            pass


def families() -> tuple[dict, dict]:
    """What :func:`compose_steps` registered, as plain data for a process that did not fork
    from this one (a Dask worker): ({sibling: anchor}, {anchor: its derive.Anchor})."""
    collect_steps()
    return dict(_DERIVED), {a: an for a, an in _ANCHORS.items() if an is not None}


def adopt_families(fams: tuple[dict, dict]) -> None:
    """Register another process's :func:`families` here: its siblings are derived from their
    anchors, each anchor composed by Hydra where it is first needed."""
    derived, anchors = fams
    for step, anchor in derived.items():
        if step not in _STEPS:
            _DERIVED.setdefault(step, anchor)
    for anchor, analysis in anchors.items():
        if _ANCHORS.get(anchor) is None:
            _ANCHORS[anchor] = analysis


@contextlib.contextmanager
def steps_ahead(override_lists, parse=None):
    """For the block: the combinations of group choices of ``override_lists`` composed ahead by
    :func:`compose_steps` (a line Hydra cannot parse is left to whoever composes it), and the
    helper's compositions kept at its end (:func:`collect_steps`), for the workers that fork
    after it."""
    try:
        compose_steps([step_of((parse or parse_overrides)(list(o))) for o in override_lists])
    except (ConfigError, HydraException):
        pass
    try:
        yield
    finally:
        collect_steps()


def collect_steps(future=None) -> None:
    """Wait for the tasks of :func:`compose_steps`' helper processes (or only ``future``'s)
    and keep what they composed and analysed. In a process forked before they were collected,
    forget them (their pool is its parent's)."""
    for entry in [h for h in _HELPERS if future is None or h[2] is future]:
        _HELPERS.remove(entry)
        pid, pool, task = entry
        if pid != os.getpid():
            continue
        try:
            for step, cfg, anchor in task.result():
                if cfg is not None:
                    _remember(step, cfg)
                if anchor is not None:
                    _ANCHORS[step] = anchor
        except Exception:  # noqa: BLE001 - the helper died or its results did not come back: compose here
            pass
        if not any(p is pool for _, p, _ in _HELPERS):
            pool.shutdown(wait=True)
    for step in [s for s, f in _PENDING.items() if not any(f is t for _, _, t in _HELPERS)]:
        del _PENDING[step]


def _helper():
    """A pool of one process forked from this one, or None where that is not safe or useful."""
    import multiprocessing
    import sys
    from concurrent.futures import ProcessPoolExecutor

    if (sys.platform != "linux" or (os.cpu_count() or 1) < 2 or multiprocessing.current_process().daemon
            or "fork" not in multiprocessing.get_all_start_methods()):
        return None
    return ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork"))


def _each(steps: list, what) -> list:
    """(step, *what(step)) of each of ``steps`` that does not raise (in the helper process; the
    launching process does again what failed here, and reports it)."""
    out = []
    for step in steps:
        try:
            out.append((step, *what(step)))
        except Exception:  # noqa: BLE001
            continue
    return out


def _compose_all(steps: list) -> list:
    """(step, composition, None) of ``steps``."""
    return _each(steps, lambda step: (compose_config(list(step), return_hydra_config=True), None))


def _analyse_all(steps: list) -> list:
    """(step, None, derive.Anchor) of the anchors ``steps``."""
    from .derive import analyse

    groups = group_names()
    return _each(steps, lambda step: (None, analyse(step, groups)))


def config_search_path() -> list[tuple]:
    """(provider, path) of each config source :func:`compose_step` composes from."""
    from hydra._internal.utils import create_config_search_path

    return [(e.provider, e.path) for e in create_config_search_path(str(CONF_DIR)).get_path()]


@functools.lru_cache(maxsize=256)
def _task_base(config_step: tuple) -> dict | None:
    """The unresolved task config of :func:`compose_step` as plain containers (None when a
    node is typed)."""
    cfg = compose_step(config_step)
    task = OmegaConf.masked_copy(cfg, [k for k in cfg.keys() if k != "hydra"])
    return OmegaConf.to_container(task, resolve=False) if is_untyped(task) else None


def step_of(parsed) -> tuple:
    """The config-step lines of parsed overrides (what :func:`compose_step` composes)."""
    from .overrides import is_config_step

    groups = group_names()
    return tuple(o.input_line for o in parsed if is_config_step(o, groups))


def compose_plain(overrides=(), parse=None) -> dict:
    """The resolved config of ``overrides`` as a plain dict, as Hydra composes it, fast.

    Hydra composes each combination of group choices once (cached); the value overrides are
    applied as Hydra applies them (:mod:`.overrides`), falling back to Hydra's full
    composition where that could differ; then the interpolations are resolved
    (:func:`resolve_values`). Raises ConfigError on any mistake. ``parse`` (a callable from
    lines to Hydra overrides, e.g. a memo) replaces Hydra's parser."""
    from .overrides import apply_values, copy_tree, is_config_step

    overrides = list(overrides)
    try:
        parsed = parse(overrides) if parse is not None else parse_overrides(overrides)
    except HydraException:
        parsed = parse_overrides(overrides)  # one ConfigError naming the line
    for o in parsed:
        if o.is_sweep_override():
            raise ConfigError(o.key_or_group, o.input_line.split("=", 1)[-1],
                              "a sweep; run() takes one value per key (sweep with -m)")
    groups = group_names()
    base = _task_base(step_of(parsed))
    data = None
    if base is not None:
        data = apply_values(copy_tree(base), [o for o in parsed if not is_config_step(o, groups)])
    if data is None:  # the plain step could differ from Hydra's: Hydra composes the whole job
        data = OmegaConf.to_container(compose_config(overrides), resolve=False)
    _check_missing(data, "")
    return resolve_values(data)


def _strings(node, path=""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _strings(v, f"{path}.{k}" if path else str(k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _strings(v, f"{path}[{i}]")
    elif isinstance(node, str):
        yield path, node


def resolve_values(data: dict) -> dict:
    """Resolve the ``${...}`` interpolations override values brought in, as the job will (a value
    that Hydra alone can resolve, ``${hydra:...}``, is left to the job); InterpolationError names
    the key of one that cannot be resolved."""
    from .overrides import resolved

    found = [(k, v) for k, v in _strings(data) if "${" in v]
    if not found or any("hydra:" in v for _, v in found):
        return data
    try:
        return resolved(data)
    except OmegaConfBaseException as exc:
        key = str(getattr(exc, "full_key", "") or found[0][0])
        value = dict(found).get(key, found[0][1])
        raise InterpolationError(key, value, f"cannot resolve this interpolation: {interpolation_reason(exc)}") from None


def interpolation_reason(exc: Exception) -> str:
    """OmegaConf's reason a ``${...}`` cannot be resolved, on one short line."""
    return shorten(re.sub(r"^\w+ raised while resolving interpolation: ", "", str(exc).split("\n")[0]))


def _check_missing(node, path):
    if isinstance(node, dict):
        for k, v in node.items():
            _check_missing(v, f"{path}.{k}" if path else str(k))
    elif node == "???":
        hint = " (a CSV of waypoints with columns t,x,y)" if path == "trajectory.path" else ""
        raise ConfigError(path, "???", f"a value is required here{hint}: set {path}=...")

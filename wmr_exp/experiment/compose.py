"""Composing configs from conf/ with Hydra, fast and with one clear error per mistake."""

from __future__ import annotations

import copy
import functools
import re
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException, MissingConfigException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ..names import non_run_override_keys
from .config import ConfigError
from ..core.controllers.registry import all_loops, is_builtin

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
if not OmegaConf.has_resolver("wmr_conf"):
    # ${wmr_conf:} is the conf/ folder, for data files shipped with the configs
    OmegaConf.register_new_resolver("wmr_conf", lambda: str(CONF_DIR))
if not OmegaConf.has_resolver("wmr_non_run_keys"):
    # Hydra's override_dirname.exclude_keys (conf/config.yaml): the keys that do not change a run
    OmegaConf.register_new_resolver("wmr_non_run_keys", non_run_override_keys)
GROUPS = ("controller", "controller/outer", "controller/inner", "trajectory", "disturbance", "plant", "sim", "scenario",
          "metrics", "sweep")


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


def _explain(exc: Exception, overrides: list[str]) -> ConfigError:
    """Turn a Hydra/OmegaConf composition error into one ConfigError line."""
    msg = str(exc)
    m = re.search(r"Could not find '([^']+)'", msg) or re.search(r"Could not load '([^']+)'", msg)
    if isinstance(exc, MissingConfigException) or m:
        path = m.group(1) if m else ""
        group, _, option = path.rpartition("/")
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
        raise _explain(exc, overrides) from None


def to_plain(cfg: DictConfig) -> dict:
    """Resolved plain dict of the job config (without the hydra node)."""
    data = OmegaConf.to_container(cfg, resolve=True)
    data.pop("hydra", None)
    return data


_PARSER = OverridesParser.create()


def _is_group(key: str) -> bool:
    return "/" in key or key.startswith("hydra") or (CONF_DIR / key).is_dir()


@functools.lru_cache(maxsize=64)
def _compose_groups(group_overrides: tuple) -> dict:
    return to_plain(compose_config(list(group_overrides)))


def _walk(data: dict, key: str, create: bool):
    parts = key.split(".")
    node = data
    for i, p in enumerate(parts[:-1]):
        if not isinstance(node, dict) or p not in node:
            if create and isinstance(node, dict):
                node[p] = {}
            else:
                return None, parts[:i + 1]
        node = node[p]
    return node, parts


def _keys_of(data: dict, path: list) -> str:
    node = data
    for p in path:
        node = node.get(p) if isinstance(node, dict) else None
    if isinstance(node, dict):
        return ", ".join(map(str, node)) or "(none)"
    return "(not a mapping)"


def compose_plain(overrides=()) -> dict:
    """Compose to a plain dict, fast: group choices are composed by Hydra once and cached,
    then value overrides (key=v, +key=v, ++key=v, ~key) are applied as Hydra would."""
    overrides = list(overrides)
    try:
        parsed = _PARSER.parse_overrides(overrides)
    except HydraException as exc:
        raise ConfigError("overrides", " ".join(overrides), str(exc).splitlines()[0]) from None
    groups = tuple(o.input_line for o in parsed if _is_group(o.key_or_group))
    data = copy.deepcopy(_compose_groups(groups))
    for o in parsed:
        key = o.key_or_group
        if _is_group(key):
            continue
        if o.is_sweep_override():
            raise ConfigError(key, o.input_line.split("=", 1)[-1], "a sweep; run() takes one value per key (sweep with -m)")
        node, parts = _walk(data, key, create=o.is_add() or o.is_force_add())
        leaf = parts[-1]
        parent = ".".join(parts[:-1])
        hint = "; select parts with disturbance=NAME or 'disturbance=[a,b]'" if key.startswith("disturbance.") else ""
        if node is None or not isinstance(node, dict):
            where = ".".join(parts[:-1])
            raise ConfigError(key, o.value(), f"no such key; allowed keys in {where or 'the config'}: "
                                                          f"{_keys_of(data, parts[:-1])}{hint}")
        if o.is_delete():
            if leaf not in node:
                raise ConfigError(key, None, f"cannot delete: no such key; allowed keys: {', '.join(node)}")
            del node[leaf]
        elif o.is_force_add():
            node[leaf] = o.value()
        elif o.is_add():
            if leaf in node:
                raise ConfigError(key, o.value(), "already set; override it without '+' (or force with '++')")
            node[leaf] = o.value()
        else:
            if leaf not in node:
                raise ConfigError(key, o.value(), f"unknown key; allowed keys in {parent or 'the config'}: "
                                                  f"{', '.join(map(str, node)) or '(none)'}{hint} (add a new one with '+')")
            node[leaf] = o.value()
    _check_missing(data, "")
    return data


def _check_missing(node, path):
    if isinstance(node, dict):
        for k, v in node.items():
            _check_missing(v, f"{path}.{k}" if path else str(k))
    elif node == "???":
        hint = " (a CSV of waypoints with columns t,x,y)" if path == "trajectory.path" else ""
        raise ConfigError(path, "???", f"a value is required here{hint}: set {path}=...")

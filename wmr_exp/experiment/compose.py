"""Composing configs with Hydra, each combination of config-group choices once.

A job's overrides are of two kinds (Hydra's rule, ``defaults_list.Overrides``): config-group
choices, ``@package`` and ``hydra.*`` lines, which Hydra consumes while it composes the
defaults list (~0.1 s for conf/), and value overrides (``key=v``, ``+key=v``, ``++key=v``,
``~key``), applied one by one to the result. A :class:`Composer` has Hydra compose each
combination of the first kind once (an LRU cache) and applies the second kind to a plain copy
of it (:mod:`.values`); wherever that could differ from Hydra it asks Hydra for the whole job.
Its source is conf/ through Hydra's Compose API (:class:`ConfSource`, for ``wmr_exp.run`` and
the up-front check) or a running app's config loader (:class:`LaunchSource`, for launchers).
"""

from __future__ import annotations

import contextlib
import functools
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException, MissingConfigException
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ..core.controllers.registry import all_loops, is_builtin
from ..core.disturbances import DISTURBANCES, config_node
from ..core.initial import ScenarioConfig
from ..core.metrics import MetricsConfig
from ..core.model import PlantConfig
from ..core.simulate import SimConfig
from . import resolvers
from .config import ConfigError, shorten
from .values import apply_values, check_missing, copy_tree, resolve_values

CONF_DIR = resolvers.CONF_DIR
GRAMMAR = "https://hydra.cc/docs/advanced/override_grammar/basic/"
resolvers.register()


def register_configs() -> None:
    """Config nodes generated from the dataclasses that declare them, so each default is
    written once: controller/outer and controller/inner (one option per registered loop,
    built-in or installed with an entry point; a loop from outside wmr_exp also records its
    ``module``), disturbance (one option per registered kind, and ``none``), and the defaults
    of sim, plant, metrics and scenario (the options conf/config.yaml's defaults list names)."""
    from dataclasses import asdict

    store = ConfigStore.instance()
    for group, name, cls in (("sim", "default", SimConfig), ("plant", "paper", PlantConfig),
                             ("metrics", "default", MetricsConfig), ("scenario", "fixed", ScenarioConfig)):
        store.store(group=group, name=name, node=asdict(cls()), provider="wmr_exp")
    for loop in all_loops():
        node = {"kind": loop.name, **({} if is_builtin(loop) else {"module": loop.module}), **loop.defaults()}
        store.store(group=f"controller/{loop.part}", name=loop.name, node=node, provider="wmr_exp")
    store.store(group="disturbance", name="none", node={}, provider="wmr_exp")
    for kind, cls in DISTURBANCES.items():
        store.store(group="disturbance", name=kind, node=config_node(cls), provider="wmr_exp")


register_configs()


# --------------------------------------------------------------------------- where configs come from
@contextlib.contextmanager
def _hydra_on(conf_dir: Path):
    """Hydra initialised on ``conf_dir`` for the block; an app's Hydra (a job calling
    ``wmr_exp.run``) is put back after it."""
    gh = GlobalHydra.instance()
    saved = gh.hydra if gh.is_initialized() else None
    if saved is not None:
        gh.clear()
    try:
        with initialize_config_dir(config_dir=str(conf_dir), version_base="1.3"):
            yield gh.config_loader()
    finally:
        if saved is not None:
            gh.clear()
            gh.initialize(saved)


class ConfSource:
    """conf/ (or another config folder) through Hydra's Compose API."""

    def __init__(self, conf_dir: Path = CONF_DIR, config_name: str = "config"):
        self.conf_dir, self.config_name = Path(conf_dir), config_name
        self._loader = None

    def load(self, lines: list[str]) -> DictConfig:
        with _hydra_on(self.conf_dir):
            return compose(self.config_name, overrides=list(lines), return_hydra_config=True)

    def config_loader(self):
        """Hydra's config loader of the folder (listing groups and options, glob() sweeps)."""
        if self._loader is None:
            with _hydra_on(self.conf_dir) as loader:
                self._loader = loader
        return self._loader

    def list_groups(self, parent: str) -> list[str]:
        return list(self.config_loader().list_groups(parent))

    def group_options(self, group: str) -> list[str]:
        return sorted(set(self.config_loader().get_group_options(group)))


class LaunchSource:
    """A running Hydra app's config loader: each job as ``load_sweep_config`` composes it."""

    def __init__(self, config_loader, master: DictConfig):
        self.loader, self.master = config_loader, master

    def config_loader(self):
        return self.loader

    def load(self, lines: list[str]) -> DictConfig:
        return self.loader.load_sweep_config(self.master, list(lines))

    def list_groups(self, parent: str) -> list[str]:
        return list(self.loader.list_groups(parent))

    def group_options(self, group: str) -> list[str]:
        return sorted(set(self.loader.get_group_options(group)))


# --------------------------------------------------------------------------- the composer
class Parser:
    """Hydra's override parser, each distinct line parsed once (~0.4 ms a line); a line it
    cannot parse is one :class:`ConfigError`."""

    def __init__(self, config_loader=None):
        self._parser = OverridesParser.create(config_loader=config_loader)
        self._memo: dict[str, object] = {}

    def __call__(self, lines: Iterable[str]) -> list:
        lines = list(lines)
        todo = [ln for ln in dict.fromkeys(lines) if ln not in self._memo]
        for line in todo:
            try:
                self._memo[line] = self._parser.parse_overrides([line])[0]
            except ValueError as exc:  # e.g. an integer of more digits than Python converts
                key, _, value = line.partition("=")
                raise ConfigError(key, value[:40] + ("…" if len(value) > 40 else ""),
                                  f"cannot read this value ({shorten(exc, 100)})") from None
            except HydraException as exc:
                key, sep, value = line.partition("=")
                first = str(exc).split("See https://")[0].split("\n")[0]
                raise ConfigError(key if sep else line, value if sep else None,
                                  f"cannot parse this override ({shorten(first, 120)}); quote a value with other "
                                  f"characters, e.g. {shorten(key, 40) if sep else 'key'}='...' (see {GRAMMAR})") from None
        return [self._memo[ln] for ln in lines]


@dataclass(frozen=True)
class Combination:
    """One combination of group choices as Hydra composed it."""

    cfg: DictConfig       # hydra node included; treat as read-only
    task: dict | None     # the task config as plain containers, interpolations kept; None when typed


def is_plain(node) -> bool:
    """Whether no node of ``node`` is a structured (dataclass-typed) config, so plain
    containers behave as the DictConfig does under value overrides."""
    if isinstance(node, DictConfig):
        return OmegaConf.get_type(node) in (dict, None) and all(
            _leaf(node, k) or is_plain(node[k]) for k in node.keys())
    if isinstance(node, ListConfig):
        return all(_leaf(node, i) or is_plain(node[i]) for i in range(len(node)))
    return True


def _leaf(node, key) -> bool:
    return OmegaConf.is_interpolation(node, key) or OmegaConf.is_missing(node, key)


class Composer:
    """Configs composed from ``source`` (:class:`ConfSource` or :class:`LaunchSource`), each
    combination of group choices by Hydra once (the last ``size`` kept); see the module
    docstring. Errors are :class:`ConfigError` lines."""

    def __init__(self, source, size: int = 256, parser: Parser | None = None):
        self.source = source
        self.parse = parser or Parser(source.config_loader())
        self.combination = functools.lru_cache(maxsize=size)(self._combination)
        self._groups: dict[str, frozenset] = {}

    def is_group(self, key: str) -> bool:
        parent, _, name = key.rpartition("/")
        if parent not in self._groups:
            try:
                self._groups[parent] = frozenset(self.source.list_groups(parent))
            except (HydraException, OSError):
                self._groups[parent] = frozenset()
        return name in self._groups[parent]

    def is_choice(self, override) -> bool:
        """Whether Hydra consumes ``override`` while composing (a group choice, ``hydra.*``,
        ``@package``) rather than applying it afterwards as a value override."""
        if override.is_hydra_override() or override.package is not None:
            return True
        key = override.key_or_group
        return "." not in key and self.is_group(key) and not isinstance(override.value(), dict)

    def choices(self, parsed) -> tuple[str, ...]:
        """The group-choice lines of ``parsed``; ConfigError for an option chosen twice in a list
        (``disturbance=[step,step]`` would merge into one part)."""
        out = []
        for o in parsed:
            if self.is_choice(o):
                value = o.value()
                if isinstance(value, list) and len(set(map(str, value))) < len(value):
                    raise ConfigError(o.key_or_group, o.input_line.split("=", 1)[-1],
                                      "an option chosen twice (its two copies would merge into one); choose each "
                                      "once, or add a second part under another name: +disturbance.NAME={kind: ...}")
                out.append(o.input_line)
        return tuple(out)

    def compose(self, lines) -> DictConfig:
        """Hydra's composition of ``lines`` (hydra node included), uncached."""
        lines = list(lines)
        try:
            return self.source.load(lines)
        except (HydraException, OmegaConfBaseException) as exc:
            raise self.explain(exc, lines) from None

    def _combination(self, choices: tuple[str, ...]) -> Combination:
        """``choices`` composed by Hydra (:attr:`combination`: the last ``size`` kept)."""
        cfg = self.compose(choices)
        task = OmegaConf.masked_copy(cfg, [k for k in cfg.keys() if k != "hydra"])
        return Combination(cfg, OmegaConf.to_container(task, resolve=False) if is_plain(task) else None)

    def raw(self, overrides) -> dict:
        """The task config of ``overrides`` as plain containers, interpolations unresolved."""
        overrides = list(overrides)
        parsed = self.parse(overrides)
        for o in parsed:
            if o.is_sweep_override():
                raise ConfigError(o.key_or_group, o.input_line.split("=", 1)[-1],
                                  "a sweep; run() takes one value per key (sweep with -m)")
        base = self.combination(self.choices(parsed))
        data = None
        if base.task is not None:
            data = apply_values(copy_tree(base.task), [o for o in parsed if not self.is_choice(o)])
        if data is None:  # plain containers could differ from Hydra here: Hydra composes the whole job
            cfg = self.compose(overrides)
            data = OmegaConf.to_container(cfg, resolve=False)
            data.pop("hydra", None)
        return data

    def plain(self, overrides) -> dict:
        """The resolved task config of ``overrides``, as a Hydra job would see it."""
        data = self.raw(overrides)
        check_missing(data)
        return resolve_values(data)

    def explain(self, exc: Exception, overrides: list[str]) -> ConfigError:
        """A Hydra/OmegaConf composition error as one ConfigError line."""
        msg = str(exc)
        m = re.search(r"Could not find '([^']+)'", msg) or re.search(r"Could not load '([^']+)'", msg)
        if isinstance(exc, MissingConfigException) or m:
            path = m.group(1) if m else ""
            group, _, option = path.rpartition("/")
            if path.startswith("controller/tuned/"):
                from ..names import TUNED_DIR

                have = sorted(p.stem for p in Path(TUNED_DIR).glob("*.yaml"))
                return ConfigError("controller", path.partition("/")[2],
                                   f"no such tuned preset in {TUNED_DIR}/ (tuned: "
                                   f"{', '.join('tuned/' + h for h in have) or 'none yet'}); "
                                   "write one with python -m wmr_exp +tune=NAME")
            if group and self.is_group(group):
                return ConfigError(group, option, f"unknown option; allowed: {', '.join(self.source.group_options(group))}")
        m = re.search(r"Could not override '([^']+)'", msg)
        if m:
            key = m.group(1)
            value = next((o.split("=", 1)[1] for o in overrides if o.split("=", 1)[0] == key), None)
            if "To append to your config" in msg or "not in struct" in msg:
                parent = key.rpartition(".")[0]
                return ConfigError(key, value, f"unknown key{(' in ' + parent) if parent else ''}"
                                               f"{self._allowed_keys(parent, overrides, key)} (add a new key with '+')")
            return ConfigError(key, value, msg.splitlines()[-1].strip())
        m = re.search(r"Error parsing override '([^']+)'", msg)
        if m:
            return ConfigError(m.group(1), None, "cannot parse this override (use key=value)")
        first = msg.strip().splitlines()[0] if msg.strip() else type(exc).__name__
        return ConfigError("overrides", " ".join(overrides), shorten(first, 300))

    def _allowed_keys(self, parent: str, overrides: list[str], bad_key: str) -> str:
        rest = [o for o in overrides if o.split("=", 1)[0] != bad_key]
        try:
            cfg = self.source.load(rest)
            node = OmegaConf.select(cfg, parent) if parent else cfg
            if isinstance(node, DictConfig):
                return "; allowed: " + ", ".join(str(k) for k in node.keys() if k != "hydra")
        except Exception:  # noqa: BLE001 - best effort only
            pass
        return ""


@functools.cache
def conf_composer() -> Composer:
    """This process's composer of conf/ (``wmr_exp.run``, the up-front check, the tuner)."""
    return Composer(ConfSource())


def compose_plain(overrides=()) -> dict:
    """The resolved config of ``overrides`` on conf/ as a plain dict (:meth:`Composer.plain`)."""
    return conf_composer().plain(overrides)


def compose_config(overrides=(), return_hydra_config: bool = False) -> DictConfig:
    """Hydra's full composition of conf/ with ``overrides``; ConfigError on any mistake."""
    cfg = conf_composer().compose(overrides)
    if not return_hydra_config:
        cfg = OmegaConf.masked_copy(cfg, [k for k in cfg.keys() if k != "hydra"])
    return cfg


def to_plain(cfg: DictConfig) -> dict:
    """Resolved plain dict of a job's config (without the hydra node)."""
    data = OmegaConf.to_container(cfg, resolve=True)
    data.pop("hydra", None)
    return data
